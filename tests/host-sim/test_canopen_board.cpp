// The simulation over the firmware's CANopen path (SimConfig::canopen): the default scenario gives the
// same results as the direct simulated HAL.
#include "CppUTest/TestHarness.h"
#include <limits>
#include "host-sim/sim/run.hpp"

using namespace sim;

namespace {
RunResult runDefault(bool canopen, kin::Lengths& final_len) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = canopen;
    SimBoard b(cfg);
    CHECK(b.init());
    Scenario sc;
    std::string err;
    CHECK(parseScenario(kDefaultScenario, "default", sc, err));
    RunResult r = runScenario(b, sc, RunOptions());
    final_len = b.truth().length;
    return r;
}
// At neutral (not stowed), over the CANopen path, deterministic task timings.
SimConfig neutralOverCanopen() {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    cfg.start_stowed = false;
    return cfg;
}
}  // namespace

TEST_GROUP(SimCanopenBoard) {};

TEST(SimCanopenBoard, DefaultScenarioOverCanopenMatchesTheDirectPath) {
    kin::Lengths ld, lc;
    RunResult d = runDefault(false, ld), c = runDefault(true, lc);
    CHECK_EQUAL(d.phases.size(), c.phases.size());
    for (size_t i = 0; i < d.phases.size(); ++i) {
        DOUBLES_EQUAL(d.phases[i].duration_s, c.phases[i].duration_s, 0.1);  // s (one tick of delay)
        DOUBLES_EQUAL(d.phases[i].max_speed_mps, c.phases[i].max_speed_mps, 1e-4);
        CHECK(c.phases[i].max_speed_mps <= 0.020);
        CHECK_EQUAL(0u, c.phases[i].faults);
        CHECK_EQUAL(0u, c.phases[i].limit_ticks);
    }
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(ld[i], lc[i], 5e-6);  // m: both end stowed, within 5 um
}

// On the CANopen path the supervisor and the servo read temperatures and weather from the sensor node:
// a change of the board's sensors reaches them within one transmission period (20 SYNCs, 100 ms).
TEST(SimCanopenBoard, SensorsReachTheSupervisorOverTheSensorNode) {
    SimBoard b(neutralOverCanopen());
    CHECK(b.init());
    for (int k = 0; k < 30; ++k) b.step();
    const safety::Output& o = b.controller().safetyOutput();
    CHECK_EQUAL(0u, o.active & (safety::causeBit(safety::Cause::WindSensor) | safety::causeBit(safety::Cause::AmbientSensor)));
    b.weather().setWind(35.0, 1.0);
    b.temperatures().setAmbient(std::numeric_limits<double>::quiet_NaN());
    int k = 0;
    while (!(o.active & safety::causeBit(safety::Cause::WindHigh)) && k < 100) { b.step(); ++k; }
    CHECK(o.active & safety::causeBit(safety::Cause::WindHigh));
    CHECK(o.active & safety::causeBit(safety::Cause::AmbientSensor));  // NaN went on the wire as 0x8000
    CHECK(k * 5 <= 105);
    CHECK(o.stow_request);
    hal::WeatherReading w;
    CHECK(b.canopen()->network().sensors().read(w) == hal::Status::Ok);
    DOUBLES_EQUAL(35.0, w.wind_speed_mps, 0.005 + 1e-9);
}

// Over the bus a measurement is one tick old (the encoders answer the previous SYNC; a setpoint acts
// at once: its RPDO goes out just before this tick's SYNC). The servo compares each measurement with
// the setpoint of its own instant (fw::canopen::servoConfig). A star at 15"/s moves 0.075" a tick:
// compared with the newer setpoint, the loop drove the mount a tick ahead of the sky by that.
TEST(SimCanopenBoard, TrackingOverTheBusIsCompensatedForItsDelays) {
    SimBoard b(neutralOverCanopen());
    CHECK(b.init());
    CHECK_EQUAL(1, b.controller().servo().config().measure_delay_ticks);
    fw::Command c;
    c.kind = fw::Command::Kind::TrackRaDec;  // at mid elevation at the board's start time (as track30)
    c.ra = 165 * kin::kDeg;
    c.dec = 10 * kin::kDeg;
    CHECK(b.controller().submit(c));
    int k = 0;
    for (b.step(); (b.controller().modes().joining() || b.controller().commandPending()) && k < 200 * 300; ++k) b.step();
    for (k = 0; k < 200; ++k) b.step();  // 1 s after the join, as the scenario summaries score
    CHECK(b.controller().modes().mode() == fw::Mode::Track);
    CHECK_FALSE(b.controller().modes().joining());
    double worst = 0, worst_follow = 0, sum2 = 0;
    const int n = 200 * 20;
    for (k = 0; k < n; ++k) {
        b.step();
        const fw::ServoState& s = b.controller().servo().state();
        const double e = kin::directionFromAzEl(s.commanded.az, s.commanded.el)
                             .cross(kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el))
                             .norm();
        worst = std::fmax(worst, e);
        sum2 += e * e;
        for (double f : s.following) worst_follow = std::fmax(worst_follow, std::fabs(f));
    }
    CHECK(worst < 0.02 * kin::kArcsec);
    CHECK(std::sqrt(sum2 / n) < 0.01 * kin::kArcsec);
    CHECK(worst_follow < 0.5e-6);  // m: the measurement meets the setpoint of its instant
    CHECK_EQUAL(0u, b.controller().servo().state().faults | b.controller().safetyFaults());
}
