// The CANopen master against the simulated nodes on the in-process bus: boot and configuration, SDO
// aborts and timeouts, heartbeat loss, EMCY, bus-off, bad frames; and the whole controller over CANopen.
#include "CppUTest/TestHarness.h"
#include "firmware/canopen/mount_network.hpp"
#include "hal/can_log.hpp"
#include "host-sim/sim/can_nodes.hpp"
#include "host-sim/sim/run.hpp"
#include "kinematics/ik.hpp"
#include "tests/support/alloc_counter.hpp"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

using namespace fw::canopen;

namespace {
struct Plants {
    std::array<sim::JackPlant, 6> p;
    std::array<sim::JackPlant*, 6> ptr() { return {{&p[0], &p[1], &p[2], &p[3], &p[4], &p[5]}}; }
};
struct Net {
    sim::SimClock clock;
    Plants plants;
    sim::SimCanopenLink link;
    Net() : link(plants.ptr(), clock) {}
    void tick() {
        const std::int64_t t = clock.monotonicNs();
        link.beforeTick(t);
        link.afterTick(t);
        for (auto& p : plants.p) p.step();
        clock.advance(5'000'000);
    }
    bool findEvent(Master& m, EventKind k, Event& out) {
        Event e;
        bool found = false;
        while (m.popEvent(e))
            if (e.kind == k && !found) { out = e; found = true; }
        return found;
    }
};
}  // namespace

TEST_GROUP(CanopenMaster) {};

TEST(CanopenMaster, BootsEveryNodeAndConfiguresPdosByDictionary) {
    Net n;
    CHECK(n.link.boot(n.clock));
    CHECK(n.link.network().bootDone());
    CHECK(n.link.bootSteps() < 80);  // ~32 SDOs per drive at one per cycle, all nodes in parallel
    // The nodes hold what the master wrote.
    sim::SimDriveNode& d = n.link.nodes().drive(2);
    UNSIGNED_LONGS_EQUAL(9, d.get(0x6060, 0));
    UNSIGNED_LONGS_EQUAL(0x203, d.get(0x1400, 1));
    UNSIGNED_LONGS_EQUAL(0x60FF0020u, d.get(0x1600, 2));
    UNSIGNED_LONGS_EQUAL(3, d.get(0x1A00, 0));
    UNSIGNED_LONGS_EQUAL(50, d.get(0x1017, 0));
    UNSIGNED_LONGS_EQUAL((0x7Fu << 16) | 125u, d.get(0x1016, 1));
    CHECK(d.nmtState() == NmtState::Operational);
    CHECK(n.link.nodes().io().nmtState() == NmtState::Operational);
    // The devices are live: encoders valid, limits valid and untripped at neutral.
    for (int i = 0; i < 6; ++i) {
        CHECK(n.link.network().drive(i).read().valid);
        LONGS_EQUAL(n.plants.p[static_cast<std::size_t>(i)].mainCounts(), n.link.network().drive(i).read().counts);
        LONGS_EQUAL(n.plants.p[static_cast<std::size_t>(i)].auxCounts(), n.link.network().aux(i).read().counts);
        CHECK(n.link.network().drive(i).state() == hal::DriveState::SwitchOnDisabled);
    }
    hal::LimitSnapshot s;
    CHECK(n.link.network().io().read(s) == hal::Status::Ok);
    CHECK_FALSE(s.anyTripped());
    UNSIGNED_LONGS_EQUAL(0, n.link.network().master0().stats().bad_frames);
    UNSIGNED_LONGS_EQUAL(0, n.link.network().master1().stats().unknown_cob);
}

TEST(CanopenMaster, RefusedWriteIsReportedByNodeObjectAndAbortCode) {
    Net n;
    n.link.nodes().drive(3).abortOn(0x6060, 0, sdo_abort::kValueRange);
    CHECK_FALSE(n.link.boot(n.clock));
    CHECK(n.link.network().bootFailed());
    Master& m = n.link.network().master0();
    const NodeStatus& st = m.node(3);
    CHECK(st.phase == BootPhase::Failed);
    CHECK(st.failure == BootFailure::SdoAbort);
    UNSIGNED_LONGS_EQUAL(0x6060, st.fail_index);
    UNSIGNED_LONGS_EQUAL(sdo_abort::kValueRange, st.fail_code);
    Event e;
    CHECK(n.findEvent(m, EventKind::BootFailed, e));
    char buf[200];
    formatEvent(e, "can0", buf, sizeof buf);
    STRCMP_EQUAL("can0 node 4 boot failed: SDO abort at 0x6060:00 abort 0x06090030 (invalid value for parameter)", buf);
    // Safe state: that drive never left Switch on disabled and was never started.
    CHECK(n.link.nodes().drive(3).nmtState() == NmtState::PreOperational);
    CHECK(n.link.network().drive(3).enable() == hal::Status::Ok);  // accepted, but no RPDO goes to it
    for (int k = 0; k < 20; ++k) n.tick();
    CHECK(n.link.nodes().drive(3).state() == hal::DriveState::SwitchOnDisabled);
}

TEST(CanopenMaster, SilentNodeFailsWithNoBootUpAndSdoTimeoutIsReported) {
    Net n;
    n.link.nodes().encoder(4).setSilent(true);
    CHECK_FALSE(n.link.boot(n.clock, 500));
    const NodeStatus& st = n.link.network().master1().node(4);
    CHECK(st.failure == BootFailure::NoBootUp);

    // An SDO to a node that stops answering mid-transfer times out with its abort code.
    Net m;
    CHECK(m.link.boot(m.clock));
    Master& ms = m.link.network().master1();
    m.link.nodes().io().setSilent(true);
    CHECK(ms.sdoUpload(kIoNode, 0x1018, 1, m.clock.monotonicNs()));
    CHECK_FALSE(ms.sdoUpload(kIoNode, 0x1018, 2, m.clock.monotonicNs()));  // one in flight per node
    for (int k = 0; k < 11; ++k) m.tick();
    CHECK(ms.sdoResult(kIoNode).status == SdoStatus::TimedOut);
    UNSIGNED_LONGS_EQUAL(sdo_abort::kTimeout, ms.sdoResult(kIoNode).abort_code);
}

TEST(CanopenMaster, IdentityMismatchFailsTheBoot) {
    Net n;
    n.link.nodes().drive(0).setIdentityProduct(0x406);
    CHECK_FALSE(n.link.boot(n.clock));
    CHECK(n.link.network().master0().node(0).failure == BootFailure::IdentityMismatch);
    UNSIGNED_LONGS_EQUAL(0x406, n.link.network().master0().node(0).fail_code);
}

TEST(CanopenMaster, SdoUploadAndAbortFromTheServer) {
    Net n;
    CHECK(n.link.boot(n.clock));
    Master& m = n.link.network().master0();
    CHECK(m.sdoUpload(2, 0x1018, 2, n.clock.monotonicNs()));
    n.tick();
    n.tick();
    CHECK(m.sdoResult(2).status == SdoStatus::Done);
    UNSIGNED_LONGS_EQUAL(kProductDrive, m.sdoResult(2).value);
    CHECK(m.sdoDownload(2, 0x6041, 0, 2, 0, n.clock.monotonicNs()));  // read-only
    n.tick();
    n.tick();
    CHECK(m.sdoResult(2).status == SdoStatus::Aborted);
    UNSIGNED_LONGS_EQUAL(sdo_abort::kReadOnly, m.sdoResult(2).abort_code);
    CHECK(m.sdoUpload(2, 0x2000, 0, n.clock.monotonicNs()));
    n.tick();
    n.tick();
    UNSIGNED_LONGS_EQUAL(sdo_abort::kNoObject, m.sdoResult(2).abort_code);
}

TEST(CanopenMaster, HeartbeatLossIsDetectedWithinThreePeriodsAndFaultsTheDrive) {
    Net n;
    CHECK(n.link.boot(n.clock));
    for (int k = 0; k < 40; ++k) n.tick();
    CHECK_FALSE(n.link.network().anyLost());
    n.link.nodes().drive(1).setSilent(true);
    const std::int64_t t0 = n.clock.monotonicNs();
    int k = 0;
    while (!n.link.network().master0().node(1).lost && k < 100) { n.tick(); ++k; }
    const double dt_ms = (n.clock.monotonicNs() - t0) / 1e6;
    CHECK(n.link.network().master0().node(1).lost);
    CHECK(dt_ms <= 150.0);  // 3 x 50 ms
    CHECK(dt_ms >= 100.0);  // and not before 2 periods
    CHECK(n.link.network().drive(1).state() == hal::DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(hal::drive_fault::kCommunication, n.link.network().drive(1).faultCode());
    Event e;
    CHECK(n.findEvent(n.link.network().master0(), EventKind::HeartbeatLost, e));
    UNSIGNED_LONGS_EQUAL(2, e.node);
    CHECK_FALSE(n.link.network().master0().node(0).lost);
}

TEST(CanopenMaster, DriveDetectsMasterLossAndQuickStops) {
    Net n;
    CHECK(n.link.boot(n.clock));
    (void)n.link.network().drive(0).enable();
    for (int k = 0; k < 10; ++k) n.tick();
    CHECK(n.link.nodes().drive(0).state() == hal::DriveState::OperationEnabled);
    // The master goes quiet (nodes keep running on their own timers).
    for (int k = 0; k < 40; ++k) {
        n.link.nodes().process(n.clock.monotonicNs());
        n.clock.advance(5'000'000);
    }
    CHECK(n.link.nodes().drive(0).state() != hal::DriveState::OperationEnabled);
    CHECK(n.link.nodes().drive(0).state() != hal::DriveState::Fault);  // 0x6007 = 3: quick stop, not fault
    // Its EMCY 0x8130 (heartbeat error) is the node's current code until the master's heartbeat is
    // back: then the node sends the error-reset EMCY and the code clears (the supervisor's Emcy cause).
    n.tick();  // the master's first poll: the EMCY; its first cycle: its heartbeat
    hal::NodeHealthSnapshot h;
    n.link.network().readHealth(h);
    UNSIGNED_LONGS_EQUAL(0x8130, h.emcy_code[0]);
    n.tick();
    n.link.network().readHealth(h);
    UNSIGNED_LONGS_EQUAL(0, h.emcy_code[0]);
}

TEST(CanopenMaster, EmcyFromAPlantFaultReachesTheDriver) {
    Net n;
    CHECK(n.link.boot(n.clock));
    n.plants.p[4].injectFault(hal::drive_fault::kOverTemperature);
    for (int k = 0; k < 3; ++k) n.tick();
    CHECK(n.link.network().drive(4).state() == hal::DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(hal::drive_fault::kOverTemperature, n.link.network().drive(4).faultCode());
    UNSIGNED_LONGS_EQUAL(1, n.link.network().master0().stats().emcy);
    // Fault reset through the edge; the plant's fault is gone, the drive comes back.
    CHECK(n.link.network().drive(4).faultReset() == hal::Status::Ok);
    for (int k = 0; k < 5; ++k) n.tick();
    CHECK(n.link.network().drive(4).state() == hal::DriveState::SwitchOnDisabled);
    CHECK(n.link.network().drive(4).enable() == hal::Status::Ok);
    for (int k = 0; k < 10; ++k) n.tick();
    CHECK(n.link.network().drive(4).state() == hal::DriveState::OperationEnabled);
}

TEST(CanopenMaster, BusOffLosesEveryNodeOfThatBus) {
    Net n;
    CHECK(n.link.boot(n.clock));
    // Error passive first (a warning), then bus off.
    sim::SimCanBus* ep = nullptr;
    (void)ep;
    // The master endpoint is the first one attached to bus0: reach it through the master's bus.
    auto& bus = static_cast<sim::SimCanBus&>(n.link.network().master0().bus());
    bus.injectErrorFrame(hal::can_err::kCtrl, hal::can_err::kCtrlRxPassive);
    n.tick();
    CHECK_FALSE(n.link.network().anyLost());
    bus.injectErrorFrame(hal::can_err::kBusOff);
    n.tick();
    for (int i = 0; i < 6; ++i) CHECK(n.link.network().drive(i).state() == hal::DriveState::Fault);
    CHECK_FALSE(n.link.network().master1().anyLost());
    Event e;
    CHECK(n.findEvent(n.link.network().master0(), EventKind::BusOff, e));
}

TEST(CanopenMaster, NodeHealthGivesHeartbeatAndPdoAgesEmcyAndLossPerSlot) {
    Net n;
    CHECK(n.link.boot(n.clock));
    for (int k = 0; k < 12; ++k) n.tick();
    n.link.beforeTick(n.clock.monotonicNs());  // ages are taken at the last poll
    hal::NodeHealthSnapshot h;
    n.link.network().readHealth(h);
    for (std::size_t s = 0; s < 13; ++s) {
        CHECK(h.heartbeat_age_ms[s] >= 0 && h.heartbeat_age_ms[s] <= 50);  // 50 ms producers
        LONGS_EQUAL(0, h.pdo_age_ms[s]);  // the TPDO of the last SYNC arrived in this poll
        UNSIGNED_LONGS_EQUAL(0, h.emcy_code[s]);
    }
    for (std::size_t s = 13; s < hal::kNodeSlots; ++s) {
        LONGS_EQUAL(hal::kNodeAbsent, h.heartbeat_age_ms[s]);
        LONGS_EQUAL(hal::kNodeAbsent, h.pdo_age_ms[s]);
    }
    n.link.afterTick(n.clock.monotonicNs());
    n.clock.advance(5'000'000);
    // Aux encoder 3 (node 0x14, slot 9) falls silent: its PDO age grows 5 ms per tick, then it is lost.
    n.link.nodes().encoder(3).setSilent(true);
    int lost_at = -1;
    for (int k = 1; k <= 40 && lost_at < 0; ++k) {
        n.tick();
        n.link.network().readHealth(h);
        if (h.heartbeat_age_ms[9] == hal::kNodeLostAgeMs) lost_at = k;
        else LONGS_EQUAL(5 * (k - 1), h.pdo_age_ms[9]);  // the TPDO already sent arrives in the first tick
        LONGS_EQUAL(0, h.pdo_age_ms[8]);
    }
    CHECK(lost_at * 5 > 100 && lost_at * 5 <= 150);  // 2.5 x 50 ms consumer timeout, sampled per tick
    LONGS_EQUAL(hal::kNodeLostAgeMs, h.pdo_age_ms[9]);
    // EMCY of drive 4 (slot 4), then the error-reset EMCY after the fault reset clears it.
    n.plants.p[4].injectFault(hal::drive_fault::kOverTemperature);
    for (int k = 0; k < 3; ++k) n.tick();
    n.link.network().readHealth(h);
    UNSIGNED_LONGS_EQUAL(hal::drive_fault::kOverTemperature, h.emcy_code[4]);
    UNSIGNED_LONGS_EQUAL(0, h.emcy_code[3]);
    CHECK(n.link.network().drive(4).faultReset() == hal::Status::Ok);
    for (int k = 0; k < 5; ++k) n.tick();
    n.link.network().readHealth(h);
    UNSIGNED_LONGS_EQUAL(0, h.emcy_code[4]);
}

// readHealth() writes every slot of the snapshot it is given (no temporary): a reused snapshot holding
// other values reads the same as a fresh one, booting nodes read 0, absent slots kNodeAbsent.
TEST(CanopenMaster, NodeHealthOverwritesEverySlotOfAReusedSnapshot) {
    Net n;
    auto dirty = [] {
        hal::NodeHealthSnapshot d;
        d.heartbeat_age_ms.fill(12345);
        d.pdo_age_ms.fill(-7);
        d.emcy_code.fill(0xABCD);
        return d;
    };
    hal::NodeHealthSnapshot h = dirty(), fresh;
    n.link.network().readHealth(h);  // before the boot: every node "booting"
    n.link.network().readHealth(fresh);
    for (std::size_t s = 0; s < hal::kNodeSlots; ++s) {
        const bool used = s <= hal::kSlotIo;
        LONGS_EQUAL(used ? 0 : hal::kNodeAbsent, h.heartbeat_age_ms[s]);
        LONGS_EQUAL(used ? 0 : hal::kNodeAbsent, h.pdo_age_ms[s]);
        UNSIGNED_LONGS_EQUAL(0, h.emcy_code[s]);
    }
    CHECK(n.link.boot(n.clock));
    n.link.nodes().drive(2).setSilent(true);
    for (int k = 0; k < 40; ++k) n.tick();
    h = dirty();
    fresh = hal::NodeHealthSnapshot();
    n.link.network().readHealth(h);
    n.link.network().readHealth(fresh);
    LONGS_EQUAL(hal::kNodeLostAgeMs, h.heartbeat_age_ms[2]);  // drive 2 lost
    for (std::size_t s = 0; s < hal::kNodeSlots; ++s) {
        LONGS_EQUAL(fresh.heartbeat_age_ms[s], h.heartbeat_age_ms[s]);
        LONGS_EQUAL(fresh.pdo_age_ms[s], h.pdo_age_ms[s]);
        UNSIGNED_LONGS_EQUAL(fresh.emcy_code[s], h.emcy_code[s]);
    }
    LONGS_EQUAL(hal::kNodeAbsent, h.heartbeat_age_ms[hal::kSlotSensors]);
}

TEST(CanopenMaster, AliveNodeDeclaredLostIsStoppedByNmtAndQuickStops) {
    Net n;
    CHECK(n.link.boot(n.clock));
    (void)n.link.network().drive(0).enable();
    for (int k = 0; k < 10; ++k) n.tick();
    (void)n.link.network().drive(0).setVelocity(0.01);
    for (int k = 0; k < 80; ++k) n.tick();  // the plant accelerates at 0.05 m/s^2
    CHECK(n.link.nodes().drive(0).state() == hal::DriveState::OperationEnabled);
    CHECK(n.plants.p[0].velocityMps() > 0.005);
    // The drives' heartbeats no longer reach the master (everything else does): the master declares
    // them lost, stops sending their RPDOs, and must stop them by NMT (the drive still hears the master).
    const hal::CanFilter pass[3] = {{0x180, 0x780}, {0x080, 0x780}, {0x580, 0x780}};
    CHECK(n.link.masterEndpoint(0).setFilters(pass, 3));
    int k = 0;
    while (!n.link.network().master0().node(0).lost && k < 100) { n.tick(); ++k; }
    CHECK(n.link.network().master0().node(0).lost);
    for (int j = 0; j < 3; ++j) n.tick();
    CHECK(n.link.nodes().drive(0).nmtState() == NmtState::Stopped);
    CHECK(n.link.nodes().drive(0).state() != hal::DriveState::OperationEnabled);  // 0x6007 = 3: quick stop
    for (int j = 0; j < 200; ++j) n.tick();
    DOUBLES_EQUAL(0.0, n.plants.p[0].velocityMps(), 1e-9);
}

// dispatch() takes TPDO1-4 frames to their node before its other checks, and counts them as the full
// routing would: an RTR or another TPDO than its driver's is a bad frame; a TPDO of no node, of node 0
// or with a 29-bit id an unknown COB-ID; an error frame is counted as one; the good TPDO next to them
// still reaches its driver.
TEST(CanopenMaster, TpdoShortcutCountsAsTheFullDispatch) {
    Net n;
    CHECK(n.link.boot(n.clock));
    n.tick();
    Master& m = n.link.network().master1();
    const MasterStats before = m.stats();
    const std::uint32_t pdos_before = m.node(0).pdos;
    sim::SimCanBus* junk = n.link.bus1().attach();
    const std::uint32_t enc0 = kEncoderNodeBase + 0;
    hal::CanFrame f = encodeEncoderTpdo(static_cast<std::uint8_t>(enc0), 1000);
    hal::CanFrame rtr = f, tpdo2 = f, nobody = f, node0 = f, ext = f;
    rtr.id |= hal::CanFrame::kRtrFlag;
    tpdo2.id = kCobTpdo2 + enc0;
    nobody.id = kCobTpdo1 + 0x55;
    node0.id = kCobTpdo1;
    ext.id |= hal::CanFrame::kExtFlag;
    for (const hal::CanFrame& x : {rtr, tpdo2, nobody, node0, ext}) CHECK(junk->send(x) == hal::CanTx::Sent);
    n.link.masterEndpoint(1).injectErrorFrame(hal::can_err::kCtrl, 0);
    n.tick();
    const MasterStats& s = m.stats();
    UNSIGNED_LONGS_EQUAL(before.bad_frames + 2, s.bad_frames);
    UNSIGNED_LONGS_EQUAL(before.unknown_cob + 3, s.unknown_cob);
    UNSIGNED_LONGS_EQUAL(before.error_frames + 1, s.error_frames);
    UNSIGNED_LONGS_EQUAL(before.unexpected, s.unexpected);
    UNSIGNED_LONGS_EQUAL(pdos_before + 1, m.node(0).pdos);  // its own TPDO of this tick
}

TEST(CanopenMaster, BadFramesAreCountedAndNeverCrash) {
    Net n;
    CHECK(n.link.boot(n.clock));
    n.link.nodes().encoder(0).setTpdoDlcError(true);
    n.link.nodes().encoder(1).setDuplicateTpdo(true);
    for (int k = 0; k < 10; ++k) n.tick();
    Master& m = n.link.network().master1();
    CHECK(m.stats().bad_frames >= 9);
    CHECK_FALSE(n.link.network().aux(0).read().valid);
    CHECK(n.link.network().aux(1).read().valid);
    CHECK(n.link.network().aux(1).duplicates() >= 9);
    // Junk straight onto the bus: unknown ids, wrong DLCs, another SYNC producer, stray SDO replies.
    sim::SimCanBus* junk = n.link.bus1().attach();
    hal::CanFrame f;
    std::uint32_t seed = 12345;
    for (int k = 0; k < 2000; ++k) {
        seed = seed * 1103515245u + 12345u;
        f.id = (seed >> 8) & 0x7FF;
        f.dlc = static_cast<std::uint8_t>((seed >> 20) % 9);
        for (auto& b : f.data) b = static_cast<std::uint8_t>(seed >> 3);
        (void)junk->send(f);
        if (k % 50 == 0) n.tick();
    }
    n.tick();
    const MasterStats& s = m.stats();
    CHECK(s.unknown_cob + s.bad_frames + s.unexpected + s.sdo_unexpected > 1000);
}

TEST_GROUP(CanopenClosedLoop) {};

namespace {
// The controller on the CANopen path: plant <- SimMountNodes <- SimCanNetwork -> MountNetwork -> Controller.
struct CanBoard {
    kin::Geometry g;
    sim::SimClock clock;
    sim::SimCpuTimer cpu;
    Plants plants;
    std::unique_ptr<sim::SimCanopenLink> link;
    std::unique_ptr<fw::Controller> ctrl;
    std::uint32_t tick = 0;
    explicit CanBoard(bool stowed) {
        kin::buildGeometry(kin::kDefaultGeometry, g);
        kin::Pose start;
        if (stowed) start.t = kin::Vec3(0, 0, g.stow_dz);
        kin::LegSet legs;
        kin::inverseKinematics(g, start, legs);
        sim::JackPlantParams pp;
        pp.min_length_m = 2.79;
        for (int i = 0; i < 6; ++i) plants.p[static_cast<std::size_t>(i)] = sim::JackPlant(pp, legs.length[i]);
        link = std::make_unique<sim::SimCanopenLink>(plants.ptr(), clock);
        fw::Devices dev;
        link->fillDevices(dev);
        dev.cpu = &cpu;
        ctrl = std::make_unique<fw::Controller>(g, dev);
    }
    bool init() { return link->boot(clock) && ctrl->init(); }
    void step() {
        const std::int64_t t = clock.monotonicNs();
        link->beforeTick(t);
        ctrl->runTick(tick++);
        link->afterTick(t);
        for (auto& p : plants.p) p.step();
        clock.advance(fw::kTickNs);
    }
};
fw::Command preset(double az, double el, double hp) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az * kin::kDeg;
    c.el = el * kin::kDeg;
    c.hexpol = hp * kin::kDeg;
    return c;
}
}  // namespace

TEST(CanopenClosedLoop, PresetAndStowOverCanopenMatchTheDirectPath) {
    CanBoard b(false);
    CHECK(b.init());
    CHECK(b.ctrl->submit(preset(200, 50, 10)));
    b.step();
    testsupport::AllocationScope scope;
    double vmax = 0;
    for (int n = 0; (b.ctrl->modes().moving() || b.ctrl->commandPending()) && n < 300 * 200; ++n) {
        b.step();
        for (auto& p : b.plants.p) vmax = std::fmax(vmax, std::fabs(p.velocityMps()));
    }
    for (int n = 0; n < 400; ++n) b.step();
    UNSIGNED_LONGS_EQUAL(0, scope.count());  // masters, drivers, nodes, controller: no heap in the loop
    const fw::ServoState& s = b.ctrl->servo().state();
    for (double f : s.following) CHECK(std::fabs(f) <= 2e-6);
    CHECK(vmax <= 0.020);
    CHECK(vmax > 0.005);
    UNSIGNED_LONGS_EQUAL(0, s.faults | b.ctrl->safetyFaults());

    // Same target on the direct (sim_hal) path: the jacks end within a micron of each other.
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard direct(cfg);
    CHECK(direct.init());
    CHECK(direct.controller().submit(preset(200, 50, 10)));
    direct.step();
    for (int n = 0; (direct.controller().modes().moving() || direct.controller().commandPending()) && n < 300 * 200; ++n) direct.step();
    for (int n = 0; n < 400; ++n) direct.step();
    for (int i = 0; i < 6; ++i)
        DOUBLES_EQUAL(direct.plants()[static_cast<std::size_t>(i)].lengthM(), b.plants.p[static_cast<std::size_t>(i)].lengthM(), 2e-6);

    fw::Command stow;
    stow.kind = fw::Command::Kind::Stow;
    CHECK(b.ctrl->submit(stow));
    b.step();
    for (int n = 0; (b.ctrl->modes().moving() || b.ctrl->commandPending()) && n < 400 * 200; ++n) b.step();
    for (int n = 0; n < 200; ++n) b.step();
    for (auto& p : b.plants.p) DOUBLES_EQUAL(2.8, p.lengthM(), 1e-3);
}

TEST(CanopenClosedLoop, SupervisorNamesTheSilentNodeByPdoAgeThenHeartbeat) {
    CanBoard b(false);
    CHECK(b.init());
    for (int n = 0; n < 20; ++n) b.step();
    CHECK_EQUAL(0u, b.ctrl->safetyOutput().latched);
    b.link->nodes().io().setSilent(true);  // the I/O node: slot 12
    auto logged = [&b](safety::Cause c, int& index) {
        const safety::FaultLog& log = b.ctrl->safety().supervisor().log();
        for (int i = 0; i < log.size(); ++i)
            if (log.at(i).cause == c) { index = log.at(i).index; return true; }
        return false;
    };
    int n = 0, idx = -1;
    while (!logged(safety::Cause::PdoTimeout, idx) && n < 100) { b.step(); ++n; }
    LONGS_EQUAL(12, idx);
    LONGS_EQUAL(6, n);  // the TPDO already sent arrives in the first tick; age 25 ms > 20 ms five ticks later
    while (!logged(safety::Cause::Heartbeat, idx) && n < 100) { b.step(); ++n; }
    LONGS_EQUAL(12, idx);
    CHECK(n * 5 <= 150);  // the master's consumer declared it lost (2.5 x 50 ms)
    CHECK(b.ctrl->safetyOutput().quick_stop);
}

TEST(CanopenClosedLoop, NodeDeathStopsTheMountWithinThreeHeartbeats) {
    CanBoard b(false);
    CHECK(b.init());
    CHECK(b.ctrl->submit(preset(0, 60, 0)));
    for (int n = 0; n < 600; ++n) b.step();  // moving at speed
    double v0 = 0;
    for (auto& p : b.plants.p) v0 = std::fmax(v0, std::fabs(p.velocityMps()));
    CHECK(v0 > 0.005);
    b.link->nodes().setAllSilent(true);
    int n = 0;
    while (b.ctrl->safetyFaults() == 0 && n < 100) { b.step(); ++n; }
    CHECK(n * 5 <= 20);  // stale PDOs invalidate the encoders two SYNCs later: the servo holds
    CHECK(b.ctrl->safetyFaults() != 0);
    while (!b.link->network().anyLost() && n < 100) { b.step(); ++n; }
    CHECK(n * 5 <= 150);  // and the heartbeat loss is reported within three 50 ms periods
    CHECK(b.link->network().anyLost());
}

TEST_GROUP(CanopenSensors) {};

// The sensor node (0x21, CiA 401 analogue inputs) carries the simulation's temperatures and weather
// to fw::canopen::Cia401Sensors with the resolution of docs/can.md.
TEST(CanopenSensors, ValuesRoundTripWithTheDocumentedResolution) {
    Net n;
    sim::SimTemperatures temps(n.clock, 280.0);
    sim::SimWeather weather(n.clock);
    for (int i = 0; i < 6; ++i)
        for (int s = 0; s < 3; ++s) (void)temps.setJack(i, s, 263.15 + 3.1234 * i + 0.4567 * s);  // -10 C .. +7 C
    (void)temps.setCone(2, 301.239);
    temps.setAmbient(271.004);
    hal::WeatherReading w{};
    w.pressure_pa = 68012.0;
    w.temperature_k = 278.3333;
    w.relative_humidity = 0.30127;
    w.wind_speed_mps = 12.345;
    w.wind_direction = 4.0;  // rad
    weather.set(w);
    n.link.nodes().sensors().setSources(&temps, &weather);
    CHECK(n.link.boot(n.clock));
    for (int k = 0; k < 3; ++k) n.tick();
    n.link.beforeTick(n.clock.monotonicNs());
    Cia401Sensors& cs = n.link.network().sensors();
    hal::TemperatureSnapshot t;
    CHECK(cs.read(t) == hal::Status::Ok);
    for (int i = 0; i < 6; ++i)
        for (int s = 0; s < 3; ++s) {
            CHECK(t.jack[i][s].valid);
            DOUBLES_EQUAL(263.15 + 3.1234 * i + 0.4567 * s, t.jack[i][s].kelvin, 0.005 + 1e-9);  // 0.01 K steps
        }
    DOUBLES_EQUAL(301.239, t.cone[2].kelvin, 0.005 + 1e-9);
    DOUBLES_EQUAL(280.0, t.cone[0].kelvin, 1e-9);
    DOUBLES_EQUAL(271.004, t.ambient.kelvin, 0.005 + 1e-9);
    hal::WeatherReading r;
    CHECK(cs.read(r) == hal::Status::Ok);
    CHECK(r.valid);
    DOUBLES_EQUAL(68012.0, r.pressure_pa, 5.0 + 1e-9);        // 10 Pa steps
    DOUBLES_EQUAL(278.3333, r.temperature_k, 0.005 + 1e-9);
    DOUBLES_EQUAL(0.30127, r.relative_humidity, 0.00005 + 1e-12);  // 0.01 % steps
    DOUBLES_EQUAL(12.345, r.wind_speed_mps, 0.005 + 1e-9);    // 0.01 m/s steps
    DOUBLES_EQUAL(4.0, r.wind_direction, 0.05 * kin::kDeg + 1e-12);  // 0.1 deg steps
    // A change reaches the controller within one transmission period (20 SYNCs = 100 ms).
    weather.setWind(31.0, 1.0);
    for (int k = 0; k < 21; ++k) n.tick();
    n.link.beforeTick(n.clock.monotonicNs());
    CHECK(cs.read(r) == hal::Status::Ok);
    DOUBLES_EQUAL(31.0, r.wind_speed_mps, 0.005 + 1e-9);
    CHECK_EQUAL(0u, n.link.network().master1().stats().bad_frames);
    CHECK_EQUAL(0u, n.link.network().master1().stats().unknown_cob);
    CHECK_EQUAL(0u, n.link.network().master1().stats().unexpected);
}

TEST(CanopenSensors, OpenSensorReadsInvalidAndALostNodeMakesEverythingInvalid) {
    Net n;
    sim::SimTemperatures temps(n.clock, 280.0);
    sim::SimWeather weather(n.clock);
    n.link.nodes().sensors().setSources(&temps, &weather);
    CHECK(n.link.boot(n.clock));
    (void)temps.setJack(4, 1, std::nan(""));   // open sensor
    temps.setAmbient(1000.0);            // shorted: out of the plausible range
    for (int k = 0; k < 21; ++k) n.tick();  // the next transmission (every 20th SYNC)
    n.link.beforeTick(n.clock.monotonicNs());
    Cia401Sensors& cs = n.link.network().sensors();
    hal::TemperatureSnapshot t;
    CHECK(cs.read(t) == hal::Status::Ok);
    CHECK_FALSE(t.jack[4][1].valid);
    CHECK(t.jack[4][0].valid);
    CHECK_FALSE(t.ambient.valid);
    hal::WeatherReading r;
    CHECK(cs.read(r) == hal::Status::Ok);
    CHECK(r.valid);
    weather.setOffline(true);            // station fault: every weather channel 0x8000
    for (int k = 0; k < 21; ++k) n.tick();
    CHECK(cs.read(r) == hal::Status::Ok);
    CHECK_FALSE(r.valid);
    // The node dies: stale after 3 transmission periods, lost after its heartbeat times out.
    weather.setOffline(false);
    n.link.nodes().sensors().setSilent(true);
    int k = 0;
    while (cs.read(t) == hal::Status::Ok && k < 100) { n.tick(); ++k; }
    CHECK(k * 5 <= 150);  // heartbeat 2.5 x 50 ms
    CHECK(cs.lost());
    for (const auto& j : t.jack)
        for (const auto& s : j) CHECK_FALSE(s.valid);
    CHECK_FALSE(t.ambient.valid);
    CHECK(cs.read(r) == hal::Status::Timeout);
    CHECK_FALSE(r.valid);
}

TEST(CanopenSensors, ChannelScalingRejectsWhatDoesNotFit) {
    LONGS_EQUAL(kSensorNoReading, sensorToWire(kSensorChAmbient, std::nan("")));
    LONGS_EQUAL(kSensorNoReading, sensorToWire(kSensorChAmbient, 273.15 + 400.0));  // beyond +327.67 C
    LONGS_EQUAL(-1000, sensorToWire(kSensorChAmbient, 263.15));                     // -10.00 C
    LONGS_EQUAL(kSensorNoReading, sensorToWire(kSensorChHumidity, 1.2));
    LONGS_EQUAL(kSensorNoReading, sensorToWire(kSensorChWindSpeed, -1.0));
    LONGS_EQUAL(0, sensorToWire(kSensorChWindDir, 2.0 * 3.14159265358979323846));   // 360 deg is 0 deg
    LONGS_EQUAL(10132, sensorToWire(kSensorChPressure, 101320.0));
    LONGS_EQUAL(10133, sensorToWire(kSensorChPressure, 101325.0));  // half a step rounds away from 0
    LONGS_EQUAL(kSensorNoReading, sensorToWire(0, 1.0));
    double v = 0;
    CHECK_FALSE(sensorFromWire(kSensorChAmbient, kSensorNoReading, v));
    CHECK(sensorFromWire(kSensorChAmbient, -1000, v));
    DOUBLES_EQUAL(263.15, v, 1e-9);
    // Seven TPDOs: four on the TPDO COB-IDs, three on the node's (unused) RPDO COB-IDs; all distinct.
    UNSIGNED_LONGS_EQUAL(0x1A1, sensorTpdoCob(0x21, 0));
    UNSIGNED_LONGS_EQUAL(0x4A1, sensorTpdoCob(0x21, 3));
    UNSIGNED_LONGS_EQUAL(0x221, sensorTpdoCob(0x21, 4));
    UNSIGNED_LONGS_EQUAL(0x421, sensorTpdoCob(0x21, 6));
    for (int k = 0; k < kSensorTpdos; ++k) LONGS_EQUAL(k, sensorTpdoIndex(0x21, sensorTpdoCob(0x21, k)));
    LONGS_EQUAL(-1, sensorTpdoIndex(0x21, 0x521));
}
