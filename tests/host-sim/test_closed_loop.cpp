// Closed-loop tests of the controller against the simulated mount (host-sim plant, lock-step).
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/run.hpp"
#include "tests/support/alloc_counter.hpp"

using namespace sim;

namespace {
double skyError(const kin::MountAngles& a, const kin::MountAngles& b) {
    return kin::directionFromAzEl(a.az, a.el).cross(kin::directionFromAzEl(b.az, b.el)).norm();
}
fw::Command preset(double az_deg, double el_deg, double hp_deg) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az_deg * kin::kDeg;
    c.el = el_deg * kin::kDeg;
    c.hexpol = hp_deg * kin::kDeg;
    return c;
}
// Runs until the mode manager has no path left (or the cap), returns the max true jack speed.
double runUntilArrived(SimBoard& b, double cap_s) {
    double vmax = 0;
    b.step();  // the command is taken by the comms task
    for (int n = 0; (b.controller().modes().moving() || b.controller().commandPending()) && n < cap_s * 200; ++n) {
        b.step();
        for (double v : b.truth().speed) vmax = std::fmax(vmax, std::fabs(v));
    }
    return vmax;
}
SimConfig neutralStart() {
    SimConfig c;
    c.start_stowed = false;
    c.real_cpu_timer = false;
    return c;
}
}  // namespace

TEST_GROUP(SimClosedLoop) {};

TEST(SimClosedLoop, PresetArrivesAndSettlesToOneMicronAndOneArcsec) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    CHECK(b.controller().submit(preset(200, 50, 10)));
    double vmax = runUntilArrived(b, 300);
    CHECK_FALSE(b.controller().modes().moving());
    for (int n = 0; n < 2 * 200; ++n) b.step();  // 2 s after arrival
    const fw::ServoState& s = b.controller().servo().state();
    for (double f : s.following) CHECK(std::fabs(f) <= 1e-6);
    const Truth& t = b.truth();
    CHECK(skyError(kin::MountAngles{200 * kin::kDeg, 50 * kin::kDeg, 0}, t.angles) <= 1.0 * kin::kArcsec);
    DOUBLES_EQUAL(10 * kin::kDeg, t.angles.hexpol, 1.0 * kin::kArcsec);
    CHECK(vmax <= 0.020);
    CHECK(vmax > 0.005);  // it really moved at speed
    CHECK_EQUAL(0u, s.faults | b.controller().safetyFaults());
}

TEST(SimClosedLoop, StowEndsWithEveryJackWithinOneMillimetreOfStow) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    fw::Command c;
    c.kind = fw::Command::Kind::Stow;
    CHECK(b.controller().submit(c));
    double vmax = runUntilArrived(b, 400);
    for (int n = 0; n < 200; ++n) b.step();
    for (double L : b.truth().length) DOUBLES_EQUAL(2.8, L, 1e-3);
    CHECK(vmax <= 0.020);
}

// The default scenario: no jack above 20 mm/s in any phase, no limit touched, no fault.
TEST(SimClosedLoop, DefaultScenarioKeepsJacksBelowTwentyMillimetresPerSecond) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    SimBoard b(cfg);
    CHECK(b.init());
    Scenario sc;
    std::string err;
    CHECK(parseScenario(kDefaultScenario, "default", sc, err));
    RunResult r = runScenario(b, sc, RunOptions());
    CHECK(r.phases.size() >= 3);
    double vmax = 0;
    for (const auto& p : r.phases) {
        vmax = std::fmax(vmax, p.max_speed_mps);
        CHECK_EQUAL(0u, p.limit_ticks);
        CHECK_EQUAL(0u, p.faults);
    }
    CHECK(vmax <= 0.020);
    CHECK(vmax > 0.015);
    for (double L : b.truth().length) DOUBLES_EQUAL(2.8, L, 1e-3);  // ends stowed
}

// The planner is told the jacks are 3x faster than they are, so the servo must slow the path:
// while a jack is saturated the pointing stays on the great circle within 1 arcsec.
TEST(SimClosedLoop, CoordinatedSaturationKeepsThePointingOnItsPath) {
    SimConfig cfg = neutralStart();
    cfg.limits.leg_speed_mps = 0.060;
    cfg.limits.sky_rate = 3.0 * kin::kDeg;
    cfg.limits.sky_accel = 1.0 * kin::kDeg;
    SimBoard b(cfg);
    CHECK(b.init());
    CHECK(b.controller().submit(preset(90, 40, 0)));
    const kin::Vec3 a = kin::Vec3::UnitZ(), z = kin::directionFromAzEl(90 * kin::kDeg, 40 * kin::kDeg);
    const kin::Vec3 n = a.cross(z).normalized();  // normal of the path's great circle
    int saturated = 0;
    double worst = 0, vmax = 0;
    b.step();
    for (int k = 0; (b.controller().modes().moving() || b.controller().commandPending()) && k < 200 * 300; ++k) {
        b.step();
        const fw::ServoState& s = b.controller().servo().state();
        for (double v : b.truth().speed) vmax = std::fmax(vmax, std::fabs(v));
        if (s.time_scale < 0.999) {
            ++saturated;
            const kin::Vec3 p = kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
            worst = std::fmax(worst, std::fabs(std::asin(p.dot(n))));
        }
    }
    CHECK(saturated > 200);            // at least a second of saturated motion
    CHECK(worst <= 1.0 * kin::kArcsec);
    CHECK(vmax <= 0.020);
}

// Ten simulated minutes of the whole loop (all tasks) after initialisation: no heap allocation.
TEST(SimClosedLoop, TenMinutesOfTheWholeLoopAllocateNothing) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    SimBoard b(cfg);
    CHECK(b.init());
    fw::Command stow;
    stow.kind = fw::Command::Kind::Stow;
    testsupport::AllocationScope scope;
    b.controller().submit(preset(120, 45, 0));
    fw::TelemetryRecord rec;
    int records = 0;
    for (int k = 0; k < 200 * 600; ++k) {
        if (k == 200 * 300) b.controller().submit(preset(300, 75, 20));
        if (k == 200 * 480) b.controller().submit(stow);
        b.step();
        while (b.controller().telemetry().pop(rec)) ++records;
    }
    CHECK_EQUAL(0u, scope.count());
    CHECK_EQUAL(6000, records);  // 10 Hz for 600 s
}

namespace {
std::uint64_t runDefaultHash(std::size_t& bytes) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    SimBoard b(cfg);
    b.init();
    Scenario sc;
    std::string err;
    parseScenario(kDefaultScenario, "default", sc, err);
    char* buf = nullptr;
    std::size_t len = 0;
    std::FILE* f = open_memstream(&buf, &len);
    writeCsvHeader(f, false);
    RunOptions opt;
    opt.telemetry_csv = f;
    runScenario(b, sc, opt);
    std::fclose(f);
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (std::size_t i = 0; i < len; ++i) h = (h ^ static_cast<unsigned char>(buf[i])) * 1099511628211ull;
    bytes = len;
    std::free(buf);
    return h;
}
}  // namespace

TEST(SimClosedLoop, TwoRunsOfTheDefaultScenarioGiveIdenticalTelemetry) {
    std::size_t n1 = 0, n2 = 0;
    std::uint64_t h1 = runDefaultHash(n1), h2 = runDefaultHash(n2);
    CHECK(n1 > 100000);  // a real telemetry file
    CHECK_EQUAL(n1, n2);
    CHECK(h1 == h2);
}
