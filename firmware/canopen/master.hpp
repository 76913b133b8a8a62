// fw::canopen::Master: the CANopen master of one bus (CiA 301): NMT master, SYNC producer (one SYNC per
// cycle() call = per 5 ms tick), own heartbeat, heartbeat consumer and EMCY consumer per node, expedited
// SDO client (one request in flight per node, per-request timeout), TPDO dispatch to device drivers, and
// the boot/configuration sequence per node. Non-blocking throughout; fixed capacity, no heap.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "firmware/canopen/frames.hpp"
#include "hal/can.hpp"
#include "hal/node_health.hpp"

namespace fw {
namespace canopen {

constexpr std::size_t kMaxNodes = 8;
constexpr std::size_t kMaxConfigWrites = 64;  // the sensor node: 1 + 7 TPDOs x 9

struct SdoWrite {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint8_t size;  // bytes, 1..4
    std::uint32_t value;
};

struct NodeConfig {
    std::uint8_t id = 0;
    const char* name = "";
    std::uint32_t vendor_id = 0;     // 0x1018:01 must read this (0 = not checked)
    std::uint32_t product_code = 0;  // 0x1018:02 must read this (0 = not checked)
    std::uint16_t heartbeat_ms = 0;  // the node's producer time written at configuration (0 = none)
    bool tpdos_on_rpdo_cobs = false; // a node without RPDOs sending TPDO5.. on its RPDO1.. COB-IDs
    std::array<SdoWrite, kMaxConfigWrites> writes{};
    std::size_t write_count = 0;
    bool add(std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value) {
        if (write_count == writes.size()) return false;
        writes[write_count++] = SdoWrite{index, sub, size, value};
        return true;
    }
};

struct MasterConfig {
    std::uint8_t master_id = 0x7F;           // own heartbeat COB-ID 0x700 + master_id
    std::uint16_t master_heartbeat_ms = 50;
    std::int64_t sdo_timeout_ns = 50'000'000;       // per request
    std::int64_t bootup_timeout_ns = 2'000'000'000;  // from the reset-communication broadcast
    std::int64_t operational_timeout_ns = 500'000'000;
    // Heartbeat consumer timeout = factor x the node's producer time (2.5 x: one lost heartbeat is
    // tolerated, the loss is reported within three periods).
    std::uint32_t heartbeat_timeout_num = 5, heartbeat_timeout_den = 2;
    // Consecutive cycles whose SYNC the bus refused (queue full: ENOBUFS; error) before the bus counts as
    // down and its nodes as lost: 25 x 5 ms = 125 ms, the nodes' own master-heartbeat timeout.
    std::uint32_t tx_down_cycles = 25;
};

// How a node was lost (NodeListener::onNodeLost).
enum class NodeLoss : std::uint8_t { HeartbeatTimeout, UnexpectedState, BusOff };

// A device driver attached to one node (CiA 402 drive, 406 encoder, 401 I/O).
class NodeListener {
protected:
    ~NodeListener() = default;  // not deleted through a NodeListener*: no deleting destructor, no operator delete
public:
    // A TPDO of this node (COB-ID 0x180..0x4FF + id). Return false for a frame the driver rejects
    // (bad DLC, value out of range): the master counts it.
    virtual bool onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) = 0;
    // Called each cycle while the node is operational: fill out with the RPDO to send; false = none.
    virtual bool buildRpdo(hal::CanFrame& out) { (void)out; return false; }
    // Called each cycle before the SYNC goes out (staleness accounting).
    virtual void onCycle(std::int64_t now_ns) { (void)now_ns; }
    virtual void onEmcy(const Emcy& e, std::int64_t now_ns) { (void)e; (void)now_ns; }
    virtual void onNodeLost(NodeLoss why) { (void)why; }
    // Boot finished for this node (operational, PDOs configured).
    virtual void onOperational() {}
    // A re-boot of this node starts (Master::rebootLost): the driver forgets the node's state (lost,
    // faults, readings) and waits for its first PDOs as at power-up.
    virtual void onBootStart() {}
};

// Frames of a node the master does not manage (the HPC's heartbeat and state PDO): offered here
// before they are counted as unknown. True: taken.
class ForeignFrameListener {
protected:
    ~ForeignFrameListener() = default;  // not deleted through a ForeignFrameListener*: no deleting destructor, no operator delete
public:
    virtual bool onForeignFrame(const hal::CanRxFrame& f, std::int64_t now_ns) = 0;
};

enum class BootPhase : std::uint8_t { Idle, WaitBootUp, ReadVendor, ReadProduct, Writing, Starting, Done, Failed };
enum class BootFailure : std::uint8_t { None, NoBootUp, SdoTimeout, SdoAbort, IdentityMismatch, NotOperational, SendFailed };
const char* bootPhaseName(BootPhase p);
const char* bootFailureName(BootFailure f);

enum class SdoStatus : std::uint8_t { Idle, Pending, Done, Aborted, TimedOut };
struct SdoResult {
    SdoStatus status = SdoStatus::Idle;
    std::uint32_t value = 0;       // upload: the value read
    std::uint32_t abort_code = 0;  // Aborted: from the server; TimedOut: sdo_abort::kTimeout
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
};

enum class EventKind : std::uint8_t {
    BootUp, BootDone, BootFailed, HeartbeatLost, StateChange, Emergency, BusOff, ErrorPassive, SdoAbort, SdoTimeout,
    BusRestored,  // the bus usable again (error active after a restart, the interface up, sends going out)
    TxFailing,    // every SYNC of MasterConfig::tx_down_cycles cycles refused by the bus: the bus counts as down
    Reboot,       // rebootLost(): code = nodes re-booted
};
struct Event {
    std::int64_t time_ns = 0;
    EventKind kind = EventKind::BootUp;
    std::uint8_t node = 0;
    std::uint16_t index = 0;  // object (SDO / boot failure) or EMCY error code
    std::uint8_t sub = 0;
    std::uint32_t code = 0;   // abort code, EMCY error register, NMT state, identity read
    BootFailure failure = BootFailure::None;  // BootFailed
};
const char* eventKindName(EventKind k);
// One line describing e ("node 3 boot failed: SDO abort 0x6060:00 0x06090030 (invalid value...)").
std::size_t formatEvent(const Event& e, const char* bus, char* buf, std::size_t size);

struct MasterStats {
    std::uint64_t rx_frames = 0;
    std::uint64_t sync_sent = 0;
    std::uint32_t bad_frames = 0;       // malformed: wrong DLC, bad NMT state, RTR, rejected PDO
    std::uint32_t unknown_cob = 0;      // COB-ID of no configured node / no known function
    std::uint32_t unexpected = 0;       // frames only the master sends (NMT, SYNC, RPDO, SDO request) seen
    std::uint32_t sdo_unexpected = 0;   // SDO reply with no request in flight
    std::uint32_t sdo_mismatch = 0;     // SDO reply to another object than the request
    std::uint32_t emcy = 0;
    std::uint32_t error_frames = 0;
    std::uint32_t tx_queue_full = 0;
    std::uint32_t tx_errors = 0;
    std::uint32_t events_dropped = 0;
};

struct NodeStatus {
    NmtState nmt = NmtState::Unknown;
    BootPhase phase = BootPhase::Idle;
    BootFailure failure = BootFailure::None;
    std::uint16_t fail_index = 0;
    std::uint8_t fail_sub = 0;
    std::uint32_t fail_code = 0;
    bool lost = false;
    bool rebooting = false;         // in a boot started by rebootLost(): health reads lost until Done
    std::int64_t stop_sent_ns = 0;  // lost: the last NMT Stop sent to it (repeated while it reports Operational)
    std::int64_t last_heartbeat_ns = 0;
    std::uint32_t heartbeats = 0;
    std::int64_t last_pdo_ns = 0;   // last TPDO its driver accepted (set to the boot end when it starts)
    std::uint32_t pdos = 0;
    Emcy last_emcy{};               // an error-reset EMCY (code 0) clears the code
    std::uint32_t emcy_count = 0;
};

// A node's liveness as the safety supervisor reads it (hal::NodeHealthSnapshot, one slot).
struct NodeHealthEntry {
    std::int32_t heartbeat_age_ms = -1;  // hal::kNodeLostAgeMs when lost or its boot failed
    std::int32_t pdo_age_ms = -1;
    std::uint16_t emcy_code = 0;
};

class Master {
public:
    Master(hal::CanBus& bus, const MasterConfig& cfg = MasterConfig());

    // Registers a node before startBoot(); index, or -1 (full, bad id, duplicate).
    int addNode(const NodeConfig& cfg, NodeListener* listener);

    // Drain the receive queue (at most kMaxRxPerPoll frames) and dispatch. Call at the start of a tick.
    void poll(std::int64_t now_ns);
    // RPDOs of operational nodes, then SYNC, then the master heartbeat when due, heartbeat-consumer
    // timeouts and SDO timeouts. Call once per tick after the controller has set its outputs.
    void cycle(std::int64_t now_ns);

    // Boot: NMT reset communication to all, then per node boot-up, identity, configuration, start.
    // Advanced by poll()/cycle(); bootDone() when every node is operational, bootFailed() when one failed.
    void startBoot(std::int64_t now_ns);
    bool bootDone() const;
    bool bootFailed() const;
    bool anyLost() const;
    // A boot (startBoot or rebootLost) still running on some node.
    bool booting() const { return m_booting; }

    // The bus cannot carry frames: bus-off (error frame), the interface down (ENETDOWN), or the last
    // tx_down_cycles SYNCs refused. Its nodes are lost until it is back and rebootLost() boots them.
    bool busDown() const {
        return m_bus.state() == hal::CanBusState::BusOff || m_sync_fail_cycles >= m_cfg.tx_down_cycles;
    }
    // A node lost or whose boot failed that has sent no heartbeat for its consumer timeout at the last
    // poll: its id, else 0.
    std::uint8_t silentLostNode() const;
    // Re-boots every node lost or whose boot failed, with the boot of startBoot() for those nodes only
    // (NMT reset communication to all when every node of the bus is concerned, else to each; boot-up,
    // identity, configuration, NMT start); the others keep running. Their health reads lost until they
    // are operational again. Timed from the last poll. Returns how many; 0 (nothing sent) when none, or
    // the bus is down.
    int rebootLost();
    // One word for the operator (STATUS): "off" (busDown), "booting", "failed" (a boot failed), "lost"
    // (a node lost), "passive" (error passive), else "ok".
    const char* stateName() const;

    bool sendNmt(NmtCommand cmd, std::uint8_t node);
    // Expedited SDO; false when a request to that node is already in flight or the node is unknown.
    bool sdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value,
                     std::int64_t now_ns);
    bool sdoUpload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::int64_t now_ns);
    SdoResult sdoResult(std::uint8_t node) const;

    bool popEvent(Event& out);
    const MasterStats& stats() const { return m_stats; }
    std::size_t nodeCount() const { return m_count; }
    const NodeStatus& node(std::size_t i) const { return m_nodes[i < kMaxNodes ? i : 0].status; }
    const NodeConfig& nodeConfig(std::size_t i) const { return m_nodes[i < kMaxNodes ? i : 0].cfg; }
    int indexOf(std::uint8_t id) const;
    // Node i's heartbeat and PDO age at the last poll(), and its current EMCY code. A node still booting
    // reads ages 0 (not yet monitored by its own consumer either), a lost or failed node kNodeLostAgeMs.
    // Inline: the safety supervisor reads it for every node at every tick (MountNetwork::readHealth).
    NodeHealthEntry health(std::size_t i) const {
        NodeHealthEntry h;
        if (i >= m_count) return h;
        const NodeStatus& st = m_nodes[i].status;
        h.emcy_code = st.last_emcy.code;
        if (st.lost || st.phase == BootPhase::Failed || (st.rebooting && st.phase != BootPhase::Done)) {
            h.heartbeat_age_ms = hal::kNodeLostAgeMs;
            h.pdo_age_ms = hal::kNodeLostAgeMs;
        } else if (st.phase != BootPhase::Done) {
            h.heartbeat_age_ms = 0;
            h.pdo_age_ms = 0;
        } else {
            h.heartbeat_age_ms = ageMs(st.last_heartbeat_ns);
            h.pdo_age_ms = ageMs(st.last_pdo_ns);
        }
        return h;
    }
    hal::CanBus& bus() { return m_bus; }
    void setForeignListener(ForeignFrameListener* l) { m_foreign = l; }
    std::int64_t lastPollNs() const { return m_last_poll_ns; }
    const MasterConfig& config() const { return m_cfg; }

    static constexpr std::size_t kMaxRxPerPoll = 256;

private:
    struct Sdo {
        bool busy = false;
        SdoMessage req{};
        std::int64_t deadline_ns = 0;
        SdoResult result{};
    };
    struct Node {
        NodeConfig cfg{};
        NodeListener* listener = nullptr;
        NodeStatus status{};
        Sdo sdo{};
        std::size_t write_pos = 0;
        std::int64_t phase_deadline_ns = 0;
        bool sdo_issued = false;
        std::int64_t heartbeat_timeout_ns = 0;  // consumer timeout: MasterConfig's factor x cfg.heartbeat_ms
    };
    // ms from t to the last poll, clamped to 0 .. kNodeLostAgeMs - 1.
    std::int32_t ageMs(std::int64_t t) const {
        const std::int64_t ms = (m_last_poll_ns - t) / 1'000'000;
        return ms < 0 ? 0 : (ms > hal::kNodeLostAgeMs - 1 ? hal::kNodeLostAgeMs - 1 : static_cast<std::int32_t>(ms));
    }

    void dispatch(const hal::CanRxFrame& rx, std::int64_t now_ns);
    void onPdoFrame(Node* n, const hal::CanRxFrame& rx, std::int64_t now_ns);
    void onHeartbeat(Node& n, NmtState s, std::int64_t now_ns);
    void onSdoReply(Node& n, const SdoMessage& m);
    void bootStep(Node& n, std::int64_t now_ns);
    void failBoot(Node& n, BootFailure why, std::uint16_t index, std::uint8_t sub, std::uint32_t code, std::int64_t now_ns);
    void markLost(Node& n, NodeLoss why, std::int64_t now_ns);
    bool sendFrame(const hal::CanFrame& f);
    void pushEvent(const Event& e);
    Node* find(std::uint8_t id);

    hal::CanBus& m_bus;
    ForeignFrameListener* m_foreign = nullptr;
    MasterConfig m_cfg;
    std::array<Node, kMaxNodes> m_nodes{};
    std::size_t m_count = 0;
    // Node id -> position in m_nodes (-1: none): the per-frame dispatch's lookup, not a scan.
    std::array<std::int8_t, 128> m_index_of = noNodes();
    static constexpr std::array<std::int8_t, 128> noNodes() {
        std::array<std::int8_t, 128> a{};
        for (auto& x : a) x = -1;
        return a;
    }
    MasterStats m_stats{};
    std::array<Event, 64> m_events{};
    std::size_t m_ev_head = 0, m_ev_count = 0;
    std::int64_t m_next_heartbeat_ns = 0;
    std::int64_t m_last_poll_ns = 0;
    bool m_booting = false;
    bool m_bus_off_reported = false;
    bool m_tx_down_reported = false;
    std::uint32_t m_sync_fail_cycles = 0;  // consecutive cycles whose SYNC the bus refused
    bool m_passive_reported = false;
};

}  // namespace canopen
}  // namespace fw
