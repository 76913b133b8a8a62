// The two safety levels together on the simulated CANopen path (SimConfig::hpc): the drives honour
// the HPC's STO output, the ACU enables them only while the HPC says clear, an HPC trip needs an explicit
// RESET once its cause is gone, and the ACU's supervisor latches Hpc at its threshold.
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/sim_board.hpp"
#include "safety/supervisor.hpp"

using namespace sim;

namespace {
SimConfig withHpc(bool stowed = false) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    cfg.hpc = true;
    cfg.start_stowed = stowed;
    return cfg;
}
fw::Command preset(double az, double el_deg) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az;
    c.el = el_deg * kin::kDeg;
    return c;
}
fw::Command reset() {
    fw::Command c;
    c.kind = fw::Command::Kind::Reset;
    return c;
}
bool anyDriveEnabled(SimBoard& b) {
    for (int i = 0; i < 6; ++i)
        if (b.canopen()->nodes().drive(i).state() == hal::DriveState::OperationEnabled) return true;
    return false;
}
double maxSpeed(const SimBoard& b) {
    double v = 0;
    for (double s : b.truth().speed) v = std::fmax(v, std::fabs(s));
    return v;
}
bool latched(SimBoard& b, safety::Cause c) { return (b.controller().safetyOutput().latched & safety::causeBit(c)) != 0; }
}  // namespace

TEST_GROUP(HpcClosedLoop) {};

TEST(HpcClosedLoop, BootsClearAndTheDrivesEnableAndMove) {
    SimBoard b(withHpc());
    CHECK(b.init());
    for (int k = 0; k < 20; ++k) b.step();
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Clear);
    CHECK(anyDriveEnabled(b));
    CHECK(b.controller().execute(preset(0.3, 70)) == fw::CommandResult::Ok);
    for (int k = 0; k < 600; ++k) b.step();
    CHECK(maxSpeed(b) > 0.003);
    CHECK_EQUAL(0u, b.controller().safetyOutput().latched);
    CHECK_EQUAL(0, b.canopen()->hpc()->hpc().tripCount());
}

TEST(HpcClosedLoop, StoLowStopsTheDrivesWithTheBrakeWithinOneStep) {
    SimBoard b(withHpc());
    CHECK(b.init());
    for (int k = 0; k < 20; ++k) b.step();
    CHECK(b.controller().execute(preset(0.3, 70)) == fw::CommandResult::Ok);
    for (int k = 0; k < 600; ++k) b.step();
    const double v0 = maxSpeed(b);
    CHECK(v0 > 0.003);
    b.canopen()->hpc()->setDead(true);  // its STO frames stop: the I/O node's 20 ms watchdog drops it
    int k = 0;
    while (b.canopen()->nodes().drive(0).state() != hal::DriveState::Fault && k < 20) { b.step(); ++k; }
    // The I/O node hears the HPC's frame one step after it is sent (the HPC cycles after the nodes), so
    // the last one is 5 ms old at the HPC's death; the 20 ms watchdog then expires in the 5th step.
    CHECK(k >= 4 && k <= 6);
    CHECK_EQUAL(hal::drive_fault::kSafeTorqueOff, b.plants()[0].faultCode());
    // Brake: 0.5 m/s^2 from the slew speed, still within v0 / 0.5 s + a step.
    const int brake_steps = static_cast<int>(v0 / 0.5 / 0.005) + 2;
    for (int j = 0; j < brake_steps; ++j) b.step();
    CHECK(maxSpeed(b) < 1e-5);
    // While STO is low the drives neither reset nor enable.
    b.canopen()->nodes().drive(0).setSafeTorqueOff(b.canopen()->nodeEndpoint(0), true);
    for (int j = 0; j < 100; ++j) b.step();
    CHECK_FALSE(anyDriveEnabled(b));
}

TEST(HpcClosedLoop, AnHpcRestartNeverMovesTheMountAnExplicitResetThen) {
    SimBoard b(withHpc());
    CHECK(b.init());
    for (int k = 0; k < 20; ++k) b.step();
    // The HPC dies for 100 ms: its STO frames stop (the drives fault: torque off) and the ACU latches Hpc.
    b.canopen()->hpc()->setDead(true);
    for (int k = 0; k < 20; ++k) b.step();
    CHECK(latched(b, safety::Cause::Hpc));
    CHECK(b.canopen()->nodes().drive(0).state() == hal::DriveState::Fault);
    // It restarts: clear again (STO released), but the ACU stays latched and nothing moves.
    b.canopen()->hpc()->restart();
    for (int k = 0; k < 20; ++k) b.step();
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Clear);
    CHECK(latched(b, safety::Cause::Hpc));
    CHECK(b.controller().execute(preset(0.3, 70)) != fw::CommandResult::Ok);
    for (int k = 0; k < 100; ++k) b.step();
    CHECK(maxSpeed(b) < 1e-5);
    CHECK_FALSE(anyDriveEnabled(b));
    // The operator's RESET (the first fault-resets the drives, which stay in Fault until then; the
    // second finds every cause gone): accepted, the drives enable, the mount moves again.
    for (int r = 0; r < 3 && b.controller().safetyOutput().latched; ++r) {
        CHECK(b.controller().execute(reset()) == fw::CommandResult::Ok);
        for (int k = 0; k < 10; ++k) b.step();
    }
    CHECK_EQUAL(0u, b.controller().safetyOutput().latched);
    for (int k = 0; k < 40; ++k) b.step();
    CHECK(anyDriveEnabled(b));
    CHECK(b.controller().execute(preset(0.3, 70)) == fw::CommandResult::Ok);
    for (int k = 0; k < 600; ++k) b.step();
    CHECK(maxSpeed(b) > 0.003);
}

TEST(HpcClosedLoop, TheAcusResetDoesNotClearAnHpcWhoseCausePersists) {
    SimBoard b(withHpc());
    CHECK(b.init());
    for (int k = 0; k < 20; ++k) b.step();
    b.canopen()->nodes().io().setEstop(true);  // both levels see the e-stop loop open
    for (int k = 0; k < 5; ++k) b.step();
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Tripped);
    CHECK(b.canopen()->hpc()->hpc().firstTrip().cause == safety::HpcCause::EStop);
    CHECK_FALSE(b.canopen()->hpc()->hpc().lastResetRefused());
    for (int r = 0; r < 3; ++r) {
        (void)b.controller().execute(reset());  // refused while the e-stop is pressed: the state below says so
        for (int k = 0; k < 10; ++k) b.step();
    }
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Tripped);
    CHECK(b.canopen()->hpc()->hpc().lastResetRefused());  // the ACU forwarded the RESETs; the HPC judged them
    CHECK(b.controller().safetyOutput().latched != 0);
    // Released: the HPC stays tripped (latched); a RESET is refused: its NMT Stop left the drives Stopped, their PDOs stay missing until the ACU's
    // restart boots them again (docs/safety.md, "The stop paths").
    b.canopen()->nodes().io().setEstop(false);
    for (int k = 0; k < 20; ++k) b.step();
    (void)b.controller().execute(reset());  // refused by the ACU too: the HPC's state below is the point
    for (int k = 0; k < 5; ++k) b.step();
    CHECK(b.canopen()->hpc()->hpc().lastResetRefused());
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Tripped);
    CHECK(b.canopen()->hpc()->hpc().present() & safety::hpcCauseBit(safety::HpcCause::DriveStale));
}

TEST(HpcClosedLoop, AFrozenAcuIsStoppedByTheHpcAlone) {
    SimBoard b(withHpc(true));
    CHECK(b.init());
    CHECK(b.controller().execute(preset(0.3, 60)) == fw::CommandResult::Ok);
    for (int k = 0; k < 400; ++k) b.step();
    CHECK(maxSpeed(b) > 0.005);
    b.setAcuFailure(SimBoard::AcuFailure::Frozen);
    int k = 0;
    while (b.canopen()->hpc()->hpc().state() != safety::HpcState::Tripped && k < 20) { b.step(); ++k; }
    CHECK(k <= 6);  // 20 ms of SYNC silence (4 periods), the 5th cycle
    CHECK(b.canopen()->hpc()->firstStoDropNs() >= 0);
    CHECK(b.canopen()->hpc()->nmtStopsSent() >= 1);
    for (int j = 0; j < 20; ++j) b.step();
    CHECK(maxSpeed(b) < 1e-5);
}

TEST_GROUP(SafetyHpcCause) {};

namespace {
// The supervisor at the neutral pose with the HPC's age and state as given: whether Hpc latched.
bool hpcLatches(std::int32_t age_ms, bool clear) {
    kin::Geometry g;
    (void)kin::buildGeometry(kin::kDefaultGeometry, g);  // the default geometry builds (kinematics tests)
    safety::Supervisor sup(g);
    safety::Input in;
    in.now_ns = 1'000'000'000;
    in.limits.valid = true;
    in.drive_state.fill(hal::DriveState::OperationEnabled);
    in.wind_valid = true;
    in.ambient_valid = true;
    in.has_target = false;
    kin::LegSet legs;
    kin::inverseKinematics(g, kin::Pose(), legs);
    const hal::EncoderScale s = hal::auxEncoderScale();
    for (int i = 0; i < 6; ++i) {
        in.aux[i] = hal::EncoderReading{s.toCounts(legs.length[i]), true, in.now_ns};
        in.main_m[i] = s.toMetres(in.aux[i].counts);
    }
    in.hpc_age_ms = age_ms;
    in.hpc_clear = clear;
    const safety::Output& o = sup.tick(in);
    return (o.latched & safety::causeBit(safety::Cause::Hpc)) != 0 && o.quick_stop;
}
}  // namespace

TEST(SafetyHpcCause, StatePdoAgeAtTwentyMillisecondsAndItsWord) {
    CHECK_FALSE(hpcLatches(-1, false));  // no HPC fitted: no check
    CHECK_FALSE(hpcLatches(20, true));
    CHECK(hpcLatches(21, true));
    CHECK(hpcLatches(0, false));
    CHECK(hpcLatches(hal::kNodeLostAgeMs, true));
}
