// sim::SimClock, the simulated hal::Clock that advances only when told (lock-step with the plant), and
// sim::SimCpuTimer, a deterministic hal::CpuTimer. Real execution times: hal::MonotonicCpuTimer.
#pragma once
#include <cstdint>
#include "hal/clock.hpp"

namespace sim {

// 2000-01-01T12:00:00 UTC (J2000 epoch in UTC, nominal) as POSIX ns: a convenient default epoch.
constexpr std::int64_t kUtcJ2000Ns = 946'728'000'000'000'000;

class SimClock final : public hal::Clock {
public:
    // Called after every advance with the new monotonic time; the simulation steps the plant from it.
    using AdvanceHook = void (*)(void* ctx, std::int64_t now_ns);

    explicit SimClock(std::int64_t start_monotonic_ns = 0, std::int64_t utc_at_start_ns = kUtcJ2000Ns)
        : m_now_ns(start_monotonic_ns), m_utc_offset_ns(utc_at_start_ns - start_monotonic_ns) {}

    std::int64_t monotonicNs() const override { return m_now_ns; }
    std::int64_t utcNs() const override { return m_now_ns + m_utc_offset_ns; }
    // Never sleeps: jumps simulated time to the deadline (no-op if already past). Always Ok.
    hal::Status waitUntil(std::int64_t deadline_ns) override;

    // Move time forward (negative amounts are ignored: the clock is monotonic).
    void advance(std::int64_t dt_ns);
    void advanceTo(std::int64_t t_ns);
    // UTC = monotonic + offset; setUtc re-anchors so that utcNs() == utc_ns now (monotonic untouched).
    void setUtc(std::int64_t utc_ns) { m_utc_offset_ns = utc_ns - m_now_ns; }
    std::int64_t utcOffsetNs() const { return m_utc_offset_ns; }
    void setAdvanceHook(AdvanceHook hook, void* ctx) { m_hook = hook; m_hook_ctx = ctx; }
    // Fault injection: make waitUntil return late by this much (to exercise missed-tick handling).
    void setWakeDelayNs(std::int64_t delay_ns) { m_wake_delay_ns = delay_ns < 0 ? 0 : delay_ns; }

private:
    std::int64_t m_now_ns;
    std::int64_t m_utc_offset_ns;
    std::int64_t m_wake_delay_ns = 0;
    AdvanceHook m_hook = nullptr;
    void* m_hook_ctx = nullptr;
};

// Deterministic CPU timer: nowNs() returns simulated CPU time that moves only by charge() and by a
// fixed cost per read, so measured task times are the same on every run and every machine.
class SimCpuTimer final : public hal::CpuTimer {
public:
    explicit SimCpuTimer(std::int64_t cost_per_read_ns = 0) : m_cost_per_read_ns(cost_per_read_ns) {}
    std::int64_t nowNs() override {
        const std::int64_t t = m_now_ns;
        m_now_ns += m_cost_per_read_ns;
        return t;
    }
    // Simulated work: a task (or a test) calls this to "take" ns of CPU time.
    void charge(std::int64_t ns) { if (ns > 0) m_now_ns += ns; }
    void setCostPerReadNs(std::int64_t ns) { m_cost_per_read_ns = ns < 0 ? 0 : ns; }

private:
    std::int64_t m_now_ns = 0;
    std::int64_t m_cost_per_read_ns;
};

}  // namespace sim
