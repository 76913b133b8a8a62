// fw::MountKeys: every key's value of the one mount configuration file (docs/configuration.md) and its
// parser (firmware/mount_config.cpp), shared by hexacu and hexhpc: the bounded reader, the key table,
// the range checks, errors FILE:LINE. It includes no ACU code (scripts/check_includes.sh, the HPC's
// rule): what only the ACU can check (the sequence's steps, the TCS allowlist) it hands to a caller's
// KeyCheck. The ACU's configuration and set-up built on it: firmware/mount_config.hpp.
// No heap: fixed-size fields, the caller's text buffer.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "hal/encoder.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/types.hpp"

namespace fw {

// The bounded reader's limits for a configuration file.
constexpr std::size_t kConfigMaxBytes = 65536;
constexpr std::size_t kConfigMaxLine = 255;
constexpr std::size_t kConfigPathBytes = 256;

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

// The node ids of the mount (the defaults are the bus plan of docs/can.md).
struct MountNodes {
    std::uint8_t drive[kin::kJackCount] = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06};    // can0, jacks 1..6
    std::uint8_t encoder[kin::kJackCount] = {0x11, 0x12, 0x13, 0x14, 0x15, 0x16};  // aux encoders, can1
    std::uint8_t io = 0x20, sensor = 0x21;                                          // can1
};

struct MountKeys {
    char file[kConfigPathBytes] = {};  // the configuration's own path (files it names are relative to its folder)
    // Site: geodetic latitude and longitude (east positive), height above the WGS84 ellipsoid.
    double site_lat_deg = 0, site_lon_deg = 0, site_height_m = 0;
    // Weather used for refraction while the weather node gives no reading.
    double weather_temp_c = 5.0, weather_pressure_hpa = 680.0, weather_humidity_pct = 40.0;
    char can0[16] = "can0", can1[16] = "can1";
    MountNodes nodes;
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
    char sequence_text[kConfigMaxLine + 1] = {};   // as written; the ACU parses it (fw::AcuSequence)
    double duration_s = 0;                         // 0: until stopped
    // Where each key came from: its line in the file, 0 = default. Per-jack keys: the line of jack 1's.
    int line[kConfigKeys] = {};
    std::array<int, kin::kJackCount> main_line{}, aux_line{};
};

struct ConfigError {
    int line = 0;  // 0: the file itself (cannot be read); whole-file errors (a missing key) name the last line
    char reason[200] = {};
};

// The check of a value only a caller can judge (the ACU: Sequence, TcsAllow), called for each such
// line in file order, before the next line is read: false with the reason (the line is the key's).
// nullptr: those values are kept as text, unchecked (hexhpc: they are the ACU's alone).
struct KeyCheck {
    virtual bool check(ConfigKey k, const char* value, char* why, std::size_t cap) = 0;

protected:
    ~KeyCheck() = default;
};

// Parses `size` bytes of `file`'s text into keys (defaults for keys not given); false with the line
// and the reason: unknown or duplicate keys, wrong field counts, non-numbers, NaN, values out of
// range, missing required keys (site, geometry_file, both encoders of every jack). Paths named in the
// file are made relative to the file's folder. keys is replaced only when the whole file is good.
bool parseMountKeys(const char* file, const char* text, std::size_t size, MountKeys& keys, ConfigError& err,
                    KeyCheck* check = nullptr);
// Reads `path` with the bounded reader (regular file, at most kConfigMaxBytes) into buf (cap bytes,
// at least kConfigMaxBytes) and parses it.
bool readMountKeys(const char* path, char* buf, std::size_t cap, MountKeys& keys, ConfigError& err,
                   KeyCheck* check = nullptr);

// A named file read through the bounded reader into buf (cap bytes); false with "PATH: reason".
bool readBoundedFile(const char* path, char* buf, std::size_t cap, std::size_t& size, char* why, std::size_t why_cap);

// A configuration error as one line: "PATH:LINE: reason", the reason alone for line 0 (the file itself).
void configErrorText(const char* path, const ConfigError& e, char* why, std::size_t why_cap);
// The geometry file the keys name, read through the bounded reader into buf (cap bytes) and parsed
// into g; false with "GEOMETRY_FILE:LINE: reason", or "geometry_file (CONFIG:LINE): reason" when it
// cannot be read.
bool readKeysGeometry(const MountKeys& keys, char* buf, std::size_t cap, kin::GeometryParams& g, char* why,
                      std::size_t why_cap);
// Where key k's value came from: "FILE:LINE", or "default" (--check-config); buf, returned.
const char* keySource(const MountKeys& keys, ConfigKey k, char* buf, std::size_t cap);

// The encoder scale of a calibration over a device range [0, max_count].
hal::EncoderScale encoderScale(const EncoderCalibration& c, std::int64_t max_count);
// The count ranges of the main (25 bit) and aux (24 bit) encoders.
constexpr std::int64_t kMainMaxCount = hal::kMainCountsPerTurn * hal::kMainTurns - 1;
constexpr std::int64_t kAuxMaxCount = hal::kAuxCountsPerTurn * hal::kAuxTurns - 1;

// What both levels enforce of the keys on the mount's geometry (as parsed from geometry_file): the
// travel (leg_range_m within the geometry's, MIN not above its stow length; without the key the
// geometry's), the u-joint limit (ujoint_max_deg not beyond the geometry's; without it the
// geometry's), and each encoder's scale, the whole travel 1 mm beyond each end inside its count range.
struct MountLimits {
    double leg_min_m = 0, leg_max_m = 0, ujoint_max_deg = 0;
    std::array<hal::EncoderScale, kin::kJackCount> main{}, aux{};
};
// False with the key's line and the reason when the geometry does not allow a key's value.
bool mountLimits(const MountKeys& keys, const kin::GeometryParams& geometry, MountLimits& out, ConfigError& err);

}  // namespace fw
