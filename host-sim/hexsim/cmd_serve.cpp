// hexsim serve [--config FILE] [--listen ADDR:PORT] [--allow CIDR,...] [--watch CIDR,...] [--set-dir DIR] [--idle-timeout S]
// [--start stow|neutral] [--duration S]: the controller with the simulated mount in real time (one 5 ms
// tick per 5 ms of wall time), serving the TCS interface (docs/icd.md), with the simulator-only SIM FAULT
// and CORR LOAD (files from --set-dir only, read by fw::CorrLoader's worker, firmware/corr_loader.*) commands.
#include <signal.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "firmware/corr_loader.hpp"
#include "firmware/tcs/controller_backend.hpp"
#include "hal/tcp_server.hpp"
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/mount_file.hpp"
#include "host-sim/sim/sim_board.hpp"
#include "kinematics/sky.hpp"

namespace {
volatile sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }


// The simulation's backend: the controller's (by composition: it is built without RTTI) plus the
// simulator's fault injection (SIM FAULT).
class ServeBackend final : public fw::tcs::Backend {
public:
    explicit ServeBackend(sim::SimBoard& b) : m_board(b), m_base(b.controller()) {}
    fw::tcs::ControllerBackend& base() { return m_base; }
    bool completed(char* reply, std::size_t cap) override { return m_base.completed(reply, cap); }

    fw::tcs::Exec execute(const fw::tcs::Request& r, char* reply, std::size_t cap) override {
        using fw::tcs::Op;
        if (r.op == Op::SimFault) {
            m_board.plants()[static_cast<std::size_t>(r.jack - 1)].injectFault(static_cast<std::uint16_t>(r.fault_code));
            std::snprintf(reply, cap, "OK SIM FAULT %d 0x%04x\r\n", r.jack, r.fault_code);
            return fw::tcs::Exec::Done;
        }
        if (r.op == Op::CorrLoad)  // read and parsed by the loader's worker thread, never here
            return m_loader.start(r.path, reply, cap) ? fw::tcs::Exec::Background : fw::tcs::Exec::Done;
        return m_base.execute(r, reply, cap);
    }
    bool backgroundDone(char* reply, std::size_t cap) override { return m_loader.done(reply, cap); }

    void status(fw::tcs::StatusSnapshot& out) override { m_base.status(out); }
    fw::CorrLoader& loader() { return m_loader; }

private:
    sim::SimBoard& m_board;
    fw::tcs::ControllerBackend m_base;
    // The parser's own cap (corr::kMaxFileBytes); the pages are touched only as far as a file fills them.
    std::unique_ptr<char[]> m_text{new char[corr::kMaxFileBytes]};
    fw::CorrLoader m_loader{m_board.corrections(), m_text.get(), corr::kMaxFileBytes};
};

int usage(const char* why) {
    std::fprintf(stderr, "hexsim serve: %s (usage: hexsim serve --help)\n", why);
    return 2;
}

std::int64_t nowNs(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

int cmdServe(int argc, char** argv) {
    std::string listen = "127.0.0.1:7700", allow = "127.0.0.0/8", watch, set_dir, config;
    fw::tcs::TcsConfig tcfg;
    bool stowed = true;
    double duration = 0;
    bool seen_listen = false, seen_allow = false;
    for (int a = 0; a < argc; ++a) {
        std::string o = argv[a];
        if (a + 1 >= argc) return usage(("'" + o + "' needs a value or is unknown").c_str());
        const std::string v = argv[++a];
        if (o == "--listen" && !seen_listen) { listen = v; seen_listen = true; }
        else if (o == "--allow" && !seen_allow) { allow = v; seen_allow = true; }
        else if (o == "--start") {
            if (v == "stow") stowed = true;
            else if (v == "neutral") stowed = false;
            else return usage(("--start wants stow or neutral, not '" + v + "'").c_str());
        } else if (o == "--duration") {
            char* end = nullptr;
            duration = std::strtod(v.c_str(), &end);
            if (*end || v.empty() || !(duration >= 0) || !std::isfinite(duration))
                return usage(("--duration is not a number of seconds >= 0: '" + v + "'").c_str());
        } else if (o == "--set-dir") set_dir = v;
        else if (o == "--watch") watch = v;
        else if (o == "--config" && config.empty()) config = v;
        else if (o == "--idle-timeout") {
            if (!sim::parseNumber(v.c_str(), tcfg.idle_timeout_s) || !(tcfg.idle_timeout_s >= 0) ||
                tcfg.idle_timeout_s > fw::tcs::TcsServer::kMaxIdleTimeoutS)
                return usage(("--idle-timeout is not a number of seconds in 0..1e6: '" + v + "'").c_str());
        } else return usage(("unknown or repeated option '" + o + "'").c_str());
    }
    // The configured mount (docs/configuration.md): its TCS address, allowlist and set directory unless
    // the options name others, its boot set, its geometry, calibration, limits and site.
    std::unique_ptr<sim::MountFile> mount;
    if (!config.empty()) {
        mount.reset(new sim::MountFile());
        std::string err;
        if (!sim::loadMountFile(config, *mount, err)) return usage(err.c_str());
        if (!seen_listen) listen = mount->cfg.tcs_listen;
        if (!seen_allow) allow = mount->cfg.tcs_allow;
        if (set_dir.empty()) set_dir = mount->cfg.set_dir;
        if (listen == "off") return usage("hexsim serve serves the TCS: the configuration's tcs_listen is off (give --listen)");
    }
    std::uint32_t addr = 0;
    std::uint16_t port = 0;
    if (!hal::parseIpv4Port(listen.c_str(), addr, port)) return usage(("--listen is not A.B.C.D:PORT: '" + listen + "'").c_str());

    sim::SimConfig cfg;
    cfg.start_stowed = stowed;
    // The simulated controller's task times are not the target's: on a shared host a descheduled
    // tick would trip the supervisor's overrun watchdog. Deterministic timer here.
    cfg.real_cpu_timer = false;
    cfg.canopen = mount != nullptr;  // the configured mount over its node ids and drivers' scales, as on the target
    if (mount) sim::applyMount(*mount, cfg);
    sim::SimBoard board(cfg);
    if (mount) board.controller().modes().tracker().setSite(mount->setup.site, 0.0);
    board.clock().setUtc(nowNs(CLOCK_REALTIME));  // the controller's astronomy runs on real UTC here
    if (!board.init()) { std::fprintf(stderr, "hexsim: the controller could not establish its position\n"); return 1; }
    hal::TcpServer io;
    ServeBackend backend(board);
    fw::tcs::TcsServer tcs(io, backend, tcfg);
    // The lifecycle serves the TCS each cycle and hands it control at its first tick (docs/architecture.md).
    board.acu().attachTcs(&backend.base(), &tcs);
    char why[fw::tcs::kMaxReason] = {};
    if (!tcs.allowlist().parse(allow.c_str(), why)) return usage(why);
    if (!watch.empty() && !tcs.watchlist().parse(watch.c_str(), why)) return usage((std::string("--watch: ") + why).c_str());
    char dir_why[fw::kCorrPathBytes + 100];
    if (!backend.loader().setDirectory(set_dir.c_str(), dir_why, sizeof dir_why)) return usage(dir_why);
    if (mount && mount->cfg.corrections_file[0]) {  // the configured set, in force from the first tick
        if (!backend.loader().loadFile(mount->cfg.corrections_file, dir_why, sizeof dir_why))
            return usage((std::string("correction set refused, not starting: ") + dir_why).c_str());
        if (board.corrections().swapIfPending()) board.controller().servo().setCorrections(&board.corrections());
    }
    if (io.listen(addr, port) != hal::Status::Ok) {
        std::fprintf(stderr, "hexsim: cannot listen on %s: %s\n", listen.c_str(), std::strerror(io.lastErrno()));
        return 1;
    }
    std::printf("hexsim serve: listening on %u.%u.%u.%u:%u (allow %s), mount %s\n", (addr >> 24) & 255u, (addr >> 16) & 255u,
                (addr >> 8) & 255u, addr & 255u, io.port(), allow.c_str(), stowed ? "stowed" : "at neutral");
    std::fflush(stdout);
    struct sigaction sa{};
    sa.sa_handler = onSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    signal(SIGPIPE, SIG_IGN);

    const std::int64_t t0 = nowNs(CLOCK_MONOTONIC);
    std::int64_t next = t0;
    std::uint64_t slips = 0, over_budget = 0;
    std::int64_t worst_tick_ns = 0;  // the loop's own work per tick (poll, step, afterTick)
    std::uint32_t worst_tick = 0;
    std::int64_t worst_cpu_ns = 0, sum_cpu_ns = 0, ticks = 0;
    while (!g_stop) {
        const std::int64_t tick0 = nowNs(CLOCK_MONOTONIC), cpu0 = nowNs(CLOCK_THREAD_CPUTIME_ID);
        board.step();  // TCS poll on the controller's own UTC, tick, bus: one cycle of the lifecycle
        const std::int64_t tick_ns = nowNs(CLOCK_MONOTONIC) - tick0;
        const std::int64_t cpu_ns = nowNs(CLOCK_THREAD_CPUTIME_ID) - cpu0;  // without the time the thread was not running
        if (cpu_ns > worst_cpu_ns) worst_cpu_ns = cpu_ns;
        sum_cpu_ns += cpu_ns;
        ++ticks;
        if (tick_ns > worst_tick_ns) { worst_tick_ns = tick_ns; worst_tick = board.tick(); }
        if (tick_ns > fw::kTickNs) ++over_budget;
        next += fw::kTickNs;
        if (duration > 0 && (next - t0) * 1e-9 >= duration) break;
        const std::int64_t now = nowNs(CLOCK_MONOTONIC);
        if (now > next + fw::kTickNs) {
            // Fell behind (a descheduled process on a shared host): no catch-up burst, and the board's
            // UTC is re-anchored to the real one, as a stalled controller finds the sky moved on; without
            // it every slip would leave the mount tracking a sky that lags the reported UTC.
            ++slips;
            next = now;
            board.clock().setUtc(nowNs(CLOCK_REALTIME));
        }
        timespec ts{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
    const fw::tcs::TcsCounters& c = tcs.counters();
    std::printf("hexsim serve: %.1f s, %u ticks, %llu slips; clients %u (refused %u), lines %u, errors %u, rate-limited %u\n",
                board.timeS(), board.tick(), static_cast<unsigned long long>(slips), c.accepted, c.refused_clients, c.lines,
                c.errors, c.rate_limited);
    std::printf("hexsim serve: worst tick %.3f ms wall (tick %u), %.3f ms on the CPU, mean %.4f ms on the CPU (budget %.0f ms), %llu ticks over budget; idle closed %u, outside refused %u\n",
                worst_tick_ns * 1e-6, worst_tick, worst_cpu_ns * 1e-6, ticks ? sum_cpu_ns * 1e-6 / ticks : 0.0, fw::kTickNs * 1e-6, static_cast<unsigned long long>(over_budget), c.idle_closed,
                c.outside_refused);
    return 0;
}

const sim::CliRegistrar kRegServe(sim::hexsimCommands(),
                                  {"serve", cmdServe, "serve [--config FILE] [--listen ADDR:PORT] [--allow CIDR,...] [--watch CIDR,...] [--set-dir DIR] [--idle-timeout S] [--start stow|neutral] [--duration S]: the simulated mount in real time, serving the TCS interface (docs/icd.md)"});
}  // namespace
