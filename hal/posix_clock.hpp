// The target's real time sources: hal::PosixClock (CLOCK_MONOTONIC, CLOCK_REALTIME, clock_nanosleep
// TIMER_ABSTIME) and hal::MonotonicCpuTimer (CLOCK_MONOTONIC) for measured task execution times.
#pragma once
#include <cstdint>
#include "hal/clock.hpp"

namespace hal {

class PosixClock final : public Clock {
public:
    std::int64_t monotonicNs() const override;
    std::int64_t utcNs() const override;
    // clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME), resumed after signals (bounded retries).
    Status waitUntil(std::int64_t deadline_ns) override;
};

class MonotonicCpuTimer final : public CpuTimer {
public:
    std::int64_t nowNs() override;
};

}  // namespace hal
