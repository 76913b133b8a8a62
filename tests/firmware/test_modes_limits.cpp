// The mode manager's refusals and limit stops that the other suites do not reach: legs and u-joints
// out of range (tightened limits), offsets over 10 deg and an out-of-range dhexpol, |Dec| > 90 deg, the
// hexpol coast-stop of a track, and the El limit checked in the mount frame (docs/modes.md).
#include "CppUTest/TestHarness.h"
#include "firmware/modes.hpp"

using namespace fw;

namespace {
constexpr double kDt = 0.005;
constexpr std::int64_t kUtc0 = 946728000000000000;  // 2000-01-01T12:00:00 UTC
kin::MountAngles deg(double az, double el, double hp) { return kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg}; }

// A fixed El correction, as the OT tilt gives in optical mode: the mount looks `del` lower.
struct LowerBy final : MountFrame {
    double del = 0;
    bool toMount(const kin::MountAngles& sky, kin::MountAngles& mount) const override {
        mount = sky;
        mount.el -= del;
        return true;
    }
};

struct Fixture {
    kin::Geometry g;
    std::unique_ptr<ModeManager> mm;
    std::int64_t utc = kUtc0;
    explicit Fixture(const kin::GeometryParams& p = kin::kDefaultGeometry) {
        CHECK(kin::buildGeometry(p, g) == kin::GeometryError::Ok);
        mm.reset(new ModeManager(g));
        mm->initFrom(Setpoint());
        mm->setUtc(utc);
    }
    void step() {
        utc += static_cast<std::int64_t>(kDt * 1e9);
        mm->advance(kDt);
        mm->setUtc(utc);
    }
    void join() {
        for (int k = 0; k < 200 * 300 && mm->joining(); ++k) step();
        CHECK_FALSE(mm->joining());
    }
};
// The largest leg and u-joint angle at a target with the default geometry.
void extremesAt(const kin::MountAngles& m, double& leg_max, double& uj) {
    kin::Geometry g;
    kin::buildGeometry(kin::kDefaultGeometry, g);
    Setpoint sp;
    sp.angles = m;
    const kin::Pose p = setpointPose(g, sp);
    kin::LegSet legs;
    kin::inverseKinematics(g, p, legs);
    leg_max = 0;
    for (double L : legs.length) leg_max = std::fmax(leg_max, L);
    uj = kin::ujointMaxAngle(g, p, legs);
}
}  // namespace

TEST_GROUP(FwModesLimits) {};

// The leg travel cut to 10 mm short of what a Preset to El 30 needs at its target (margin included):
// LegOutOfRange; with the default travel (6.2 m) the same Preset is accepted.
TEST(FwModesLimits, PresetBeyondATightenedLegTravelIsLegOutOfRange) {
    const kin::MountAngles target = deg(0, 30, 0);
    double leg_max = 0, uj = 0;
    extremesAt(target, leg_max, uj);
    const double margin = ModeLimits().leg_margin_m;
    kin::GeometryParams p = kin::kDefaultGeometry;
    p.leg_max_m = leg_max + margin - 0.010;
    Fixture tight(p);
    const CommandResult r = tight.mm->preset(target);
    CHECK_TEXT(r == CommandResult::LegOutOfRange, commandResultText(r));
    STRCMP_CONTAINS("jack", commandResultText(r));
    CHECK(tight.mm->mode() == Mode::Idle);
    CHECK(leg_max + margin < kin::kDefaultGeometry.leg_max_m);
    Fixture enough;
    const CommandResult r2 = enough.mm->preset(target);
    CHECK_TEXT(r2 == CommandResult::Ok, commandResultText(r2));
}

// The u-joint limit 0.2 deg below the angle a Preset needs: UJointOutOfRange; 2 deg above: accepted.
TEST(FwModesLimits, PresetBeyondATightenedUJointLimitIsUJointOutOfRange) {
    const kin::MountAngles target = deg(0, 30, 30);
    double leg_max = 0, uj = 0;
    extremesAt(target, leg_max, uj);
    kin::GeometryParams p = kin::kDefaultGeometry;
    p.ujoint_max_deg = uj / kin::kDeg - 0.2;
    Fixture tight(p);
    const CommandResult r = tight.mm->preset(target);
    CHECK_TEXT(r == CommandResult::UJointOutOfRange, commandResultText(r));
    STRCMP_CONTAINS("u-joint", commandResultText(r));
    CHECK(tight.mm->mode() == Mode::Idle);
    p.ujoint_max_deg = uj / kin::kDeg + 2.0;
    Fixture enough(p);
    const CommandResult r2 = enough.mm->preset(target);
    CHECK_TEXT(r2 == CommandResult::Ok, commandResultText(r2));
}

// Offsets: 10 deg on the sky is the bound of dAz and dEl, +-30 deg (the hexpol range) of dhexpol.
TEST(FwModesLimits, OffsetsOverTheirBoundsAreRefusedAndChangeNothing) {
    Fixture f;
    TrackTarget t;
    t.kind = TargetKind::AzEl;
    t.az = 100 * kin::kDeg;
    t.el = 60 * kin::kDeg;
    CHECK(f.mm->track(t) == CommandResult::Ok);
    f.join();
    CHECK(f.mm->setOffsets(10.01 * kin::kDeg, 0, 0) == CommandResult::BadArgument);
    CHECK(f.mm->setOffsets(0, -10.01 * kin::kDeg, 0) == CommandResult::BadArgument);
    CHECK(f.mm->setOffsets(0, 0, 30.01 * kin::kDeg) == CommandResult::BadArgument);
    CHECK(f.mm->setOffsets(0, 0, -1e300) == CommandResult::BadArgument);
    double a, e, h;
    f.mm->offsets(a, e, h);
    CHECK(a == 0 && e == 0 && h == 0);
    CHECK(f.mm->setOffsets(9.99 * kin::kDeg, -9.99 * kin::kDeg, 29.99 * kin::kDeg) == CommandResult::Ok);
}

TEST(FwModesLimits, DeclinationBeyondNinetyDegreesIsABadArgument) {
    Fixture f;
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star = kin::Star{10 * kin::kDeg, 90.001 * kin::kDeg};
    CHECK(f.mm->track(t) == CommandResult::BadArgument);
    t.star.dec_rad = -90.001 * kin::kDeg;
    CHECK(f.mm->track(t) == CommandResult::BadArgument);
    t.kind = TargetKind::HaDec;
    t.ha = 0;
    t.dec = 90.001 * kin::kDeg;
    CHECK(f.mm->track(t) == CommandResult::BadArgument);
    CHECK(f.mm->mode() == Mode::Idle);
}

// A track at hexpol 29 deg pushed over 30 deg by a dhexpol offset: the limit watch coast-stops it
// with HexpolLimit, before the commanded hexpol passes 30 deg (the coast from the ramp's speed ends
// at about 29.35 deg).
TEST(FwModesLimits, TrackCoastStopsAtTheHexpolLimit) {
    Fixture f;
    TrackTarget t;
    t.kind = TargetKind::AzEl;
    t.az = 100 * kin::kDeg;
    t.el = 60 * kin::kDeg;
    t.pol_value = 29 * kin::kDeg;
    CHECK(f.mm->track(t) == CommandResult::Ok);
    f.join();
    CHECK(f.mm->setOffsets(0, 0, 2 * kin::kDeg) == CommandResult::Ok);
    double hp_max = 0;
    for (int k = 0; k < 200 * 60 && f.mm->mode() == Mode::Track; ++k) {
        f.step();
        hp_max = std::fmax(hp_max, std::fabs(f.mm->current().angles.hexpol));
    }
    CHECK(f.mm->lastEvent() == ModeEvent::HexpolLimit);
    STRCMP_CONTAINS("hexpol", modeEventText(f.mm->lastEvent()));
    for (int k = 0; k < 200 * 60 && f.mm->moving(); ++k) {
        f.step();
        hp_max = std::fmax(hp_max, std::fabs(f.mm->current().angles.hexpol));
    }
    CHECK(f.mm->mode() == Mode::Hold);
    std::printf("\n  hexpol coast-stop: largest commanded hexpol %.4f deg\n", hp_max / kin::kDeg);
    CHECK(hp_max <= 30 * kin::kDeg);
    CHECK(hp_max > 29.2 * kin::kDeg);  // it did move toward the limit before stopping
}

// The El limit in the mount frame: with the mount 9' below the true direction, a true El of 30.1 deg
// (mount 29.95) is refused for a Preset and a track; 30.2 (mount 30.05) is accepted; without the
// frame 30.1 is accepted.
TEST(FwModesLimits, ElevationLimitIsCheckedInTheMountFrame) {
    Fixture f;
    CHECK(f.mm->preset(deg(180, 30.1, 0)) == CommandResult::Ok);  // no frame: true = mount
    Fixture o;
    LowerBy frame;
    frame.del = 540 * kin::kArcsec;
    o.mm->setMountFrame(&frame);
    const CommandResult r = o.mm->preset(deg(180, 30.1, 0));
    CHECK_TEXT(r == CommandResult::BelowElevationLimit, commandResultText(r));
    CHECK(o.mm->mode() == Mode::Idle);
    TrackTarget t;
    t.kind = TargetKind::AzEl;
    t.az = 180 * kin::kDeg;
    t.el = 30.1 * kin::kDeg;
    CHECK(o.mm->track(t) == CommandResult::BelowElevationLimit);
    CHECK(o.mm->preset(deg(180, 30.2, 0)) == CommandResult::Ok);
}

// A track that sets: with the frame the watch stops it where the mount El reaches 30 deg, 9' of
// true El earlier than without it.
TEST(FwModesLimits, SettingTrackStopsWhereTheMountReachesTheLimit) {
    LowerBy frame;
    frame.del = 540 * kin::kArcsec;
    double stop_el[2] = {0, 0};
    for (int withFrame = 0; withFrame < 2; ++withFrame) {
        Fixture f;
        if (withFrame) f.mm->setMountFrame(&frame);
        TrackTarget t;
        t.kind = TargetKind::RaDec;
        t.star = kin::Star{69.0 * kin::kDeg, 0};  // setting in the west: El 30 in about 8 minutes
        const CommandResult r = f.mm->track(t);
        CHECK_TEXT(r == CommandResult::Ok, commandResultText(r));
        for (int k = 0; k < 200 * 3600 && f.mm->mode() == Mode::Track; ++k) {
            f.step();
            if (k % 200 == 0) f.mm->updateAstrometry();
            if (k % 100 == 50) f.mm->advanceAstrometry();
            f.mm->stepTimeToLimit();
        }
        CHECK(f.mm->lastEvent() == ModeEvent::ElevationLimit);
        for (int k = 0; k < 200 * 60 && f.mm->moving(); ++k) f.step();
        stop_el[withFrame] = f.mm->current().angles.el;
    }
    CHECK(stop_el[0] >= 30 * kin::kDeg);
    CHECK(stop_el[1] - frame.del >= 30 * kin::kDeg);  // the mount stayed above its limit
    DOUBLES_EQUAL(frame.del, stop_el[1] - stop_el[0], 60 * kin::kArcsec);
}
