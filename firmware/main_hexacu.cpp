// The target binary: `hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow] [--duration S]
// [--listen ADDR:PORT|off] [--allow CIDR,...]` (the TCS on 127.0.0.1:7700 unless told), or `hexacu --rt-check SECONDS [--start stow|neutral] [--sequence ...]
// [--listen ...]`: the same loop against the simulated nodes on the in-process bus (hal::SimCanNetwork,
// sim::SimMountNodes, plants stepped at each SYNC, starting stowed or at neutral), printing the wake-up
// latency distribution and the missed deadlines (docs/performance.md). Board file of the target: SocketCAN buses, the CANopen MountNetwork, the
// fw::Controller on its devices, the TCS interface (docs/icd.md: fw::tcs::TcsServer on
// hal::TcpServer, polled each running cycle before the controller's tick; control goes to the TCS once the
// sequence, if any, is done), mlockall + SCHED_FIFO when permitted, the 5 ms loop on PosixClock
// (clock_nanosleep TIMER_ABSTIME) via fw::TickLoop; aborts on any heap call after initialisation.
// Exit: 0 done, 2 bad usage / no bus / cannot listen, 3 node lost (heartbeat), 4 boot failed.
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "firmware/canopen/mount_network.hpp"
#include "firmware/controller.hpp"
#include "firmware/scheduler.hpp"
#include "firmware/tcs/controller_backend.hpp"
#include "firmware/tcs/tcs_server.hpp"
#include "hal/text_file.hpp"
#include "textio/text_check.hpp"
#include "hal/posix_clock.hpp"
#include "hal/sim_can_bus.hpp"
#include "hal/socketcan.hpp"
#include "hal/tcp_server.hpp"
#include "host-sim/can_nodes.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/ik.hpp"

namespace {
bool g_heap_locked = false;
}

// No heap after initialisation (DESIGN.md section 5). Linked with -Wl,--wrap=malloc,--wrap=calloc,
// --wrap=realloc,--wrap=free (mk/can.mk, mk/perf.mk): every C heap call of the program's own objects (and
// of libc itself in the static build) comes here; operator new/delete are replaced below, so C++
// allocations made from inside libstdc++.so are caught too. Once the loop runs, any of them aborts.
// Only hexacu's link references __wrap_malloc, so this object is never pulled into another program.
extern "C" void* __real_malloc(std::size_t n);
extern "C" void* __real_calloc(std::size_t n, std::size_t s);
extern "C" void* __real_realloc(void* p, std::size_t n);
extern "C" void __real_free(void* p);
namespace {
[[noreturn]] void heapTrap(const char* call) {
    g_heap_locked = false;
    static const char head[] = "hexacu: heap allocation after init (";
    static const char tail[] = "), aborting\n";
    (void)!fwrite(head, 1, sizeof head - 1, stderr);
    (void)!fwrite(call, 1, std::strlen(call), stderr);
    (void)!fwrite(tail, 1, sizeof tail - 1, stderr);
    abort();
}
void* newOrDie(std::size_t n) {
    if (g_heap_locked) heapTrap("operator new");
    void* p = __real_malloc(n ? n : 1);
    if (!p) {
        static const char msg[] = "hexacu: out of memory in operator new, aborting\n";
        (void)!fwrite(msg, 1, sizeof msg - 1, stderr);
        abort();
    }
    return p;
}
void deleteChecked(void* p) {
    if (!p) return;
    if (g_heap_locked) heapTrap("operator delete");
    __real_free(p);
}
}  // namespace
extern "C" void* __wrap_malloc(std::size_t n) {
    if (g_heap_locked) heapTrap("malloc");
    return __real_malloc(n);
}
extern "C" void* __wrap_calloc(std::size_t n, std::size_t s) {
    if (g_heap_locked) heapTrap("calloc");
    return __real_calloc(n, s);
}
extern "C" void* __wrap_realloc(void* p, std::size_t n) {
    if (g_heap_locked) heapTrap("realloc");
    return __real_realloc(p, n);
}
extern "C" void __wrap_free(void* p) {
    if (p && g_heap_locked) heapTrap("free");
    __real_free(p);
}
// -fno-exceptions here: an allocation failure aborts instead of throwing std::bad_alloc.
void* operator new(std::size_t n) { return newOrDie(n); }
void* operator new[](std::size_t n) { return newOrDie(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return newOrDie(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return newOrDie(n); }
void operator delete(void* p) noexcept { deleteChecked(p); }
void operator delete[](void* p) noexcept { deleteChecked(p); }
void operator delete(void* p, std::size_t) noexcept { deleteChecked(p); }
void operator delete[](void* p, std::size_t) noexcept { deleteChecked(p); }
void* operator new(std::size_t n, std::align_val_t al) {
    if (g_heap_locked) heapTrap("operator new (aligned)");
    void* p = nullptr;
    const std::size_t a = static_cast<std::size_t>(al) < sizeof(void*) ? sizeof(void*) : static_cast<std::size_t>(al);
    if (posix_memalign(&p, a, n ? n : 1) != 0) heapTrap("operator new (aligned): out of memory");
    return p;
}
void* operator new[](std::size_t n, std::align_val_t al) { return operator new(n, al); }
void operator delete(void* p, std::align_val_t) noexcept { deleteChecked(p); }
void operator delete[](void* p, std::align_val_t) noexcept { deleteChecked(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { deleteChecked(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { deleteChecked(p); }

namespace {

const char* const kUsage =
    "usage: hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow] [--duration S]\n"
    "              [--listen ADDR:PORT|off (default 127.0.0.1:7700)] [--allow CIDR,...]\n"
    "       hexacu --rt-check SECONDS [--start stow|neutral] [--sequence ...] [--listen ADDR:PORT [--allow CIDR,...]]\n";

// Bad input: one line on stderr, exit 2 (-h / --help prints kUsage on stdout, exit 0).
int usage(const char* why) {
    std::fprintf(stderr, "hexacu: %s (usage: hexacu --help)\n", why);
    return 2;
}

// The configuration file (`sequence SPEC`, `duration S`, each at most once, '#' comments) through the
// bounded reader: a regular file of at most 16 KiB, no NUL byte, lines under 256 bytes; errors name
// FILE:LINE. Read once, before the loop starts.
constexpr std::size_t kConfigMaxBytes = 16384;
constexpr std::size_t kConfigMaxLine = 255;
char g_config_text[kConfigMaxBytes];

// --rt-check: wake-up latency histogram, 100 ns bins up to 20 ms (allocated before the loop).
constexpr std::int64_t kLatBinNs = 100;
constexpr std::size_t kLatBins = 200'000;
struct LatencyHistogram {
    std::uint32_t* bins = nullptr;
    std::uint64_t n = 0, over = 0;
    std::int64_t max_ns = 0;
    double sum_ns = 0;
    void add(std::int64_t ns) {
        const std::size_t b = static_cast<std::size_t>(ns / kLatBinNs);
        if (b < kLatBins) ++bins[b];
        else ++over;
        ++n;
        sum_ns += static_cast<double>(ns);
        if (ns > max_ns) max_ns = ns;
    }
    // Upper edge of the bin holding quantile q, us (the maximum when in the overflow).
    double quantileUs(double q) const {
        const double want = q * static_cast<double>(n);
        double acc = 0;
        for (std::size_t b = 0; b < kLatBins; ++b) {
            acc += bins[b];
            if (acc >= want && acc > 0) {
                const double edge = static_cast<double>((b + 1) * kLatBinNs);
                return (edge < static_cast<double>(max_ns) ? edge : static_cast<double>(max_ns)) / 1e3;
            }
        }
        return static_cast<double>(max_ns) / 1e3;
    }
};

struct Step {
    fw::Command cmd;
};
constexpr std::uint32_t kHandoverId = 0xFFFFu;  // command id of the hand-over to the TCS (steps are 1..16)

struct App {
    hal::PosixClock clock;
    hal::MonotonicCpuTimer cpu;
    hal::SocketCan can0, can1;
    hal::CanBus* bus0 = &can0;
    hal::CanBus* bus1 = &can1;
    sim::SimMountNodes* nodes = nullptr;  // --rt-check: the simulated nodes, run after each cycle
    kin::Geometry geom;
    fw::canopen::MountNetwork* net = nullptr;
    fw::Controller* ctrl = nullptr;
    fw::tcs::ControllerBackend* be = nullptr;  // every command goes through it (one in the queue at a time)
    fw::tcs::TcsServer* tcs = nullptr;         // --listen: polled before each running tick
    bool handover_sent = false, handover_shown = false;  // --listen: SetRemote after the sequence, its result
    enum class Phase { Boot, Settle, Running, Stopping, Done } phase = Phase::Boot;
    std::uint32_t settle_cycles = 0;
    int exit_code = 0;
    std::uint32_t tick = 0;
    std::uint32_t stop_ticks = 0;
    Step steps[16];
    int step_count = 0, step_pos = 0;
    bool step_started = false;
    bool result_shown = false;
    int faults_shown = 0;  // entries of the supervisor's fault log already printed
    std::int64_t t0 = 0, end_ns = 0;
    std::uint64_t cycles = 0;
};

App g_app;

void printEvents(App& a) {
    fw::canopen::Event e;
    char buf[200];
    for (int b = 0; b < 2; ++b) {
        fw::canopen::Master& m = b == 0 ? a.net->master0() : a.net->master1();
        const char* name = b == 0 ? a.bus0->name() : a.bus1->name();
        while (m.popEvent(e)) {
            fw::canopen::formatEvent(e, name, buf, sizeof buf);
            std::fprintf(stderr, "hexacu: %.3f s %s\n", (e.time_ns - a.t0) / 1e9, buf);
        }
    }
}

// Every new entry of the supervisor's fault log (first cause and every later one), once.
void printFaults(App& a) {
    if (!a.ctrl) return;
    const safety::FaultLog& log = a.ctrl->safety().supervisor().log();
    if (log.size() < a.faults_shown) a.faults_shown = 0;  // cleared by a reset
    for (; a.faults_shown < log.size(); ++a.faults_shown) {
        const safety::FaultEntry& e = log.at(a.faults_shown);
        std::printf("hexacu: %.3f s safety fault %s (index %d, value %g, limit %g)\n", (e.time_ns - a.t0) / 1e9,
                    safety::causeName(e.cause), e.index, e.value, e.limit);
    }
}

// The one task of the outer table: bus in, controller tick, bus out.
void taskCycle(void* p) {
    App& a = *static_cast<App*>(p);
    const std::int64_t now = a.clock.monotonicNs();
    a.net->poll(now);
    ++a.cycles;
    switch (a.phase) {
        case App::Phase::Boot:
            if (a.net->bootFailed()) {
                std::fprintf(stderr, "hexacu: boot failed; drives stay disabled\n");
                a.exit_code = 4;
                a.phase = App::Phase::Stopping;
            } else if (a.net->bootDone() && a.cycles > 2) {
                const bool ok = a.ctrl->init();
                std::printf("hexacu: boot done in %.3f s, controller init %.1f ms\n", (now - a.t0) / 1e9,
                            (a.clock.monotonicNs() - now) / 1e6);
                if (!ok) {
                    std::fprintf(stderr, "hexacu: controller init failed (position unknown)\n");
                    a.exit_code = 4;
                    a.phase = App::Phase::Stopping;
                } else {
                    a.phase = App::Phase::Settle;
                }
            } else if (now - a.t0 > 5'000'000'000LL) {
                std::fprintf(stderr, "hexacu: boot timed out\n");
                a.exit_code = 4;
                a.phase = App::Phase::Stopping;
            }
            break;
        case App::Phase::Settle:
            // The init (cold FK, drive enable) may overrun the cycle, and the cycle after it then starts
            // right after its SYNC, before any node could answer: the controller's first tick waits two
            // cycles for readings that answer a SYNC sent after the init (drives hold zero velocity).
            if (++a.settle_cycles >= 2) a.phase = App::Phase::Running;
            break;
        case App::Phase::Running:
            if (a.tcs) {
                if (!a.handover_sent && a.step_pos == a.step_count) {
                    // The operator's sequence (if any) is done: control goes to the TCS (the controller
                    // starts local). Submitted before the poll, so the TCS's first command comes after it.
                    fw::Command remote;
                    remote.kind = fw::Command::Kind::SetRemote;
                    remote.source = fw::Source::Local;
                    remote.id = kHandoverId;
                    a.handover_sent = a.be->submitInternal(remote);
                }
                a.be->setUtcNs(a.clock.utcNs());
                a.tcs->poll(now);  // a command taken here reaches the controller in this tick
            }
            a.ctrl->runTick(a.tick++);
            a.be->afterTick();
            if (a.net->anyLost()) {
                std::fprintf(stderr, "hexacu: %.3f s node lost (heartbeat): quick stop, stopping\n", (now - a.t0) / 1e9);
                a.exit_code = 3;
                a.phase = App::Phase::Stopping;
                a.net->quickStopAll();
                break;
            }
            if (a.step_pos < a.step_count) {
                if (!a.step_started) {
                    a.steps[a.step_pos].cmd.id = static_cast<std::uint32_t>(a.step_pos + 1);
                    // The backend holds one command at a time: while a TCS command is in flight, next cycle.
                    if (a.ctrl->servo().state().enabled && a.be->submitInternal(a.steps[a.step_pos].cmd)) {
                        a.step_started = true;
                        a.result_shown = false;
                        std::printf("hexacu: %.3f s command %d submitted\n", (now - a.t0) / 1e9, a.step_pos);
                    }
                } else if (!a.result_shown && a.ctrl->lastResultId() == static_cast<std::uint32_t>(a.step_pos + 1)) {
                    a.result_shown = true;
                    std::printf("hexacu: %.3f s command %d: %s\n", (now - a.t0) / 1e9, a.step_pos,
                                fw::commandResultText(a.ctrl->lastResult()));
                } else if (a.result_shown && !a.ctrl->modes().moving() && a.tick % 20 == 0) {
                    std::printf("hexacu: %.3f s command %d done\n", (now - a.t0) / 1e9, a.step_pos);
                    ++a.step_pos;
                    a.step_started = false;
                    if (a.step_pos == a.step_count) std::printf("hexacu: sequence done\n");
                }
            } else if (a.tcs && a.handover_sent && !a.handover_shown && a.ctrl->lastResultId() == kHandoverId) {
                a.handover_shown = true;
                std::printf("hexacu: %.3f s control to the TCS: %s\n", (now - a.t0) / 1e9,
                            fw::commandResultText(a.ctrl->lastResult()));
            }
            if (a.end_ns && now >= a.end_ns) {
                a.phase = App::Phase::Stopping;
                a.net->quickStopAll();
            }
            break;
        case App::Phase::Stopping:
            a.net->quickStopAll();
            if (++a.stop_ticks >= 4) {
                a.net->stopAllNodes();
                a.phase = App::Phase::Done;
            }
            break;
        case App::Phase::Done: break;
    }
    printFaults(a);
    a.net->cycle(now);
    if (a.nodes) a.nodes->process(now, true);  // the SYNC just sent steps the plants
    printEvents(a);
    std::fflush(stdout);
}

bool parseSequence(App& a, const char* s) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s", s);
    for (char* tok = std::strtok(buf, ","); tok; tok = std::strtok(nullptr, ",")) {
        if (a.step_count == 16) return false;
        fw::Command c;
        double az, el, hp;
        if (std::strcmp(tok, "stow") == 0) c.kind = fw::Command::Kind::Stow;
        else if (std::strcmp(tok, "stop") == 0) c.kind = fw::Command::Kind::Stop;
        else if (std::sscanf(tok, "preset:%lf:%lf:%lf", &az, &el, &hp) == 3) {
            c.kind = fw::Command::Kind::Preset;
            c.az = az * kin::kDeg;
            c.el = el * kin::kDeg;
            c.hexpol = hp * kin::kDeg;
        } else {
            return false;
        }
        a.steps[a.step_count++].cmd = c;
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    App& a = g_app;
    const char* bus = nullptr;
    const char* config = nullptr;
    const char* listen = nullptr;
    const char* allow = nullptr;
    const char* start = nullptr;  // --rt-check: where the simulated plants start (stow by default)
    double duration_s = 0, rt_check_s = 0;
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (!std::strcmp(o, "-h") || !std::strcmp(o, "--help")) {
            std::fputs(kUsage, stdout);
            return 0;
        }
        bool known = false;
        for (const char* k : {"--bus", "--config", "--sequence", "--rt-check", "--listen", "--allow", "--start", "--duration"})
            known |= !std::strcmp(o, k);
        if (!known) return usage((std::string("unknown option '") + o + "'").c_str());
        if (i + 1 >= argc) return usage((std::string("option needs a value: ") + o).c_str());
        const char* v = argv[++i];
        if (!std::strcmp(o, "--bus")) bus = v;
        else if (!std::strcmp(o, "--config")) config = v;
        else if (!std::strcmp(o, "--sequence")) {
            if (!parseSequence(a, v)) return usage((std::string("bad --sequence '") + v + "'").c_str());
        } else if (!std::strcmp(o, "--rt-check")) {
            char* end = nullptr;
            rt_check_s = std::strtod(v, &end);
            if (*end || !(rt_check_s > 0) || rt_check_s > 86400)
                return usage((std::string("--rt-check takes seconds in (0, 86400]: '") + v + "'").c_str());
        } else if (!std::strcmp(o, "--listen") || !std::strcmp(o, "--allow")) {
            const char*& dst = o[2] == 'l' ? listen : allow;
            if (dst) return usage((std::string("repeated option '") + o + "'").c_str());
            dst = v;
        } else if (!std::strcmp(o, "--start")) {
            if (std::strcmp(v, "stow") && std::strcmp(v, "neutral"))
                return usage((std::string("--start wants stow or neutral, not '") + v + "'").c_str());
            start = v;
        } else if (!std::strcmp(o, "--duration")) {
            char* end = nullptr;
            duration_s = std::strtod(v, &end);
            if (*end || !(duration_s > 0)) return usage((std::string("--duration is not a positive number: '") + v + "'").c_str());
        } else {
            return usage((std::string("unknown option '") + o + "'").c_str());
        }
    }
    const bool rt = rt_check_s > 0;
    if (rt && bus) return usage("--rt-check runs on the simulated bus: give no --bus");
    if (start && !rt) return usage("--start places the simulated mount of --rt-check: not with --bus");
    if (!rt && !bus) return usage("--bus CAN0,CAN1 is required");
    if (config) {
        hal::RegularFile f;
        char why[hal::kFileReasonBytes] = {};
        std::size_t size = 0;
        if (!f.open(config, kConfigMaxBytes, why) || !f.readAll(g_config_text, why))
            return usage((std::string("config '") + config + "': " + why).c_str());
        size = f.size();
        f.close();
        textio::TextError te;
        auto bad = [&](int line, const std::string& reason) {
            return usage((std::string("config ") + config + ":" + std::to_string(line) + ": " + reason).c_str());
        };
        if (!textio::checkText(g_config_text, size, kConfigMaxBytes, kConfigMaxLine, te)) return bad(te.line, te.reason);
        textio::LineCursor cur(g_config_text, size);
        const char* text = nullptr;
        std::size_t n = 0;
        int seen_sequence = 0, seen_duration = 0;
        while (cur.next(text, n)) {
            char line[kConfigMaxLine + 1];
            std::memcpy(line, text, n);
            line[n] = '\0';
            if (char* hash = std::strchr(line, '#')) *hash = '\0';
            char key[64], val[192], extra[8];
            const int k = std::sscanf(line, "%63s %191s %7s", key, val, extra);
            if (k <= 0) continue;  // blank or comment
            if (k != 2) return bad(cur.line(), "expected KEY VALUE");
            if (!std::strcmp(key, "sequence")) {
                if (seen_sequence) return bad(cur.line(), "duplicate key 'sequence' (first on line " + std::to_string(seen_sequence) + ")");
                seen_sequence = cur.line();
                if (!parseSequence(a, val)) return bad(cur.line(), std::string("bad sequence '") + val + "'");
            } else if (!std::strcmp(key, "duration")) {
                if (seen_duration) return bad(cur.line(), "duplicate key 'duration' (first on line " + std::to_string(seen_duration) + ")");
                seen_duration = cur.line();
                char* end = nullptr;
                duration_s = std::strtod(val, &end);
                if (*end || !(duration_s > 0)) return bad(cur.line(), std::string("duration is not a positive number: '") + val + "'");
            } else {
                return bad(cur.line(), std::string("unknown config key '") + key + "'");
            }
        }
    }
    // The TCS interface (docs/icd.md): address and allowlist checked and the port bound before any bus
    // is opened; clients wait in the listen backlog until the controller runs.
    static hal::TcpServer io;
    fw::tcs::Allowlist allowlist;
    // On a bus the ACU serves its TCS by default (docs/icd.md); --rt-check only with --listen.
    if (listen && !std::strcmp(listen, "off")) listen = nullptr;
    else if (!listen && !rt) listen = "127.0.0.1:7700";
    if (allow && !listen) return usage("--allow is for the TCS interface: give --listen ADDR:PORT too");
    if (listen) {
        std::uint32_t addr = 0;
        std::uint16_t port = 0;
        if (!hal::parseIpv4Port(listen, addr, port))
            return usage((std::string("--listen is not A.B.C.D:PORT: '") + listen + "'").c_str());
        char why[fw::tcs::kMaxReason] = {};
        if (!allowlist.parse(allow ? allow : "127.0.0.0/8", why)) return usage((std::string("--allow: ") + why).c_str());
        if (io.listen(addr, port) != hal::Status::Ok)
            return usage((std::string("cannot listen on ") + listen + ": " + std::strerror(io.lastErrno())).c_str());
        std::printf("hexacu: TCS interface on %u.%u.%u.%u:%u (allow %s)\n", (addr >> 24) & 255u, (addr >> 16) & 255u,
                    (addr >> 8) & 255u, addr & 255u, io.port(), allow ? allow : "127.0.0.0/8");
    }
    kin::buildGeometry(kin::kDefaultGeometry, a.geom);
    LatencyHistogram lat, cyc;  // wake-up latency; each cycle's own execution time (TCS poll included)
    if (rt) {
        // The simulated nodes on the in-process bus, on the heap before init (they would add about
        // 0.4 MB to the target's bss as statics): the plants start stowed (or at neutral, --start
        // neutral) and step at each SYNC.
        if (a.step_count == 0 && !listen) parseSequence(a, "preset:120:45:0,preset:300:75:20,stow");
        duration_s = rt_check_s;
        auto* n0 = new hal::SimCanNetwork("can0", a.clock);
        auto* n1 = new hal::SimCanNetwork("can1", a.clock);
        a.bus0 = n0->attach();
        a.bus1 = n1->attach();
        hal::SimCanBus* s0 = n0->attach();
        hal::SimCanBus* s1 = n1->attach();
        kin::Pose pose;  // neutral: the identity pose (zenith, hexpol 0)
        if (!start || !std::strcmp(start, "stow")) pose.t = kin::Vec3(0, 0, a.geom.stow_dz);
        kin::LegSet legs;
        kin::inverseKinematics(a.geom, pose, legs);
        sim::JackPlantParams pp;
        pp.min_length_m = 2.79;  // the retracted stop 10 mm beyond stow, as in host-sim
        auto* plants = new std::array<sim::JackPlant, 6>;
        std::array<sim::JackPlant*, 6> pptr{};
        for (int i = 0; i < 6; ++i) {
            (*plants)[static_cast<std::size_t>(i)] = sim::JackPlant(pp, legs.length[i]);
            pptr[static_cast<std::size_t>(i)] = &(*plants)[static_cast<std::size_t>(i)];
        }
        a.nodes = new sim::SimMountNodes(pptr, *s0, *s1);
        lat.bins = static_cast<std::uint32_t*>(std::calloc(kLatBins, sizeof(std::uint32_t)));
        cyc.bins = static_cast<std::uint32_t*>(std::calloc(kLatBins, sizeof(std::uint32_t)));
        if (!lat.bins || !cyc.bins) return usage("--rt-check: no memory for the latency histogram");
    } else {
        char names[64];
        std::snprintf(names, sizeof names, "%s", bus);
        char* comma = std::strchr(names, ',');
        if (!comma) return usage((std::string("--bus needs two interfaces, CAN0,CAN1: '") + bus + "'").c_str());
        *comma = '\0';
        if (a.can0.open(names) != hal::Status::Ok) return usage(a.can0.errorText());
        if (a.can1.open(comma + 1) != hal::Status::Ok) return usage(a.can1.errorText());
    }

    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "hexacu: warning: mlockall failed (%s): pages may fault in the loop\n", std::strerror(errno));
    struct sched_param sp;
    std::memset(&sp, 0, sizeof sp);
    sp.sched_priority = 80;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
        std::fprintf(stderr, "hexacu: warning: SCHED_FIFO not permitted (%s): running at normal priority\n", std::strerror(errno));

    fw::canopen::NetworkParams np;
    if (rt) {
        // The in-process nodes run only when the loop does: a stall of the whole process (a loaded host;
        // 100 ms seen on the 2-core VM, over 500 ms with several builds running) silences the nodes and
        // the master together, which a heartbeat timeout would report as a lost node: here it measures the
        // host's scheduling, not the nodes. 5 s both ways (the master consumes the nodes' 50 ms
        // heartbeats, the drives the master's); the target's bus keeps 125 ms.
        np.master.heartbeat_timeout_num = 100;
        np.master.heartbeat_timeout_den = 1;
        np.timing.master_heartbeat_timeout_ms = 5000;
    }
    static fw::canopen::MountNetwork net(*a.bus0, *a.bus1, np);
    fw::Devices dev;
    net.fillDevices(dev);
    dev.clock = &a.clock;
    dev.cpu = &a.cpu;
    static fw::Controller ctrl(a.geom, dev, fw::canopen::servoConfig());
    ctrl.servo().attachSensors(dev.temperatures, dev.weather);  // thermal and refraction from the sensor node
    static fw::tcs::ControllerBackend backend(ctrl);
    a.net = &net;
    a.ctrl = &ctrl;
    a.be = &backend;
    static fw::tcs::TcsServer tcs(io, backend);
    if (listen) {
        tcs.allowlist() = allowlist;
        a.tcs = &tcs;
    }

    fw::Scheduler outer(a.cpu);
    const std::array<fw::TaskSpec, 1> table = {{{"cycle", 1, 0, 2000, &taskCycle, &a}}};
    if (outer.init(table) != hal::Status::Ok) return 2;
    fw::TickLoop loop(outer, a.clock);
    std::printf("hexacu: buses %s %s%s, booting\n", a.bus0->name(), a.bus1->name(), rt ? " (simulated nodes, --rt-check)" : "");
    std::fflush(stdout);
    a.t0 = a.clock.monotonicNs();
    a.end_ns = duration_s > 0 ? a.t0 + static_cast<std::int64_t>(duration_s * 1e9) : 0;
    if (a.nodes) a.nodes->powerOn(a.t0);
    net.startBoot(a.t0);
    loop.start(a.t0 + fw::kTickNs);
    std::uint64_t overdue = 0;  // cycles that ended after the next deadline
    g_heap_locked = true;
    while (a.phase != App::Phase::Done) {
        if (loop.step() != hal::Status::Ok) break;
        if (rt) {
            lat.add(outer.stats().last_wake_latency_ns);
            cyc.add(outer.stats().last_tick_exec_ns);
            if (a.clock.monotonicNs() > loop.nextDeadlineNs()) ++overdue;
        }
    }
    g_heap_locked = false;
    const fw::SchedulerStats& st = outer.stats();
    std::printf("hexacu: exit %d after %llu ticks, missed %u, max wake latency %.3f ms, max cycle %.3f ms\n", a.exit_code,
                static_cast<unsigned long long>(st.ticks_run), st.missed_ticks, st.max_wake_latency_ns / 1e6,
                st.max_tick_exec_ns / 1e6);
    const fw::canopen::MasterStats& m0 = net.master0().stats();
    std::printf("hexacu: can0 sync %llu rx %llu bad %u unknown %u queue-full %u\n",
                static_cast<unsigned long long>(m0.sync_sent), static_cast<unsigned long long>(m0.rx_frames),
                m0.bad_frames, m0.unknown_cob, m0.tx_queue_full);
    if (rt) {
        const fw::SchedulerStats& rs = outer.stats();
        std::printf("rt-check: %.1f s, %llu cycles of %lld us: wake-up latency (us) p50 %.1f p99 %.1f p99.9 %.1f max %.1f "
                    "mean %.1f; missed deadlines %u (late wake-ups %u, cycles ending after the next deadline %llu); "
                    "max cycle %.1f us\n",
                    rt_check_s, static_cast<unsigned long long>(lat.n), static_cast<long long>(fw::kTickNs / 1000),
                    lat.quantileUs(0.5), lat.quantileUs(0.99), lat.quantileUs(0.999), lat.max_ns / 1e3,
                    lat.n ? lat.sum_ns / static_cast<double>(lat.n) / 1e3 : 0.0, rs.missed_ticks, rs.late_wakeups,
                    static_cast<unsigned long long>(overdue), rs.max_tick_exec_ns / 1e3);
        std::printf("rt-check: cycle cost (us) p50 %.1f p99 %.1f p99.9 %.1f max %.1f mean %.1f\n", cyc.quantileUs(0.5),
                    cyc.quantileUs(0.99), cyc.quantileUs(0.999), cyc.max_ns / 1e3,
                    cyc.n ? cyc.sum_ns / static_cast<double>(cyc.n) / 1e3 : 0.0);
    }
    return a.exit_code;
}
