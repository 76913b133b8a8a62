// Simulated CANopen slaves for host-sim, attached to the sim::JackPlant models: CiA 402 drives, CiA 406
// aux encoders and a CiA 401 I/O node, each with NMT, an expedited SDO server on its object dictionary,
// heartbeat producer (drives also consume the master's), EMCY on faults and SYNC-driven PDOs mapped as
// the master configured them. They run over any hal::CanBus (sim::SimCanBus or hal::SocketCan).
#pragma once
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>
#include "firmware/acu.hpp"
#include "firmware/canopen/frames.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "hal/can.hpp"
#include "hal/limit_switches.hpp"
#include "host-sim/sim/sim_can_bus.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"
#include "host-sim/sim/hpc_node.hpp"
#include "host-sim/sim/jack_plant.hpp"
#include "host-sim/sim/sim_clock.hpp"

namespace sim {

struct OdEntry {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint8_t size;  // bytes 1..4
    bool writable;
    std::uint32_t value;
};

// One CANopen slave: NMT state machine, SDO server, heartbeat, PDO mapping. Devices override the hooks.
class SimCanopenNode {
public:
    // tpdos: TPDOs in the dictionary (0x1800.. / 0x1A00..; 4 pre-defined, up to 8).
    SimCanopenNode(std::uint8_t id, std::uint32_t device_type, std::uint32_t product, int tpdos = 4);
    virtual ~SimCanopenNode() = default;

    std::uint8_t id() const { return m_id; }
    fw::canopen::NmtState nmtState() const { return m_nmt; }
    // Power-on: object dictionary to defaults, boot-up message.
    void powerOn(hal::CanBus& bus, std::int64_t now_ns);
    // One received frame. It acts only on the COB-IDs consumedCobs() lists and ignores the others.
    // SYNC, the most frequent frame (~20 per tick over the nodes), is tested first, inline; the rest is
    // handleService() (never an NMT command: COB-ID 0x080, not 0x000).
    void handle(hal::CanBus& bus, const hal::CanFrame& f, std::int64_t now_ns) {
        if (m_silent) return;
        if (fw::canopen::isSync(f)) {
            if (m_nmt == fw::canopen::NmtState::Operational) onSyncFrame(bus, now_ns);
            return;
        }
        handleService(bus, f, now_ns);
    }
    // The 11-bit COB-IDs handle() acts on: NMT, SYNC, its SDO requests, the heartbeat it consumes
    // (0x1016:01) and its valid RPDOs; returns how many (at most 8). The list stays valid while
    // commGeneration() is unchanged.
    std::size_t consumedCobs(std::array<std::uint16_t, 8>& out);
    std::uint32_t commGeneration() const { return m_comm_gen; }
    // Timers: heartbeat producer, heartbeat consumer. Called for every node at every tick: inline, one
    // compare until the next of them is due (m_timer_due_ns, valid while the configuration is unchanged).
    void timers(hal::CanBus& bus, std::int64_t now_ns) {
        if (m_timer_gen == m_comm_gen && now_ns < m_timer_due_ns) return;
        runTimers(bus, now_ns);
    }

    // Fault injection.
    void setSilent(bool s) { m_silent = s; }                   // dead: hears and says nothing
    bool silent() const { return m_silent; }
    void abortOn(std::uint16_t index, std::uint8_t sub, std::uint32_t code) { m_abort_index = index; m_abort_sub = sub; m_abort_code = code; }
    void setTpdoDlcError(bool on) { m_bad_dlc = on; }          // TPDOs one byte short
    void setDuplicateTpdo(bool on) { m_dup_tpdo = on; }        // each TPDO sent twice
    void setIdentityProduct(std::uint32_t p);                  // 0x1018:02 reads this

    // Object dictionary access (tests, devices).
    OdEntry* find(std::uint16_t index, std::uint8_t sub);
    std::uint32_t get(std::uint16_t index, std::uint8_t sub);
    void set(std::uint16_t index, std::uint8_t sub, std::uint32_t v);
    std::uint32_t sdoRequests() const { return m_sdo_requests; }
    std::uint32_t syncs() const { return m_syncs; }

protected:
    void add(std::uint16_t index, std::uint8_t sub, std::uint8_t size, bool writable, std::uint32_t value);
    // An object's position in the dictionary (it must exist), for the devices' per-SYNC accesses
    // without the hash lookup: positions stay valid, the dictionary is never resized after construction.
    std::size_t position(std::uint16_t index, std::uint8_t sub);
    std::uint32_t value(std::size_t pos) const { return m_od[pos].value; }
    void setValue(std::size_t pos, std::uint32_t v) {  // as set(); inline: the devices' per-SYNC stores
        OdEntry& e = m_od[pos];
        e.value = v & sizeMask(e.size);
        if (e.index < 0x2000) commChanged();
    }
    static std::uint32_t sizeMask(std::uint8_t size) { return size >= 4 ? 0xFFFFFFFFu : ((1u << (8 * size)) - 1u); }
    // Device hooks. onSync runs in Operational, after the RPDOs received since the last SYNC are applied
    // to the dictionary and before the TPDOs are sampled.
    virtual void onSync(hal::CanBus& bus, std::int64_t now_ns) { (void)bus; (void)now_ns; }
    // Extra validation of an SDO write; 0 or an abort code.
    virtual std::uint32_t checkWrite(std::uint16_t index, std::uint8_t sub, std::uint32_t value) {
        (void)index; (void)sub; (void)value; return 0;
    }
    virtual void onMasterLost(hal::CanBus& bus, std::int64_t now_ns) { (void)bus; (void)now_ns; }
    virtual void onResetApplication() {}
    // In onSync: a TPDO goes out at this SYNC (its transmission type says so), so the values are sampled.
    bool tpdoDue();
    void sendEmcy(hal::CanBus& bus, std::uint16_t code, std::uint8_t reg);
    void send(hal::CanBus& bus, const hal::CanFrame& f);

private:
    friend class CobRouter;  // sets m_comm_sink
    void handleService(hal::CanBus& bus, const hal::CanFrame& f, std::int64_t now_ns);
    void onSyncFrame(hal::CanBus& bus, std::int64_t now_ns);
    // A communication object (0x1000-0x1FFF) changed: the cache below and the router's table are stale.
    void commChanged() {
        ++m_comm_gen;
        if (m_comm_sink) ++*m_comm_sink;
    }
    // m_op_syncs restarted (NMT Start, or its 2^32 wrap): every TPDO is due at the next SYNC (0 % type).
    void restartTpdoCycle() {
        for (Tpdo& t : m_comm.tpdo) t.wait = 0;
    }
    void runTimers(hal::CanBus& bus, std::int64_t now_ns);
    // What the timers depend on changed (heartbeat times, master seen / lost, NMT reset): run them next call.
    void timersChanged() { m_timer_due_ns = std::numeric_limits<std::int64_t>::min(); }
    void resetCommunication(hal::CanBus& bus, std::int64_t now_ns);
    void sdo(hal::CanBus& bus, const fw::canopen::SdoMessage& m);
    void latchRpdo(const hal::CanFrame& f, std::uint32_t cob);  // an RPDO's frame kept for the next SYNC
    void applyRpdo(const hal::CanFrame& f, int pdo);
    void sendTpdos(hal::CanBus& bus);

    std::uint8_t m_id;
    std::uint32_t m_device_type, m_product;
    std::vector<OdEntry> m_od;       // built at construction, never resized after
    // A PDO's mapped objects (0x1600.. / 0x1A00..) in frame order: object s is
    // (payload >> shift[s]) & mask[s] of the frame's 8 bytes as one little-endian word and ends at byte
    // end[s] (a shorter RPDO is ignored from it on); a TPDO is `bytes` long (the mapping cut at 8).
    // store_mask[s]: mask[s] and the entry's size together (what an RPDO stores, as set() would).
    struct Mapping {
        int n = 0;
        std::uint8_t bytes = 0;
        std::array<OdEntry*, 8> entry{};  // nullptr: no such object
        std::array<std::uint16_t, 8> index{};
        std::array<std::uint8_t, 8> end{}, shift{};
        std::array<std::uint64_t, 8> mask{}, store_mask{};
    };
    // wait: SYNCs until it is due again, 0 = at this one (m_op_syncs % type == 0 without a division per
    // TPDO per SYNC): set from m_op_syncs when resolved, counted down by sendTpdos().
    struct Tpdo {
        std::uint32_t cob = 0, type = 0, wait = 0;
        Mapping map;
    };
    // PDO and heartbeat configuration resolved from the communication objects (commCache());
    // m_comm_gen counts their changes.
    struct CommCache {
        std::uint32_t gen = ~0u;
        std::uint32_t heartbeat_ms = 0;  // 0x1017: producer time
        std::uint32_t consumer = 0;      // 0x1016:01: master node << 16 | timeout ms (0: none)
        std::array<std::uint32_t, 4> rpdo_cob{};
        std::array<Mapping, 4> rpdo{};
        std::array<Tpdo, 8> tpdo{};  // the valid synchronous ones, in PDO order
        int tpdo_count = 0;
    };
    void resolveMapping(std::uint16_t map_index, Mapping& m);
    CommCache& commCache() { return m_comm.gen == m_comm_gen ? m_comm : resolveComm(); }
    CommCache& resolveComm();
    CommCache m_comm;
    std::uint32_t m_comm_gen = 0;
    std::uint32_t* m_comm_sink = nullptr;  // the CobRouter's change counter, bumped with m_comm_gen
    // find()'s hash table: positions in m_od, -1 empty; at most half full (add() checks).
    static constexpr int kOdSlotBits = 10;
    static std::size_t odSlot(std::uint16_t index, std::uint8_t sub);
    std::array<std::int16_t, 1u << kOdSlotBits> m_od_slot = filledSlots();
    static constexpr std::array<std::int16_t, 1u << kOdSlotBits> filledSlots() {
        std::array<std::int16_t, 1u << kOdSlotBits> a{};
        for (auto& x : a) x = -1;
        return a;
    }
    std::vector<OdEntry> m_defaults;
    fw::canopen::NmtState m_nmt = fw::canopen::NmtState::Unknown;
    std::int64_t m_next_hb_ns = 0;
    std::int64_t m_master_hb_ns = 0;
    bool m_master_seen = false, m_master_lost = false;
    // The earliest time runTimers() acts (a heartbeat to send, the master's heartbeat timing out), as
    // runTimers() left it, for the configuration m_timer_gen (a m_comm_gen); timersChanged() when an
    // input changes elsewhere.
    std::int64_t m_timer_due_ns = std::numeric_limits<std::int64_t>::min();
    std::uint32_t m_timer_gen = ~0u;
    std::array<hal::CanFrame, 4> m_rpdo_latch{};
    std::uint8_t m_rpdo_pending = 0;  // bit p: RPDO p latched since the last SYNC
    bool m_silent = false, m_bad_dlc = false, m_dup_tpdo = false;
    std::uint16_t m_abort_index = 0;
    std::uint8_t m_abort_sub = 0;
    std::uint32_t m_abort_code = 0;
    std::uint32_t m_sdo_requests = 0, m_syncs = 0;
    int m_tpdo_count = 4;
    std::uint32_t m_op_syncs = 0;  // SYNCs since Operational (transmission type N: every N-th, the first included)
};

class SimDriveNode final : public SimCanopenNode {
public:
    SimDriveNode(std::uint8_t id, JackPlant& plant);
    hal::DriveState state() const { return m_state; }
    std::uint32_t emcySent() const { return m_emcy_sent; }
    // The Safe Torque Off input (wired from the I/O node's output): off = true removes the torque at
    // once (the plant's next step) with the brake applied: a drive producing torque drops into Fault
    // (hal::drive_fault::kSafeTorqueOff, EMCY); while it is off the drive neither enables nor resets.
    void setSafeTorqueOff(hal::CanBus& bus, bool off);
    bool safeTorqueOff() const { return m_sto_off; }

protected:
    void onSync(hal::CanBus& bus, std::int64_t now_ns) override;
    std::uint32_t checkWrite(std::uint16_t index, std::uint8_t sub, std::uint32_t value) override;
    void onMasterLost(hal::CanBus& bus, std::int64_t now_ns) override;
    void onResetApplication() override;

private:
    void controlword(hal::CanBus& bus, std::uint16_t cw);
    JackPlant& m_plant;
    std::size_t m_cw, m_sw, m_modes, m_modes_display, m_position, m_target_velocity;  // position()
    hal::DriveState m_state = hal::DriveState::SwitchOnDisabled;
    std::uint16_t m_prev_cw = 0;
    std::uint32_t m_emcy_sent = 0;
    bool m_sto_off = false;
};

class SimEncoderNode final : public SimCanopenNode {
public:
    SimEncoderNode(std::uint8_t id, const JackPlant& plant);
protected:
    void onSync(hal::CanBus& bus, std::int64_t now_ns) override;
private:
    const JackPlant& m_plant;
    std::size_t m_position;  // position() of the encoder value
};

class SimIoNode final : public SimCanopenNode {
public:
    SimIoNode(std::uint8_t id, const std::array<const JackPlant*, hal::kJackCount>& plants);
    void setUJointMask(std::uint16_t m) { m_ujoint = m & hal::kUJointAllMask; }
    void setEstop(bool e) { m_estop = e; }
    // The Safe Torque Off output, digital output 0x6200:01 bit 0 (1 = torque permitted): written by
    // the HPC's event-driven RPDO 0x220 (applied on receipt, not at a SYNC: the ACU produces the
    // SYNC), in Operational only; released while the last frame released it and is no older than the
    // watchdog (20 ms). Off at power-up, when the node leaves Operational, and when the frames stop.
    static constexpr std::int64_t kStoWatchdogNs = 20'000'000;
    void stoFrame(const hal::CanFrame& f, std::int64_t now_ns);
    bool stoReleased(std::int64_t now_ns) const;
protected:
    void onSync(hal::CanBus& bus, std::int64_t now_ns) override;
private:
    std::array<const JackPlant*, hal::kJackCount> m_plants;
    std::size_t m_outputs = 0;   // position() of 0x6200:01
    std::int64_t m_sto_t = -1;   // when the output was last written
    std::array<std::size_t, 4> m_inputs{};  // position() of the digital inputs 0x6000:01-04
    std::uint16_t m_ujoint = 0;
    bool m_estop = false;
};

// The sensor node (CiA 401 analogue inputs 0x6401:01-1C, channel plan in firmware/canopen/pdo.hpp): the
// values of the temperature sensors and the weather station it is given, sampled at each SYNC that sends
// them (every 20th, kSensorTransmissionType); a NaN or
// invalid reading goes on the wire as 0x8000. Without sources: 15 C everywhere, 1013.25 hPa, 50 %,
// calm (so that a separate-process `hexsim nodes` has a plausible station).
class SimSensorNode final : public SimCanopenNode {
public:
    explicit SimSensorNode(std::uint8_t id);
    void setSources(hal::TemperatureSensors* temps, hal::WeatherStation* weather) { m_temps = temps; m_weather = weather; }
protected:
    void onSync(hal::CanBus& bus, std::int64_t now_ns) override;
private:
    hal::TemperatureSensors* m_temps = nullptr;
    hal::WeatherStation* m_weather = nullptr;
};

// The nodes sharing one endpoint of a bus and, per 11-bit COB-ID, which of them consume it
// (SimCanopenNode::consumedCobs()): a frame goes only to those, in the order they were added, so each
// node sees the frames it acts on in the same order as if every node were shown every frame. The table
// is rebuilt when a node's communication objects change (SDO writes, set(), resets): each node of the
// router bumps the router's change counter with its own generation, one compare per frame. A node
// belongs to one router.
class CobRouter {
public:
    static constexpr std::size_t kMaxNodes = 8;
    CobRouter() = default;
    CobRouter(const CobRouter&) = delete;  // the nodes point at m_changes
    CobRouter& operator=(const CobRouter&) = delete;
    void add(SimCanopenNode& n);
    void deliver(hal::CanBus& bus, const hal::CanFrame& f, std::int64_t now_ns);

private:
    void rebuild();

    std::array<SimCanopenNode*, kMaxNodes> m_nodes{};
    std::size_t m_count = 0;
    std::uint32_t m_changes = 0;        // bumped by the nodes (SimCanopenNode::commChanged())
    std::uint32_t m_built_changes = 0;  // m_changes when the table was built
    bool m_built = false;
    std::array<std::uint8_t, 0x800> m_mask{};  // bit k: node k consumes this COB-ID
};

// All the mount's nodes on their two buses: six drives on can0; six aux encoders, the I/O node and the
// sensor node on can1.
class SimMountNodes {
public:
    SimMountNodes(std::array<JackPlant*, 6> plants, hal::CanBus& can0, hal::CanBus& can1,
                  const fw::canopen::NodeIds& ids = fw::canopen::NodeIds());
    void powerOn(std::int64_t now_ns);
    // Drain both buses, run every node's timers. With step_plants, each SYNC on can0 also steps the
    // plants by one dt after the PDOs are sampled (the separate-process mode: the SYNC is the clock).
    void process(std::int64_t now_ns, bool step_plants = false);

    SimDriveNode& drive(int i) { return m_drives[static_cast<std::size_t>(i)]; }
    SimEncoderNode& encoder(int i) { return m_encoders[static_cast<std::size_t>(i)]; }
    SimIoNode& io() { return m_io; }
    SimSensorNode& sensors() { return m_sensors; }
    // The drives' STO inputs wired to the I/O node's output (an HPC on the bus drives it); unwired,
    // the drives ignore it (a simulation without an HPC).
    void wireSto(bool on) { m_sto_wired = on; }
    void setAllSilent(bool s);
    std::uint64_t syncsSeen() const { return m_syncs; }

private:
    std::array<JackPlant*, 6> m_plants;
    hal::CanBus& m_can0;
    hal::CanBus& m_can1;
    std::array<SimDriveNode, 6> m_drives;
    std::array<SimEncoderNode, 6> m_encoders;
    SimIoNode m_io;
    SimSensorNode m_sensors;
    CobRouter m_route0, m_route1;  // can0's and can1's nodes
    std::uint64_t m_syncs = 0;
    bool m_sto_wired = false;
};

class SimCanopenLink;

// The board a lock-step run hands the application lifecycle (fw::Acu): the simulated clock, advanced
// by the caller one tick per cycle, and the CANopen link (nullptr: devices wired directly, no bus).
class LockstepBoard final : public fw::AcuBoard {
public:
    LockstepBoard(SimClock& clock, SimCanopenLink* link) : m_clock(clock), m_link(link) {}
    hal::Clock& clock() override;
    fw::canopen::MountNetwork* network() override;
    fw::AcuTiming timing() const override { return fw::lockstepTiming(m_link != nullptr); }
    void powerOn(std::int64_t now_ns) override;
    void afterTransmit(std::int64_t now_ns) override;

private:
    SimClock& m_clock;
    SimCanopenLink* m_link;
};

// Runs a lifecycle in lock-step (receive, advance, transmit, clock + 5 ms) until its first controller
// tick is due, which the board's next step runs. False when the boot or the init failed or max_cycles
// passed; cycles: how many it took.
bool bootLockstep(fw::Acu& acu, SimClock& clock, int max_cycles, int& cycles);

// The whole simulated CANopen path in one process, for a lock-step board: two SimCanNetworks, the
// firmware's MountNetwork (masters + drivers) on one endpoint of each, the SimMountNodes on another.
// The lifecycle (fw::Acu on a LockstepBoard) runs it: per cycle network poll -> controller tick ->
// network cycle -> nodes answer, then the plants step and the clock advances.
class SimCanopenLink {
public:
    // hpc_geometry: the HPC's geometry, which puts an HPC (sim::SimHpcNode) on both buses, its own
    // endpoint on each, and wires the drives' STO; nullptr: no HPC.
    SimCanopenLink(std::array<JackPlant*, 6> plants, const hal::Clock& clock,
                   const fw::canopen::NetworkParams& params = fw::canopen::NetworkParams(),
                   const kin::Geometry* hpc_geometry = nullptr);
    SimCanopenLink(const SimCanopenLink&) = delete;
    SimCanopenLink& operator=(const SimCanopenLink&) = delete;

    // Power the nodes on and boot both buses with the lifecycle and no controller, advancing clock by
    // 5 ms per cycle (plants not stepped), until every driver holds its first PDOs. False when a node
    // failed or max_steps passed; the events say which node, object and abort code.
    bool boot(SimClock& clock, int max_steps = 400);
    // One bus cycle without a lifecycle (tests of the bus alone): receive, then transmit and answer.
    void beforeTick(std::int64_t now_ns) { m_net.poll(now_ns); }
    void afterTick(std::int64_t now_ns) {
        m_net.cycle(now_ns);
        m_nodes.process(now_ns);
        processHpc(now_ns);
    }
    // The HPC's cycle (after the nodes answered the SYNC), when there is one.
    void processHpc(std::int64_t now_ns) {
        if (m_hpc) m_hpc->process(now_ns);
    }
    SimHpcNode* hpc() { return m_hpc.get(); }
    // Drives, main and aux encoders and limit switches into dev.
    void fillDevices(fw::Devices& dev) { m_net.fillDevices(dev); }

    fw::canopen::MountNetwork& network() { return m_net; }
    SimMountNodes& nodes() { return m_nodes; }
    sim::SimCanNetwork& bus0() { return m_bus0; }
    sim::SimCanNetwork& bus1() { return m_bus1; }
    // Endpoints on bus 0 (can0) or 1 (can1), for fault injection (bus-off, error frames, detaching):
    // the controller's (the master's CAN controller) and the one the simulated nodes share.
    sim::SimCanBus& masterEndpoint(int bus) { return bus == 0 ? *m_master0 : *m_master1; }
    sim::SimCanBus& nodeEndpoint(int bus) { return bus == 0 ? *m_slave0 : *m_slave1; }
    // Random frame loss on both buses (sim::SimCanNetwork::setLossRate; each bus its own sequence).
    void setFrameLoss(double rate, std::uint64_t seed) {
        m_bus0.setLossRate(rate, seed);
        m_bus1.setLossRate(rate, seed ^ 0xC0FFEEull);
    }
    std::uint64_t deliveriesLost() const { return m_bus0.deliveriesLost() + m_bus1.deliveriesLost(); }
    int bootSteps() const { return m_boot_steps; }

private:
    sim::SimCanNetwork m_bus0, m_bus1;
    sim::SimCanBus* m_master0;
    sim::SimCanBus* m_master1;
    sim::SimCanBus* m_slave0;
    sim::SimCanBus* m_slave1;
    fw::canopen::MountNetwork m_net;
    SimMountNodes m_nodes;
    std::unique_ptr<SimHpcNode> m_hpc;
    int m_boot_steps = 0;
};

}  // namespace sim
