#include "CppUTest/TestHarness.h"
#include "kinematics/mount.hpp"
#include "tests/kinematics/kin_test_util.hpp"

using namespace kin;

TEST_GROUP(KinMount) {
    const Geometry& g = kintest::geometry();
};

TEST(KinMount, PointingVectorMatchesAzElConvention) {
    Pose p = poseFromMount(g, MountAngles{90 * kDeg, 30 * kDeg, 15 * kDeg});
    Vec3 v = pointingVector(g, p);
    // Az 90 = East (+x), El 30.
    DOUBLES_EQUAL(std::cos(30 * kDeg), v.x(), 1e-15);
    DOUBLES_EQUAL(0.0, v.y(), 1e-15);
    DOUBLES_EQUAL(0.5, v.z(), 1e-15);
}

// Round trip over the workspace: on-sky pointing error and hexpol error <= 1e-6 arcsec.
TEST(KinMount, RoundTripOverWorkspace) {
    double worst_sky = 0, worst_hp = 0;
    kintest::forWorkspace(5, 2.5, 5, [&](double az, double el, double hp) {
        if (el > 90 * kDeg - 1e-9) return;  // zenith: separate test
        MountAngles m{az, el, hp}, back;
        CHECK(mountFromPose(g, poseFromMount(g, m), 0.0, back) == AzimuthStatus::Defined);
        // |a x b| = sin(separation): accurate for tiny separations.
        double sky = directionFromAzEl(az, el).cross(directionFromAzEl(back.az, back.el)).norm();
        worst_sky = std::fmax(worst_sky, sky);
        worst_hp = std::fmax(worst_hp, std::fabs(wrapPi(back.hexpol - hp)));
        DOUBLES_EQUAL(0.0, wrapPi(back.az - az) * std::cos(el), 1e-6 * kArcsec);
    });
    CHECK(worst_sky <= 1e-6 * kArcsec);
    CHECK(worst_hp <= 1e-6 * kArcsec);
}

// At the zenith the pose is Rz(hexpol) whatever Az: Az is undefined and the previous one is kept.
TEST(KinMount, ZenithKeepsPreviousAzimuth) {
    Pose a = poseFromMount(g, MountAngles{0, 90 * kDeg, 10 * kDeg});
    Pose b = poseFromMount(g, MountAngles{250 * kDeg, 90 * kDeg, 10 * kDeg});
    CHECK(kintest::rotationError(a.R, b.R) < 1e-15);  // no keyhole: one pose
    MountAngles m;
    CHECK(mountFromPose(g, a, 77 * kDeg, m) == AzimuthStatus::Zenith);
    DOUBLES_EQUAL(77 * kDeg, m.az, 0);
    DOUBLES_EQUAL(90 * kDeg, m.el, 1e-15);
    DOUBLES_EQUAL(10 * kDeg, m.hexpol, 1e-12);  // the platform's rotation about z
    CHECK(mountFromPose(g, b, 250 * kDeg, m) == AzimuthStatus::Zenith);
    DOUBLES_EQUAL(10 * kDeg, m.hexpol, 1e-12);
}

// hexpol sign: positive hexpol is right-handed about the pointing axis (counter-clockwise from the sky).
TEST(KinMount, HexpolIsRightHandedAboutThePointingAxis) {
    MountAngles m{40 * kDeg, 50 * kDeg, 0};
    Pose p0 = poseFromMount(g, m);
    m.hexpol = 5 * kDeg;
    Pose p1 = poseFromMount(g, m);
    Eigen::AngleAxisd d(p1.R * p0.R.transpose());
    DOUBLES_EQUAL(5 * kDeg, d.angle(), 1e-12);
    CHECK((d.axis() - pointingVector(g, p0)).norm() < 1e-12);
}

// The closed-form angular velocity against a difference of the rotation.
TEST(KinMount, AngularVelocityMatchesDifference) {
    MountAngles m{300 * kDeg, 45 * kDeg, -20 * kDeg};
    MountRates r{0.4 * kDeg, 0.2 * kDeg, -0.1 * kDeg};
    const double h = 1e-5;
    MountAngles mp{m.az + r.az * h, m.el + r.el * h, m.hexpol + r.hexpol * h};
    MountAngles mm{m.az - r.az * h, m.el - r.el * h, m.hexpol - r.hexpol * h};
    Mat3 dR = (mountRotation(mp) - mountRotation(mm)) / (2 * h);
    Mat3 W = dR * mountRotation(m).transpose();
    Vec3 w(W(2, 1), W(0, 2), W(1, 0));
    const Vec3 err = w - mountAngularVelocity(m, r);
    CHECK_TEXT(err.norm() < 1e-10 * r.az / kDeg + 1e-12, "angular velocity differs from the difference quotient");
}

TEST(KinMount, GeodesicFollowsGreatCircleAndInterpolatesHexpol) {
    MountAngles a{20 * kDeg, 40 * kDeg, -10 * kDeg}, b{140 * kDeg, 60 * kDeg, 20 * kDeg};
    Geodesic geo(a, b);
    Vec3 pa = directionFromAzEl(a.az, a.el), pb = directionFromAzEl(b.az, b.el);
    Vec3 n = pa.cross(pb).normalized();
    DOUBLES_EQUAL(std::acos(pa.dot(pb)), geo.angle(), 1e-12);
    for (double s = 0; s <= 1.0 + 1e-12; s += 0.05) {
        MountAngles m = geo.at(s);
        Vec3 p = directionFromAzEl(m.az, m.el);
        DOUBLES_EQUAL(0.0, p.dot(n), 1e-12);                                 // in the great-circle plane
        DOUBLES_EQUAL(s * geo.angle(), std::acos(std::fmin(1.0, p.dot(pa))), 1e-7);  // uniform in angle
        DOUBLES_EQUAL(a.hexpol + s * (b.hexpol - a.hexpol), m.hexpol, 1e-12);
    }
}

// (0, 31) to (180, 31) passes through the zenith; the platform rotation stays continuous.
TEST(KinMount, GeodesicThroughZenithHasNoKeyhole) {
    Geodesic geo(MountAngles{0, 31 * kDeg, 0}, MountAngles{180 * kDeg, 31 * kDeg, 0});
    double max_el = 0, worst_step = 0;
    Mat3 prev = mountRotation(geo.at(0));
    for (int k = 1; k <= 1000; ++k) {
        MountAngles m = geo.at(k / 1000.0);
        max_el = std::fmax(max_el, m.el);
        Mat3 R = mountRotation(m);
        worst_step = std::fmax(worst_step, kintest::rotationError(R, prev));
        prev = R;
    }
    DOUBLES_EQUAL(90 * kDeg, max_el, 1e-9);
    // 118 deg in 1000 steps: every step about 0.118 deg, no jump at the zenith.
    CHECK(worst_step < 0.119 * kDeg);
}
