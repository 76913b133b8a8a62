// The latency of a command planned over ticks (docs/modes.md, "Planning over ticks"; docs/icd.md,
// "Reply latency"): from its submission to its result, in ticks, against the bound of its work units
// at the comms task's units a tick; a flood of Presets is taken one plan at a time. Prints the figures.
#include <cstdio>
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/sim_board.hpp"

using namespace sim;

namespace {
SimConfig atNeutral() {
    SimConfig c;
    c.start_stowed = false;
    c.real_cpu_timer = false;
    return c;
}
fw::Command preset(double az, double el, std::uint32_t id) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az * kin::kDeg;
    c.el = el * kin::kDeg;
    c.id = id;
    return c;
}
// Ticks from the submission to the result of command `id` (-1: none within `cap`).
int latency(SimBoard& b, const fw::Command& c, int cap = 2000) {
    CHECK(b.controller().submit(c));
    for (int k = 1; k <= cap; ++k) {
        b.step();
        fw::CommandResult r;
        if (b.controller().resultFor(c.id, r)) return k;
    }
    return -1;
}
// A path's plan at most, in ticks: its units at the comms task's units a tick and the 1 Hz ticks
// (4 a second) that plan nothing.
int boundTicks(int units) {
    const int per = fw::Controller::kCommandUnitsPerTick;
    const int ticks = (units + per - 1) / per;
    return ticks + 4 * (ticks / 200 + 1);
}
}  // namespace

TEST_GROUP(SimCommandLatency) {};

TEST(SimCommandLatency, PresetsAndTrackAreDoneWithinTheirBound) {
    SimBoard b(atNeutral());
    CHECK(b.init());
    const int path = fw::PlanCost::pathMax(fw::ModeLimits().path_samples) + fw::PlanCost::kStart + 1;
    const int at_rest = latency(b, preset(120, 45, 1));
    for (int k = 0; k < 200 * 10; ++k) b.step();  // mid-slew
    CHECK(b.controller().modes().moving());
    const int moving = latency(b, preset(300, 75, 2));
    const int refused = latency(b, preset(10, 29, 3));  // at the target: at once
    fw::CommandResult r;
    CHECK(b.controller().resultFor(3, r));
    CHECK(r != fw::CommandResult::Ok);  // the supervisor or the mode manager, at once
    fw::Command t;
    t.kind = fw::Command::Kind::TrackRaDec;  // at mid elevation at the board's start time (as track30)
    t.ra = 165 * kin::kDeg;
    t.dec = 10 * kin::kDeg;
    t.id = 4;
    const int track = latency(b, t);
    CHECK(b.controller().resultFor(4, r));
    CHECK_TEXT(r == fw::CommandResult::Ok, fw::commandResultText(r));
    std::printf("\n  command latency (ticks of 5 ms): preset at rest %d, preset while slewing %d, refused at the "
                "target %d, star-track %d (bound %d a path)\n",
                at_rest, moving, refused, track, boundTicks(path));
    CHECK(at_rest > 1 && at_rest <= boundTicks(path));
    CHECK(moving > 1 && moving <= boundTicks(path));
    CHECK(refused == 1);
    // Star-track: the time-to-limit search (at most 2000 steps and 40 bisections, each one or two
    // places) and three arrival plans.
    CHECK(track > 1 && track <= boundTicks(3 * path + 2100 * fw::PlanCost::kLimitEval));
}

// A flood: 16 Presets in one tick are planned one after the other, each within its bound; the
// queue is full meanwhile (further submissions refused), and every one gets its result.
TEST(SimCommandLatency, AFloodOfPresetsIsPlannedOneAfterTheOther) {
    SimBoard b(atNeutral());
    CHECK(b.init());
    int queued = 0;
    for (std::uint32_t id = 1; id <= 16; ++id) queued += b.controller().submit(preset(100 + 10.0 * id, 50, id)) ? 1 : 0;
    LONGS_EQUAL(16, queued);
    CHECK_FALSE(b.controller().submit(preset(0, 50, 99)));  // full
    const int path = fw::PlanCost::pathMax(fw::ModeLimits().path_samples) + fw::PlanCost::kStart + 1;
    int ticks = 0, done = 0;
    fw::CommandResult r;
    for (; ticks < 16 * boundTicks(path) && done < 16; ++ticks) {
        b.step();
        while (done < 16 && b.controller().resultFor(static_cast<std::uint32_t>(done + 1), r)) {
            CHECK(r == fw::CommandResult::Ok);
            ++done;
        }
    }
    LONGS_EQUAL(16, done);
    CHECK(ticks > 16);  // one plan at a time, each over several ticks
    std::printf("\n  16 Presets flooded: all done after %d ticks\n", ticks);
}
