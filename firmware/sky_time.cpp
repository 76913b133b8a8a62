#include "firmware/sky_time.hpp"

#include <cmath>

namespace fw {

namespace {
constexpr double kMaxExtraRate = 1e6;  // s/s: a bound for a target that hardly moves
}

std::int64_t SkyTime::update(std::int64_t mono_ns, std::int64_t utc_ns, double target_speed, const Limits& lim,
                             double dt_s) {
    m_mono = mono_ns;
    m_raw = utc_ns - mono_ns;
    if (!m_init) {
        m_init = true;
        m_offset = m_raw;
        return utcNs();
    }
    const std::int64_t err = m_raw - m_offset;
    if (!m_catching) {
        if (err <= kStepNs && err >= -kStepNs) {
            m_offset = m_raw;  // slewing, or nothing: follow at once (exactly UTC)
            return utcNs();
        }
        m_catching = true;
        ++m_steps;
        m_last_step = err;
        m_s = 0;
        m_frac = 0;
    }
    // Time-optimal catch-up of the offset error e (s) with |rate - 1| <= vmax and its change <= amax:
    // the rate wanted is the discrete braking curve (the largest v from which steps of v dt, each
    // amax dt slower, cover |e| exactly: v^2 / (2 amax) + v dt / 2 = |e|), approached by at most
    // amax dt per tick, so the last tick lands on UTC at a rate change of at most about amax dt.
    if (!(target_speed > 0) || !std::isfinite(target_speed)) {
        // Nothing follows the time (no track, or a fixed target): take the step at once.
        m_offset = m_raw;
        m_frac = 0;
        m_s = 0;
        m_catching = false;
        return utcNs();
    }
    const double vmax = std::fmin(kMaxExtraRate, std::fmax(0.0, kLimitShare * lim.sky_rate / target_speed - 1.0));
    const double amax = std::fmin(kMaxExtraRate, kLimitShare * lim.sky_accel / target_speed);
    const double e = (static_cast<double>(err) - m_frac) * 1e-9;
    const double brake = amax * (std::sqrt(0.25 * dt_s * dt_s + 2.0 * std::fabs(e) / amax) - 0.5 * dt_s);
    const double want = std::copysign(std::fmin(vmax, brake), e);
    const double dv = amax * dt_s;
    m_s = want > m_s + dv ? m_s + dv : (want < m_s - dv ? m_s - dv : want);
    double move = m_s * dt_s;  // s of offset this tick
    if (std::fabs(move) >= std::fabs(e) || std::fabs(e) * 1e9 < 1.0) {
        // Arrived: back on CLOCK_REALTIME exactly.
        m_offset = m_raw;
        m_frac = 0;
        m_s = 0;
        m_catching = false;
        return utcNs();
    }
    const double step_ns = move * 1e9 + m_frac;
    const double whole = std::trunc(step_ns);
    m_offset += static_cast<std::int64_t>(whole);
    m_frac = step_ns - whole;
    return utcNs();
}

}  // namespace fw
