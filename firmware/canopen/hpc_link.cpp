#include "firmware/canopen/hpc_link.hpp"

namespace fw {
namespace canopen {

bool HpcLink::onForeignFrame(const hal::CanRxFrame& rx, std::int64_t now_ns) {
    const hal::CanFrame& f = rx.frame;
    if (f.isExt() || f.isRtr() || f.isError()) return false;
    if (f.cobId() == safety::hpc_bus::kCobHeartbeat) {
        if (f.dlc != 1) return false;
        m_hb_t = now_ns;
        return true;
    }
    if (f.cobId() == safety::hpc_bus::kCobState) {
        safety::HpcStatePdo s;
        if (!safety::decodeHpcState(f, s)) return false;
        m_last = s;
        m_state_t = now_ns;
        return true;
    }
    return false;
}

bool HpcLink::clear(std::int64_t now_ns) const {
    return m_hb_t >= 0 && now_ns - m_hb_t <= kHeartbeatTimeoutNs && m_state_t >= 0 && m_last.envelopeClear();
}

void HpcLink::fill(hal::NodeHealthSnapshot& out, std::int64_t now_ns) const {
    const bool hb_ok = m_hb_t >= 0 && now_ns - m_hb_t <= kHeartbeatTimeoutNs;
    if (!hb_ok || m_state_t < 0) {
        out.hpc_age_ms = hal::kNodeLostAgeMs;
    } else {
        const std::int64_t ms = (now_ns - m_state_t) / 1'000'000;
        out.hpc_age_ms = ms < 0 ? 0 : (ms >= hal::kNodeLostAgeMs ? hal::kNodeLostAgeMs - 1 : static_cast<std::int32_t>(ms));
    }
    out.hpc_clear = m_state_t >= 0 && m_last.envelopeClear();
    out.hpc_state = static_cast<std::uint8_t>(m_last.state);
    out.hpc_cause = static_cast<std::uint8_t>(m_last.first_cause);
    out.hpc_resettable = m_last.resettable;
}

void HpcLink::transmit(hal::CanBus& can1) {
    if (!m_reset_pending) return;
    m_reset_pending = false;
    (void)can1.send(safety::hpcResetRequest(m_reset_override));  // lost: the operator's next RESET sends it again
}

}  // namespace canopen
}  // namespace fw
