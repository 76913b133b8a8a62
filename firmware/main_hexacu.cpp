// The target binary: `hexacu [--config FILE] [--bus CAN0,CAN1] [--sequence preset:AZ:EL:HP,stow]
// [--duration S] [--listen ADDR:PORT|off] [--allow CIDR,...] [--rt-priority N] [--rt-cpu N] [--hpc on|off]
// [--log-dir DIR [--log-max-bytes N] [--log-files N]] [--iers FILE]`
// or `hexacu --check-config FILE`. Its board:
// two SocketCAN buses and the POSIX clock handed to fw::AcuProgram (the CANopen network, the controller,
// the TCS interface, the lifecycle on absolute 5 ms deadlines with the allocation trap armed;
// docs/architecture.md), running the mount of the configuration (docs/configuration.md: geometry,
// encoder calibration, limits, node ids, site, the correction set, CORR LOAD's set directory, the
// IERS file, the log directory, the loop's priority and CPU) or the
// built-in one without it. Options given on the command line override the configuration's values.
// It links the loop libraries only: the same loop against simulated nodes is `hexsim rt-check`.
// Exit: 0 done (or a valid configuration with --check-config), 2 bad usage / bad configuration / cannot
// listen, 4 boot failed (a node lost while running ends nothing: docs/can.md, "Ride-through"), 5 a CAN
// interface of that name does not exist (yet).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "firmware/acu_program.hpp"
#include "firmware/mount_config.hpp"
#include "firmware/iers_file.hpp"
#include "hal/text_file.hpp"
#include "textio/text_check.hpp"
#include "textio/number.hpp"
#include "hal/posix_clock.hpp"
#include "hal/socketcan.hpp"
#include "hal/text_file.hpp"

namespace {

const char* const kUsage =
    "usage: hexacu [--config FILE] [--bus CAN0,CAN1] [--sequence preset:AZ:EL:HP,stow] [--duration S]\n"
    "              [--listen ADDR:PORT|off] [--allow CIDR,...] [--rt-priority N] [--rt-cpu N] [--hpc on|off]\n"
    "              [--log-dir DIR [--log-max-bytes N] [--log-files N]] [--iers FILE]\n"
    "       hexacu --check-config FILE\n"
    "       hexacu --help\n"
    "  --config FILE        the mount configuration (docs/configuration.md): site, CAN interfaces and node\n"
    "                       ids, geometry file, encoder calibration, soft limits, correction set and set\n"
    "                       directory, IERS file, TCS listen address and allowlist, log directory, RT\n"
    "  --check-config FILE  print the effective configuration (each value with its unit and file:LINE or\n"
    "                       default), check every file it names; exit 0 valid, 2 not; no bus is opened\n"
    "  --bus CAN0,CAN1      the two SocketCAN interfaces (default: the configuration's can0, can1;\n"
    "                       required without --config)\n"
    "  --sequence LIST      commands run before the TCS takes over (preset:AZ:EL:HP, stow, ...)\n"
    "  --duration S         stop after S seconds (default: until SIGTERM or SIGINT)\n"
    "  --listen ADDR:PORT   the TCS interface (default: the configuration's tcs_listen, else\n"
    "                       127.0.0.1:7700); off: none\n"
    "  --allow CIDR,...     clients allowed on the TCS (default: tcs_allow, else 127.0.0.0/8)\n"
    "  --rt-priority N      SCHED_FIFO priority of the loop thread, 1..98 (default: rt_priority, else 80)\n"
    "  --rt-cpu N           CPU of the loop thread (default: rt_cpu, else the last CPU)\n"
    "  --hpc on|off         off: no independent safety level (hexhpc) on the bus; the drives are then\n"
    "                       enabled without it (default on)\n"
    "  --log-dir DIR        events.log and telemetry.log there, rotated (default: log_dir; none: no files)\n"
    "  --log-max-bytes N    bytes per log file before rotation (default: log_max_bytes, else 16777216)\n"
    "  --log-files N        files kept per log (default 4)\n"
    "  --iers FILE          IERS finals2000A: DUT1 and polar motion (default: iers_file; none: DUT1 0,\n"
    "                       a warning; docs/time.md)\n"
    "  -h, --help           this text\n"
    "The same loop against simulated nodes: hexsim rt-check (hexsim rt-check --help).\n";

// Bad input: one line on stderr, exit 2 (-h / --help prints kUsage on stdout, exit 0).
int usage(const char* fmt, const char* what = "") {
    std::fprintf(stderr, "hexacu: ");
    textio::print(stderr, fmt, what);
    std::fprintf(stderr, " (usage: hexacu --help)\n");
    return 2;
}

// The configuration and its geometry file are read once, before the loop, through the bounded reader.
char g_config_text[fw::kConfigMaxBytes];
char g_geometry_text[fw::kTargetGeometryMaxBytes];
fw::MountConfig g_cfg;
kin::GeometryParams g_geometry = kin::kDefaultGeometry;
fw::MountSetup g_setup;

struct Args {
    const char* bus = nullptr;
    const char* config = nullptr;
    bool hpc = true;  // hexhpc on can1 gates the drives (docs/safety.md, "Two levels")
    bool check = false;
    const char* iers = nullptr;
    fw::AcuProgramOptions opt;
    bool have_sequence = false, have_duration = false, have_rt_priority = false, have_rt_cpu = false, have_log_max = false;
};

// A whole positive number of at most max: false otherwise.
bool parseCount(const char* v, unsigned long long max, unsigned long long& out) {
    char* end = nullptr;
    if (!*v || *v == '-' || *v == '+') return false;
    out = std::strtoull(v, &end, 10);
    return *end == '\0' && out >= 1 && out <= max;
}

// Options; 0, -1 after --help, or the exit code of a bad one (after its message).
int parseArgs(int argc, char** argv, Args& a) {
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (!std::strcmp(o, "-h") || !std::strcmp(o, "--help")) {
            std::fputs(kUsage, stdout);
            return -1;
        }
        bool known = false;
        for (const char* k : {"--bus", "--config", "--check-config", "--sequence", "--listen", "--allow", "--duration",
                              "--rt-check", "--start", "--rt-priority", "--rt-cpu", "--hpc", "--log-dir", "--log-max-bytes",
                              "--log-files", "--iers"})
            known = known || !std::strcmp(o, k);
        if (!known) return usage("unknown option '%s'", o);
        if (i + 1 >= argc) return usage("option needs a value: %s", o);
        const char* v = argv[++i];
        if (!std::strcmp(o, "--bus")) a.bus = v;
        else if (!std::strcmp(o, "--hpc")) {
            if (std::strcmp(v, "on") && std::strcmp(v, "off")) return usage("--hpc is on or off, got '%s'", v);
            a.hpc = !std::strcmp(v, "on");
        }
        else if (!std::strcmp(o, "--config") || !std::strcmp(o, "--check-config")) {
            if (a.config) return usage("one configuration only: '%s'", v);
            a.config = v;
            a.check = o[2] == 'c' && o[3] == 'h';
        } else if (!std::strcmp(o, "--sequence")) {
            if (!a.opt.sequence.parse(v)) return usage("bad --sequence '%s'", v);
            a.have_sequence = true;
        } else if (!std::strcmp(o, "--listen") || !std::strcmp(o, "--allow")) {
            const char*& dst = o[2] == 'l' ? a.opt.listen : a.opt.allow;
            if (dst) return usage("repeated option '%s'", o);
            dst = v;
        } else if (!std::strcmp(o, "--duration")) {
            if (!textio::parseDouble(v, a.opt.duration_s) || !(a.opt.duration_s > 0)) return usage("--duration is not a positive number: '%s'", v);
            a.have_duration = true;
        } else if (!std::strcmp(o, "--rt-priority") || !std::strcmp(o, "--rt-cpu")) {
            char why[200], msg[240];
            const bool ok = !std::strcmp(o, "--rt-priority")
                                ? fw::parseRtPriority(v, a.opt.rt.priority, why, sizeof why)
                                : fw::parseRtCpu(v, a.opt.rt.cpu, why, sizeof why) &&
                                      fw::resolveLoopCpu(a.opt.rt, why, sizeof why) >= 0;
            std::snprintf(msg, sizeof msg, "%s: %s", o, why);
            if (!ok) return usage("%s", msg);
            (o[5] == 'p' ? a.have_rt_priority : a.have_rt_cpu) = true;
        } else if (!std::strcmp(o, "--log-dir")) a.opt.log.dir = v;
        else if (!std::strcmp(o, "--iers")) a.iers = v;
        else if (!std::strcmp(o, "--log-max-bytes") || !std::strcmp(o, "--log-files")) {
            unsigned long long n = 0;
            if (!parseCount(v, 1ull << 40, n)) return usage("%s is not a whole positive number", o);
            if (o[6] == 'm') {
                a.opt.log.max_bytes = n;
                a.have_log_max = true;
            }
            else a.opt.log.files = n > 1000 ? 1000 : static_cast<int>(n);
        } else if (!std::strcmp(o, "--rt-check") || !std::strcmp(o, "--start")) {
            return usage("%s runs on simulated nodes: it is `hexsim rt-check` now", o);
        }
    }
    if (!a.bus && !a.config) return usage("--bus CAN0,CAN1 is required%s (or --config FILE naming can0, can1)");
    return 0;
}

// The configuration, its geometry and set-up; the command line's values over the file's.
int readConfig(Args& a) {
    char why[800];
    if (!fw::loadMount(a.config, g_config_text, g_geometry_text, sizeof g_geometry_text, g_cfg, g_geometry, g_setup, why,
                       sizeof why)) {
        char msg[820];
        std::snprintf(msg, sizeof msg, "config %s", why);
        return usage("%s", msg);
    }
    if (!a.have_sequence) a.opt.sequence = g_cfg.sequence;
    if (!a.have_duration) a.opt.duration_s = g_cfg.duration_s;
    if (!a.opt.log.dir && g_cfg.log_dir[0]) a.opt.log.dir = g_cfg.log_dir;
    if (!a.have_log_max && g_cfg.line[static_cast<int>(fw::ConfigKey::LogMaxBytes)]) a.opt.log.max_bytes = g_cfg.log_max_bytes;
    if (!a.iers && g_cfg.iers_file[0]) a.iers = g_cfg.iers_file;
    if (!a.have_rt_priority) a.opt.rt.priority = g_cfg.rt_priority;
    if (!a.have_rt_cpu && g_cfg.rt_cpu >= 0) {
        a.opt.rt.cpu = g_cfg.rt_cpu;
        char why[200], msg[260];
        if (fw::resolveLoopCpu(a.opt.rt, why, sizeof why) < 0) {
            std::snprintf(msg, sizeof msg, "config rt_cpu: %s", why);
            return usage("%s", msg);
        }
    }
    if (!a.opt.listen) a.opt.listen = g_cfg.tcs_listen;
    if (!a.opt.allow && std::strcmp(a.opt.listen, "off")) a.opt.allow = g_cfg.tcs_allow;
    return 0;
}

fw::IersFile g_iers;  // the IERS file: read at boot, then by the log thread when it changes

// ---- --check-config ----------------------------------------------------------------------------

char* checkScratch();  // the set's text and the parsed set while checking (below)

void showNum(const fw::MountConfig& c, fw::ConfigKey k, double v, const char* unit) {
    char s[300];
    textio::print("  %-22s %-16.10g %-8s %s\n", fw::configKeyName(k), v, unit, fw::keySource(c, k, s, sizeof s));
}

void showText(const fw::MountConfig& c, fw::ConfigKey k, const char* v, const char* note = "") {
    char s[300];
    std::printf("  %-22s %-25s %s%s\n", fw::configKeyName(k), *v ? v : "(none)", fw::keySource(c, k, s, sizeof s), note);
}

void showSite(const fw::MountConfig& c) {
    std::printf("site\n");
    showNum(c, fw::ConfigKey::SiteLat, c.site_lat_deg, "deg");
    showNum(c, fw::ConfigKey::SiteLon, c.site_lon_deg, "deg");
    showNum(c, fw::ConfigKey::SiteHeight, c.site_height_m, "m");
    showNum(c, fw::ConfigKey::WeatherTemp, c.weather_temp_c, "C");
    showNum(c, fw::ConfigKey::WeatherPressure, c.weather_pressure_hpa, "hPa");
    showNum(c, fw::ConfigKey::WeatherHumidity, c.weather_humidity_pct, "%");
}

void showCan(const fw::MountConfig& c) {
    char s[300];
    std::printf("CAN\n");
    showText(c, fw::ConfigKey::Can0, c.can0);
    showText(c, fw::ConfigKey::Can1, c.can1);
    std::printf("  %-22s", "drive_nodes");
    for (std::uint8_t n : c.nodes.drive) std::printf(" 0x%02x", n);
    std::printf("  (can0, jacks 1..6) %s\n", fw::keySource(c, fw::ConfigKey::DriveNodes, s, sizeof s));
    std::printf("  %-22s", "encoder_nodes");
    for (std::uint8_t n : c.nodes.encoder) std::printf(" 0x%02x", n);
    std::printf("  (can1, jacks 1..6) %s\n", fw::keySource(c, fw::ConfigKey::EncoderNodes, s, sizeof s));
    std::printf("  %-22s 0x%02x (can1) %s\n", "io_node", c.nodes.io, fw::keySource(c, fw::ConfigKey::IoNode, s, sizeof s));
    std::printf("  %-22s 0x%02x (can1) %s\n", "sensor_node", c.nodes.sensor, fw::keySource(c, fw::ConfigKey::SensorNode, s, sizeof s));
}

void showGeometry(const fw::MountConfig& c) {
    char s[300];
    kin::Geometry g;
    (void)kin::buildGeometry(g_geometry, g);  // built once already by loadMount: cannot fail here
    std::printf("geometry\n");
    showText(c, fw::ConfigKey::GeometryFile, c.geometry_file, "  (checked: parsed and built)");
    double moved = 0;  // the largest distance of a lower joint from the built-in one
    for (int i = 0; i < kin::kJacks; ++i) {
        double d2 = 0;
        for (int k = 0; k < 3; ++k) {
            const double d = g_geometry.base[i][k] - kin::kDefaultGeometry.base[i][k];
            d2 += d * d;
        }
        if (d2 > moved * moved) moved = std::sqrt(d2);
    }
    textio::print("    C (%.6f, %.6f, %.6f) m; travel %.4f..%.4f m; stow %.4f m; u-joint limit %.2f deg;\n"
                "    neutral legs %.6f %.6f %.6f %.6f %.6f %.6f m; lower joints up to %.3f mm from the built-in\n",
                g.c.x(), g.c.y(), g.c.z(), g_geometry.leg_min_m, g_geometry.leg_max_m, g_geometry.stow_length_m,
                g_geometry.ujoint_max_deg, g.neutral_length[0], g.neutral_length[1], g.neutral_length[2],
                g.neutral_length[3], g.neutral_length[4], g.neutral_length[5], moved * 1e3);
    std::printf("encoder calibration (length = REF_LENGTH + DIRECTION * (count - REF_COUNT) * RESOLUTION)\n");
    for (int aux = 0; aux < 2; ++aux)
        for (int i = 0; i < kin::kJacks; ++i) {
            const std::size_t k = static_cast<std::size_t>(i);
            const fw::EncoderCalibration& e = aux ? c.aux_enc[k] : c.main_enc[k];
            textio::print("  %-12s %d  ref %.6f m at count %lld, direction %+d, %.4f nm/count  %s:%d\n",
                        aux ? "aux_encoder" : "main_encoder", i + 1, e.ref_length_m, static_cast<long long>(e.ref_count),
                        e.direction, e.resolution_nm, c.file, aux ? c.aux_line[k] : c.main_line[k]);
        }
    std::printf("soft limits\n");
    showNum(c, fw::ConfigKey::ElMin, c.el_min_deg, "deg");
    showNum(c, fw::ConfigKey::HexpolMax, c.hexpol_max_deg, "deg");
    textio::print("  %-22s %.4f..%.4f m     %s\n", "leg_range_m", g_setup.geometry.leg_min_m, g_setup.geometry.leg_max_m,
                c.line[static_cast<int>(fw::ConfigKey::LegRange)] ? fw::keySource(c, fw::ConfigKey::LegRange, s, sizeof s)
                                                                   : "default (the geometry's travel)");
    showNum(c, fw::ConfigKey::LegSpeed, c.leg_speed_mps, "m/s");
    showNum(c, fw::ConfigKey::LegAccel, c.leg_accel_mps2, "m/s^2");
    showNum(c, fw::ConfigKey::UjointMax, g_setup.geometry.ujoint_max_deg, "deg");
}

// The correction set: parsed as a boot would; 0 or 2 after its message.
int checkSet(const fw::MountConfig& c) {
    std::printf("corrections\n");
    if (!c.corrections_file[0]) {
        showText(c, fw::ConfigKey::CorrectionsFile, "", "  (none at boot: corrections off until CORR LOAD)");
    } else {
        std::size_t size = 0;
        char why[400];
        char* text = checkScratch();
        corr::CorrectionSet& set = *new (text + fw::kTargetSetMaxBytes) corr::CorrectionSet();
        if (!fw::readBoundedFile(c.corrections_file, text, fw::kTargetSetMaxBytes, size, why, sizeof why))
            return usage("config corrections_file: %s", why);
        corr::ParseError pe;
        if (!corr::parseCorrectionSet(text, size, set, pe)) {
            std::snprintf(why, sizeof why, "%s:%d: %s", c.corrections_file, pe.line, pe.reason);
            return usage("config %s", why);
        }
        char note[200];
        std::snprintf(note, sizeof note, "  (checked: label '%s', switches 0x%02x, %s)", set.label,
                      set.defaults.enabled & 0xFFu, set.defaults.mode == corr::Mode::Optical ? "optical" : "radio");
        showText(c, fw::ConfigKey::CorrectionsFile, c.corrections_file, note);
    }
    showText(c, fw::ConfigKey::SetDir, c.set_dir, c.set_dir[0] ? "" : "  (CORR LOAD refused)");
    return 0;
}

int checkIers(const fw::MountConfig& c) {
    std::printf("time\n");
    if (!c.iers_file[0]) {
        showText(c, fw::ConfigKey::IersFile, "", "  (none: DUT1 0, polar motion 0)");
        return 0;
    }
    // Parsed as the program reads it at boot (finals2000A, FILE:LINE errors); a file the configuration
    // names but that is not there is an error here (at run time: a warning, DUT1 0 until it appears).
    g_iers.setPath(c.iers_file);
    char msg[fw::EopTable::kErrorBytes + 40];
    const fw::IersFile::Poll p = g_iers.poll(msg);
    if (p != fw::IersFile::Poll::Loaded) {
        char line[sizeof msg + 40];
        std::snprintf(line, sizeof line, "config iers_file %s", msg);
        return usage("%s", line);
    }
    char note[sizeof msg + 40];
    std::snprintf(note, sizeof note, "  (checked: %s)", msg);
    showText(c, fw::ConfigKey::IersFile, c.iers_file, note);
    return 0;
}

void showRest(const fw::MountConfig& c) {
    char s[300];
    std::printf("TCS\n");
    showText(c, fw::ConfigKey::TcsListen, c.tcs_listen);
    showText(c, fw::ConfigKey::TcsAllow, c.tcs_allow);
    std::printf("logs and real time\n");
    showText(c, fw::ConfigKey::LogDir, c.log_dir, c.log_dir[0] ? "  (the active set's path: active_set in it)" : "  (the active set is not kept)");
    std::printf("  %-22s %-16llu %-8s %s\n", "log_max_bytes", static_cast<unsigned long long>(c.log_max_bytes), "bytes",
                fw::keySource(c, fw::ConfigKey::LogMaxBytes, s, sizeof s));
    std::printf("  %-22s %-16d %-8s %s\n", "rt_priority", c.rt_priority, "(FIFO)", fw::keySource(c, fw::ConfigKey::RtPriority, s, sizeof s));
    std::printf("  %-22s %-16d %-8s %s\n", "rt_cpu", c.rt_cpu, c.rt_cpu < 0 ? "(none)" : "(CPU)", fw::keySource(c, fw::ConfigKey::RtCpu, s, sizeof s));
    std::printf("run\n");
    std::printf("  %-22s %-16d %-8s %s\n", "sequence", c.sequence.count, "steps", fw::keySource(c, fw::ConfigKey::Sequence, s, sizeof s));
    showNum(c, fw::ConfigKey::Duration, c.duration_s, "s");
}

int checkConfig() {
    const fw::MountConfig& c = g_cfg;
    std::printf("hexacu: configuration %s\n", c.file);
    showSite(c);
    showCan(c);
    showGeometry(c);
    if (const int rc = checkSet(c)) return rc;
    if (const int rc = checkIers(c)) return rc;
    showRest(c);
    std::printf("hexacu: %s is valid\n", c.file);
    return 0;
}

// ---- the run ------------------------------------------------------------------------------------

// On a bus the ACU serves its TCS by default (docs/icd.md); "off" serves nothing.
int resolveListen(fw::AcuProgramOptions& o) {
    if (o.listen && !std::strcmp(o.listen, "off")) o.listen = nullptr;
    else if (!o.listen) o.listen = "127.0.0.1:7700";
    if (o.allow && !o.listen) return usage("--allow is for the TCS interface: give --listen ADDR:PORT too%s");
    return 0;
}

// The correction sets of a configured mount before the loop: the active set's state file in the log
// directory, the set it names or else the configured one; a bad set refuses the start.
int setupCorrections(fw::AcuProgram& acu) {
    char state[fw::kConfigPathBytes + 16] = {};
    if (g_cfg.log_dir[0]) std::snprintf(state, sizeof state, "%s/active_set", g_cfg.log_dir);
    char why[fw::kCorrPathBytes + 400];
    if (!acu.setupCorrections(g_cfg.set_dir, state, g_cfg.corrections_file, why, sizeof why)) {
        char msg[sizeof why + 40];
        std::snprintf(msg, sizeof msg, "correction set refused, not starting: %s", why);
        return usage("%s", msg);
    }
    return 0;
}

// The IERS file, read before the loop starts (a bad one: exit 2, naming FILE:LINE; a missing one: a
// warning, DUT1 0 until it appears), then re-read by the log thread when it changes.
int readIers(const char* path) {
    g_iers.setPath(path);
    char msg[fw::EopTable::kErrorBytes];
    switch (g_iers.poll(msg)) {
        case fw::IersFile::Poll::Failed: return usage("IERS file %s", msg);
        case fw::IersFile::Poll::Missing:
            std::fprintf(stderr, "hexacu: warning: IERS file %s (DUT1 0, no polar motion until it appears)\n", msg);
            return 0;
        case fw::IersFile::Poll::Loaded: std::printf("hexacu: IERS file %s\n", msg); return 0;
        case fw::IersFile::Poll::Unchanged: return 0;
    }
    return 0;
}

hal::PosixClock g_clock;
hal::MonotonicCpuTimer g_cpu;
hal::SocketCan g_can0, g_can1;
// Built once the configuration is known (placement, no heap): it holds the whole controller.
alignas(fw::AcuProgram) unsigned char g_acu_storage[sizeof(fw::AcuProgram)];
// --check-config never builds the program: its storage holds the set being checked (text, then the
// parsed set), instead of another 4 MB of static buffers locked in memory on every run.
static_assert(sizeof(g_acu_storage) >= fw::kTargetSetMaxBytes + sizeof(corr::CorrectionSet) + alignof(corr::CorrectionSet),
              "the program's storage holds a set's text and the set");
static_assert(fw::kTargetSetMaxBytes % alignof(corr::CorrectionSet) == 0, "the set after the text is aligned");
char* checkScratch() { return reinterpret_cast<char*>(g_acu_storage); }

}  // namespace

int main(int argc, char** argv) {
    Args a;
    int rc = parseArgs(argc, argv, a);
    if (rc < 0) return 0;  // --help
    if (rc == 0 && a.config) rc = readConfig(a);
    if (rc == 0 && !a.opt.log.dir && (a.opt.log.max_bytes != fw::LogSettings().max_bytes || a.opt.log.files != fw::LogSettings().files))
        rc = usage("--log-max-bytes and --log-files are for the log files: give --log-dir DIR too%s");
    if (rc != 0) return rc;
    if (a.check) return checkConfig();
    if (a.iers && (rc = readIers(a.iers)) != 0) return rc;
    rc = resolveListen(a.opt);
    if (rc != 0) return rc;
    char bus[40];
    if (!a.bus) std::snprintf(bus, sizeof bus, "%s,%s", g_cfg.can0, g_cfg.can1);
    fw::AcuProgram* acu = new (g_acu_storage) fw::AcuProgram(g_can0, g_can1, g_clock, g_cpu, g_setup);
    if (a.config && (rc = setupCorrections(*acu)) != 0) return rc;
    char why[256];
    if (!acu->openLogs(a.opt.log, why, sizeof why)) return usage("%s", why);
    if (a.iers) acu->setIers(&g_iers);
    // The port is bound before any bus is opened: clients wait in the backlog until the loop runs.
    if (a.opt.listen && !acu->listen(a.opt.listen, a.opt.allow, why, sizeof why)) return usage("%s", why);
    const hal::Status bs = hal::openBusPair(a.bus ? a.bus : bus, g_can0, g_can1, why, sizeof why);
    if (bs == hal::Status::NotReady) {  // not a usage error: the interface may come up later
        std::fprintf(stderr, "hexacu: %s (exit 5)\n", why);
        return 5;
    }
    if (bs != hal::Status::Ok) return usage("%s", why);
    if (!a.iers) std::fprintf(stderr, "hexacu: warning: no IERS file (--iers): DUT1 0 unless set over the TCS, no polar motion\n");
    acu->net().setHpcFitted(a.hpc);
    return acu->run(a.opt);
}
