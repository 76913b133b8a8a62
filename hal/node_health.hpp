// hal::NodeHealth: the liveness of the field-bus nodes (CANopen heartbeat, cyclic PDO, EMCY) in a fixed
// slot table, for the safety supervisor's bus checks (safety::Input heartbeat_age_ms / pdo_age_ms / emcy_code).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>

namespace hal {

// Slots: 0-5 jack drives (jack i), 6-11 auxiliary encoders (jack i), 12 limit-switch I/O node,
// 13 sensor node (temperatures, weather), 14-15 spare.
constexpr std::size_t kNodeSlots = 16;
constexpr std::size_t kSlotDrive0 = 0, kSlotAux0 = 6, kSlotIo = 12, kSlotSensors = 13;
constexpr std::int32_t kNodeAbsent = -1;              // slot not used: no check
constexpr std::int32_t kNodeLostAgeMs = 0x7FFFFFFF;   // the master declared the node lost (older than any timeout)

struct NodeHealthSnapshot {
    // ms since the node's last heartbeat; kNodeLostAgeMs once the master has declared it lost
    // (heartbeat-consumer timeout, bus-off, unexpected NMT state) or its boot failed.
    std::array<std::int32_t, kNodeSlots> heartbeat_age_ms;
    // ms since the node's last accepted cyclic PDO (TPDO); counted from the end of its boot.
    std::array<std::int32_t, kNodeSlots> pdo_age_ms;
    // The node's current EMCY error code: the last EMCY received, 0 = none or cleared by an
    // error-reset EMCY (code 0x0000).
    std::array<std::uint16_t, kNodeSlots> emcy_code;
    // The independent safety level (the HPC, docs/safety.md): kNodeAbsent when none is fitted, else
    // ms since its last state PDO (kNodeLostAgeMs: none heard, or its heartbeat timed out), and what
    // that PDO says (safety::HpcState / HpcCause wire values).
    std::int32_t hpc_age_ms = kNodeAbsent;
    bool hpc_clear = false;       // its state says the envelope is clear (the ACU may enable the drives)
    bool hpc_resettable = false;  // tripped, and its cause is gone: a reset would be accepted
    std::uint8_t hpc_state = 0, hpc_cause = 0;
    NodeHealthSnapshot() {
        heartbeat_age_ms.fill(kNodeAbsent);
        pdo_age_ms.fill(kNodeAbsent);
        emcy_code.fill(0);
    }
};

// What the operator's reset did on the field bus (NodeHealth::recoverNodes).
enum class NodeRecovery : std::uint8_t {
    NothingLost,  // no node lost and none booting: nothing to do
    Started,      // the lost nodes' boot started (or is running): their health reads lost until operational
    BusDown,      // a bus with lost nodes is off or down (bus-off, interface down, sends failing): nothing started
    NodeSilent,   // a lost node has not been heard for its heartbeat timeout: nothing started
};

class NodeHealth {
protected:
    ~NodeHealth() = default;  // not deleted through a NodeHealth*: no deleting destructor, no operator delete
public:
    // Every slot of out (absent slots kNodeAbsent). Ages are taken at the last bus poll (the start of
    // this tick). No allocation, no bus traffic.
    virtual void readHealth(NodeHealthSnapshot& out) const = 0;
    // The operator's reset, forwarded to the independent safety level (none fitted: nothing to do).
    virtual void requestSafetyLevelReset(bool limit_override) { (void)limit_override; }
    // The operator's reset, for the nodes the bus lost: their boot again (none on a board without a bus),
    // judged and timed at the last bus poll (the start of this tick).
    virtual NodeRecovery recoverNodes() { return NodeRecovery::NothingLost; }
    // A boot of nodes is running (started by recoverNodes).
    virtual bool nodesBooting() const { return false; }
};

}  // namespace hal
