// The simulation over the firmware's CANopen path (SimConfig::canopen): the default scenario gives the
// same results as the direct simulated HAL.
#include "CppUTest/TestHarness.h"
#include "host-sim/run.hpp"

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
