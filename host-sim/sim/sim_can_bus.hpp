// sim::SimCanNetwork and sim::SimCanBus: an in-process CAN bus for host-sim and tests. Every frame sent
// on one endpoint reaches every other endpoint of the network (as SocketCAN delivers to other sockets),
// timestamped with the network's clock; fault injection: transmit queue full, bus-off, error frames,
// and a deterministic (seeded) random loss of frame deliveries.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "hal/can.hpp"
#include "hal/clock.hpp"
#include "host-sim/sim/splitmix64.hpp"

namespace hal {
class CanLogWriter;
}

namespace sim {

// The bus contract this simulation implements (hal/can.hpp).
using hal::CanBus;
using hal::CanBusState;
using hal::CanBusStats;
using hal::CanFilter;
using hal::CanFrame;
using hal::CanLogWriter;
using hal::CanRxFrame;
using hal::CanTx;
using hal::Clock;
namespace can_err = hal::can_err;

class SimCanNetwork;

class SimCanBus final : public CanBus {
public:
#if defined(HEX_SMALL_RAM) && HEX_SMALL_RAM
    static constexpr std::size_t kRxCapacity = 64;  // the STM32H7-class image (docs/mcu.md): 16 x 64 frames
#else
    static constexpr std::size_t kRxCapacity = 512;
#endif

    CanTx send(const CanFrame& f) override;
    bool receive(CanRxFrame& out) override;
    CanBusState state() const override { return m_state; }
    const CanBusStats& stats() const override { return m_stats; }
    const char* name() const override;

    // Fault injection. The next n sends return QueueFull (nothing is sent).
    void failNextSends(std::uint32_t n) { m_fail_sends = n; updateGates(); }
    // Queue an error frame for this endpoint (as the kernel reports a controller event).
    void injectErrorFrame(std::uint32_t err_class, std::uint8_t ctrl_byte = 0);
    // Bus-off of this endpoint's controller: an error frame with can_err::kBusOff is queued (what SocketCAN
    // reports); from then on the endpoint neither sends (Error) nor receives, until restartBus().
    void injectBusOff() { injectErrorFrame(can_err::kBusOff); m_bus_off_pending = true; updateGates(); }
    // Controller restarted after bus-off (error frame can_err::kRestarted): error active again.
    void restartBus() { m_bus_off_pending = false; updateGates(); injectErrorFrame(can_err::kRestarted); }
    // Detached from the medium: sends return Error and nothing arrives (a node that died or a cut cable).
    void setDetached(bool d) { m_detached = d; updateGates(); }
    // The sender's cyclic frames dropped (SYNC and PDOs, COB-IDs 0x080 and 0x180-0x57F) while the rest
    // goes out: a controller whose loop stopped while its heartbeat thread runs (fault campaign).
    void setDropCyclic(bool d) { m_drop_cyclic = d; updateGates(); }
    // Receive filters (up to 8, none = everything passes). Returns false when too many.
    bool setFilters(const CanFilter* filters, std::size_t n);
    std::size_t pending() const { return m_count; }
    // The gates below (tests): a send goes straight to the medium / a frame straight into the queue.
    bool sendOpen() const { return m_tx_open; }
    bool receiveOpen() const { return m_rx_open; }

private:
    friend class SimCanNetwork;
    bool deliver(const CanFrame& f, std::int64_t ts);
    bool accepts(const CanFrame& f) const;
    bool passes(const CanFrame& f) const;
    CanTx sendRefused(const CanFrame& f);
    // Recomputes m_tx_open and m_rx_open; called by everything that changes what they depend on.
    void updateGates();

    SimCanNetwork* m_net = nullptr;
    std::array<CanRxFrame, kRxCapacity> m_rx{};
    std::size_t m_head = 0, m_count = 0;
    std::array<CanFilter, 8> m_filters{};
    std::size_t m_filter_count = 0;
    CanBusState m_state = CanBusState::ErrorActive;
    CanBusStats m_stats{};
    std::uint32_t m_fail_sends = 0;
    bool m_detached = false;
    bool m_bus_off_pending = false;  // injectBusOff(): off the medium even before the error frame is read
    bool m_drop_cyclic = false;      // setDropCyclic()
    // One flag per direction for the per-frame paths instead of the five-way state check (updateGates()):
    // send: on a network, not detached, not bus-off (read or pending), no failNextSends() left;
    // receive: not detached, not bus-off, no filters (then every frame is queued while there is room).
    bool m_tx_open = false;
    bool m_rx_open = true;
};

class SimCanNetwork {
public:
    static constexpr std::size_t kMaxEndpoints = 16;
    // name: the interface name in logs; clock: the timestamps (sim or real time).
    SimCanNetwork(const char* name, const Clock& clock) : m_name(name), m_clock(clock) {}
    SimCanNetwork(const SimCanNetwork&) = delete;
    SimCanNetwork& operator=(const SimCanNetwork&) = delete;

    // A new endpoint on this medium, or nullptr when all kMaxEndpoints are used.
    SimCanBus* attach();
    // Every frame on the medium is also written here (candump -l format) when set.
    void setLog(CanLogWriter* log) { m_log = log; }
    const char* name() const { return m_name; }
    std::uint64_t framesOnBus() const { return m_frames; }
    std::uint64_t bitsOnBus() const { return m_bits; }  // worst-case stuffed bits, for the bus-load figure
    // Random loss: each delivery of a data frame to an endpoint is dropped with probability `rate`
    // (0..1; a receive-side loss, as a receive overrun or a frame the receiver missed), drawn from a
    // generator seeded with `seed`: the same seed and traffic lose the same frames. 0 = no loss.
    void setLossRate(double rate, std::uint64_t seed);
    double lossRate() const { return m_loss_rate; }
    std::uint64_t deliveriesLost() const { return m_lost; }

private:
    friend class SimCanBus;
    void broadcast(const SimCanBus* from, const CanFrame& f);
    bool loseDelivery();

    const char* m_name;
    const Clock& m_clock;
    std::array<SimCanBus, kMaxEndpoints> m_ep{};
    std::size_t m_used = 0;
    CanLogWriter* m_log = nullptr;
    std::uint64_t m_frames = 0, m_bits = 0;
    double m_loss_rate = 0.0;
    std::uint64_t m_loss_threshold = 0;  // a draw below this loses the delivery
    SplitMix64 m_rng;
    std::uint64_t m_lost = 0;
};

// Bits of a classic CAN data frame on the wire, worst-case bit stuffing (11-bit id):
// 47 + 8 dlc + floor((34 + 8 dlc - 1) / 4) (29-bit: 67 + 8 dlc + floor((54 + 8 dlc - 1) / 4)).
constexpr std::uint32_t canFrameBitsWorstCase(std::uint8_t dlc, bool ext = false) {
    return ext ? 67u + 8u * dlc + (54u + 8u * dlc - 1u) / 4u : 47u + 8u * dlc + (34u + 8u * dlc - 1u) / 4u;
}

}  // namespace sim
