#include "firmware/canopen/cia406_encoder.hpp"

#include "firmware/canopen/pdo.hpp"

namespace fw {
namespace canopen {

hal::EncoderReading Cia406Encoder::read() {
    hal::EncoderReading r;
    r.counts = m_counts;
    r.timestamp_ns = m_ts;
    r.valid = m_have && !m_lost && m_missed < m_p.stale_cycles_invalid;
    return r;
}

bool Cia406Encoder::onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) {
    std::uint32_t pos = 0;
    if (!decodeEncoderTpdo(f.frame, pos) || nodeOf(f.frame.cobId()) != m_p.node ||
        static_cast<std::int64_t>(pos) < m_p.scale.min_count || static_cast<std::int64_t>(pos) > m_p.scale.max_count) {
        ++m_bad;
        return false;
    }
    if (m_this_cycle > 0) ++m_dup;
    ++m_this_cycle;
    m_counts = pos;
    m_ts = now_ns;
    m_have = true;
    m_missed = 0;
    return true;
}

void Cia406Encoder::onCycle(std::int64_t) {
    if (m_have && m_this_cycle == 0) {
        ++m_stale;
        ++m_missed;
    }
    m_this_cycle = 0;
}

void Cia406Encoder::onNodeLost(NodeLoss) { m_lost = true; }

void Cia406Encoder::onBootStart() {
    m_have = false;  // invalid until its first TPDO after the re-boot
    m_lost = false;
    m_this_cycle = 0;
    m_missed = 0;
}

}  // namespace canopen
}  // namespace fw
