// The safety paths of the whole controller against the simulated mount: a servo fault bit raised by a
// faulted drive; SafetyRefused and ResetRefused from Controller::execute while the e-stop is pressed,
// and the same commands accepted once it is released; the elevation rule in optical mode near 30 deg
// (docs/safety.md, "Which frame"): a true El whose mount El (after the OT correction) is below the
// limit is refused at command time with the reason, one whose mount El is above it is reached
// without a fault.
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/sim_board.hpp"

using namespace sim;

namespace {
kin::MountAngles deg(double az, double el, double hp) { return kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg}; }
SimConfig neutralStart() {
    SimConfig c;
    c.start_stowed = false;
    c.real_cpu_timer = false;
    return c;
}
// Submits one command and runs the tick that executes it; returns its result.
fw::CommandResult command(SimBoard& b, fw::Command c) {
    static std::uint32_t id = 100;
    c.id = ++id;
    CHECK(b.controller().submit(c));
    for (int k = 0; k < 400 && b.controller().lastResultId() != c.id; ++k) b.step();  // a plan takes ticks
    CHECK_EQUAL(c.id, b.controller().lastResultId());
    return b.controller().lastResult();
}
fw::Command preset(const kin::MountAngles& m) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = m.az;
    c.el = m.el;
    c.hexpol = m.hexpol;
    return c;
}
fw::Command kind(fw::Command::Kind k) {
    fw::Command c;
    c.kind = k;
    return c;
}
void steps(SimBoard& b, double s) {
    for (int k = 0; k < static_cast<int>(s / 0.005); ++k) b.step();
}
}  // namespace

TEST_GROUP(SafetyPaths) {};

// A drive in Fault: the servo's kFaultDrive bit is raised (and it was clear before).
TEST(SafetyPaths, AFaultedDriveRaisesTheServoDriveFaultBit) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    steps(b, 0.5);
    CHECK_EQUAL(0u, b.controller().servo().state().faults & fw::kFaultDrive);
    b.drive(2).injectFault(0x2310);  // continuous over-current
    steps(b, 0.1);
    CHECK(b.controller().servo().state().faults & fw::kFaultDrive);
    CHECK(b.controller().safetyFaults() & fw::kFaultDrive);
}

// E-stop pressed: a Preset and a Stow are SafetyRefused, a Reset is ResetRefused (the cause persists);
// released, the Reset is accepted and the mount moves again on the next Preset.
TEST(SafetyPaths, EStopRefusesMotionAndResetUntilReleased) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    steps(b, 0.5);
    b.limits().setEstop(true);
    steps(b, 0.2);
    CHECK(b.controller().safetyOutput().state == safety::State::EStop);
    CHECK(command(b, preset(deg(100, 60, 0))) == fw::CommandResult::SafetyRefused);
    CHECK(command(b, kind(fw::Command::Kind::Stow)) == fw::CommandResult::SafetyRefused);
    CHECK(command(b, kind(fw::Command::Kind::Reset)) == fw::CommandResult::ResetRefused);
    STRCMP_CONTAINS("reset refused", fw::commandResultText(fw::CommandResult::ResetRefused));
    CHECK(b.controller().modes().mode() != fw::Mode::Preset);  // nothing half-applied

    b.limits().setEstop(false);
    steps(b, 0.2);
    CHECK(command(b, kind(fw::Command::Kind::Reset)) == fw::CommandResult::Ok);
    steps(b, 1.0);
    const kin::MountAngles before = b.truth().angles;
    CHECK(command(b, preset(deg(100, 80, 0))) == fw::CommandResult::Ok);
    steps(b, 5.0);
    CHECK(std::fabs(b.truth().angles.el - before.el) > 0.05 * kin::kDeg);  // moving again
    CHECK_EQUAL(0u, b.controller().safetyOutput().latched);
}

// Optical mode with a 9' OT tilt: where the true El is just above 30 deg the mount El is below it.
TEST(SafetyPaths, OpticalModeTargetWhoseMountElIsBelowThirtyIsRefusedAtCommandTime) {
    SimBoard b(neutralStart());
    corr::CorrectionSet* set = b.corrections().beginLoad();
    CHECK(set != nullptr);
    *set = corr::CorrectionSet();
    set->telescope.ot.hy = -540 * kin::kArcsec;  // 9': the mount El 9' below the true El
    set->defaults.enabled = corr::kOt;
    set->defaults.mode = corr::Mode::Optical;
    b.corrections().publish();
    CHECK(b.init());
    steps(b, 0.5);
    CHECK(b.controller().servo().state().corrections_generation >= 1);

    // Find the OT's El part at Az 180: the mount frame of a true El of 30.05 deg.
    kin::MountAngles low = deg(180, 30.05, 0), m;
    CHECK(b.controller().servo().toMount(low, m));
    const double del = low.el - m.el;  // rad, true El minus mount El
    std::printf("\n  optical, OT 9': mount El = true El - %.1f arcsec at El 30 deg\n", del / kin::kArcsec);
    CHECK(del > 0.1 * kin::kDeg);  // the mount looks lower than the true direction here
    CHECK(m.el < 30 * kin::kDeg);

    // Refused at command time, with the reason; nothing moves, no fault.
    const fw::CommandResult r = command(b, preset(low));
    CHECK_TEXT(r == fw::CommandResult::BelowElevationLimit, fw::commandResultText(r));
    STRCMP_CONTAINS("30 deg", fw::commandResultText(r));
    fw::Command track = kind(fw::Command::Kind::TrackAzEl);
    track.az = low.az;
    track.el = low.el;
    CHECK(command(b, track) == fw::CommandResult::BelowElevationLimit);
    CHECK(b.controller().modes().mode() != fw::Mode::Preset);

    // A true El whose mount El is 0.05 deg above the limit: accepted, reached, no fault on the way.
    const kin::MountAngles ok = deg(180, 30.05 + del / kin::kDeg + 0.05, 0);
    CHECK(command(b, preset(ok)) == fw::CommandResult::Ok);
    for (int k = 0; k < 200 * 400 && (b.controller().modes().moving() || b.controller().commandPending()); ++k) b.step();
    steps(b, 2.0);
    CHECK_FALSE(b.controller().modes().moving());
    CHECK_EQUAL(0u, b.controller().safetyOutput().latched);
    CHECK_EQUAL(0u, b.controller().safetyFaults());
    CHECK(b.truth().angles.el >= 30 * kin::kDeg);  // the mount stayed above its limit
    DOUBLES_EQUAL(ok.el - del, b.truth().angles.el, 2 * kin::kArcsec);  // and went where the target needs
}
