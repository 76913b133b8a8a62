#include "firmware/canopen/cia401_io.hpp"

#include "firmware/canopen/pdo.hpp"

namespace fw {
namespace canopen {

hal::Status Cia401Io::read(hal::LimitSnapshot& out) {
    out = m_snap;
    out.valid = m_have && !m_lost && m_missed < m_stale_limit;
    return out.valid ? hal::Status::Ok : hal::Status::Timeout;
}

bool Cia401Io::onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) {
    hal::LimitSnapshot s{};
    if (!decodeIoTpdo(f.frame, s) || nodeOf(f.frame.cobId()) != m_node) {
        ++m_bad;
        return false;
    }
    ++m_this_cycle;
    s.timestamp_ns = now_ns;
    m_snap = s;
    m_have = true;
    m_missed = 0;
    return true;
}

void Cia401Io::onCycle(std::int64_t) {
    if (m_have && m_this_cycle == 0) ++m_missed;
    m_this_cycle = 0;
}

void Cia401Io::onNodeLost(NodeLoss) { m_lost = true; }

void Cia401Io::onBootStart() {
    m_have = false;  // invalid (everything tripped) until its first TPDO after the re-boot
    m_lost = false;
    m_this_cycle = 0;
    m_missed = 0;
}

}  // namespace canopen
}  // namespace fw
