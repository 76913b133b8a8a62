#include "host-sim/sim/sim_can_bus.hpp"

#include "hal/can_log.hpp"

namespace sim {

const char* SimCanBus::name() const { return m_net ? m_net->name() : "sim"; }

void SimCanBus::updateGates() {
    const bool off = m_bus_off_pending || m_state == CanBusState::BusOff;
    m_tx_open = m_net != nullptr && !m_detached && !off && m_fail_sends == 0 && !m_drop_cyclic;
    m_rx_open = !m_detached && !off && m_filter_count == 0;
}

// A frame the closed receive gate may still let through: error frames reach a bus-off controller,
// filters pass some.
bool SimCanBus::accepts(const CanFrame& f) const {
    if (m_detached || (m_filter_count != 0 && !passes(f))) return false;
    if (!f.isError() && (m_bus_off_pending || m_state == CanBusState::BusOff)) return false;  // off the bus
    return true;
}

// Inline: broadcast() calls it for every frame and endpoint.
inline bool SimCanBus::deliver(const CanFrame& f, std::int64_t ts) {
    if (!m_rx_open && !accepts(f)) return false;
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
    if (m_tx_open && f.dlc <= 8 && !f.isError()) {
        ++m_stats.tx_frames;
        m_net->broadcast(this, f);
        return CanTx::Sent;
    }
    return sendRefused(f);
}

// The send gate closed or a frame no controller sends.
CanTx SimCanBus::sendRefused(const CanFrame& f) {
    if (m_detached || !m_net || m_state == CanBusState::BusOff || m_bus_off_pending || f.dlc > 8 || f.isError()) {
        ++m_stats.tx_errors;
        return CanTx::Error;
    }
    if (m_fail_sends == 0) {  // only setDropCyclic() closed the gate
        const std::uint32_t cob = f.cobId();
        if (!f.isExt() && (cob == 0x080 || (cob >= 0x180 && cob < 0x580))) return CanTx::Sent;  // never on the wire
        ++m_stats.tx_frames;
        m_net->broadcast(this, f);
        return CanTx::Sent;
    }
    // Only failNextSends() is left to close the gate.
    --m_fail_sends;
    ++m_stats.tx_queue_full;
    updateGates();
    return CanTx::QueueFull;
}

bool SimCanBus::receive(CanRxFrame& out) {
    if (m_count == 0) return false;
    out = m_rx[m_head];
    m_head = (m_head + 1) % kRxCapacity;
    --m_count;
    if (out.frame.isError()) {
        applyErrorFrame(out.frame, m_state, m_stats);
        updateGates();
    } else {
        ++m_stats.rx_frames;
    }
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
    updateGates();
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
    b->updateGates();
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

// With a loss rate: whether this delivery is lost (one draw per delivery). Out of line: the lossless
// per-frame path keeps the generator out of its registers.
bool SimCanNetwork::loseDelivery() {
    if (m_loss_threshold == ~0ull || m_rng.next() < m_loss_threshold) {
        ++m_lost;
        return true;
    }
    return false;
}

inline void SimCanNetwork::broadcast(const SimCanBus* from, const CanFrame& f) {
    const std::int64_t ts = m_clock.utcNs();
    ++m_frames;
    m_bits += canFrameBitsWorstCase(f.dlc, f.isExt());
    if (m_log) m_log->write(ts, m_name, f);
    for (SimCanBus *to = m_ep.data(), *end = to + m_used; to != end; ++to)
        if (to != from && !(m_loss_threshold != 0 && loseDelivery())) to->deliver(f, ts);
}

}  // namespace sim
