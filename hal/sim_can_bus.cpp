#include "hal/sim_can_bus.hpp"

#include "hal/can_log.hpp"

namespace hal {

const char* SimCanBus::name() const { return m_net ? m_net->name() : "sim"; }

// Inline: broadcast() calls it for every frame and endpoint.
inline bool SimCanBus::deliver(const CanFrame& f, std::int64_t ts) {
    if (m_detached || (m_filter_count != 0 && !passes(f))) return false;
    if (!f.isError() && (m_bus_off_pending || m_state == CanBusState::BusOff)) return false;  // off the bus
    if (m_count == kRxCapacity) {
        ++m_stats.rx_overruns;
        return false;
    }
    CanRxFrame& slot = m_rx[(m_head + m_count) % kRxCapacity];
    slot.frame = f;
    slot.timestamp_ns = ts;
    ++m_count;
    return true;
}

CanTx SimCanBus::send(const CanFrame& f) {
    if (m_detached || !m_net || m_state == CanBusState::BusOff || m_bus_off_pending || f.dlc > 8 || f.isError()) {
        ++m_stats.tx_errors;
        return CanTx::Error;
    }
    if (m_fail_sends > 0) {
        --m_fail_sends;
        ++m_stats.tx_queue_full;
        return CanTx::QueueFull;
    }
    ++m_stats.tx_frames;
    m_net->broadcast(this, f);
    return CanTx::Sent;
}

bool SimCanBus::receive(CanRxFrame& out) {
    if (m_count == 0) return false;
    out = m_rx[m_head];
    m_head = (m_head + 1) % kRxCapacity;
    --m_count;
    if (out.frame.isError()) applyErrorFrame(out.frame, m_state, m_stats);
    else ++m_stats.rx_frames;
    return true;
}

void SimCanBus::injectErrorFrame(std::uint32_t err_class, std::uint8_t ctrl_byte) {
    CanFrame f;
    f.id = CanFrame::kErrFlag | (err_class & CanFrame::kExtMask);
    f.dlc = 8;
    f.data[1] = ctrl_byte;
    deliver(f, m_net ? m_net->m_clock.utcNs() : 0);
}

bool SimCanBus::setFilters(const CanFilter* filters, std::size_t n) {
    if (n > m_filters.size()) return false;
    for (std::size_t i = 0; i < n; ++i) m_filters[i] = filters[i];
    m_filter_count = n;
    return true;
}

bool SimCanBus::passes(const CanFrame& f) const {
    if (m_filter_count == 0 || f.isError()) return true;
    for (std::size_t i = 0; i < m_filter_count; ++i)
        if ((f.cobId() & m_filters[i].mask) == (m_filters[i].id & m_filters[i].mask)) return true;
    return false;
}

SimCanBus* SimCanNetwork::attach() {
    if (m_used == kMaxEndpoints) return nullptr;
    SimCanBus* b = &m_ep[m_used++];
    b->m_net = this;
    return b;
}

void SimCanNetwork::setLossRate(double rate, std::uint64_t seed) {
    if (!(rate > 0.0)) rate = 0.0;  // NaN and negatives: no loss
    if (rate > 1.0) rate = 1.0;
    m_loss_rate = rate;
    // A uniform 64-bit draw below the threshold loses the delivery; ~0 (rate 1) loses every one.
    const double t = rate * 18446744073709551616.0;  // 2^64
    m_loss_threshold = t >= 18446744073709551615.0 ? ~0ull : static_cast<std::uint64_t>(t);
    m_rng = SplitMix64(seed);
}

inline void SimCanNetwork::broadcast(const SimCanBus* from, const CanFrame& f) {
    const std::int64_t ts = m_clock.utcNs();
    ++m_frames;
    m_bits += canFrameBitsWorstCase(f.dlc, f.isExt());
    if (m_log) m_log->write(ts, m_name, f);
    for (std::size_t i = 0; i < m_used; ++i) {
        if (&m_ep[i] == from) continue;
        if (m_loss_threshold != 0) {
            if (m_loss_threshold == ~0ull || m_rng.next() < m_loss_threshold) {
                ++m_lost;
                continue;
            }
        }
        m_ep[i].deliver(f, ts);
    }
}

}  // namespace hal
