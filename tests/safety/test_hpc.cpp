// Unit tests of safety::Hpc, the independent safety level: every envelope check at, just inside and
// just outside its threshold, the ACU watch (heartbeat, SYNC, PDOs), the stop outputs (STO frame, NMT
// Stop), the latch and its reset, and zero allocations per cycle. The HPC is fed the frames of the bus.
#include <algorithm>
#include "CppUTest/TestHarness.h"
#include "kinematics/mount.hpp"
#include "safety/hpc.hpp"
#include "tests/support/alloc_counter.hpp"

using safety::Hpc;
using safety::HpcCause;
using safety::HpcState;
namespace bus = safety::hpc_bus;

namespace {
constexpr std::int64_t kCycle = 5'000'000;

const kin::Geometry& geom() {
    static kin::Geometry g = [] {
        kin::Geometry x;
        (void)kin::buildGeometry(kin::kDefaultGeometry, x);  // the default geometry builds (kinematics tests)
        return x;
    }();
    return g;
}

hal::CanFrame frame(std::uint32_t cob, std::uint8_t dlc) {
    hal::CanFrame f;
    f.id = cob;
    f.dlc = dlc;
    return f;
}
void put32(hal::CanFrame& f, int at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

// The bus around the HPC: every input it reads, sent each cycle unless switched off.
struct Rig {
    safety::HpcLimits lim;
    safety::HpcScales sc;      // the encoders as built: the frames' counts
    safety::HpcNodes nodes;    // the node ids the frames come from
    Hpc hpc;
    std::int64_t now = 1'000'000'000;
    kin::Lengths aux{};           // m, what the aux encoders say
    kin::Lengths main_off{};      // m, main encoder minus aux
    std::array<double, 6> cmd{};  // m/s the ACU commands
    std::uint8_t io[4] = {0xFF, 0xFF, 0xFF, 0xFF};
    bool send_hb = true, send_sync = true, send_rpdo = true, send_aux = true, send_io = true, send_main = true;
    const Hpc::Output* out = nullptr;

    explicit Rig(const safety::HpcLimits& l = safety::HpcLimits()) : lim(l), hpc(geom(), l) { setMount(0, 60, 0); }
    // The HPC configured with its own scales and node ids; the frames from `frame_nodes`.
    Rig(const safety::HpcScales& hpc_sc, const safety::HpcNodes& hpc_nodes, const safety::HpcNodes& frame_nodes)
        : nodes(frame_nodes), hpc(geom(), safety::HpcLimits(), hpc_sc, hpc_nodes) {
        setMount(0, 60, 0);
    }
    void setMount(double az_deg, double el_deg, double hp_deg) {
        setPose(kin::poseFromMount(geom(), kin::MountAngles{az_deg * kin::kDeg, el_deg * kin::kDeg, hp_deg * kin::kDeg}));
    }
    void setPose(const kin::Pose& p) {
        kin::LegSet legs;
        kin::inverseKinematics(geom(), p, legs);
        aux = legs.length;
    }
    void feed() {
        if (send_hb) hpc.onFrame(1, [] { hal::CanFrame f = frame(0x77F, 1); f.data[0] = 5; return f; }(), now);
        if (send_rpdo)
            for (int i = 0; i < 6; ++i) {
                hal::CanFrame f = frame(0x200u + nodes.drive[static_cast<std::size_t>(i)], 7);
                put32(f, 2, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(cmd[i] / sc.main[i].metres_per_count))));
                hpc.onFrame(0, f, now);
            }
        if (send_sync) {
            hpc.onFrame(0, frame(0x080, 0), now);
            hpc.onFrame(1, frame(0x080, 0), now);
        }
        if (send_main)
            for (int i = 0; i < 6; ++i) {
                hal::CanFrame f = frame(0x180u + nodes.drive[static_cast<std::size_t>(i)], 7);
                f.data[0] = 0x37;
                put32(f, 2, static_cast<std::uint32_t>(sc.main[i].toCounts(aux[i] + main_off[i])));
                hpc.onFrame(0, f, now);
            }
        if (send_aux)
            for (int i = 0; i < 6; ++i) {
                hal::CanFrame f = frame(0x180u + nodes.aux[static_cast<std::size_t>(i)], 4);
                put32(f, 0, static_cast<std::uint32_t>(sc.aux[i].toCounts(aux[i])));
                hpc.onFrame(1, f, now);
            }
        if (send_io) {
            hal::CanFrame f = frame(0x180u + nodes.io, 4);
            for (int b = 0; b < 4; ++b) f.data[static_cast<std::size_t>(b)] = io[b];
            hpc.onFrame(1, f, now);
        }
    }
    const Hpc::Output& step() {
        now += kCycle;
        feed();
        out = &hpc.cycle(now);
        return *out;
    }
    // Two cycles: the speeds need history; the state reaches Clear.
    void settle() {
        for (int k = 0; k < 6; ++k) step();
    }
    bool present(HpcCause c) const { return (hpc.present() & safety::hpcCauseBit(c)) != 0; }
    bool latched(HpcCause c) const { return (hpc.latched() & safety::hpcCauseBit(c)) != 0; }
    // The frame of this cycle with this COB-ID on this bus, or nullptr.
    const hal::CanFrame* sent(int b, std::uint32_t cob) const {
        for (int k = 0; k < out->tx_count; ++k)
            if (out->tx[static_cast<std::size_t>(k)].bus == b && out->tx[static_cast<std::size_t>(k)].frame.cobId() == cob)
                return &out->tx[static_cast<std::size_t>(k)].frame;
        return nullptr;
    }
};

// A rig at a pose, settled (Clear), then stepped once more with a change applied: whether `c` tripped.
template <class F>
bool tripsAfter(HpcCause c, F change, const safety::HpcLimits& l = safety::HpcLimits()) {
    Rig r(l);
    r.settle();
    if (r.hpc.state() != HpcState::Clear) return false;
    change(r);
    r.step();
    return r.latched(c) && r.hpc.state() == HpcState::Tripped;
}
}  // namespace

TEST_GROUP(HpcStart) {};

TEST(HpcStart, WaitsWithTorqueOffUntilEveryInputIsHeardThenReleases) {
    Rig r;
    r.send_hb = false;  // the ACU not up yet
    for (int k = 0; k < 40; ++k) r.step();
    CHECK(r.hpc.state() == HpcState::Waiting);
    CHECK_EQUAL(0u, r.hpc.latched());
    const hal::CanFrame* sto = r.sent(1, bus::kCobSto);
    CHECK(sto != nullptr);
    CHECK_EQUAL(0, sto->data[0]);  // Safe Torque Off while waiting
    r.send_hb = true;
    r.step();
    CHECK(r.hpc.state() == HpcState::Clear);
    sto = r.sent(1, bus::kCobSto);
    CHECK(sto != nullptr);
    CHECK_EQUAL(bus::kStoRelease, sto->data[0]);
    const hal::CanFrame* st = r.sent(1, bus::kCobState);
    CHECK(st != nullptr);
    safety::HpcStatePdo s;
    CHECK(safety::decodeHpcState(*st, s));
    CHECK(s.state == HpcState::Clear);
    CHECK(s.envelopeClear());
    CHECK(s.sto_released);
    CHECK(s.acu_seen);
    DOUBLES_EQUAL(60.0, s.el_rad / kin::kDeg, 0.006);
    CHECK(r.sent(0, bus::kCobNmt) == nullptr);
}

TEST(HpcStart, HeartbeatEveryFiftyMilliseconds) {
    Rig r;
    int beats = 0;
    for (int k = 0; k < 100; ++k) {
        r.step();
        if (r.sent(1, bus::kCobHeartbeat)) ++beats;
    }
    CHECK_EQUAL(10, beats);  // 0.5 s
}

TEST(HpcStart, AStartOutsideTheEnvelopeTripsWithoutTheAcu) {
    Rig r;
    r.send_hb = false;
    r.setMount(0, 29.9, 0);
    r.step();
    CHECK(r.latched(HpcCause::Elevation));
    CHECK(r.hpc.state() == HpcState::Tripped);
}

TEST_GROUP(HpcEnvelope) {};

TEST(HpcEnvelope, LegLowEndAtTheToleranceOneCountEachSide) {
    safety::HpcLimits l;
    const hal::EncoderScale s = hal::auxEncoderScale();
    const double thr = l.leg_min_m - l.leg_tolerance_m;
    std::int64_t c = s.toCounts(thr);
    if (s.toMetres(c) < thr) ++c;  // the first count inside
    // Every leg the same length: the pose moves along the axis (stow); El stays 90 deg.
    auto at = [&](std::int64_t counts) {
        Rig r;
        r.aux.fill(s.toMetres(counts) + 0.0001);
        r.settle();
        r.aux.fill(s.toMetres(counts));
        r.step();
        return r.latched(HpcCause::LegLength);
    };
    CHECK_FALSE(at(c));
    CHECK(at(c - 1));
}

TEST(HpcEnvelope, LegHighEndJustInsideAndOutside) {
    Rig probe;
    probe.setMount(0, 90, 0);
    const double Lmax = *std::max_element(probe.aux.begin(), probe.aux.end());
    safety::HpcLimits in;
    in.leg_max_m = Lmax - in.leg_tolerance_m + 2e-6;  // the pose's longest leg 2 um inside
    safety::HpcLimits out = in;
    out.leg_max_m = Lmax - in.leg_tolerance_m - 2e-6;
    auto trips = [](const safety::HpcLimits& l) {
        Rig r(l);
        r.setMount(0, 90, 0);
        r.settle();
        return r.latched(HpcCause::LegLength);
    };
    CHECK_FALSE(trips(in));
    CHECK(trips(out));
}

TEST(HpcEnvelope, ElevationHalfAnArcsecondEachSideOfTheTolerance) {
    const double thr = 30.0 - 5.0 / 3600.0;
    CHECK_FALSE(tripsAfter(HpcCause::Elevation, [&](Rig& r) { r.setMount(0, thr + 0.5 / 3600.0, 0); }));
    CHECK(tripsAfter(HpcCause::Elevation, [&](Rig& r) { r.setMount(0, thr - 0.5 / 3600.0, 0); }));
}

TEST(HpcEnvelope, HexpolHalfAnArcsecondEachSideOfTheTolerance) {
    const double thr = 30.0 + 5.0 / 3600.0;
    CHECK_FALSE(tripsAfter(HpcCause::Hexpol, [&](Rig& r) { r.setMount(45, 60, -(thr - 0.5 / 3600.0)); }));
    CHECK(tripsAfter(HpcCause::Hexpol, [&](Rig& r) { r.setMount(45, 60, -(thr + 0.5 / 3600.0)); }));
    CHECK_FALSE(tripsAfter(HpcCause::Hexpol, [&](Rig& r) { r.setMount(45, 60, thr - 0.5 / 3600.0); }));
    CHECK(tripsAfter(HpcCause::Hexpol, [&](Rig& r) { r.setMount(45, 60, thr + 0.5 / 3600.0); }));
}

TEST(HpcEnvelope, UJointAtTheLimitOfThePose) {
    Rig probe;
    probe.setMount(120, 30.01, 30);
    probe.settle();
    const double u = probe.hpc.ujointMax();
    CHECK(u > 20 * kin::kDeg);
    safety::HpcLimits in;
    in.ujoint_max_rad = u - in.angle_tolerance_rad + 0.5 * kin::kArcsec;
    safety::HpcLimits out = in;
    out.ujoint_max_rad = u - in.angle_tolerance_rad - 0.5 * kin::kArcsec;
    auto pose = [](Rig& r) { r.setMount(120, 30.01, 30); };
    CHECK_FALSE(tripsAfter(HpcCause::UJoint, pose, in));
    CHECK(tripsAfter(HpcCause::UJoint, pose, out));
}

TEST(HpcEnvelope, LateralMoveOfTheRotationPointAtTenMillimetres) {
    // The pose at El 60 deg moved across its pointing axis (the legs no longer those of a mount).
    auto shifted = [](double d) {
        return [d](Rig& r) {
            kin::Pose p = kin::poseFromMount(geom(), kin::MountAngles{0, 60 * kin::kDeg, 0});
            const kin::Vec3 n = kin::pointingVector(geom(), p);
            kin::Vec3 across = n.cross(kin::Vec3(0, 0, 1)).normalized();
            p.t += d * across;
            r.setPose(p);
        };
    };
    // Moved in one cycle: the speed checks are switched off (10 mm in 5 ms is a runaway of its own).
    auto trips = [&](double d) {
        safety::HpcLimits l;
        l.jack_speed_max_mps = 1e9;
        l.platform_speed_max_rad_s = 1e9;
        Rig q(l);
        q.settle();
        shifted(d)(q);
        q.step();
        return q.latched(HpcCause::Lateral);
    };
    CHECK_FALSE(trips(0.0099));
    CHECK(trips(0.0101));
}

TEST_GROUP(HpcSpeed) {};

namespace {
// One jack moving at v for 8 cycles from El 60 deg: whether the jack speed check tripped.
bool jackRunaway(double v) {
    Rig r;
    r.settle();
    for (int k = 0; k < 8; ++k) {
        r.aux[2] += v * 0.005;
        r.step();
    }
    return r.latched(HpcCause::JackSpeed);
}
// The platform turning about the horizontal axis at w (deg/s) for 8 cycles, from El 60 deg.
bool platformTurn(double w_deg) {
    safety::HpcLimits l;
    l.jack_speed_max_mps = 1e9;  // this check alone
    Rig r(l);
    r.settle();
    double el = 60;
    for (int k = 0; k < 8; ++k) {
        el += w_deg * 0.005;
        r.setMount(0, el, 0);
        r.step();
    }
    return r.latched(HpcCause::PlatformSpeed);
}
}  // namespace

TEST(HpcSpeed, JackSpeedAroundTwentyFiveMillimetresPerSecond) {
    CHECK_FALSE(jackRunaway(0.0245));
    CHECK(jackRunaway(0.0255));
    CHECK(jackRunaway(-0.0255));
}

TEST(HpcSpeed, PlatformRateAroundOneAndAHalfDegreesPerSecond) {
    CHECK_FALSE(platformTurn(1.47));
    CHECK(platformTurn(1.53));
}

TEST(HpcSpeed, CommandedSpeedAboveTheDriveLimitTrips) {
    CHECK_FALSE(tripsAfter(HpcCause::CommandSpeed, [](Rig& r) { r.cmd[4] = 0.0209; }));
    CHECK(tripsAfter(HpcCause::CommandSpeed, [](Rig& r) { r.cmd[4] = 0.0211; }));
    CHECK(tripsAfter(HpcCause::CommandSpeed, [](Rig& r) { r.cmd[4] = -0.0211; }));
}

TEST(HpcSpeed, MainAndAuxAgreeWithinTwoMillimetres) {
    CHECK_FALSE(tripsAfter(HpcCause::MainAux, [](Rig& r) { r.main_off[3] = 0.002 - 2e-6; }));
    CHECK(tripsAfter(HpcCause::MainAux, [](Rig& r) { r.main_off[3] = 0.002 + 2e-6; }));
}

TEST(HpcSpeed, AStopThatWouldCrossTheElevationLimitTripsAMoveAwayDoesNot) {
    // At El 30.0005 deg (2" above the hard limit less its tolerance) lowering at 0.1 deg/s: the
    // stop (25 ms and 0.25 m/s^2 of brake) ends below it. Raising at the same rate passes.
    auto run = [](double rate_deg) {
        Rig r;
        double el = 30.0 - 5.0 / 3600 + 20.0 / 3600;
        r.setMount(0, el, 0);
        r.settle();
        for (int k = 0; k < 6; ++k) {
            el += rate_deg * 0.005;
            r.setMount(0, el, 0);
            r.step();
            if (r.latched(HpcCause::Elevation)) return false;  // the pose itself crossed: not this check
        }
        return r.latched(HpcCause::StopEnvelope);
    };
    CHECK(run(-0.1));
    CHECK_FALSE(run(+0.1));
    CHECK_FALSE(run(-0.001));  // 3.6"/s: the stop ends above the limit
}

TEST_GROUP(HpcAcu) {};

TEST(HpcAcu, HeartbeatTimeoutAtOneHundredTwentyFiveMilliseconds) {
    Rig r;
    r.settle();
    r.send_hb = false;
    for (int k = 0; k < 25; ++k) r.step();  // 125 ms since the last one
    CHECK_FALSE(r.latched(HpcCause::AcuHeartbeat));
    r.step();
    CHECK(r.latched(HpcCause::AcuHeartbeat));
    CHECK(r.hpc.firstTrip().cause == HpcCause::AcuHeartbeat);
}

TEST(HpcAcu, SyncAndRpdosStoppedWhileTheHeartbeatRunsTripAfterTwentyMilliseconds) {
    Rig r;
    r.settle();
    r.send_rpdo = false;
    for (int k = 0; k < 4; ++k) r.step();
    CHECK_FALSE(r.latched(HpcCause::AcuPdo));
    r.step();
    CHECK(r.latched(HpcCause::AcuPdo));
    Rig s;
    s.settle();
    s.send_sync = false;
    for (int k = 0; k < 4; ++k) s.step();
    CHECK_FALSE(s.latched(HpcCause::AcuSync));
    s.step();
    CHECK(s.latched(HpcCause::AcuSync));
}

TEST(HpcAcu, StaleAuxIoAndDriveFramesTrip) {
    CHECK(tripsAfter(HpcCause::AuxStale, [](Rig& r) { r.send_aux = false; r.step(); r.step(); r.step(); r.step(); }));
    CHECK(tripsAfter(HpcCause::IoStale, [](Rig& r) { r.send_io = false; r.step(); r.step(); r.step(); r.step(); }));
    CHECK(tripsAfter(HpcCause::DriveStale, [](Rig& r) { r.send_main = false; r.step(); r.step(); r.step(); r.step(); }));
    CHECK_FALSE(tripsAfter(HpcCause::AuxStale, [](Rig& r) { r.send_aux = false; r.step(); r.step(); r.step(); }));
}

TEST(HpcAcu, EStopAndEveryLimitSwitchTripWithTheirIndex) {
    CHECK(tripsAfter(HpcCause::EStop, [](Rig& r) { r.io[3] = 0x7F; }));
    const int sw[] = {0, 7, 8, 11, 12, 17, 18, 23};
    for (int s : sw) {
        Rig r;
        r.settle();
        const int b = s < 8 ? 0 : s < 12 ? 1 : s < 18 ? 2 : 3;
        const int bit = s < 8 ? s : s < 12 ? s - 8 : s < 18 ? s - 12 : s - 18;
        r.io[b] = static_cast<std::uint8_t>(r.io[b] & ~(1u << bit));
        r.step();
        CHECK(r.latched(HpcCause::LimitSwitch));
        CHECK_EQUAL(s, r.hpc.firstTrip().index);
    }
    CHECK_FALSE(tripsAfter(HpcCause::LimitSwitch, [](Rig& r) { r.io[1] = 0x0F; r.io[2] = 0x3F; }));  // unused bits
}

TEST_GROUP(HpcTrip) {};

TEST(HpcTrip, DropsStoSendsNmtStopAndStaysLatchedAfterTheCauseClears) {
    Rig r;
    r.settle();
    r.send_hb = false;
    for (int k = 0; k < 26; ++k) r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
    CHECK(r.out->nmt_stop_sent);
    const hal::CanFrame* nmt = r.sent(0, bus::kCobNmt);
    CHECK(nmt != nullptr);
    CHECK_EQUAL(2, nmt->dlc);
    CHECK_EQUAL(bus::kNmtStop, nmt->data[0]);
    CHECK_EQUAL(0, nmt->data[1]);
    CHECK_EQUAL(0, r.sent(1, bus::kCobSto)->data[0]);
    // Repeated every 50 ms while a drive still sends PDOs after the last one, not once they stop.
    int stops = 0;
    for (int k = 0; k < 20; ++k) stops += r.step().nmt_stop_sent ? 1 : 0;
    CHECK_EQUAL(2, stops);
    r.send_main = false;
    stops = 0;
    for (int k = 0; k < 40; ++k) stops += r.step().nmt_stop_sent ? 1 : 0;
    CHECK_EQUAL(0, stops);
    r.send_hb = true;
    r.send_main = true;
    for (int k = 0; k < 10; ++k) r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);  // the ACU is back: still latched
    CHECK_EQUAL(0, r.sent(1, bus::kCobSto)->data[0]);
}

TEST(HpcTrip, ResetRefusedWhileTheCausePersistsAcceptedAfter) {
    Rig r;
    r.settle();
    r.send_hb = false;
    for (int k = 0; k < 30; ++k) r.step();
    r.hpc.onFrame(1, safety::hpcResetRequest(false), r.now);
    r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
    safety::HpcStatePdo s;
    CHECK(safety::decodeHpcState(*r.sent(1, bus::kCobState), s));
    CHECK(s.reset_refused);
    CHECK_FALSE(s.resettable);
    CHECK(s.first_cause == HpcCause::AcuHeartbeat);
    r.send_hb = true;
    r.step();
    CHECK(safety::decodeHpcState(*r.sent(1, bus::kCobState), s));
    CHECK(s.resettable);
    hal::CanFrame bad = safety::hpcResetRequest(false);
    bad.data[1] = 0;  // not the key
    r.hpc.onFrame(1, bad, r.now);
    r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
    r.hpc.onFrame(1, safety::hpcResetRequest(false), r.now);
    r.step();
    CHECK(r.hpc.state() == HpcState::Clear);
    CHECK_EQUAL(bus::kStoRelease, r.sent(1, bus::kCobSto)->data[0]);
}

TEST(HpcTrip, PositionCauseNeedsTheOverrideThenRecoveryMayOnlyShrinkTheExcess) {
    Rig r;
    r.setMount(0, 30.2, 0);
    r.settle();
    r.setMount(0, 29.99, 0);
    r.settle();  // the jump's speeds out of the window
    CHECK(r.latched(HpcCause::Elevation));
    r.hpc.onFrame(1, safety::hpcResetRequest(false), r.now);
    r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
    r.hpc.onFrame(1, safety::hpcResetRequest(true), r.now);
    r.step();
    CHECK(r.hpc.state() == HpcState::Recovery);
    CHECK_EQUAL(bus::kStoRelease, r.sent(1, bus::kCobSto)->data[0]);
    // Upward (out of the excess): stays in Recovery, then Clear once inside.
    r.setMount(0, 29.995, 0);
    r.step();
    CHECK(r.hpc.state() == HpcState::Recovery);
    r.setMount(0, 30.0, 0);
    r.step();
    r.step();
    CHECK(r.hpc.state() == HpcState::Clear);
    // A second recovery that goes deeper trips again.
    Rig q;
    q.setMount(0, 30.2, 0);
    q.settle();
    q.setMount(0, 29.99, 0);
    q.settle();
    q.hpc.onFrame(1, safety::hpcResetRequest(true), q.now);
    q.step();
    CHECK(q.hpc.state() == HpcState::Recovery);
    q.setMount(0, 29.989, 0);
    q.step();
    CHECK(q.hpc.state() == HpcState::Tripped);
}

TEST(HpcTrip, TheAcusNmtCommandsDoNotResetTheHpc) {
    Rig r;
    r.settle();
    r.send_hb = false;
    for (int k = 0; k < 30; ++k) r.step();
    hal::CanFrame nmt = frame(0x000, 2);
    nmt.data[0] = 0x81;  // reset node, all nodes
    r.hpc.onFrame(0, nmt, r.now);
    r.hpc.onFrame(1, nmt, r.now);
    r.send_hb = true;
    r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
}

TEST(HpcTrip, StatePdoRoundTrip) {
    safety::HpcStatePdo a;
    a.state = HpcState::Tripped;
    a.first_cause = HpcCause::StopEnvelope;
    a.index = 3;
    a.resettable = true;
    a.el_rad = 30.25 * kin::kDeg;
    a.counter = 0xBEEF;
    safety::HpcStatePdo b;
    CHECK(safety::decodeHpcState(safety::encodeHpcState(a), b));
    CHECK(b.state == a.state);
    CHECK(b.first_cause == a.first_cause);
    CHECK_EQUAL(3, b.index);
    CHECK(b.resettable);
    CHECK_FALSE(b.sto_released);
    CHECK_FALSE(b.envelopeClear());
    DOUBLES_EQUAL(30.25, b.el_rad / kin::kDeg, 1e-9);
    CHECK_EQUAL(0xBEEF, b.counter);
    hal::CanFrame f = safety::encodeHpcState(a);
    f.data[1] = static_cast<std::uint8_t>(HpcCause::Count);
    CHECK_FALSE(safety::decodeHpcState(f, b));
    f = safety::encodeHpcState(a);
    f.dlc = 7;
    CHECK_FALSE(safety::decodeHpcState(f, b));
}

TEST_GROUP(HpcAlloc) {};

TEST(HpcAlloc, NoAllocationPerCycle) {
    Rig r;
    r.settle();
    testsupport::AllocationScope scope;
    double el = 60;
    for (int k = 0; k < 2000; ++k) {
        el += (k % 400 < 200 ? 1 : -1) * 0.5 * 0.005;
        r.setMount(0, el, 0);
        r.step();
        if (k == 1000) {
            r.send_hb = false;
        }
        if (k == 1100) r.send_hb = true;
        if (k == 1200) r.hpc.onFrame(1, safety::hpcResetRequest(false), r.now);
    }
    CHECK_EQUAL(0u, scope.count());
    CHECK(r.hpc.state() == HpcState::Clear);  // tripped at 1025, reset at 1200
}

// The configuration's node ids (docs/configuration.md: drive_nodes, encoder_nodes, io_node) are the
// ones the HPC hears and writes; the bus plan's are then someone else's frames.
TEST_GROUP(HpcConfigured) {};

namespace {
safety::HpcNodes otherNodes() {
    safety::HpcNodes n;
    for (std::size_t i = 0; i < 6; ++i) {
        n.drive[i] = static_cast<std::uint8_t>(0x0F - i);  // not in jack order: each jack by its own id
        n.aux[i] = static_cast<std::uint8_t>(0x41 + i);
    }
    n.io = 0x50;
    return n;
}
}  // namespace

TEST(HpcConfigured, TheConfiguredNodeIdsAreHeardAndTheStoGoesToTheConfiguredIoNode) {
    Rig r(safety::HpcScales(), otherNodes(), otherNodes());
    r.settle();
    CHECK(r.hpc.state() == HpcState::Clear);
    const hal::CanFrame* sto = r.sent(1, 0x250);
    CHECK(sto != nullptr);
    CHECK_EQUAL(bus::kStoRelease, sto->data[0]);
    CHECK(r.sent(1, bus::kCobSto) == nullptr);
    // Jack 4's drive (node 0x0C) reports 3 mm more than its aux encoder: named as jack 4.
    r.main_off[3] = 0.003;
    r.step();
    CHECK(r.hpc.state() == HpcState::Tripped);
    CHECK(r.hpc.firstTrip().cause == HpcCause::MainAux);
    LONGS_EQUAL(3, r.hpc.firstTrip().index);
}

TEST(HpcConfigured, FramesFromTheBusPlansIdsAreNotTheConfiguredNodes) {
    Rig r(safety::HpcScales(), otherNodes(), safety::HpcNodes());
    r.settle();
    CHECK(r.hpc.state() == HpcState::Waiting);
    CHECK(r.present(HpcCause::AuxStale));
    CHECK(r.present(HpcCause::IoStale));
    CHECK(r.present(HpcCause::DriveStale));
}

TEST(HpcConfigured, EachJacksAuxCalibrationIsTheConfiguredOne) {
    safety::HpcScales built;  // the encoders as built: jack 3's aux offset 1.5 mm from the nominal
    built.aux[2] = hal::auxEncoderScale(hal::kAuxNominalOffset_m + 0.0015);
    Rig calibrated{built, safety::HpcNodes(), safety::HpcNodes()};
    calibrated.sc = built;
    calibrated.settle();
    CHECK(calibrated.hpc.state() == HpcState::Clear);
    // The same frames through the nominal calibration: jack 3 reads 1.5 mm short, the main/aux
    // check (2 mm) still passes, the HPC's pose differs by the 1.5 mm; at 2.5 mm it trips.
    Rig nominal{safety::HpcScales(), safety::HpcNodes(), safety::HpcNodes()};
    nominal.sc = built;
    nominal.settle();
    CHECK(nominal.hpc.state() == HpcState::Clear);
    CHECK(std::fabs(nominal.hpc.angles().el - calibrated.hpc.angles().el) > 1.0 * kin::kArcsec);
    built.aux[2] = hal::auxEncoderScale(hal::kAuxNominalOffset_m + 0.0025);
    Rig off{safety::HpcScales(), safety::HpcNodes(), safety::HpcNodes()};
    off.sc = built;
    off.settle();
    CHECK(off.present(HpcCause::MainAux));
    CHECK(off.hpc.state() != HpcState::Clear);
}
