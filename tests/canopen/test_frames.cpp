// Frame layouts against byte vectors worked out by hand from CiA 301 / 402 / 406 / 401 and the PDO plan
// (docs/can.md), the candump log format, and the simulated bus.
#include "CppUTest/TestHarness.h"
#include "firmware/canopen/cia402_drive.hpp"
#include "firmware/canopen/frames.hpp"
#include "firmware/canopen/pdo.hpp"
#include "hal/can_log.hpp"
#include "host-sim/sim/sim_can_bus.hpp"
#include "host-sim/sim/sim_clock.hpp"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

using namespace fw::canopen;

namespace {
void checkBytes(const hal::CanFrame& f, std::uint32_t id, std::initializer_list<int> bytes) {
    UNSIGNED_LONGS_EQUAL(id, f.id);
    UNSIGNED_LONGS_EQUAL(bytes.size(), f.dlc);
    std::size_t i = 0;
    for (int b : bytes) UNSIGNED_LONGS_EQUAL(static_cast<unsigned>(b), f.data[i++]);
}
hal::CanFrame frame(std::uint32_t id, std::initializer_list<int> bytes) {
    hal::CanFrame f;
    f.id = id;
    f.dlc = static_cast<std::uint8_t>(bytes.size());
    std::size_t i = 0;
    for (int b : bytes) f.data[i++] = static_cast<std::uint8_t>(b);
    return f;
}
}  // namespace

TEST_GROUP(CanFrames) {};

TEST(CanFrames, NmtStartNode5AndResetCommunicationAll) {
    checkBytes(nmtFrame(NmtCommand::Start, 5), 0x000, {0x01, 0x05});
    checkBytes(nmtFrame(NmtCommand::ResetCommunication, 0), 0x000, {0x82, 0x00});
    checkBytes(nmtFrame(NmtCommand::PreOperational, 0x7F), 0x000, {0x80, 0x7F});
    NmtCommand c;
    std::uint8_t n;
    CHECK(decodeNmt(frame(0x000, {0x81, 0x03}), c, n));
    CHECK(c == NmtCommand::ResetNode);
    UNSIGNED_LONGS_EQUAL(3, n);
    CHECK_FALSE(decodeNmt(frame(0x000, {0x03, 0x03}), c, n));  // no such command
    CHECK_FALSE(decodeNmt(frame(0x000, {0x01}), c, n));        // DLC 1
    CHECK_FALSE(decodeNmt(frame(0x000, {0x01, 0x80}), c, n));  // node 128
}

TEST(CanFrames, SyncAndHeartbeat) {
    checkBytes(syncFrame(), 0x080, {});
    checkBytes(heartbeatFrame(0x7F, NmtState::Operational), 0x77F, {0x05});
    checkBytes(heartbeatFrame(0x11, NmtState::BootUp), 0x711, {0x00});
    std::uint8_t n;
    NmtState s;
    CHECK(decodeHeartbeat(frame(0x703, {0x7F}), n, s));
    CHECK(s == NmtState::PreOperational);
    UNSIGNED_LONGS_EQUAL(3, n);
    CHECK_FALSE(decodeHeartbeat(frame(0x703, {0x85}), n, s));  // toggle bit / unknown state
    CHECK_FALSE(decodeHeartbeat(frame(0x703, {0x05, 0x00}), n, s));
    CHECK_FALSE(decodeHeartbeat(frame(0x700, {0x05}), n, s));  // node 0
    CHECK_FALSE(isSync(frame(0x080, {0x01})));                  // SYNC with counter: not ours
}

TEST(CanFrames, EmcyOvercurrentOnNode2) {
    Emcy e;
    e.code = 0x2310;
    e.error_register = 0x03;
    e.vendor[0] = 0xAA;
    e.vendor[4] = 0x55;
    checkBytes(emcyFrame(2, e), 0x082, {0x10, 0x23, 0x03, 0xAA, 0x00, 0x00, 0x00, 0x55});
    std::uint8_t n;
    Emcy d;
    CHECK(decodeEmcy(frame(0x086, {0x30, 0x81, 0x11, 1, 2, 3, 4, 5}), n, d));
    UNSIGNED_LONGS_EQUAL(6, n);
    UNSIGNED_LONGS_EQUAL(0x8130, d.code);
    UNSIGNED_LONGS_EQUAL(0x11, d.error_register);
    UNSIGNED_LONGS_EQUAL(5, d.vendor[4]);
    STRCMP_EQUAL("life guard or heartbeat error", emcyCodeText(0x8130));
    CHECK_FALSE(decodeEmcy(frame(0x086, {0x30, 0x81}), n, d));  // short
}

TEST(CanFrames, SdoExpeditedDownloadOfEachSize) {
    SdoMessage m;
    m.kind = SdoKind::DownloadRequest;
    m.index = 0x6060;
    m.sub = 0;
    m.size = 1;
    m.value = 9;
    checkBytes(sdoRequestFrame(3, m), 0x603, {0x2F, 0x60, 0x60, 0x00, 0x09, 0, 0, 0});
    m.index = 0x1017;
    m.size = 2;
    m.value = 50;
    checkBytes(sdoRequestFrame(3, m), 0x603, {0x2B, 0x17, 0x10, 0x00, 0x32, 0x00, 0, 0});
    m.index = 0x1600;
    m.sub = 1;
    m.size = 4;
    m.value = 0x60400010;
    checkBytes(sdoRequestFrame(3, m), 0x603, {0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60});
    m.size = 3;
    m.value = 0xFFABCDEF;
    checkBytes(sdoRequestFrame(3, m), 0x603, {0x27, 0x00, 0x16, 0x01, 0xEF, 0xCD, 0xAB, 0x00});
}

TEST(CanFrames, SdoRepliesAndAbort) {
    std::uint8_t n;
    SdoMessage m;
    CHECK(decodeSdo(frame(0x583, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}), true, n, m));
    CHECK(m.kind == SdoKind::DownloadResponse);
    UNSIGNED_LONGS_EQUAL(0x6060, m.index);
    CHECK(decodeSdo(frame(0x591, {0x43, 0x18, 0x10, 0x01, 0xBA, 0xB1, 0xA1, 0x00}), true, n, m));
    CHECK(m.kind == SdoKind::UploadResponse);
    UNSIGNED_LONGS_EQUAL(0x00A1B1BA, m.value);
    UNSIGNED_LONGS_EQUAL(0x11, n);
    CHECK(decodeSdo(frame(0x583, {0x4F, 0x61, 0x60, 0x00, 0x09, 0xEE, 0xEE, 0xEE}), true, n, m));
    UNSIGNED_LONGS_EQUAL(1, m.size);
    UNSIGNED_LONGS_EQUAL(9, m.value);  // bytes beyond the size are ignored
    CHECK(decodeSdo(frame(0x583, {0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06}), true, n, m));
    CHECK(m.kind == SdoKind::Abort);
    UNSIGNED_LONGS_EQUAL(sdo_abort::kValueRange, m.abort_code);
    STRCMP_EQUAL("invalid value for parameter", sdoAbortText(m.abort_code));
    CHECK_FALSE(decodeSdo(frame(0x583, {0x41, 0x18, 0x10, 0x01, 8, 0, 0, 0}), true, n, m));  // segmented
    CHECK_FALSE(decodeSdo(frame(0x583, {0x60, 0x60, 0x60}), true, n, m));                   // short
    CHECK_FALSE(decodeSdo(frame(0x603, {0x60, 0x60, 0x60, 0, 0, 0, 0, 0}), true, n, m));    // wrong direction
}

TEST(CanFrames, DriveRpdoAndTpdoLayout) {
    DriveRpdo r;
    r.controlword = 0x000F;
    r.target_velocity = -87413;  // 0xFFFEAA8B
    r.mode = 9;
    checkBytes(encodeDriveRpdo(4, r), 0x204, {0x0F, 0x00, 0x8B, 0xAA, 0xFE, 0xFF, 0x09});
    DriveTpdo t;
    CHECK(decodeDriveTpdo(frame(0x184, {0x37, 0x06, 0x00, 0x00, 0x80, 0x01, 0x09}), t));
    UNSIGNED_LONGS_EQUAL(0x0637, t.statusword);
    LONGS_EQUAL(0x01800000, t.position);
    LONGS_EQUAL(9, t.mode_display);
    CHECK_FALSE(decodeDriveTpdo(frame(0x184, {0x37, 0x06, 0, 0, 0x80, 0x01}), t));  // DLC 6
    CHECK_FALSE(decodeDriveTpdo(frame(0x204, {0x37, 0x06, 0, 0, 0x80, 0x01, 9}), t));  // an RPDO id
    UNSIGNED_LONGS_EQUAL(0x60FF0020u, kDriveRpdoMap[1]);
    UNSIGNED_LONGS_EQUAL(0x60640020u, kDriveTpdoMap[1]);
}

TEST(CanFrames, EncoderAndIoTpdo) {
    checkBytes(encodeEncoderTpdo(0x12, 0x00ABCDEF), 0x192, {0xEF, 0xCD, 0xAB, 0x00});
    hal::LimitSnapshot s{};
    s.ujoint_mask = 0x0801;   // joints 0 and 11
    s.jack_low_mask = 0x04;   // jack 2 retracted
    s.jack_high_mask = 0x20;  // jack 5 extended
    s.estop = true;
    // Normally closed: 1 = loop closed. u-joints 0xF7FE; low ~0x04 = 0xFB (bits 6-7 1); high ~0x20|0x40, e-stop 0.
    checkBytes(encodeIoTpdo(0x20, s), 0x1A0, {0xFE, 0xF7, 0xFB, 0x5F});
    hal::LimitSnapshot d{};
    CHECK(decodeIoTpdo(frame(0x1A0, {0xFF, 0xFF, 0xFF, 0xFF}), d));
    d.valid = true;
    CHECK_FALSE(d.anyTripped());
    CHECK(decodeIoTpdo(frame(0x1A0, {0, 0, 0, 0}), d));  // every loop open: everything tripped
    UNSIGNED_LONGS_EQUAL(hal::kUJointAllMask, d.ujoint_mask);
    UNSIGNED_LONGS_EQUAL(hal::kJackAllMask, d.jack_low_mask);
    CHECK(d.estop);
}

TEST(CanFrames, StatuswordTableOfCia402) {
    CHECK(decodeStatusword(0x0000).state == hal::DriveState::NotReady);
    CHECK(decodeStatusword(0x0250).state == hal::DriveState::SwitchOnDisabled);
    CHECK(decodeStatusword(0x0231).state == hal::DriveState::ReadyToSwitchOn);
    CHECK(decodeStatusword(0x0233).state == hal::DriveState::SwitchedOn);
    CHECK(decodeStatusword(0x0637).state == hal::DriveState::OperationEnabled);
    CHECK(decodeStatusword(0x0217).state == hal::DriveState::QuickStopActive);
    CHECK(decodeStatusword(0x021F).fault_reaction);
    CHECK(decodeStatusword(0x0218).state == hal::DriveState::Fault);
    CHECK_FALSE(decodeStatusword(0x0003).valid);  // x0xx 0011 with bit 5 clear: undefined
    for (hal::DriveState s : {hal::DriveState::NotReady, hal::DriveState::SwitchOnDisabled, hal::DriveState::ReadyToSwitchOn,
                              hal::DriveState::SwitchedOn, hal::DriveState::OperationEnabled,
                              hal::DriveState::QuickStopActive, hal::DriveState::Fault})
        CHECK(decodeStatusword(statuswordFor(s)).state == s);
}

TEST(CanFrames, VelocityScaleRoundsAndSaturates) {
    const VelocityScale v{hal::mainEncoderScale().metres_per_count};
    const double mpc = v.metres_per_count;
    LONGS_EQUAL(87400, v.toWire(87400 * mpc));
    LONGS_EQUAL(-87400, v.toWire(-87400 * mpc));
    LONGS_EQUAL(1, v.toWire(0.5 * mpc));    // half away from zero
    LONGS_EQUAL(-1, v.toWire(-0.5 * mpc));
    LONGS_EQUAL(0, v.toWire(0.49 * mpc));
    LONGS_EQUAL(2147483647, v.toWire(1e6));
    LONGS_EQUAL(-2147483647 - 1, v.toWire(-1e6));
    LONGS_EQUAL(0, v.toWire(std::nan("")));
    DOUBLES_EQUAL(0.020, v.toMps(v.toWire(0.020)), 0.5 * mpc);
}

TEST_GROUP(CanLog) {};

TEST(CanLog, FormatsWhatCandumpWrites) {
    char buf[hal::kCanLogLineMax];
    hal::CanFrame f = frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
    std::size_t n = hal::formatCanLogLine(buf, sizeof buf, 1700000000123456789LL, "can0", f);
    STRCMP_EQUAL("(1700000000.123456) can0 123#DEADBEEF\n", buf);
    UNSIGNED_LONGS_EQUAL(std::strlen(buf), n);
    hal::formatCanLogLine(buf, sizeof buf, 5000, "vcan1", syncFrame());
    STRCMP_EQUAL("(0.000005) vcan1 080#\n", buf);
    f.id = 0x1ABCDEF0 | hal::CanFrame::kExtFlag;
    f.dlc = 1;
    hal::formatCanLogLine(buf, sizeof buf, 0, "can1", f);
    STRCMP_EQUAL("(0.000000) can1 1ABCDEF0#DE\n", buf);
    f.id = 0x701 | hal::CanFrame::kRtrFlag;
    hal::formatCanLogLine(buf, sizeof buf, 0, "can1", f);
    STRCMP_EQUAL("(0.000000) can1 701#R1\n", buf);
    f.id = hal::CanFrame::kErrFlag | hal::can_err::kBusOff;
    f.dlc = 8;
    f.data.fill(0);
    hal::formatCanLogLine(buf, sizeof buf, 0, "can0", f);
    STRCMP_EQUAL("(0.000000) can0 20000040#0000000000000000\n", buf);
    UNSIGNED_LONGS_EQUAL(0, hal::formatCanLogLine(buf, 10, 0, "can0", f));
}

TEST(CanLog, ParsesItsOwnLinesAndRejectsMalformedOnes) {
    hal::CanLogEntry e;
    const char* l = "(1436509052.249713) vcan0 044#2A366C2BBA\n";
    CHECK(hal::parseCanLogLine(l, std::strlen(l), e));
    LONGS_EQUAL(1436509052249713000LL, e.timestamp_ns);
    STRCMP_EQUAL("vcan0", e.iface);
    UNSIGNED_LONGS_EQUAL(0x044, e.frame.id);
    UNSIGNED_LONGS_EQUAL(5, e.frame.dlc);
    UNSIGNED_LONGS_EQUAL(0xBA, e.frame.data[4]);
    const char* x = "(1.000001) can0 12345678#01";
    CHECK(hal::parseCanLogLine(x, std::strlen(x), e));
    CHECK(e.frame.isExt());
    UNSIGNED_LONGS_EQUAL(0x12345678, e.frame.cobId());
    for (const char* bad : {"", "(1.00001) can0 123#00", "(1.000001) can0 1234#00", "(1.000001) can0 123#0",
                            "(1.000001) can0 123#000000000000000000", "(1.000001) can0 800#", "(1.000001)  123#",
                            "(1.000001) can0 12G#", "1.000001 can0 123#"}) {
        hal::CanLogEntry keep;
        keep.timestamp_ns = 42;
        CHECK_FALSE(hal::parseCanLogLine(bad, std::strlen(bad), keep));
        LONGS_EQUAL(42, keep.timestamp_ns);
    }
    char buf[hal::kCanLogLineMax];
    hal::CanFrame f = frame(0x5FF, {1, 2, 3, 4, 5, 6, 7, 8});
    hal::formatCanLogLine(buf, sizeof buf, 123456789012345000LL, "can1", f);
    CHECK(hal::parseCanLogLine(buf, std::strlen(buf), e));
    LONGS_EQUAL(123456789012345000LL, e.timestamp_ns);
    CHECK(e.frame.id == f.id && e.frame.dlc == 8 && e.frame.data == f.data);
}

TEST_GROUP(SimCanBus) {};

TEST(SimCanBus, DeliversToOthersWithTimestampsQueueFullAndBusOff) {
    sim::SimClock clock(0, 1000000000LL);
    sim::SimCanNetwork net("can0", clock);
    sim::SimCanBus* a = net.attach();
    sim::SimCanBus* b = net.attach();
    sim::SimCanBus* c = net.attach();
    clock.advance(7000);
    CHECK(a->send(syncFrame()) == hal::CanTx::Sent);
    hal::CanRxFrame rx;
    CHECK_FALSE(a->receive(rx));  // not to itself
    CHECK(b->receive(rx));
    LONGS_EQUAL(1000007000LL, rx.timestamp_ns);
    CHECK(c->receive(rx));
    a->failNextSends(1);
    CHECK(a->send(syncFrame()) == hal::CanTx::QueueFull);
    CHECK(a->send(syncFrame()) == hal::CanTx::Sent);
    UNSIGNED_LONGS_EQUAL(1, a->stats().tx_queue_full);
    a->injectErrorFrame(hal::can_err::kCtrl, hal::can_err::kCtrlTxPassive);
    CHECK(a->receive(rx));
    CHECK(rx.frame.isError());
    CHECK(a->state() == hal::CanBusState::ErrorPassive);
    a->injectErrorFrame(hal::can_err::kBusOff);
    CHECK(a->receive(rx));
    CHECK(a->state() == hal::CanBusState::BusOff);
    CHECK(a->send(syncFrame()) == hal::CanTx::Error);
    UNSIGNED_LONGS_EQUAL(1, a->stats().bus_off_events);
    hal::CanFilter flt{0x180, 0x780};
    CHECK(c->setFilters(&flt, 1));
    while (c->receive(rx)) {}
    (void)b->send(syncFrame());
    (void)b->send(encodeEncoderTpdo(0x11, 5));
    CHECK(c->receive(rx));
    UNSIGNED_LONGS_EQUAL(0x191, rx.frame.id);
    CHECK_FALSE(c->receive(rx));
}

TEST(SimCanBus, FrameLossIsSeededAndNearItsRate) {
    sim::SimClock clock;
    auto received = [&clock](double rate, std::uint64_t seed, std::uint64_t& lost, std::uint32_t& first_pattern) {
        sim::SimCanNetwork net("can1", clock);
        sim::SimCanBus* a = net.attach();
        sim::SimCanBus* b = net.attach();
        net.setLossRate(rate, seed);
        std::uint32_t got = 0;
        first_pattern = 0;
        hal::CanRxFrame rx;
        for (std::uint32_t k = 0; k < 10000; ++k) {
            (void)a->send(syncFrame());
            const bool arrived = b->receive(rx);
            if (arrived) ++got;
            if (k < 32 && arrived) first_pattern |= 1u << k;
        }
        lost = net.deliveriesLost();
        return got;
    };
    std::uint64_t lost = 0, lost2 = 0;
    std::uint32_t pat = 0, pat2 = 0, pat3 = 0;
    const std::uint32_t got = received(0.10, 42, lost, pat);
    UNSIGNED_LONGS_EQUAL(10000u - got, lost);
    CHECK(got > 8850u && got < 9150u);  // 9000 expected, binomial sd 30
    CHECK_EQUAL(got, received(0.10, 42, lost2, pat2));  // same seed: the same frames lost
    UNSIGNED_LONGS_EQUAL(pat, pat2);
    received(0.10, 43, lost2, pat3);
    CHECK(pat3 != pat);                                  // another seed: another pattern
    UNSIGNED_LONGS_EQUAL(10000u, received(0.0, 42, lost2, pat2));
    UNSIGNED_LONGS_EQUAL(0u, lost2);
    UNSIGNED_LONGS_EQUAL(0u, received(1.0, 42, lost2, pat2));
    UNSIGNED_LONGS_EQUAL(10000u, received(std::nan(""), 42, lost2, pat2));  // NaN rate: no loss
}

TEST(SimCanBus, BusOffEndpointNeitherSendsNorReceivesUntilRestarted) {
    sim::SimClock clock;
    sim::SimCanNetwork net("can0", clock);
    sim::SimCanBus* a = net.attach();
    sim::SimCanBus* b = net.attach();
    a->injectBusOff();
    CHECK(a->send(syncFrame()) == hal::CanTx::Error);   // off the bus at once
    CHECK(b->send(syncFrame()) == hal::CanTx::Sent);
    hal::CanRxFrame rx;
    CHECK(a->receive(rx));                               // only the error frame arrives
    CHECK(rx.frame.isError());
    CHECK(a->state() == hal::CanBusState::BusOff);
    CHECK_FALSE(a->receive(rx));
    UNSIGNED_LONGS_EQUAL(1u, a->stats().bus_off_events);
    a->restartBus();
    CHECK(a->receive(rx));
    CHECK(a->state() == hal::CanBusState::ErrorActive);
    CHECK(b->send(syncFrame()) == hal::CanTx::Sent);
    CHECK(a->receive(rx));
    CHECK_FALSE(rx.frame.isError());
    CHECK(a->send(syncFrame()) == hal::CanTx::Sent);
}

// The one-flag send and receive gates follow every state they stand for: bus-off read from an error
// frame or still pending, error passive (still sending), recovery, detaching, filters, failNextSends.
TEST(SimCanBus, GatesFollowBusOffErrorPassiveRecoveryDetachFiltersAndFailedSends) {
    sim::SimClock clock;
    sim::SimCanNetwork net("can0", clock);
    sim::SimCanBus lone;  // on no network: nothing to send on
    CHECK_FALSE(lone.sendOpen());
    CHECK(lone.send(syncFrame()) == hal::CanTx::Error);
    sim::SimCanBus* a = net.attach();
    sim::SimCanBus* b = net.attach();
    hal::CanRxFrame rx;
    CHECK(a->sendOpen() && a->receiveOpen());
    a->injectErrorFrame(hal::can_err::kCtrl, hal::can_err::kCtrlTxPassive);
    CHECK(a->receive(rx));
    CHECK(a->state() == hal::CanBusState::ErrorPassive);
    CHECK(a->sendOpen() && a->receiveOpen());  // error passive still sends and receives
    CHECK(a->send(syncFrame()) == hal::CanTx::Sent);
    CHECK(b->receive(rx));
    a->injectErrorFrame(hal::can_err::kBusOff);  // the kernel's report, read by receive()
    CHECK(a->sendOpen());                        // not yet read
    CHECK(a->receive(rx));
    CHECK_FALSE(a->sendOpen() || a->receiveOpen());
    CHECK(a->send(syncFrame()) == hal::CanTx::Error);
    CHECK(b->send(syncFrame()) == hal::CanTx::Sent);
    CHECK_FALSE(a->receive(rx));                 // a bus-off controller hears no data frame
    a->injectErrorFrame(hal::can_err::kRestarted);
    CHECK(a->receive(rx));
    CHECK(a->state() == hal::CanBusState::ErrorActive);
    CHECK(a->sendOpen() && a->receiveOpen());
    a->injectBusOff();                           // pending: closed at once
    CHECK_FALSE(a->sendOpen() || a->receiveOpen());
    a->restartBus();
    CHECK(a->receive(rx) && a->receive(rx));     // the bus-off and restart error frames
    CHECK(a->sendOpen() && a->receiveOpen());
    a->setDetached(true);
    CHECK_FALSE(a->sendOpen() || a->receiveOpen());
    CHECK(a->send(syncFrame()) == hal::CanTx::Error);
    a->setDetached(false);
    CHECK(a->sendOpen() && a->receiveOpen());
    a->failNextSends(2);
    CHECK_FALSE(a->sendOpen());
    CHECK(a->send(syncFrame()) == hal::CanTx::QueueFull);
    CHECK_FALSE(a->sendOpen());
    CHECK(a->send(syncFrame()) == hal::CanTx::QueueFull);
    CHECK(a->sendOpen());                        // the last refused send reopens it
    CHECK(a->send(syncFrame()) == hal::CanTx::Sent);
    UNSIGNED_LONGS_EQUAL(2u, a->stats().tx_queue_full);
    hal::CanFrame bad = syncFrame();
    bad.dlc = 9;
    CHECK(a->send(bad) == hal::CanTx::Error);    // an open gate still refuses a bad frame
    while (b->receive(rx)) {}
    const hal::CanFilter flt{0x180, 0x780};
    CHECK(b->setFilters(&flt, 1));
    CHECK_FALSE(b->receiveOpen());
    (void)a->send(syncFrame());
    CHECK_FALSE(b->receive(rx));                 // filtered out
    CHECK(b->setFilters(nullptr, 0));
    CHECK(b->receiveOpen());
    (void)a->send(syncFrame());
    CHECK(b->receive(rx));
}

TEST(CanFrames, U64IsLittleEndianBothWays) {
    std::uint8_t b[8];
    putU64(b, 0x0807060504030201ull);
    for (int i = 0; i < 8; ++i) UNSIGNED_LONGS_EQUAL(i + 1, b[i]);
    const std::uint8_t c[8] = {0xEF, 0xCD, 0xAB, 0x89, 0x67, 0x45, 0x23, 0x01};
    CHECK(getU64(c) == 0x0123456789ABCDEFull);
    CHECK(getU64(c) == (getU32(c) | static_cast<std::uint64_t>(getU32(c + 4)) << 32));
}
