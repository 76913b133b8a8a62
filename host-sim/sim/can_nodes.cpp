#include "host-sim/sim/can_nodes.hpp"

#include <cstdio>
#include <cstdlib>

#include "firmware/canopen/cia402_drive.hpp"
#include "firmware/canopen/node_config.hpp"
#include "firmware/canopen/pdo.hpp"
#include "textio/number.hpp"

#include <limits>

namespace sim {

using namespace fw::canopen;

namespace {
constexpr std::uint32_t kInvalid = 0x80000000u;
}  // namespace

SimCanopenNode::SimCanopenNode(std::uint8_t id, std::uint32_t device_type, std::uint32_t product, int tpdos)
    : m_id(id), m_device_type(device_type), m_product(product), m_tpdo_count(tpdos < 4 ? 4 : (tpdos > 8 ? 8 : tpdos)) {
    m_od.reserve(static_cast<std::size_t>(120 + 20 * m_tpdo_count + 40));
    add(0x1000, 0, 4, false, device_type);
    add(0x1001, 0, 1, false, 0);
    add(0x1006, 0, 4, true, 0);
    add(0x1007, 0, 4, true, 0);
    add(0x1016, 0, 1, false, 1);
    add(0x1016, 1, 4, true, 0);
    add(0x1017, 0, 2, true, 0);
    add(0x1018, 0, 1, false, 4);
    add(0x1018, 1, 4, false, kVendorId);
    add(0x1018, 2, 4, false, product);
    add(0x1018, 3, 4, false, 1);
    add(0x1018, 4, 4, false, id);
    for (std::uint16_t p = 0; p < 4; ++p) {
        add(static_cast<std::uint16_t>(0x1400 + p), 1, 4, true, kInvalid | (kCobRpdo1 + 0x100u * p + id));
        add(static_cast<std::uint16_t>(0x1400 + p), 2, 1, true, 0xFF);
        for (std::uint8_t s = 0; s <= 8; ++s) add(static_cast<std::uint16_t>(0x1600 + p), s, s == 0 ? 1 : 4, true, 0);
    }
    for (std::uint16_t p = 0; p < m_tpdo_count; ++p) {
        // TPDO5.. have no pre-defined COB-ID (CiA 301): invalid 0 until configured.
        add(static_cast<std::uint16_t>(0x1800 + p), 1, 4, true, kInvalid | (p < 4 ? kCobTpdo1 + 0x100u * p + id : 0u));
        add(static_cast<std::uint16_t>(0x1800 + p), 2, 1, true, 0xFF);
        for (std::uint8_t s = 0; s <= 8; ++s) add(static_cast<std::uint16_t>(0x1A00 + p), s, s == 0 ? 1 : 4, true, 0);
    }
}

void SimCanopenNode::add(std::uint16_t index, std::uint8_t sub, std::uint8_t size, bool writable, std::uint32_t value) {
    if (m_od.size() >= m_od_slot.size() / 2) {  // a programming error in a node's construction
        textio::print(stderr, "SimCanopenNode %u: object dictionary over %zu entries\n", m_id, m_od_slot.size() / 2);
        std::abort();
    }
    m_od.push_back(OdEntry{index, sub, size, writable, value});
    m_defaults = m_od;  // construction only
    commChanged();
    // Index of the new entry in the open-addressing table (positions in m_od stay valid when it moves).
    std::size_t h = odSlot(index, sub);
    while (m_od_slot[h] >= 0) h = (h + 1) & (m_od_slot.size() - 1);
    m_od_slot[h] = static_cast<std::int16_t>(m_od.size() - 1);
}

std::size_t SimCanopenNode::odSlot(std::uint16_t index, std::uint8_t sub) {
    const std::uint32_t key = (static_cast<std::uint32_t>(index) << 8) | sub;
    return (key * 2654435761u) >> (32 - kOdSlotBits);
}

// Every PDO and SDO access looks an entry up: a hash of (index, sub) with linear probing, not a scan.
OdEntry* SimCanopenNode::find(std::uint16_t index, std::uint8_t sub) {
    for (std::size_t h = odSlot(index, sub); m_od_slot[h] >= 0; h = (h + 1) & (m_od_slot.size() - 1)) {
        OdEntry& e = m_od[static_cast<std::size_t>(m_od_slot[h])];
        if (e.index == index && e.sub == sub) return &e;
    }
    return nullptr;
}

std::uint32_t SimCanopenNode::get(std::uint16_t index, std::uint8_t sub) {
    const OdEntry* e = find(index, sub);
    return e ? e->value : 0;
}

void SimCanopenNode::set(std::uint16_t index, std::uint8_t sub, std::uint32_t v) {
    if (OdEntry* e = find(index, sub)) e->value = v & sizeMask(e->size);
    if (index < 0x2000) commChanged();
}

std::size_t SimCanopenNode::position(std::uint16_t index, std::uint8_t sub) {
    const OdEntry* e = find(index, sub);
    if (!e) {  // a programming error in a node's construction
        std::fprintf(stderr, "SimCanopenNode %u: no object 0x%04X:%02X\n", m_id, index, sub);
        std::abort();
    }
    return static_cast<std::size_t>(e - m_od.data());
}

void SimCanopenNode::setIdentityProduct(std::uint32_t p) {
    m_product = p;
    set(0x1018, 2, p);
    for (auto& e : m_defaults)
        if (e.index == 0x1018 && e.sub == 2) e.value = p;
}

void SimCanopenNode::send(hal::CanBus& bus, const hal::CanFrame& f) {
    if (!m_silent) (void)bus.send(f);  // a full queue loses the frame, as on a real bus
}

void SimCanopenNode::sendEmcy(hal::CanBus& bus, std::uint16_t code, std::uint8_t reg) {
    Emcy e;
    e.code = code;
    e.error_register = reg;
    set(0x1001, 0, reg);
    send(bus, emcyFrame(m_id, e));
}

void SimCanopenNode::resetCommunication(hal::CanBus& bus, std::int64_t now_ns) {
    // Communication objects (0x1000-0x1FFF) back to their defaults.
    for (std::size_t i = 0; i < m_od.size() && i < m_defaults.size(); ++i)
        if (m_od[i].index < 0x2000) m_od[i].value = m_defaults[i].value;
    commChanged();
    m_rpdo_pending = 0;
    m_master_seen = false;
    m_master_lost = false;
    m_nmt = NmtState::PreOperational;
    send(bus, heartbeatFrame(m_id, NmtState::BootUp));
    m_next_hb_ns = now_ns;
    timersChanged();
}

void SimCanopenNode::powerOn(hal::CanBus& bus, std::int64_t now_ns) {
    m_od = m_defaults;  // same entries in the same order: the slot table stays valid
    commChanged();
    onResetApplication();
    resetCommunication(bus, now_ns);
}

void SimCanopenNode::onSyncFrame(hal::CanBus& bus, std::int64_t now_ns) {
    ++m_syncs;
    for (unsigned m = m_rpdo_pending, p = 0; m != 0; m >>= 1, ++p)
        if (m & 1u) applyRpdo(m_rpdo_latch[p], static_cast<int>(p));
    m_rpdo_pending = 0;
    onSync(bus, now_ns);
    sendTpdos(bus);
    if (++m_op_syncs == 0) restartTpdoCycle();
}

void SimCanopenNode::handleService(hal::CanBus& bus, const hal::CanFrame& f, std::int64_t now_ns) {
    if (f.isError() || f.isExt() || f.isRtr()) return;
    const std::uint32_t cob = f.cobId();
    // A COB-ID of the PDO range (0x180-0x57F, the frequent case: an RPDO) is no NMT command, heartbeat or
    // SDO request: straight to the RPDOs, as the decoders below would find.
    if (cob >= kCobTpdo1 && cob < kCobSdoTx) {
        if (m_nmt == NmtState::Operational) latchRpdo(f, cob);
        return;
    }
    NmtCommand cmd;
    std::uint8_t node = 0;
    if (decodeNmt(f, cmd, node)) {
        if (node != 0 && node != m_id) return;
        switch (cmd) {
            case NmtCommand::Start:
                if (m_nmt != NmtState::Operational) {
                    m_op_syncs = 0;
                    restartTpdoCycle();
                }
                m_nmt = NmtState::Operational;
                break;
            // CiA 402: leaving Operational is a connection abort (the 0x6007 reaction), as a master loss.
            case NmtCommand::Stop:
                if (m_nmt == NmtState::Operational) onMasterLost(bus, now_ns);
                m_nmt = NmtState::Stopped;
                break;
            case NmtCommand::PreOperational:
                if (m_nmt == NmtState::Operational) onMasterLost(bus, now_ns);
                m_nmt = NmtState::PreOperational;
                break;
            case NmtCommand::ResetNode: powerOn(bus, now_ns); break;
            case NmtCommand::ResetCommunication: resetCommunication(bus, now_ns); break;
        }
        return;
    }
    if (m_nmt == NmtState::Stopped) return;
    std::uint8_t hb_node = 0;
    NmtState hb_state;
    if (decodeHeartbeat(f, hb_node, hb_state)) {
        const std::uint32_t c = commCache().consumer;
        if (c != 0 && ((c >> 16) & 0x7F) == hb_node) {
            if (m_master_lost) sendEmcy(bus, 0x0000, 0x00);  // the heartbeat error has cleared: error reset
            m_master_seen = true;
            m_master_lost = false;
            m_master_hb_ns = now_ns;
            timersChanged();
        }
        return;
    }
    SdoMessage m;
    if (decodeSdo(f, false, node, m)) {
        if (node == m_id) sdo(bus, m);
        return;
    }
    if (m_nmt == NmtState::Operational) latchRpdo(f, cob);
}

void SimCanopenNode::latchRpdo(const hal::CanFrame& f, std::uint32_t cob) {
    const CommCache& pc = commCache();
    for (int p = 0; p < 4; ++p) {
        if (pc.rpdo_cob[static_cast<std::size_t>(p)] == cob) {
            m_rpdo_latch[static_cast<std::size_t>(p)] = f;  // synchronous: applied at the next SYNC
            m_rpdo_pending = static_cast<std::uint8_t>(m_rpdo_pending | (1u << p));
            return;
        }
    }
}

std::size_t SimCanopenNode::consumedCobs(std::array<std::uint16_t, 8>& out) {
    std::size_t n = 0;
    out[n++] = kCobNmt;
    out[n++] = kCobSync;
    out[n++] = static_cast<std::uint16_t>(kCobSdoRx + m_id);
    const std::uint32_t c = commCache().consumer;
    if (c != 0) out[n++] = static_cast<std::uint16_t>(kCobHeartbeat + ((c >> 16) & 0x7F));
    for (const std::uint32_t cob : commCache().rpdo_cob)
        if (cob != 0xFFFFFFFFu) out[n++] = static_cast<std::uint16_t>(cob);
    return n;
}

void SimCanopenNode::runTimers(hal::CanBus& bus, std::int64_t now_ns) {
    // A silent node (its CAN link dead) hears nothing: its heartbeat consumer still runs, so the
    // master's heartbeat times out and the node takes its communication-loss reaction (0x6007).
    if (m_nmt == NmtState::Unknown) return;
    const CommCache& cc = commCache();
    const std::uint32_t hb = cc.heartbeat_ms;
    if (hb > 0 && now_ns >= m_next_hb_ns) {
        send(bus, heartbeatFrame(m_id, m_nmt));
        m_next_hb_ns = now_ns + static_cast<std::int64_t>(hb) * 1'000'000;
    }
    const std::uint32_t c = cc.consumer;
    const std::int64_t timeout = static_cast<std::int64_t>(c & 0xFFFF) * 1'000'000;
    const bool consuming = c != 0 && timeout > 0 && m_master_seen && !m_master_lost;
    if (consuming && now_ns - m_master_hb_ns > timeout) {
        m_master_lost = true;
        sendEmcy(bus, 0x8130, 0x11);  // heartbeat error; error register: generic + communication
        onMasterLost(bus, now_ns);
        timersChanged();
        return;
    }
    // Nothing to do before the next heartbeat is due or the master's times out (now - last > timeout).
    std::int64_t due = hb > 0 ? m_next_hb_ns : std::numeric_limits<std::int64_t>::max();
    if (consuming && m_master_hb_ns + timeout + 1 < due) due = m_master_hb_ns + timeout + 1;
    m_timer_due_ns = due;
    m_timer_gen = m_comm_gen;
}

void SimCanopenNode::sdo(hal::CanBus& bus, const SdoMessage& m) {
    if (m_nmt != NmtState::PreOperational && m_nmt != NmtState::Operational) return;
    ++m_sdo_requests;
    SdoMessage r;
    r.index = m.index;
    r.sub = m.sub;
    auto abort = [&](std::uint32_t code) {
        r.kind = SdoKind::Abort;
        r.abort_code = code;
        send(bus, sdoReplyFrame(m_id, r));
    };
    if (m.kind == SdoKind::Abort) return;  // the client gave up: nothing in flight on our side
    if (m_abort_code && m.index == m_abort_index && m.sub == m_abort_sub) return abort(m_abort_code);
    OdEntry* e = find(m.index, m.sub);
    if (!e) {
        bool any = false;
        for (auto& x : m_od) any = any || x.index == m.index;
        return abort(any ? sdo_abort::kNoSub : sdo_abort::kNoObject);
    }
    if (m.kind == SdoKind::UploadRequest) {
        r.kind = SdoKind::UploadResponse;
        r.size = e->size;
        r.value = e->value;
        send(bus, sdoReplyFrame(m_id, r));
        return;
    }
    if (m.kind != SdoKind::DownloadRequest) return abort(sdo_abort::kCommand);
    if (!e->writable) return abort(sdo_abort::kReadOnly);
    if (m.size != e->size) return abort(m.size > e->size ? sdo_abort::kLengthHigh : sdo_abort::kLengthLow);
    // PDO mapping rules: a mapping changes only while its PDO is invalid and sub 0 is 0.
    const bool is_map = (m.index >= 0x1600 && m.index <= 0x1603) || (m.index >= 0x1A00 && m.index <= 0x1A03);
    if (is_map) {
        const std::uint16_t comm = static_cast<std::uint16_t>(m.index - 0x200);
        if (!(get(comm, 1) & kInvalid)) return abort(sdo_abort::kDeviceState);
        if (m.sub == 0) {
            if (m.value > 8) return abort(sdo_abort::kMapLength);
            std::uint32_t bits = 0;
            for (std::uint8_t s = 1; s <= m.value; ++s) {
                const std::uint32_t me = get(m.index, s);
                const OdEntry* t = find(static_cast<std::uint16_t>(me >> 16), static_cast<std::uint8_t>(me >> 8));
                if (!t || (me & 0xFF) != 8u * t->size) return abort(sdo_abort::kNoMap);
                bits += me & 0xFF;
            }
            if (bits > 64) return abort(sdo_abort::kMapLength);
        } else if (get(m.index, 0) != 0) {
            return abort(sdo_abort::kDeviceState);
        }
    }
    if (const std::uint32_t code = checkWrite(m.index, m.sub, m.value)) return abort(code);
    e->value = m.value & sizeMask(e->size);
    if (m.index < 0x2000) commChanged();
    r.kind = SdoKind::DownloadResponse;
    send(bus, sdoReplyFrame(m_id, r));
}

void SimCanopenNode::applyRpdo(const hal::CanFrame& f, int p) {
    const Mapping& m = commCache().rpdo[static_cast<std::size_t>(p)];
    const std::uint64_t payload = getU64(f.data.data());
    for (int s = 0; s < m.n; ++s) {
        if (m.end[s] > f.dlc) return;  // short RPDO: ignored (CiA 301 would send EMCY 0x8210)
        if (OdEntry* e = m.entry[s]) e->value = static_cast<std::uint32_t>((payload >> m.shift[s]) & m.store_mask[s]);
        if (m.index[s] < 0x2000) commChanged();
    }
}

// A PDO's mapping objects (sub 0: count, subs 1..8: index << 16 | sub << 8 | bits) resolved to entries.
void SimCanopenNode::resolveMapping(std::uint16_t map_index, Mapping& m) {
    m.n = 0;
    std::uint32_t byte = 0;
    const std::uint32_t n = get(map_index, 0);
    for (std::uint8_t s = 1; s <= n && s <= 8; ++s) {
        const std::uint32_t me = get(map_index, s);
        const std::uint32_t len = (me & 0xFF) / 8;
        const std::uint32_t in_frame = byte >= 8 ? 0 : (len < 8 - byte ? len : 8 - byte);  // bytes within 8
        m.index[m.n] = static_cast<std::uint16_t>(me >> 16);
        m.entry[m.n] = find(m.index[m.n], static_cast<std::uint8_t>(me >> 8));
        m.end[m.n] = static_cast<std::uint8_t>(byte + len > 255 ? 255 : byte + len);
        m.shift[m.n] = static_cast<std::uint8_t>(in_frame ? 8 * byte : 0);
        m.mask[m.n] = in_frame >= 8 ? ~0ull : (std::uint64_t{1} << (8 * in_frame)) - 1;
        m.store_mask[m.n] = m.entry[m.n] ? m.mask[m.n] & sizeMask(m.entry[m.n]->size) : 0;
        byte += len;
        ++m.n;
    }
    m.bytes = static_cast<std::uint8_t>(byte < 8 ? byte : 8);
}

// The PDO and heartbeat configuration as the communication objects say, resolved once per change of
// them (SDO downloads and set() of 0x1000-0x1FFF, resets) instead of looked up for every frame and SYNC.
SimCanopenNode::CommCache& SimCanopenNode::resolveComm() {
    m_comm.heartbeat_ms = get(0x1017, 0);
    m_comm.consumer = get(0x1016, 1);
    for (int p = 0; p < 4; ++p) {
        const std::uint32_t c = get(static_cast<std::uint16_t>(0x1400 + p), 1);
        m_comm.rpdo_cob[static_cast<std::size_t>(p)] = (c & kInvalid) ? 0xFFFFFFFFu : (c & 0x7FF);
        resolveMapping(static_cast<std::uint16_t>(0x1600 + p), m_comm.rpdo[static_cast<std::size_t>(p)]);
    }
    m_comm.tpdo_count = 0;
    for (int p = 0; p < m_tpdo_count; ++p) {
        const std::uint16_t comm = static_cast<std::uint16_t>(0x1800 + p);
        const std::uint32_t c = get(comm, 1), type = get(comm, 2);
        if ((c & kInvalid) || type < 1 || type > 240) continue;  // synchronous types only
        Tpdo& t = m_comm.tpdo[static_cast<std::size_t>(m_comm.tpdo_count++)];
        t.type = type;
        t.wait = (type - m_op_syncs % type) % type;
        t.cob = c & 0x7FF;
        resolveMapping(static_cast<std::uint16_t>(0x1A00 + p), t.map);
    }
    m_comm.gen = m_comm_gen;
    return m_comm;
}

bool SimCanopenNode::tpdoDue() {
    const CommCache& cc = commCache();
    for (int p = 0; p < cc.tpdo_count; ++p)
        if (cc.tpdo[static_cast<std::size_t>(p)].wait == 0) return true;
    return false;
}

void SimCanopenNode::sendTpdos(hal::CanBus& bus) {
    CommCache& cc = commCache();
    for (int p = 0; p < cc.tpdo_count; ++p) {
        Tpdo& t = cc.tpdo[static_cast<std::size_t>(p)];
        if (t.wait != 0) {  // every type-th SYNC
            --t.wait;
            continue;
        }
        t.wait = t.type - 1;
        std::uint64_t payload = 0;  // the mapped values little-endian one after the other
        for (int s = 0; s < t.map.n; ++s)
            if (const OdEntry* e = t.map.entry[s]) payload |= (e->value & t.map.mask[s]) << t.map.shift[s];
        hal::CanFrame f;
        f.id = t.cob;
        putU64(f.data.data(), payload);
        f.dlc = t.map.bytes;
        if (m_bad_dlc && f.dlc > 0) --f.dlc;
        send(bus, f);
        if (m_dup_tpdo) send(bus, f);
    }
}

// --- CiA 402 drive ---

SimDriveNode::SimDriveNode(std::uint8_t id, JackPlant& plant)
    : SimCanopenNode(id, 0x00020192, kProductDrive), m_plant(plant) {
    add(kObjControlword, 0, 2, true, 0);
    add(kObjStatusword, 0, 2, false, statuswordFor(hal::DriveState::SwitchOnDisabled));
    add(kObjModes, 0, 1, true, 0);
    add(kObjModesDisplay, 0, 1, false, 0);
    add(kObjPositionActual, 0, 4, false, 0);
    add(kObjTargetVelocity, 0, 4, true, 0);
    add(kObjAbortConnection, 0, 2, true, 1);
    add(kObjQuickStopOption, 0, 2, true, 2);
    m_cw = position(kObjControlword, 0);
    m_sw = position(kObjStatusword, 0);
    m_modes = position(kObjModes, 0);
    m_modes_display = position(kObjModesDisplay, 0);
    m_position = position(kObjPositionActual, 0);
    m_target_velocity = position(kObjTargetVelocity, 0);
}

// The node's CiA 402 state machine commands its plant with (void): the plant refuses only what its own
// state forbids (a fault), and the node reports that state in its statusword, which the master reads.
void SimDriveNode::onResetApplication() {
    (void)m_plant.commandDisable();
    m_state = m_plant.driveState() == hal::DriveState::Fault ? hal::DriveState::Fault : hal::DriveState::SwitchOnDisabled;
    m_prev_cw = 0;
}

std::uint32_t SimDriveNode::checkWrite(std::uint16_t index, std::uint8_t, std::uint32_t value) {
    const auto sv = static_cast<std::int32_t>(static_cast<std::int16_t>(value & 0xFFFF));
    if (index == kObjModes) {
        const auto mode = static_cast<std::int8_t>(value & 0xFF);
        if (mode != 0 && mode != kModeCsv) return sdo_abort::kValueRange;  // this drive does CSV only
        if (m_state == hal::DriveState::OperationEnabled) return sdo_abort::kDeviceState;
    }
    if (index == kObjAbortConnection && (sv < 0 || sv > 3)) return sdo_abort::kValueRange;
    if (index == kObjQuickStopOption && (sv < 0 || sv > 7)) return sdo_abort::kValueRange;
    return 0;
}

void SimDriveNode::onMasterLost(hal::CanBus&, std::int64_t) {
    const auto reaction = static_cast<std::int16_t>(get(kObjAbortConnection, 0));
    if (m_state != hal::DriveState::OperationEnabled) return;
    if (reaction == 3) {
        (void)m_plant.commandQuickStop();
        m_state = hal::DriveState::QuickStopActive;
    } else if (reaction == 2) {
        (void)m_plant.commandDisable();
        m_state = hal::DriveState::SwitchOnDisabled;
    } else if (reaction == 1) {
        m_plant.injectFault(hal::drive_fault::kCommunication);
        m_state = hal::DriveState::Fault;
    }
}

void SimDriveNode::controlword(hal::CanBus& bus, std::uint16_t c) {
    using S = hal::DriveState;
    const bool reset_edge = (c & 0x80) && !(m_prev_cw & 0x80);
    m_prev_cw = c;
    if (m_state == S::Fault) {
        if (reset_edge && !m_sto_off) {
            (void)m_plant.commandFaultReset();
            if (m_plant.driveState() != S::Fault) {
                m_state = S::SwitchOnDisabled;
                sendEmcy(bus, 0x0000, 0x00);  // error reset
            }
        }
        return;
    }
    const bool disable_voltage = (c & 0x02) == 0;
    const bool quick_stop = (c & 0x06) == 0x02;
    const bool shutdown = (c & 0x87) == 0x06;
    const bool switch_on = (c & 0x8F) == 0x07;
    const bool enable_op = (c & 0x8F) == 0x0F;
    switch (m_state) {
        case S::NotReady: m_state = S::SwitchOnDisabled; break;
        case S::SwitchOnDisabled:
            if (shutdown) m_state = S::ReadyToSwitchOn;
            break;
        case S::ReadyToSwitchOn:
            if (disable_voltage || quick_stop) m_state = S::SwitchOnDisabled;
            else if (switch_on || enable_op) m_state = S::SwitchedOn;
            break;
        case S::SwitchedOn:
            if (disable_voltage || quick_stop) m_state = S::SwitchOnDisabled;
            else if (shutdown) m_state = S::ReadyToSwitchOn;
            else if (enable_op && !m_sto_off) {
                if (m_plant.driveState() != S::OperationEnabled) (void)m_plant.commandEnable();
                if (m_plant.driveState() == S::OperationEnabled) m_state = S::OperationEnabled;
            }
            break;
        case S::OperationEnabled:
            if (quick_stop) { (void)m_plant.commandQuickStop(); m_state = S::QuickStopActive; }
            else if (disable_voltage) { (void)m_plant.commandDisable(); m_state = S::SwitchOnDisabled; }
            else if (shutdown) { (void)m_plant.commandDisable(); m_state = S::ReadyToSwitchOn; }
            else if (switch_on) { (void)m_plant.commandDisable(); m_state = S::SwitchedOn; }
            break;
        case S::QuickStopActive:
            if (disable_voltage && !quick_stop) { (void)m_plant.commandDisable(); m_state = S::SwitchOnDisabled; }
            break;
        case S::Fault: break;
    }
}

void SimDriveNode::onSync(hal::CanBus& bus, std::int64_t) {
    using S = hal::DriveState;
    // The plant's own faults (injected, end of travel) come first: Fault + EMCY once.
    if (m_plant.driveState() == S::Fault && m_state != S::Fault) {
        m_state = S::Fault;
        ++m_emcy_sent;
        sendEmcy(bus, m_plant.faultCode(), 0x01);
    }
    const auto c = static_cast<std::uint16_t>(value(m_cw));
    controlword(bus, c);
    if (m_state == S::QuickStopActive && m_plant.driveState() == S::SwitchOnDisabled) m_state = S::SwitchOnDisabled;
    // Mode: follows 0x6060 except in Operation enabled.
    if (m_state != S::OperationEnabled) setValue(m_modes_display, value(m_modes));
    if (m_state == S::OperationEnabled) {
        const bool halt = (c & 0x0100) != 0;
        const auto target = static_cast<std::int32_t>(value(m_target_velocity));
        const double v = halt || static_cast<std::int8_t>(value(m_modes_display)) != kModeCsv
                             ? 0.0
                             : VelocityScale{m_plant.params().main_scale.metres_per_count}.toMps(target);
        (void)m_plant.commandVelocity(v);
    }
    setValue(m_sw, statuswordFor(m_state) | sw::kVoltageEnabled | sw::kRemote);
    setValue(m_position, static_cast<std::uint32_t>(static_cast<std::int32_t>(m_plant.mainCounts())));
}

void SimDriveNode::setSafeTorqueOff(hal::CanBus& bus, bool off) {
    m_sto_off = off;
    if (!off) return;
    const hal::DriveState p = m_plant.driveState();
    if (p != hal::DriveState::OperationEnabled && p != hal::DriveState::QuickStopActive) return;  // no torque
    m_plant.injectFault(hal::drive_fault::kSafeTorqueOff);  // power off, brake
    m_state = hal::DriveState::Fault;
    ++m_emcy_sent;
    sendEmcy(bus, hal::drive_fault::kSafeTorqueOff, 0x01);
}

// --- CiA 406 encoder ---

SimEncoderNode::SimEncoderNode(std::uint8_t id, const JackPlant& plant)
    : SimCanopenNode(id, 0x00010196, kProductEncoder), m_plant(plant) {
    add(kObjEncoderPosition, 0, 4, false, 0);
    m_position = position(kObjEncoderPosition, 0);
}

void SimEncoderNode::onSync(hal::CanBus&, std::int64_t) {
    setValue(m_position, static_cast<std::uint32_t>(m_plant.auxCounts()));
}

// --- CiA 401 I/O ---

SimIoNode::SimIoNode(std::uint8_t id, const std::array<const JackPlant*, hal::kJackCount>& plants)
    : SimCanopenNode(id, 0x000F0191, kProductIo), m_plants(plants) {
    add(kObjDigitalInputs, 0, 1, false, 4);
    for (std::uint8_t s = 1; s <= 4; ++s) add(kObjDigitalInputs, s, 1, false, 0);
    for (std::uint8_t s = 1; s <= 4; ++s) m_inputs[s - 1u] = position(kObjDigitalInputs, s);
    add(0x6200, 0, 1, false, 1);
    add(0x6200, 1, 1, false, 0);  // not writable by SDO: only the HPC's RPDO sets it
    m_outputs = position(0x6200, 1);
}

void SimIoNode::stoFrame(const hal::CanFrame& f, std::int64_t now_ns) {
    if (silent() || nmtState() != NmtState::Operational || f.dlc != 1) return;
    setValue(m_outputs, f.data[0]);
    m_sto_t = now_ns;
}

bool SimIoNode::stoReleased(std::int64_t now_ns) const {
    return !silent() && nmtState() == NmtState::Operational && (value(m_outputs) & 1u) != 0 && m_sto_t >= 0 &&
           now_ns - m_sto_t <= kStoWatchdogNs;
}

void SimIoNode::onSync(hal::CanBus&, std::int64_t) {
    hal::LimitSnapshot s{};
    s.ujoint_mask = m_ujoint;
    s.estop = m_estop;
    for (int i = 0; i < hal::kJackCount; ++i) {
        const JackPlant* p = m_plants[static_cast<std::size_t>(i)];
        if (!p) continue;
        if (p->lowEndSwitch()) s.jack_low_mask = static_cast<std::uint8_t>(s.jack_low_mask | (1u << i));
        if (p->highEndSwitch()) s.jack_high_mask = static_cast<std::uint8_t>(s.jack_high_mask | (1u << i));
    }
    std::uint8_t w[4];
    limitsToWire(s, w);
    for (std::size_t k = 0; k < 4; ++k) setValue(m_inputs[k], w[k]);
}

// --- sensor node (CiA 401 analogue inputs) ---

SimSensorNode::SimSensorNode(std::uint8_t id) : SimCanopenNode(id, 0x00080191, kProductSensors, kSensorTpdos) {
    add(kObjAnalogInputs, 0, 1, false, kSensorChannels);
    for (int ch = 1; ch <= kSensorChannels; ++ch)
        add(kObjAnalogInputs, static_cast<std::uint8_t>(ch), 2, false, static_cast<std::uint16_t>(kSensorNoReading));
}

void SimSensorNode::onSync(hal::CanBus&, std::int64_t) {
    if (!tpdoDue()) return;  // 28 conversions for TPDOs that go out at every 20th SYNC only
    hal::TemperatureSnapshot t{};
    hal::WeatherReading w{};
    if (m_temps) {
        if (m_temps->read(t) != hal::Status::Ok) t = hal::TemperatureSnapshot{};
    } else {
        const hal::TemperatureReading r = hal::TemperatureReading::fromKelvin(288.15);
        for (auto& j : t.jack) j.fill(r);
        t.cone.fill(r);
        t.ambient = r;
    }
    if (m_weather) {
        if (m_weather->read(w) != hal::Status::Ok) w.valid = false;
    } else {
        w = hal::WeatherReading{101325.0, 288.15, 0.5, 0.0, 0.0, true, 0};
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    auto put = [this](int ch, double si) {
        set(kObjAnalogInputs, static_cast<std::uint8_t>(ch), static_cast<std::uint16_t>(sensorToWire(ch, si)));
    };
    auto temp = [nan](const hal::TemperatureReading& r) { return r.valid ? r.kelvin : nan; };
    for (int i = 0; i < hal::kJackCount; ++i)
        for (int s = 0; s < hal::kSensorsPerJack; ++s)
            put(sensorJackChannel(i, s), temp(t.jack[static_cast<std::size_t>(i)][static_cast<std::size_t>(s)]));
    for (int c = 0; c < hal::kConeSensorCount; ++c) put(kSensorChCone0 + c, temp(t.cone[static_cast<std::size_t>(c)]));
    put(kSensorChAmbient, temp(t.ambient));
    put(kSensorChAirTemp, w.valid ? w.temperature_k : nan);
    put(kSensorChPressure, w.valid ? w.pressure_pa : nan);
    put(kSensorChHumidity, w.valid ? w.relative_humidity : nan);
    put(kSensorChWindSpeed, w.valid ? w.wind_speed_mps : nan);
    put(kSensorChWindDir, w.valid ? w.wind_direction : nan);
}

// --- routing frames to the nodes that consume them ---

void CobRouter::add(SimCanopenNode& n) {
    if (m_count == m_nodes.size()) {  // a programming error in a bus's construction
        textio::print(stderr, "CobRouter: more than %zu nodes on one endpoint\n", m_nodes.size());
        std::abort();
    }
    m_nodes[m_count++] = &n;
    n.m_comm_sink = &m_changes;
    m_built = false;
}

void CobRouter::rebuild() {
    m_mask.fill(0);
    for (std::size_t k = 0; k < m_count; ++k) {
        std::array<std::uint16_t, 8> cobs{};
        const std::size_t n = m_nodes[k]->consumedCobs(cobs);
        for (std::size_t i = 0; i < n; ++i) m_mask[cobs[i] & 0x7FF] |= static_cast<std::uint8_t>(1u << k);
    }
    m_built_changes = m_changes;
    m_built = true;
}

void CobRouter::deliver(hal::CanBus& bus, const hal::CanFrame& f, std::int64_t now_ns) {
    if (f.isError() || f.isExt() || f.isRtr()) return;  // no node acts on these
    if (!m_built || m_built_changes != m_changes) rebuild();
    for (unsigned m = m_mask[f.cobId()], k = 0; m != 0; m >>= 1, ++k)
        if (m & 1u) m_nodes[k]->handle(bus, f, now_ns);
}

// --- the mount ---

namespace {
std::array<const JackPlant*, 6> constPlants(const std::array<JackPlant*, 6>& p) {
    return {{p[0], p[1], p[2], p[3], p[4], p[5]}};
}
}  // namespace

SimMountNodes::SimMountNodes(std::array<JackPlant*, 6> plants, hal::CanBus& can0, hal::CanBus& can1,
                             const fw::canopen::NodeIds& ids)
    : m_plants(plants),
      m_can0(can0),
      m_can1(can1),
      m_drives{{SimDriveNode(ids.drive[0], *plants[0]), SimDriveNode(ids.drive[1], *plants[1]),
                SimDriveNode(ids.drive[2], *plants[2]), SimDriveNode(ids.drive[3], *plants[3]),
                SimDriveNode(ids.drive[4], *plants[4]), SimDriveNode(ids.drive[5], *plants[5])}},
      m_encoders{{SimEncoderNode(ids.encoder[0], *plants[0]), SimEncoderNode(ids.encoder[1], *plants[1]),
                  SimEncoderNode(ids.encoder[2], *plants[2]), SimEncoderNode(ids.encoder[3], *plants[3]),
                  SimEncoderNode(ids.encoder[4], *plants[4]), SimEncoderNode(ids.encoder[5], *plants[5])}},
      m_io(ids.io, constPlants(plants)),
      m_sensors(ids.sensor) {
    for (auto& d : m_drives) m_route0.add(d);
    for (auto& e : m_encoders) m_route1.add(e);
    m_route1.add(m_io);
    m_route1.add(m_sensors);
}

void SimMountNodes::powerOn(std::int64_t now_ns) {
    for (auto& d : m_drives) d.powerOn(m_can0, now_ns);
    for (auto& e : m_encoders) e.powerOn(m_can1, now_ns);
    m_io.powerOn(m_can1, now_ns);
    m_sensors.powerOn(m_can1, now_ns);
}

void SimMountNodes::setAllSilent(bool s) {
    for (auto& d : m_drives) d.setSilent(s);
    for (auto& e : m_encoders) e.setSilent(s);
    m_io.setSilent(s);
    m_sensors.setSilent(s);
}

void SimMountNodes::process(std::int64_t now_ns, bool step_plants) {
    hal::CanRxFrame rx;
    for (int k = 0; k < 1024 && m_can0.receive(rx); ++k) {
        m_route0.deliver(m_can0, rx.frame, now_ns);
        if (isSync(rx.frame)) {
            ++m_syncs;
            if (step_plants)
                for (auto* p : m_plants) p->step();
        }
    }
    for (int k = 0; k < 1024 && m_can1.receive(rx); ++k) {
        if (rx.frame.id == 0x200u + kIoNode) m_io.stoFrame(rx.frame, now_ns);  // 11-bit, no flags: the STO RPDO
        m_route1.deliver(m_can1, rx.frame, now_ns);
    }
    if (m_sto_wired) {
        const bool off = !m_io.stoReleased(now_ns);
        for (auto& d : m_drives) d.setSafeTorqueOff(m_can0, off);
    }
    for (auto& d : m_drives) d.timers(m_can0, now_ns);
    for (auto& e : m_encoders) e.timers(m_can1, now_ns);
    m_io.timers(m_can1, now_ns);
    m_sensors.timers(m_can1, now_ns);
}

SimCanopenLink::SimCanopenLink(std::array<JackPlant*, 6> plants, const hal::Clock& clock,
                               const fw::canopen::NetworkParams& params, const kin::Geometry* hpc_geometry)
    : m_bus0("can0", clock),
      m_bus1("can1", clock),
      m_master0(m_bus0.attach()),
      m_master1(m_bus1.attach()),
      m_slave0(m_bus0.attach()),
      m_slave1(m_bus1.attach()),
      m_net(*m_master0, *m_master1, params),
      m_nodes(plants, *m_slave0, *m_slave1, params.nodes) {
    if (hpc_geometry) {
        safety::HpcScales sc;  // the HPC reads the encoders with the mount's calibration, as the ACU does
        sc.main = params.main_scale;
        sc.aux = params.aux_scale;
        m_hpc = std::make_unique<SimHpcNode>(*hpc_geometry, *m_bus0.attach(), *m_bus1.attach(), sc);
        m_nodes.wireSto(true);
    }
}

bool SimCanopenLink::boot(SimClock& clock, int max_steps) {
    LockstepBoard board(clock, this);
    fw::Acu acu(board, nullptr);
    return bootLockstep(acu, clock, max_steps, m_boot_steps);
}

hal::Clock& LockstepBoard::clock() { return m_clock; }
fw::canopen::MountNetwork* LockstepBoard::network() { return m_link ? &m_link->network() : nullptr; }
void LockstepBoard::powerOn(std::int64_t now_ns) {
    if (m_link) m_link->nodes().powerOn(now_ns);
}
void LockstepBoard::afterTransmit(std::int64_t now_ns) {
    if (!m_link) return;
    m_link->nodes().process(now_ns);
    m_link->processHpc(now_ns);
}

bool bootLockstep(fw::Acu& acu, SimClock& clock, int max_cycles, int& cycles) {
    acu.start(clock.monotonicNs());
    for (cycles = 0; cycles < max_cycles; ++cycles) {
        const std::int64_t now = clock.monotonicNs();
        acu.receive(now);
        acu.advance(now);
        if (acu.failed()) return false;
        if (acu.phase() == fw::Acu::Phase::Running) return true;
        acu.transmit(now);
        clock.advance(fw::kTickNs);
    }
    return false;
}

}  // namespace sim
