// The shared parser of the mount configuration (firmware/mount_keys.hpp): no ACU code here.
#include "firmware/mount_keys.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "hal/tcp_server.hpp"
#include "hal/text_file.hpp"
#include "textio/text_check.hpp"
#include "textio/number.hpp"

namespace fw {
namespace {

const char* const kKeyNames[kConfigKeys] = {
    "site_lat_deg", "site_lon_deg", "site_height_m", "weather_temp_c", "weather_pressure_hpa", "weather_humidity_pct",
    "can0", "can1", "drive_nodes", "encoder_nodes", "io_node", "sensor_node",
    "geometry_file", "main_encoder", "aux_encoder",
    "el_min_deg", "hexpol_max_deg", "leg_range_m", "leg_speed_mps", "leg_accel_mps2", "ujoint_max_deg",
    "corrections_file", "set_dir", "iers_file",
    "tcs_listen", "tcs_allow", "log_dir", "log_max_bytes", "rt_priority", "rt_cpu",
    "sequence", "duration",
};

bool fail(ConfigError& e, int line, const char* fmt, const char* a = "", const char* b = "", const char* c = "") {
    e.line = line;
    textio::format(e.reason, sizeof e.reason, fmt, a, b, c);
    return false;
}

// A whole word as a finite decimal number (nothing left over, no NaN or inf, no overflow).
bool toDouble(const char* w, double& v) {
    return textio::parseDouble(w, v);
}

// A whole word as an integer: decimal, or hexadecimal with 0x (CAN node ids are often written so).
bool toInt(const char* w, long long& v) {
    char* end = nullptr;
    errno = 0;
    const bool hex = w[0] == '0' && (w[1] == 'x' || w[1] == 'X');
    v = std::strtoll(w, &end, hex ? 16 : 10);
    return end != w && *end == '\0' && errno != ERANGE && !(hex && w[2] == '\0');
}

struct Line {
    const char* file;
    int n;
    char* words[8];
    int count;
    KeyCheck* check;  // the caller's check of the values it alone judges; nullptr: none
};

bool wantCount(const Line& l, int n, const char* form, ConfigError& e) {
    if (l.count == n + 1) return true;
    char got[16];
    std::snprintf(got, sizeof got, "%d", l.count - 1);
    return fail(e, l.n, "'%s' wants %s (got %s values)", l.words[0], form, got);
}

bool number(const Line& l, int i, double lo, double hi, const char* unit, double& out, ConfigError& e) {
    double v = 0;
    if (!toDouble(l.words[i], v)) return fail(e, l.n, "%s: '%s' is not a number", l.words[0], l.words[i]);
    if (!(v >= lo && v <= hi)) {
        char range[96];
        textio::format(range, sizeof range, "%g..%g %s", lo, hi, unit);
        return fail(e, l.n, "%s: %s is outside %s", l.words[0], l.words[i], range);
    }
    out = v;
    return true;
}

bool integer(const Line& l, int i, long long lo, long long hi, const char* unit, long long& out, ConfigError& e) {
    long long v = 0;
    if (!toInt(l.words[i], v)) return fail(e, l.n, "%s: '%s' is not a whole number", l.words[0], l.words[i]);
    if (v < lo || v > hi) {
        char range[96];
        textio::format(range, sizeof range, "%lld..%lld %s", lo, hi, unit);
        return fail(e, l.n, "%s: %s is outside %s", l.words[0], l.words[i], range);
    }
    out = v;
    return true;
}

// A path relative to the configuration's folder unless absolute.
bool path(const Line& l, const char* cfg_file, char* out, std::size_t cap, ConfigError& e) {
    const char* p = l.words[1];
    const char* slash = std::strrchr(cfg_file, '/');
    int n = 0;
    if (p[0] == '/' || !slash) n = std::snprintf(out, cap, "%s", p);
    else n = std::snprintf(out, cap, "%.*s/%s", static_cast<int>(slash - cfg_file), cfg_file, p);
    if (n < 0 || static_cast<std::size_t>(n) >= cap) return fail(e, l.n, "%s: path too long: '%s'", l.words[0], p);
    return true;
}

bool ifaceName(const Line& l, char* out, std::size_t cap, ConfigError& e) {
    const char* v = l.words[1];
    const std::size_t n = std::strlen(v);
    bool ok = n > 0 && n < cap;
    for (std::size_t i = 0; ok && i < n; ++i) {
        const char c = v[i];
        ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    }
    if (!ok) return fail(e, l.n, "%s: '%s' is not an interface name (1..15 of A-Z a-z 0-9 _ - .)", l.words[0], v);
    std::snprintf(out, cap, "%s", v);
    return true;
}

bool nodeId(const Line& l, int i, std::uint8_t& out, ConfigError& e) {
    long long v = 0;
    if (!integer(l, i, 1, 127, "(CANopen node id)", v, e)) return false;
    out = static_cast<std::uint8_t>(v);
    return true;
}

// main_encoder / aux_encoder JACK REF_LENGTH_M REF_COUNT DIRECTION RESOLUTION_NM
bool encoder(const Line& l, bool main, MountKeys& c, ConfigError& e) {
    if (!wantCount(l, 5, "JACK REF_LENGTH_M REF_COUNT DIRECTION RESOLUTION_NM", e)) return false;
    long long jack = 0, count = 0, dir = 0;
    const long long max_count = main ? hal::kMainCountsPerTurn * hal::kMainTurns - 1 : hal::kAuxCountsPerTurn * hal::kAuxTurns - 1;
    EncoderCalibration cal;
    if (!integer(l, 1, 1, kin::kJacks, "(jack)", jack, e)) return false;
    if (!number(l, 2, 0.5, 20.0, "m", cal.ref_length_m, e)) return false;
    if (!integer(l, 3, 0, max_count, "counts", count, e)) return false;
    if (!integer(l, 4, -1, 1, "(direction)", dir, e)) return false;
    if (dir == 0) return fail(e, l.n, "%s: direction is +1 or -1, not 0", l.words[0]);
    if (!number(l, 5, 1.0, 100000.0, "nm per count", cal.resolution_nm, e)) return false;
    cal.ref_count = count;
    cal.direction = static_cast<int>(dir);
    const std::size_t j = static_cast<std::size_t>(jack - 1);
    int& seen = main ? c.main_line[j] : c.aux_line[j];
    if (seen) {
        char first[16];
        std::snprintf(first, sizeof first, "%d", seen);
        return fail(e, l.n, "duplicate key '%s %s' (first on line %s)", l.words[0], l.words[1], first);
    }
    seen = l.n;
    (main ? c.main_enc : c.aux_enc)[j] = cal;
    return true;
}

bool nodeList(const Line& l, std::uint8_t (&out)[kin::kJackCount], ConfigError& e) {
    if (!wantCount(l, kin::kJacks, "six node ids (jacks 1..6)", e)) return false;
    for (int i = 0; i < kin::kJacks; ++i)
        if (!nodeId(l, i + 1, out[i], e)) return false;
    return true;
}

// One KEY VALUE... line.
bool apply(const Line& l, ConfigKey k, MountKeys& c, ConfigError& e) {
    double lo = 0, hi = 0;
    long long v = 0;
    switch (k) {
        case ConfigKey::SiteLat: return wantCount(l, 1, "DEG", e) && number(l, 1, -90, 90, "deg", c.site_lat_deg, e);
        case ConfigKey::SiteLon: return wantCount(l, 1, "DEG", e) && number(l, 1, -180, 180, "deg", c.site_lon_deg, e);
        case ConfigKey::SiteHeight: return wantCount(l, 1, "M", e) && number(l, 1, -500, 9000, "m", c.site_height_m, e);
        case ConfigKey::WeatherTemp: return wantCount(l, 1, "C", e) && number(l, 1, -60, 60, "C", c.weather_temp_c, e);
        case ConfigKey::WeatherPressure: return wantCount(l, 1, "HPA", e) && number(l, 1, 300, 1100, "hPa", c.weather_pressure_hpa, e);
        case ConfigKey::WeatherHumidity: return wantCount(l, 1, "PERCENT", e) && number(l, 1, 0, 100, "%", c.weather_humidity_pct, e);
        case ConfigKey::Can0: return wantCount(l, 1, "INTERFACE", e) && ifaceName(l, c.can0, sizeof c.can0, e);
        case ConfigKey::Can1: return wantCount(l, 1, "INTERFACE", e) && ifaceName(l, c.can1, sizeof c.can1, e);
        case ConfigKey::DriveNodes: return nodeList(l, c.nodes.drive, e);
        case ConfigKey::EncoderNodes: return nodeList(l, c.nodes.encoder, e);
        case ConfigKey::IoNode: return wantCount(l, 1, "NODE", e) && nodeId(l, 1, c.nodes.io, e);
        case ConfigKey::SensorNode: return wantCount(l, 1, "NODE", e) && nodeId(l, 1, c.nodes.sensor, e);
        case ConfigKey::GeometryFile: return wantCount(l, 1, "PATH", e) && path(l, l.file, c.geometry_file, sizeof c.geometry_file, e);
        case ConfigKey::MainEncoder: return encoder(l, true, c, e);
        case ConfigKey::AuxEncoder: return encoder(l, false, c, e);
        case ConfigKey::ElMin: return wantCount(l, 1, "DEG", e) && number(l, 1, 5, 85, "deg", c.el_min_deg, e);
        case ConfigKey::HexpolMax: return wantCount(l, 1, "DEG", e) && number(l, 1, 0, 90, "deg", c.hexpol_max_deg, e);
        case ConfigKey::LegRange:
            if (!wantCount(l, 2, "MIN_M MAX_M", e) || !number(l, 1, 0.1, 20, "m", lo, e) || !number(l, 2, 0.1, 20, "m", hi, e)) return false;
            if (!(lo < hi)) return fail(e, l.n, "leg_range_m: MIN %s is not below MAX %s", l.words[1], l.words[2]);
            c.leg_min_m = lo;
            c.leg_max_m = hi;
            return true;
        case ConfigKey::LegSpeed: return wantCount(l, 1, "M/S", e) && number(l, 1, 1e-4, 0.020, "m/s (the drive limit)", c.leg_speed_mps, e);
        case ConfigKey::LegAccel: return wantCount(l, 1, "M/S^2", e) && number(l, 1, 1e-4, 0.050, "m/s^2 (the drive limit)", c.leg_accel_mps2, e);
        case ConfigKey::UjointMax: return wantCount(l, 1, "DEG", e) && number(l, 1, 1, 89, "deg", c.ujoint_max_deg, e);
        case ConfigKey::CorrectionsFile: return wantCount(l, 1, "PATH", e) && path(l, l.file, c.corrections_file, sizeof c.corrections_file, e);
        case ConfigKey::SetDir: return wantCount(l, 1, "PATH", e) && path(l, l.file, c.set_dir, sizeof c.set_dir, e);
        case ConfigKey::IersFile: return wantCount(l, 1, "PATH", e) && path(l, l.file, c.iers_file, sizeof c.iers_file, e);
        case ConfigKey::TcsListen: {
            if (!wantCount(l, 1, "A.B.C.D:PORT or off", e)) return false;
            std::uint32_t a = 0;
            std::uint16_t p = 0;
            if (std::strcmp(l.words[1], "off") && !hal::parseIpv4Port(l.words[1], a, p))
                return fail(e, l.n, "tcs_listen: '%s' is not A.B.C.D:PORT or off", l.words[1]);
            if (std::strlen(l.words[1]) >= sizeof c.tcs_listen) return fail(e, l.n, "tcs_listen: '%s' is too long", l.words[1]);
            std::snprintf(c.tcs_listen, sizeof c.tcs_listen, "%s", l.words[1]);
            return true;
        }
        case ConfigKey::TcsAllow: {
            if (!wantCount(l, 1, "CIDR,CIDR,...", e)) return false;
            char why[160] = {};
            if (l.check && !l.check->check(k, l.words[1], why, sizeof why)) return fail(e, l.n, "tcs_allow: %s", why);
            if (std::strlen(l.words[1]) >= sizeof c.tcs_allow) return fail(e, l.n, "tcs_allow: '%s' is too long", l.words[1]);
            std::snprintf(c.tcs_allow, sizeof c.tcs_allow, "%s", l.words[1]);
            return true;
        }
        case ConfigKey::LogDir: return wantCount(l, 1, "PATH", e) && path(l, l.file, c.log_dir, sizeof c.log_dir, e);
        case ConfigKey::LogMaxBytes:
            if (!wantCount(l, 1, "BYTES", e) || !integer(l, 1, 65536, 1000000000000LL, "bytes", v, e)) return false;
            c.log_max_bytes = static_cast<std::uint64_t>(v);
            return true;
        case ConfigKey::RtPriority:
            if (!wantCount(l, 1, "PRIORITY", e) || !integer(l, 1, 1, 98, "(SCHED_FIFO priority; 99 is the kernel's)", v, e)) return false;
            c.rt_priority = static_cast<int>(v);
            return true;
        case ConfigKey::RtCpu:
            if (!wantCount(l, 1, "CPU", e) || !integer(l, 1, -1, 1023, "(CPU number, -1: not pinned)", v, e)) return false;
            c.rt_cpu = static_cast<int>(v);
            return true;
        case ConfigKey::Sequence:
            if (!wantCount(l, 1, "SPEC", e)) return false;
            if (l.check && !l.check->check(k, l.words[1], nullptr, 0)) return fail(e, l.n, "bad sequence '%s'", l.words[1]);
            std::snprintf(c.sequence_text, sizeof c.sequence_text, "%s", l.words[1]);
            return true;
        case ConfigKey::Duration:
            if (!wantCount(l, 1, "S", e)) return false;
            if (!toDouble(l.words[1], c.duration_s) || !(c.duration_s > 0) || c.duration_s > 1e9)
                return fail(e, l.n, "duration is not a positive number: '%s'", l.words[1]);
            return true;
        default: return fail(e, l.n, "unknown config key '%s'", l.words[0]);
    }
}

bool distinctNodes(const MountKeys& c, int last, ConfigError& e) {
    // can0: the drives; can1: the encoders, the I/O node and the sensor node.
    std::uint8_t bus1[kin::kJackCount + 2];
    for (int i = 0; i < kin::kJacks; ++i) bus1[i] = c.nodes.encoder[i];
    bus1[kin::kJacks] = c.nodes.io;
    bus1[kin::kJacks + 1] = c.nodes.sensor;
    const auto key = [&](ConfigKey k) { return c.line[static_cast<int>(k)] ? c.line[static_cast<int>(k)] : last; };
    for (int i = 0; i < kin::kJacks; ++i)
        for (int j = i + 1; j < kin::kJacks; ++j)
            if (c.nodes.drive[i] == c.nodes.drive[j]) return fail(e, key(ConfigKey::DriveNodes), "drive_nodes: a node id is given twice on can0");
    for (int i = 0; i < kin::kJacks + 2; ++i)
        for (int j = i + 1; j < kin::kJacks + 2; ++j)
            if (bus1[i] == bus1[j]) {
                const ConfigKey k = j < kin::kJacks ? ConfigKey::EncoderNodes : j == kin::kJacks ? ConfigKey::IoNode : ConfigKey::SensorNode;
                return fail(e, key(k), "%s: node id used twice on can1 (encoder_nodes, io_node, sensor_node)", configKeyName(k));
            }
    if (!std::strcmp(c.can0, c.can1)) return fail(e, key(ConfigKey::Can1), "can0 and can1 name the same interface '%s'", c.can0);
    return true;
}

bool required(const MountKeys& c, int last, ConfigError& e) {
    for (ConfigKey k : {ConfigKey::SiteLat, ConfigKey::SiteLon, ConfigKey::SiteHeight, ConfigKey::GeometryFile})
        if (!c.line[static_cast<int>(k)]) return fail(e, last, "missing required key '%s'", configKeyName(k));
    for (int i = 0; i < kin::kJacks; ++i) {
        char jack[8];
        std::snprintf(jack, sizeof jack, "%d", i + 1);
        if (!c.main_line[static_cast<std::size_t>(i)]) return fail(e, last, "missing required key 'main_encoder %s'", jack);
        if (!c.aux_line[static_cast<std::size_t>(i)]) return fail(e, last, "missing required key 'aux_encoder %s'", jack);
    }
    return true;
}

}  // namespace

const char* configKeyName(ConfigKey k) {
    const int i = static_cast<int>(k);
    return i >= 0 && i < kConfigKeys ? kKeyNames[i] : "?";
}

bool parseMountKeys(const char* file, const char* text, std::size_t size, MountKeys& out, ConfigError& err, KeyCheck* check) {
    err = ConfigError();
    textio::TextError te;
    if (!textio::checkText(text, size, kConfigMaxBytes, kConfigMaxLine, te)) return fail(err, te.line, "%s", te.reason);
    MountKeys c;  // defaults; out is replaced only when the whole file is good
    std::snprintf(c.file, sizeof c.file, "%s", file);
    textio::LineCursor cur(text, size);
    const char* t = nullptr;
    std::size_t n = 0;
    while (cur.next(t, n)) {
        char buf[kConfigMaxLine + 1];
        std::memcpy(buf, t, n);
        buf[n] = '\0';
        if (char* hash = std::strchr(buf, '#')) *hash = '\0';
        Line l{c.file, cur.line(), {}, 0, check};
        for (char* w = std::strtok(buf, " \t\r"); w; w = std::strtok(nullptr, " \t\r")) {
            if (l.count == 8) return fail(err, l.n, "too many values on one line");
            l.words[l.count++] = w;
        }
        if (l.count == 0) continue;
        int k = 0;
        while (k < kConfigKeys && std::strcmp(kKeyNames[k], l.words[0])) ++k;
        if (k == kConfigKeys) return fail(err, l.n, "unknown config key '%s'", l.words[0]);
        const ConfigKey key = static_cast<ConfigKey>(k);
        const bool per_jack = key == ConfigKey::MainEncoder || key == ConfigKey::AuxEncoder;
        if (!per_jack && c.line[k]) {
            char first[16];
            std::snprintf(first, sizeof first, "%d", c.line[k]);
            return fail(err, l.n, "duplicate key '%s' (first on line %s)", l.words[0], first);
        }
        if (!apply(l, key, c, err)) return false;
        if (!c.line[k]) c.line[k] = l.n;
    }
    const int last = textio::wholeFileLine(text, size);
    if (!required(c, last, err) || !distinctNodes(c, last, err)) return false;
    out = c;
    return true;
}

bool readBoundedFile(const char* path, char* buf, std::size_t cap, std::size_t& size, char* why, std::size_t why_cap) {
    hal::RegularFile f;
    char r[hal::kFileReasonBytes] = {};
    if (!f.open(path, cap, r) || !f.readAll(buf, r)) {
        std::snprintf(why, why_cap, "%s: %s", path, r);
        return false;
    }
    size = f.size();
    f.close();
    return true;
}

void configErrorText(const char* path, const ConfigError& e, char* why, std::size_t why_cap) {
    if (e.line == 0) std::snprintf(why, why_cap, "%s", e.reason);
    else std::snprintf(why, why_cap, "%s:%d: %s", path, e.line, e.reason);
}

bool readKeysGeometry(const MountKeys& keys, char* buf, std::size_t cap, kin::GeometryParams& g, char* why,
                      std::size_t why_cap) {
    std::size_t size = 0;
    char r[sizeof ConfigError::reason + kConfigPathBytes];
    if (!readBoundedFile(keys.geometry_file, buf, cap, size, r, sizeof r)) {
        std::snprintf(why, why_cap, "geometry_file (%s:%d): %s", keys.file, keys.line[static_cast<int>(ConfigKey::GeometryFile)], r);
        return false;
    }
    kin::ParseError ge;
    if (!kin::parseGeometry(buf, size, g, ge)) {
        std::snprintf(why, why_cap, "%s:%d: %s", keys.geometry_file, ge.line, ge.reason);
        return false;
    }
    return true;
}

const char* keySource(const MountKeys& keys, ConfigKey k, char* buf, std::size_t cap) {
    const int line = keys.line[static_cast<int>(k)];
    if (line) std::snprintf(buf, cap, "%s:%d", keys.file, line);
    else std::snprintf(buf, cap, "default");
    return buf;
}

bool readMountKeys(const char* path, char* buf, std::size_t cap, MountKeys& cfg, ConfigError& err, KeyCheck* check) {
    err = ConfigError();
    std::size_t size = 0;
    char why[sizeof err.reason];
    if (!readBoundedFile(path, buf, cap < kConfigMaxBytes ? cap : kConfigMaxBytes, size, why, sizeof why)) {
        err.line = 0;
        std::snprintf(err.reason, sizeof err.reason, "%s", why);
        return false;
    }
    return parseMountKeys(path, buf, size, cfg, err, check);
}

hal::EncoderScale encoderScale(const EncoderCalibration& c, std::int64_t max_count) {
    const double mpc = static_cast<double>(c.direction) * c.resolution_nm * 1e-9;
    return hal::EncoderScale{mpc, c.ref_length_m - static_cast<double>(c.ref_count) * mpc, 0, max_count};
}

bool mountLimits(const MountKeys& c, const kin::GeometryParams& g, MountLimits& out, ConfigError& err) {
    const auto lineOf = [&](ConfigKey k) { return c.line[static_cast<int>(k)]; };
    MountLimits s;
    s.leg_min_m = g.leg_min_m;
    s.leg_max_m = g.leg_max_m;
    s.ujoint_max_deg = g.ujoint_max_deg;
    char a[48], b[48];
    if (lineOf(ConfigKey::LegRange)) {
        if (c.leg_min_m < g.leg_min_m || c.leg_max_m > g.leg_max_m) {
            textio::format(a, sizeof a, "%.4f..%.4f", c.leg_min_m, c.leg_max_m);
            textio::format(b, sizeof b, "%.4f..%.4f", g.leg_min_m, g.leg_max_m);
            return fail(err, lineOf(ConfigKey::LegRange), "leg_range_m %s m is outside the geometry's travel %s m", a, b);
        }
        if (c.leg_min_m > g.stow_length_m + 1e-9) {
            textio::format(a, sizeof a, "%.4f", c.leg_min_m);
            textio::format(b, sizeof b, "%.4f", g.stow_length_m);
            return fail(err, lineOf(ConfigKey::LegRange), "leg_range_m: MIN %s m is above the stow length %s m (stow unreachable)", a, b);
        }
        s.leg_min_m = c.leg_min_m;
        s.leg_max_m = c.leg_max_m;
    }
    if (lineOf(ConfigKey::UjointMax)) {
        if (c.ujoint_max_deg > g.ujoint_max_deg) {
            textio::format(a, sizeof a, "%g", c.ujoint_max_deg);
            textio::format(b, sizeof b, "%g", g.ujoint_max_deg);
            return fail(err, lineOf(ConfigKey::UjointMax), "ujoint_max_deg %s is beyond the geometry's u-joint limit %s deg", a, b);
        }
        s.ujoint_max_deg = c.ujoint_max_deg;
    }
    const std::int64_t main_max = kMainMaxCount;
    const std::int64_t aux_max = kAuxMaxCount;
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        s.main[k] = encoderScale(c.main_enc[k], main_max);
        s.aux[k] = encoderScale(c.aux_enc[k], aux_max);
        // The whole travel (with 1 mm beyond each end) must lie inside each encoder's count range.
        for (int aux = 0; aux < 2; ++aux) {
            const hal::EncoderScale& sc = aux ? s.aux[k] : s.main[k];
            if (sc.saturates(g.leg_min_m - 0.001) || sc.saturates(g.leg_max_m + 0.001)) {
                std::snprintf(a, sizeof a, "%d", i + 1);
                textio::format(b, sizeof b, "%.3f..%.3f", g.leg_min_m, g.leg_max_m);
                return fail(err, aux ? c.aux_line[k] : c.main_line[k], "%s %s: the travel %s m falls outside the encoder's count range",
                            aux ? "aux_encoder" : "main_encoder", a, b);
            }
        }
    }
    out = s;
    return true;
}

}  // namespace fw
