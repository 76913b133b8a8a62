// hal::CanBus: the thin CAN bus interface (SocketCAN on the target, sim::SimCanBus in host-sim):
// non-blocking send (Sent / QueueFull / Error), receive with kernel timestamps, bus state and counters.
#pragma once
#include <array>
#include <cstdint>

namespace hal {

// One classic CAN frame. Identifier flags as in <linux/can.h> so SocketCAN copies them unchanged.
struct CanFrame {
    static constexpr std::uint32_t kExtFlag = 0x80000000u;  // 29-bit identifier
    static constexpr std::uint32_t kRtrFlag = 0x40000000u;  // remote transmission request
    static constexpr std::uint32_t kErrFlag = 0x20000000u;  // error frame (receive only)
    static constexpr std::uint32_t kStdMask = 0x000007FFu;
    static constexpr std::uint32_t kExtMask = 0x1FFFFFFFu;

    std::uint32_t id = 0;  // identifier | flags
    std::uint8_t dlc = 0;  // 0..8
    std::array<std::uint8_t, 8> data{};

    constexpr std::uint32_t cobId() const { return id & ((id & kExtFlag) ? kExtMask : kStdMask); }
    constexpr bool isError() const { return (id & kErrFlag) != 0; }
    constexpr bool isRtr() const { return (id & kRtrFlag) != 0; }
    constexpr bool isExt() const { return (id & kExtFlag) != 0; }
};

struct CanRxFrame {
    CanFrame frame;
    std::int64_t timestamp_ns = 0;  // kernel receive time (SO_TIMESTAMPNS, CLOCK_REALTIME) or sim time
};

// Result of a send; the caller counts QueueFull and Error and retries at its next cycle.
enum class [[nodiscard]] CanTx : std::uint8_t {
    Sent = 0,   // handed to the controller's transmit queue
    QueueFull,  // transmit queue full (ENOBUFS / EAGAIN): dropped
    Error,      // bus off, interface down, bad frame: dropped
};

constexpr const char* canTxName(CanTx r) {
    switch (r) {
        case CanTx::Sent: return "Sent";
        case CanTx::QueueFull: return "QueueFull";
        case CanTx::Error: return "Error";
    }
    return "?";
}

// Controller error state (ISO 11898-1 fault confinement), from error frames.
enum class CanBusState : std::uint8_t { ErrorActive = 0, ErrorWarning, ErrorPassive, BusOff };

constexpr const char* canBusStateName(CanBusState s) {
    switch (s) {
        case CanBusState::ErrorActive: return "ErrorActive";
        case CanBusState::ErrorWarning: return "ErrorWarning";
        case CanBusState::ErrorPassive: return "ErrorPassive";
        case CanBusState::BusOff: return "BusOff";
    }
    return "?";
}

struct CanBusStats {
    std::uint64_t tx_frames = 0;
    std::uint64_t rx_frames = 0;        // data frames delivered by receive()
    std::uint32_t tx_queue_full = 0;
    std::uint32_t tx_errors = 0;
    std::uint32_t rx_error_frames = 0;  // error frames seen
    std::uint32_t rx_overruns = 0;      // frames lost in a receive queue (kernel drop count or sim ring)
    std::uint32_t bus_off_events = 0;
    std::uint32_t error_passive_events = 0;
};

// Error-frame layout of <linux/can/error.h> (the values SocketCAN puts in an error frame).
namespace can_err {
constexpr std::uint32_t kTxTimeout = 0x001, kLostArb = 0x002, kCtrl = 0x004, kProt = 0x008, kTrx = 0x010,
                        kAck = 0x020, kBusOff = 0x040, kBusError = 0x080, kRestarted = 0x100;
// data[1] with kCtrl:
constexpr std::uint8_t kCtrlRxOverflow = 0x01, kCtrlTxOverflow = 0x02, kCtrlRxWarning = 0x04,
                       kCtrlTxWarning = 0x08, kCtrlRxPassive = 0x10, kCtrlTxPassive = 0x20, kCtrlActive = 0x40;
}  // namespace can_err

// Acceptance filter: a frame passes when (cobId & mask) == (id & mask).
struct CanFilter {
    std::uint32_t id = 0;
    std::uint32_t mask = 0;
};

class CanBus {
protected:
    ~CanBus() = default;  // not deleted through a CanBus*: no deleting destructor, no operator delete
public:
    // Non-blocking send of one data frame.
    virtual CanTx send(const CanFrame& f) = 0;
    // Non-blocking: the next received frame into out, true; false when none is waiting. Error frames are
    // delivered too (isError()) after they have updated state() and stats().
    virtual bool receive(CanRxFrame& out) = 0;
    virtual CanBusState state() const = 0;
    virtual const CanBusStats& stats() const = 0;
    // Interface name for logs ("can0").
    virtual const char* name() const = 0;
};

// Applies one error frame to a bus state and counters (shared by every implementation).
inline void applyErrorFrame(const CanFrame& f, CanBusState& state, CanBusStats& st) {
    ++st.rx_error_frames;
    const std::uint32_t cls = f.id & CanFrame::kExtMask;
    if (cls & can_err::kBusOff) {
        if (state != CanBusState::BusOff) ++st.bus_off_events;
        state = CanBusState::BusOff;
        return;
    }
    if (cls & can_err::kRestarted) { state = CanBusState::ErrorActive; return; }
    if (cls & can_err::kCtrl) {
        const std::uint8_t c = f.dlc >= 2 ? f.data[1] : 0;
        if (c & (can_err::kCtrlRxOverflow | can_err::kCtrlTxOverflow)) ++st.rx_overruns;
        if (c & (can_err::kCtrlRxPassive | can_err::kCtrlTxPassive)) {
            if (state != CanBusState::ErrorPassive) ++st.error_passive_events;
            state = CanBusState::ErrorPassive;
        } else if (c & (can_err::kCtrlRxWarning | can_err::kCtrlTxWarning)) {
            if (state == CanBusState::ErrorActive) state = CanBusState::ErrorWarning;
        } else if (c & can_err::kCtrlActive) {
            state = CanBusState::ErrorActive;
        }
    }
}

}  // namespace hal
