// The ACU rides through a CAN bus that goes bus-off, refuses its sends or loses its nodes: the
// supervisor latches the fault and the mount stops, the lifecycle keeps running, a RESET is refused
// while the bus is down or a lost node silent, and once the bus is back a RESET boots that bus's nodes
// again (NMT reset communication, the configuration SDOs, NMT start) and clears the latch only when they
// are operational; then the mount moves again. The controller over the simulated CANopen path
// (host-sim/sim/can_nodes.hpp), with a sniffer endpoint on the bus that reads what the master sent.
#include <memory>

#include "CppUTest/TestHarness.h"
#include "firmware/acu.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "host-sim/sim/can_nodes.hpp"
#include "host-sim/sim/run.hpp"
#include "host-sim/sim/sim_board.hpp"
#include "kinematics/ik.hpp"

using namespace fw::canopen;

namespace {

struct Rig {
    kin::Geometry g;
    sim::SimClock clock;
    sim::SimCpuTimer cpu;
    std::array<sim::JackPlant, 6> plants;
    std::unique_ptr<sim::SimCanopenLink> link;
    std::unique_ptr<fw::Controller> ctrl;
    std::uint32_t tick = 0;
    std::array<sim::SimCanBus*, 2> sniff{};
    // What the master sent on each bus since the last clear().
    struct Seen {
        int reset_all = 0, reset_one = 0, start = 0, sdo = 0;
    };
    std::array<Seen, 2> seen{};
    Rig() {
        kin::buildGeometry(kin::kDefaultGeometry, g);
        kin::LegSet legs;
        kin::inverseKinematics(g, kin::Pose(), legs);
        sim::JackPlantParams pp;
        pp.min_length_m = 2.79;
        for (int i = 0; i < 6; ++i) plants[static_cast<std::size_t>(i)] = sim::JackPlant(pp, legs.length[i]);
        link = std::make_unique<sim::SimCanopenLink>(
            std::array<sim::JackPlant*, 6>{{&plants[0], &plants[1], &plants[2], &plants[3], &plants[4], &plants[5]}},
            clock);
        sniff[0] = link->bus0().attach();
        sniff[1] = link->bus1().attach();
        fw::Devices dev;
        link->fillDevices(dev);
        dev.cpu = &cpu;
        ctrl = std::make_unique<fw::Controller>(g, dev);
    }
    Master& master(int bus) { return bus == 0 ? link->network().master0() : link->network().master1(); }
    bool init() { return link->boot(clock) && ctrl->init(); }
    void drain() {
        for (int b = 0; b < 2; ++b) {
            hal::CanRxFrame rx;
            while (sniff[static_cast<std::size_t>(b)]->receive(rx)) {
                const hal::CanFrame& f = rx.frame;
                Seen& s = seen[static_cast<std::size_t>(b)];
                if (f.isError()) continue;
                if (f.cobId() == 0 && f.dlc == 2 && f.data[0] == 0x82) ++(f.data[1] == 0 ? s.reset_all : s.reset_one);
                if (f.cobId() == 0 && f.dlc == 2 && f.data[0] == 0x01) ++s.start;
                if (f.cobId() >= 0x601 && f.cobId() <= 0x67F) ++s.sdo;
            }
        }
    }
    void step() {
        const std::int64_t t = clock.monotonicNs();
        link->beforeTick(t);
        ctrl->runTick(tick++);
        link->afterTick(t);
        for (auto& p : plants) p.step();
        clock.advance(fw::kTickNs);
        drain();
    }
    void clearSeen() {
        drain();
        seen = {};
    }
    double maxSpeed() const {
        double v = 0;
        for (const auto& p : plants) v = std::fmax(v, std::fabs(p.velocityMps()));
        return v;
    }
    std::uint32_t latched() const { return ctrl->safetyOutput().latched; }
    // The heartbeat age of node id in h (slots of hal/node_health.hpp, the default node ids).
    static std::int32_t health(const hal::NodeHealthSnapshot& h, std::uint8_t id) {
        const std::size_t slot = id <= 6 ? hal::kSlotDrive0 + id - 1 : id <= 0x16 ? hal::kSlotAux0 + id - 0x11 : hal::kSlotIo;
        return h.heartbeat_age_ms[slot];
    }
    fw::CommandResult reset() {
        fw::Command c;
        c.kind = fw::Command::Kind::Reset;
        return ctrl->execute(c);
    }
    // Runs a Preset to its end: true when accepted and the mount arrived (within 300 s).
    bool presetCompletes(double az_deg, double el_deg) {
        fw::Command c;
        c.kind = fw::Command::Kind::Preset;
        c.az = az_deg * kin::kDeg;
        c.el = el_deg * kin::kDeg;
        if (ctrl->execute(c) != fw::CommandResult::Ok) return false;
        step();
        for (int n = 0; ctrl->modes().moving() && n < 300 * 200; ++n) step();
        for (int n = 0; n < 100; ++n) step();
        const fw::ServoState& s = ctrl->servo().state();
        return std::fabs(s.actual.el - c.el) < 1e-4 && latched() == 0;
    }
    // Moving at speed toward (0, 60) from the neutral pose.
    void startMoving() {
        fw::Command c;
        c.kind = fw::Command::Kind::Preset;
        c.el = 60 * kin::kDeg;
        c.az = 0.3;
        CHECK(ctrl->execute(c) == fw::CommandResult::Ok);
        for (int n = 0; n < 600; ++n) step();
        CHECK(maxSpeed() > 0.005);
    }
    // Steps until the mount stands (every jack below 1 um/s); the ticks it took, or -1 after 2 s.
    int ticksToStandstill() {
        for (int n = 0; n < 400; ++n) {
            step();
            if (maxSpeed() < 1e-6) return n + 1;
        }
        return -1;
    }
    // RESET accepted with the bus back: steps until the nodes' boot ends, checking that the latch holds
    // throughout; the ticks it took, or -1.
    int bootWithLatchHeld() {
        for (int n = 0; n < 400; ++n) {
            const bool booting = link->network().nodesBooting();
            if (!booting) return n;
            if (latched() == 0) return -2;  // cleared before every node was operational
            // A node in its boot reads lost to the supervisor (not the 0 ages of the first boot).
            hal::NodeHealthSnapshot h;
            link->network().readHealth(h);
            for (std::size_t k = 0; k < 2; ++k) {
                const Master& m = k == 0 ? link->network().master0() : link->network().master1();
                for (std::size_t i = 0; i < m.nodeCount(); ++i)
                    if (m.node(i).phase != BootPhase::Done && m.nodeConfig(i).id != 0x21 &&
                        health(h, m.nodeConfig(i).id) != hal::kNodeLostAgeMs)
                        return -3;
            }
            step();
        }
        return -1;
    }
};

}  // namespace

TEST_GROUP(CanopenRideThrough) {};

TEST(CanopenRideThrough, BusOffLatchesStopsRefusesResetUntilRestartThenRebootsTheBus) {
    Rig r;
    CHECK(r.init());
    r.startMoving();
    r.link->masterEndpoint(1).injectBusOff();  // the error frame CAN_ERR_BUSOFF, then off the medium
    r.step();
    CHECK(r.latched() != 0);
    CHECK(r.ctrl->safetyOutput().quick_stop);
    CHECK(r.master(1).busDown());
    STRCMP_EQUAL("off", r.link->network().busStateName(1));
    STRCMP_EQUAL("ok", r.link->network().busStateName(0));
    const int stop = r.ticksToStandstill();  // can0's drives quick-stopped by the supervisor
    CHECK(stop > 0);
    CHECK(stop * 5 <= 1000);
    // While the bus is off: refused with the reason, nothing sent, the latch kept.
    r.clearSeen();
    CHECK(r.reset() == fw::CommandResult::BusDown);
    STRCMP_EQUAL("can1 bus off", r.link->network().recoveryRefusal());
    for (int n = 0; n < 10; ++n) r.step();
    CHECK(r.latched() != 0);
    LONGS_EQUAL(0, r.seen[1].reset_all + r.seen[1].reset_one + r.seen[1].sdo);
    // The controller restarted (restart-ms: the error frame CAN_ERR_RESTARTED): the nodes are heard again.
    r.link->masterEndpoint(1).restartBus();
    for (int n = 0; n < 20; ++n) r.step();
    CHECK_FALSE(r.master(1).busDown());
    STRCMP_EQUAL("lost", r.link->network().busStateName(1));
    CHECK(r.latched() != 0);
    r.clearSeen();
    CHECK(r.reset() == fw::CommandResult::Ok);
    STRCMP_EQUAL("booting", r.link->network().busStateName(1));
    const int boot = r.bootWithLatchHeld();
    CHECK(boot > 0);
    CHECK_FALSE(r.master(1).bootFailed());
    // The boot of can1's eight nodes: NMT reset communication to all, their SDOs, eight NMT starts;
    // nothing on can0, whose drives were never lost.
    LONGS_EQUAL(1, r.seen[1].reset_all);
    LONGS_EQUAL(8, r.seen[1].start);
    CHECK(r.seen[1].sdo >= 8 * 3);
    LONGS_EQUAL(0, r.seen[0].reset_all + r.seen[0].reset_one + r.seen[0].sdo);
    for (int n = 0; n < 20; ++n) r.step();
    UNSIGNED_LONGS_EQUAL(0, r.latched());
    STRCMP_EQUAL("ok", r.link->network().busStateName(1));
    CHECK(r.presetCompletes(30, 70));
}

TEST(CanopenRideThrough, RefusedSendsTakeTheBusDownAndARebootBringsItBack) {
    Rig r;
    CHECK(r.init());
    r.startMoving();
    // can0's sends refused (ENOBUFS: queue full) for 30 cycles of 6 RPDOs and a SYNC.
    r.link->masterEndpoint(0).failNextSends(7 * 30);
    int n = 0;
    while (!r.master(0).anyLost() && n < 100) {
        r.step();
        ++n;
        if (n < 20) CHECK(!r.master(0).busDown());
    }
    LONGS_EQUAL(25, n);  // MasterConfig::tx_down_cycles: 125 ms of refused SYNCs
    CHECK(r.master(0).busDown());
    CHECK(r.latched() != 0);
    CHECK(r.reset() == fw::CommandResult::BusDown);
    STRCMP_EQUAL("can0 bus off", r.link->network().recoveryRefusal());
    CHECK(r.ticksToStandstill() > 0);  // the drives stop on their own master-heartbeat consumer (0x6007)
    while (r.master(0).busDown() && n < 200) {
        r.step();
        ++n;
    }
    CHECK_FALSE(r.master(0).busDown());
    for (int k = 0; k < 20; ++k) r.step();
    r.clearSeen();
    CHECK(r.reset() == fw::CommandResult::Ok);
    CHECK(r.bootWithLatchHeld() > 0);
    LONGS_EQUAL(1, r.seen[0].reset_all);
    LONGS_EQUAL(6, r.seen[0].start);
    LONGS_EQUAL(0, r.seen[1].reset_all + r.seen[1].reset_one + r.seen[1].sdo);
    for (int k = 0; k < 20; ++k) r.step();
    UNSIGNED_LONGS_EQUAL(0, r.latched());
    CHECK(r.presetCompletes(200, 50));
}

TEST(CanopenRideThrough, SilentNodeRefusesResetUntilHeardThenOnlyItIsRebooted) {
    Rig r;
    CHECK(r.init());
    for (int n = 0; n < 20; ++n) r.step();
    r.link->nodes().encoder(2).setSilent(true);  // node 0x13 on can1
    for (int n = 0; n < 40; ++n) r.step();
    CHECK(r.master(1).anyLost());
    CHECK(r.latched() != 0);
    CHECK(r.reset() == fw::CommandResult::NodeSilent);
    STRCMP_EQUAL("can1 node 19 silent", r.link->network().recoveryRefusal());
    r.link->nodes().encoder(2).setSilent(false);  // heard again (the master stops it: it is lost)
    for (int n = 0; n < 20; ++n) r.step();
    r.clearSeen();
    CHECK(r.reset() == fw::CommandResult::Ok);
    CHECK(r.bootWithLatchHeld() > 0);
    LONGS_EQUAL(0, r.seen[1].reset_all);
    LONGS_EQUAL(1, r.seen[1].reset_one);
    LONGS_EQUAL(1, r.seen[1].start);
    for (int n = 0; n < 20; ++n) r.step();
    UNSIGNED_LONGS_EQUAL(0, r.latched());
    CHECK(r.presetCompletes(90, 45));
}

namespace {
// The hexacu lifecycle's own timing (fw::AcuTiming()) on the simulated bus, stepped by hand.
class RealTimingBoard final : public fw::AcuBoard {
public:
    explicit RealTimingBoard(Rig& r) : m_r(r) {}
    hal::Clock& clock() override { return m_r.clock; }
    fw::canopen::MountNetwork* network() override { return &m_r.link->network(); }
    fw::AcuTiming timing() const override { return fw::AcuTiming(); }
    void powerOn(std::int64_t now_ns) override { m_r.link->nodes().powerOn(now_ns); }
    void afterTransmit(std::int64_t now_ns) override { m_r.link->nodes().process(now_ns); }

private:
    Rig& m_r;
};
}  // namespace

TEST(CanopenRideThrough, TheLifecycleKeepsRunningThroughABusOff) {
    Rig r;
    RealTimingBoard board(r);
    fw::Acu acu(board, r.ctrl.get());
    acu.start(r.clock.monotonicNs());
    auto cycle = [&] {
        acu.cycle(r.clock.monotonicNs());
        for (auto& p : r.plants) p.step();
        r.clock.advance(fw::kTickNs);
    };
    for (int n = 0; n < 400 && acu.phase() != fw::Acu::Phase::Running; ++n) cycle();
    CHECK(acu.phase() == fw::Acu::Phase::Running);
    r.link->masterEndpoint(1).injectBusOff();
    for (int n = 0; n < 200; ++n) cycle();
    CHECK(r.latched() != 0);
    CHECK(acu.phase() == fw::Acu::Phase::Running);
    LONGS_EQUAL(0, acu.exitCode());
}

// With the HPC on the bus (it trips when the ACU's SYNC stops on can1): the RESET after the bus is back
// boots the nodes and resets the HPC with them; the ACU's latch is reset once both are done, so one
// RESET clears both levels and the mount moves again.
TEST(CanopenRideThrough, WithTheHpcOneResetAfterTheBusIsBackClearsBothLevels) {
    sim::SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    cfg.hpc = true;
    cfg.start_stowed = false;
    sim::SimBoard b(cfg);
    CHECK(b.init());
    for (int k = 0; k < 20; ++k) b.step();
    b.canopen()->masterEndpoint(1).injectBusOff();
    for (int k = 0; k < 200; ++k) b.step();
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Tripped);
    CHECK(b.controller().safetyOutput().latched != 0);
    b.canopen()->masterEndpoint(1).restartBus();
    for (int k = 0; k < 40; ++k) b.step();
    fw::Command reset;
    reset.kind = fw::Command::Kind::Reset;
    CHECK(b.controller().execute(reset) == fw::CommandResult::Ok);
    int n = 0;
    while (b.controller().safetyOutput().latched != 0 && n < 600) {
        b.step();
        ++n;
    }
    UNSIGNED_LONGS_EQUAL(0, b.controller().safetyOutput().latched);
    CHECK(b.canopen()->hpc()->hpc().state() == safety::HpcState::Clear);
    fw::Command p;
    p.kind = fw::Command::Kind::Preset;
    p.az = 0.3;
    p.el = 70 * kin::kDeg;
    CHECK(b.controller().execute(p) == fw::CommandResult::Ok);
    double v = 0;
    for (int k = 0; k < 600; ++k) {
        b.step();
        for (double s : b.truth().speed) v = std::fmax(v, std::fabs(s));
    }
    CHECK(v > 0.003);
}

namespace {
// can0's drives dropped into Fault by their STO while can1 is off (what the HPC does when the SYNC of
// can1 stops); the bus restarted and the RESET's boot of can1 under way, ended with the latch held.
void driveFaultThenRebootCan1(Rig& r) {
    CHECK(r.init());
    r.startMoving();
    r.link->masterEndpoint(1).injectBusOff();
    for (int i = 0; i < 6; ++i) r.link->nodes().drive(i).setSafeTorqueOff(r.link->nodeEndpoint(0), true);
    for (int n = 0; n < 40; ++n) r.step();
    for (int i = 0; i < 6; ++i) CHECK(r.link->nodes().drive(i).state() == hal::DriveState::Fault);
    r.link->masterEndpoint(1).restartBus();
    for (int n = 0; n < 20; ++n) r.step();
    CHECK(r.latched() != 0);
    CHECK(r.reset() == fw::CommandResult::Ok);
    CHECK(r.bootWithLatchHeld() > 0);
}
}  // namespace

// The drives still in Fault when can1's nodes are operational again, their STO released only 30 ticks
// (150 ms) later, as the HPC's output follows its reset: their fault reset takes that long, and the
// supervisor judges the one RESET only once they have left Fault, which clears the latch.
TEST(CanopenRideThrough, OneResetSufficesWhenTheDrivesLeaveFaultSeveralCyclesAfterTheBoot) {
    Rig r;
    driveFaultThenRebootCan1(r);
    for (int n = 0; n < 30; ++n) {
        r.step();
        CHECK(r.latched() != 0);  // a drive in Fault: the latch holds
    }
    for (int i = 0; i < 6; ++i) r.link->nodes().drive(i).setSafeTorqueOff(r.link->nodeEndpoint(0), false);
    int n = 0;
    while (r.latched() != 0 && n < 100) {
        r.step();
        ++n;
    }
    UNSIGNED_LONGS_EQUAL(0, r.latched());
    CHECK(r.ctrl->lastResult() == fw::CommandResult::Ok);
    for (int i = 0; i < 6; ++i) CHECK(r.link->nodes().drive(i).state() != hal::DriveState::Fault);
    CHECK(r.presetCompletes(30, 70));
}

// The drives' STO never released: at the deadline (100 ticks, 500 ms) the RESET is refused naming the
// drive still in Fault, and the latch holds.
TEST(CanopenRideThrough, ResetAfterTheBootRefusedAtTheDeadlineWhileADriveStaysInFault) {
    Rig r;
    driveFaultThenRebootCan1(r);
    for (int n = 0; n < 110; ++n) r.step();
    CHECK(r.ctrl->lastResult() == fw::CommandResult::DriveStillInFault);
    STRCMP_EQUAL("fault reset refused: a drive is still in Fault 500 ms after its fault reset",
                 fw::commandResultText(r.ctrl->lastResult()));
    for (int n = 0; n < 100; ++n) r.step();
    CHECK(r.latched() != 0);
    CHECK(r.link->nodes().drive(0).state() == hal::DriveState::Fault);
}
