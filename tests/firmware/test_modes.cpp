// The mode manager alone (no servo): Preset planning and refusals, blending, Star-track, Protrack
// validation, offsets, local/remote.
#include "CppUTest/TestHarness.h"
#include "firmware/modes.hpp"

using namespace fw;

namespace {
constexpr double kDt = 0.005;
constexpr std::int64_t kUtc0 = 946728000000000000;  // 2000-01-01T12:00:00 UTC
double skyAngle(const kin::MountAngles& a, const kin::MountAngles& b) {
    const kin::Vec3 p = pointingOf(a), q = pointingOf(b);
    return std::atan2(p.cross(q).norm(), p.dot(q));
}
kin::MountAngles deg(double az, double el, double hp) { return kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg}; }
}  // namespace

TEST_GROUP(FwModes) {
    kin::Geometry g;
    std::unique_ptr<ModeManager> mm;
    std::int64_t utc = kUtc0;
    void setup() override {
        kin::buildGeometry(kin::kDefaultGeometry, g);
        mm.reset(new ModeManager(g));
        Setpoint neutral;
        mm->initFrom(neutral);
        mm->setUtc(utc);
    }
    void step(double dt = kDt) {
        utc += static_cast<std::int64_t>(dt * 1e9);
        mm->advance(dt);
        mm->setUtc(utc);
    }
    // Runs until the path ends; returns the largest sky speed (rad/s) and leg speed (m/s) seen.
    void run(double cap_s, double& sky, double& leg) {
        sky = leg = 0;
        kin::LegSet a, b;
        Setpoint prev = mm->current();
        for (int k = 0; k < cap_s / kDt && mm->moving() && mm->mode() != Mode::Track; ++k) {
            step();
            Setpoint now = mm->current();
            sky = std::fmax(sky, skyAngle(prev.angles, now.angles) / kDt);
            kin::inverseKinematics(g, setpointPose(g, prev), a);
            kin::inverseKinematics(g, setpointPose(g, now), b);
            for (int i = 0; i < 6; ++i) leg = std::fmax(leg, std::fabs(b.length[i] - a.length[i]) / kDt);
            prev = now;
        }
    }
};

TEST(FwModes, PresetToElevation29IsRefusedWithTheReason) {
    CommandResult r = mm->preset(deg(100, 29, 0));
    CHECK(r == CommandResult::BelowElevationLimit);
    STRCMP_CONTAINS("30 deg", commandResultText(r));
    CHECK(mm->preset(deg(100, 40, 31)) == CommandResult::HexpolOutOfRange);
    CHECK(mm->preset(kin::MountAngles{NAN, 1, 0}) == CommandResult::NotANumber);
    CHECK(mm->mode() == Mode::Idle);  // nothing half-applied
    CHECK_FALSE(mm->moving());
}

// 60 deg on the sky: cruises at 0.67 deg/s (the jacks allow it here) or slower where they would
// not, and never plans a jack above its planned speed.
TEST(FwModes, SixtyDegreePresetRespectsSkyRateAndJackSpeed) {
    CHECK(mm->preset(deg(30, 90, 0)) == CommandResult::Ok);
    double sky, leg;
    run(100, sky, leg);
    CHECK(mm->preset(deg(30, 30, 0)) == CommandResult::Ok);
    run(300, sky, leg);
    CHECK(mm->mode() == Mode::Hold);
    CHECK(sky <= 0.67 * kin::kDeg * 1.001);
    CHECK(sky >= 0.40 * kin::kDeg);
    CHECK(leg <= 0.018 * 1.001);
    CHECK(skyAngle(mm->current().angles, deg(30, 30, 0)) < 1e-9);
}

// From (0, 31) to (180, 31) the great circle goes over the zenith; the pose stays continuous there
// (no keyhole): every step of the platform rotation is small.
TEST(FwModes, GeodesicOverTheZenithHasNoKeyhole) {
    CHECK(mm->preset(deg(0, 31, 0)) == CommandResult::Ok);
    double sky, leg;
    run(300, sky, leg);
    CHECK(mm->preset(deg(180, 31, 0)) == CommandResult::Ok);
    double el_max = 0, worst = 0;
    kin::Mat3 prev = setpointPose(g, mm->current()).R;
    while (mm->moving()) {
        step();
        const Setpoint sp = mm->current();
        el_max = std::fmax(el_max, sp.angles.el);
        const kin::Mat3 R = setpointPose(g, sp).R;
        worst = std::fmax(worst, (R - prev).norm());
        prev = R;
    }
    CHECK(el_max > 89.99 * kin::kDeg);
    CHECK(worst < 0.67 * kin::kDeg * kDt * 2.0);  // no jump anywhere
    DOUBLES_EQUAL(180 * kin::kDeg, mm->current().angles.az, 1e-9);
}

// A new Preset during a Preset continues from the current motion: the setpoint velocity is
// continuous across the switch.
TEST(FwModes, NewPresetDuringPresetBlendsFromTheCurrentMotion) {
    CHECK(mm->preset(deg(90, 40, 0)) == CommandResult::Ok);
    for (int k = 0; k < 4000; ++k) step();  // 20 s: cruising
    const Setpoint a = mm->peek(0), b = mm->peek(kDt);
    const kin::Vec3 v_before = (pointingOf(b.angles) - pointingOf(a.angles)) / kDt;
    CHECK(v_before.norm() > 0.3 * kin::kDeg);
    CHECK(mm->preset(deg(200, 50, 10)) == CommandResult::Ok);
    const Setpoint c = mm->peek(0), d = mm->peek(kDt);
    const kin::Vec3 v_after = (pointingOf(d.angles) - pointingOf(c.angles)) / kDt;
    CHECK(skyAngle(a.angles, c.angles) < 1e-9);           // no jump in position
    CHECK((v_after - v_before).norm() < 0.01 * kin::kDeg);  // nor in velocity
    double sky, leg;
    run(600, sky, leg);
    CHECK(skyAngle(mm->current().angles, deg(200, 50, 10)) < 1e-9);
    DOUBLES_EQUAL(10 * kin::kDeg, mm->current().angles.hexpol, 1e-9);
}

TEST(FwModes, StopDeceleratesAlongThePathAndHolds) {
    CHECK(mm->preset(deg(90, 40, 0)) == CommandResult::Ok);
    for (int k = 0; k < 4000; ++k) step();
    CHECK(mm->stop() == CommandResult::Ok);
    CHECK(mm->mode() == Mode::Stop);
    double sky, leg;
    run(60, sky, leg);
    CHECK(mm->mode() == Mode::Hold);
    CHECK(mm->lastEvent() == ModeEvent::Stopped);
    CHECK(mm->current().angles.el > 40 * kin::kDeg + 1e-3);  // short of the target
}

TEST(FwModes, TrackingWithoutAClockIsNotReady) {
    ModeManager m2(g);
    m2.initFrom(Setpoint());
    TrackTarget t;
    t.kind = TargetKind::AzEl;
    t.az = 1;
    t.el = 1;
    CHECK(m2.track(t) == CommandResult::NotReady);
}

// skypol const: hexpol follows PA - Az + skypol, and the reported skypol is the constant.
TEST(FwModes, SkypolConstantTrackHoldsSkypol) {
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star = kin::Star{165 * kin::kDeg, 0};
    t.pol = PolMode::SkypolConst;
    t.pol_value = 173.3 * kin::kDeg;
    CHECK(mm->track(t) == CommandResult::Ok);
    CHECK(mm->joining());
    for (int k = 0; k < 200 * 200 && mm->joining(); ++k) step();
    CHECK_FALSE(mm->joining());
    for (int k = 0; k < 200 * 60; ++k) {
        step();
        if (k % 200 == 0) mm->updateAstrometry();
        if (k % 100 == 50) mm->advanceAstrometry();
    }
    TargetPlace p;
    CHECK(mm->targetNow(p));
    const Setpoint sp = mm->current();
    DOUBLES_EQUAL(p.angles.el, sp.angles.el, 1e-9);
    const double pa = parallacticAngleAzEl(sp.angles.az, sp.angles.el, kin::kMaunaLoa.lat_rad);
    DOUBLES_EQUAL(0.0, kin::wrapPi(kin::skypol(kin::obsPol(sp.angles.az, sp.angles.hexpol), pa) - t.pol_value),
                  0.01 * kin::kArcsec);
    CHECK(mm->timeToLimit() > 3600);  // this star stays up for hours
}

TEST(FwModes, TrackThatReachesALimitTooSoonIsRefused) {
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star = kin::Star{67.0 * kin::kDeg, 0};  // setting in the west: El 30 in about 20 s
    const CommandResult r = mm->track(t);
    CHECK_TEXT(r == CommandResult::LimitTooSoon, commandResultText(r));
    CHECK(mm->mode() == Mode::Idle);
    t.star.ra_rad = 60 * kin::kDeg;  // already below
    CHECK(mm->track(t) == CommandResult::BelowElevationLimit);
}

TEST(FwModes, OffsetsApplyOnlyWhileTrackingAndRampIn) {
    CHECK(mm->setOffsets(10 * kin::kArcsec, 0, 0) == CommandResult::NotTracking);
    TrackTarget t;
    t.kind = TargetKind::AzEl;
    t.az = 100 * kin::kDeg;
    t.el = 50 * kin::kDeg;
    CHECK(mm->track(t) == CommandResult::Ok);
    for (int k = 0; k < 200 * 200 && mm->joining(); ++k) step();
    const kin::MountAngles before = mm->current().angles;
    CHECK(mm->setOffsets(0, 60 * kin::kArcsec, 1 * kin::kDeg) == CommandResult::Ok);
    step();
    CHECK(mm->current().angles.el - before.el < 60 * kin::kArcsec);  // ramped, not stepped
    for (int k = 0; k < 200 * 20; ++k) step();
    DOUBLES_EQUAL(before.el + 60 * kin::kArcsec, mm->current().angles.el, 1e-9);
    DOUBLES_EQUAL(1 * kin::kDeg, mm->current().angles.hexpol, 1e-9);
    CHECK(mm->setOffsets(30 * kin::kArcsec, 60 * kin::kArcsec, 1 * kin::kDeg) == CommandResult::Ok);
    for (int k = 0; k < 200 * 20; ++k) step();
    // dAz on the sky: the angle on the sky is the offset, Az moves by it / cos El.
    DOUBLES_EQUAL(30 * kin::kArcsec / std::cos(mm->current().angles.el), kin::wrapPi(mm->current().angles.az - before.az), 1e-9);
}

TEST(FwModes, LocalAndRemoteSayWhoMayCommandWhat) {
    CHECK(mm->control() == Source::Local);
    CHECK(mm->permit(Source::Remote, CommandClass::Motion) == CommandResult::NotInControl);
    CHECK(mm->permit(Source::Remote, CommandClass::Stop) == CommandResult::Ok);
    CHECK(mm->permit(Source::Local, CommandClass::Protrack) == CommandResult::RemoteOnly);
    CHECK(mm->setControl(Source::Remote, Source::Remote) == CommandResult::NotInControl);  // TCS cannot take it
    CHECK(mm->setControl(Source::Local, Source::Remote) == CommandResult::Ok);
    CHECK(mm->permit(Source::Remote, CommandClass::Protrack) == CommandResult::Ok);
    CHECK(mm->permit(Source::Local, CommandClass::Motion) == CommandResult::NotInControl);
    CHECK(mm->permit(Source::Local, CommandClass::Stop) == CommandResult::Ok);
    CHECK(mm->setControl(Source::Local, Source::Local) == CommandResult::Ok);  // the operator takes over
    CHECK(mm->control() == Source::Local);
}

// Every refusal leaves the stack as it was.
TEST(FwModes, ProtrackPointsAreValidatedOnArrival) {
    auto p = [&](double t_s, double az_deg, double el_deg) {
        return ProtrackPoint{utc + static_cast<std::int64_t>(t_s * 1e9), az_deg * kin::kDeg, el_deg * kin::kDeg, 0};
    };
    CHECK(mm->protrackAppend(p(300, 100, 50)) == CommandResult::Ok);
    CHECK(mm->protrackAppend(p(301, 100.1, 50)) == CommandResult::Ok);
    CHECK(mm->protrackAppend(p(301, 100.2, 50)) == CommandResult::TimeNotIncreasing);
    CHECK(mm->protrackAppend(p(300.5, 100.2, 50)) == CommandResult::TimeNotIncreasing);
    CHECK(mm->protrackAppend(p(302, 100.2, 29.5)) == CommandResult::BelowElevationLimit);
    CHECK(mm->protrackAppend(p(302, 110, 50)) == CommandResult::TooFastOnSky);
    // 0.6 deg in 1 s at El 50 (on the sky within 0.67 deg/s... but hexpol 0.6 deg plus the tilt): a
    // jack-limited jump: tighten the planned jack speed to show it.
    ModeLimits lim;
    lim.leg_speed_mps = 0.002;
    ModeManager strict(g, lim);
    strict.initFrom(Setpoint());
    CHECK(strict.protrackAppend(p(300, 100, 50)) == CommandResult::Ok);
    CHECK(strict.protrackAppend(p(301, 100.6, 50)) == CommandResult::TooFastForJacks);
    CHECK_EQUAL(1, strict.protrack().size());
    CHECK_EQUAL(2, mm->protrack().size());
    CHECK(mm->protrack().back().utc_ns == p(301, 0, 0).utc_ns);
    // Capacity: 2000 accepted, the 2001st refused.
    CHECK(mm->protrackClear() == CommandResult::Ok);
    for (int k = 0; k < ProtrackStack::kCapacity; ++k)
        CHECK(mm->protrackAppend(p(300 + k * 0.5, 100, 50 + (k % 2) * 0.001)) == CommandResult::Ok);
    CHECK(mm->protrackAppend(p(2000, 100, 50)) == CommandResult::StackFull);
    CHECK_EQUAL(ProtrackStack::kCapacity, mm->protrack().size());
}

TEST(FwModes, ProtrackStartNeedsTimeForTheSlew) {
    auto p = [&](double t_s, double az_deg, double el_deg) {
        return ProtrackPoint{utc + static_cast<std::int64_t>(t_s * 1e9), az_deg * kin::kDeg, el_deg * kin::kDeg, 0};
    };
    CHECK(mm->protrackStart() == CommandResult::NotEnoughPoints);
    CHECK(mm->protrackAppend(p(5, 100, 40)) == CommandResult::Ok);
    CHECK(mm->protrackAppend(p(6, 100.1, 40)) == CommandResult::Ok);
    CHECK(mm->protrackStart() == CommandResult::FirstPointTooSoon);  // 50 deg cannot be slewed in 5 s
    CHECK(mm->mode() == Mode::Idle);
}
