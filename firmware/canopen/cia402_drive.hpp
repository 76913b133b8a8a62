// fw::canopen::Cia402Drive: hal::JackDrive and hal::AbsoluteEncoder (the main encoder, read by the
// drive) on the CANopen master: the CiA 402 power state machine from statusword 0x6041 / controlword
// 0x6040, the enable sequence with a timeout per transition, quick stop, halt, fault reset on a rising
// edge, CSV mode (0x6060 = 9), target velocity 0x60FF sent each SYNC, position actual 0x6064 back.
#pragma once
#include <cstdint>
#include "firmware/canopen/master.hpp"
#include "firmware/canopen/pdo.hpp"
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"

namespace fw {
namespace canopen {

// Statusword -> power state (CiA 402 table 30). valid=false for a pattern the table does not define.
struct DecodedStatus {
    hal::DriveState state = hal::DriveState::NotReady;
    bool valid = false;
    bool fault_reaction = false;  // "Fault reaction active" (reported as Fault)
};
// Inline: run per drive per SYNC on both ends of the link.
inline DecodedStatus decodeStatusword(std::uint16_t s) {
    DecodedStatus d;
    d.valid = true;
    if ((s & 0x4F) == 0x00) d.state = hal::DriveState::NotReady;
    else if ((s & 0x4F) == 0x40) d.state = hal::DriveState::SwitchOnDisabled;
    else if ((s & 0x6F) == 0x21) d.state = hal::DriveState::ReadyToSwitchOn;
    else if ((s & 0x6F) == 0x23) d.state = hal::DriveState::SwitchedOn;
    else if ((s & 0x6F) == 0x27) d.state = hal::DriveState::OperationEnabled;
    else if ((s & 0x6F) == 0x07) d.state = hal::DriveState::QuickStopActive;
    else if ((s & 0x4F) == 0x0F) { d.state = hal::DriveState::Fault; d.fault_reaction = true; }
    else if ((s & 0x4F) == 0x08) d.state = hal::DriveState::Fault;
    else { d.valid = false; d.state = hal::DriveState::NotReady; }
    return d;
}

// The statusword a drive in state s reports (bits 0-6 of table 30; used by the simulated drives).
inline std::uint16_t statuswordFor(hal::DriveState s) {
    switch (s) {
        case hal::DriveState::NotReady: return 0x0000;
        case hal::DriveState::SwitchOnDisabled: return 0x0040;
        case hal::DriveState::ReadyToSwitchOn: return 0x0021;
        case hal::DriveState::SwitchedOn: return 0x0023;
        case hal::DriveState::OperationEnabled: return 0x0027;
        case hal::DriveState::QuickStopActive: return 0x0007;
        case hal::DriveState::Fault: return 0x0008;
    }
    return 0x0000;
}

// Controlword commands (CiA 402 table 28).
namespace cw {
constexpr std::uint16_t kShutdown = 0x0006, kSwitchOn = 0x0007, kDisableVoltage = 0x0000, kQuickStop = 0x0002,
                        kDisableOperation = 0x0007, kEnableOperation = 0x000F, kFaultReset = 0x0080, kHalt = 0x0100;
}
// Statusword bits beyond the state.
namespace sw {
constexpr std::uint16_t kVoltageEnabled = 0x0010, kWarning = 0x0080, kRemote = 0x0200, kTargetReached = 0x0400;
}

// Jack velocity <-> 0x60FF (main encoder counts per second); the one place of this conversion.
struct VelocityScale {
    double metres_per_count;
    // Nearest count/s, saturated at the int32 wire range; NaN gives 0.
    std::int32_t toWire(double speed_mps) const;
    double toMps(std::int32_t counts_per_s) const { return static_cast<double>(counts_per_s) * metres_per_count; }
};

// Driver-side fault codes (reported by faultCode() while state() reads Fault).
namespace drive_local_fault {
constexpr std::uint16_t kEnableTimeout = 0xFF10;   // a transition of the enable sequence did not happen
constexpr std::uint16_t kModeNotAccepted = 0xFF11; // 0x6061 did not show CSV within the timeout
constexpr std::uint16_t kPdoStale = 0xFF12;        // TPDO missing for stale_cycles_fault SYNCs
constexpr std::uint16_t kBadPdo = 0xFF13;          // persistent malformed / out-of-range TPDOs
constexpr std::uint16_t kFaultNoEmcy = 0x1000;     // drive in Fault, no EMCY code received (generic error)
}  // namespace drive_local_fault

struct DriveParams {
    std::uint8_t node = 1;
    hal::EncoderScale scale = hal::mainEncoderScale();  // 0x6064 counts (the main encoder)
    std::int64_t transition_timeout_ns = 200'000'000;  // per step of the enable sequence
    std::uint32_t stale_cycles_invalid = 2;            // SYNCs without a TPDO before the encoder reads invalid
    std::uint32_t stale_cycles_fault = 4;              // SYNCs without a TPDO before the driver faults
    std::uint32_t bad_pdo_fault = 4;                   // consecutive bad TPDOs before the driver faults
};

struct DriveCounters {
    std::uint32_t tpdo = 0, duplicate = 0, stale = 0, bad = 0, out_of_range = 0, emcy = 0;
};

class Cia402Drive final : public hal::JackDrive, public hal::AbsoluteEncoder, public NodeListener {
public:
    explicit Cia402Drive(const DriveParams& p = DriveParams());

    // hal::JackDrive
    hal::Status enable() override;
    hal::Status disable() override;
    hal::Status quickStop() override;
    hal::Status faultReset() override;
    hal::Status setVelocity(double speed_mps) override;
    hal::DriveState state() const override;
    std::uint16_t faultCode() const override;
    // Halt (controlword bit 8): decelerate and hold at zero while set, staying Operation enabled.
    void setHalt(bool on) { m_halt = on; }

    // hal::AbsoluteEncoder: position actual 0x6064 of the last TPDO.
    hal::EncoderReading read() override;

    // NodeListener
    bool onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) override;
    bool buildRpdo(hal::CanFrame& out) override;
    void onCycle(std::int64_t now_ns) override;
    void onEmcy(const Emcy& e, std::int64_t now_ns) override;
    void onNodeLost(NodeLoss why) override;
    void onBootStart() override;

    const DriveCounters& counters() const { return m_counters; }
    std::uint16_t lastStatusword() const { return m_status; }
    std::uint16_t lastControlword() const { return m_last_cw; }
    std::int32_t lastTargetWire() const { return m_last_target; }
    std::uint8_t node() const { return m_p.node; }
    bool lost() const { return m_lost; }
    const DriveParams& params() const { return m_p; }

private:
    enum class Request : std::uint8_t { Disabled, Enabled, QuickStop };
    std::uint16_t nextControlword(std::int32_t& target, std::int8_t& mode);

    DriveParams m_p;
    VelocityScale m_vscale;
    Request m_request = Request::Disabled;
    bool m_halt = false;
    bool m_reset_pending = false;
    bool m_reset_edge_sent = false;
    bool m_have_status = false;
    bool m_lost = false;
    std::uint16_t m_status = 0;
    hal::DriveState m_state = hal::DriveState::NotReady;
    std::int8_t m_mode_display = 0;
    std::int8_t m_mode_cmd = kModeCsv;
    std::int32_t m_target = 0;
    std::int32_t m_last_target = 0;
    std::uint16_t m_last_cw = 0;
    std::int32_t m_position = 0;
    bool m_position_ok = false;
    std::int64_t m_position_ns = 0;
    std::uint32_t m_pdo_this_cycle = 0;
    std::uint32_t m_missed_cycles = 0;
    std::uint32_t m_bad_in_row = 0;
    std::uint16_t m_local_fault = 0;
    std::uint16_t m_emcy_code = 0;
    hal::DriveState m_watched_state = hal::DriveState::NotReady;
    std::int64_t m_watch_since_ns = 0;
    std::int64_t m_now_ns = 0;
    DriveCounters m_counters{};
};

}  // namespace canopen
}  // namespace fw
