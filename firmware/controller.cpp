#include "firmware/controller.hpp"
#include "safety/hpc.hpp"

#include <cmath>

namespace fw {

namespace {
// The drives' fault reset after a RESET: the supervisor's judgement waits for them at most 100 ticks
// (500 ms, well beyond a drive's few cycles to acknowledge), the edge repeated every 10 ticks (50 ms).
constexpr std::uint32_t kFaultResetDeadlineTicks = 100;
constexpr std::uint32_t kFaultResetEdgeTicks = 10;
}  // namespace

// Every row valid (a function, period >= 1, offset < period) and the budgets of all tasks, were they
// all due in one tick, inside the 5 ms tick.
static_assert(taskTableValid(Controller::kTasks), "a row of the controller's task table is invalid");
static_assert(taskBudgetsUs(Controller::kTasks) <= static_cast<std::uint64_t>(kTickNs / 1000),
              "the controller's task budgets exceed the tick");

Controller::Controller(const kin::Geometry& g, const Devices& dev, const ServoConfig& scfg, const ModeLimits& mlim)
    : Controller(g, dev, scfg, mlim, safety::Limits(),
                 std::array<hal::EncoderScale, kin::kJackCount>{{hal::auxEncoderScale(), hal::auxEncoderScale(),
                                                                 hal::auxEncoderScale(), hal::auxEncoderScale(),
                                                                 hal::auxEncoderScale(), hal::auxEncoderScale()}}) {}

Controller::Controller(const kin::Geometry& g, const Devices& dev, const ServoConfig& scfg, const ModeLimits& mlim,
                       const safety::Limits& slim, const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale)
    : m_g(g),
      m_dev(dev),
      m_modes(g, mlim),
      m_servo(g, m_modes, dev.drives, dev.main, scfg),
      m_monitor(g, safety::MonitorDevices{dev.aux, dev.limits, dev.drives, dev.weather, dev.temperatures}, slim, aux_scale),
      m_aux_scale(aux_scale),
      m_sched(*dev.cpu) {
    // Cannot fail: the table is checked at compile time above.
    if (m_sched.init(kTasks, this) != hal::Status::Ok) m_servo_task = -1;
    else m_servo_task = m_sched.findTask("servo");
}

bool Controller::init() { return m_servo.init(hpcPermits()); }

// No HPC fitted, or its state (fresh) says the envelope is clear: the drives may be enabled.
bool Controller::hpcPermits() const {
    if (!m_dev.nodes) return true;
    hal::NodeHealthSnapshot h;
    m_dev.nodes->readHealth(h);
    return h.hpc_age_ms == hal::kNodeAbsent || (h.hpc_clear && h.hpc_age_ms >= 0 && h.hpc_age_ms <= 20);
}

void Controller::hpcStatus(const char*& state, const char*& cause) const {
    state = "none";
    cause = "none";
    if (!m_dev.nodes) return;
    hal::NodeHealthSnapshot h;
    m_dev.nodes->readHealth(h);
    if (h.hpc_age_ms == hal::kNodeAbsent) return;
    if (h.hpc_age_ms < 0 || h.hpc_age_ms > 20) {
        state = "silent";
        return;
    }
    state = safety::hpcStateName(static_cast<safety::HpcState>(h.hpc_state));
    cause = safety::hpcCauseName(static_cast<safety::HpcCause>(h.hpc_cause < safety::kHpcCauseCount ? h.hpc_cause : 0));
}

void Controller::runTick(std::uint32_t tick) {
    m_tick = tick;
    m_sched.runTick(tick);
}

bool Controller::submit(const Command& c) {
    if (m_queue.size() == m_queue.capacity()) return false;
    m_queue.push(c);
    return true;
}

void Controller::taskServo(void* p) {
    auto* c = static_cast<Controller*>(p);
    if (c->m_dev.clock) {
        const std::int64_t mono = c->m_dev.clock->monotonicNs(), utc = c->m_dev.clock->utcNs();
        // The target's sky speed only when a step of CLOCK_REALTIME is being caught up (two peeks).
        double speed = 0;
        const Mode m = c->m_modes.mode();
        if ((m == Mode::Track || m == Mode::Protrack) && c->m_sky.needsSpeed(mono, utc)) speed = c->m_modes.skySpeed();
        const ModeLimits& lim = c->m_modes.limits();
        c->m_modes.setUtc(c->m_sky.update(mono, utc, speed, SkyTime::Limits{lim.sky_rate, lim.sky_accel}, kTickS));
    }
    c->m_servo.tick();
}

// The supervisor, after the servo and before the setpoints leave: its own FK on the auxiliary
// encoders, every check of docs/safety.md; it may veto, restrict or quick-stop whatever the servo sent.
void Controller::taskSafety(void* p) {
    auto* c = static_cast<Controller*>(p);
    const ServoState& st = c->m_servo.state();
    safety::ServoSnapshot s;
    s.now_ns = c->m_dev.clock ? c->m_dev.clock->monotonicNs() : static_cast<std::int64_t>(c->m_tick) * kTickNs;
    s.main_m = st.measured;
    s.main_valid = st.encoders_ok;
    s.velocity_cmd_mps = st.command;
    s.consecutive_overruns = c->m_sched.consecutiveOverruns(static_cast<std::size_t>(c->m_servo_task));
    s.has_target = c->m_modes.initialised();
    s.target = st.commanded;
    if (c->m_dev.nodes) c->m_dev.nodes->readHealth(s.nodes);
    const safety::Output& o = c->m_monitor.tick(s);
    c->m_safety_out = o;
    if (o.quick_stop)
        for (auto* d : c->m_dev.drives) (void)d->quickStop();  // refused: not enabled or lost, which the supervisor sees
    if (o.veto) c->m_servo.hold();
    else if (o.restricted) c->m_servo.override(o.allowed_mps);
    if (o.stow_request && c->m_modes.mode() != Mode::Stow) (void)c->m_modes.stow();  // refused (no position yet): the request repeats while it holds
    // The re-booted nodes operational (or failed): the HPC's reset again (it judges its inputs, those
    // nodes among them), then, once it is clear (1 s at most), the latches (the supervisor judges and
    // says which cause persists).
    if (c->m_pending_boot && !c->m_dev.nodes->nodesBooting()) {
        if (c->m_pending_boot_ticks++ == 0) c->m_dev.nodes->requestSafetyLevelReset(c->m_pending_override);
        if (c->hpcPermits() || c->m_pending_boot_ticks > 200) {
            c->m_pending_boot = false;
            c->m_last_result = c->resetLatches(c->m_pending_override, s.now_ns);
        }
    }
    // The drives' fault reset (CiA 402: the controlword's edge, then the statusword leaving Fault) takes
    // cycles, and a drive ignores the edge while its STO input is still off: the supervisor judges the
    // reset once, when every drive has left Fault and the HPC is clear, or the reset is refused at the
    // deadline naming what is still faulted. An edge the drive ignored (STO not yet released) is sent
    // again while the HPC is clear.
    if (c->m_pending_reset) {
        const bool hpc = c->hpcPermits();
        bool drive_fault = false;
        for (auto* d : c->m_dev.drives)
            if (d->state() == hal::DriveState::Fault) {
                drive_fault = true;
                if (hpc && c->m_pending_reset_ticks % kFaultResetEdgeTicks == 0) (void)d->faultReset();
            }
        ++c->m_pending_reset_ticks;
        if ((!drive_fault && hpc) || c->m_pending_reset_ticks >= kFaultResetDeadlineTicks) {
            c->m_pending_reset = false;
            if (drive_fault) {
                c->m_last_result = CommandResult::DriveStillInFault;
            } else if (!hpc) {
                c->m_last_result = CommandResult::HpcNotClear;
            } else {
                c->m_servo.requestFaultReset();
                if (c->m_dev.nodes) c->m_dev.nodes->requestSafetyLevelReset(c->m_pending_override);  // the HPC judges its own
                const safety::ResetResult rr = c->m_monitor.supervisor().reset(s.now_ns, c->m_pending_override);
                if (rr == safety::ResetResult::Accepted || rr == safety::ResetResult::NothingToReset) c->m_pending_enable = true;
                else c->m_last_result = CommandResult::ResetRefused;
            }
        }
    }
    if (c->m_pending_enable && !o.quick_stop && c->hpcPermits()) {
        for (auto* d : c->m_dev.drives) (void)d->enable();  // refused: the drive stays disabled, which the servo's state shows
        c->m_pending_enable = false;
    }
    c->m_safety_faults = st.faults | o.latched;
}

namespace {
CommandClass classOf(Command::Kind k) {
    switch (k) {
        case Command::Kind::Stop: return CommandClass::Stop;
        case Command::Kind::SetLocal: return CommandClass::TakeLocal;
        case Command::Kind::SetRemote: return CommandClass::GiveRemote;
        case Command::Kind::ProtrackClear:
        case Command::Kind::ProtrackAppend:
        case Command::Kind::ProtrackStart: return CommandClass::Protrack;
        default: return CommandClass::Motion;
    }
}
// The commands whose plan is made over ticks (ModeManager::start*).
bool isPlanned(Command::Kind k) {
    return k == Command::Kind::Preset || k == Command::Kind::Neutral || k == Command::Kind::TrackRaDec ||
           k == Command::Kind::TrackHaDec || k == Command::Kind::TrackAzEl || k == Command::Kind::ProtrackStart;
}
}  // namespace

CommandResult Controller::admit(const Command& cmd) const {
    const CommandResult r = m_modes.permit(cmd.source, classOf(cmd.kind));
    if (r != CommandResult::Ok) return r;
    return safetyPermits(cmd) ? CommandResult::Ok : CommandResult::SafetyRefused;
}

CommandResult Controller::execute(const Command& cmd) {
    int units = ModeManager::kUnbounded;
    (void)stepPlanned(units);  // the command before it first, as in the queue
    const CommandResult r = start(cmd, units);
    if (m_modes.planning()) {  // cannot be: the budget is unbounded
        m_modes.cancelPlan();
        return CommandResult::NotReady;
    }
    return r;
}

// A command passes the mode manager's permission and the supervisor's word, then goes to the
// mode manager (motion: planned within `units`), the reset sequence or the correction switches.
CommandResult Controller::start(const Command& cmd, int& units) {
    const CommandResult r = admit(cmd);
    units -= 1;  // a command's own bookkeeping; the plans count theirs (PlanCost)
    if (r != CommandResult::Ok) return r;
    TrackTarget t;
    t.pol = cmd.pol;
    t.pol_value = cmd.pol_value;
    switch (cmd.kind) {
        case Command::Kind::Preset: return m_modes.startPreset(kin::MountAngles{cmd.az, cmd.el, cmd.hexpol}, units);
        case Command::Kind::Stow: return m_modes.stow();
        case Command::Kind::Stop: return m_modes.stop();
        case Command::Kind::Neutral: return m_modes.startNeutral(units);
        case Command::Kind::TrackRaDec:
            t.kind = TargetKind::RaDec;
            t.star = kin::Star{cmd.ra, cmd.dec, cmd.pmra_masyr, cmd.pmdec_masyr, cmd.parallax_mas, cmd.rv_kms};
            return m_modes.startTrack(t, units);
        case Command::Kind::TrackHaDec:
            t.kind = TargetKind::HaDec;
            t.ha = cmd.ha;
            t.dec = cmd.dec;
            return m_modes.startTrack(t, units);
        case Command::Kind::TrackAzEl:
            t.kind = TargetKind::AzEl;
            t.az = cmd.az;
            t.el = cmd.el;
            return m_modes.startTrack(t, units);
        case Command::Kind::Offsets: return m_modes.setOffsets(cmd.az, cmd.el, cmd.hexpol);
        case Command::Kind::OffsetsAdd: return m_modes.addOffsets(cmd.az, cmd.el);
        case Command::Kind::Sync: return executeSync(cmd, t);
        case Command::Kind::ProtrackClear: return m_modes.protrackClear();
        case Command::Kind::ProtrackAppend:
            units -= PlanCost::kStart;  // two inverse kinematics
            return m_modes.protrackAppend(ProtrackPoint{cmd.utc_ns, cmd.az, cmd.el, cmd.hexpol});
        case Command::Kind::ProtrackStart: return m_modes.startProtrackStart(units);
        case Command::Kind::SetLocal: return m_modes.setControl(cmd.source, Source::Local);
        case Command::Kind::SetRemote: return m_modes.setControl(cmd.source, Source::Remote);
        case Command::Kind::Reset: return executeReset(cmd);
        case Command::Kind::Corrections: return executeCorrections(cmd);
    }
    return CommandResult::BadArgument;
}

void Controller::complete(const Command& cmd, CommandResult r) {
    m_last_result = r;
    m_last_id = cmd.id;
    ++m_taken;
    if (r != CommandResult::Ok) ++m_rejected;
    m_done[m_done_next] = Done{cmd.id, r};
    m_done_next = (m_done_next + 1) % kResults;
    if (m_done_count < kResults) ++m_done_count;
}

bool Controller::resultFor(std::uint32_t id, CommandResult& r) const {
    for (std::size_t k = 1; k <= m_done_count; ++k) {  // newest first
        const Done& d = m_done[(m_done_next + kResults - k) % kResults];
        if (d.id == id) {
            r = d.result;
            return true;
        }
    }
    return false;
}

bool Controller::stepPlanned(int& units) {
    if (!m_modes.planning()) return true;
    // The permission and the supervisor's word as of this tick: either may have changed.
    CommandResult r = admit(m_planned);
    if (r != CommandResult::Ok) {
        m_modes.cancelPlan();
        complete(m_planned, r);
        return true;
    }
    if (!m_modes.stepPlan(units, r)) return false;
    complete(m_planned, r);
    return true;
}

void Controller::takeCommands(int units) {
    if (!stepPlanned(units)) return;  // still planning: the queue waits
    CommandResult r = CommandResult::Ok;
    Command cmd;
    while (units > 0 && m_queue.pop(cmd)) {
        // A motion command's tick makes its checks at the target; its plan's steps begin in the next.
        const bool plans = isPlanned(cmd.kind);
        int u = plans ? 0 : units;
        r = start(cmd, u);
        units = plans ? units - (1 + PlanCost::kStart) : u;
        if (m_modes.planning()) {
            m_planned = cmd;
            return;
        }
        complete(cmd, r);
    }
}

// The supervisor's word on motion: stow/stop always (but in e-stop), others not during a hold.
bool Controller::safetyPermits(const Command& cmd) const {
    const safety::Supervisor& sup = m_monitor.supervisor();
    // Reset and correction switches move nothing: never held back by a stow hold.
    const bool motion = (classOf(cmd.kind) == CommandClass::Motion || classOf(cmd.kind) == CommandClass::Protrack) &&
                        cmd.kind != Command::Kind::Reset && cmd.kind != Command::Kind::Corrections;
    if (cmd.kind == Command::Kind::Stow && !sup.stowAllowed()) return false;
    if (motion && cmd.kind != Command::Kind::Stow && m_safety_out.unstow_inhibit) return false;
    if (cmd.kind == Command::Kind::Preset &&
        sup.checkCommand(kin::MountAngles{cmd.az, cmd.el, cmd.hexpol}) != safety::CommandCheck::Ok)
        return false;
    return true;
}

CommandResult Controller::executeSync(const Command& cmd, TrackTarget& t) {
    if (cmd.sync_clear) {
        m_modes.clearSync();
        return CommandResult::Ok;
    }
    t.kind = TargetKind::RaDec;
    t.star = kin::Star{cmd.ra, cmd.dec, 0, 0, 0, 0};
    return m_modes.sync(t);
}

CommandResult Controller::executeReset(const Command& cmd) {
    const std::int64_t now = m_dev.clock ? m_dev.clock->monotonicNs() : static_cast<std::int64_t>(m_tick) * kTickNs;
    // Nodes the bus lost first: booted again, the latches reset once they are operational (taskSafety);
    // refused, with nothing started, while their bus is down or one of them is silent.
    if (m_dev.nodes) {
        const hal::NodeRecovery nr = m_dev.nodes->recoverNodes();
        if (nr == hal::NodeRecovery::BusDown) return CommandResult::BusDown;
        if (nr == hal::NodeRecovery::NodeSilent) return CommandResult::NodeSilent;
        if (nr == hal::NodeRecovery::Started) {
            m_dev.nodes->requestSafetyLevelReset(cmd.limit_override);  // the HPC clears meanwhile
            m_pending_boot = true;
            m_pending_boot_ticks = 0;
            m_pending_override = cmd.limit_override;
            return CommandResult::Ok;
        }
    }
    return resetLatches(cmd.limit_override, now);
}

// The reset of the drives' faults, the servo's latch, the HPC and the supervisor (no node to re-boot).
CommandResult Controller::resetLatches(bool limit_override, std::int64_t now) {
    // Drive faults first (a drive still in Fault would keep the supervisor's cause alive);
    // the supervisor then judges the reset on this tick's conditions.
    bool drive_fault = false;
    for (auto* d : m_dev.drives)
        if (d->state() == hal::DriveState::Fault) {
            (void)d->faultReset();  // judged by the supervisor's reset in the next safety task
            drive_fault = true;
        }
    if (drive_fault) {
        m_pending_reset = true;  // the supervisor's reset follows once the drives have left Fault
        m_pending_reset_ticks = 1;  // the edge has just been requested
        m_pending_override = limit_override;
        return CommandResult::Ok;
    }
    m_servo.requestFaultReset();  // the servo's latch: bits whose cause is gone clear next tick
    if (m_dev.nodes) m_dev.nodes->requestSafetyLevelReset(limit_override);  // the HPC judges its own
    const safety::ResetResult rr = m_monitor.supervisor().reset(now, limit_override);
    if (rr != safety::ResetResult::Accepted && rr != safety::ResetResult::NothingToReset)
        return CommandResult::ResetRefused;
    m_pending_enable = true;
    return CommandResult::Ok;
}

CommandResult Controller::executeCorrections(const Command& cmd) {
    corr::Switches sw;
    sw.enabled = cmd.corrections_enabled & corr::kAllCorrections;
    sw.mode = cmd.optical ? corr::Mode::Optical : corr::Mode::Radio;
    m_servo.setSwitches(sw);
    return CommandResult::Ok;
}

void Controller::taskComms(void* p) {
    auto* c = static_cast<Controller*>(p);
    // 1 Hz astrometry in ticks of its own (docs/scheduler.md): the apparent place at phase 7, the
    // time to limit at 107; the slow part of the next epoch's apparent place (and a fresh start's) is
    // background work (runBackground), posted and collected at 57 and 157.
    // A fresh start posted in an earlier tick while an apparent place is in use (a clock jump out of
    // the epochs' window) is collected in the next tick, whatever its phase, without a post (its
    // second epoch is posted at the next 57 or 157; the tick stays about 3 000 instructions lighter).
    const std::uint32_t phase = c->m_tick % kTicksPerSecond;
    const bool restart = c->m_modes.astrometryRestartPending();
    if (phase == 7) c->m_modes.updateAstrometry(true);
    if (phase == 57 || phase == 157) c->m_modes.pumpAstrometry();
    else if (restart) c->m_modes.pumpAstrometry(false);
    if (phase == 107) c->m_modes.updateTimeToLimit();
    else c->m_modes.stepTimeToLimit();
    const bool busy = phase == 7 || phase == 57 || phase == 107 || phase == 157 || restart;
    c->takeCommands(busy ? kCommandUnitsBusyTick : kCommandUnitsPerTick);
}

void Controller::taskSlow(void* p) { static_cast<Controller*>(p)->m_servo.slowUpdate(); }

void Controller::taskTelemetry(void* p) {
    auto* c = static_cast<Controller*>(p);
    const ServoState& s = c->m_servo.state();
    TelemetryRecord r;
    r.tick = c->m_tick;
    r.time_ns = static_cast<std::int64_t>(c->m_tick) * kTickNs;
    r.mode = c->m_modes.mode();
    r.cmd_az = s.commanded.az;
    r.cmd_el = s.commanded.el;
    r.cmd_hexpol = s.commanded.hexpol;
    r.act_az = s.actual.az;
    r.act_el = s.actual.el;
    r.act_hexpol = s.actual.hexpol;
    for (int i = 0; i < kin::kJacks; ++i) {
        r.len_target[i] = s.target[i];
        r.len_main[i] = s.measured[i];
        hal::EncoderReading a = c->m_dev.aux[i] ? c->m_dev.aux[i]->read() : hal::EncoderReading{};
        r.len_aux[i] = a.valid ? c->m_aux_scale[static_cast<std::size_t>(i)].toMetres(a.counts) : 0.0;
        r.speed_cmd[i] = s.command[i];
        r.following[i] = s.following[i];
    }
    r.faults = s.faults | c->m_safety_faults;
    r.time_scale = s.time_scale;
    r.saturation = s.saturation;
    const TaskStats& ts = c->m_sched.taskStats(static_cast<std::size_t>(c->m_servo_task));
    r.servo_last_ns = ts.last_ns;
    r.servo_max_ns = ts.max_ns;
    // Tracking figures: the error on the sky of this tick's measurement against its setpoint, and
    // skypol = ObsPol - PA of the commanded and the actual position.
    r.tracking_error = kin::directionFromAzEl(s.measured_setpoint.az, s.measured_setpoint.el)
                           .cross(kin::directionFromAzEl(s.actual.az, s.actual.el))
                           .norm();
    const Mode m = c->m_modes.mode();
    if (m == Mode::Track || m == Mode::Protrack) {
        const double lat = c->m_modes.tracker().site().lat_rad;
        r.cmd_skypol = kin::skypol(kin::obsPol(s.measured_setpoint.az, s.measured_setpoint.hexpol),
                                   parallacticAngleAzEl(s.measured_setpoint.az, s.measured_setpoint.el, lat));
        r.act_skypol = kin::skypol(kin::obsPol(s.actual.az, s.actual.hexpol),
                                   parallacticAngleAzEl(s.actual.az, s.actual.el, lat));
    }
    r.time_to_limit_s = c->m_modes.timeToLimit();
    r.corrections = s.corrections;
    r.corrections_enabled = s.switches.enabled;
    r.optical = s.switches.mode == corr::Mode::Optical;
    c->m_telemetry.push(r);
}

}  // namespace fw
