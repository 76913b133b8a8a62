// Telemetry: the 10 Hz record (time, mode, commanded and actual position, the six lengths, speeds,
// following errors, faults, task timings) and the fixed ring buffer it is written into.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "corrections/types.hpp"
#include "firmware/modes.hpp"

namespace fw {

struct TelemetryRecord {
    std::int64_t time_ns = 0;          // monotonic, since start
    std::uint32_t tick = 0;
    Mode mode = Mode::Idle;
    double cmd_az = 0, cmd_el = 0, cmd_hexpol = 0;   // rad
    double act_az = 0, act_el = 0, act_hexpol = 0;   // rad, from the main encoders
    std::array<double, kin::kJackCount> len_target{}, len_main{}, len_aux{};  // m
    std::array<double, kin::kJackCount> speed_cmd{};               // m/s
    std::array<double, kin::kJackCount> following{};               // m
    double cmd_skypol = 0, act_skypol = 0;           // rad (tracking modes; 0 otherwise)
    double tracking_error = 0;                       // rad on the sky, commanded vs actual
    double time_to_limit_s = -1;                     // s until El 30 / hexpol 30 on the current track (-1: none)
    corr::Values corrections;                        // every correction's value in force (rad, m)
    unsigned corrections_enabled = 0;                // corr::k* bits switched on
    bool optical = false;                            // correction mode: optical (else radio)
    std::uint32_t faults = 0;
    double time_scale = 1.0, saturation = 1.0;
    std::int64_t servo_last_ns = 0, servo_max_ns = 0;  // execution time of the servo task
};

// Fixed-capacity ring: push overwrites the oldest when full (and counts what was lost).
template <class T, std::size_t N>
class Ring {
public:
    void push(const T& v) {
        if (m_size == N) {
            m_head = (m_head + 1) % N;
            --m_size;
            ++m_dropped;
        }
        m_data[(m_head + m_size) % N] = v;
        ++m_size;
    }
    bool pop(T& out) {
        if (m_size == 0) return false;
        out = m_data[m_head];
        m_head = (m_head + 1) % N;
        --m_size;
        return true;
    }
    std::size_t size() const { return m_size; }
    std::uint64_t dropped() const { return m_dropped; }
    static constexpr std::size_t capacity() { return N; }
private:
    std::array<T, N> m_data{};
    std::size_t m_head = 0, m_size = 0;
    std::uint64_t m_dropped = 0;
};

// 256 records (25.6 s at 10 Hz) before the oldest is overwritten; HEX_SMALL_RAM (the STM32H7-class
// build, docs/mcu.md) keeps 64 (6.4 s), 126 kB less on the Cortex-M7.
#if defined(HEX_SMALL_RAM) && HEX_SMALL_RAM
using TelemetryRing = Ring<TelemetryRecord, 64>;
#else
using TelemetryRing = Ring<TelemetryRecord, 256>;
#endif

}  // namespace fw
