#include "firmware/scheduler.hpp"

#include <cstring>

namespace fw {

hal::Status Scheduler::init(const TaskSpec* table, std::size_t count, void* default_ctx) {
    m_count = 0;
    m_started = false;
    m_stats = SchedulerStats{};
    if (table == nullptr || count == 0 || count > kMaxTasks) return hal::Status::Invalid;
    for (std::size_t i = 0; i < count; ++i)
        if (!taskSpecValid(table[i])) return hal::Status::Invalid;
    for (std::size_t i = 0; i < count; ++i) m_tasks[i] = table[i];
    m_count = count;
    m_default_ctx = default_ctx;
    m_stats.task_count = static_cast<std::uint32_t>(count);
    return hal::Status::Ok;
}

void Scheduler::start(std::uint32_t first_tick) {
    for (std::size_t i = 0; i < m_count; ++i) m_next_due[i] = first_tick + m_tasks[i].offset_ticks;
    m_last_tick = first_tick - 1u;
    m_started = true;
}

std::size_t Scheduler::runTick(std::uint32_t tick) {
    if (m_count == 0) return 0;
    if (!m_started) start(tick);
    // Unsigned difference: correct across the 2^32 wrap. A repeated or older tick (gap 0 or "negative")
    // is a caller error; it is treated as no gap.
    const std::uint32_t gap = tick - m_last_tick;
    const std::uint32_t skipped = (gap >= 1u && gap < 0x80000000u) ? gap - 1u : 0u;
    if (skipped > 0) {
        m_stats.missed_ticks += skipped;
        ++m_stats.late_wakeups;
    }
    m_last_tick = tick;
    m_stats.tick = tick;
    ++m_stats.ticks_run;

    const std::int64_t tick_start = m_cpu.nowNs();
    std::size_t ran = 0;
    for (std::size_t i = 0; i < m_count; ++i) {
        const TaskSpec& t = m_tasks[i];
        TaskStats& s = m_stats.tasks[i];
        // ahead = how far this tick is past the task's next due tick (signed view of the unsigned gap).
        const std::uint32_t ahead = tick - m_next_due[i];
        if (ahead >= 0x80000000u) continue;  // next due tick still in the future
        // Instances due strictly before this tick were skipped; the instance at ahead==0 is on time.
        const std::uint32_t late_instances = ahead / t.period_ticks + ((ahead % t.period_ticks) != 0 ? 1u : 0u);
        s.slips += late_instances;
        // Next grid point strictly after this tick.
        m_next_due[i] += (ahead / t.period_ticks + 1u) * t.period_ticks;

        const std::int64_t t0 = m_cpu.nowNs();
        t.fn(t.ctx != nullptr ? t.ctx : m_default_ctx);
        const std::int64_t exec = m_cpu.nowNs() - t0;
        ++ran;
        ++s.runs;
        s.last_ns = exec;
        if (exec > s.max_ns) s.max_ns = exec;
        s.total_ns += exec;
        if (exec > static_cast<std::int64_t>(t.budget_us) * 1000) {
            ++s.overruns;
            ++s.consecutive_overruns;
            if (s.consecutive_overruns > s.max_consecutive_overruns)
                s.max_consecutive_overruns = s.consecutive_overruns;
        } else {
            s.consecutive_overruns = 0;
        }
    }
    const std::int64_t tick_exec = m_cpu.nowNs() - tick_start;
    m_stats.last_tick_exec_ns = tick_exec;
    if (tick_exec > m_stats.max_tick_exec_ns) m_stats.max_tick_exec_ns = tick_exec;
    return ran;
}

void Scheduler::noteWakeLatency(std::int64_t latency_ns) {
    m_stats.last_wake_latency_ns = latency_ns;
    if (latency_ns > m_stats.max_wake_latency_ns) m_stats.max_wake_latency_ns = latency_ns;
}

int Scheduler::findTask(const char* name) const {
    if (name == nullptr) return -1;
    for (std::size_t i = 0; i < m_count; ++i)
        if (std::strcmp(m_tasks[i].name, name) == 0) return static_cast<int>(i);
    return -1;
}

void Scheduler::resetStats() {
    const std::uint32_t tick = m_stats.tick;
    m_stats = SchedulerStats{};
    m_stats.tick = tick;
    m_stats.task_count = static_cast<std::uint32_t>(m_count);
}

void TickLoop::start(std::int64_t first_deadline_ns, std::uint32_t first_tick) {
    m_next_deadline_ns = first_deadline_ns;
    m_next_tick = first_tick;
    m_scheduler.start(first_tick);
}

hal::Status TickLoop::step() {
    const hal::Status st = m_clock.waitUntil(m_next_deadline_ns);
    if (st != hal::Status::Ok) return st;
    std::int64_t latency = m_clock.monotonicNs() - m_next_deadline_ns;
    if (latency < 0) latency = 0;  // an early return from the wait is not lateness
    m_scheduler.noteWakeLatency(latency);
    // Woken k full periods late: ticks next..next+k-1 are skipped, this wake-up runs tick next+k.
    const std::int64_t k = latency / m_period_ns;
    const std::uint32_t tick = m_next_tick + static_cast<std::uint32_t>(k);
    m_scheduler.runTick(tick);
    m_next_tick = tick + 1u;
    m_next_deadline_ns += (k + 1) * m_period_ns;
    return hal::Status::Ok;
}

}  // namespace fw
