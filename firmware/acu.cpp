#include "firmware/acu.hpp"

#include <cstdio>
#include <cstring>

#include "kinematics/types.hpp"
#include "textio/number.hpp"

namespace fw {

namespace {
constexpr std::uint32_t kHandoverId = 0xFFFFu;  // command id of the hand-over to the TCS (steps are 1..16)
using Out = EventLog::Stream;

// "preset:AZ:EL:HEXPOL" (degrees), each a whole finite number: false for anything else.
bool presetStep(const char* tok, double& az, double& el, double& hp) {
    static const char kHead[] = "preset:";
    if (std::strncmp(tok, kHead, sizeof kHead - 1) != 0) return false;
    const char* p = tok + sizeof kHead - 1;
    double* const out[3] = {&az, &el, &hp};
    for (int k = 0; k < 3; ++k) {
        const char* end = std::strchr(p, ':');
        if ((k < 2) != (end != nullptr)) return false;
        if (!end) end = p + std::strlen(p);
        if (!textio::parseDouble(p, end, *out[k])) return false;
        p = end + 1;
    }
    return true;
}
}  // namespace

bool AcuSequence::parse(const char* text) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s", text);
    // Comma-separated steps, empty ones skipped (as strtok would), split in place: no POSIX strtok_r.
    for (char *tok = buf, *next = nullptr; tok; tok = next) {
        next = std::strchr(tok, ',');
        if (next) *next++ = '\0';
        if (*tok == '\0') continue;
        if (count == kMaxSteps) return false;
        Command c;
        double az, el, hp;
        if (std::strcmp(tok, "stow") == 0) c.kind = Command::Kind::Stow;
        else if (std::strcmp(tok, "stop") == 0) c.kind = Command::Kind::Stop;
        else if (presetStep(tok, az, el, hp)) {
            c.kind = Command::Kind::Preset;
            c.az = az * kin::kDeg;
            c.el = el * kin::kDeg;
            c.hexpol = hp * kin::kDeg;
        } else {
            return false;
        }
        steps[count++] = c;
    }
    return true;
}

Acu::Acu(AcuBoard& board, Controller* ctrl)
    : m_board(board), m_ctrl(ctrl), m_net(board.network()), m_timing(board.timing()) {}

void Acu::attachTcs(tcs::ControllerBackend* backend, tcs::LoopPort* server) {
    m_backend = backend;
    m_tcs = server;
}

void Acu::start(std::int64_t now_ns) {
    m_t0 = now_ns;
    m_board.powerOn(now_ns);
    if (m_net) m_net->startBoot(now_ns);
    m_board.afterTransmit(now_ns);  // the nodes see the boot's first requests
}

void Acu::startWithoutInit(std::int64_t now_ns) {
    m_t0 = now_ns;
    m_phase = Phase::Running;
}

void Acu::cycle(std::int64_t now_ns) {
    receive(now_ns);
    advance(now_ns);
    transmit(now_ns);
}

void Acu::receive(std::int64_t now_ns) {
    if (m_net) m_net->poll(now_ns);
}

void Acu::advance(std::int64_t now_ns) {
    ++m_cycles;
    switch (m_phase) {
        case Phase::Boot: advanceBoot(now_ns); break;
        case Phase::Settle:
            ++m_settle;
            advanceSettle(now_ns);
            break;
        case Phase::Running: advanceRunning(now_ns); break;
        case Phase::Stopping: advanceStopping(); break;
        case Phase::Done: break;
    }
    logFaults();
}

void Acu::transmit(std::int64_t now_ns) {
    if (m_net) m_net->cycle(now_ns);
    m_board.afterTransmit(now_ns);  // the SYNC just sent steps the simulated nodes
    logBusEvents();
    if (m_ctrl) m_ctrl->runBackground();  // the cycle's idle part: the setpoints have left
}

void Acu::requestStop() {
    if (m_phase == Phase::Done || m_phase == Phase::Stopping) return;
    m_phase = Phase::Stopping;
    if (m_net) m_net->quickStopAll();
}

// A failed boot or init: nothing was enabled, the stop cycles follow (quick stop from the next one).
void Acu::fail(AcuExit why, const char* what) {
    m_exit = why;
    if (m_log) m_log->post(Out::Err, "%s", what);
    m_phase = Phase::Stopping;
}

// Boot of the bus: done (then the settle cycles start in this one), failed, or timed out.
void Acu::advanceBoot(std::int64_t now) {
    if (m_net && m_net->bootFailed()) return fail(AcuExit::BootFailed, "boot failed; drives stay disabled");
    // Done once every node is operational and, with an HPC fitted, its state says the envelope is clear:
    // the drives are not enabled before (docs/safety.md, "Two levels").
    const bool nodes_done = m_net && m_net->bootDone() && m_cycles > m_timing.min_boot_cycles;
    if (nodes_done && m_nodes_done_ns < 0) m_nodes_done_ns = now;
    const bool hpc_ok = nodes_done && m_net->hpcReady();
    if (nodes_done && !hpc_ok && now - m_nodes_done_ns >= m_timing.hpc_wait_ns && m_log)
        m_log->post(Out::Err, "the HPC is not clear: the drives stay disabled until RESET");
    if (!m_net || hpc_ok || (nodes_done && now - m_nodes_done_ns >= m_timing.hpc_wait_ns)) {
        m_boot_done_ns = now;
        m_phase = Phase::Settle;
        m_settle = 0;
        return advanceSettle(now);
    }
    if (m_timing.boot_timeout_ns > 0 && now - m_t0 > m_timing.boot_timeout_ns)
        fail(AcuExit::BootFailed, "boot timed out");
}

// The controller's init in cycle init_cycle after the boot-done one, its first tick after run_cycle.
void Acu::advanceSettle(std::int64_t now) {
    if (m_settle == m_timing.init_cycle && m_ctrl) {
        const std::int64_t t = m_board.clock().monotonicNs();
        const bool ok = m_ctrl->init();
        if (m_log)
            m_log->post(Out::Out, "boot done in %.3f s, controller init %.1f ms", sinceStart(m_boot_done_ns),
                        static_cast<double>(m_board.clock().monotonicNs() - t) / 1e6);
        if (!ok) return fail(AcuExit::BootFailed, "controller init failed (position unknown)");
    }
    (void)now;
    if (m_settle >= m_timing.run_cycle) m_phase = Phase::Running;
}

void Acu::advanceRunning(std::int64_t now) {
    if (m_eop && m_ctrl && m_tick % kTicksPerSecond == 0) applyEop(m_board.clock().utcNs());
    if (m_backend) {
        m_backend->setUtcNs(m_board.clock().utcNs());
        m_backend->setTimeHealth(eopStateName(m_eop_state), m_rec ? m_rec->dropped() : (m_log ? m_log->dropped() : 0));
    }
    if (m_tcs) serveTcs(now);
    if (m_ctrl) m_ctrl->runTick(m_tick++);
    if (m_backend) m_backend->afterTick();
    if (m_rec && m_backend && m_backend->latest().tick != m_rec_tick) {  // a new 10 Hz record
        m_rec_tick = m_backend->latest().tick;
        tcs::StatusSnapshot s;
        m_backend->status(s);
        if (m_net) {
            s.can0 = m_net->busStateName(0);
            s.can1 = m_net->busStateName(1);
        }
        s.remote = m_tcs ? m_tcs->remote() : false;
        m_rec->pushTelemetry(s);
    }
    logTimeAndModes();
    if (m_tick % kTicksPerSecond == 0) logTiming();
    stepSequence(now);
    if (m_end_ns && now >= m_end_ns) requestStop();
}

// The operator's sequence (if any) done, control goes to the TCS (the controller starts local):
// submitted before the poll, so the TCS's first command comes after it.
void Acu::serveTcs(std::int64_t now) {
    if (!m_handover_sent && m_step == m_seq.count) {
        Command remote;
        remote.kind = Command::Kind::SetRemote;
        remote.source = Source::Local;
        remote.id = kHandoverId;
        m_handover_sent = m_backend->submitInternal(remote);
    }
    m_tcs->poll(now);  // a command taken here reaches the controller in this tick
}

// One step of the operator's sequence: submit (once the drives are enabled and the backend is free),
// report the result, wait until the mount stands still, next.
void Acu::stepSequence(std::int64_t now) {
    if (!m_ctrl) return;
    const std::uint32_t id = static_cast<std::uint32_t>(m_step + 1);
    if (m_step < m_seq.count) {
        if (!m_step_started) {
            Command& c = m_seq.steps[m_step];
            c.id = id;
            const bool sent = m_ctrl->servo().state().enabled &&
                              (m_backend ? m_backend->submitInternal(c) : m_ctrl->submit(c));
            if (sent) {
                m_step_started = true;
                m_result_shown = false;
                if (m_log) m_log->post(Out::Out, "%.3f s command %d submitted", sinceStart(now), m_step);
            }
        } else if (!m_result_shown && m_ctrl->lastResultId() == id) {
            m_result_shown = true;
            if (m_log) m_log->post(Out::Out, "%.3f s command %d: %s", sinceStart(now), m_step, commandResultText(m_ctrl->lastResult()));
        } else if (m_result_shown && !m_ctrl->modes().moving() && m_tick % 20 == 0) {
            if (m_log) m_log->post(Out::Out, "%.3f s command %d done", sinceStart(now), m_step);
            ++m_step;
            m_step_started = false;
            if (m_step == m_seq.count && m_log) m_log->post(Out::Out, "sequence done");
        }
    } else if (m_tcs && m_handover_sent && !m_handover_shown && m_ctrl->lastResultId() == kHandoverId) {
        m_handover_shown = true;
        if (m_log) m_log->post(Out::Out, "%.3f s control to the TCS: %s", sinceStart(now), commandResultText(m_ctrl->lastResult()));
    }
}

void Acu::advanceStopping() {
    if (m_net) m_net->quickStopAll();
    if (++m_stop >= m_timing.stop_cycles) {
        if (m_net) m_net->stopAllNodes();
        m_phase = Phase::Done;
    }
}

// Every new entry of the supervisor's fault log (first cause and every later one), once.
void Acu::logFaults() {
    if (!m_log || !m_ctrl) return;
    const safety::FaultLog& log = m_ctrl->safety().supervisor().log();
    if (log.size() < m_faults_shown) m_faults_shown = 0;  // cleared by a reset
    for (; m_faults_shown < log.size(); ++m_faults_shown) {
        const safety::FaultEntry& e = log.at(m_faults_shown);
        m_log->postDurable(Out::Out, "%.3f s safety fault %s (index %d, value %g, limit %g)", sinceStart(e.time_ns),
                    safety::causeName(e.cause), e.index, e.value, e.limit);
    }
}

// The masters' events (boot steps, emergencies, losses), when there is a log to print them.
void Acu::logBusEvents() {
    if (!m_log || !m_net) return;
    canopen::Event e;
    char buf[160];
    for (int b = 0; b < 2; ++b) {
        canopen::Master& m = b == 0 ? m_net->master0() : m_net->master1();
        const char* name = m_board.busName(b);
        while (m.popEvent(e)) {
            canopen::formatEvent(e, name, buf, sizeof buf);
            m_log->post(Out::Err, "%.3f s %s", sinceStart(e.time_ns), buf);
        }
    }
    // The HPC's state as its PDO says, on each change (docs/safety.md, "Two levels").
    if (m_net->hpcFitted() && m_net->hpc().heard()) {
        const safety::HpcStatePdo& h = m_net->hpc().last();
        const std::uint8_t key = static_cast<std::uint8_t>(static_cast<unsigned>(h.state) << 5 | static_cast<unsigned>(h.first_cause));
        if (key != m_hpc_logged) {
            m_hpc_logged = key;
            m_log->post(h.state == safety::HpcState::Tripped ? Out::Err : Out::Out, "%.3f s HPC %s%s%s",
                        sinceStart(m_net->hpc().stateTimeNs()), safety::hpcStateName(h.state),
                        h.state == safety::HpcState::Tripped ? ": " : "",
                        h.state == safety::HpcState::Tripped ? safety::hpcCauseName(h.first_cause) : "");
        }
    }
}

// DUT1 and polar motion from the IERS rows for now (1 Hz): the tracker uses them from its next
// update. Without rows (no file) the DUT1 given over the TCS stays, and the state is a warning.
void Acu::applyEop(std::int64_t utc_ns) {
    (void)m_eop->read(m_eop_win);  // false: nothing new, the window in hand still covers today
    EopState st = EopState::None;
    if (m_eop_win.n > 0) {
        const EopValues v = m_eop_win.at(utc_ns);
        m_ctrl->modes().tracker().setEarthOrientation(v.dut1_s, v.xp_rad, v.yp_rad);
        st = v.state;
    }
    if (m_log && (st != m_eop_state || !m_eop_shown)) {
        const Tracker& t = m_ctrl->modes().tracker();
        m_log->postDurable(eopWarning(st) ? Out::Err : Out::Out, "%searth orientation %s: DUT1 %.7f s, xp %.6f\", yp %.6f\"",
                           eopWarning(st) ? "warning: " : "", eopStateName(st), t.dut1(), t.xp() / kin::kArcsec,
                           t.yp() / kin::kArcsec);
    }
    m_eop_shown = true;
    m_eop_state = st;
}

// Mode changes, mode events and steps of CLOCK_REALTIME: into the event log, synced.
void Acu::logTimeAndModes() {
    if (!m_log || !m_ctrl) return;
    const ModeManager& mm = m_ctrl->modes();
    if (mm.mode() != m_mode_seen) {
        m_log->postDurable(Out::File, "mode %s -> %s", modeName(m_mode_seen), modeName(mm.mode()));
        m_mode_seen = mm.mode();
    }
    if (mm.lastEvent() != m_event_seen || mm.lastEventUtc() != m_event_utc_seen) {
        m_event_seen = mm.lastEvent();
        m_event_utc_seen = mm.lastEventUtc();
        if (m_event_seen != ModeEvent::None) m_log->postDurable(Out::File, "mode event: %s", modeEventText(m_event_seen));
    }
    const SkyTime& sk = m_ctrl->skyTime();
    if (sk.steps() != m_steps_seen) {
        m_steps_seen = sk.steps();
        m_log->postDurable(Out::Err, "clock step: CLOCK_REALTIME moved %+.6f s; the sky time follows within the mount's limits",
                           static_cast<double>(sk.lastStepNs()) * 1e-9);
    }
    if (m_catching_seen && !sk.catchingUp()) m_log->postDurable(Out::Err, "clock step: the sky time is on UTC again");
    m_catching_seen = sk.catchingUp();
}

// Overruns and slips of the tasks and missed loop deadlines, once a second when there were new ones.
void Acu::logTiming() {
    if (!m_log || !m_ctrl) return;
    const Scheduler& sc = m_ctrl->scheduler();
    std::uint32_t ov = 0, sl = 0;
    for (std::size_t i = 0; i < sc.taskCount(); ++i) {
        ov += sc.taskStats(i).overruns;
        sl += sc.taskStats(i).slips;
    }
    if (ov != m_overruns_seen || sl != m_slips_seen || m_missed != m_missed_seen)
        m_log->post(Out::File, "timing: %lu task overruns, %lu slips, %lu loop deadlines missed (totals)", static_cast<unsigned long>(ov),
                    static_cast<unsigned long>(sl), static_cast<unsigned long>(m_missed));
    m_overruns_seen = ov;
    m_slips_seen = sl;
    m_missed_seen = m_missed;
}

bool runRealTime(Acu& acu, hal::Clock& clock, AcuRunStats& st, WakeObserver observe, void* observe_ctx,
                 CycleCounters* counters, const volatile std::sig_atomic_t* stop) {
    std::int64_t deadline = acu.startNs() + kTickNs;
    while (acu.phase() != Acu::Phase::Done) {
        if (stop && *stop) acu.requestStop();  // drives quick-stopped, then the stop cycles
        if (clock.waitUntil(deadline) != hal::Status::Ok) return false;
        const std::int64_t woke = clock.monotonicNs();
        if (counters) counters->atWake();
        std::int64_t latency = woke - deadline;
        if (latency < 0) latency = 0;  // an early return from the wait is not lateness
        const std::int64_t late = latency / kTickNs;  // whole periods missed: skipped, not run in a burst
        if (late > 0) {
            st.missed += static_cast<std::uint32_t>(late);
            ++st.late_wakeups;
            acu.noteMissed(static_cast<std::uint32_t>(late));
        }
        if (latency > st.max_wake_latency_ns) st.max_wake_latency_ns = latency;
        deadline += (late + 1) * kTickNs;
        acu.cycle(woke);
        const std::int64_t end = clock.monotonicNs();
        if (counters) counters->atEnd();
        if (end - woke > st.max_cycle_ns) st.max_cycle_ns = end - woke;
        if (end > deadline) ++st.overdue;
        ++st.cycles;
        if (observe) observe(observe_ctx, latency, end - woke);
    }
    return true;
}

}  // namespace fw
