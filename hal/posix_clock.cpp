#include "hal/posix_clock.hpp"

#include <cerrno>
#include <ctime>

namespace hal {
namespace {
std::int64_t readClock(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

std::int64_t PosixClock::monotonicNs() const { return readClock(CLOCK_MONOTONIC); }
std::int64_t PosixClock::utcNs() const { return readClock(CLOCK_REALTIME); }

Status PosixClock::waitUntil(std::int64_t deadline_ns) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
    if (ts.tv_nsec < 0) { ts.tv_nsec += 1'000'000'000; ts.tv_sec -= 1; }
    // Signals interrupt the sleep; the absolute deadline makes resuming exact. Bounded, not forever.
    for (int attempt = 0; attempt < 100; ++attempt) {
        const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
        if (rc == 0) return Status::Ok;
        if (rc != EINTR) return Status::Fault;
    }
    return Status::Fault;
}

std::int64_t MonotonicCpuTimer::nowNs() { return readClock(CLOCK_MONOTONIC); }

}  // namespace hal
