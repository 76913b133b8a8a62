#include "CppUTest/TestHarness.h"
#include "kinematics/geometry.hpp"
#include "tests/kinematics/kin_test_util.hpp"

using namespace kin;

TEST_GROUP(KinGeometry) {};

TEST(KinGeometry, DefaultBuilds) {
    Geometry g;
    CHECK(buildGeometry(kDefaultGeometry, g) == GeometryError::Ok);
    DOUBLES_EQUAL(1.0, g.normal0.z(), 1e-15);  // joints level at neutral
}

// The design constraints of the issue, over the whole workspace (Az step 5 deg, El 2.5, hexpol 5).
TEST(KinGeometry, WorkspaceScanLegsAndUJoints) {
    const Geometry& g = kintest::geometry();
    double lmin = 1e9, lmax = 0, umax = 0;
    int poses = 0;
    kintest::forWorkspace(5, 2.5, 5, [&](double az, double el, double hp) {
        Pose p = poseFromMount(g, MountAngles{az, el, hp});
        LegSet legs;
        inverseKinematics(g, p, legs);
        UJointSet uj;
        ujointAngles(g, p, legs, uj);
        for (double L : legs.length) { lmin = std::fmin(lmin, L); lmax = std::fmax(lmax, L); }
        umax = std::fmax(umax, uj.max_abs);
        ++poses;
    });
    CHECK_EQUAL(72 * 25 * 13, poses);
    CHECK(lmin >= 2.8 + 0.050);
    CHECK(lmax <= 6.2 - 0.050);
    CHECK(umax <= 52.0 * kDeg);
    std::printf("\n  workspace: legs %.4f..%.4f m, largest u-joint angle %.2f deg\n", lmin, lmax, umax / kDeg);
}

TEST(KinGeometry, StowAllLegsRetractedAtZenith) {
    const Geometry& g = kintest::geometry();
    Pose stow;
    stow.t = Vec3(0, 0, g.stow_dz);
    LegSet legs;
    inverseKinematics(g, stow, legs);
    for (double L : legs.length) DOUBLES_EQUAL(2.8, L, 0.010);
    DOUBLES_EQUAL(1.0, pointingVector(g, stow).z(), 1e-15);
    UJointSet uj;
    ujointAngles(g, stow, legs, uj);
    CHECK(uj.max_abs <= 52.0 * kDeg);
}

TEST(KinGeometry, NeutralLegsAboutFourToFiveMetres) {
    const Geometry& g = kintest::geometry();
    LegSet legs;
    inverseKinematics(g, Pose(), legs);
    for (int i = 0; i < 6; ++i) {
        CHECK(legs.length[i] > 4.0 && legs.length[i] < 5.0);
        DOUBLES_EQUAL(g.neutral_length[i], legs.length[i], 1e-12);
    }
}

TEST(KinGeometry, TextRoundTrip) {
    const Geometry& g = kintest::geometry();
    char buf[4096];
    CHECK(formatGeometry(kDefaultGeometry, g, buf, sizeof buf) > 0);
    GeometryParams p;
    ParseError err;
    CHECK_TEXT(parseGeometry(buf, p, err), err.reason);
    for (int i = 0; i < 6; ++i)
        for (int k = 0; k < 3; ++k) {
            DOUBLES_EQUAL(kDefaultGeometry.base[i][k], p.base[i][k], 1e-9);
            DOUBLES_EQUAL(kDefaultGeometry.platform[i][k], p.platform[i][k], 1e-9);
            DOUBLES_EQUAL(kDefaultGeometry.base_axis[i][k], p.base_axis[i][k], 1e-12);
        }
    DOUBLES_EQUAL(kDefaultGeometry.rotation_point[2], p.rotation_point[2], 1e-12);
    DOUBLES_EQUAL(2.8, p.stow_length_m, 1e-12);
}

TEST(KinGeometry, FormatTooSmallBufferFails) {
    char buf[64];
    CHECK_EQUAL(0u, formatGeometry(kDefaultGeometry, kintest::geometry(), buf, sizeof buf));
}

namespace {
std::string defaultText() {
    char buf[4096];
    formatGeometry(kDefaultGeometry, kintest::geometry(), buf, sizeof buf);
    return buf;
}
// Replaces the first line starting with `key` by `line` (or appends it).
std::string withLine(const std::string& key, const std::string& line) {
    std::string t = defaultText();
    size_t pos = t.find(key);
    if (pos == std::string::npos) return t + line + "\n";
    size_t end = t.find('\n', pos);
    return t.substr(0, pos) + line + t.substr(end);
}
void expectReject(const std::string& text, int line, const char* fragment) {
    GeometryParams p = kDefaultGeometry;
    p.rotation_point[2] = 123.0;  // sentinel: must stay untouched
    ParseError err;
    CHECK_FALSE(parseGeometry(text.c_str(), p, err));
    CHECK_EQUAL(line, err.line);
    CHECK_TEXT(std::strstr(err.reason, fragment) != nullptr, err.reason);
    DOUBLES_EQUAL(123.0, p.rotation_point[2], 0);
}
}  // namespace

TEST(KinGeometry, ParseRejectsBadInputWithLineAndReason) {
    expectReject(withLine("rotation_point", "rotation_point 0 0 abc"), 1, "not a finite number");
    expectReject(withLine("rotation_point", "rotation_point 0 0 nan"), 1, "not a finite number");
    expectReject(withLine("rotation_point", "rotation_point 0 0"), 1, "expected 3 numbers");
    expectReject(withLine("base 2", "base 7 0 0 0"), 3, "index must be 1..6");
    expectReject(withLine("base 2", "base 1 0 0 0"), 3, "duplicate");
    expectReject(withLine("rotation_point", "colour 1 2 3"), 1, "unknown key");
    expectReject(withLine("neutral", "neutral 4.8"), 29, "neutral length does not match");
    expectReject(withLine("base 3", ""), 29, "missing a base or platform joint");  // the last line, not 0
    // Scalar keys at most once: a second leg_range (even beyond the jacks) is an error, not "last wins".
    expectReject(defaultText() + "leg_range 2.5 7.0\n", 30, "duplicate key (first on line 26): 'leg_range'");
    expectReject(defaultText() + "stow 2.9\n", 30, "duplicate key (first on line 28): 'stow'");
    expectReject(defaultText() + "ujoint_limit_deg 50\n", 30, "duplicate key (first on line 27)");
    expectReject(defaultText() + "neutral 4.9\n", 30, "duplicate key (first on line 29)");
    expectReject(withLine("base 2", "base 2 0 0 0 " + std::string(300, ' ')), 3, "longer than 255");
}

// A NUL byte is named with its line and column (the buffer form sees the whole text, not up to the NUL).
TEST(KinGeometry, ParseRejectsNulByte) {
    std::string t = defaultText();
    t[t.find("base 2") + 4] = '\0';
    GeometryParams p = kDefaultGeometry;
    p.rotation_point[2] = 123.0;
    ParseError err;
    CHECK_FALSE(parseGeometry(t.data(), t.size(), p, err));
    LONGS_EQUAL(3, err.line);
    STRCMP_EQUAL("NUL byte at column 5", err.reason);
    DOUBLES_EQUAL(123.0, p.rotation_point[2], 0);
}

TEST(KinGeometry, BuildRejectsDegenerateGeometry) {
    Geometry g;
    GeometryParams p = kDefaultGeometry;
    for (int i = 0; i < 6; ++i) { p.platform[i][0] = 0.1 * i; p.platform[i][1] = 0; }  // collinear
    CHECK(buildGeometry(p, g) == GeometryError::Degenerate);
    p = kDefaultGeometry;
    p.base_axis[2][0] = p.base_axis[2][1] = p.base_axis[2][2] = 0;
    CHECK(buildGeometry(p, g) == GeometryError::BadAxis);
    p = kDefaultGeometry;
    p.stow_length_m = 1.5;  // shorter than the legs' horizontal extent (2.06 m)
    CHECK(buildGeometry(p, g) == GeometryError::StowUnreachable);
    p = kDefaultGeometry;
    p.leg_min_m = 7;
    CHECK(buildGeometry(p, g) == GeometryError::BadLimits);
}
