// fw::Scheduler: the cooperative 5 ms tick scheduler (docs/scheduler.md) with its constexpr task
// table, per-task timing statistics (overruns, slips) and fw::TickLoop, the absolute-deadline run loop.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "hal/clock.hpp"
#include "hal/status.hpp"

namespace fw {

using hal::kTickNs;  // base tick 5 ms (hal/clock.hpp)
using hal::kTickS;
using hal::kTicksPerSecond;
constexpr std::size_t kMaxTasks = 16;

using TaskFn = void (*)(void* ctx);

// One row of the task table. Task i is due at ticks start + offset + k * period (mod 2^32), where
// start is the first tick run (0 by default, which makes it (tick - offset) % period == 0 up to the
// 2^32 wrap; after the wrap the spacing stays exactly period). Tasks due in one tick run in table
// order: put servo first, then safety, then comms...
struct TaskSpec {
    const char* name;
    std::uint32_t period_ticks;  // >= 1
    std::uint32_t offset_ticks;  // < period_ticks; spreads slow tasks over different ticks
    std::uint32_t budget_us;     // execution time above this is an overrun
    TaskFn fn;                   // non-null
    void* ctx = nullptr;         // passed to fn; nullptr -> the scheduler's default context
};

// A table is valid when it has 1..kMaxTasks rows, each with a function, period >= 1, offset < period.
constexpr bool taskSpecValid(const TaskSpec& t) {
    return t.fn != nullptr && t.period_ticks >= 1 && t.offset_ticks < t.period_ticks && t.name != nullptr;
}
template <std::size_t N>
constexpr bool taskTableValid(const std::array<TaskSpec, N>& table) {
    if (N == 0 || N > kMaxTasks) return false;
    for (std::size_t i = 0; i < N; ++i)
        if (!taskSpecValid(table[i])) return false;
    return true;
}

// Sum of the table's budgets, us: all tasks due in one tick must fit in it.
template <std::size_t N>
constexpr std::uint64_t taskBudgetsUs(const std::array<TaskSpec, N>& table) {
    std::uint64_t sum = 0;
    for (std::size_t i = 0; i < N; ++i) sum += table[i].budget_us;
    return sum;
}

struct TaskStats {
    std::uint64_t runs = 0;
    std::uint32_t overruns = 0;              // runs with execution time > budget
    std::uint32_t consecutive_overruns = 0;  // overruns in a row, reset by a run within budget
    std::uint32_t max_consecutive_overruns = 0;
    std::uint32_t slips = 0;                 // due instances whose tick was skipped (see docs/scheduler.md)
    std::int64_t last_ns = 0;                // execution time of the last run
    std::int64_t max_ns = 0;
    std::int64_t total_ns = 0;
};

// Fixed-size, trivially copyable: telemetry copies it as is.
struct SchedulerStats {
    std::uint32_t tick = 0;          // the last tick run
    std::uint64_t ticks_run = 0;     // runTick calls
    std::uint32_t missed_ticks = 0;  // ticks skipped because the loop woke up a full period late or more
    std::uint32_t late_wakeups = 0;  // wake-ups that missed at least one tick
    std::int64_t last_wake_latency_ns = 0;  // wake-up time - deadline (TickLoop only)
    std::int64_t max_wake_latency_ns = 0;
    std::int64_t last_tick_exec_ns = 0;     // all tasks of the last tick
    std::int64_t max_tick_exec_ns = 0;
    std::uint32_t task_count = 0;
    std::array<TaskStats, kMaxTasks> tasks{};
};

class Scheduler {
public:
    explicit Scheduler(hal::CpuTimer& cpu) : m_cpu(cpu) {}

    // Load a table (copied). Invalid if the table is empty, too long or has a bad row; then nothing runs.
    hal::Status init(const TaskSpec* table, std::size_t count, void* default_ctx = nullptr);
    template <std::size_t N>
    hal::Status init(const std::array<TaskSpec, N>& table, void* default_ctx = nullptr) {
        return init(table.data(), N, default_ctx);
    }

    // Run every task due at `tick`, in table order, timing each with the CpuTimer. Ticks are meant to
    // increase by one per call; a gap (unsigned difference > 1 from the previous call) counts the
    // skipped ticks as missed_ticks, each task's skipped due instances as slips, and a task with a
    // skipped instance runs once at this tick (late) before its grid resumes. The first call (or the
    // first after start()) anchors the grid. Returns the number of tasks run.
    std::size_t runTick(std::uint32_t tick);
    // Re-anchor the grid: the next runTick(first_tick) is tick 0 of every task's period.
    void start(std::uint32_t first_tick);

    // Recorded by TickLoop: how late the loop woke up relative to its deadline.
    void noteWakeLatency(std::int64_t latency_ns);

    const SchedulerStats& stats() const { return m_stats; }
    const TaskStats& taskStats(std::size_t i) const { return m_stats.tasks[i < kMaxTasks ? i : 0]; }
    std::uint32_t consecutiveOverruns(std::size_t i) const { return taskStats(i).consecutive_overruns; }
    // Index of the task called `name`, or -1.
    int findTask(const char* name) const;
    std::size_t taskCount() const { return m_count; }
    const TaskSpec& task(std::size_t i) const { return m_tasks[i < kMaxTasks ? i : 0]; }
    // Zero every counter and time (not the schedule).
    void resetStats();

private:
    hal::CpuTimer& m_cpu;
    std::array<TaskSpec, kMaxTasks> m_tasks{};
    std::array<std::uint32_t, kMaxTasks> m_next_due{};  // next tick on each task's grid
    std::size_t m_count = 0;
    void* m_default_ctx = nullptr;
    bool m_started = false;
    std::uint32_t m_last_tick = 0;
    SchedulerStats m_stats{};
};

// The run loop: waits on Clock::waitUntil(absolute deadline) for each tick and calls runTick.
// If it wakes up k >= 1 full periods after the deadline, k ticks are skipped (missed) and the tick
// counter and deadlines jump forward so the loop stays on the time grid instead of bursting.
class TickLoop {
public:
    TickLoop(Scheduler& scheduler, hal::Clock& clock, std::int64_t period_ns = kTickNs)
        : m_scheduler(scheduler), m_clock(clock), m_period_ns(period_ns) {}

    // First deadline = first_deadline_ns (absolute, monotonic) carrying tick first_tick.
    void start(std::int64_t first_deadline_ns, std::uint32_t first_tick = 0);
    // Wait for the next deadline and run its tick. Returns the waitUntil status (the tick is not
    // run when it is not Ok).
    hal::Status step();
    std::uint32_t nextTick() const { return m_next_tick; }
    std::int64_t nextDeadlineNs() const { return m_next_deadline_ns; }

private:
    Scheduler& m_scheduler;
    hal::Clock& m_clock;
    std::int64_t m_period_ns;
    std::int64_t m_next_deadline_ns = 0;
    std::uint32_t m_next_tick = 0;
};

}  // namespace fw
