// fw::SkyTime: the UTC the astronomy of the loop runs on (docs/time.md). It advances with
// CLOCK_MONOTONIC and follows CLOCK_REALTIME: small differences (NTP or PTP slewing the clock, under
// kStepNs per tick) are followed at once; a step of CLOCK_REALTIME (NTP/PTP stepping it, a leap
// second of a clock without smearing) is counted as an event and followed along a time-optimal
// profile whose time rate and rate change keep the tracked target's sky speed and acceleration
// inside the given limits, so that the mount never jerks. Integer ns, no heap, no clock of its own.
#pragma once
#include <cstdint>

namespace fw {

class SkyTime {
public:
    // A difference between CLOCK_REALTIME and the sky time above this is a step (ns). Chrony slews
    // at most 83 ms/s (0.42 ms per 5 ms tick), so a slewing clock is never taken for a step.
    static constexpr std::int64_t kStepNs = 1'000'000;
    // Fraction of the mount's sky speed and acceleration limits the catch-up may use.
    static constexpr double kLimitShare = 0.5;

    struct Limits {
        double sky_rate = 0;    // rad/s, the slew limit on the sky
        double sky_accel = 0;   // rad/s^2
    };

    // One tick: mono_ns and utc_ns read now; target_speed = the sky speed (rad/s, the larger of
    // pointing and hexpol rate) the current target moves with at normal time rate, 0 when nothing
    // follows the time (then a step is taken at once); dt_s = the tick. Returns the sky UTC (ns).
    std::int64_t update(std::int64_t mono_ns, std::int64_t utc_ns, double target_speed, const Limits& lim,
                        double dt_s);

    // Whether update() with these readings needs the target speed (a step seen or being caught up).
    bool needsSpeed(std::int64_t mono_ns, std::int64_t utc_ns) const {
        const std::int64_t err = utc_ns - mono_ns - m_offset;
        return m_init && (m_catching || err > kStepNs || err < -kStepNs);
    }
    std::int64_t utcNs() const { return m_mono + m_offset; }
    bool catchingUp() const { return m_catching; }
    // Steps seen, the last one (ns, +: CLOCK_REALTIME jumped forward), what is left to catch up (ns).
    std::uint32_t steps() const { return m_steps; }
    std::int64_t lastStepNs() const { return m_last_step; }
    std::int64_t behindNs() const { return m_raw - m_offset; }
    double rate() const { return 1.0 + m_s; }  // sky seconds per monotonic second

private:
    bool m_init = false;
    bool m_catching = false;
    std::int64_t m_mono = 0;
    std::int64_t m_offset = 0;  // sky UTC - monotonic (ns)
    std::int64_t m_raw = 0;     // CLOCK_REALTIME - monotonic of this tick (ns)
    double m_frac = 0;          // sub-ns part of the offset while catching up (ns)
    double m_s = 0;             // time rate - 1 while catching up
    std::uint32_t m_steps = 0;
    std::int64_t m_last_step = 0;
};

}  // namespace fw
