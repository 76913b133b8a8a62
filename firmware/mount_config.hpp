// fw::MountConfig: the one configuration of a mount (docs/configuration.md): site, CAN interfaces and
// node ids, geometry file, per-jack encoder calibration, soft limits, correction set and set directory,
// IERS file, TCS listen address and allowlist, log directory, real-time settings; its parser (every
// value range-checked, errors FILE:LINE) and the controller set-up derived from it (fw::MountSetup).
// No heap: fixed-size fields, the caller's text buffer.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "firmware/acu.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "firmware/modes.hpp"
#include "firmware/servo.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/sky.hpp"
#include "safety/types.hpp"

namespace fw {

// The bounded reader's limits for a configuration file.
constexpr std::size_t kConfigMaxBytes = 65536;
constexpr std::size_t kConfigMaxLine = 255;
constexpr std::size_t kConfigPathBytes = 256;
// Geometry files and correction sets read by the target (below the parsers' own caps: the buffers are
// static and locked in memory with the rest of the program).
constexpr std::size_t kTargetGeometryMaxBytes = 65536;
constexpr std::size_t kTargetSetMaxBytes = 4u << 20;  // 4 MiB: the full-size IT at %.17g is about 1.5 MB
// IERS files (finals2000A.all is about 3.5 MB).
constexpr std::size_t kIersMaxBytes = 16u << 20;

// One encoder's calibration: length = ref_length_m + direction * (count - ref_count) * resolution.
struct EncoderCalibration {
    double ref_length_m = 0;
    std::int64_t ref_count = 0;
    int direction = 1;           // +1: counts grow with length, -1: they fall
    double resolution_nm = 0;    // jack length per count (nm)
};

// Every key of the file (the order of docs/configuration.md and of --check-config).
enum class ConfigKey : int {
    SiteLat, SiteLon, SiteHeight, WeatherTemp, WeatherPressure, WeatherHumidity,
    Can0, Can1, DriveNodes, EncoderNodes, IoNode, SensorNode,
    GeometryFile, MainEncoder, AuxEncoder,
    ElMin, HexpolMax, LegRange, LegSpeed, LegAccel, UjointMax,
    CorrectionsFile, SetDir, IersFile,
    TcsListen, TcsAllow, LogDir, LogMaxBytes, RtPriority, RtCpu,
    Sequence, Duration,
    Count
};
constexpr int kConfigKeys = static_cast<int>(ConfigKey::Count);
const char* configKeyName(ConfigKey k);

struct MountConfig {
    char file[kConfigPathBytes] = {};  // the configuration's own path (files it names are relative to its folder)
    // Site: geodetic latitude and longitude (east positive), height above the WGS84 ellipsoid.
    double site_lat_deg = 0, site_lon_deg = 0, site_height_m = 0;
    // Weather used for refraction while the weather node gives no reading.
    double weather_temp_c = 5.0, weather_pressure_hpa = 680.0, weather_humidity_pct = 40.0;
    char can0[16] = "can0", can1[16] = "can1";
    canopen::NodeIds nodes;
    char geometry_file[kConfigPathBytes] = {};
    std::array<EncoderCalibration, kin::kJackCount> main_enc{}, aux_enc{};
    // Soft limits.
    double el_min_deg = 30.0, hexpol_max_deg = 30.0;
    double leg_min_m = 2.8, leg_max_m = 6.2;
    double leg_speed_mps = 0.018, leg_accel_mps2 = 0.040;
    double ujoint_max_deg = 52.0;
    char corrections_file[kConfigPathBytes] = {};  // empty: none at boot
    char set_dir[kConfigPathBytes] = {};           // CORR LOAD's directory; empty: CORR LOAD refused
    char iers_file[kConfigPathBytes] = {};         // empty: none (DUT1 0)
    char tcs_listen[32] = "127.0.0.1:7700";        // A.B.C.D:PORT or "off"
    char tcs_allow[200] = "127.0.0.0/8";
    char log_dir[kConfigPathBytes] = {};           // also the state (the active set's path); empty: none
    std::uint64_t log_max_bytes = 100000000;       // bytes, per log file before rotation
    int rt_priority = 80;                          // SCHED_FIFO priority of the loop
    int rt_cpu = -1;                               // CPU the loop is pinned to; -1: not pinned
    AcuSequence sequence;
    double duration_s = 0;                         // 0: until stopped
    // Where each key came from: its line in the file, 0 = default. Per-jack keys: the line of jack 1's.
    int line[kConfigKeys] = {};
    std::array<int, kin::kJackCount> main_line{}, aux_line{};
};

struct ConfigError {
    int line = 0;  // 0: the file itself (cannot be read); whole-file errors (a missing key) name the last line
    char reason[200] = {};
};

// Parses `size` bytes of `file`'s text into cfg (defaults for keys not given); false with the line and
// the reason: unknown or duplicate keys, wrong field counts, non-numbers, NaN, values out of range,
// missing required keys (site, geometry_file, both encoders of every jack). Paths named in the file
// are made relative to the file's folder.
bool parseMountConfig(const char* file, const char* text, std::size_t size, MountConfig& cfg, ConfigError& err);
// Reads `path` with the bounded reader (regular file, at most kConfigMaxBytes) into buf (at least
// kConfigMaxBytes) and parses it.
bool readMountConfig(const char* path, char* buf, std::size_t cap, MountConfig& cfg, ConfigError& err);

// A named file read through the bounded reader into buf (cap bytes); false with "PATH: reason".
bool readBoundedFile(const char* path, char* buf, std::size_t cap, std::size_t& size, char* why, std::size_t why_cap);

// The encoder scale of a calibration over a device range [0, max_count].
hal::EncoderScale encoderScale(const EncoderCalibration& c, std::int64_t max_count);

// What the configuration hands the controller.
struct MountSetup {
    kin::GeometryParams geometry = kin::kDefaultGeometry;  // the controller's (leg range = the soft limits)
    canopen::NetworkParams network;                        // node ids, encoder scales
    ServoConfig servo;                                     // main encoder scales, default weather
    ModeLimits modes;
    safety::Limits safety;
    std::array<hal::EncoderScale, kin::kJackCount> aux_scale{};
    kin::Site site = kin::kMaunaLoa;
    MountSetup() { aux_scale.fill(hal::auxEncoderScale()); }
};

// The set-up from a parsed configuration and its geometry (as parsed from geometry_file); false with
// the reason when a soft limit lies outside what the geometry allows (line of the key in err).
bool mountSetup(const MountConfig& cfg, const kin::GeometryParams& geometry, MountSetup& out, ConfigError& err);

// The whole mount of a configuration file: the file (cfg_buf, kConfigMaxBytes), the geometry file it
// names (geom_buf, geom_cap bytes; parsed and built), the set-up. False with "FILE:LINE: reason" (the
// configuration's or the geometry file's; line 0: the file itself) in why.
bool loadMount(const char* path, char* cfg_buf, char* geom_buf, std::size_t geom_cap, MountConfig& cfg,
               kin::GeometryParams& geometry, MountSetup& setup, char* why, std::size_t why_cap);

}  // namespace fw
