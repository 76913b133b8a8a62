// The simulated CANopen nodes' frame routing (sim::CobRouter): a node gets the frames of the COB-IDs it
// consumes, and the table follows a configuration change made over SDO.
#include "CppUTest/TestHarness.h"
#include "firmware/canopen/cia402_drive.hpp"
#include "firmware/canopen/frames.hpp"
#include "host-sim/sim/can_nodes.hpp"

using namespace fw::canopen;

namespace {
struct Bench {
    sim::SimClock clock;
    std::array<sim::JackPlant, 6> plants;
    sim::SimCanNetwork net0{"can0", clock}, net1{"can1", clock};
    sim::SimCanBus* tester0 = net0.attach();  // plays the master on can0
    sim::SimCanBus* nodes0 = net0.attach();
    sim::SimCanBus* tester1 = net1.attach();
    sim::SimCanBus* nodes1 = net1.attach();
    sim::SimMountNodes nodes{{{&plants[0], &plants[1], &plants[2], &plants[3], &plants[4], &plants[5]}}, *nodes0, *nodes1};

    void send(const hal::CanFrame& f) {
        CHECK(tester0->send(f) == hal::CanTx::Sent);
        nodes.process(clock.monotonicNs());
    }
    // An expedited SDO download to a drive; true when the drive confirmed it.
    bool write(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t value) {
        SdoMessage m;
        m.kind = SdoKind::DownloadRequest;
        m.index = index;
        m.sub = sub;
        m.size = size;
        m.value = value;
        send(sdoRequestFrame(node, m));
        hal::CanRxFrame rx;
        bool confirmed = false;
        while (tester0->receive(rx)) {
            std::uint8_t from = 0;
            SdoMessage r;
            if (decodeSdo(rx.frame, true, from, r) && from == node) confirmed = r.kind == SdoKind::DownloadResponse;
        }
        return confirmed;
    }
    void rpdo(std::uint32_t cob, std::uint16_t controlword) {
        hal::CanFrame f;
        f.id = cob;
        f.dlc = 2;
        putU16(&f.data[0], controlword);
        send(f);
        send(syncFrame());  // synchronous RPDO: applied at the SYNC
    }
};
}  // namespace

TEST_GROUP(SimCanNodes) {};

TEST(SimCanNodes, RpdoFollowsACobIdChangeMadeOverSdo) {
    Bench b;
    b.nodes.powerOn(0);
    b.send(nmtFrame(NmtCommand::Start, 0));
    const std::uint8_t id = kDriveNodeBase + 2;
    sim::SimDriveNode& d = b.nodes.drive(2);
    CHECK(d.nmtState() == NmtState::Operational);
    // RPDO1 moved to COB-ID 0x250, mapping the controlword (disable, map, enable: the CiA 301 order).
    CHECK(b.write(id, 0x1400, 1, 4, 0x80000000u | (kCobRpdo1 + id)));
    CHECK(b.write(id, 0x1600, 0, 1, 0));
    CHECK(b.write(id, 0x1600, 1, 4, 0x60400010u));
    CHECK(b.write(id, 0x1600, 0, 1, 1));
    CHECK(b.write(id, 0x1400, 1, 4, 0x250));
    b.rpdo(0x250, 0x0006);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
    // The pre-defined COB-ID no longer reaches it; the other drives never took either frame.
    b.rpdo(kCobRpdo1 + id, 0x000F);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
    UNSIGNED_LONGS_EQUAL(0, b.nodes.drive(1).get(kObjControlword, 0));
    UNSIGNED_LONGS_EQUAL(0, b.nodes.drive(3).get(kObjControlword, 0));
    // Disabled again: nothing on 0x250 is applied.
    CHECK(b.write(id, 0x1400, 1, 4, 0x80000250u));
    b.rpdo(0x250, 0x0007);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
}

TEST(SimCanNodes, EveryDriveTakesTheBroadcastsAndOnlyTheAddressedOneItsSdo) {
    Bench b;
    b.nodes.powerOn(0);
    b.send(nmtFrame(NmtCommand::Start, 0));
    b.send(syncFrame());
    for (int i = 0; i < 6; ++i) UNSIGNED_LONGS_EQUAL(1, b.nodes.drive(i).syncs());
    const std::uint32_t before = b.nodes.drive(4).sdoRequests();
    CHECK(b.write(kDriveNodeBase + 1, 0x6060, 0, 1, 9));
    UNSIGNED_LONGS_EQUAL(1, b.nodes.drive(1).sdoRequests());
    UNSIGNED_LONGS_EQUAL(before, b.nodes.drive(4).sdoRequests());
}

// The router's table also follows a communication object changed with set() (fault injection, tests),
// not only over SDO: the node bumps the router's change counter.
TEST(SimCanNodes, RpdoFollowsACobIdChangeMadeWithSet) {
    Bench b;
    b.nodes.powerOn(0);
    b.send(nmtFrame(NmtCommand::Start, 0));
    b.send(syncFrame());  // the routing table is built
    sim::SimDriveNode& d = b.nodes.drive(5);
    d.set(0x1600, 0, 0);
    d.set(0x1600, 1, 0x60400010u);
    d.set(0x1600, 0, 1);
    d.set(0x1400, 1, 0x260);
    b.rpdo(0x260, 0x0006);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
    UNSIGNED_LONGS_EQUAL(0, b.nodes.drive(4).get(kObjControlword, 0));
    d.set(0x1400, 1, 0x80000260u);  // invalid again: no longer routed
    b.rpdo(0x260, 0x0007);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
}

// A TPDO of transmission type N goes out at every N-th SYNC since the node entered Operational, the first
// one included (SYNC count % N == 0), also when N changes while operational and after a new NMT Start.
TEST(SimCanNodes, TpdoTransmissionTypeCountsSyncsSinceOperational) {
    Bench b;
    b.nodes.powerOn(0);
    const std::uint8_t id = kDriveNodeBase + 1;
    sim::SimDriveNode& d = b.nodes.drive(1);
    d.set(0x1A00, 0, 0);
    d.set(0x1A00, 1, 0x60410010u);  // statusword
    d.set(0x1A00, 0, 1);
    d.set(0x1800, 2, 3);
    d.set(0x1800, 1, kCobTpdo1 + id);
    auto syncSent = [&b, id]() {  // one SYNC: did the TPDO come?
        b.send(syncFrame());
        int n = 0;
        hal::CanRxFrame rx;
        while (b.tester0->receive(rx)) n += rx.frame.cobId() == kCobTpdo1 + id ? 1 : 0;
        return n;
    };
    b.send(nmtFrame(NmtCommand::Start, 0));
    std::uint32_t since_start = 0, type = 3;
    for (int k = 0; k < 10; ++k, ++since_start) LONGS_EQUAL(since_start % type == 0 ? 1 : 0, syncSent());
    CHECK(b.write(id, 0x1800, 2, 1, 4));  // type 4 from now on, counted from the same Start
    type = 4;
    for (int k = 0; k < 9; ++k, ++since_start) LONGS_EQUAL(since_start % type == 0 ? 1 : 0, syncSent());
    b.send(nmtFrame(NmtCommand::PreOperational, 0));
    LONGS_EQUAL(0, syncSent());  // not operational: no TPDO
    b.send(nmtFrame(NmtCommand::Start, 0));  // the count restarts
    since_start = 0;
    for (int k = 0; k < 9; ++k, ++since_start) LONGS_EQUAL(since_start % type == 0 ? 1 : 0, syncSent());
    b.send(nmtFrame(NmtCommand::Start, 0));  // already operational: no restart
    for (int k = 0; k < 5; ++k, ++since_start) LONGS_EQUAL(since_start % type == 0 ? 1 : 0, syncSent());
}

// The heartbeat timers run only when due (SimCanopenNode::timers): a producer time set while running takes
// effect even when a SYNC handled first already resolved the new configuration; the consumer reports the
// master lost 1 ns after the timeout, not at it; a master heartbeat clears it and restarts the timeout.
TEST(SimCanNodes, HeartbeatTimersFollowConfigurationAndMasterHeartbeats) {
    Bench b;
    const std::uint8_t id = kDriveNodeBase + 0;
    sim::SimDriveNode& d = b.nodes.drive(0);
    const std::int64_t ms = 1'000'000;
    std::int64_t t = 0;
    auto step = [&b](std::int64_t now, std::uint32_t& heartbeats, std::uint32_t& emcy_codes_8130,
                     std::uint32_t& emcy_resets) {
        b.nodes.process(now);
        hal::CanRxFrame rx;
        while (b.tester0->receive(rx)) {
            if (rx.frame.cobId() == kCobHeartbeat + id) ++heartbeats;
            if (rx.frame.cobId() == kCobEmcy + id) {
                const std::uint16_t code = getU16(&rx.frame.data[0]);
                if (code == 0x8130) ++emcy_codes_8130;
                if (code == 0x0000) ++emcy_resets;
            }
        }
    };
    std::uint32_t hb = 0, lost = 0, resets = 0;
    b.nodes.powerOn(t);
    b.send(nmtFrame(NmtCommand::Start, 0));
    step(t, hb, lost, resets);
    hb = 0;  // the boot-up message
    for (; t < 50 * ms; t += 5 * ms) step(t, hb, lost, resets);
    LONGS_EQUAL(0, hb);  // producer time 0: none
    d.set(0x1017, 0, 20);
    CHECK(b.tester0->send(syncFrame()) == hal::CanTx::Sent);  // handled (cache resolved) before the timers
    const std::int64_t start = t;
    for (; t < start + 100 * ms; t += 5 * ms) step(t, hb, lost, resets);
    LONGS_EQUAL(5, hb);  // at start + 0, 20, 40, 60, 80 ms
    d.set(0x1017, 0, 0);
    hb = 0;
    // Consumer: the master (0x7F) with 25 ms; nothing until its first heartbeat is seen.
    d.set(0x1016, 1, (0x7Fu << 16) | 25u);
    step(t + 1000 * ms, hb, lost, resets);
    LONGS_EQUAL(0, lost);
    t += 1000 * ms;
    CHECK(b.tester0->send(heartbeatFrame(0x7F, NmtState::Operational)) == hal::CanTx::Sent);
    step(t, hb, lost, resets);
    step(t + 25 * ms, hb, lost, resets);
    LONGS_EQUAL(0, lost);  // at the timeout: not yet
    step(t + 25 * ms + 1, hb, lost, resets);
    LONGS_EQUAL(1, lost);  // 1 ns beyond it
    step(t + 60 * ms, hb, lost, resets);
    LONGS_EQUAL(1, lost);  // once
    t += 60 * ms;
    CHECK(b.tester0->send(heartbeatFrame(0x7F, NmtState::Operational)) == hal::CanTx::Sent);
    step(t, hb, lost, resets);
    LONGS_EQUAL(1, resets);  // the error reset EMCY
    step(t + 20 * ms, hb, lost, resets);
    CHECK(b.tester0->send(heartbeatFrame(0x7F, NmtState::Operational)) == hal::CanTx::Sent);
    step(t + 20 * ms, hb, lost, resets);  // refreshed at t + 20 ms: the timeout moves with it
    step(t + 45 * ms, hb, lost, resets);
    LONGS_EQUAL(1, lost);
    step(t + 45 * ms + 1, hb, lost, resets);
    LONGS_EQUAL(2, lost);
    LONGS_EQUAL(0, hb);
}

// RPDOs (the PDO-range COB-IDs, taken without the NMT / heartbeat / SDO decoders) are latched only in
// Operational, applied at the SYNC, and store no more than the entry's size even when the mapping (set()
// bypasses the SDO length check) is longer.
TEST(SimCanNodes, RpdoOnlyInOperationalAndStoredAtTheEntrysSize) {
    Bench b;
    b.nodes.powerOn(0);
    const std::uint8_t id = kDriveNodeBase + 3;
    sim::SimDriveNode& d = b.nodes.drive(3);
    d.set(0x1600, 0, 0);
    d.set(0x1600, 1, 0x60400020u);  // the 16-bit controlword mapped as 32 bits
    d.set(0x1600, 0, 1);
    d.set(0x1400, 1, kCobRpdo1 + id);
    auto rpdo32 = [&b, id](std::uint32_t v) {
        hal::CanFrame f;
        f.id = kCobRpdo1 + id;
        f.dlc = 4;
        putU32(&f.data[0], v);
        b.send(f);
        b.send(syncFrame());
    };
    rpdo32(0x00010006u);  // pre-operational: ignored
    UNSIGNED_LONGS_EQUAL(0, d.get(kObjControlword, 0));
    b.send(nmtFrame(NmtCommand::Start, 0));
    rpdo32(0xABCD0006u);
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));  // the low 16 bits
    b.send(nmtFrame(NmtCommand::Stop, 0));
    rpdo32(0x0000000Fu);  // stopped: ignored
    UNSIGNED_LONGS_EQUAL(0x0006, d.get(kObjControlword, 0));
    b.send(nmtFrame(NmtCommand::Start, 0));
    rpdo32(0x0000000Fu);
    UNSIGNED_LONGS_EQUAL(0x000F, d.get(kObjControlword, 0));
}
