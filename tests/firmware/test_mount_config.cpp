// The mount configuration's parser (fw::parseMountConfig, firmware/mount_config.*): every error class
// with its line, defaults and their source, paths relative to the file, the calibration's scales, the
// set-up's checks against the geometry, the bounded reader (regular files only, size cap).
#include <string>

#include "CppUTest/TestHarness.h"
#include "firmware/mount_config.hpp"

using namespace fw;

namespace {
// The required keys (lines 1..16) of a small valid file.
std::string minimal() {
    std::string t = "site_lat_deg 19.536\nsite_lon_deg -155.576\nsite_height_m 3396\ngeometry_file g.geometry\n";
    for (int j = 1; j <= 6; ++j) t += "main_encoder " + std::to_string(j) + " 2.8 437030 1 228.810333\n";
    for (int j = 1; j <= 6; ++j) t += "aux_encoder " + std::to_string(j) + " 2.8 327776 1 457.620665\n";
    return t;
}
bool parse(const std::string& text, MountConfig& c, ConfigError& e) {
    return parseMountConfig("etc/hexacu/mount.conf", text.data(), text.size(), c, e);
}
// The error of `text`: its line and reason as "LINE: reason".
std::string errorOf(const std::string& text) {
    static MountConfig c;  // a few kB: not on the test's stack
    ConfigError e;
    if (parse(text, c, e)) return "accepted";
    return std::to_string(e.line) + ": " + e.reason;
}
}  // namespace

TEST_GROUP(MountConfig) {
    MountConfig c;
    ConfigError e;
};

TEST(MountConfig, TheRequiredKeysAloneGiveTheDefaultsAndTheirSources) {
    CHECK_TEXT(parse(minimal(), c, e), e.reason);
    DOUBLES_EQUAL(19.536, c.site_lat_deg, 0);
    LONGS_EQUAL(1, c.line[static_cast<int>(ConfigKey::SiteLat)]);
    LONGS_EQUAL(4, c.line[static_cast<int>(ConfigKey::GeometryFile)]);
    LONGS_EQUAL(0, c.line[static_cast<int>(ConfigKey::ElMin)]);  // default
    DOUBLES_EQUAL(30.0, c.el_min_deg, 0);
    STRCMP_EQUAL("127.0.0.1:7700", c.tcs_listen);
    STRCMP_EQUAL("can0", c.can0);
    LONGS_EQUAL(0x11, c.nodes.encoder[0]);
    LONGS_EQUAL(80, c.rt_priority);
    LONGS_EQUAL(-1, c.rt_cpu);
    LONGS_EQUAL(5, c.main_line[0]);
    LONGS_EQUAL(16, c.aux_line[5]);
    STRCMP_EQUAL("etc/hexacu/g.geometry", c.geometry_file);  // relative to the file's folder
}

TEST(MountConfig, EveryKeyIsReadWithItsUnit) {
    const std::string t = minimal() +
                          "weather_temp_c -3.5\nweather_pressure_hpa 690\nweather_humidity_pct 55\n"
                          "can0 canA\ncan1 canB\ndrive_nodes 0x0a 11 12 13 14 15\nencoder_nodes 0x31 0x32 0x33 0x34 0x35 0x36\n"
                          "io_node 0x40\nsensor_node 65\nel_min_deg 25\nhexpol_max_deg 20\nleg_range_m 2.8 6.0\n"
                          "leg_speed_mps 0.015\nleg_accel_mps2 0.03\nujoint_max_deg 45\ncorrections_file /srv/sets/a.corr\n"
                          "set_dir sets\niers_file finals2000A.all\ntcs_listen 0.0.0.0:7701\ntcs_allow 10.0.0.0/24,127.0.0.1\n"
                          "log_dir /var/log/hexacu\nlog_max_bytes 5000000\nrt_priority 70\nrt_cpu 3\n"
                          "sequence preset:120:45:0,stow\nduration 12.5\n";
    CHECK_TEXT(parse(t, c, e), e.reason);
    DOUBLES_EQUAL(-3.5, c.weather_temp_c, 0);
    STRCMP_EQUAL("canB", c.can1);
    LONGS_EQUAL(10, c.nodes.drive[0]);
    LONGS_EQUAL(15, c.nodes.drive[5]);
    LONGS_EQUAL(0x36, c.nodes.encoder[5]);
    LONGS_EQUAL(0x40, c.nodes.io);
    LONGS_EQUAL(65, c.nodes.sensor);
    DOUBLES_EQUAL(6.0, c.leg_max_m, 0);
    STRCMP_EQUAL("/srv/sets/a.corr", c.corrections_file);  // absolute: as given
    STRCMP_EQUAL("etc/hexacu/sets", c.set_dir);
    STRCMP_EQUAL("etc/hexacu/finals2000A.all", c.iers_file);
    STRCMP_EQUAL("0.0.0.0:7701", c.tcs_listen);
    CHECK_EQUAL(5000000u, c.log_max_bytes);
    LONGS_EQUAL(70, c.rt_priority);
    LONGS_EQUAL(3, c.rt_cpu);
    LONGS_EQUAL(2, c.sequence.count);
    DOUBLES_EQUAL(12.5, c.duration_s, 0);
}

TEST(MountConfig, EachErrorNamesItsLine) {
    const std::string m = minimal();  // 16 lines
    STRCMP_EQUAL("17: unknown config key 'site_latitude'", errorOf(m + "site_latitude 3\n").c_str());
    STRCMP_EQUAL("17: duplicate key 'site_lat_deg' (first on line 1)", errorOf(m + "site_lat_deg 20\n").c_str());
    STRCMP_EQUAL("17: duplicate key 'main_encoder 3' (first on line 7)",
                 errorOf(m + "main_encoder 3 2.8 1000 1 228.8\n").c_str());
    STRCMP_EQUAL("17: el_min_deg: 'abc' is not a number", errorOf(m + "el_min_deg abc\n").c_str());
    STRCMP_EQUAL("17: el_min_deg: 'nan' is not a number", errorOf(m + "el_min_deg nan\n").c_str());
    STRCMP_EQUAL("17: el_min_deg: 'inf' is not a number", errorOf(m + "el_min_deg inf\n").c_str());
    STRCMP_EQUAL("17: el_min_deg: '30x' is not a number", errorOf(m + "el_min_deg 30x\n").c_str());
    STRCMP_EQUAL("17: el_min_deg: 2 is outside 5..85 deg", errorOf(m + "el_min_deg 2\n").c_str());
    STRCMP_EQUAL("17: leg_speed_mps: 0.05 is outside 0.0001..0.02 m/s (the drive limit)", errorOf(m + "leg_speed_mps 0.05\n").c_str());
    STRCMP_EQUAL("17: 'el_min_deg' wants DEG (got 2 values)", errorOf(m + "el_min_deg 30 40\n").c_str());
    STRCMP_EQUAL("17: 'el_min_deg' wants DEG (got 0 values)", errorOf(m + "el_min_deg\n").c_str());
    STRCMP_EQUAL("17: rt_priority: '80.5' is not a whole number", errorOf(m + "rt_priority 80.5\n").c_str());
    STRCMP_EQUAL("17: rt_priority: 100 is outside 1..98 (SCHED_FIFO priority; 99 is the kernel's)", errorOf(m + "rt_priority 100\n").c_str());
    STRCMP_EQUAL("17: io_node: 0x80 is outside 1..127 (CANopen node id)", errorOf(m + "io_node 0x80\n").c_str());
    STRCMP_EQUAL("17: io_node: '0x' is not a whole number", errorOf(m + "io_node 0x\n").c_str());
    STRCMP_EQUAL("17: tcs_listen: 'localhost:7700' is not A.B.C.D:PORT or off", errorOf(m + "tcs_listen localhost:7700\n").c_str());
    CHECK(errorOf(m + "tcs_allow 10.0.0.0/33\n").rfind("17: tcs_allow: ", 0) == 0);
    STRCMP_EQUAL("17: can0: 'can/0' is not an interface name (1..15 of A-Z a-z 0-9 _ - .)", errorOf(m + "can0 can/0\n").c_str());
    STRCMP_EQUAL("17: main_encoder: direction is +1 or -1, not 0", errorOf(m + "main_encoder 1 2.8 1000 0 228.8\n").c_str());
    STRCMP_EQUAL("17: main_encoder: 7 is outside 1..6 (jack)", errorOf(m + "main_encoder 7 2.8 1000 1 228.8\n").c_str());
    STRCMP_EQUAL("17: 'aux_encoder' wants JACK REF_LENGTH_M REF_COUNT DIRECTION RESOLUTION_NM (got 4 values)",
                 errorOf(m + "aux_encoder 1 2.8 1000 1\n").c_str());
    STRCMP_EQUAL("17: leg_range_m: MIN 6 is not below MAX 3", errorOf(m + "leg_range_m 6 3\n").c_str());
    STRCMP_EQUAL("17: duration is not a positive number: 'abc'", errorOf(m + "duration abc\n").c_str());
    STRCMP_EQUAL("17: bad sequence 'preset:1'", errorOf(m + "sequence preset:1\n").c_str());
    STRCMP_EQUAL("17: drive_nodes: a node id is given twice on can0", errorOf(m + "drive_nodes 1 2 3 4 5 1\n").c_str());
    STRCMP_EQUAL("17: io_node: node id used twice on can1 (encoder_nodes, io_node, sensor_node)", errorOf(m + "io_node 0x11\n").c_str());
    STRCMP_EQUAL("17: can0 and can1 name the same interface 'can1'", errorOf(m + "can0 can1\n").c_str());
}

TEST(MountConfig, AMissingRequiredKeyNamesTheLastLine) {
    std::string m = minimal();
    const std::string no_lat = m.substr(m.find('\n') + 1);  // 15 lines
    STRCMP_EQUAL("15: missing required key 'site_lat_deg'", errorOf(no_lat).c_str());
    const std::size_t at = m.find("aux_encoder 4");
    std::string no_aux4 = m.substr(0, at) + m.substr(m.find('\n', at) + 1);
    STRCMP_EQUAL("15: missing required key 'aux_encoder 4'", errorOf(no_aux4).c_str());
    STRCMP_EQUAL("1: missing required key 'site_lat_deg'", errorOf("# nothing\n").c_str());
}

TEST(MountConfig, TheBoundedReaderChecksComeFirst) {
    std::string nul = minimal() + "el_min_deg 30\n";
    nul[nul.find("el_min_deg")] = '\0';
    CHECK(errorOf(nul).rfind("17: NUL byte", 0) == 0);
    const std::string longline = minimal() + "# " + std::string(300, 'x') + "\n";
    CHECK(errorOf(longline).rfind("17: ", 0) == 0);
    const std::string big(kConfigMaxBytes + 1, '#');
    CHECK(errorOf(big).find("over") != std::string::npos);
}

TEST(MountConfig, TheFileMustBeARegularFileUnderTheCap) {
    static char buf[kConfigMaxBytes];
    CHECK_FALSE(readMountConfig("/dev/zero", buf, sizeof buf, c, e));
    LONGS_EQUAL(0, e.line);
    CHECK(std::string(e.reason).find("not a regular file") != std::string::npos);
    CHECK_FALSE(readMountConfig("/", buf, sizeof buf, c, e));
    CHECK(std::string(e.reason).find("a directory, not a regular file") != std::string::npos);
    CHECK_FALSE(readMountConfig("/nonexistent/hexacu.conf", buf, sizeof buf, c, e));
    CHECK(readMountConfig("docs/examples/hexacu.conf", buf, sizeof buf, c, e));
    STRCMP_EQUAL("docs/examples/mount.geometry", c.geometry_file);
}

TEST(MountConfig, TheCalibrationGivesTheLengthAtEveryCount) {
    EncoderCalibration up{2.8, 437030, 1, 228.810333};
    const hal::EncoderScale s = encoderScale(up, 1 << 25);
    DOUBLES_EQUAL(2.8, s.toMetres(437030), 1e-12);
    DOUBLES_EQUAL(2.8 + 1000 * 228.810333e-9, s.toMetres(438030), 1e-12);
    LONGS_EQUAL(437030, s.toCounts(2.8));
    EncoderCalibration down{2.8, 30000000, -1, 228.810333};  // counts fall as the jack grows
    const hal::EncoderScale d = encoderScale(down, (1 << 25) - 1);
    DOUBLES_EQUAL(2.8 + 1000 * 228.810333e-9, d.toMetres(29999000), 1e-12);
    LONGS_EQUAL(29999000, d.toCounts(2.8 + 1000 * 228.810333e-9));
    CHECK_FALSE(d.saturates(6.2));
}

TEST(MountConfig, TheSetUpChecksTheLimitsAgainstTheGeometry) {
    MountSetup s;
    CHECK_TEXT(parse(minimal() + "leg_range_m 2.8 6.0\nel_min_deg 35\nujoint_max_deg 45\n", c, e), e.reason);
    CHECK_TEXT(mountSetup(c, kin::kDefaultGeometry, s, e), e.reason);
    DOUBLES_EQUAL(6.0, s.geometry.leg_max_m, 0);
    DOUBLES_EQUAL(6.0, s.safety.leg_max_m, 0);
    DOUBLES_EQUAL(35 * kin::kDeg, s.modes.el_min, 1e-15);
    DOUBLES_EQUAL(35 * kin::kDeg, s.safety.el_min_rad, 1e-15);
    DOUBLES_EQUAL(45 * kin::kDeg, s.safety.ujoint_max_rad, 1e-15);
    DOUBLES_EQUAL(2.8, s.servo.main_scale[0].toMetres(437030), 1e-12);
    DOUBLES_EQUAL(2.8, s.network.aux_scale[3].toMetres(327776), 1e-12);
    CHECK_FALSE(s.servo.has_default_weather);  // no weather key: the set's annual means

    CHECK(parse(minimal() + "leg_range_m 2.7 6.2\n", c, e));
    CHECK_FALSE(mountSetup(c, kin::kDefaultGeometry, s, e));
    LONGS_EQUAL(17, e.line);
    STRCMP_EQUAL("leg_range_m 2.7000..6.2000 m is outside the geometry's travel 2.8000..6.2000 m", e.reason);
    CHECK(parse(minimal() + "ujoint_max_deg 60\n", c, e));
    CHECK_FALSE(mountSetup(c, kin::kDefaultGeometry, s, e));
    LONGS_EQUAL(17, e.line);
    // A reference count that puts the travel's far end past the encoder's last count.
    std::string m = minimal();
    const std::size_t at = m.find("main_encoder 2 2.8 437030");
    m.replace(at, std::string("main_encoder 2 2.8 437030").size(), "main_encoder 2 2.8 30000000");
    CHECK(parse(m, c, e));
    CHECK_FALSE(mountSetup(c, kin::kDefaultGeometry, s, e));
    LONGS_EQUAL(6, e.line);
    STRCMP_EQUAL("main_encoder 2: the travel 2.800..6.200 m falls outside the encoder's count range", e.reason);
}

// The shared parser (fw::parseMountKeys, firmware/mount_keys.hpp) is what hexhpc reads the file with:
// the same keys, ranges and lines; the values only the ACU judges (sequence, tcs_allow) are checked by
// the ACU's KeyCheck and kept as text without one.
TEST(MountConfig, TheSharedParserLeavesTheAcusOwnValuesToItsCheck) {
    static MountKeys k;
    const std::string m = minimal();
    const std::string acu_only = m + "sequence preset:1\ntcs_allow 10.0.0.0/33\n";
    CHECK_TEXT(parseMountKeys("mount.conf", acu_only.data(), acu_only.size(), k, e), e.reason);
    STRCMP_EQUAL("preset:1", k.sequence_text);
    STRCMP_EQUAL("10.0.0.0/33", k.tcs_allow);
    STRCMP_EQUAL("17: bad sequence 'preset:1'", errorOf(acu_only).c_str());  // the ACU refuses the first
    // Everything else is the same parser: a bad number of a key only the ACU uses is still refused.
    const std::string bad = m + "leg_accel_mps2 x\n";
    CHECK_FALSE(parseMountKeys("mount.conf", bad.data(), bad.size(), k, e));
    LONGS_EQUAL(17, e.line);
    STRCMP_EQUAL("leg_accel_mps2: 'x' is not a number", e.reason);
    // The ACU's configuration parses the stored sequence.
    CHECK_TEXT(parse(m + "sequence preset:120:45:0,stow\n", c, e), e.reason);
    LONGS_EQUAL(2, c.sequence.count);
}

TEST(MountConfig, TheLimitsOfBothLevelsComeFromTheKeysOnTheGeometry) {
    static MountKeys k;
    MountLimits l;
    const std::string m = minimal();
    CHECK_TEXT(parseMountKeys("mount.conf", m.data(), m.size(), k, e), e.reason);
    kin::GeometryParams g = kin::kDefaultGeometry;
    g.leg_max_m = 6.1;
    g.ujoint_max_deg = 50;
    CHECK_TEXT(mountLimits(k, g, l, e), e.reason);
    DOUBLES_EQUAL(2.8, l.leg_min_m, 0);  // without the keys: the geometry's
    DOUBLES_EQUAL(6.1, l.leg_max_m, 0);
    DOUBLES_EQUAL(50, l.ujoint_max_deg, 0);
    DOUBLES_EQUAL(2.8, l.aux[5].toMetres(327776), 1e-12);
    DOUBLES_EQUAL(2.8 + 1000 * 228.810333e-9, l.main[0].toMetres(437030 + 1000), 1e-12);
    const std::string narrow = m + "leg_range_m 2.8 6.0\nujoint_max_deg 45\n";
    CHECK_TEXT(parseMountKeys("mount.conf", narrow.data(), narrow.size(), k, e), e.reason);
    CHECK_TEXT(mountLimits(k, g, l, e), e.reason);
    DOUBLES_EQUAL(6.0, l.leg_max_m, 0);
    DOUBLES_EQUAL(45, l.ujoint_max_deg, 0);
    const std::string wide = m + "leg_range_m 2.8 6.2\n";
    CHECK_TEXT(parseMountKeys("mount.conf", wide.data(), wide.size(), k, e), e.reason);
    CHECK_FALSE(mountLimits(k, g, l, e));
    LONGS_EQUAL(17, e.line);
    STRCMP_EQUAL("leg_range_m 2.8000..6.2000 m is outside the geometry's travel 2.8000..6.1000 m", e.reason);
}
