#include "host-sim/sim/sim_clock.hpp"

namespace sim {

hal::Status SimClock::waitUntil(std::int64_t deadline_ns) {
    if (deadline_ns > m_now_ns) advanceTo(deadline_ns + m_wake_delay_ns);
    else if (m_wake_delay_ns > 0) advance(m_wake_delay_ns);
    return hal::Status::Ok;
}

void SimClock::advance(std::int64_t dt_ns) {
    if (dt_ns <= 0) return;
    advanceTo(m_now_ns + dt_ns);
}

void SimClock::advanceTo(std::int64_t t_ns) {
    if (t_ns <= m_now_ns) return;
    m_now_ns = t_ns;
    if (m_hook != nullptr) m_hook(m_hook_ctx, m_now_ns);
}

}  // namespace sim
