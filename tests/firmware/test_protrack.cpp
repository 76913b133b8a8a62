// The Protrack stack: capacity, Hermite interpolation, frozen slopes, dropping consumed points.
#include "CppUTest/TestHarness.h"
#include "firmware/protrack.hpp"

using namespace fw;

namespace {
constexpr std::int64_t kS = 1000000000;
ProtrackPoint pt(double t_s, double az, double el, double hp = 0) {
    return ProtrackPoint{static_cast<std::int64_t>(t_s * kS), az, el, hp};
}
}  // namespace

TEST_GROUP(FwProtrack) { ProtrackStack s; };

TEST(FwProtrack, HoldsAtMostTwoThousandPoints) {
    for (int k = 0; k < ProtrackStack::kCapacity; ++k) CHECK(s.push(pt(k, 1.0, 1.0)));
    CHECK(s.full());
    CHECK_FALSE(s.push(pt(5000, 1.0, 1.0)));
    CHECK_EQUAL(ProtrackStack::kCapacity, s.size());
}

// Points on a parabola in El (interior points): the three-point slopes make the cubic exact there.
TEST(FwProtrack, InterpolatesAParabolaExactlyInsideAndVelocityIsContinuous) {
    auto el = [](double t) { return 0.8 + 0.01 * t + 0.0005 * t * t; };
    for (int k = 0; k <= 10; ++k) s.push(pt(k, 2.0, el(k)));
    kin::MountAngles m;
    double r[3];
    CHECK(s.eval(static_cast<std::int64_t>(4.3 * kS), m, r) == ProtrackStack::Where::Inside);
    DOUBLES_EQUAL(el(4.3), m.el, 1e-12);
    DOUBLES_EQUAL(0.01 + 0.001 * 4.3, r[1], 1e-12);
    // Across a knot the rate is continuous.
    double r1[3], r2[3];
    s.eval(5 * kS - 1000, m, r1);
    s.eval(5 * kS + 1000, m, r2);
    DOUBLES_EQUAL(r1[1], r2[1], 1e-8);
    // First and last point: at rest.
    s.eval(1000, m, r);
    DOUBLES_EQUAL(0, r[1], 1e-6);
}

TEST(FwProtrack, AzimuthIsUnwrappedAcrossNorth) {
    s.push(pt(0, 359.9 * kin::kDeg, 1.0));
    s.push(pt(1, 0.1 * kin::kDeg, 1.0));
    kin::MountAngles m;
    double r[3];
    s.eval(kS / 2, m, r);
    DOUBLES_EQUAL(0.0, kin::wrapPi(m.az), 1e-9);  // through north, not around the other way
}

// A point appended while the last interval runs does not change the path already being followed.
TEST(FwProtrack, AppendingDoesNotChangeTheIntervalInUse) {
    s.push(pt(0, 1.0, 0.8));
    s.push(pt(1, 1.0, 0.81));
    s.push(pt(2, 1.0, 0.83));
    s.consume(static_cast<std::int64_t>(1.5 * kS));
    kin::MountAngles before, after;
    double r[3];
    s.eval(static_cast<std::int64_t>(1.7 * kS), before, r);
    s.push(pt(3, 1.0, 0.9));
    s.eval(static_cast<std::int64_t>(1.7 * kS), after, r);
    DOUBLES_EQUAL(before.el, after.el, 1e-15);
    CHECK_EQUAL(3, s.size());  // the point before the interval in use was dropped, one added
}
