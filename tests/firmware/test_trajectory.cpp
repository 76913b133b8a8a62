// The S-curve profile, stops, coasts and the smoothstep join of firmware/trajectory.
#include "CppUTest/TestHarness.h"
#include "firmware/trajectory.hpp"

using namespace fw;

TEST_GROUP(FwTrajectory) {};

// Speed, acceleration and jerk stay within their limits over the whole profile, and it ends at D.
TEST(FwTrajectory, SCurveRespectsSpeedAccelerationAndJerk) {
    Profile p;
    const double D = 60 * kin::kDeg, v = 0.67 * kin::kDeg, a = 0.2 * kin::kDeg, j = 0.2 * kin::kDeg;
    p.plan(D, v, a, j);
    const double h = 1e-3;
    double vmax = 0, amax = 0, jmax = 0, prev_a = 0;
    for (double t = h; t < p.duration() - h; t += h) {
        const double vel = p.velocity(t);
        const double acc = (p.velocity(t + h) - p.velocity(t - h)) / (2 * h);
        vmax = std::fmax(vmax, vel);
        amax = std::fmax(amax, std::fabs(acc));
        if (t > 2 * h) jmax = std::fmax(jmax, std::fabs(acc - prev_a) / h);
        prev_a = acc;
        DOUBLES_EQUAL((p.position(t + h) - p.position(t - h)) / (2 * h), vel, 1e-6);
    }
    DOUBLES_EQUAL(v, vmax, 1e-9);  // a 60 deg slew cruises at 0.67 deg/s
    CHECK(amax <= a * 1.001);
    CHECK(jmax <= j * 1.01);
    DOUBLES_EQUAL(D, p.position(p.duration()), 1e-12);
    DOUBLES_EQUAL(0, p.velocity(0), 1e-12);
}

TEST(FwTrajectory, ShortMoveNeverReachesCruiseSpeedButArrives) {
    Profile p;
    p.plan(0.01, 1.0, 0.1, 0.1);
    CHECK(p.cruiseSpeed() < 1.0);
    DOUBLES_EQUAL(0.01, p.position(p.duration()), 1e-9);
    CHECK(p.duration() > 0);
}

TEST(FwTrajectory, StopDeceleratesSmoothlyFromCruise) {
    Profile p;
    p.plan(1.0, 0.01, 0.002, 0.002);
    const double t = 40;
    const double v0 = p.velocity(t), s0 = p.position(t);
    p.stopAt(t);
    DOUBLES_EQUAL(v0, p.velocity(t + 1e-9), 1e-6);          // continuous speed
    DOUBLES_EQUAL(0, p.velocity(p.duration() + 1), 1e-12);   // at rest
    CHECK(p.position(p.duration()) > s0);
    CHECK(p.position(p.duration()) < 1.0);                   // short of the original end
    DOUBLES_EQUAL(p.position(p.duration()), p.position(p.duration() + 10), 1e-15);
}

// A coast through the zenith stays regular (it works on the pointing vector, not on Az).
TEST(FwTrajectory, CoastThroughTheZenithIsRegular) {
    Motion m;
    m.at.angles = kin::MountAngles{0, 89.99 * kin::kDeg, 0};
    const double el = m.at.angles.el;
    m.dp = kin::Vec3(0, -std::sin(el), std::cos(el)) * (0.5 * kin::kDeg);  // toward and over the zenith
    Coast c;
    c.start(m, 4.0);
    kin::Vec3 prev = pointingOf(c.at(0).angles);
    double worst = 0;
    for (int k = 1; k <= 400; ++k) {
        const kin::Vec3 p = pointingOf(c.at(k * 0.01).angles);
        worst = std::fmax(worst, (p - prev).norm());
        prev = p;
    }
    CHECK(worst < 0.51 * kin::kDeg * 0.01 * 1.01);  // never faster than the start speed
    const double moved = std::acos(pointingOf(c.end().angles).dot(pointingOf(m.at.angles)));
    DOUBLES_EQUAL(0.5 * kin::kDeg * 4.0 / 2, moved, 1e-3 * kin::kDeg);  // atan(v T / 2) on the sphere
}

TEST(FwTrajectory, SmoothstepHasZeroSlopeAtBothEnds) {
    DOUBLES_EQUAL(0, smoothstep(-1), 0);
    DOUBLES_EQUAL(1, smoothstep(2), 0);
    DOUBLES_EQUAL(0.5, smoothstep(0.5), 1e-15);
    CHECK((smoothstep(1e-4) - smoothstep(0)) / 1e-4 < 1e-3);
    CHECK((smoothstep(1) - smoothstep(1 - 1e-4)) / 1e-4 < 1e-3);
}
