// The CiA 402 driver against hand-made TPDOs: every transition of the enable sequence, quick stop, halt,
// the fault-reset edge, transition timeouts, EMCY codes, stale / duplicated / malformed PDOs, node loss.
#include "CppUTest/TestHarness.h"
#include "firmware/canopen/cia402_drive.hpp"
#include "tests/support/alloc_counter.hpp"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

using namespace fw::canopen;
using hal::DriveState;

namespace {
struct Rig {
    Cia402Drive d;
    std::int64_t t = 0;
    Rig() : d(DriveParams()) {}
    // One bus cycle: the drive reports sw (and pos), the master builds its RPDO; returns the controlword.
    std::uint16_t cycle(std::uint16_t sw, std::int32_t pos = 1000, std::int8_t mode = 9) {
        DriveTpdo p;
        p.statusword = sw;
        p.position = pos;
        p.mode_display = mode;
        hal::CanRxFrame rx{encodeDriveTpdo(1, p), t};
        CHECK(d.onPdo(rx, t));
        return send();
    }
    std::uint16_t send() {
        t += 5'000'000;
        d.onCycle(t);
        hal::CanFrame f;
        CHECK(d.buildRpdo(f));
        DriveRpdo r;
        CHECK(decodeDriveRpdo(f, r));
        last = r;
        return r.controlword;
    }
    DriveRpdo last;
};
}  // namespace

TEST_GROUP(Cia402Drive) {};

TEST(Cia402Drive, EnableSequenceWalksShutdownSwitchOnEnableOperation) {
    Rig r;
    CHECK(r.d.state() == DriveState::NotReady);  // nothing heard
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0250));
    CHECK(r.d.state() == DriveState::SwitchOnDisabled);
    CHECK(r.d.enable() == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kShutdown, r.cycle(0x0250));
    UNSIGNED_LONGS_EQUAL(cw::kSwitchOn, r.cycle(0x0231));
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation, r.cycle(0x0233));
    LONGS_EQUAL(0, r.last.target_velocity);  // zero while switching on
    LONGS_EQUAL(kModeCsv, r.last.mode);
    CHECK(r.d.setVelocity(0.01) == hal::Status::NotReady);  // not yet enabled
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation, r.cycle(0x0637));
    CHECK(r.d.state() == DriveState::OperationEnabled);
    CHECK(r.d.setVelocity(0.01) == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation, r.cycle(0x0637));
    LONGS_EQUAL(VelocityScale{hal::mainEncoderScale().metres_per_count}.toWire(0.01), r.last.target_velocity);
    CHECK(r.last.target_velocity > 43000 && r.last.target_velocity < 44000);
    CHECK(r.d.setVelocity(std::nan("")) == hal::Status::Invalid);
}

TEST(Cia402Drive, NoEnableOperationUntilTheDriveShowsCsv) {
    Rig r;
    r.cycle(0x0250, 0, 0);
    (void)r.d.enable();
    r.cycle(0x0250, 0, 0);
    r.cycle(0x0231, 0, 0);
    UNSIGNED_LONGS_EQUAL(cw::kSwitchOn, r.cycle(0x0233, 0, 0));  // mode display 0: wait, targets zero
    LONGS_EQUAL(kModeCsv, r.last.mode);
    LONGS_EQUAL(0, r.last.target_velocity);
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation, r.cycle(0x0233, 0, 9));
}

TEST(Cia402Drive, ModeNotAcceptedTimesOutIntoALocalFault) {
    Rig r;
    r.cycle(0x0250, 0, 0);
    (void)r.d.enable();
    r.cycle(0x0250, 0, 0);
    r.cycle(0x0231, 0, 0);
    for (int k = 0; k < 45; ++k) r.cycle(0x0233, 0, 3);
    CHECK(r.d.state() == DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(drive_local_fault::kModeNotAccepted, r.d.faultCode());
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0233, 0, 3));
    CHECK(r.d.faultReset() == hal::Status::Ok);
    CHECK(r.d.state() == DriveState::SwitchedOn);
}

TEST(Cia402Drive, StuckTransitionTimesOut) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    for (int k = 0; k < 39; ++k) UNSIGNED_LONGS_EQUAL(cw::kShutdown, r.cycle(0x0250));  // 195 ms
    CHECK(r.d.state() == DriveState::SwitchOnDisabled);
    r.cycle(0x0250);
    r.cycle(0x0250);
    CHECK(r.d.state() == DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(drive_local_fault::kEnableTimeout, r.d.faultCode());
}

TEST(Cia402Drive, QuickStopThenSwitchOnDisabled) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    r.cycle(0x0250);
    r.cycle(0x0231);
    r.cycle(0x0233);
    r.cycle(0x0637);
    (void)r.d.setVelocity(0.02);
    CHECK(r.d.quickStop() == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kQuickStop, r.cycle(0x0637));
    LONGS_EQUAL(0, r.last.target_velocity);
    UNSIGNED_LONGS_EQUAL(cw::kQuickStop, r.cycle(0x0217));
    CHECK(r.d.state() == DriveState::QuickStopActive);
    CHECK(r.d.enable() == hal::Status::NotReady);  // still running the ramp
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0250));
    CHECK(r.d.enable() == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kShutdown, r.cycle(0x0250));
}

TEST(Cia402Drive, HaltSetsBit8AndZeroesTheTarget) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    r.cycle(0x0250);
    r.cycle(0x0231);
    r.cycle(0x0233);
    r.cycle(0x0637);
    (void)r.d.setVelocity(0.01);
    r.d.setHalt(true);
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation | cw::kHalt, r.cycle(0x0637));
    LONGS_EQUAL(0, r.last.target_velocity);
    r.d.setHalt(false);
    (void)r.d.setVelocity(0.01);
    UNSIGNED_LONGS_EQUAL(cw::kEnableOperation, r.cycle(0x0637));
    CHECK(r.last.target_velocity > 0);
}

TEST(Cia402Drive, DisableFromOperationEnabled) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    r.cycle(0x0250);
    r.cycle(0x0231);
    r.cycle(0x0233);
    r.cycle(0x0637);
    CHECK(r.d.disable() == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0637));
    CHECK(r.d.setVelocity(0.01) == hal::Status::NotReady);
}

TEST(Cia402Drive, FaultWithEmcyCodeAndResetOnARisingEdge) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    r.cycle(0x0250);
    r.cycle(0x0231);
    r.cycle(0x0233);
    r.cycle(0x0637);
    Emcy e;
    e.code = 0x2310;
    r.d.onEmcy(e, r.t);
    r.cycle(0x021F);  // fault reaction active
    CHECK(r.d.state() == DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(0x2310, r.d.faultCode());
    CHECK(r.d.enable() == hal::Status::Fault);
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0218));
    CHECK(r.d.faultReset() == hal::Status::Ok);
    UNSIGNED_LONGS_EQUAL(cw::kFaultReset, r.cycle(0x0218));     // the edge: previous controlword was 0
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0218)); // bit 7 drops again
    UNSIGNED_LONGS_EQUAL(cw::kDisableVoltage, r.cycle(0x0250));
    CHECK(r.d.state() == DriveState::SwitchOnDisabled);
    UNSIGNED_LONGS_EQUAL(0, r.d.faultCode());
    // A fault without any EMCY reports the generic code.
    r.cycle(0x0218);
    UNSIGNED_LONGS_EQUAL(drive_local_fault::kFaultNoEmcy, r.d.faultCode());
}

TEST(Cia402Drive, StaleTpdoInvalidatesTheEncoderThenFaults) {
    Rig r;
    r.cycle(0x0250, 12345);
    CHECK(r.d.read().valid);
    LONGS_EQUAL(12345, r.d.read().counts);
    r.send();
    CHECK(r.d.read().valid);  // one SYNC without a TPDO: still fresh enough
    r.send();
    CHECK_FALSE(r.d.read().valid);  // two: invalid
    CHECK(r.d.state() != DriveState::Fault);
    r.send();
    r.send();
    CHECK(r.d.state() == DriveState::Fault);  // four: the driver faults
    UNSIGNED_LONGS_EQUAL(drive_local_fault::kPdoStale, r.d.faultCode());
    UNSIGNED_LONGS_EQUAL(4, r.d.counters().stale);
}

TEST(Cia402Drive, BadDuplicatedAndOutOfRangePdosAreCountedNeverTaken) {
    Rig r;
    r.cycle(0x0250, 500);
    hal::CanFrame f = encodeDriveTpdo(1, DriveTpdo{0x0250, 600, 9});
    f.dlc = 6;
    CHECK_FALSE(r.d.onPdo(hal::CanRxFrame{f, 0}, 0));
    CHECK_FALSE(r.d.onPdo(hal::CanRxFrame{encodeDriveTpdo(1, DriveTpdo{0x0250, -1, 9}), 0}, 0));  // below range
    CHECK_FALSE(r.d.onPdo(hal::CanRxFrame{encodeDriveTpdo(2, DriveTpdo{0x0250, 700, 9}), 0}, 0));  // other node
    LONGS_EQUAL(500, r.d.read().counts);
    UNSIGNED_LONGS_EQUAL(3, r.d.counters().bad);
    UNSIGNED_LONGS_EQUAL(1, r.d.counters().out_of_range);
    CHECK(r.d.onPdo(hal::CanRxFrame{encodeDriveTpdo(1, DriveTpdo{0x0250, 800, 9}), 0}, 0));
    CHECK(r.d.onPdo(hal::CanRxFrame{encodeDriveTpdo(1, DriveTpdo{0x0250, 801, 9}), 0}, 0));
    UNSIGNED_LONGS_EQUAL(1, r.d.counters().duplicate);
    LONGS_EQUAL(801, r.d.read().counts);
    // Persistent garbage: a fault after 4 in a row.
    for (int k = 0; k < 4; ++k) r.d.onPdo(hal::CanRxFrame{f, 0}, 0);
    UNSIGNED_LONGS_EQUAL(drive_local_fault::kBadPdo, r.d.faultCode());
}

TEST(Cia402Drive, NodeLossIsACommunicationFault) {
    Rig r;
    r.cycle(0x0637);
    r.d.onNodeLost(NodeLoss::HeartbeatTimeout);
    CHECK(r.d.state() == DriveState::Fault);
    UNSIGNED_LONGS_EQUAL(hal::drive_fault::kCommunication, r.d.faultCode());
    CHECK(r.d.enable() == hal::Status::Timeout);
    CHECK(r.d.setVelocity(0.0) == hal::Status::Timeout);
    CHECK_FALSE(r.d.read().valid);
}

TEST(Cia402Drive, CyclesAllocateNothing) {
    Rig r;
    r.cycle(0x0250);
    (void)r.d.enable();
    testsupport::AllocationScope scope;
    for (int k = 0; k < 1000; ++k) {
        r.cycle(k < 3 ? (k == 0 ? 0x0250 : (k == 1 ? 0x0231 : 0x0233)) : 0x0637, 1000 + k);
        (void)r.d.setVelocity(0.001 * (k % 7));
    }
    UNSIGNED_LONGS_EQUAL(0, scope.count());
}
