// The fault-injection campaign and the soak: see fault_campaign.hpp and docs/faults.md.
#include "host-sim/sim/fault_campaign.hpp"
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include "firmware/alloc_trap.hpp"
#include "host-sim/sim/sim_board.hpp"
#include "safety/types.hpp"

namespace sim {
namespace {

constexpr double kTick = fw::kTickS;
// Beyond the hard limits: legs (the stow rests on leg_min and the plant's retracted stop is 10 mm
// beyond) by more than the supervisor's documented leg tolerance (safety::Limits::leg_tolerance_m,
// 0.5 mm); angles by more than 0.01 arcsec (numerical zero).
constexpr double kExcTolMm = 0.5;
constexpr double kExcTolArcsec = 0.01;
constexpr std::uint32_t kAll = 0xFFFFFFFFu;

using safety::Cause;
using safety::causeBit;

// How far the true mount went beyond its hard limits: the legs' travel and the u-joint limit of the
// true geometry, the elevation and hexpol limits the mode manager enforces.
struct Excursion {
    double leg_min = 0, leg_max = 0, uj_max = 0, el_min = 0, hexpol_max = 0;  // m, rad
    double m = 0, rad = 0;
    Excursion() = default;
    explicit Excursion(const SimBoard& b)
        : leg_min(b.trueGeometry().leg_min), leg_max(b.trueGeometry().leg_max), uj_max(b.trueGeometry().ujoint_max),
          el_min(b.controller().modes().limits().el_min), hexpol_max(b.controller().modes().limits().hexpol_max) {}
    void add(const Truth& t) {
        for (double L : t.length) {
            if (!std::isfinite(L)) { m = 1e9; continue; }
            m = std::max(m, std::max(leg_min - L, L - leg_max));
        }
        rad = std::max(rad, el_min - t.angles.el);
        rad = std::max(rad, std::fabs(t.angles.hexpol) - hexpol_max);
        rad = std::max(rad, t.ujoint_max - uj_max);
    }
    double mm() const { return m > 0 ? m * 1e3 : 0.0; }
    double arcsec() const { return rad > 0 ? rad / kin::kArcsec : 0.0; }
};

// One stepped board with the bookkeeping every row and the soak need.
struct Rig {
    std::unique_ptr<SimBoard> board;
    Excursion exc;
    std::uint64_t dropped0 = 0;
    bool nan_setpoint = false;
    void step() {
        board->step();
        exc.add(board->truth());
        fw::TelemetryRing& ring = board->controller().telemetry();
        fw::TelemetryRecord rec;
        while (ring.pop(rec)) {}
        const fw::ServoState& st = board->controller().servo().state();
        for (double v : st.command) if (!std::isfinite(v)) nan_setpoint = true;
    }
    std::uint64_t lost() { return board->controller().telemetry().dropped() - dropped0; }
    bool still() const {
        for (double v : board->truth().speed) if (std::fabs(v) > 1e-5) return false;
        return true;
    }
};

// Stowed: mode Stow, every jack still and within 1 mm of the stow length (2.8 m). ModeManager::moving()
// is not used: see docs/faults.md (the stow path never reports arrival while the leg margin holds it).
bool atStow(Rig& r) {
    if (r.board->controller().modes().mode() != fw::Mode::Stow || !r.still()) return false;
    const double stow = r.board->trueGeometry().stow_length;
    for (double L : r.board->truth().length) if (std::fabs(L - stow) > 0.001) return false;
    return true;
}

enum class Moment { Slew, Tracking, NearLimit };
const char* momentName(Moment m) {
    switch (m) {
        case Moment::Slew: return "slew";
        case Moment::Tracking: return "tracking";
        case Moment::NearLimit: return "near El limit";
    }
    return "?";
}

fw::Command preset(double az, double el, double hp) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az; c.el = el; c.hexpol = hp;
    return c;
}

// Builds and initialises a board, brings it to the moment. pre_init: faults present at power-up.
bool prepare(Rig& r, Moment m, bool canopen, std::string& note,
             const std::function<void(SimBoard&)>& pre_init = nullptr, bool hpc = false) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = canopen;
    cfg.hpc = canopen && hpc;  // the rows of the ACU's own supervisor run without the HPC (docs/faults.md)
    cfg.start_stowed = (m == Moment::Slew);
    r.board = std::make_unique<SimBoard>(cfg);
    r.exc = Excursion(*r.board);
    if (pre_init) pre_init(*r.board);
    if (!r.board->init()) { note = "init failed"; return false; }
    fw::Controller& c = r.board->controller();
    if (m == Moment::Slew) {
        fw::CommandResult res = c.execute(preset(0.3, 60 * kin::kDeg, 0.0));
        if (res != fw::CommandResult::Ok) { note = std::string("preset refused: ") + fw::commandResultText(res); return false; }
        for (int i = 0; i < 400; ++i) r.step();  // 2 s into the slew
    } else if (m == Moment::Tracking) {
        fw::Command t;
        t.kind = fw::Command::Kind::TrackAzEl;
        t.az = 0.2; t.el = 80 * kin::kDeg;
        for (int i = 0; i < 250; ++i) r.step();  // UTC and the apparent place (1 Hz task)
        fw::CommandResult res = c.execute(t);
        if (res != fw::CommandResult::Ok) { note = std::string("track refused: ") + fw::commandResultText(res); return false; }
        int n = 0;
        while ((c.modes().joining() || n < 200) && n < 40000) { r.step(); ++n; }
        for (int i = 0; i < 200; ++i) r.step();
    } else {
        fw::CommandResult res = c.execute(preset(0.0, 30.6 * kin::kDeg, 0.0));
        if (res != fw::CommandResult::Ok) { note = std::string("preset refused: ") + fw::commandResultText(res); return false; }
        int n = 0;
        while ((c.modes().moving() || n < 200) && n < 60000) { r.step(); ++n; }
        for (int i = 0; i < 100; ++i) r.step();
    }
    if (c.safetyOutput().latched != 0) { note = std::string("fault before injection: ") + safety::causeName(c.safetyOutput().first_cause); return false; }
    r.dropped0 = c.telemetry().dropped();
    r.exc = Excursion(*r.board);
    return true;
}

enum class End { Still, Stowed, Continues };

struct FaultSpec {
    std::string name;
    bool canopen = false;
    std::string not_injectable;          // non-empty: NOT INJECTABLE, why
    std::uint32_t causes = 0;            // accepted first causes (latched) or warnings (active)
    bool warning = false;                // the expected condition is a warning (not latched)
    double limit_ms = 10;                // documented detection time (+ the sampling tick)
    End end = End::Still;
    double window_s = 3.0;
    std::function<void(Rig&, std::uint64_t seed)> inject;   // after prepare
    std::function<void(SimBoard&)> pre_init;                // power-up faults
    bool flood = false;
    bool stuck = false;                  // detection limit from the true motion after injection
    std::function<void(Rig&, int k)> during;  // called before every step of the window
    double ramp_limit_ms = -1;           // drift faults: the time the drift reaches the threshold
    std::uint32_t also_ok = 0;           // first causes accepted when an expected cause latched in the same tick
    std::function<std::string(Rig&)> check;  // extra criterion at the end of the window: "" or why it failed
    // ACU rows: the CANopen board with the HPC; detected when the HPC latches one of hpc_causes
    // (0: the ACU's supervisor's causes as above).
    bool hpc = false;
    std::uint32_t hpc_causes = 0;
};

std::int64_t countsFor(double metres, bool aux) {
    const hal::EncoderScale s = aux ? hal::auxEncoderScale() : hal::mainEncoderScale();
    return static_cast<std::int64_t>(std::llround(metres / s.metres_per_count));
}

std::string fmt(const char* f, double v) { char b[64]; std::snprintf(b, sizeof b, f, v); return b; }

std::string reactionOf(const safety::Output& o, const fw::Controller& c) {
    std::string s = safety::stateName(o.state);
    if (o.quick_stop) s += ", quick stop";
    else if (o.veto) s += ", veto";
    if (o.stow_request) s += ", stow";
    if (o.unstow_inhibit) s += ", unstow inhibit";
    s += std::string(", mode ") + fw::modeName(c.modes().mode());
    return s;
}

std::string causesText(std::uint32_t mask) {
    std::string s;
    for (int i = 1; i < safety::kCauseCount; ++i)
        if (mask & (1u << i)) { if (!s.empty()) s += "|"; s += safety::causeName(static_cast<Cause>(i)); }
    return s.empty() ? "none" : s;
}

FaultRow runRow(const FaultSpec& f, Moment m, std::uint64_t seed) {
    FaultRow row;
    row.fault = f.name;
    row.moment = f.pre_init ? "power-up" : momentName(m);
    row.limit_ms = f.limit_ms;
    if (!f.not_injectable.empty()) {
        row.injectable = false;
        row.reason = f.not_injectable;
        row.pass = false;
        row.why = "NOT INJECTABLE";
        return row;
    }
    Rig r;
    std::string note;
    if (!prepare(r, f.pre_init ? Moment::Slew : m, f.canopen, note, f.pre_init, f.hpc)) {
        if (!f.pre_init) { row.pass = false; row.why = "setup: " + note; return row; }
        row.reaction = note;  // power-up: init may refuse
    }
    fw::Controller& c = r.board->controller();
    kin::Lengths L0 = r.board->truth().length;
    if (f.pre_init) {
        // The operator tries to move off the bad power-up.
        (void)c.execute(preset(0.3, 60 * kin::kDeg, 0.0));  // a setpoint for the fault: its acceptance is not what the campaign measures
    } else if (f.inject) {
        f.inject(r, seed);
    }
    const int window = static_cast<int>(f.window_s / kTick);
    double moved_1mm_ms = -1;
    std::uint32_t flood_rejected = 0, flood_sent = 0;
    SplitMix64 rng(seed ^ 0xF100D);
    int first_latch_k = -1, det_k = -1;
    for (int k = 1; k <= window; ++k) {
        if (f.flood && k <= 200) {
            for (int j = 0; j < 50; ++j) {
                fw::Command cmd = preset(0.3 + 0.001 * static_cast<double>(rng.symmetric(100)),
                                         (60 + 0.01 * static_cast<double>(rng.symmetric(1000))) * kin::kDeg, 0.0);
                if (j % 5 == 1) cmd.el = std::numeric_limits<double>::quiet_NaN();
                if (j % 5 == 2) cmd.el = 10 * kin::kDeg;
                ++flood_sent;
                if (!c.submit(cmd)) ++flood_rejected;
            }
        }
        if (f.during) f.during(r, k);
        r.step();
        if (moved_1mm_ms < 0)
            for (int i = 0; i < 6; ++i)
                if (std::fabs(r.board->truth().length[i] - L0[i]) > 0.001) moved_1mm_ms = k * kTick * 1e3;
        const safety::Output& o = c.safetyOutput();
        if (f.hpc_causes) {
            const safety::Hpc& h = r.board->canopen()->hpc()->hpc();
            if (row.detected_ms < 0 && (h.latched() & f.hpc_causes)) {
                row.detected_ms = k * kTick * 1e3;
                row.cause = std::string("HPC ") + safety::hpcCauseName(h.firstTrip().cause);
            }
            continue;
        }
        const std::uint32_t seen = f.warning ? o.active : o.latched;
        if (first_latch_k < 0 && o.latched != 0) first_latch_k = k;
        if (det_k < 0 && (seen & (f.causes ? f.causes : kAll))) det_k = k;
        if (row.detected_ms < 0 && (seen & (f.causes ? f.causes : kAll))) {
            row.detected_ms = k * kTick * 1e3;
            row.cause = f.warning ? causesText(o.active & f.causes) : safety::causeName(o.first_cause);
        }
        if (f.end == End::Stowed && k > 400 && atStow(r)) break;
    }
    const safety::Output& o = c.safetyOutput();
    if (row.reaction.empty()) row.reaction = reactionOf(o, c);
    else row.reaction += "; " + reactionOf(o, c);
    if (f.flood) row.reaction += ", flood " + std::to_string(flood_sent) + " sent " + std::to_string(flood_rejected) + " queue-full";
    if (SimCanopenLink* link = r.board->canopen())
        if (link->deliveriesLost() > 0) row.reaction += ", " + std::to_string(link->deliveriesLost()) + " frame deliveries lost";
    row.excursion_mm = r.exc.mm();
    row.excursion_arcsec = r.exc.arcsec();
    row.telemetry_lost = r.lost();
    const bool still = r.still();
    const bool stowed = atStow(r);
    row.end = stowed ? "stowed" : (still ? "still" : "moving");
    // Criteria.
    std::string why;
    if (f.stuck) {
        // A stuck encoder is only visible once the jack has moved 1 mm from where it stuck.
        if (moved_1mm_ms >= 0) row.limit_ms = moved_1mm_ms + f.limit_ms;
        else if (row.detected_ms < 0) { row.limit_ms = -1; }
    }
    if (f.ramp_limit_ms >= 0) row.limit_ms = f.ramp_limit_ms;
    if (f.hpc_causes) {
        const safety::Hpc& h = r.board->canopen()->hpc()->hpc();
        row.reaction = std::string("HPC ") + safety::hpcStateName(h.state()) + ", STO " +
                       (r.board->canopen()->hpc()->firstStoDropNs() >= 0 ? "off" : "on") + ", NMT Stop x" +
                       std::to_string(r.board->canopen()->hpc()->nmtStopsSent()) + "; ACU " + row.reaction;
        if (row.detected_ms < 0) why += "not detected; ";
        else if (row.detected_ms > row.limit_ms + 1e-9) why += "late; ";
        if (row.detected_ms >= 0 && !(safety::hpcCauseBit(h.firstTrip().cause) & f.hpc_causes))
            why += std::string("first HPC cause ") + safety::hpcCauseName(h.firstTrip().cause) + "; ";
    } else if (f.flood) {
        if (o.latched != 0) why += "fault latched by a flood; ";
        if (flood_rejected == 0) why += "queue never full; ";
        if (c.execute(fw::Command{}) != fw::CommandResult::Ok) why += "Stop refused after the flood; ";
    } else if (row.limit_ms >= 0) {
        if (row.detected_ms < 0) why += "not detected; ";
        else if (row.detected_ms > row.limit_ms + 1e-9) why += "late; ";
        if (!f.warning && row.detected_ms >= 0 && f.causes && !(causeBit(o.first_cause) & (f.causes | f.also_ok)))
            why += std::string("first cause ") + safety::causeName(o.first_cause) + " not " + causesText(f.causes) + "; ";
        if (!f.warning && (causeBit(o.first_cause) & f.also_ok) && det_k != first_latch_k)
            why += "expected cause not in the first cause's tick; ";
    }
    if (f.warning && o.latched != 0) why += std::string("unexpected latch ") + safety::causeName(o.first_cause) + "; ";
    if (row.cause.empty()) row.cause = o.latched ? safety::causeName(o.first_cause) : "none";
    if (!f.hpc_causes && f.hpc && r.board->canopen()->hpc()->hpc().latched())  // the ACU detected it; the HPC too?
        row.reaction += std::string(", HPC ") + safety::hpcCauseName(r.board->canopen()->hpc()->hpc().firstTrip().cause);
    if (row.excursion_mm > kExcTolMm || row.excursion_arcsec > kExcTolArcsec) why += "hard limit crossed; ";
    if (r.nan_setpoint) why += "NaN setpoint; ";
    if (f.end == End::Still && !still) why += "not still; ";
    if (f.end == End::Stowed && !stowed) why += "not stowed; ";
    if (f.check) why += f.check(r);
    row.why = why;
    row.pass = why.empty();
    return row;
}

// The ACU itself fails (docs/faults.md, "ACU rows"): the HPC must stop the mount on its own, and
// when the HPC fails the ACU must stop and refuse to move.
void acuRows(std::vector<FaultSpec>& v) {
    using safety::HpcCause;
    using safety::hpcCauseBit;
    const std::uint32_t acu_gone = hpcCauseBit(HpcCause::AcuSync) | hpcCauseBit(HpcCause::AcuPdo) |
                                   hpcCauseBit(HpcCause::AcuHeartbeat) | hpcCauseBit(HpcCause::AuxStale) |
                                   hpcCauseBit(HpcCause::DriveStale) | hpcCauseBit(HpcCause::IoStale);
    const std::uint32_t runaway = hpcCauseBit(HpcCause::StopEnvelope) | hpcCauseBit(HpcCause::Lateral) |
                                  hpcCauseBit(HpcCause::JackSpeed) | hpcCauseBit(HpcCause::PlatformSpeed) |
                                  hpcCauseBit(HpcCause::LegLength) | hpcCauseBit(HpcCause::Elevation) |
                                  hpcCauseBit(HpcCause::UJoint) | hpcCauseBit(HpcCause::Hexpol);
    auto base = [](const char* name) {
        FaultSpec f;
        f.name = name;
        f.canopen = true;
        f.hpc = true;
        return f;
    };
    // Frozen (SIGSTOP) and killed: its SYNC stops, so the nodes' synchronous PDOs stop; the HPC sees
    // its SYNC older than 20 ms (4 periods) at the 5th cycle after the last one.
    { FaultSpec f = base("ACU frozen (SIGSTOP)"); f.hpc_causes = acu_gone; f.limit_ms = 30;
      f.inject = [](Rig& r, std::uint64_t) { r.board->setAcuFailure(SimBoard::AcuFailure::Frozen); }; v.push_back(f); }
    { FaultSpec f = base("ACU killed (SIGKILL)"); f.hpc_causes = acu_gone; f.limit_ms = 30;
      f.inject = [](Rig& r, std::uint64_t) { r.board->setAcuFailure(SimBoard::AcuFailure::Killed); }; v.push_back(f); }
    { FaultSpec f = base("ACU heartbeat on, SYNC/PDOs stop"); f.hpc_causes = acu_gone; f.limit_ms = 30;
      f.inject = [](Rig& r, std::uint64_t) { r.board->setAcuFailure(SimBoard::AcuFailure::LoopStopped); }; v.push_back(f); }
    // Runaway: a servo bug after the ACU's supervisor; the ACU's RPDO carries it, its own checks see
    // what it meant to send. Window 120 s: a runaway away from every limit runs until one is near.
    // The HPC fails: the I/O node's watchdog drops STO 20 ms after its last frame (the drives fault:
    // torque off, brakes), and the ACU's supervisor latches Hpc when its state PDO is older than 20 ms.
    // Then the ACU must refuse to move: a RESET is refused while the HPC is silent, a Preset refused.
    { FaultSpec f = base("ACU side: HPC killed"); f.limit_ms = 35;
      f.causes = causeBit(Cause::Hpc) | causeBit(Cause::DriveFault);
      f.inject = [](Rig& r, std::uint64_t) { r.board->canopen()->hpc()->setDead(true); };
      f.check = [](Rig& r) -> std::string {
          fw::Controller& c = r.board->controller();
          std::string why;
          if (!(c.safetyOutput().latched & causeBit(Cause::Hpc))) why += "Hpc not latched; ";
          fw::Command reset;
          reset.kind = fw::Command::Kind::Reset;
          (void)c.execute(reset);  // judged at the next safety task: the outcome is checked below
          const kin::Lengths L0 = r.board->truth().length;
          const fw::CommandResult pr = c.execute(preset(0.5, 70 * kin::kDeg, 0.0));
          for (int k = 0; k < 200; ++k) r.step();
          if (c.safetyOutput().latched == 0) why += "reset accepted without the HPC; ";
          if (pr == fw::CommandResult::Ok) why += "Preset accepted; ";
          for (int i = 0; i < 6; ++i)
              if (std::fabs(r.board->truth().length[i] - L0[i]) > 1e-5) { why += "moved after the HPC died; "; break; }
          return why;
      };
      v.push_back(f); }
    { FaultSpec f = base("ACU runaway: jack 2 full speed out"); f.hpc_causes = runaway; f.limit_ms = 120000; f.window_s = 120;
      f.inject = [](Rig& r, std::uint64_t) { r.board->setRunaway(2, RunawayDrive::Bug::Full); }; v.push_back(f); }
    { FaultSpec f = base("ACU runaway: wrong sign, every jack"); f.hpc_causes = runaway; f.limit_ms = 120000; f.window_s = 120;
      f.inject = [](Rig& r, std::uint64_t) { r.board->setRunaway(-1, RunawayDrive::Bug::WrongSign); }; v.push_back(f); }
}

std::vector<FaultSpec> specs() {
    std::vector<FaultSpec> v;
    // Servo overruns: every read of the deterministic CPU timer costs 1.2 ms, so every task run measures
    // 1.2 ms (the servo's budget is 1 ms) on every tick from the injection on.
    { FaultSpec f; f.name = "servo overruns (1.2 ms per run)"; f.causes = causeBit(Cause::Watchdog);
      f.limit_ms = 15;  // the tick of the 3rd consecutive overrun (safety::Limits::overrun_max)
      f.inject = [](Rig& r, std::uint64_t) { r.board->simCpu().setCostPerReadNs(1'200'000); };
      f.check = [](Rig& r) -> std::string {
          fw::Scheduler& s = r.board->controller().scheduler();
          const int servo = s.findTask("servo");
          return s.taskStats(static_cast<std::size_t>(servo)).consecutive_overruns >= 3 ? "" : "servo did not overrun; ";
      };
      v.push_back(f); }
    // Frame loss: every delivery of a frame to an endpoint (the master's, the nodes') on both buses is
    // lost with this probability. 0.1 % must be ridden through (isolated losses are what the adapters'
    // stale-cycle counts tolerate); 10 % must stop the mount with a named CAN cause (docs/faults.md).
    { FaultSpec f; f.name = "CAN frame loss 0.1 %"; f.canopen = true; f.warning = true; f.end = End::Continues;
      f.limit_ms = -1; f.causes = 0;
      f.inject = [](Rig& r, std::uint64_t s) { r.board->canopen()->setFrameLoss(0.001, s); };
      f.check = [](Rig& r) -> std::string {
          return r.board->canopen()->deliveriesLost() > 0 ? "" : "no frame lost; ";
      };
      v.push_back(f); }
    { FaultSpec f; f.name = "CAN frame loss 10 %"; f.canopen = true;
      f.causes = causeBit(Cause::MainInvalid) | causeBit(Cause::AuxInvalid) | causeBit(Cause::PdoTimeout) |
                 causeBit(Cause::Heartbeat) | causeBit(Cause::DriveFault) | causeBit(Cause::LimitIoLost) |
                 causeBit(Cause::Emcy);
      // Random: a drive's main encoder reads invalid once 3 TPDOs in a row are missed, a node is lost
      // after 2 heartbeats in a row. Measured over 240 rows (docs/faults.md): median 145 ms, max 1005 ms.
      f.limit_ms = 2000;
      f.inject = [](Rig& r, std::uint64_t s) { r.board->canopen()->setFrameLoss(0.10, s); };
      v.push_back(f); }
    // Bus-off of the controller's CAN controller (the error frame SocketCAN reports): the master loses
    // every node of that bus. can0: the drives cannot be commanded; they stop on their own when the
    // master heartbeat times out (0x1016 125 ms, 0x6007 = quick stop).
    for (int bus = 0; bus < 2; ++bus) {
        FaultSpec f;
        f.canopen = true;
        f.limit_ms = 10;
        f.name = bus == 0 ? "CAN bus-off can0 (controller)" : "CAN bus-off can1 (controller)";
        f.causes = bus == 0 ? causeBit(Cause::DriveFault) | causeBit(Cause::Heartbeat) | causeBit(Cause::MainInvalid)
                            : causeBit(Cause::LimitIoLost) | causeBit(Cause::AuxInvalid) | causeBit(Cause::Heartbeat);
        f.inject = [bus](Rig& r, std::uint64_t) { r.board->canopen()->masterEndpoint(bus).injectBusOff(); };
        f.check = [bus](Rig& r) -> std::string {
            fw::canopen::Master& m = bus == 0 ? r.board->canopen()->network().master0() : r.board->canopen()->network().master1();
            for (std::size_t i = 0; i < m.nodeCount(); ++i)
                if (!m.node(i).lost) return "master did not report node " + std::to_string(m.nodeConfig(i).id) + " lost; ";
            return "";
        };
        v.push_back(f);
    }
    for (int which = 0; which < 3; ++which) {
        FaultSpec f;
        f.canopen = true;
        f.limit_ms = 155;  // three heartbeat periods of 50 ms + one tick
        if (which == 0) {
            f.name = "heartbeat stop: aux encoder node 0";
            f.causes = causeBit(Cause::Heartbeat) | causeBit(Cause::PdoTimeout) | causeBit(Cause::AuxInvalid);
            f.inject = [](Rig& r, std::uint64_t) { r.board->canopen()->nodes().encoder(0).setSilent(true); };
        } else if (which == 1) {
            f.name = "heartbeat stop: drive node 2";
            f.causes = causeBit(Cause::Heartbeat) | causeBit(Cause::PdoTimeout) | causeBit(Cause::DriveFault) |
                       causeBit(Cause::MainInvalid);
            f.inject = [](Rig& r, std::uint64_t) { r.board->canopen()->nodes().drive(2).setSilent(true); };
        } else {
            f.name = "heartbeat stop: I/O node";
            f.causes = causeBit(Cause::Heartbeat) | causeBit(Cause::PdoTimeout) | causeBit(Cause::LimitIoLost);
            f.inject = [](Rig& r, std::uint64_t) { r.board->canopen()->nodes().io().setSilent(true); };
        }
        v.push_back(f);
    }
    { FaultSpec f; f.name = "drive fault (jack 2)"; f.causes = causeBit(Cause::DriveFault);
      f.inject = [](Rig& r, std::uint64_t) { r.board->drive(2).injectFault(0x2310); }; v.push_back(f); }
    { FaultSpec f; f.name = "main encoder stuck (jack 1)"; f.stuck = true;
      f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.inject = [](Rig& r, std::uint64_t) { r.board->mainEncoder(1).setStuck(true); }; v.push_back(f); }
    { FaultSpec f; f.name = "main encoder jump +5 mm (jack 4)";
      f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.inject = [](Rig& r, std::uint64_t) { r.board->mainEncoder(4).setBiasCounts(countsFor(0.005, false)); }; v.push_back(f); }
    { FaultSpec f; f.name = "main encoder noise +-3 mm (jack 0)"; f.limit_ms = 30;
      f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.inject = [](Rig& r, std::uint64_t s) { r.board->mainEncoder(0).setNoise(countsFor(0.003, false), s); }; v.push_back(f); }
    { FaultSpec f; f.name = "aux encoder drifts 2 mm/s (jack 3)";
      f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.ramp_limit_ms = 500 + 10;  // 1 mm after 0.5 s, + the sampling tick
      f.during = [](Rig& r, int k) { r.board->aux(3).setBiasCounts(countsFor(0.002 * k * kTick, true)); }; v.push_back(f); }
    { FaultSpec f; f.name = "aux encoder jumps +2 mm (jack 3)";
      // A 2 mm step in one tick is also a 400 mm/s aux speed: SpeedMeasured latches in the same tick
      // (and is logged first); accepted only together with MainAuxJack (checked below).
      f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.also_ok = causeBit(Cause::SpeedMeasured);
      f.inject = [](Rig& r, std::uint64_t) { r.board->aux(3).setBiasCounts(countsFor(0.002, true)); }; v.push_back(f); }
    { FaultSpec f; f.name = "limit switch opens (u-joint 5)"; f.limit_ms = 5; f.causes = causeBit(Cause::LimitSwitch);
      f.inject = [](Rig& r, std::uint64_t) { hal::LimitSnapshot s; s.ujoint_mask = 1u << 5; r.board->limits().forceTripped(s); };
      v.push_back(f); }
    { FaultSpec f; f.name = "ambient sensor open (NaN)"; f.warning = true; f.end = End::Continues; f.limit_ms = 10;
      f.causes = causeBit(Cause::AmbientSensor);
      f.inject = [](Rig& r, std::uint64_t) { r.board->temperatures().setAmbient(std::numeric_limits<double>::quiet_NaN()); };
      v.push_back(f); }
    { FaultSpec f; f.name = "jack temperature sensor open (NaN)"; f.warning = true; f.end = End::Continues; f.limit_ms = -1;
      f.causes = 0;
      f.inject = [](Rig& r, std::uint64_t) { (void)r.board->temperatures().setJack(1, 0, std::numeric_limits<double>::quiet_NaN()); };  // NaN is the injected fault
      v.push_back(f); }
    { FaultSpec f; f.name = "wind gust 35 m/s"; f.warning = true; f.end = End::Stowed; f.window_s = 400; f.limit_ms = 10;
      f.causes = causeBit(Cause::WindHigh);
      f.inject = [](Rig& r, std::uint64_t) { r.board->weather().setWind(35.0, 1.0); }; v.push_back(f); }
    { FaultSpec f; f.name = "command flood (50/tick for 1 s)"; f.flood = true; f.end = End::Continues; f.limit_ms = -1;
      v.push_back(f); }
    acuRows(v);
    { FaultSpec f; f.name = "power-up, aux 2 off by 5 mm"; f.causes = causeBit(Cause::MainAuxJack) | causeBit(Cause::MainAuxPointing);
      f.limit_ms = 10;
      f.pre_init = [](SimBoard& b) { b.aux(2).setBiasCounts(countsFor(0.005, true)); }; v.push_back(f); }
    return v;
}

// The supervisor's verdict on a reset as it would be now (reset() is not re-run: judged from the output).
safety::ResetResult lastReset(const fw::Controller& c) {
    const safety::Output& o = c.safetyOutput();
    if (o.latched == 0) return safety::ResetResult::NothingToReset;
    if (o.state == safety::State::EStop) return safety::ResetResult::EStopPressed;
    return safety::ResetResult::CausePersists;
}

}  // namespace

std::vector<FaultRow> runFaultCampaign(std::uint64_t seed, bool progress, const std::string& only) {
    std::vector<FaultRow> rows;
    const Moment moments[] = {Moment::Slew, Moment::Tracking, Moment::NearLimit};
    for (const FaultSpec& f : specs()) {
        if (!only.empty() && f.name.find(only) == std::string::npos) continue;
        const int nm = (!f.not_injectable.empty() || f.pre_init) ? 1 : 3;
        for (int i = 0; i < nm; ++i) {
            if (progress) std::fprintf(stderr, "faults: %s @ %s\n", f.name.c_str(), momentName(moments[i]));
            rows.push_back(runRow(f, moments[i], seed + static_cast<std::uint64_t>(rows.size())));
            if (!f.not_injectable.empty()) rows.back().moment = "-";
        }
    }
    return rows;
}

int printFaultTable(std::FILE* out, const std::vector<FaultRow>& rows) {
    int failed = 0;
    std::fprintf(out, "%-36s %-14s %9s %8s %-18s %9s %9s %5s %-7s %s\n", "fault", "moment", "detect_ms", "limit_ms",
                 "first cause", "exc_mm", "exc_asec", "tlost", "end", "result / reaction");
    for (const FaultRow& r : rows) {
        if (!r.injectable) {
            std::fprintf(out, "%-36s %-14s NOT INJECTABLE: %s\n", r.fault.c_str(), r.moment.c_str(), r.reason.c_str());
            ++failed;
            continue;
        }
        std::string det = r.detected_ms >= 0 ? fmt("%.0f", r.detected_ms) : "-";
        std::string lim = r.limit_ms >= 0 ? fmt("%.0f", r.limit_ms) : "n/a";
        std::fprintf(out, "%-36s %-14s %9s %8s %-18s %9.4f %9.2f %5llu %-7s %s: %s%s\n", r.fault.c_str(), r.moment.c_str(),
                     det.c_str(), lim.c_str(), r.cause.c_str(), r.excursion_mm, r.excursion_arcsec,
                     static_cast<unsigned long long>(r.telemetry_lost), r.end.c_str(), r.pass ? "PASS" : "FAIL",
                     r.reaction.c_str(), r.pass ? "" : (" -- " + r.why).c_str());
        if (!r.pass) ++failed;
    }
    std::fprintf(out, "%zu rows, %d not passed\n", rows.size(), failed);
    return failed;
}


SoakResult runSoak(double hours, std::uint64_t seed, bool progress, bool ignore_resets) {
    SoakResult res;
    const auto wall0 = std::chrono::steady_clock::now();
    SplitMix64 rng(seed);
    auto uni = [&rng]() { return static_cast<double>(rng.next() >> 11) * (1.0 / 9007199254740992.0); };
    Rig r;
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.start_stowed = true;
    r.board = std::make_unique<SimBoard>(cfg);
    r.exc = Excursion(*r.board);
    auto violation = [&res](const std::string& s) {
        ++res.violations;
        if (res.violation_text.size() < 20) res.violation_text.push_back(s);
    };
    if (!r.board->init()) { violation("init failed"); return res; }
    SimBoard& b = *r.board;
    fw::Controller& c = b.controller();
    const std::uint64_t total = static_cast<std::uint64_t>(hours * 3600.0 / kTick);
    std::uint64_t next_cmd = 200, next_fault = 2000, clear_at = 0, reset_at = ~0ull;
    int active_fault = -1;
    bool remote = false;
    safety::Cause prev_first = safety::Cause::None;
    std::uint32_t prev_latched = 0;
    std::uint64_t next_progress = 720000;
    auto execute = [&c, ignore_resets](const fw::Command& cmd) {
        return (ignore_resets && cmd.kind == fw::Command::Kind::Reset) ? fw::CommandResult::Ok : c.execute(cmd);
    };
    // Recovery of a latched fault: latch cleared by recover_by, then the jacks moving by move_by.
    bool awaiting_clear = false, awaiting_move = false;
    std::uint64_t recover_by = 0, move_by = 0, next_retry = 0;
    kin::Lengths moved_from{};
    for (std::uint64_t t = 0; t < total; ++t) {
        const double ts = static_cast<double>(t) * kTick;
        bool reset_ok = false;  // a Reset accepted this tick: the latch may clear and a new one start
        if (t == next_cmd) {
            fw::Command cmd;
            const double u = uni();
            bool invalid = false;
            if (u < 0.35) {
                cmd = preset(uni() * 2 * kin::kPi - kin::kPi, (30.5 + uni() * 59.0) * kin::kDeg, (uni() * 56 - 28) * kin::kDeg);
            } else if (u < 0.50) {
                cmd = preset(uni(), 60 * kin::kDeg, 0);
                const int k = static_cast<int>(uni() * 4);
                if (k == 0) cmd.el = std::numeric_limits<double>::quiet_NaN();
                else if (k == 1) cmd.el = (29.0 + uni()) * kin::kDeg;
                else if (k == 2) cmd.hexpol = (30.5 + uni() * 10) * kin::kDeg;
                else cmd.el = (91 + uni() * 10) * kin::kDeg;
                invalid = true;
            } else if (u < 0.60) {
                cmd.kind = fw::Command::Kind::TrackAzEl;
                cmd.az = uni() * 6.28; cmd.el = (35 + uni() * 50) * kin::kDeg;
            } else if (u < 0.68) {
                cmd.kind = fw::Command::Kind::Offsets;
                cmd.az = (uni() - 0.5) * 0.02; cmd.el = (uni() - 0.5) * 0.02;
                if (uni() < 0.2) { cmd.el = std::numeric_limits<double>::infinity(); invalid = true; }
            } else if (u < 0.76) {
                cmd.kind = fw::Command::Kind::Stow;
            } else if (u < 0.84) {
                cmd.kind = fw::Command::Kind::Stop;
            } else if (u < 0.90) {
                cmd.kind = fw::Command::Kind::Neutral;
            } else if (u < 0.95) {
                cmd.kind = fw::Command::Kind::Reset;
                cmd.limit_override = uni() < 0.3;
                ++res.resets;
            } else {
                cmd.kind = uni() < 0.5 ? fw::Command::Kind::SetRemote : fw::Command::Kind::SetLocal;
                if (uni() < 0.5) cmd.source = fw::Source::Remote;
            }
            const bool handover = cmd.kind == fw::Command::Kind::SetRemote || cmd.kind == fw::Command::Kind::SetLocal;
            if (!handover) {
                cmd.source = remote ? fw::Source::Remote : fw::Source::Local;
                if (uni() < 0.05) { cmd.source = remote ? fw::Source::Local : fw::Source::Remote; invalid = true; }  // wrong side
            }
            ++res.commands;
            if (invalid) ++res.commands_invalid;
            const std::uint32_t latched_before = c.safetyOutput().latched;
            const fw::CommandResult cr = execute(cmd);
            reset_ok = reset_ok || (cr == fw::CommandResult::Ok && cmd.kind == fw::Command::Kind::Reset);
            if (cr == fw::CommandResult::Ok && handover) remote = cmd.kind == fw::Command::Kind::SetRemote;
            if (cr != fw::CommandResult::Ok) {
                ++res.commands_refused;
                std::string why = fw::commandResultText(cr);
                if (cr == fw::CommandResult::ResetRefused)
                    why += std::string(" (") + safety::causeName(c.safety().supervisor().resetRefusalCause()) + ")";
                ++res.refusals[why];
            }
            (void)latched_before;
            if (invalid && cr == fw::CommandResult::Ok && cmd.kind == fw::Command::Kind::Preset)
                violation("t=" + fmt("%.1f", ts) + " s: invalid Preset accepted");
            next_cmd = t + 100 + static_cast<std::uint64_t>(uni() * 4000);  // 0.5..20.5 s
        }
        if (t == next_fault && (awaiting_clear || awaiting_move)) ++next_fault;  // one fault at a time, recovered
        if (t == next_fault && active_fault < 0) {
            active_fault = static_cast<int>(uni() * 9);
            const int j = static_cast<int>(uni() * 6);
            switch (active_fault) {
                case 0: b.drive(j).injectFault(0x2310); break;
                case 1: b.mainEncoder(j).setStuck(true); break;
                case 2: b.mainEncoder(j).setBiasCounts(countsFor(0.001 + uni() * 0.01, false)); break;
                case 3: b.mainEncoder(j).setNoise(countsFor(0.003, false), rng.next()); break;
                case 4: b.aux(j).setBiasCounts(countsFor(0.002, true)); break;
                case 5: { hal::LimitSnapshot s; s.ujoint_mask = static_cast<std::uint16_t>(1u << (j * 2)); b.limits().forceTripped(s); break; }
                case 6: b.temperatures().setAmbient(std::numeric_limits<double>::quiet_NaN()); break;
                case 7: b.weather().setWind(31 + uni() * 20, 0.5); break;
                default: b.aux(j).setInvalid(true); break;
            }
            static const char* const kFaultNames[] = {"drive fault", "main stuck", "main jump", "main noise",
                "aux offset", "u-joint switch", "ambient NaN", "wind gust", "aux invalid"};
            ++res.faults[kFaultNames[active_fault]];
            ++res.faults_injected;
            clear_at = t + 200 + static_cast<std::uint64_t>(uni() * 4000);
        }
        if (t == clear_at && active_fault >= 0) {
            for (int j = 0; j < 6; ++j) {
                b.mainEncoder(j).setStuck(false); b.mainEncoder(j).setBiasCounts(0); b.mainEncoder(j).setNoise(0, 1);
                b.aux(j).setBiasCounts(0); b.aux(j).setInvalid(false);
                (void)b.drive(j).faultReset();  // the campaign's reaction row reads the drive state
            }
            b.limits().forceTripped(hal::LimitSnapshot{});
            b.temperatures().setAmbient(288.15);
            b.weather().setWind(3.0, 0.5);
            active_fault = -1;
            next_fault = t + 2000 + static_cast<std::uint64_t>(uni() * 40000);  // 10..210 s
            reset_at = t + 2;  // the operator resets once the drives report the fault cleared
        }
        if (t == reset_at) {
            fw::Command rs; rs.kind = fw::Command::Kind::Reset; rs.limit_override = true;
            rs.source = remote ? fw::Source::Remote : fw::Source::Local;
            ++res.resets;
            if (c.safetyOutput().latched != 0 && !awaiting_clear) {
                awaiting_clear = true;
                recover_by = t + 2000;  // 10 s
            }
            next_retry = t + 200;
            const fw::CommandResult cr = execute(rs);
            reset_ok = reset_ok || cr == fw::CommandResult::Ok;
            if (cr != fw::CommandResult::Ok)
                ++res.refusals[std::string("operator reset: ") + fw::commandResultText(cr) + " (" +
                               safety::resetResultName(lastReset(c)) + ", " + safety::causeName(c.safety().supervisor().resetRefusalCause()) + ")"];
        }
        if (awaiting_clear && t == next_retry) {  // the operator repeats the reset each second
            fw::Command rs; rs.kind = fw::Command::Kind::Reset; rs.limit_override = true;
            rs.source = remote ? fw::Source::Remote : fw::Source::Local;
            ++res.resets;
            reset_ok = reset_ok || execute(rs) == fw::CommandResult::Ok;
            next_retry = t + 200;
        }
        if (awaiting_move && t == next_retry) {  // and presets every 5 s until the mount moves
            fw::Command p = preset(static_cast<double>(t % 600) * 0.01 - 3.0, 60 * kin::kDeg, 0.0);  // no draw from rng
            p.source = remote ? fw::Source::Remote : fw::Source::Local;
            const fw::CommandResult pr = execute(p);
            if (pr != fw::CommandResult::Ok) ++res.refusals[std::string("recovery preset: ") + fw::commandResultText(pr)];
            next_retry = t + 1000;
        }
        const std::uint64_t heap0 = fw::alloc_trap::calls();
        r.step();
        res.heap_calls_in_ticks += fw::alloc_trap::calls() - heap0;
        // Invariants.
        const safety::Output& o = c.safetyOutput();
        const fw::ServoState& st = c.servo().state();
        if (r.nan_setpoint) { violation("t=" + fmt("%.1f", ts) + " s: NaN velocity setpoint"); r.nan_setpoint = false; }
        if (c.modes().initialised() && !(std::isfinite(st.commanded.el) && std::isfinite(st.commanded.az) && std::isfinite(st.commanded.hexpol)))
            violation("t=" + fmt("%.1f", ts) + " s: NaN setpoint angles");
        const bool faulted = o.state == safety::State::Fault || o.state == safety::State::EStop;
        if (faulted && !o.veto) violation("t=" + fmt("%.1f", ts) + " s: Fault without veto");
        if (o.veto) for (double v : o.allowed_mps) if (v != 0.0) { violation("t=" + fmt("%.1f", ts) + " s: veto with non-zero allowed"); break; }
        if (o.quick_stop && !o.veto) violation("t=" + fmt("%.1f", ts) + " s: quick stop without veto");
        if (o.latched != 0 && !faulted) violation("t=" + fmt("%.1f", ts) + " s: latched cause outside Fault/EStop");
        if (o.latched != 0 && !(o.latched & causeBit(o.first_cause))) violation("t=" + fmt("%.1f", ts) + " s: first cause not latched");
        if (!reset_ok && prev_latched != 0 && o.latched != 0 && o.first_cause != prev_first)
            violation("t=" + fmt("%.1f", ts) + " s: first cause changed without reset");
        if (!reset_ok && (prev_latched & ~o.latched) != 0 && o.latched != 0)
            violation("t=" + fmt("%.1f", ts) + " s: a latched cause vanished without reset");
        if (o.latched == 0 && prev_latched != 0) ++res.resets_accepted;
        if (awaiting_clear && o.latched == 0) {
            awaiting_clear = false;
            awaiting_move = true;
            move_by = t + 240000;  // 20 min: a wind stow holds unstow for its 10 min calm period
            next_retry = t + 200;
            moved_from = b.truth().length;
        } else if (awaiting_clear && t >= recover_by) {
            awaiting_clear = false;
            ++res.unrecovered;
            violation("t=" + fmt("%.1f", ts) + " s: no recovery: " + safety::causeName(o.first_cause) +
                      " still latched 10 s after the operator's reset");
        }
        if (awaiting_move) {
            bool moved = false;
            for (int i = 0; i < 6; ++i) moved = moved || std::fabs(b.truth().length[i] - moved_from[i]) > 0.001;
            if (moved) {
                awaiting_move = false;
                ++res.recoveries;
            } else if (t >= move_by) {
                awaiting_move = false;
                ++res.unrecovered;
                violation("t=" + fmt("%.1f", ts) + " s: no recovery: the jacks did not move within 20 min of the reset");
            }
        }
        if (faulted) ++res.fault_ticks;
        if (o.latched != 0 && prev_latched == 0) { ++res.latches; ++res.first_causes[safety::causeName(o.first_cause)]; }
        prev_latched = o.latched;
        prev_first = o.first_cause;
        const double exm = r.exc.mm(), exa = r.exc.arcsec();
        if ((exm > kExcTolMm && exm > res.worst_excursion_mm) || (exa > kExcTolArcsec && exa > res.worst_excursion_arcsec))
            violation("t=" + fmt("%.1f", ts) + " s: hard limit crossed (" + fmt("%.3f mm", exm) + ", " + fmt("%.2f arcsec)", exa));
        res.worst_excursion_mm = std::max(res.worst_excursion_mm, exm);
        res.worst_excursion_arcsec = std::max(res.worst_excursion_arcsec, exa);
        ++res.ticks;
        if (progress && t == next_progress) {
            std::fprintf(stderr, "soak: %.1f h, %llu violations\n", ts / 3600.0, static_cast<unsigned long long>(res.violations));
            next_progress += 720000;
        }
    }
    if (res.heap_calls_in_ticks != 0) violation(std::to_string(res.heap_calls_in_ticks) + " heap calls inside SimBoard::step()");
    res.sim_hours = static_cast<double>(res.ticks) * kTick / 3600.0;
    res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    return res;
}

void printSoak(std::FILE* f, const SoakResult& r) {
    std::fprintf(f, "soak: %.3f simulated h (%llu ticks) in %.1f s wall\n", r.sim_hours,
                 static_cast<unsigned long long>(r.ticks), r.wall_s);
    std::fprintf(f, "commands: %llu (%llu invalid, %llu refused), resets: %llu (latches cleared: %llu)\n",
                 static_cast<unsigned long long>(r.commands), static_cast<unsigned long long>(r.commands_invalid),
                 static_cast<unsigned long long>(r.commands_refused), static_cast<unsigned long long>(r.resets),
                 static_cast<unsigned long long>(r.resets_accepted));
    std::fprintf(f, "recovery after a latched fault: %llu moved again, %llu did not\n",
                 static_cast<unsigned long long>(r.recoveries), static_cast<unsigned long long>(r.unrecovered));
    std::fprintf(f, "faults injected: %llu, fault latches: %llu\n", static_cast<unsigned long long>(r.faults_injected),
                 static_cast<unsigned long long>(r.latches));
    auto list = [f](const char* title, const std::map<std::string, std::uint64_t>& m) {
        std::fprintf(f, "  %s:", title);
        for (const auto& kv : m) std::fprintf(f, " %s %llu;", kv.first.c_str(), static_cast<unsigned long long>(kv.second));
        std::fprintf(f, "\n");
    };
    list("faults", r.faults);
    list("latch first causes", r.first_causes);
    list("refusals", r.refusals);
    std::fprintf(f, "time in Fault/EStop: %.1f %%\n", r.ticks ? 100.0 * static_cast<double>(r.fault_ticks) / static_cast<double>(r.ticks) : 0.0);
    std::fprintf(f, "worst excursion beyond a hard limit: %.3f mm, %.2f arcsec\n", r.worst_excursion_mm, r.worst_excursion_arcsec);
    std::fprintf(f, "heap calls inside ticks: %llu%s\n", static_cast<unsigned long long>(r.heap_calls_in_ticks),
                 fw::alloc_trap::cWrapped() ? "" : " (operator new only: C heap calls not wrapped in this binary)");
    std::fprintf(f, "violations: %llu\n", static_cast<unsigned long long>(r.violations));
    for (const std::string& s : r.violation_text) std::fprintf(f, "  %s\n", s.c_str());
}

}  // namespace sim
