// Test doubles for hal::Clock and hal::CpuTimer: time moves only when the test (or the code under
// test, through waitUntil) says so; every wait is recorded.
#pragma once
#include <cstdint>
#include "hal/clock.hpp"

namespace fakes {

class FakeClock final : public hal::Clock {
public:
    std::int64_t monotonicNs() const override { return now_ns; }
    std::int64_t utcNs() const override { return now_ns + utc_offset_ns; }
    // Records the deadline; jumps to it (plus a one-shot lateness) unless status is not Ok.
    hal::Status waitUntil(std::int64_t deadline_ns) override {
        ++wait_calls;
        last_deadline_ns = deadline_ns;
        if (wait_status != hal::Status::Ok) return wait_status;
        if (deadline_ns > now_ns) now_ns = deadline_ns;
        now_ns += next_wake_late_ns;
        next_wake_late_ns = 0;
        return hal::Status::Ok;
    }
    void advance(std::int64_t dt_ns) { now_ns += dt_ns; }

    std::int64_t now_ns = 0;
    std::int64_t utc_offset_ns = 0;
    std::int64_t next_wake_late_ns = 0;  // one-shot: the next waitUntil returns this much late
    hal::Status wait_status = hal::Status::Ok;
    std::int64_t last_deadline_ns = 0;
    int wait_calls = 0;
};

// nowNs() returns now_ns and then adds step_per_read_ns; tasks call advance() to "spend" time.
class FakeCpuTimer final : public hal::CpuTimer {
public:
    std::int64_t nowNs() override {
        ++reads;
        const std::int64_t t = now_ns;
        now_ns += step_per_read_ns;
        return t;
    }
    void advance(std::int64_t ns) { now_ns += ns; }

    std::int64_t now_ns = 0;
    std::int64_t step_per_read_ns = 0;
    int reads = 0;
};

}  // namespace fakes
