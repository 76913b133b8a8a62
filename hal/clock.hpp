// hal::Clock (monotonic loop time, UTC, absolute waits) and hal::CpuTimer (only for measuring task
// execution time, so host-sim can make it deterministic). All times int64 nanoseconds.
#pragma once
#include <cstdint>
#include "hal/status.hpp"

namespace hal {

// The loop's period, the one definition every dt derives from: 5 ms, in ns, in s, per second.
constexpr std::int64_t kTickNs = 5'000'000;
constexpr double kTickS = static_cast<double>(kTickNs) / 1e9;  // = 0.005 exactly as a literal would round
constexpr std::uint32_t kTicksPerSecond = static_cast<std::uint32_t>(1'000'000'000 / kTickNs);
static_assert(kTickS == 0.005 && kTicksPerSecond == 200, "the 5 ms tick");

class Clock {
protected:
    ~Clock() = default;  // not deleted through a Clock*: no deleting destructor, no operator delete
public:
    // Monotonic time since an arbitrary epoch; never jumps. The loop's deadlines use it.
    virtual std::int64_t monotonicNs() const = 0;
    // UTC as ns since 1970-01-01T00:00:00 (POSIX, leap seconds not counted).
    virtual std::int64_t utcNs() const = 0;
    // Block until monotonicNs() >= deadline_ns (absolute). Returns at once if already past.
    // Ok, or Fault if the wait could not be performed.
    virtual Status waitUntil(std::int64_t deadline_ns) = 0;
};

class CpuTimer {
protected:
    ~CpuTimer() = default;  // not deleted through a CpuTimer*: no deleting destructor, no operator delete
public:
    // A monotonic ns counter used only for differences (execution time of a task).
    virtual std::int64_t nowNs() = 0;
};

}  // namespace hal
