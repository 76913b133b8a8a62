// fw::Scheduler and fw::TickLoop: table validation, period/offset grid, order within a tick,
// timing statistics, overruns, slips/missed ticks, the 2^32 tick wrap, absolute deadlines, no heap.
#include "firmware/scheduler.hpp"
#include "tests/fakes/fake_clock.hpp"
#include "tests/support/alloc_counter.hpp"

#include "CppUTest/TestHarness.h"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

namespace {

struct Log {
    fakes::FakeCpuTimer* cpu = nullptr;
    std::array<int, 64> order{};  // task ids in call order within the current tick
    int n = 0;
    std::array<std::int64_t, 8> cost_ns{};  // simulated execution time per task id
    std::array<int, 8> calls{};
    std::array<std::uint32_t, 8> last_tick{};
    std::uint32_t tick = 0;
    // Ticks at which task 5 ran (for interval checks).
    std::array<std::uint32_t, 32> t5_ticks{};
    int t5_n = 0;
};

template <int Id>
void task(void* ctx) {
    Log& log = *static_cast<Log*>(ctx);
    if (log.n < static_cast<int>(log.order.size())) log.order[static_cast<std::size_t>(log.n++)] = Id;
    ++log.calls[Id];
    log.last_tick[Id] = log.tick;
    if (Id == 5 && log.t5_n < static_cast<int>(log.t5_ticks.size())) log.t5_ticks[static_cast<std::size_t>(log.t5_n++)] = log.tick;
    if (log.cpu != nullptr) log.cpu->advance(log.cost_ns[Id]);
}

// The shape of the firmware table (docs/architecture.md, the task table).
constexpr std::array<fw::TaskSpec, 6> kTable{{
    {"servo", 1, 0, 1500, &task<0>},
    {"safety", 1, 0, 500, &task<1>},
    {"comms", 1, 0, 500, &task<2>},
    {"telemetry", 20, 0, 1000, &task<3>},
    {"slow_corr", 200, 1, 2000, &task<4>},
    {"housekeeping", 200, 3, 2000, &task<5>},
}};
static_assert(fw::taskTableValid(kTable), "the table is checked at compile time");

struct Fixture {
    fakes::FakeCpuTimer cpu;
    fw::Scheduler sched{cpu};
    Log log;
    Fixture() {
        log.cpu = &cpu;
        (void)sched.init(kTable, &log);
    }
    std::size_t run(std::uint32_t tick) {
        log.tick = tick;
        log.n = 0;
        return sched.runTick(tick);
    }
};

}  // namespace

TEST_GROUP(Scheduler) {};

TEST(Scheduler, RejectsInvalidTables) {
    fakes::FakeCpuTimer cpu;
    fw::Scheduler s(cpu);
    const fw::TaskSpec zero_period[] = {{"a", 0, 0, 100, &task<0>}};
    const fw::TaskSpec bad_offset[] = {{"a", 4, 4, 100, &task<0>}};
    const fw::TaskSpec no_fn[] = {{"a", 1, 0, 100, nullptr}};
    CHECK(s.init(zero_period, 1) == hal::Status::Invalid);
    CHECK(s.init(bad_offset, 1) == hal::Status::Invalid);
    CHECK(s.init(no_fn, 1) == hal::Status::Invalid);
    CHECK(s.init(kTable.data(), 0) == hal::Status::Invalid);
    CHECK(s.init(kTable.data(), fw::kMaxTasks + 1) == hal::Status::Invalid);
    LONGS_EQUAL(0, s.runTick(0));  // nothing loaded, nothing runs
    static_assert(!fw::taskTableValid(std::array<fw::TaskSpec, 1>{{{"a", 4, 4, 1, &task<0>}}}), "offset >= period");
    CHECK(s.init(kTable) == hal::Status::Ok);
    LONGS_EQUAL(6, s.taskCount());
    LONGS_EQUAL(3, s.findTask("telemetry"));
    LONGS_EQUAL(-1, s.findTask("nope"));
}

TEST(Scheduler, PeriodAndOffsetGrid) {
    Fixture f;
    for (std::uint32_t t = 0; t < 400; ++t) f.run(t);
    LONGS_EQUAL(400, f.log.calls[0]);
    LONGS_EQUAL(400, f.log.calls[1]);
    LONGS_EQUAL(400, f.log.calls[2]);
    LONGS_EQUAL(20, f.log.calls[3]);   // 10 Hz
    LONGS_EQUAL(2, f.log.calls[4]);    // 1 Hz
    LONGS_EQUAL(2, f.log.calls[5]);
    LONGS_EQUAL(380, f.log.last_tick[3]);
    LONGS_EQUAL(201, f.log.last_tick[4]);  // offset 1
    LONGS_EQUAL(3, f.log.t5_ticks[0]);     // offset 3
    LONGS_EQUAL(203, f.log.t5_ticks[1]);
    LONGS_EQUAL(400 * 3 + 20 + 2 + 2, static_cast<long>(f.sched.taskStats(0).runs + f.sched.taskStats(1).runs +
                                                         f.sched.taskStats(2).runs + f.sched.taskStats(3).runs +
                                                         f.sched.taskStats(4).runs + f.sched.taskStats(5).runs));
    LONGS_EQUAL(0, f.sched.stats().missed_ticks);
    LONGS_EQUAL(0, f.sched.taskStats(5).slips);
}

TEST(Scheduler, TableOrderWithinATick) {
    Fixture f;
    LONGS_EQUAL(4, f.run(0));  // servo, safety, comms, telemetry
    LONGS_EQUAL(4, f.log.n);
    LONGS_EQUAL(0, f.log.order[0]);
    LONGS_EQUAL(1, f.log.order[1]);
    LONGS_EQUAL(2, f.log.order[2]);
    LONGS_EQUAL(3, f.log.order[3]);
    LONGS_EQUAL(4, f.run(1));  // servo, safety, comms, slow_corr
    LONGS_EQUAL(4, f.log.order[3]);
    LONGS_EQUAL(3, f.run(2));
}

TEST(Scheduler, ExecutionTimeStatistics) {
    Fixture f;
    f.log.cost_ns[0] = 700'000;
    f.run(0);
    f.log.cost_ns[0] = 1'200'000;
    f.run(1);
    f.log.cost_ns[0] = 300'000;
    f.run(2);
    const fw::TaskStats& s = f.sched.taskStats(0);
    LONGS_EQUAL(3, s.runs);
    LONGS_EQUAL(300'000, s.last_ns);
    LONGS_EQUAL(1'200'000, s.max_ns);
    LONGS_EQUAL(2'200'000, s.total_ns);
    LONGS_EQUAL(0, s.overruns);
    // The whole tick (all tasks) is timed too.
    LONGS_EQUAL(300'000, f.sched.stats().last_tick_exec_ns);
    LONGS_EQUAL(1'200'000, f.sched.stats().max_tick_exec_ns);
    LONGS_EQUAL(2, f.sched.stats().tick);
    LONGS_EQUAL(3, f.sched.stats().ticks_run);
}

TEST(Scheduler, TimerReadCostIsAttributedToTheTask) {
    Fixture f;
    f.cpu.step_per_read_ns = 10;  // each nowNs() moves 10 ns: a task's time is one read apart
    f.run(0);
    LONGS_EQUAL(10, f.sched.taskStats(0).last_ns);
}

TEST(Scheduler, OverrunsAndConsecutiveCounter) {
    Fixture f;
    f.log.cost_ns[0] = 1'500'000;  // exactly the budget: not an overrun
    f.run(0);
    LONGS_EQUAL(0, f.sched.taskStats(0).overruns);
    f.log.cost_ns[0] = 1'500'001;
    f.run(1);
    f.run(2);
    f.run(3);
    LONGS_EQUAL(3, f.sched.taskStats(0).overruns);
    LONGS_EQUAL(3, f.sched.consecutiveOverruns(0));
    LONGS_EQUAL(0, f.sched.taskStats(1).overruns);  // other tasks unaffected
    f.log.cost_ns[0] = 100'000;
    f.run(4);
    LONGS_EQUAL(0, f.sched.consecutiveOverruns(0));  // reset by a run within budget
    LONGS_EQUAL(3, f.sched.taskStats(0).overruns);
    LONGS_EQUAL(3, f.sched.taskStats(0).max_consecutive_overruns);
    f.log.cost_ns[0] = 2'000'000;
    f.run(5);
    LONGS_EQUAL(1, f.sched.consecutiveOverruns(0));
    LONGS_EQUAL(3, f.sched.taskStats(0).max_consecutive_overruns);
}

TEST(Scheduler, SkippedTicksCountMissedTicksAndSlips) {
    Fixture f;
    f.run(0);
    f.run(1);
    // Ticks 2..22 skipped (the loop woke up 21 ticks late): telemetry's tick 20 and
    // housekeeping's tick 3 were skipped; slow_corr (next due 201) was not affected.
    LONGS_EQUAL(5, f.run(23));  // servo, safety, comms + late telemetry + late housekeeping
    LONGS_EQUAL(21, f.sched.stats().missed_ticks);
    LONGS_EQUAL(1, f.sched.stats().late_wakeups);
    LONGS_EQUAL(21, f.sched.taskStats(0).slips);
    LONGS_EQUAL(1, f.sched.taskStats(3).slips);
    LONGS_EQUAL(1, f.sched.taskStats(5).slips);
    LONGS_EQUAL(0, f.sched.taskStats(4).slips);
    LONGS_EQUAL(3, f.log.order[3]);
    LONGS_EQUAL(5, f.log.order[4]);
    // The grid resumes where it was: telemetry next at 40, housekeeping at 203.
    for (std::uint32_t t = 24; t < 40; ++t) f.run(t);
    LONGS_EQUAL(2, f.log.calls[3]);
    f.run(40);
    LONGS_EQUAL(3, f.log.calls[3]);
    LONGS_EQUAL(1, f.sched.taskStats(3).slips);
    LONGS_EQUAL(21, f.sched.stats().missed_ticks);
}

TEST(Scheduler, SeveralSkippedInstancesOfOneTaskAreAllCounted) {
    Fixture f;
    f.run(0);
    f.run(65);  // telemetry instances 20, 40, 60 skipped; it runs once, late
    LONGS_EQUAL(3, f.sched.taskStats(3).slips);
    LONGS_EQUAL(2, f.log.calls[3]);
    for (std::uint32_t t = 66; t <= 80; ++t) f.run(t);
    LONGS_EQUAL(3, f.log.calls[3]);  // back on the grid at 80
    LONGS_EQUAL(80, f.log.last_tick[3]);
}

TEST(Scheduler, TickWrapAt2To32KeepsExactPeriods) {
    Fixture f;
    const std::uint32_t start = 0xFFFFFFFFu - 250u;
    f.sched.start(start);
    for (std::uint32_t i = 0; i < 700; ++i) f.run(start + i);  // wraps after 251 ticks
    LONGS_EQUAL(700, f.log.calls[0]);
    LONGS_EQUAL(0, f.sched.stats().missed_ticks);
    LONGS_EQUAL(4, f.log.t5_n);  // start+3, +203, +403, +603
    for (int k = 1; k < f.log.t5_n; ++k)
        LONGS_EQUAL(200, f.log.t5_ticks[static_cast<std::size_t>(k)] - f.log.t5_ticks[static_cast<std::size_t>(k - 1)]);
    LONGS_EQUAL(start + 203u, f.log.t5_ticks[1]);  // = 0xFFFFFFFF - 47: before the wrap
    LONGS_EQUAL(static_cast<std::uint32_t>(start + 403u), f.log.t5_ticks[2]);  // after the wrap
    LONGS_EQUAL(35, f.log.calls[3]);
    LONGS_EQUAL(0, f.sched.taskStats(3).slips);
}

TEST(Scheduler, SkipAcrossTheWrapIsCountedByUnsignedDifference) {
    Fixture f;
    f.run(0xFFFFFFFEu);
    f.run(0xFFFFFFFFu);
    f.run(2u);  // ticks 0 and 1 skipped
    LONGS_EQUAL(2, f.sched.stats().missed_ticks);
    LONGS_EQUAL(2, f.sched.taskStats(0).slips);
}

TEST(Scheduler, ResetStatsKeepsTheSchedule) {
    Fixture f;
    f.log.cost_ns[0] = 2'000'000;
    for (std::uint32_t t = 0; t < 5; ++t) f.run(t);
    f.sched.resetStats();
    LONGS_EQUAL(0, f.sched.taskStats(0).runs);
    LONGS_EQUAL(0, f.sched.taskStats(0).overruns);
    LONGS_EQUAL(6, f.sched.stats().task_count);
    f.run(5);
    LONGS_EQUAL(1, f.sched.taskStats(0).runs);
    LONGS_EQUAL(0, f.sched.stats().missed_ticks);
}

TEST(Scheduler, StatsAreAFixedTriviallyCopyableStruct) {
    CHECK(std::is_trivially_copyable<fw::SchedulerStats>::value);
    Fixture f;
    f.run(0);
    fw::SchedulerStats copy;
    std::memcpy(&copy, &f.sched.stats(), sizeof copy);
    LONGS_EQUAL(1, copy.tasks[3].runs);
}

TEST(Scheduler, NoHeapOverALongRun) {
    Fixture f;
    testsupport::AllocationScope scope;
    for (std::uint32_t t = 0; t < 20000; ++t) f.run(t);
    LONGS_EQUAL(0, scope.count());
    LONGS_EQUAL(20000, f.log.calls[0]);
}

TEST_GROUP(TickLoop) {};

TEST(TickLoop, WaitsOnAbsoluteDeadlines) {
    Fixture f;
    fakes::FakeClock clock;
    clock.now_ns = 1'000'000'000;
    fw::TickLoop loop(f.sched, clock);
    loop.start(clock.now_ns + fw::kTickNs);
    for (int i = 0; i < 10; ++i) {
        f.log.tick = loop.nextTick();
        CHECK(loop.step() == hal::Status::Ok);
        clock.advance(1'000'000);  // the tick's work takes 1 ms of wall time: must not drift the grid
    }
    LONGS_EQUAL(1'000'000'000 + 10 * fw::kTickNs, clock.last_deadline_ns);
    LONGS_EQUAL(10, f.log.calls[0]);
    LONGS_EQUAL(10, loop.nextTick());
    LONGS_EQUAL(0, f.sched.stats().missed_ticks);
}

TEST(TickLoop, LateWakeupWithinAPeriodIsLatencyNotASlip) {
    Fixture f;
    fakes::FakeClock clock;
    fw::TickLoop loop(f.sched, clock);
    loop.start(fw::kTickNs);
    (void)loop.step();
    clock.next_wake_late_ns = 4'000'000;  // 4 ms late: tick 1 still runs, as tick 1
    (void)loop.step();
    LONGS_EQUAL(4'000'000, f.sched.stats().last_wake_latency_ns);
    LONGS_EQUAL(4'000'000, f.sched.stats().max_wake_latency_ns);
    LONGS_EQUAL(0, f.sched.stats().missed_ticks);
    LONGS_EQUAL(1, f.sched.stats().tick);
    (void)loop.step();
    LONGS_EQUAL(0, f.sched.stats().last_wake_latency_ns);  // the deadline grid was not moved
    LONGS_EQUAL(3 * fw::kTickNs, clock.last_deadline_ns);
}

TEST(TickLoop, WakeupPeriodsLateSkipsTicksAndStaysOnGrid) {
    Fixture f;
    fakes::FakeClock clock;
    fw::TickLoop loop(f.sched, clock);
    loop.start(fw::kTickNs);
    (void)loop.step();                            // tick 0 at 5 ms
    clock.next_wake_late_ns = 12'500'000;   // deadline of tick 1 is 10 ms; woke at 22.5 ms
    (void)loop.step();                            // ticks 1 and 2 missed, this runs tick 3
    LONGS_EQUAL(3, f.sched.stats().tick);
    LONGS_EQUAL(2, f.sched.stats().missed_ticks);
    LONGS_EQUAL(2, f.sched.taskStats(0).slips);
    LONGS_EQUAL(4, loop.nextTick());
    LONGS_EQUAL(25'000'000, loop.nextDeadlineNs());  // tick 4 at 5 ms + 4 * 5 ms
    (void)loop.step();
    LONGS_EQUAL(4, f.sched.stats().tick);
    LONGS_EQUAL(2, f.sched.stats().missed_ticks);
}

TEST(TickLoop, FailedWaitRunsNothing) {
    Fixture f;
    fakes::FakeClock clock;
    fw::TickLoop loop(f.sched, clock);
    loop.start(fw::kTickNs);
    clock.wait_status = hal::Status::Fault;
    CHECK(loop.step() == hal::Status::Fault);
    LONGS_EQUAL(0, f.log.calls[0]);
    LONGS_EQUAL(0, loop.nextTick());
}
