#include "host-sim/sim/hpc_node.hpp"

namespace sim {

SimHpcNode::SimHpcNode(const kin::Geometry& g, hal::CanBus& can0, hal::CanBus& can1, const safety::HpcScales& scales)
    : m_g(g), m_sc(scales), m_can0(can0), m_can1(can1) {
    m_hpc.emplace(m_g, safety::HpcLimits(), m_sc);
}

void SimHpcNode::restart() {
    m_hpc.emplace(m_g, safety::HpcLimits(), m_sc);
    m_dead = false;
    m_was_released = false;
}

void SimHpcNode::process(std::int64_t now_ns) {
    hal::CanRxFrame rx;
    for (int k = 0; k < 1024 && m_can0.receive(rx); ++k)
        if (!m_dead) m_hpc->onFrame(safety::hpc_bus::kBusDrives, rx.frame, now_ns);
    for (int k = 0; k < 1024 && m_can1.receive(rx); ++k)
        if (!m_dead) m_hpc->onFrame(safety::hpc_bus::kBusSafety, rx.frame, now_ns);
    if (m_dead) return;
    const safety::Hpc::Output& o = m_hpc->cycle(now_ns);
    for (int k = 0; k < o.tx_count; ++k) {
        const safety::Hpc::TxFrame& t = o.tx[static_cast<std::size_t>(k)];
        (void)(t.bus == safety::hpc_bus::kBusDrives ? m_can0 : m_can1).send(t.frame);  // a lost frame is repeated next cycle
    }
    if (o.nmt_stop_sent) ++m_nmt_stops;
    if (m_was_released && !o.sto_released && m_sto_drop_ns < 0) m_sto_drop_ns = now_ns;
    m_was_released = m_was_released || o.sto_released;
}

}  // namespace sim
