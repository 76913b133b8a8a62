#include "firmware/acu_program.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "firmware/alloc_trap.hpp"

namespace fw {

kin::Geometry AcuProgram::built(const kin::GeometryParams& p) {
    kin::Geometry g;
    // The configuration's geometry was built when it was parsed; the default is checked by the tests.
    if (kin::buildGeometry(p, g) != kin::GeometryError::Ok) (void)kin::buildGeometry(kin::kDefaultGeometry, g);
    return g;
}

tcs::Exec AcuBackend::execute(const tcs::Request& r, char* reply, std::size_t cap) {
    if (r.op == tcs::Op::CorrLoad)  // read and parsed by the loader's worker thread, never in the loop
        return m_loader.start(r.path, reply, cap) ? tcs::Exec::Background : tcs::Exec::Done;
    return m_base.execute(r, reply, cap);
}

bool AcuBackend::completed(char* reply, std::size_t cap) {
    if (!m_base.completed(reply, cap)) return false;
    const CommandResult r = m_ctrl.lastResult();
    const std::size_t n = std::strlen(reply);
    if ((r == CommandResult::BusDown || r == CommandResult::NodeSilent) && n >= 2 && !std::strncmp(reply, "ERR", 3) &&
        m_net.recoveryRefusal()[0])
        std::snprintf(reply + n - 2, cap - (n - 2), ": %s\r\n", m_net.recoveryRefusal());
    return true;
}

void AcuBackend::status(tcs::StatusSnapshot& out) {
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
      m_loader(m_corr, m_set_text, sizeof m_set_text),
      m_tcs_backend(m_backend, m_loader, m_ctrl, m_net),
      m_tcs(m_io, m_tcs_backend),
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

// Every reply to a TCS command into the event log, synced (polls, STATUS and PING, are not logged).
void AcuProgram::onReply(void* self, std::uint32_t peer, const char* command, const char* reply, std::size_t len) {
    auto* p = static_cast<AcuProgram*>(self);
    if (!std::strncmp(command, "STATUS", 6) || !std::strncmp(command, "PING", 4)) return;
    while (len > 0 && (reply[len - 1] == '\n' || reply[len - 1] == '\r')) --len;
    p->m_log.postDurable(EventLog::Stream::File, "tcs %u.%u.%u.%u '%s' -> %.*s", (peer >> 24) & 255u, (peer >> 16) & 255u,
                         (peer >> 8) & 255u, peer & 255u, command, static_cast<int>(len > 120 ? 120 : len), reply);
}

int AcuProgram::run(const AcuProgramOptions& opt, WakeObserver observe, void* observe_ctx) {
    // The backend also without a TCS when the telemetry is logged (the records come through it).
    if (m_listening || m_writer.isOpen()) m_acu.attachTcs(&m_backend, m_listening ? &m_tcs : nullptr);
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
    m_rt = enterLoopThread(opt.rt);
    printRtWarnings(m_rt, "hexacu: ");
    printRtState(m_rt, "hexacu: ");
    std::fflush(stdout);
    const std::int64_t t0 = m_clock.monotonicNs();
    if (opt.duration_s > 0) m_acu.setEnd(t0 + static_cast<std::int64_t>(opt.duration_s * 1e9));
    m_acu.start(t0);
    alloc_trap::arm("hexacu: 5 ms loop");
    const bool ok = runRealTime(m_acu, m_clock, m_stats, observe, observe_ctx, opt.counters);
    alloc_trap::disarm();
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
    std::printf("hexacu: exit %d after %llu ticks, missed %u, max wake latency %.3f ms, max cycle %.3f ms\n", exit_code,
                static_cast<unsigned long long>(m_stats.cycles), m_stats.missed,
                static_cast<double>(m_stats.max_wake_latency_ns) / 1e6, static_cast<double>(m_stats.max_cycle_ns) / 1e6);
    const canopen::MasterStats& m0 = m_net.master0().stats();
    std::printf("hexacu: can0 sync %llu rx %llu bad %u unknown %u queue-full %u\n",
                static_cast<unsigned long long>(m0.sync_sent), static_cast<unsigned long long>(m0.rx_frames),
                m0.bad_frames, m0.unknown_cob, m0.tx_queue_full);
}

}  // namespace fw
