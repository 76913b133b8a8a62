#include "firmware/acu_program.hpp"

#include <signal.h>

#include <cstdio>
#include <cstring>

#include "firmware/alloc_trap.hpp"
#include "hal/posix_clock.hpp"
#include "textio/number.hpp"

namespace fw {

kin::Geometry AcuProgram::built(const kin::GeometryParams& p) {
    kin::Geometry g;
    // The configuration's geometry was built when it was parsed; the default is checked by the tests.
    if (kin::buildGeometry(p, g) != kin::GeometryError::Ok) (void)kin::buildGeometry(kin::kDefaultGeometry, g);
    return g;
}

tcs::Exec AcuBackend::execute(const tcs::Request& r, char* reply, std::size_t cap) {
    if (r.op == tcs::Op::CorrLoad)  // read and parsed by the loader's worker thread; the servo swaps the set in
        return m_loader.start(r.path, reply, cap) ? tcs::Exec::Background : tcs::Exec::Done;
    return m_base.execute(r, reply, cap);
}

bool NetBackend::completed(char* reply, std::size_t cap) {
    if (!m_base.completed(reply, cap)) return false;
    const CommandResult r = m_ctrl.lastResult();
    const std::size_t n = std::strlen(reply);
    if ((r == CommandResult::BusDown || r == CommandResult::NodeSilent) && n >= 2 && !std::strncmp(reply, "ERR", 3) &&
        m_net.recoveryRefusal()[0])
        textio::format(reply + n - 2, cap - (n - 2), ": %s\r\n", m_net.recoveryRefusal());
    return true;
}

void NetBackend::status(tcs::StatusSnapshot& out) {
    m_base.status(out);
    out.can0 = m_net.busStateName(0);
    out.can1 = m_net.busStateName(1);
}

Devices AcuProgram::devicesOf(canopen::MountNetwork& net, hal::Clock& clock, hal::CpuTimer& cpu) {
    Devices dev;
    net.fillDevices(dev);
    dev.clock = &clock;
    dev.cpu = &cpu;
    return dev;
}

AcuProgram::AcuProgram(hal::CanBus& can0, hal::CanBus& can1, hal::Clock& clock, hal::CpuTimer& cpu,
                       const MountSetup& setup)
    : m_can0(can0),
      m_can1(can1),
      m_clock(clock),
      m_geom(built(setup.geometry)),
      m_net(can0, can1, setup.network),
      m_ctrl(m_geom, devicesOf(m_net, clock, cpu), canopen::servoConfig(setup.servo), setup.modes, setup.safety,
             setup.aux_scale),
      m_backend(m_ctrl),
      m_net_backend(m_backend, m_ctrl, m_net),
      m_loader(m_corr, m_set_text, sizeof m_set_text),
      m_bridge_backend(m_bridge),
      m_tcs_backend(m_bridge_backend, m_loader),
      m_tcs(m_io, m_tcs_backend),
      m_pump(m_bridge, m_net_backend),
      m_log("hexacu: "),
      m_writer(m_log),
      m_acu(*this, &m_ctrl) {
    m_tcs.setReplyObserver(&AcuProgram::onReply, this);
    Devices dev = devicesOf(m_net, clock, cpu);
    m_ctrl.servo().attachSensors(dev.temperatures, dev.weather);  // thermal and refraction from the sensor node
    m_ctrl.servo().setNominalParams(setup.geometry);
    m_ctrl.servo().setCorrections(&m_corr);
    m_backend.configureSite(setup.site);
}

bool AcuProgram::setupCorrections(const char* set_dir, const char* state_file, const char* boot_set, char* why,
                                  std::size_t cap) {
    if (!m_loader.setDirectory(set_dir, why, cap)) return false;
    m_loader.setStateFile(state_file);
    const int active = m_loader.loadActive(why, cap);
    if (active < 0) return false;
    if (active == 0 && boot_set && *boot_set && !m_loader.loadFile(boot_set, why, cap)) return false;
    if (m_corr.swapIfPending()) m_ctrl.servo().setCorrections(&m_corr);  // in force from the first tick, its switches too
    if (m_loader.activePath()[0])
        std::printf("hexacu: correction set %s (generation %u)\n", m_loader.activePath(), m_corr.generation());
    return true;
}

void AcuProgram::powerOn(std::int64_t now_ns) {
    if (m_nodes) m_nodes->powerOn(now_ns);
}

void AcuProgram::afterTransmit(std::int64_t now_ns) {
    if (m_nodes) m_nodes->afterTransmit(now_ns);
}

bool AcuProgram::listen(const char* listen, const char* allow, char* why, std::size_t cap) {
    std::uint32_t addr = 0;
    std::uint16_t port = 0;
    if (!hal::parseIpv4Port(listen, addr, port)) {
        std::snprintf(why, cap, "--listen is not A.B.C.D:PORT: '%s'", listen);
        return false;
    }
    char reason[tcs::kMaxReason] = {};
    if (!m_tcs.allowlist().parse(allow ? allow : "127.0.0.0/8", reason)) {
        std::snprintf(why, cap, "--allow: %s", reason);
        return false;
    }
    if (m_io.listen(addr, port) != hal::Status::Ok) {
        std::snprintf(why, cap, "cannot listen on %s: %s", listen, std::strerror(m_io.lastErrno()));
        return false;
    }
    std::printf("hexacu: TCS interface on %u.%u.%u.%u:%u (allow %s)\n", (addr >> 24) & 255u, (addr >> 16) & 255u,
                (addr >> 8) & 255u, addr & 255u, m_io.port(), allow ? allow : "127.0.0.0/8");
    m_listening = true;
    return true;
}

bool AcuProgram::openLogs(const LogSettings& s, char* why, std::size_t cap) {
    if (!s.dir) return true;
    if (!m_writer.open(s, why, cap)) return false;
    std::printf("hexacu: logs in %s (events.log, telemetry.log; %llu bytes x %d files each)\n", s.dir,
                static_cast<unsigned long long>(s.max_bytes), s.files);
    return true;
}

// Every reply to a TCS command into the event log, synced (polls, STATUS and PING, are not logged): from
// the TCS thread through the bridge, posted by the loop (the event log's one writer).
void AcuProgram::onReply(void* self, std::uint32_t peer, const char* command, const char* reply, std::size_t len) {
    auto* p = static_cast<AcuProgram*>(self);
    if (!std::strncmp(command, "STATUS", 6) || !std::strncmp(command, "PING", 4)) return;
    (void)p->m_bridge_backend.postReply(peer, command, reply, len);
}

void* AcuProgram::tcsMain(void* self) {
    static_cast<AcuProgram*>(self)->tcsLoop();
    return nullptr;
}

namespace {
// SIGTERM (systemctl stop) or SIGINT: the signal's number, read by the loop once a cycle.
volatile std::sig_atomic_t g_stop_signal = 0;
void onStopSignal(int sig) { g_stop_signal = sig; }
}  // namespace

// The TCS thread: from the loop's first running tick (clients wait in the listen backlog until then,
// as when the loop polled the server) the server every kTcsPollNs, on its own clock (CLOCK_MONOTONIC:
// rate limits, idle timeouts and subscriptions in real time, also under rt-check --clock sim).
void AcuProgram::tcsLoop() {
    while (m_tcs_run.load(std::memory_order_acquire) && !m_bridge.serving.load(std::memory_order_acquire))
        helperPause(kTcsPollNs);
    hal::PosixClock clock;  // not m_clock, which may be the simulated one
    // Polls on the helpers' phase, every kTcsPollNs: half a poll period from every loop deadline.
    std::int64_t next = helperPhaseAtOrAfter(clock.monotonicNs());
    while (m_tcs_run.load(std::memory_order_acquire)) {
        const std::int64_t now = clock.monotonicNs();
        m_bridge_backend.setNow(now);
        m_tcs.poll(now);
        m_bridge.remote.store(m_tcs.remote(), std::memory_order_relaxed);
        next += kTcsPollNs;
        if (next <= now) next += ((now - next) / kTcsPollNs + 1) * kTcsPollNs;  // fell behind: no burst, same phase
        (void)clock.waitUntil(next);  // resumed after signals; fails only with a bad time
    }
}

int AcuProgram::run(const AcuProgramOptions& opt, WakeObserver observe, void* observe_ctx) {
    // The backend also without a TCS when the telemetry is logged (the records come through it).
    if (m_listening || m_writer.isOpen()) m_acu.attachTcs(&m_backend, m_listening ? &m_pump : nullptr);
    m_pump.setLog(&m_log);
    m_acu.attachLog(&m_log);
    m_acu.attachEop(&m_eop_feed);
    m_log.setClock(&m_clock);
    const bool writer = m_writer.isOpen() || m_iers;
    if (m_writer.isOpen()) m_acu.attachRecorder(&m_writer);
    if (writer) {
        m_writer.attachIers(m_iers, &m_eop_feed, &m_clock);
        m_log.setSink(&m_writer);
    }
    m_acu.setSequence(opt.sequence);
    std::printf("hexacu: buses %s %s%s, booting\n", m_can0.name(), m_can1.name(),
                m_nodes ? " (simulated nodes, hexsim rt-check)" : "");
    std::fflush(stdout);
    char why[200];
    // The helpers are started first (before the trap: stacks; before SCHED_FIFO: nothing inherits it):
    // the log writer (it drains the event log too) or the event log's own drain.
    if (resolveLoopCpu(opt.rt, why, sizeof why) < 0 ||
        !(writer ? m_writer.start(opt.rt, why, sizeof why) : m_log.startThread(opt.rt, why, sizeof why))) {
        std::fprintf(stderr, "hexacu: %s\n", why);
        return 2;
    }
    // The loader's worker (SCHED_OTHER at nice 10 of its own accord) off the loop's CPU too: on a kernel
    // without full preemption its read() of a large file would hold that CPU.
    if (!m_loader.workerRunning())
        std::fprintf(stderr, "hexacu: warning: CORR LOAD refused: the correction loader has no worker thread\n");
    else if (!placeHelperThread(m_loader.workerHandle(), opt.rt, "hexacu-corr", why, sizeof why))
        std::fprintf(stderr, "hexacu: warning: %s\n", why);
    // The TCS server's thread: the loop only pumps the bridge (no socket call in the cycle).
    if (m_listening) {
        m_tcs_run.store(true, std::memory_order_release);
        if (!startHelperThread(m_tcs_thread, &AcuProgram::tcsMain, this, opt.rt, "hexacu-tcs", why, sizeof why)) {
            m_tcs_run.store(false);
            m_writer.stop();
            m_log.stop();
            std::fprintf(stderr, "hexacu: %s\n", why);
            return 2;
        }
        m_tcs_started = true;
    }
    m_rt = enterLoopThread(opt.rt);
    printRtWarnings(m_rt, "hexacu: ");
    printRtState(m_rt, "hexacu: ");
    std::fflush(stdout);
    // The loop's deadlines on their phase, clear of the kernel's tick and of the helpers' wake-ups.
    const std::int64_t t0 = loopPhaseAtOrAfter(m_clock.monotonicNs(), opt.rt.phase_ns);
    if (opt.duration_s > 0) m_acu.setEnd(t0 + static_cast<std::int64_t>(opt.duration_s * 1e9));
    // An orderly stop on SIGTERM or SIGINT: the drives quick-stopped and the logs closed, as at the
    // end of --duration (exit 0), instead of dying with the drives enabled.
    struct sigaction sa {};
    sa.sa_handler = onStopSignal;
    sa.sa_flags = SA_RESTART;  // the helper threads' reads and writes resume; sleeps return EINTR and retry
    sigemptyset(&sa.sa_mask);
    (void)sigaction(SIGTERM, &sa, nullptr);  // cannot fail for these signals and a valid handler
    (void)sigaction(SIGINT, &sa, nullptr);
    (void)m_clock.waitUntil(t0);  // an error shows at the first deadline's wait, which ends the run
    m_acu.start(t0);
    alloc_trap::arm("hexacu: 5 ms loop");
    const bool ok = runRealTime(m_acu, m_clock, m_stats, observe, observe_ctx, opt.counters, &g_stop_signal);
    alloc_trap::disarm();
    if (g_stop_signal) std::printf("hexacu: %s: drives stopped\n", g_stop_signal == SIGTERM ? "SIGTERM" : "SIGINT");
    if (m_tcs_started) {
        m_tcs_run.store(false, std::memory_order_release);
        (void)pthread_join(m_tcs_thread, nullptr);  // within one kTcsPollNs
        m_tcs_started = false;
    }
    m_writer.stop();
    m_log.stop();
    const int code = ok ? m_acu.exitCode() : 2;
    report(code);
    return code;
}

void AcuProgram::report(int exit_code) {
    if (m_log.dropped() > 0) std::printf("hexacu: %u console lines dropped (log ring full)\n", m_log.dropped());
    if (m_writer.telemetryDropped() > 0)
        std::printf("hexacu: %u telemetry records not logged (ring full)\n", m_writer.telemetryDropped());
    textio::print("hexacu: exit %d after %llu ticks, missed %u, max wake latency %.3f ms, max cycle %.3f ms\n", exit_code,
                static_cast<unsigned long long>(m_stats.cycles), m_stats.missed,
                static_cast<double>(m_stats.max_wake_latency_ns) / 1e6, static_cast<double>(m_stats.max_cycle_ns) / 1e6);
    if (m_listening) {
        const tcs::BridgeCounters& b = m_pump.counters();
        textio::print("hexacu: TCS thread: %llu commands through the bridge, forwarded to executed max %.3f ms mean %.3f ms, "
                    "busy retries %u, log lines dropped %u\n",
                    static_cast<unsigned long long>(b.requests), static_cast<double>(b.max_request_age_ns) / 1e6,
                    b.requests ? static_cast<double>(b.sum_request_age_ns) / 1e6 / static_cast<double>(b.requests) : 0.0,
                    b.busy_retries, b.log_dropped);
    }
    const canopen::MasterStats& m0 = m_net.master0().stats();
    std::printf("hexacu: can0 sync %llu rx %llu bad %u unknown %u queue-full %u\n",
                static_cast<unsigned long long>(m0.sync_sent), static_cast<unsigned long long>(m0.rx_frames),
                m0.bad_frames, m0.unknown_cob, m0.tx_queue_full);
}

}  // namespace fw
