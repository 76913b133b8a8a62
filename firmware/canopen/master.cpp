#include "firmware/canopen/master.hpp"

#include <cinttypes>
#include <cstdio>

namespace fw {
namespace canopen {

const char* bootPhaseName(BootPhase p) {
    switch (p) {
        case BootPhase::Idle: return "Idle";
        case BootPhase::WaitBootUp: return "WaitBootUp";
        case BootPhase::ReadVendor: return "ReadVendor";
        case BootPhase::ReadProduct: return "ReadProduct";
        case BootPhase::Writing: return "Writing";
        case BootPhase::Starting: return "Starting";
        case BootPhase::Done: return "Done";
        case BootPhase::Failed: return "Failed";
    }
    return "?";
}

const char* bootFailureName(BootFailure f) {
    switch (f) {
        case BootFailure::None: return "none";
        case BootFailure::NoBootUp: return "no boot-up message";
        case BootFailure::SdoTimeout: return "SDO timeout";
        case BootFailure::SdoAbort: return "SDO abort";
        case BootFailure::IdentityMismatch: return "identity mismatch";
        case BootFailure::NotOperational: return "did not enter Operational";
        case BootFailure::SendFailed: return "send failed";
    }
    return "?";
}

const char* eventKindName(EventKind k) {
    switch (k) {
        case EventKind::BootUp: return "boot-up";
        case EventKind::BootDone: return "operational";
        case EventKind::BootFailed: return "boot failed";
        case EventKind::HeartbeatLost: return "heartbeat lost";
        case EventKind::StateChange: return "NMT state change";
        case EventKind::Emergency: return "EMCY";
        case EventKind::BusOff: return "bus off";
        case EventKind::ErrorPassive: return "error passive";
        case EventKind::SdoAbort: return "SDO abort";
        case EventKind::SdoTimeout: return "SDO timeout";
        case EventKind::BusRestored: return "bus back";
        case EventKind::TxFailing: return "sends failing";
        case EventKind::Reboot: return "re-boot";
    }
    return "?";
}

std::size_t formatEvent(const Event& e, const char* bus, char* buf, std::size_t size) {
    int n = 0;
    switch (e.kind) {
        case EventKind::BootFailed:
            if (e.failure == BootFailure::SdoAbort || e.failure == BootFailure::SdoTimeout)
                n = std::snprintf(buf, size, "%s node %u boot failed: %s at 0x%04X:%02X abort 0x%08" PRIX32 " (%s)", bus, e.node,
                                  bootFailureName(e.failure), e.index, e.sub, e.code, sdoAbortText(e.code));
            else if (e.failure == BootFailure::IdentityMismatch)
                n = std::snprintf(buf, size, "%s node %u boot failed: identity 0x%04X:%02X reads 0x%08" PRIX32, bus, e.node,
                                  e.index, e.sub, e.code);
            else
                n = std::snprintf(buf, size, "%s node %u boot failed: %s", bus, e.node, bootFailureName(e.failure));
            break;
        case EventKind::SdoAbort:
        case EventKind::SdoTimeout:
            n = std::snprintf(buf, size, "%s node %u %s 0x%04X:%02X abort 0x%08" PRIX32 " (%s)", bus, e.node, eventKindName(e.kind),
                              e.index, e.sub, e.code, sdoAbortText(e.code));
            break;
        case EventKind::Emergency:
            n = std::snprintf(buf, size, "%s node %u EMCY 0x%04X (%s) register 0x%02" PRIX32, bus, e.node, e.index,
                              emcyCodeText(e.index), e.code);
            break;
        case EventKind::StateChange:
        case EventKind::BootUp:
            n = std::snprintf(buf, size, "%s node %u %s: %s", bus, e.node, eventKindName(e.kind),
                              nmtStateName(static_cast<NmtState>(e.code)));
            break;
        case EventKind::Reboot:
            n = std::snprintf(buf, size, "%s re-boot of %" PRIu32 " node%s (NMT reset communication)", bus, e.code,
                              e.code == 1 ? "" : "s");
            break;
        default:
            if (e.node == 0)  // an event of the bus itself
                n = std::snprintf(buf, size, "%s %s", bus, eventKindName(e.kind));
            else
                n = std::snprintf(buf, size, "%s node %u %s", bus, e.node, eventKindName(e.kind));
            break;
    }
    return n < 0 ? 0 : (static_cast<std::size_t>(n) < size ? static_cast<std::size_t>(n) : size - 1);
}

Master::Master(hal::CanBus& bus, const MasterConfig& cfg) : m_bus(bus), m_cfg(cfg) {}

int Master::indexOf(std::uint8_t id) const { return id < m_index_of.size() ? m_index_of[id] : -1; }

Master::Node* Master::find(std::uint8_t id) {
    const int i = indexOf(id);
    return i < 0 ? nullptr : &m_nodes[static_cast<std::size_t>(i)];
}

int Master::addNode(const NodeConfig& cfg, NodeListener* listener) {
    if (m_count == kMaxNodes || !validNodeId(cfg.id) || cfg.id == m_cfg.master_id || indexOf(cfg.id) >= 0) return -1;
    Node& n = m_nodes[m_count];
    n = Node{};
    n.cfg = cfg;
    n.listener = listener;
    n.heartbeat_timeout_ns = static_cast<std::int64_t>(cfg.heartbeat_ms) * 1'000'000 * m_cfg.heartbeat_timeout_num /
                             m_cfg.heartbeat_timeout_den;  // once here, not a division per node per cycle
    m_index_of[cfg.id] = static_cast<std::int8_t>(m_count);
    return static_cast<int>(m_count++);
}

bool Master::sendFrame(const hal::CanFrame& f) {
    const hal::CanTx r = m_bus.send(f);
    if (r == hal::CanTx::Sent) return true;
    if (r == hal::CanTx::QueueFull) ++m_stats.tx_queue_full;
    else ++m_stats.tx_errors;
    return false;
}

void Master::pushEvent(const Event& e) {
    if (m_ev_count == m_events.size()) {
        ++m_stats.events_dropped;
        m_ev_head = (m_ev_head + 1) % m_events.size();
        --m_ev_count;
    }
    m_events[(m_ev_head + m_ev_count) % m_events.size()] = e;
    ++m_ev_count;
}

bool Master::popEvent(Event& out) {
    if (m_ev_count == 0) return false;
    out = m_events[m_ev_head];
    m_ev_head = (m_ev_head + 1) % m_events.size();
    --m_ev_count;
    return true;
}

bool Master::sendNmt(NmtCommand cmd, std::uint8_t node) { return sendFrame(nmtFrame(cmd, node)); }

bool Master::sdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                         std::uint32_t value, std::int64_t now_ns) {
    Node* n = find(node);
    if (!n || n->sdo.busy || size < 1 || size > 4) return false;
    SdoMessage m;
    m.kind = SdoKind::DownloadRequest;
    m.index = index;
    m.sub = sub;
    m.size = size;
    m.value = value;
    if (!sendFrame(sdoRequestFrame(node, m))) return false;
    n->sdo.busy = true;
    n->sdo.req = m;
    n->sdo.deadline_ns = now_ns + m_cfg.sdo_timeout_ns;
    n->sdo.result = SdoResult{SdoStatus::Pending, 0, 0, index, sub};
    return true;
}

bool Master::sdoUpload(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::int64_t now_ns) {
    Node* n = find(node);
    if (!n || n->sdo.busy) return false;
    SdoMessage m;
    m.kind = SdoKind::UploadRequest;
    m.index = index;
    m.sub = sub;
    if (!sendFrame(sdoRequestFrame(node, m))) return false;
    n->sdo.busy = true;
    n->sdo.req = m;
    n->sdo.deadline_ns = now_ns + m_cfg.sdo_timeout_ns;
    n->sdo.result = SdoResult{SdoStatus::Pending, 0, 0, index, sub};
    return true;
}

SdoResult Master::sdoResult(std::uint8_t node) const {
    const int i = indexOf(node);
    return i < 0 ? SdoResult{} : m_nodes[static_cast<std::size_t>(i)].sdo.result;
}

void Master::onSdoReply(Node& n, const SdoMessage& m) {
    if (!n.sdo.busy) {
        ++m_stats.sdo_unexpected;
        return;
    }
    if (m.index != n.sdo.req.index || m.sub != n.sdo.req.sub) {
        ++m_stats.sdo_mismatch;  // a late reply to an earlier request, or a confused server: keep waiting
        return;
    }
    SdoResult& r = n.sdo.result;
    if (m.kind == SdoKind::Abort) {
        r.status = SdoStatus::Aborted;
        r.abort_code = m.abort_code;
        pushEvent(Event{0, EventKind::SdoAbort, n.cfg.id, m.index, m.sub, m.abort_code, BootFailure::None});
    } else if (n.sdo.req.kind == SdoKind::DownloadRequest && m.kind == SdoKind::DownloadResponse) {
        r.status = SdoStatus::Done;
    } else if (n.sdo.req.kind == SdoKind::UploadRequest && m.kind == SdoKind::UploadResponse) {
        r.status = SdoStatus::Done;
        r.value = m.value;
    } else {
        ++m_stats.sdo_mismatch;  // right object, wrong service
        return;
    }
    n.sdo.busy = false;
}

void Master::markLost(Node& n, NodeLoss why, std::int64_t now_ns) {
    if (n.status.lost) return;
    n.status.lost = true;
    pushEvent(Event{now_ns, why == NodeLoss::HeartbeatTimeout ? EventKind::HeartbeatLost
                            : why == NodeLoss::BusOff         ? EventKind::BusOff
                                                              : EventKind::StateChange,
                    n.cfg.id, 0, 0, static_cast<std::uint32_t>(n.status.nmt)});
    if (n.listener) n.listener->onNodeLost(why);
    // A node lost by its heartbeat may still be alive (its heartbeats lost on a bad bus) and no longer gets
    // RPDOs: NMT Stop makes it leave Operational, which a CiA 402 drive treats as a connection abort
    // (0x6007 = quick stop). Repeated in cycle() while it still reports Operational.
    if (why != NodeLoss::BusOff) {
        sendNmt(NmtCommand::Stop, n.cfg.id);
        n.status.stop_sent_ns = now_ns;
    }
}

void Master::onHeartbeat(Node& n, NmtState s, std::int64_t now_ns) {
    const NmtState prev = n.status.nmt;
    n.status.nmt = s;
    n.status.last_heartbeat_ns = now_ns;
    ++n.status.heartbeats;
    if (s == NmtState::BootUp) pushEvent(Event{now_ns, EventKind::BootUp, n.cfg.id, 0, 0, 0});
    if (n.status.phase == BootPhase::Done && s != NmtState::Operational) {
        if (prev != s) pushEvent(Event{now_ns, EventKind::StateChange, n.cfg.id, 0, 0, static_cast<std::uint32_t>(s)});
        markLost(n, NodeLoss::UnexpectedState, now_ns);
    }
}

// A TPDO of node n (nullptr: no such node) to its driver.
void Master::onPdoFrame(Node* n, const hal::CanRxFrame& rx, std::int64_t now_ns) {
    if (!n && m_foreign && m_foreign->onForeignFrame(rx, now_ns)) return;
    if (!n || !n->listener) { ++m_stats.unknown_cob; return; }
    if (rx.frame.isRtr() || !n->listener->onPdo(rx, now_ns)) {
        ++m_stats.bad_frames;
    } else {
        n->status.last_pdo_ns = now_ns;
        ++n->status.pdos;
    }
}

void Master::dispatch(const hal::CanRxFrame& rx, std::int64_t now_ns) {
    const hal::CanFrame& f = rx.frame;
    // The frequent frame first: a TPDO1-4 (standard id, no error flag, function 0x180/0x280/0x380/0x480)
    // straight to its node's driver.
    const std::uint32_t pdo_fn = f.id & (hal::CanFrame::kErrFlag | hal::CanFrame::kExtFlag | 0x780u);
    if (pdo_fn == kCobTpdo1 || pdo_fn == kCobTpdo2 || pdo_fn == kCobTpdo3 || pdo_fn == kCobTpdo4) {
        onPdoFrame(find(nodeOf(f.id)), rx, now_ns);
        return;
    }
    if (f.isError()) {
        ++m_stats.error_frames;
        return;
    }
    if (f.isExt()) {
        ++m_stats.unknown_cob;
        return;
    }
    const std::uint32_t cob = f.cobId();
    const std::uint32_t fn = functionOf(cob);
    const std::uint8_t id = nodeOf(cob);
    if (cob == kCobNmt || cob == kCobSync) {
        ++m_stats.unexpected;  // another master on the bus
        return;
    }
    Node* n = find(id);  // nullptr for id 0 (no node has it)
    switch (fn) {
        case kCobEmcy: {
            if (!n) { ++m_stats.unknown_cob; return; }
            std::uint8_t node = 0;
            Emcy e;
            if (!decodeEmcy(f, node, e)) { ++m_stats.bad_frames; return; }
            ++m_stats.emcy;
            n->status.last_emcy = e;
            ++n->status.emcy_count;
            pushEvent(Event{now_ns, EventKind::Emergency, id, e.code, 0, e.error_register});
            if (n->listener) n->listener->onEmcy(e, now_ns);
            return;
        }
        case kCobRpdo1: case kCobRpdo2: case kCobRpdo3: case kCobRpdo4:
            if (!n || !n->cfg.tpdos_on_rpdo_cobs) {
                if (n) ++m_stats.unexpected;
                else ++m_stats.unknown_cob;
                return;
            }
            onPdoFrame(n, rx, now_ns);  // this node's TPDO5..8
            return;
        case kCobSdoTx: {
            if (!n) { ++m_stats.unknown_cob; return; }
            std::uint8_t node = 0;
            SdoMessage m;
            if (!decodeSdo(f, true, node, m)) { ++m_stats.bad_frames; return; }
            onSdoReply(*n, m);
            return;
        }
        case kCobHeartbeat: {
            if (!n && m_foreign && m_foreign->onForeignFrame(rx, now_ns)) return;
            if (!n) { ++m_stats.unknown_cob; return; }
            std::uint8_t node = 0;
            NmtState s = NmtState::Unknown;
            if (!decodeHeartbeat(f, node, s)) { ++m_stats.bad_frames; return; }
            onHeartbeat(*n, s, now_ns);
            return;
        }
        case kCobSdoRx:
            if (n) { ++m_stats.unexpected; return; }
            ++m_stats.unknown_cob;
            return;
        default: ++m_stats.unknown_cob; return;
    }
}

void Master::poll(std::int64_t now_ns) {
    m_last_poll_ns = now_ns;
    hal::CanRxFrame rx;
    for (std::size_t k = 0; k < kMaxRxPerPoll && m_bus.receive(rx); ++k) {
        ++m_stats.rx_frames;
        dispatch(rx, now_ns);
    }
    // Bus state from error frames (the bus applied them).
    const hal::CanBusState bs = m_bus.state();
    if (bs == hal::CanBusState::BusOff && !m_bus_off_reported) {
        m_bus_off_reported = true;
        pushEvent(Event{now_ns, EventKind::BusOff, 0, 0, 0, 0});
        for (std::size_t i = 0; i < m_count; ++i) markLost(m_nodes[i], NodeLoss::BusOff, now_ns);
    } else if (bs != hal::CanBusState::BusOff && m_bus_off_reported) {
        m_bus_off_reported = false;  // restarted (error frame) or the interface up again: the nodes stay lost
        pushEvent(Event{now_ns, EventKind::BusRestored, 0, 0, 0, static_cast<std::uint32_t>(bs)});
    }
    if (bs == hal::CanBusState::ErrorPassive && !m_passive_reported) {
        m_passive_reported = true;
        pushEvent(Event{now_ns, EventKind::ErrorPassive, 0, 0, 0, 0});
    } else if (bs == hal::CanBusState::ErrorActive) {
        m_passive_reported = false;
    }
    if (m_booting) {
        bool stepping = false;
        for (std::size_t i = 0; i < m_count; ++i) {
            bootStep(m_nodes[i], now_ns);
            const BootPhase ph = m_nodes[i].status.phase;
            stepping = stepping || (ph != BootPhase::Done && ph != BootPhase::Failed);
        }
        m_booting = stepping;  // every node Done or Failed: bootStep() has nothing to do until startBoot()
    }
}

void Master::startBoot(std::int64_t now_ns) {
    m_booting = true;
    for (std::size_t i = 0; i < m_count; ++i) {
        Node& n = m_nodes[i];
        n.status = NodeStatus{};
        n.status.phase = BootPhase::WaitBootUp;
        n.phase_deadline_ns = now_ns + m_cfg.bootup_timeout_ns;
        n.sdo = Sdo{};
        n.write_pos = 0;
        n.sdo_issued = false;
    }
    sendNmt(NmtCommand::ResetCommunication, 0);
    m_next_heartbeat_ns = now_ns;
}

int Master::rebootLost() {
    if (busDown()) return 0;
    const std::int64_t now_ns = m_last_poll_ns;
    std::size_t k = 0;
    for (std::size_t i = 0; i < m_count; ++i)
        if (m_nodes[i].status.lost || m_nodes[i].status.phase == BootPhase::Failed) ++k;
    if (k == 0) return 0;
    for (std::size_t i = 0; i < m_count; ++i) {
        Node& n = m_nodes[i];
        if (!n.status.lost && n.status.phase != BootPhase::Failed) continue;
        NodeStatus& st = n.status;
        const std::int64_t heard = st.last_heartbeat_ns;
        const std::uint32_t heartbeats = st.heartbeats, pdos = st.pdos, emcys = st.emcy_count;
        st = NodeStatus{};
        st.last_heartbeat_ns = heard;  // silentLostNode() judges from it until the node is started again
        st.heartbeats = heartbeats;
        st.pdos = pdos;
        st.emcy_count = emcys;
        st.phase = BootPhase::WaitBootUp;
        st.rebooting = true;
        n.phase_deadline_ns = now_ns + m_cfg.bootup_timeout_ns;
        n.sdo = Sdo{};
        n.write_pos = 0;
        n.sdo_issued = false;
        if (n.listener) n.listener->onBootStart();
        if (k < m_count) sendNmt(NmtCommand::ResetCommunication, n.cfg.id);
    }
    if (k == m_count) sendNmt(NmtCommand::ResetCommunication, 0);
    m_booting = true;
    pushEvent(Event{now_ns, EventKind::Reboot, 0, 0, 0, static_cast<std::uint32_t>(k)});
    return static_cast<int>(k);
}

std::uint8_t Master::silentLostNode() const {
    for (std::size_t i = 0; i < m_count; ++i) {
        const Node& n = m_nodes[i];
        if (!n.status.lost && n.status.phase != BootPhase::Failed) continue;
        if (n.cfg.heartbeat_ms > 0 && m_last_poll_ns - n.status.last_heartbeat_ns > n.heartbeat_timeout_ns) return n.cfg.id;
    }
    return 0;
}

const char* Master::stateName() const {
    if (busDown()) return "off";
    if (m_booting) return "booting";
    if (bootFailed()) return "failed";
    if (anyLost()) return "lost";
    if (m_bus.state() == hal::CanBusState::ErrorPassive) return "passive";
    return "ok";
}

bool Master::bootDone() const {
    if (m_count == 0) return false;
    for (std::size_t i = 0; i < m_count; ++i)
        if (m_nodes[i].status.phase != BootPhase::Done) return false;
    return true;
}

bool Master::bootFailed() const {
    for (std::size_t i = 0; i < m_count; ++i)
        if (m_nodes[i].status.phase == BootPhase::Failed) return true;
    return false;
}

bool Master::anyLost() const {
    for (std::size_t i = 0; i < m_count; ++i)
        if (m_nodes[i].status.lost) return true;
    return false;
}

void Master::failBoot(Node& n, BootFailure why, std::uint16_t index, std::uint8_t sub, std::uint32_t code,
                      std::int64_t now_ns) {
    n.status.phase = BootPhase::Failed;
    n.status.failure = why;
    n.status.fail_index = index;
    n.status.fail_sub = sub;
    n.status.fail_code = code;
    Event e{now_ns, EventKind::BootFailed, n.cfg.id, index, sub, code, why};
    pushEvent(e);
}

// One step of a node's boot: at most one SDO in flight; results are taken from the SDO channel.
void Master::bootStep(Node& n, std::int64_t now_ns) {
    auto sdoOutcome = [&](std::uint16_t index, std::uint8_t sub) -> int {  // 1 done, 0 waiting, -1 failed
        const SdoResult& r = n.sdo.result;
        if (r.status == SdoStatus::Pending) return 0;
        n.sdo_issued = false;
        if (r.status == SdoStatus::Done) return 1;
        if (r.status == SdoStatus::Aborted) failBoot(n, BootFailure::SdoAbort, index, sub, r.abort_code, now_ns);
        else failBoot(n, BootFailure::SdoTimeout, index, sub, sdo_abort::kTimeout, now_ns);
        return -1;
    };
    switch (n.status.phase) {
        case BootPhase::WaitBootUp:
            if (n.status.nmt == NmtState::BootUp || n.status.nmt == NmtState::PreOperational) {
                n.status.phase = BootPhase::ReadVendor;
            } else if (now_ns >= n.phase_deadline_ns) {
                failBoot(n, BootFailure::NoBootUp, 0, 0, 0, now_ns);
            }
            return;
        case BootPhase::ReadVendor:
        case BootPhase::ReadProduct: {
            const std::uint8_t sub = n.status.phase == BootPhase::ReadVendor ? 1 : 2;
            const std::uint32_t want = sub == 1 ? n.cfg.vendor_id : n.cfg.product_code;
            if (!n.sdo_issued) {
                if (want == 0) {
                    n.status.phase = sub == 1 ? BootPhase::ReadProduct : BootPhase::Writing;
                    return;
                }
                if (sdoUpload(n.cfg.id, 0x1018, sub, now_ns)) n.sdo_issued = true;
                return;
            }
            const int o = sdoOutcome(0x1018, sub);
            if (o <= 0) return;
            if (n.sdo.result.value != want) {
                failBoot(n, BootFailure::IdentityMismatch, 0x1018, sub, n.sdo.result.value, now_ns);
                return;
            }
            n.status.phase = sub == 1 ? BootPhase::ReadProduct : BootPhase::Writing;
            return;
        }
        case BootPhase::Writing: {
            if (n.sdo_issued) {
                const SdoWrite& w = n.cfg.writes[n.write_pos];
                if (sdoOutcome(w.index, w.sub) <= 0) return;
                ++n.write_pos;
            }
            if (n.write_pos >= n.cfg.write_count) {
                if (!sendNmt(NmtCommand::Start, n.cfg.id)) return;  // retried next step
                n.status.phase = BootPhase::Starting;
                n.phase_deadline_ns = now_ns + m_cfg.operational_timeout_ns;
                return;
            }
            const SdoWrite& w = n.cfg.writes[n.write_pos];
            if (sdoDownload(n.cfg.id, w.index, w.sub, w.size, w.value, now_ns)) n.sdo_issued = true;
            return;
        }
        case BootPhase::Starting:
            if (n.status.nmt == NmtState::Operational) {
                n.status.phase = BootPhase::Done;
                n.status.rebooting = false;
                n.status.last_heartbeat_ns = now_ns;
                n.status.last_pdo_ns = now_ns;
                pushEvent(Event{now_ns, EventKind::BootDone, n.cfg.id, 0, 0, 0});
                if (n.listener) n.listener->onOperational();
            } else if (now_ns >= n.phase_deadline_ns) {
                failBoot(n, BootFailure::NotOperational, 0, 0, static_cast<std::uint32_t>(n.status.nmt), now_ns);
            }
            return;
        default: return;
    }
}

void Master::cycle(std::int64_t now_ns) {
    for (std::size_t i = 0; i < m_count; ++i) {
        Node& n = m_nodes[i];
        if (n.listener) n.listener->onCycle(now_ns);
        hal::CanFrame f;
        if (n.status.phase == BootPhase::Done && !n.status.lost && n.listener && n.listener->buildRpdo(f)) sendFrame(f);
    }
    if (sendFrame(syncFrame())) {
        ++m_stats.sync_sent;
        m_sync_fail_cycles = 0;
        if (m_tx_down_reported) {
            m_tx_down_reported = false;
            pushEvent(Event{now_ns, EventKind::BusRestored, 0, 0, 0, static_cast<std::uint32_t>(m_bus.state())});
        }
    } else if (m_sync_fail_cycles < m_cfg.tx_down_cycles && ++m_sync_fail_cycles == m_cfg.tx_down_cycles &&
               m_bus.state() != hal::CanBusState::BusOff) {
        // No SYNC, no master heartbeat for as long as the nodes' own consumer waits: they have stopped,
        // in a state this master cannot know. Lost, to be re-booted once the bus takes frames again.
        m_tx_down_reported = true;
        pushEvent(Event{now_ns, EventKind::TxFailing, 0, 0, 0, m_sync_fail_cycles});
        for (std::size_t i = 0; i < m_count; ++i) markLost(m_nodes[i], NodeLoss::BusOff, now_ns);
    }
    if (m_cfg.master_heartbeat_ms > 0 && now_ns >= m_next_heartbeat_ns) {
        // A master in the boot phase reports PreOperational, then Operational.
        sendFrame(heartbeatFrame(m_cfg.master_id, bootDone() ? NmtState::Operational : NmtState::PreOperational));
        const std::int64_t period = static_cast<std::int64_t>(m_cfg.master_heartbeat_ms) * 1'000'000;
        m_next_heartbeat_ns += period;
        if (m_next_heartbeat_ns <= now_ns) m_next_heartbeat_ns = now_ns + period;  // after a stall: no burst
    }
    for (std::size_t i = 0; i < m_count; ++i) {
        Node& n = m_nodes[i];
        if (n.sdo.busy && now_ns >= n.sdo.deadline_ns) {
            n.sdo.busy = false;
            n.sdo.result.status = SdoStatus::TimedOut;
            n.sdo.result.abort_code = sdo_abort::kTimeout;
            pushEvent(Event{now_ns, EventKind::SdoTimeout, n.cfg.id, n.sdo.req.index, n.sdo.req.sub, sdo_abort::kTimeout});
            // Tell the server the transfer is dead (CiA 301), so a late reply is not taken for the next one.
            SdoMessage a;
            a.kind = SdoKind::Abort;
            a.index = n.sdo.req.index;
            a.sub = n.sdo.req.sub;
            a.abort_code = sdo_abort::kTimeout;
            sendFrame(sdoRequestFrame(n.cfg.id, a));
        }
        if (n.status.lost && n.status.nmt == NmtState::Operational && m_cfg.master_heartbeat_ms > 0 &&
            now_ns - n.status.stop_sent_ns >= static_cast<std::int64_t>(m_cfg.master_heartbeat_ms) * 1'000'000) {
            sendNmt(NmtCommand::Stop, n.cfg.id);
            n.status.stop_sent_ns = now_ns;
        }
        if (n.status.phase == BootPhase::Done && !n.status.lost && n.cfg.heartbeat_ms > 0 &&
            now_ns - n.status.last_heartbeat_ns > n.heartbeat_timeout_ns)
            markLost(n, NodeLoss::HeartbeatTimeout, now_ns);
    }
}

}  // namespace canopen
}  // namespace fw
