// host-sim: sim::JackPlant physics (lag, limits, gearing, end stops, power states), sim::SimClock and
// SimCpuTimer, and the simulated HAL devices with their fault injection.
#include "firmware/scheduler.hpp"
#include "host-sim/sim/jack_plant.hpp"
#include "host-sim/sim/sim_clock.hpp"
#include "host-sim/sim/sim_hal.hpp"
#include "tests/support/alloc_counter.hpp"

#include "CppUTest/TestHarness.h"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

namespace {

void enableNow(sim::JackPlant& p) {
    CHECK(p.commandEnable() == hal::Status::Ok);
    for (int i = 0; i < 10 && p.driveState() != hal::DriveState::OperationEnabled; ++i) p.step();
    CHECK(p.driveState() == hal::DriveState::OperationEnabled);
}

void stepN(sim::JackPlant& p, int n) {
    for (int i = 0; i < n; ++i) p.step();
}

}  // namespace

TEST_GROUP(JackPlant) {};

TEST(JackPlant, LagStepResponseMatchesClosedForm) {
    sim::JackPlant p;  // tau 20 ms; a 0.5 mm/s step needs 25 mm/s^2 at most: under the 50 mm/s^2 limit
    enableNow(p);
    const double L0 = p.lengthM();
    const double s = 0.0005, tau = 0.020, dt = 0.005;
    CHECK(p.commandVelocity(s) == hal::Status::Ok);
    for (int k = 1; k <= 60; ++k) {
        p.step();
        const double t = k * dt;
        DOUBLES_EQUAL(s * (1.0 - std::exp(-t / tau)), p.velocityMps(), 1e-15);
        DOUBLES_EQUAL(L0 + s * (t - tau * (1.0 - std::exp(-t / tau))), p.lengthM(), 1e-13);
    }
}

TEST(JackPlant, SpeedLimitHolds) {
    sim::JackPlant p(sim::JackPlantParams{}, 3.0);
    enableNow(p);
    CHECK(p.commandVelocity(0.050) == hal::Status::Ok);  // accepted, clamped by the drive
    DOUBLES_EQUAL(0.020, p.setpointMps(), 0.0);
    double vmax = 0.0;
    for (int i = 0; i < 400; ++i) {
        p.step();
        vmax = std::max(vmax, p.velocityMps());
    }
    CHECK(vmax <= 0.020);
    DOUBLES_EQUAL(0.020, p.velocityMps(), 1e-9);  // it does get there
    CHECK(p.commandVelocity(-1.0) == hal::Status::Ok);
    DOUBLES_EQUAL(-0.020, p.setpointMps(), 0.0);
}

TEST(JackPlant, AccelerationLimitHolds) {
    sim::JackPlant p;
    enableNow(p);
    (void)p.commandVelocity(0.020);
    const double dv_max = 0.050 * 0.005;
    double v_prev = p.velocityMps();
    int limited_steps = 0;
    for (int i = 0; i < 200; ++i) {
        p.step();
        const double dv = p.velocityMps() - v_prev;
        CHECK(std::fabs(dv) <= dv_max * (1.0 + 1e-12));
        if (std::fabs(dv - dv_max) < 1e-15) ++limited_steps;
        v_prev = p.velocityMps();
    }
    // 20 mm/s at 50 mm/s^2 takes 0.4 s: most of the first 80 steps are on the limit.
    CHECK(limited_steps >= 70);
    CHECK(limited_steps <= 80);
    // Reversal is limited the same way.
    (void)p.commandVelocity(-0.020);
    p.step();
    DOUBLES_EQUAL(v_prev - dv_max, p.velocityMps(), 1e-15);
}

TEST(JackPlant, GearingFromLengthRateToMotor) {
    sim::JackPlant p;
    enableNow(p);
    (void)p.commandVelocity(0.020);
    stepN(p, 400);
    // 20 mm/s: 1 spindle turn/s, 10.67 worm turns/s, 42.68 motor turns/s.
    DOUBLES_EQUAL(42.68, p.motorSpeedRps(), 1e-6);
    const double w0 = p.wormTurns();
    stepN(p, 200);  // 1 s at 20 mm/s
    DOUBLES_EQUAL(10.67, p.wormTurns() - w0, 1e-6);
}

TEST(JackPlant, EncoderQuantisationAndRounding) {
    sim::JackPlant p;
    const hal::EncoderScale& m = p.params().main_scale;
    const double q = m.metres_per_count;
    const double base = m.toMetres(m.toCounts(4.8));
    p.setLength(base + 0.4 * q);
    LONGS_EQUAL(m.toCounts(base), p.mainCounts());
    p.setLength(base + 0.6 * q);
    LONGS_EQUAL(m.toCounts(base) + 1, p.mainCounts());
    // The auxiliary encoder is twice as coarse and has its own offset.
    const hal::EncoderScale& a = p.params().aux_scale;
    p.setLength(4.8);
    DOUBLES_EQUAL(4.8, a.toMetres(p.auxCounts()), 0.5 * a.metres_per_count);
    CHECK(p.auxCounts() != p.mainCounts() / 2);
    // 1 um of travel is 4.37 main counts.
    const std::int64_t c0 = p.mainCounts();
    p.setLength(4.8 + 1e-6);
    CHECK(p.mainCounts() - c0 >= 4);
    CHECK(p.mainCounts() - c0 <= 5);
}

TEST(JackPlant, CountsAtTheEndsOfTravel) {
    sim::JackPlant p;
    const hal::EncoderScale& m = p.params().main_scale;
    p.setLength(2.8);
    DOUBLES_EQUAL(2.8, m.toMetres(p.mainCounts()), 0.5 * m.metres_per_count);
    CHECK(p.mainCounts() > 0);
    p.setLength(6.2);
    DOUBLES_EQUAL(6.2, m.toMetres(p.mainCounts()), 0.5 * m.metres_per_count);
    CHECK(p.mainCounts() < m.max_count);
    p.setLength(7.0);  // clamped by the stop
    DOUBLES_EQUAL(6.2, p.lengthM(), 0.0);
    p.setLength(std::numeric_limits<double>::quiet_NaN());
    DOUBLES_EQUAL(2.8, p.lengthM(), 0.0);
}

TEST(JackPlant, EndStopClampsAndReportsSwitch) {
    sim::JackPlant p(sim::JackPlantParams{}, 6.19);
    enableNow(p);
    CHECK_FALSE(p.highEndSwitch());
    (void)p.commandVelocity(0.020);
    stepN(p, 400);  // would be 8 cm further without the stop
    DOUBLES_EQUAL(6.2, p.lengthM(), 0.0);
    CHECK(p.velocityMps() <= 0.0);
    CHECK(p.highEndSwitch());
    CHECK_FALSE(p.lowEndSwitch());
    (void)p.commandVelocity(-0.020);  // driving away works
    stepN(p, 200);
    CHECK(p.lengthM() < 6.2 - 0.002);
    CHECK_FALSE(p.highEndSwitch());
    // The low end likewise.
    p.setLength(2.801);
    stepN(p, 100);
    DOUBLES_EQUAL(2.8, p.lengthM(), 0.0);
    CHECK(p.lowEndSwitch());
}

TEST(JackPlant, QuickStopDeceleratesToZero) {
    sim::JackPlant p;
    enableNow(p);
    (void)p.commandVelocity(0.020);
    stepN(p, 400);
    const double L0 = p.lengthM();
    CHECK(p.commandQuickStop() == hal::Status::Ok);
    CHECK(p.driveState() == hal::DriveState::QuickStopActive);
    CHECK(p.commandVelocity(0.02) == hal::Status::NotReady);
    CHECK(p.commandEnable() == hal::Status::NotReady);
    double v_prev = p.velocityMps();
    int steps = 0;
    while (p.velocityMps() > 0.0 && steps < 100) {
        p.step();
        ++steps;
        CHECK(p.velocityMps() <= v_prev);
        DOUBLES_EQUAL(std::max(0.0, v_prev - 0.100 * 0.005), p.velocityMps(), 1e-12);
        v_prev = p.velocityMps();
    }
    LONGS_EQUAL(40, steps);  // 20 mm/s at 100 mm/s^2: 0.2 s
    CHECK(p.driveState() == hal::DriveState::SwitchOnDisabled);
    DOUBLES_EQUAL(0.020 * 0.020 / (2 * 0.100), p.lengthM() - L0, 1e-9);  // v^2 / 2a = 2 mm
    stepN(p, 10);
    DOUBLES_EQUAL(0.0, p.velocityMps(), 0.0);
}

TEST(JackPlant, PowerStateSequence) {
    sim::JackPlant p;
    CHECK(p.driveState() == hal::DriveState::SwitchOnDisabled);
    CHECK(p.commandVelocity(0.001) == hal::Status::NotReady);
    CHECK(p.commandVelocity(std::numeric_limits<double>::quiet_NaN()) == hal::Status::Invalid);
    (void)p.commandEnable();
    p.step();
    CHECK(p.driveState() == hal::DriveState::ReadyToSwitchOn);
    p.step();
    CHECK(p.driveState() == hal::DriveState::SwitchedOn);
    p.step();
    CHECK(p.driveState() == hal::DriveState::OperationEnabled);
    (void)p.commandVelocity(0.01);
    stepN(p, 100);
    CHECK(p.velocityMps() > 0.009);
    (void)p.commandDisable();
    CHECK(p.driveState() == hal::DriveState::SwitchOnDisabled);
    stepN(p, 10);  // brake: 10 mm/s at 500 mm/s^2 stops in 20 ms
    DOUBLES_EQUAL(0.0, p.velocityMps(), 0.0);
    DOUBLES_EQUAL(0.0, p.setpointMps(), 0.0);
}

TEST(JackPlant, FaultInjectionAndReset) {
    sim::JackPlant p;
    enableNow(p);
    (void)p.commandVelocity(0.020);
    stepN(p, 100);
    p.injectFault(hal::drive_fault::kOverCurrent);
    CHECK(p.driveState() == hal::DriveState::Fault);
    LONGS_EQUAL(hal::drive_fault::kOverCurrent, p.faultCode());
    CHECK(p.commandVelocity(0.01) == hal::Status::Fault);
    CHECK(p.commandEnable() == hal::Status::Fault);
    (void)p.commandDisable();  // does not clear a fault
    CHECK(p.driveState() == hal::DriveState::Fault);
    stepN(p, 20);
    DOUBLES_EQUAL(0.0, p.velocityMps(), 0.0);  // brake
    CHECK(p.commandFaultReset() == hal::Status::Ok);
    CHECK(p.driveState() == hal::DriveState::SwitchOnDisabled);
    LONGS_EQUAL(hal::drive_fault::kNone, p.faultCode());
    enableNow(p);
    p.injectFault(0);  // no code given: still a fault, with the generic injected code
    LONGS_EQUAL(sim::kInjectedFault, p.faultCode());
}

TEST(JackPlant, Deterministic) {
    sim::JackPlant a, b;
    enableNow(a);
    enableNow(b);
    for (int i = 0; i < 1000; ++i) {
        const double v = 0.02 * std::sin(i * 0.01);
        (void)a.commandVelocity(v);
        (void)b.commandVelocity(v);
        a.step();
        b.step();
    }
    const double la = a.lengthM(), lb = b.lengthM();
    LONGS_EQUAL(0, std::memcmp(&la, &lb, sizeof la));
    LONGS_EQUAL(a.mainCounts(), b.mainCounts());
}

TEST_GROUP(SimClock) {};

TEST(SimClock, AdvancesOnlyWhenTold) {
    sim::SimClock c(1000, sim::kUtcJ2000Ns);
    LONGS_EQUAL(1000, c.monotonicNs());
    LONGS_EQUAL(sim::kUtcJ2000Ns, c.utcNs());
    CHECK(c.waitUntil(6000) == hal::Status::Ok);
    LONGS_EQUAL(6000, c.monotonicNs());
    LONGS_EQUAL(sim::kUtcJ2000Ns + 5000, c.utcNs());
    (void)c.waitUntil(10);  // in the past: no change
    LONGS_EQUAL(6000, c.monotonicNs());
    c.advance(-5);
    LONGS_EQUAL(6000, c.monotonicNs());
    c.setUtc(42);
    LONGS_EQUAL(42, c.utcNs());
    LONGS_EQUAL(6000, c.monotonicNs());
}

namespace {
struct HookLog {
    int calls = 0;
    std::int64_t last = 0;
};
void hook(void* ctx, std::int64_t now) {
    auto* h = static_cast<HookLog*>(ctx);
    ++h->calls;
    h->last = now;
}
}  // namespace

TEST(SimClock, HookAndWakeDelay) {
    sim::SimClock c;
    HookLog h;
    c.setAdvanceHook(&hook, &h);
    (void)c.waitUntil(5'000'000);
    LONGS_EQUAL(1, h.calls);
    LONGS_EQUAL(5'000'000, h.last);
    c.setWakeDelayNs(1'000);
    (void)c.waitUntil(10'000'000);
    LONGS_EQUAL(10'001'000, c.monotonicNs());
    LONGS_EQUAL(2, h.calls);
}

TEST(SimClock, CpuTimerIsDeterministic) {
    sim::SimCpuTimer t(7);
    LONGS_EQUAL(0, t.nowNs());
    LONGS_EQUAL(7, t.nowNs());
    t.charge(100);
    LONGS_EQUAL(114, t.nowNs());
}

TEST_GROUP(SimHal) {};

TEST(SimHal, DriveForwardsToThePlant) {
    sim::JackPlant p;
    sim::SimJackDrive d(p);
    hal::JackDrive& drive = d;
    CHECK(drive.setVelocity(0.01) == hal::Status::NotReady);
    CHECK(drive.enable() == hal::Status::Ok);
    stepN(p, 3);
    CHECK(drive.state() == hal::DriveState::OperationEnabled);
    CHECK(drive.setVelocity(0.01) == hal::Status::Ok);
    DOUBLES_EQUAL(0.01, p.setpointMps(), 0.0);
    d.failNextRequests(1);
    CHECK(drive.setVelocity(0.005) == hal::Status::QueueFull);
    DOUBLES_EQUAL(0.01, p.setpointMps(), 0.0);
    CHECK(drive.setVelocity(0.005) == hal::Status::Ok);
    d.injectFault(hal::drive_fault::kFollowingError);
    CHECK(drive.state() == hal::DriveState::Fault);
    LONGS_EQUAL(hal::drive_fault::kFollowingError, drive.faultCode());
    CHECK(drive.faultReset() == hal::Status::Ok);
    CHECK(drive.state() == hal::DriveState::SwitchOnDisabled);
}

TEST(SimHal, DriveOfflineTimesOutAndTripsItsWatchdog) {
    sim::JackPlant p;
    sim::SimJackDrive d(p);
    (void)d.enable();
    stepN(p, 3);
    d.setOffline(true);
    CHECK(d.setVelocity(0.01) == hal::Status::Timeout);
    CHECK(d.state() == hal::DriveState::NotReady);
    CHECK(p.driveState() == hal::DriveState::Fault);
    LONGS_EQUAL(hal::drive_fault::kCommunication, p.faultCode());
    d.setOffline(false);
    LONGS_EQUAL(hal::drive_fault::kCommunication, d.faultCode());
}

TEST(SimHal, EncodersReadThePlant) {
    sim::SimClock clock(123);
    sim::JackPlant p(sim::JackPlantParams{}, 4.0);
    sim::SimMainEncoder main_enc(p, clock);
    sim::SimAuxEncoder aux_enc(p, clock);
    const hal::EncoderReading r = main_enc.read();
    CHECK(r.valid);
    LONGS_EQUAL(p.mainCounts(), r.counts);
    LONGS_EQUAL(123, r.timestamp_ns);
    LONGS_EQUAL(p.auxCounts(), aux_enc.read().counts);
    DOUBLES_EQUAL(4.0, aux_enc.scale().toMetres(aux_enc.read().counts), aux_enc.scale().metres_per_count);
}

TEST(SimHal, EncoderFaults) {
    sim::SimClock clock;
    sim::JackPlant p(sim::JackPlantParams{}, 4.0);
    sim::SimMainEncoder e(p, clock);
    const std::int64_t c0 = e.read().counts;
    e.setStuck(true);
    p.setLength(4.1);
    LONGS_EQUAL(c0, e.read().counts);
    CHECK(e.read().valid);
    e.setStuck(false);
    LONGS_EQUAL(p.mainCounts(), e.read().counts);
    e.setBiasCounts(50);
    LONGS_EQUAL(p.mainCounts() + 50, e.read().counts);
    e.setBiasCounts(0);
    e.setInvalid(true);
    CHECK_FALSE(e.read().valid);
    e.setInvalid(false);
    // Noise: within the amplitude, not constant, repeatable with the same seed.
    e.setNoise(3, 42);
    std::array<std::int64_t, 50> first{};
    bool varied = false;
    for (auto& c : first) {
        c = e.read().counts - p.mainCounts();
        CHECK(c >= -3 && c <= 3);
        varied = varied || c != first[0];
    }
    CHECK(varied);
    e.setNoise(3, 42);
    for (auto c : first) LONGS_EQUAL(c, e.read().counts - p.mainCounts());
    // Bias cannot push a reading outside the device range.
    e.setNoise(0, 1);
    e.setBiasCounts(std::int64_t{1} << 40);
    LONGS_EQUAL(e.scale().max_count, e.read().counts);
}

TEST(SimHal, LimitSwitches) {
    sim::SimClock clock(77);
    std::array<sim::JackPlant, 6> plants;
    std::array<const sim::JackPlant*, 6> ptrs{};
    for (std::size_t i = 0; i < 6; ++i) ptrs[i] = &plants[i];
    plants[2].setLength(2.8);
    plants[4].setLength(6.2);
    sim::SimLimitSwitches sw(ptrs, clock);
    hal::LimitSnapshot s;
    CHECK(sw.read(s) == hal::Status::Ok);
    CHECK(s.valid);
    LONGS_EQUAL(1u << 2, s.jack_low_mask);
    LONGS_EQUAL(1u << 4, s.jack_high_mask);
    LONGS_EQUAL(0, s.ujoint_mask);
    LONGS_EQUAL(77, s.timestamp_ns);
    sw.setUJointMask(0xF001);  // bits above 11 are not u-joints
    sw.setEstop(true);
    (void)sw.read(s);
    LONGS_EQUAL(0x001, s.ujoint_mask);
    CHECK(s.estop);
    hal::LimitSnapshot stuck_off;
    stuck_off.jack_low_mask = 1u << 2;  // a switch stuck open: the jack at its end is not reported
    sw.forceClear(stuck_off);
    hal::LimitSnapshot stuck_on;
    stuck_on.ujoint_mask = 1u << 7;
    sw.forceTripped(stuck_on);
    (void)sw.read(s);
    LONGS_EQUAL(0, s.jack_low_mask);
    LONGS_EQUAL(0x081, s.ujoint_mask);
    sw.setOffline(true);
    CHECK(sw.read(s) == hal::Status::Timeout);
    CHECK_FALSE(s.valid);
    CHECK(s.anyTripped());
}

TEST(SimHal, TemperaturesAndWeather) {
    sim::SimClock clock;
    sim::SimTemperatures t(clock, 285.0);
    CHECK(t.setJack(5, 2, std::numeric_limits<double>::quiet_NaN()) == hal::Status::Ok);  // open sensor
    CHECK(t.setJack(6, 0, 280.0) == hal::Status::Invalid);
    CHECK(t.setCone(4, 280.0) == hal::Status::Invalid);
    CHECK(t.setCone(3, 280.0) == hal::Status::Ok);
    hal::TemperatureSnapshot s;
    CHECK(t.read(s) == hal::Status::Ok);
    CHECK_FALSE(s.jack[5][2].valid);
    CHECK(s.jack[5][1].valid);
    DOUBLES_EQUAL(285.0, s.jack[0][0].kelvin, 0.0);
    DOUBLES_EQUAL(280.0, s.cone[3].kelvin, 0.0);
    CHECK(s.ambient.valid);
    t.setOffline(true);
    CHECK(t.read(s) == hal::Status::Timeout);
    CHECK_FALSE(s.jack[0][0].valid);

    sim::SimWeather w(clock);
    hal::WeatherReading r;
    CHECK(w.read(r) == hal::Status::Ok);
    CHECK(r.valid);
    DOUBLES_EQUAL(68000.0, r.pressure_pa, 0.0);
    w.setWind(25.0, 1.0);
    (void)w.read(r);
    DOUBLES_EQUAL(25.0, r.wind_speed_mps, 0.0);
    w.setOffline(true);
    CHECK(w.read(r) == hal::Status::Timeout);
    CHECK_FALSE(r.valid);
}

namespace {
struct World {
    std::array<sim::JackPlant, 6> plants;
    std::array<sim::SimJackDrive, 6> drives{{sim::SimJackDrive(plants[0]), sim::SimJackDrive(plants[1]),
                                             sim::SimJackDrive(plants[2]), sim::SimJackDrive(plants[3]),
                                             sim::SimJackDrive(plants[4]), sim::SimJackDrive(plants[5])}};
    std::int64_t plant_time_ns = 0;
    int servo_runs = 0;
};
// Lock-step: the plant integrates whole 5 ms steps up to the clock's time.
void stepPlants(void* ctx, std::int64_t now_ns) {
    auto* w = static_cast<World*>(ctx);
    for (int guard = 0; guard < 1000 && w->plant_time_ns + fw::kTickNs <= now_ns; ++guard) {
        for (auto& p : w->plants) p.step();
        w->plant_time_ns += fw::kTickNs;
    }
}
void servoTask(void* ctx) {
    auto* w = static_cast<World*>(ctx);
    ++w->servo_runs;
    for (auto& d : w->drives) {
        if (d.state() != hal::DriveState::OperationEnabled) (void)d.enable();
        else (void)d.setVelocity(0.010);
    }
}
}  // namespace

TEST(SimHal, LockStepRunWithTheSchedulerAllocatesNothing) {
    World w;
    sim::SimClock clock;
    clock.setAdvanceHook(&stepPlants, &w);
    sim::SimCpuTimer cpu;
    fw::Scheduler sched(cpu);
    const std::array<fw::TaskSpec, 1> table{{{"servo", 1, 0, 1500, &servoTask}}};
    CHECK(sched.init(table, &w) == hal::Status::Ok);
    fw::TickLoop loop(sched, clock);
    loop.start(fw::kTickNs);
    testsupport::AllocationScope scope;
    for (int i = 0; i < 2000; ++i) CHECK(loop.step() == hal::Status::Ok);  // 10 s simulated
    LONGS_EQUAL(0, scope.count());
    LONGS_EQUAL(2000, w.servo_runs);
    LONGS_EQUAL(0, sched.stats().missed_ticks);
    // ~10 s at 10 mm/s minus the enable and acceleration time: about 0.1 m.
    DOUBLES_EQUAL(4.8 + 0.0985, w.plants[3].lengthM(), 0.002);
}
