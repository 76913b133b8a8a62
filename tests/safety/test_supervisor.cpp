// Unit tests of safety::Supervisor: every check at, just inside and just outside its threshold,
// latching order, reset refusal, recovery moves, the stopping envelope and zero allocations.
#include "CppUTest/TestHarness.h"
#include "kinematics/mount.hpp"
#include "safety/supervisor.hpp"
#include "tests/support/alloc_counter.hpp"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

using safety::Cause;
using safety::State;

namespace {
constexpr std::int64_t kTick = 5'000'000;

const kin::Geometry& geom() {
    static kin::Geometry g = [] {
        kin::Geometry x;
        kin::buildGeometry(kin::kDefaultGeometry, x);
        return x;
    }();
    return g;
}

// Builds supervisor inputs from a pose: aux counts through the aux scale, main lengths exact.
struct Rig {
    safety::Limits lim;
    safety::Supervisor sup;
    safety::Input in;
    hal::EncoderScale scale = hal::auxEncoderScale();
    kin::Pose pose;
    kin::LegSet legs;

    explicit Rig(const safety::Limits& l = safety::Limits()) : lim(l), sup(geom(), l) {
        in.now_ns = 1'000'000'000;
        in.limits.valid = true;
        in.drive_state.fill(hal::DriveState::OperationEnabled);
        in.wind_valid = true;
        in.wind_mps = 5.0;
        in.ambient_valid = true;
        in.ambient_k = 278.15;
        setMount(0.0, 60.0, 0.0);
    }
    void setMount(double az_deg, double el_deg, double hp_deg) {
        in.target = kin::MountAngles{az_deg * kin::kDeg, el_deg * kin::kDeg, hp_deg * kin::kDeg};
        setPose(kin::poseFromMount(geom(), in.target));
    }
    void setPose(const kin::Pose& p) {
        pose = p;
        kin::inverseKinematics(geom(), p, legs);
        setLengths(legs.length);
    }
    void setLengths(const kin::Lengths& L) {
        for (int i = 0; i < 6; ++i) {
            in.aux[i] = hal::EncoderReading{scale.toCounts(L[i]), true, in.now_ns};
            in.main_m[i] = scale.toMetres(in.aux[i].counts);
        }
    }
    // Advances time by dt and refreshes the timestamps (values unchanged).
    const safety::Output& step(std::int64_t dt = kTick) {
        in.now_ns += dt;
        for (auto& a : in.aux) a.timestamp_ns = in.now_ns;
        return sup.tick(in);
    }
    bool active(Cause c) const { return (sup.output().active & safety::causeBit(c)) != 0; }
    bool latched(Cause c) const { return (sup.output().latched & safety::causeBit(c)) != 0; }
    // Leg rates of a rotation about the rotation point (rad/s about `axis`).
    kin::Lengths ratesFor(const kin::Vec3& w) const {
        kin::Twist tw;
        tw.w = w;
        kin::Lengths r;
        kin::legRates(legs, tw, r);
        return r;
    }
};

// Limits with the acceleration check out of the way, for tests that jump to a velocity.
safety::Limits noAccel() {
    safety::Limits l;
    l.accel_cmd_max_mps2 = 1e9;
    return l;
}
// Elevation of the first stow-lift pose: all legs equal to L (zenith, lowered along z).
kin::Lengths equalLengths(double L) {
    kin::Lengths x;
    x.fill(L);
    return x;
}
}  // namespace

TEST_GROUP(SafetyNominal) {};

TEST(SafetyNominal, QuietInputsGiveNormalAndPassTheCommand) {
    Rig r;
    r.in.velocity_cmd_mps = {0.0001, -0.0001, 0.0001, 0, 0, 0};
    const safety::Output& o = r.step();
    CHECK(o.state == State::Normal);
    CHECK_FALSE(o.veto);
    CHECK_FALSE(o.quick_stop);
    CHECK_FALSE(o.restricted);
    CHECK_EQUAL(0u, o.active);
    CHECK(o.aux_pose_valid);
    DOUBLES_EQUAL(60.0 * kin::kDeg, o.aux_angles.el, 1.0 * kin::kArcsec);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(r.in.velocity_cmd_mps[i], o.allowed_mps[i], 0.0);
}

TEST_GROUP(SafetyLegs) {};

TEST(SafetyLegs, LowEndFaultsOneCountBeyondTheTolerance) {
    Rig r;
    const double thr = r.lim.leg_min_m - r.lim.leg_tolerance_m;
    std::int64_t c = r.scale.toCounts(thr);
    if (r.scale.toMetres(c) < thr) ++c;  // the first count inside
    for (auto& a : r.in.aux) a.counts = c;
    r.in.main_m = equalLengths(r.scale.toMetres(c));
    r.in.has_target = false;
    r.step();
    CHECK_FALSE(r.active(Cause::LegLength));
    CHECK(r.sup.state() != State::Fault);
    for (auto& a : r.in.aux) a.counts = c - 1;
    r.in.main_m = equalLengths(r.scale.toMetres(c - 1));
    r.step();
    CHECK(r.latched(Cause::LegLength));
    CHECK(r.sup.state() == State::Fault);
    CHECK(r.sup.output().veto);
    CHECK_FALSE(r.sup.output().quick_stop);  // a veto, not a trip
}

TEST(SafetyLegs, HighEndFaultsBeyondTheTolerance) {
    safety::Limits lim;
    lim.leg_max_m = 5.0;  // a lower end in reach of the test pose (threshold is configuration)
    Rig r(lim);
    r.setMount(0, 90, 0);
    r.in.has_target = false;
    const double Lmax = *std::max_element(r.legs.length.begin(), r.legs.length.end());
    safety::Limits inside = lim;
    inside.leg_max_m = Lmax - lim.leg_tolerance_m + 2e-6;  // just inside
    Rig a(inside);
    a.setMount(0, 90, 0);
    a.step();
    CHECK_FALSE(a.active(Cause::LegLength));
    safety::Limits outside = lim;
    outside.leg_max_m = Lmax - lim.leg_tolerance_m - 2e-6;  // just outside
    Rig b(outside);
    b.setMount(0, 90, 0);
    b.step();
    CHECK(b.latched(Cause::LegLength));
}

TEST(SafetyLegs, SoftMarginLimitsOutwardSpeedAndStopsAtTheEnd) {
    Rig r(noAccel());
    r.in.has_target = false;
    // 10 mm above the low end: outward (shortening) at 15 mm/s is cut to the 5 mm/s creep.
    r.setLengths(equalLengths(r.lim.leg_min_m + 0.010));
    r.in.velocity_cmd_mps.fill(-0.015);
    const safety::Output& o = r.step();
    CHECK(o.restricted);
    CHECK_FALSE(o.veto);
    for (double v : o.allowed_mps) DOUBLES_EQUAL(-r.lim.leg_creep_mps, v, 1e-12);
    // 25 mm above: outside the margin, not limited.
    r.setLengths(equalLengths(r.lim.leg_min_m + 0.025));
    r.step();
    CHECK_FALSE(r.sup.output().restricted);
    // At the end itself no outward motion is allowed; inward is.
    r.setLengths(equalLengths(r.lim.leg_min_m));
    r.step();
    for (double v : r.sup.output().allowed_mps) DOUBLES_EQUAL(0.0, v, 1e-15);
    r.in.velocity_cmd_mps.fill(0.010);
    r.step();
    CHECK_FALSE(r.sup.output().restricted);
}

TEST_GROUP(SafetySky) {};

TEST(SafetySky, ElevationFaultsJustBelowTheHardLimit) {
    const double thr_deg = 30.0 - 5.0 / 3600.0;  // hard limit less the 5" tolerance
    Rig in;
    in.setMount(0, thr_deg + 0.5 / 3600.0, 0);
    in.in.target.el = 31 * kin::kDeg;
    in.step();
    CHECK_FALSE(in.active(Cause::Elevation));
    CHECK(in.active(Cause::SoftLimit));
    CHECK(in.sup.state() == State::Warning);
    Rig out;
    out.setMount(0, thr_deg - 0.5 / 3600.0, 0);
    out.in.target.el = 31 * kin::kDeg;
    out.step();
    CHECK(out.latched(Cause::Elevation));
    CHECK(out.sup.state() == State::Fault);
}

TEST(SafetySky, ElevationSoftLimitWarnsInsideOnly) {
    Rig a;
    a.setMount(90, 30.5 + 1.0 / 3600.0, 0);
    a.step();
    CHECK(a.sup.state() == State::Normal);
    Rig b;
    b.setMount(90, 30.5 - 1.0 / 3600.0, 0);
    b.step();
    CHECK(b.sup.state() == State::Warning);
    CHECK(b.active(Cause::SoftLimit));
}

TEST(SafetySky, HexpolFaultsJustBeyondTheHardLimit) {
    const double thr_deg = 30.0 + 5.0 / 3600.0;
    Rig a;
    a.setMount(45, 60, -(thr_deg - 0.5 / 3600.0));
    a.in.target.hexpol = 0;
    a.step();
    CHECK_FALSE(a.active(Cause::Hexpol));
    CHECK(a.active(Cause::SoftLimit));
    Rig b;
    b.setMount(45, 60, -(thr_deg + 0.5 / 3600.0));
    b.in.target.hexpol = 0;
    b.step();
    CHECK(b.latched(Cause::Hexpol));
    Rig c;
    c.setMount(45, 60, 29.5 - 1.0 / 3600.0);
    c.step();
    CHECK(c.sup.state() == State::Normal);
}

TEST(SafetySky, UJointFaultsJustBeyondItsLimit) {
    Rig probe;
    probe.setMount(120, 30, 30);
    probe.in.target.hexpol = 0;
    probe.step();
    const double u = probe.sup.output().ujoint_max_rad;
    CHECK(u > 20 * kin::kDeg);
    safety::Limits li;  // threshold set just above / below the pose's largest u-joint angle
    li.ujoint_max_rad = u - li.angle_tolerance_rad + 0.5 * kin::kArcsec;
    li.ujoint_soft_rad = li.ujoint_max_rad - 2 * kin::kDeg;
    Rig a(li);
    a.setMount(120, 30, 30);
    a.in.target.hexpol = 0;
    a.step();
    CHECK_FALSE(a.active(Cause::UJoint));
    CHECK(a.active(Cause::SoftLimit));
    safety::Limits lo = li;
    lo.ujoint_max_rad = u - li.angle_tolerance_rad - 0.5 * kin::kArcsec;
    Rig b(lo);
    b.setMount(120, 30, 30);
    b.in.target.hexpol = 0;
    b.step();
    CHECK(b.latched(Cause::UJoint));
}

TEST(SafetySky, DefaultWorkspaceEdgeIsInsideTheUJointLimit) {
    Rig r;
    r.setMount(120, 30, 30);
    r.step();
    CHECK(r.sup.output().ujoint_max_rad < r.lim.ujoint_soft_rad);
    CHECK_FALSE(r.active(Cause::UJoint));
}

TEST_GROUP(SafetySpeed) {};

TEST(SafetySpeed, CommandedSpeedAtTheDriveLimitPassesAboveFaults) {
    Rig r;
    r.in.velocity_cmd_mps = {0.0004, 0, 0, 0, 0, 0};
    r.step();
    r.in.velocity_cmd_mps[0] = 0.0;
    r.step();
    Rig a;
    a.in.velocity_cmd_mps[2] = 0.020;
    // reach 20 mm/s without tripping the acceleration check: ramp at 0.1 mm/s per tick
    for (int k = 1; k <= 200; ++k) {
        a.in.velocity_cmd_mps[2] = 0.0001 * k;
        a.step();
    }
    CHECK_FALSE(a.active(Cause::SpeedCommand));
    CHECK_FALSE(a.latched(Cause::AccelCommand));
    a.in.velocity_cmd_mps[2] = 0.02001;
    a.step();
    CHECK(a.latched(Cause::SpeedCommand));
    CHECK_EQUAL(2, a.sup.log().at(0).index);
}

TEST(SafetySpeed, NotANumberCommandFaults) {
    Rig r;
    r.in.velocity_cmd_mps[4] = std::nan("");
    const safety::Output& o = r.step();
    CHECK(r.latched(Cause::SpeedCommand));
    CHECK(o.veto);
    for (double v : o.allowed_mps) CHECK(v == 0.0);
}

TEST(SafetySpeed, AccelerationAtTheLimitPassesAboveFaults) {
    const double step_at = 0.100 * 0.005;  // 0.1 m/s^2 over a 5 ms tick
    Rig a;
    a.in.velocity_cmd_mps[1] = step_at * 0.999;
    a.step();
    CHECK_FALSE(a.active(Cause::AccelCommand));
    Rig b;
    b.in.velocity_cmd_mps[1] = step_at * 1.01;
    b.step();
    CHECK(b.latched(Cause::AccelCommand));
    // A stop (speed decreasing to zero at once) is not an acceleration fault.
    Rig c;
    for (int k = 1; k <= 10; ++k) {
        c.in.velocity_cmd_mps[1] = 0.0004 * k;
        c.step();
    }
    c.in.velocity_cmd_mps[1] = 0.0;
    c.step();
    CHECK_EQUAL(0u, c.sup.output().latched);
}

namespace {
// Moves every aux length by v per tick for n ticks; returns whether SpeedMeasured latched.
bool runaway(double v) {
    Rig r;
    r.setMount(0, 90, 0);
    r.in.has_target = false;
    kin::Lengths L = r.legs.length;
    for (int k = 0; k < 8; ++k) {
        for (double& x : L) x += v * 0.005;
        r.setLengths(L);
        r.step();
    }
    return r.latched(Cause::SpeedMeasured);
}
}  // namespace

TEST(SafetySpeed, MeasuredSpeedTripsAboveTheRunawayThreshold) {
    CHECK_FALSE(runaway(0.0245));
    CHECK(runaway(0.0256));
}

TEST_GROUP(SafetyDiscrepancy) {};

TEST(SafetyDiscrepancy, PerJackAtOneMillimetre) {
    Rig a;
    a.step();
    a.in.main_m[3] += 0.001 - 1e-7;
    a.step();
    CHECK_FALSE(a.active(Cause::MainAuxJack));
    a.in.main_m[3] += 2e-7;
    a.step();
    CHECK(a.latched(Cause::MainAuxJack));
    // (a single jack 1 mm off is also ~2.6' in pointing: that check latched first)
    bool found = false;
    for (int k = 0; k < a.sup.log().size(); ++k)
        if (a.sup.log().at(k).cause == Cause::MainAuxJack) {
            CHECK_EQUAL(3, a.sup.log().at(k).index);
            found = true;
        }
    CHECK(found);
}

namespace {
bool pointingFault(double arcsec) {
    Rig r;
    r.setMount(30, 70, 0);
    r.step();
    // Leg changes of a rotation across the pointing axis by `arcsec`, each well under 1 mm.
    const kin::Vec3 p = kin::pointingVector(geom(), r.pose);
    const kin::Vec3 axis = p.cross(kin::Vec3::UnitZ()).normalized();
    const kin::Lengths d = r.ratesFor(axis * (arcsec * kin::kArcsec));
    for (int i = 0; i < 6; ++i) {
        CHECK(std::fabs(d[i]) < 0.001);
        r.in.main_m[i] = r.scale.toMetres(r.in.aux[i].counts) + d[i];
    }
    r.step();
    return r.latched(Cause::MainAuxPointing);
}
}  // namespace

TEST(SafetyDiscrepancy, PointingAtSixtyArcsec) {
    CHECK_FALSE(pointingFault(58));
    CHECK(pointingFault(62));
}

TEST_GROUP(SafetyInterlocks) {};

TEST(SafetyInterlocks, AnyLimitSwitchTripsAtOnce) {
    Rig r;
    r.step();
    r.in.limits.ujoint_mask = 1u << 7;
    const safety::Output& o = r.step();
    CHECK(r.latched(Cause::LimitSwitch));
    CHECK(o.veto);
    CHECK(o.quick_stop);
    CHECK_EQUAL(7, r.sup.log().at(0).index);
    Rig j;
    j.in.limits.jack_high_mask = 1u << 2;
    j.step();
    CHECK(j.latched(Cause::LimitSwitch));
    CHECK_EQUAL(18 + 2, j.sup.log().at(0).index);
}

TEST(SafetyInterlocks, LostIoNodeTripsFailSafe) {
    Rig r;
    r.in.limits.valid = false;
    const safety::Output& o = r.step();
    CHECK(r.latched(Cause::LimitIoLost));
    CHECK(o.quick_stop);
}

TEST(SafetyInterlocks, EStopGoesToEStopAndRefusesResetWhilePressed) {
    Rig r;
    r.in.limits.estop = true;
    const safety::Output& o = r.step();
    CHECK(o.state == State::EStop);
    CHECK(o.quick_stop);
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::EStopPressed);
    r.in.limits.estop = false;
    r.step();
    CHECK(r.sup.state() == State::EStop);  // latched until the reset
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::Accepted);
    r.step();
    CHECK(r.sup.state() == State::Normal);
}

TEST(SafetyInterlocks, DriveFaultAndEmcy) {
    Rig a;
    a.in.drive_state[5] = hal::DriveState::Fault;
    a.in.drive_fault[5] = hal::drive_fault::kOverCurrent;
    a.step();
    CHECK(a.latched(Cause::DriveFault));
    CHECK(a.sup.output().quick_stop);
    DOUBLES_EQUAL(hal::drive_fault::kOverCurrent, a.sup.log().at(0).value, 0);
    Rig b;
    b.in.drive_state[5] = hal::DriveState::QuickStopActive;  // not a fault by itself
    b.step();
    CHECK_FALSE(b.active(Cause::DriveFault));
    b.in.emcy_code[9] = 0x8130;
    b.step();
    CHECK(b.latched(Cause::Emcy));
    CHECK_EQUAL(9, b.sup.log().at(0).index);
}

TEST(SafetyInterlocks, HeartbeatAndPdoTimeouts) {
    Rig r;
    r.in.heartbeat_age_ms.fill(safety::kNodeNotMonitored);
    r.in.heartbeat_age_ms[4] = 300;
    r.in.pdo_age_ms[4] = 20;
    r.step();
    CHECK_FALSE(r.active(Cause::Heartbeat));
    CHECK_FALSE(r.active(Cause::PdoTimeout));
    r.in.pdo_age_ms[4] = 21;
    r.step();
    CHECK(r.latched(Cause::PdoTimeout));
    CHECK_FALSE(r.sup.output().quick_stop);
    r.in.heartbeat_age_ms[4] = 301;
    r.step();
    CHECK(r.latched(Cause::Heartbeat));
    CHECK(r.sup.output().quick_stop);
}

TEST(SafetyInterlocks, WatchdogOnConsecutiveOverruns) {
    Rig r;
    r.in.servo_consecutive_overruns = 2;
    r.step();
    CHECK_FALSE(r.active(Cause::Watchdog));
    r.in.servo_consecutive_overruns = 3;
    r.step();
    CHECK(r.latched(Cause::Watchdog));
    CHECK(r.sup.output().quick_stop);
}

TEST_GROUP(SafetySensors) {};

TEST(SafetySensors, AuxInvalidStaleOrSaturated) {
    Rig a;
    a.in.aux[1].valid = false;
    a.in.now_ns += kTick;
    a.sup.tick(a.in);
    CHECK(a.latched(Cause::AuxInvalid));
    CHECK(a.sup.output().veto);
    CHECK_FALSE(a.sup.output().aux_pose_valid);

    Rig b;  // 20 ms old passes, 20 ms + 1 ns fails
    b.in.now_ns += kTick;
    for (auto& x : b.in.aux) x.timestamp_ns = b.in.now_ns - 20'000'000;
    b.sup.tick(b.in);
    CHECK_FALSE(b.active(Cause::AuxInvalid));
    b.in.aux[0].timestamp_ns -= 1;
    b.sup.tick(b.in);
    CHECK(b.latched(Cause::AuxInvalid));

    Rig c;
    c.in.aux[2].counts = c.scale.max_count;
    c.step();
    CHECK(c.latched(Cause::AuxInvalid));
}

// Staleness counts ticks, not wall time alone: a tick that runs 28 ms late (the loop's delay, the
// watchdog's business) sees the readings that answered the last SYNC, and they are not stale; a reading
// that missed four regular ticks is.
TEST(SafetySensors, AuxStalenessCountsTicksNotTheLoopsOwnDelay) {
    Rig r;
    for (int k = 0; k < 6; ++k) r.step();
    const std::int64_t answered = r.in.now_ns + 1'000'000;  // TPDO 1 ms after the last SYNC
    r.in.now_ns += 28'000'000;
    for (auto& x : r.in.aux) x.timestamp_ns = answered;
    r.sup.tick(r.in);
    CHECK_FALSE(r.active(Cause::AuxInvalid));
    CHECK(r.sup.output().aux_pose_valid);

    Rig s;
    for (int k = 0; k < 6; ++k) s.step();
    const std::int64_t last = s.in.now_ns;
    for (int k = 0; k < 4; ++k) {
        s.in.now_ns += kTick;
        for (auto& x : s.in.aux) x.timestamp_ns = last;
        s.in.aux[3].timestamp_ns = last - 1;  // jack 4's encoder stopped answering a tick earlier
        s.sup.tick(s.in);
    }
    CHECK(s.latched(Cause::AuxInvalid));
    CHECK_EQUAL(3, s.sup.log().at(0).index);
}

TEST(SafetySensors, MainNotANumberOrInvalid) {
    Rig a;
    a.in.main_m[0] = std::nan("");
    a.step();
    CHECK(a.latched(Cause::MainInvalid));
    Rig b;
    b.in.main_valid = false;
    b.step();
    CHECK(b.latched(Cause::MainInvalid));
}

TEST(SafetySensors, ImpossibleAuxLengthsGiveNoPose) {
    Rig r;
    r.setLengths({2.9, 6.1, 2.9, 6.1, 2.9, 6.1});
    r.in.has_target = false;
    r.step();
    CHECK(r.latched(Cause::AuxFk));
    CHECK(r.sup.output().veto);
}

TEST_GROUP(SafetyTarget) {};

TEST(SafetyTarget, TargetOutsideTheWorkspaceFaults) {
    const double tol = 5.0 * kin::kArcsec;
    Rig a;
    a.in.target.el = 30 * kin::kDeg - tol;
    a.step();
    CHECK_FALSE(a.active(Cause::TargetOutside));
    a.in.target.el = 30 * kin::kDeg - tol - 1e-9;
    a.step();
    CHECK(a.latched(Cause::TargetOutside));
    Rig b;
    b.in.target.hexpol = std::nan("");
    b.step();
    CHECK(b.latched(Cause::TargetOutside));
    Rig c;
    c.in.target.el = 90 * kin::kDeg + tol + 1e-9;
    c.step();
    CHECK(c.latched(Cause::TargetOutside));
}

TEST(SafetyTarget, CommandPreCheck) {
    Rig r;
    r.step();
    CHECK(r.sup.checkCommand({0, 30 * kin::kDeg, 30 * kin::kDeg}) == safety::CommandCheck::Ok);
    CHECK(r.sup.checkCommand({0, 30 * kin::kDeg - 1e-9, 0}) == safety::CommandCheck::BelowElevationLimit);
    CHECK(r.sup.checkCommand({0, 50 * kin::kDeg, -30 * kin::kDeg - 1e-9}) == safety::CommandCheck::HexpolOutOfRange);
    CHECK(r.sup.checkCommand({0, 90 * kin::kDeg + 1e-9, 0}) == safety::CommandCheck::AboveZenith);
    CHECK(r.sup.checkCommand({std::nan(""), 50 * kin::kDeg, 0}) == safety::CommandCheck::NotANumber);
    r.in.servo_consecutive_overruns = 5;
    r.step();
    CHECK(r.sup.checkCommand({0, 50 * kin::kDeg, 0}) == safety::CommandCheck::SupervisorFault);
}

TEST_GROUP(SafetyWind) {};

TEST(SafetyWind, StowAboveThirtyAndUnstowOnlyAfterCalmPeriod) {
    Rig r;
    r.in.wind_mps = 30.0;
    r.step();
    CHECK_FALSE(r.sup.output().stow_request);
    CHECK(r.sup.state() == State::Normal);
    r.in.wind_mps = 30.01;
    r.step();
    CHECK(r.sup.output().stow_request);
    CHECK(r.sup.output().unstow_inhibit);
    CHECK(r.sup.state() == State::Warning);
    CHECK(r.sup.checkCommand({0, 50 * kin::kDeg, 0}) == safety::CommandCheck::UnstowInhibited);
    CHECK_FALSE(r.sup.output().veto);  // the mount must be able to stow
    // Below 20 m/s for 599 s: still held; a 20 m/s gust restarts the timer; 600 s releases.
    r.in.wind_mps = 19.9;
    for (int s = 0; s < 599; ++s) r.step(1'000'000'000);
    CHECK(r.sup.output().stow_request);
    r.in.wind_mps = 20.0;
    r.step(1'000'000'000);
    r.in.wind_mps = 19.9;
    for (int s = 0; s < 600; ++s) r.step(1'000'000'000);  // first calm sample + 599 s
    CHECK(r.sup.output().stow_request);
    r.step(1'000'000'000);  // 600 s since the first calm sample
    CHECK_FALSE(r.sup.output().stow_request);
    CHECK(r.sup.state() == State::Normal);
    CHECK(r.sup.checkCommand({0, 50 * kin::kDeg, 0}) == safety::CommandCheck::Ok);
}

TEST(SafetyWind, InvalidWindSensorInhibitsUnstowOnly) {
    Rig r;
    r.in.wind_valid = false;
    r.step();
    CHECK(r.active(Cause::WindSensor));
    CHECK(r.sup.output().unstow_inhibit);
    CHECK_FALSE(r.sup.output().stow_request);
    r.in.wind_valid = true;
    r.in.wind_mps = std::nan("");
    r.step();
    CHECK(r.active(Cause::WindSensor));
    r.in.wind_mps = 3.0;
    r.step();
    CHECK_FALSE(r.sup.output().unstow_inhibit);
}

TEST_GROUP(SafetyAmbient) {};

TEST(SafetyAmbient, OperatingRangeMinusTenToThirtyCelsius) {
    Rig a;
    a.in.ambient_k = 263.15;
    a.step();
    CHECK_FALSE(a.sup.output().stow_request);
    a.in.ambient_k = 303.15;
    a.step();
    CHECK_FALSE(a.sup.output().stow_request);
    a.in.ambient_k = 303.16;
    a.step();
    CHECK(a.sup.output().stow_request);
    CHECK(a.active(Cause::AmbientRange));
    // Back to 29.5 C (outside the 1 K hysteresis band): held; 28.9 C for 600 s: released.
    a.in.ambient_k = 302.65;
    for (int s = 0; s < 700; ++s) a.step(1'000'000'000);
    CHECK(a.sup.output().stow_request);
    a.in.ambient_k = 302.05;
    for (int s = 0; s < 600; ++s) a.step(1'000'000'000);
    CHECK(a.sup.output().stow_request);
    a.step(1'000'000'000);
    CHECK_FALSE(a.sup.output().stow_request);
    Rig b;
    b.in.ambient_k = 263.14;
    b.step();
    CHECK(b.sup.output().stow_request);
}

TEST(SafetyAmbient, OpenSensorWarnsOnly) {
    Rig r;
    r.in.ambient_k = std::nan("");
    r.step();
    CHECK(r.active(Cause::AmbientSensor));
    CHECK(r.sup.state() == State::Warning);
    CHECK_FALSE(r.sup.output().stow_request);
    CHECK_FALSE(r.sup.output().veto);
}

TEST_GROUP(SafetyLatch) {};

TEST(SafetyLatch, FirstCauseAndEveryLaterOneInOrderWithTimes) {
    Rig r;
    r.step();
    r.in.pdo_age_ms[2] = 50;
    r.step();
    const std::int64_t t1 = r.in.now_ns;
    r.step();  // the same cause again is not logged twice
    r.in.servo_consecutive_overruns = 4;
    r.step();
    const std::int64_t t2 = r.in.now_ns;
    r.in.pdo_age_ms[2] = 0;
    r.in.servo_consecutive_overruns = 0;
    r.in.limits.ujoint_mask = 1;
    r.step();
    const safety::FaultLog& log = r.sup.log();
    CHECK_EQUAL(3, log.size());
    CHECK(log.firstCause() == Cause::PdoTimeout);
    CHECK(r.sup.output().first_cause == Cause::PdoTimeout);
    CHECK(log.at(1).cause == Cause::Watchdog);
    CHECK(log.at(2).cause == Cause::LimitSwitch);
    CHECK_EQUAL(t1, log.at(0).time_ns);
    CHECK_EQUAL(t2, log.at(1).time_ns);
    CHECK(r.sup.state() == State::Fault);  // still latched although PDO and overruns cleared
}

TEST(SafetyLatch, LogKeepsTheFirstEntriesWhenFull) {
    safety::FaultLog log;
    for (int i = 0; i < safety::FaultLog::kCapacity + 5; ++i) {
        safety::FaultEntry e;
        e.time_ns = i;
        e.cause = i == 0 ? Cause::EStop : Cause::Emcy;
        log.add(e);
    }
    CHECK_EQUAL(safety::FaultLog::kCapacity, log.size());
    CHECK_EQUAL(5u, log.dropped());
    CHECK(log.firstCause() == Cause::EStop);
    CHECK_EQUAL(safety::FaultLog::kCapacity - 1, log.at(safety::FaultLog::kCapacity - 1).time_ns);
}

TEST_GROUP(SafetyReset) {};

TEST(SafetyReset, RefusedWhileTheCausePersistsAcceptedAfter) {
    Rig r;
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::NothingToReset);
    r.in.drive_state[0] = hal::DriveState::Fault;
    r.in.drive_fault[0] = hal::drive_fault::kFollowingError;
    r.step();
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::CausePersists);
    CHECK(r.sup.resetRefusalCause() == Cause::DriveFault);
    CHECK(r.sup.state() == State::Fault);
    r.in.drive_state[0] = hal::DriveState::SwitchOnDisabled;
    r.in.drive_fault[0] = 0;
    r.step();
    CHECK(r.sup.state() == State::Fault);  // cleared, but latched
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::Accepted);
    CHECK_EQUAL(0, r.sup.log().size());
    r.step();
    CHECK(r.sup.state() == State::Normal);
    CHECK_FALSE(r.sup.output().veto);
}

TEST(SafetyReset, LimitSwitchNeedsOverrideThenRecoversOffTheSwitch) {
    Rig r(noAccel());
    r.setLengths(equalLengths(r.lim.leg_min_m + 0.003));
    r.in.has_target = false;
    r.in.limits.jack_low_mask = 1u << 0;
    r.step();
    CHECK(r.latched(Cause::LimitSwitch));
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::LimitNeedsOverride);
    CHECK(r.sup.reset(r.in.now_ns, true) == safety::ResetResult::Accepted);
    CHECK(r.sup.state() == State::Recovery);
    r.in.velocity_cmd_mps.fill(-0.001);  // further onto the switch: refused
    r.step();
    for (double v : r.sup.output().allowed_mps) CHECK(v == 0.0);
    r.in.velocity_cmd_mps.fill(0.0004);  // off the switch: allowed
    r.step();
    CHECK_FALSE(r.sup.output().restricted);
    CHECK(r.sup.state() == State::Recovery);
    r.in.limits.jack_low_mask = 1u << 3;  // another switch opens: a new fault
    r.step();
    CHECK(r.sup.state() == State::Fault);
    r.in.limits.jack_low_mask = 0;
    r.step();
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::Accepted);
    r.in.velocity_cmd_mps.fill(0);
    r.step();
    CHECK(r.sup.state() == State::Normal);
}

TEST_GROUP(SafetyRecovery) {};

TEST(SafetyRecovery, OnlyMovesBackInsideAtRecoverySpeed) {
    safety::Limits lim = noAccel();
    lim.speed_meas_max_mps = 1e9;  // the test teleports the pose between steps
    Rig r(lim);
    r.setMount(0, 29.9, 0);  // below the hard limit: Elevation fault
    r.in.target.el = 35 * kin::kDeg;
    r.step();
    CHECK(r.latched(Cause::Elevation));
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::Accepted);
    CHECK(r.sup.state() == State::Recovery);
    // At Az 0 the pointing is (0, cos El, sin El): a rotation about -x lowers El, about +x raises it.
    const kin::Lengths down = r.ratesFor(kin::Vec3(-0.01, 0, 0));
    const kin::Lengths up = r.ratesFor(kin::Vec3(0.01, 0, 0));
    r.in.velocity_cmd_mps = down;
    r.step();
    CHECK(r.sup.state() == State::Recovery);
    CHECK(r.sup.output().restricted);
    for (double v : r.sup.output().allowed_mps) CHECK(v == 0.0);
    r.in.velocity_cmd_mps = up;
    r.step();
    double vmax = 0, cmax = 0;
    for (int i = 0; i < 6; ++i) {
        vmax = std::fmax(vmax, std::fabs(r.sup.output().allowed_mps[i]));
        cmax = std::fmax(cmax, std::fabs(up[i]));
        if (up[i] != 0) CHECK(r.sup.output().allowed_mps[i] * up[i] > 0);  // same direction
    }
    CHECK(cmax > r.lim.recovery_speed_mps);  // the command was faster than recovery allows
    DOUBLES_EQUAL(r.lim.recovery_speed_mps, vmax, 1e-12);
    // Still in Recovery between the hard and the soft limit; Normal once inside the soft one.
    r.setMount(0, 30.2, 0);
    r.step();
    CHECK(r.sup.state() == State::Recovery);
    CHECK(r.sup.checkCommand({0, 40 * kin::kDeg, 0}) == safety::CommandCheck::Ok);
    r.setMount(0, 30.6, 0);
    r.in.velocity_cmd_mps.fill(0);
    r.step();
    CHECK(r.sup.state() == State::Normal);
}

TEST(SafetyRecovery, ANewFaultDuringRecoveryLatches) {
    Rig r;
    r.setMount(0, 29.9, 0);
    r.in.target.el = 35 * kin::kDeg;
    r.step();
    CHECK(r.sup.reset(r.in.now_ns) == safety::ResetResult::Accepted);
    r.step();
    CHECK(r.sup.state() == State::Recovery);  // the elevation violation itself is not re-latched
    r.in.emcy_code[0] = 0x1000;
    r.step();
    CHECK(r.sup.state() == State::Fault);
    CHECK(r.sup.log().firstCause() == Cause::Emcy);
}

TEST_GROUP(SafetyEnvelope) {};

TEST(SafetyEnvelope, MoveWhoseStopWouldCrossTheElevationLimitIsNotSent) {
    Rig r(noAccel());
    r.setMount(0, 30.0 + 20.0 / 3600.0, 0);  // 20" above the limit
    r.in.target.el = 30 * kin::kDeg;
    const kin::Lengths down = r.ratesFor(kin::Vec3(-0.01, 0, 0));  // 0.57 deg/s downward
    r.in.velocity_cmd_mps = down;
    r.step();
    CHECK(r.sup.output().restricted);
    CHECK_FALSE(r.sup.output().veto);
    for (double v : r.sup.output().allowed_mps) CHECK(v == 0.0);
    CHECK(r.sup.state() != State::Fault);
    // Slow enough to stop in time: passes.
    r.in.velocity_cmd_mps = r.ratesFor(kin::Vec3(-1e-5, 0, 0));
    r.step();
    CHECK_FALSE(r.sup.output().restricted);
    // Away from the limit at full speed: passes.
    r.in.velocity_cmd_mps = r.ratesFor(kin::Vec3(0.01, 0, 0));
    r.step();
    CHECK_FALSE(r.sup.output().restricted);
}

TEST_GROUP(SafetyAlloc) {};

TEST(SafetyAlloc, NoAllocationPerTick) {
    Rig r;
    r.step();
    testsupport::AllocationScope scope;
    kin::Lengths L = r.legs.length;
    for (int k = 0; k < 2000; ++k) {
        for (int i = 0; i < 6; ++i) L[i] += (i % 2 ? 1 : -1) * 1e-6;
        r.setLengths(L);
        r.in.velocity_cmd_mps.fill(k % 2 ? 0.0002 : 0.0001);
        r.step();
        if (k == 1000) (void)r.sup.reset(r.in.now_ns);
    }
    CHECK_EQUAL(0u, scope.count());
}

// The supervisor's first-order stopping pose (one Newton step reusing the tick's Jacobian) against
// the full FK, over the workspace, at the largest stopping distance (20 mm/s on every jack, all sign
// patterns, El 31 to 89 deg): mount and u-joint angles within 5e-5 rad, 20 times inside the 1e-3 rad
// margin the supervisor keeps to every soft limit before it trusts it.
TEST_GROUP(SafetyStopPose) {};

TEST(SafetyStopPose, FirstOrderStopPoseIsWithinItsBound) {
    const kin::Geometry& g = geom();
    const safety::Limits lim;
    const kin::ForwardKinematics fk(g);
    const double s = 0.020;
    const double d = s * lim.reaction_s + s * s / (2.0 * lim.stop_decel_mps2);
    double worst = 0;
    int n = 0;
    for (double az = 0; az < 360; az += 45)
        for (double el = 31; el <= 89; el += 2)
            for (double hp = -28; hp <= 28; hp += 14) {
                const kin::Pose pose = kin::poseFromMount(g, kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg});
                kin::LegSet legs;
                kin::inverseKinematics(g, pose, legs);
                kin::Lu6 lu;
                lu.factor(legs.unit.data(), legs.arm.data());
                for (int signs = 0; signs < 64; signs += 7) {
                    kin::Lengths Ls;
                    for (int i = 0; i < 6; ++i) Ls[i] = legs.length[i] + ((signs >> i) & 1 ? d : -d);
                    kin::Pose exact;
                    if (fk.solve(Ls, pose, exact).status != kin::FkStatus::Ok) continue;
                    const kin::Pose approx = safety::stopPoseFirstOrder(pose, legs, lu, Ls);
                    kin::MountAngles me, ma;
                    kin::mountFromPose(g, exact, az * kin::kDeg, me);
                    kin::mountFromPose(g, approx, az * kin::kDeg, ma);
                    kin::LegSet le, la;
                    kin::inverseKinematics(g, exact, le);
                    kin::inverseKinematics(g, approx, la);
                    kin::UJointSet ue, ua;
                    kin::ujointAngles(g, exact, le, ue);
                    kin::ujointAngles(g, approx, la, ua);
                    worst = std::max({worst, std::fabs(me.el - ma.el), std::fabs(kin::wrapPi(me.hexpol - ma.hexpol)),
                                      std::fabs(ue.max_abs - ua.max_abs)});
                    ++n;
                }
            }
    CHECK(n > 1500);
    CHECK(d > 0.004);
    // Measured 4.2e-5 rad (hexpol near El 89; El 9.1e-6, u-joints 3.7e-5): second order in d.
    CHECK(worst < 5e-5);
    CHECK(worst * 20 < safety::kStopApproxMargin_rad);
}
