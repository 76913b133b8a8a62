// The ACU's part of the mount configuration (firmware/mount_config.hpp): the shared parser with the
// ACU's checks of the values only it reads, and the controller set-up.
#include "firmware/mount_config.hpp"

#include <cstdio>
#include <cstring>

#include "firmware/tcs/tcs_server.hpp"

namespace fw {
namespace {

// The sequence's steps and the TCS allowlist, checked where they stand in the file.
struct AcuKeyCheck final : KeyCheck {
    bool check(ConfigKey k, const char* value, char* why, std::size_t cap) override {
        if (k == ConfigKey::Sequence) {
            AcuSequence s;
            return s.parse(value);
        }
        if (k == ConfigKey::TcsAllow) {
            tcs::Allowlist al;
            char r[tcs::kMaxReason] = {};
            if (al.parse(value, r)) return true;
            std::snprintf(why, cap, "%s", r);
            return false;
        }
        return true;
    }
};

bool finish(bool ok, const MountKeys& keys, MountConfig& out) {
    if (!ok) return false;
    MountConfig c;
    static_cast<MountKeys&>(c) = keys;
    if (keys.sequence_text[0]) (void)c.sequence.parse(keys.sequence_text);  // checked by AcuKeyCheck
    out = c;
    return true;
}

}  // namespace

bool parseMountConfig(const char* file, const char* text, std::size_t size, MountConfig& cfg, ConfigError& err) {
    AcuKeyCheck check;
    MountKeys keys;
    return finish(parseMountKeys(file, text, size, keys, err, &check), keys, cfg);
}

bool readMountConfig(const char* path, char* buf, std::size_t cap, MountConfig& cfg, ConfigError& err) {
    AcuKeyCheck check;
    MountKeys keys;
    return finish(readMountKeys(path, buf, cap, keys, err, &check), keys, cfg);
}

bool mountSetup(const MountConfig& c, const kin::GeometryParams& g, MountSetup& out, ConfigError& err) {
    const auto lineOf = [&](ConfigKey k) { return c.line[static_cast<int>(k)]; };
    MountSetup s;
    s.geometry = g;
    MountLimits m;
    if (!fw::mountLimits(c, g, m, err)) return false;
    s.geometry.leg_min_m = m.leg_min_m;
    s.geometry.leg_max_m = m.leg_max_m;
    s.geometry.ujoint_max_deg = m.ujoint_max_deg;
    s.network.main_scale = m.main;
    s.network.aux_scale = m.aux;
    s.aux_scale = m.aux;
    s.servo.main_scale = m.main;
    for (std::size_t i = 0; i < kin::kJackCount; ++i) {
        s.network.nodes.drive[i] = c.nodes.drive[i];
        s.network.nodes.encoder[i] = c.nodes.encoder[i];
    }
    s.network.nodes.io = c.nodes.io;
    s.network.nodes.sensor = c.nodes.sensor;
    s.servo.has_default_weather = lineOf(ConfigKey::WeatherTemp) || lineOf(ConfigKey::WeatherPressure) || lineOf(ConfigKey::WeatherHumidity);
    s.servo.default_weather.temp_c = c.weather_temp_c;
    s.servo.default_weather.pressure_hpa = c.weather_pressure_hpa;
    s.servo.default_weather.humidity_pct = c.weather_humidity_pct;
    s.modes.el_min = c.el_min_deg * kin::kDeg;
    s.modes.hexpol_max = c.hexpol_max_deg * kin::kDeg;
    s.modes.leg_speed_mps = c.leg_speed_mps;
    s.modes.leg_accel_mps2 = c.leg_accel_mps2;
    s.safety.el_min_rad = c.el_min_deg * kin::kDeg;
    s.safety.el_soft_rad = (c.el_min_deg + 0.5) * kin::kDeg;
    s.safety.hexpol_max_rad = c.hexpol_max_deg * kin::kDeg;
    s.safety.hexpol_soft_rad = (c.hexpol_max_deg > 0.5 ? c.hexpol_max_deg - 0.5 : 0.0) * kin::kDeg;
    s.safety.ujoint_max_rad = s.geometry.ujoint_max_deg * kin::kDeg;
    s.safety.ujoint_soft_rad = (s.geometry.ujoint_max_deg > 2.0 ? s.geometry.ujoint_max_deg - 2.0 : 0.0) * kin::kDeg;
    s.safety.leg_min_m = s.geometry.leg_min_m;
    s.safety.leg_max_m = s.geometry.leg_max_m;
    s.site = kin::Site{c.site_lat_deg * kin::kDeg, c.site_lon_deg * kin::kDeg, c.site_height_m};
    out = s;
    return true;
}

bool loadMount(const char* path, char* cfg_buf, char* geom_buf, std::size_t geom_cap, MountConfig& cfg,
               kin::GeometryParams& geometry, MountSetup& setup, char* why, std::size_t why_cap) {
    ConfigError e;
    if (!readMountConfig(path, cfg_buf, kConfigMaxBytes, cfg, e)) {
        configErrorText(path, e, why, why_cap);
        return false;
    }
    if (!readKeysGeometry(cfg, geom_buf, geom_cap, geometry, why, why_cap)) return false;
    if (!mountSetup(cfg, geometry, setup, e)) {
        std::snprintf(why, why_cap, "%s:%d: %s", path, e.line, e.reason);
        return false;
    }
    return true;
}

}  // namespace fw
