// The target binary: `hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow] [--duration S]`.
// Board file of the target: SocketCAN buses, the CANopen MountNetwork, the fw::Controller on its devices,
// mlockall + SCHED_FIFO when permitted, the 5 ms loop on PosixClock (clock_nanosleep TIMER_ABSTIME) via
// fw::TickLoop; aborts on any heap allocation after initialisation. Exit: 0 done, 2 bad usage / no bus,
// 3 node lost (heartbeat), 4 boot failed.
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
#include "hal/posix_clock.hpp"
#include "hal/socketcan.hpp"
#include "kinematics/geometry.hpp"

namespace {
bool g_heap_locked = false;
}

// No heap after initialisation (DESIGN.md section 5): linked with -Wl,--wrap=malloc (mk/can.mk), every
// malloc (operator new included) goes through here and aborts once the loop runs. Only hexacu's link
// references __wrap_malloc, so this object is never pulled into another program.
extern "C" void* __real_malloc(std::size_t n);
extern "C" void* __wrap_malloc(std::size_t n) {
    if (g_heap_locked) {
        static const char msg[] = "hexacu: heap allocation after init, aborting\n";
        (void)!fwrite(msg, 1, sizeof msg - 1, stderr);
        abort();
    }
    return __real_malloc(n);
}

namespace {

int usage(const char* why) {
    std::fprintf(stderr, "hexacu: %s\nusage: hexacu --bus CAN0,CAN1 [--config FILE] [--sequence preset:AZ:EL:HP,stow] [--duration S]\n", why);
    return 2;
}

struct Step {
    fw::Command cmd;
};

struct App {
    hal::PosixClock clock;
    hal::MonotonicCpuTimer cpu;
    hal::SocketCan can0, can1;
    kin::Geometry geom;
    fw::canopen::MountNetwork* net = nullptr;
    fw::Controller* ctrl = nullptr;
    enum class Phase { Boot, Running, Stopping, Done } phase = Phase::Boot;
    int exit_code = 0;
    std::uint32_t tick = 0;
    std::uint32_t stop_ticks = 0;
    Step steps[16];
    int step_count = 0, step_pos = 0;
    bool step_started = false;
    std::int64_t t0 = 0, end_ns = 0;
    std::uint64_t cycles = 0;
};

App g_app;

void printEvents(App& a) {
    fw::canopen::Event e;
    char buf[200];
    for (int b = 0; b < 2; ++b) {
        fw::canopen::Master& m = b == 0 ? a.net->master0() : a.net->master1();
        const char* name = b == 0 ? a.can0.name() : a.can1.name();
        while (m.popEvent(e)) {
            fw::canopen::formatEvent(e, name, buf, sizeof buf);
            std::fprintf(stderr, "hexacu: %.3f s %s\n", (e.time_ns - a.t0) / 1e9, buf);
        }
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
                std::printf("hexacu: boot done in %.3f s\n", (now - a.t0) / 1e9);
                if (!a.ctrl->init()) {
                    std::fprintf(stderr, "hexacu: controller init failed (position unknown)\n");
                    a.exit_code = 4;
                    a.phase = App::Phase::Stopping;
                } else {
                    a.phase = App::Phase::Running;
                }
            } else if (now - a.t0 > 5'000'000'000LL) {
                std::fprintf(stderr, "hexacu: boot timed out\n");
                a.exit_code = 4;
                a.phase = App::Phase::Stopping;
            }
            break;
        case App::Phase::Running:
            a.ctrl->runTick(a.tick++);
            if (a.net->anyLost()) {
                std::fprintf(stderr, "hexacu: %.3f s node lost (heartbeat): quick stop, stopping\n", (now - a.t0) / 1e9);
                a.exit_code = 3;
                a.phase = App::Phase::Stopping;
                a.net->quickStopAll();
                break;
            }
            if (a.step_pos < a.step_count) {
                if (!a.step_started) {
                    if (a.ctrl->servo().state().enabled) {
                        a.ctrl->submit(a.steps[a.step_pos].cmd);
                        a.step_started = true;
                        std::printf("hexacu: %.3f s command %d submitted\n", (now - a.t0) / 1e9, a.step_pos);
                    }
                } else if (!a.ctrl->modes().moving() && a.tick % 20 == 0) {
                    std::printf("hexacu: %.3f s command %d done\n", (now - a.t0) / 1e9, a.step_pos);
                    ++a.step_pos;
                    a.step_started = false;
                    if (a.step_pos == a.step_count) std::printf("hexacu: sequence done\n");
                }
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
    a.net->cycle(now);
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
    double duration_s = 0;
    for (int i = 1; i < argc; ++i) {
        const char* o = argv[i];
        if (i + 1 >= argc) return usage((std::string("option needs a value: ") + o).c_str());
        const char* v = argv[++i];
        if (!std::strcmp(o, "--bus")) bus = v;
        else if (!std::strcmp(o, "--config")) config = v;
        else if (!std::strcmp(o, "--sequence")) {
            if (!parseSequence(a, v)) return usage((std::string("bad --sequence '") + v + "'").c_str());
        } else if (!std::strcmp(o, "--duration")) {
            char* end = nullptr;
            duration_s = std::strtod(v, &end);
            if (*end || !(duration_s > 0)) return usage((std::string("--duration is not a positive number: '") + v + "'").c_str());
        } else {
            return usage((std::string("unknown option '") + o + "'").c_str());
        }
    }
    if (!bus) return usage("--bus CAN0,CAN1 is required");
    if (config) {
        std::FILE* f = std::fopen(config, "r");
        if (!f) return usage((std::string("cannot read config '") + config + "'").c_str());
        char line[256];
        while (std::fgets(line, sizeof line, f)) {
            char key[64], val[192];
            if (line[0] == '#' || std::sscanf(line, "%63s %191s", key, val) != 2) continue;
            if (!std::strcmp(key, "sequence")) {
                if (!parseSequence(a, val)) { std::fclose(f); return usage("bad sequence in config"); }
            } else if (!std::strcmp(key, "duration")) {
                duration_s = std::atof(val);
            } else {
                std::fclose(f);
                return usage((std::string("unknown config key '") + key + "'").c_str());
            }
        }
        std::fclose(f);
    }
    char names[64];
    std::snprintf(names, sizeof names, "%s", bus);
    char* comma = std::strchr(names, ',');
    if (!comma) return usage((std::string("--bus needs two interfaces, CAN0,CAN1: '") + bus + "'").c_str());
    *comma = '\0';
    if (a.can0.open(names) != hal::Status::Ok) return usage(a.can0.errorText());
    if (a.can1.open(comma + 1) != hal::Status::Ok) return usage(a.can1.errorText());

    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "hexacu: warning: mlockall failed (%s): pages may fault in the loop\n", std::strerror(errno));
    struct sched_param sp;
    std::memset(&sp, 0, sizeof sp);
    sp.sched_priority = 80;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
        std::fprintf(stderr, "hexacu: warning: SCHED_FIFO not permitted (%s): running at normal priority\n", std::strerror(errno));

    kin::buildGeometry(kin::kDefaultGeometry, a.geom);
    static fw::canopen::MountNetwork net(a.can0, a.can1);
    fw::Devices dev;
    net.fillDevices(dev);
    dev.clock = &a.clock;
    dev.cpu = &a.cpu;
    static fw::Controller ctrl(a.geom, dev);
    a.net = &net;
    a.ctrl = &ctrl;

    fw::Scheduler outer(a.cpu);
    const std::array<fw::TaskSpec, 1> table = {{{"cycle", 1, 0, 2000, &taskCycle, &a}}};
    if (outer.init(table) != hal::Status::Ok) return 2;
    fw::TickLoop loop(outer, a.clock);
    std::printf("hexacu: buses %s %s, booting\n", a.can0.name(), a.can1.name());
    std::fflush(stdout);
    a.t0 = a.clock.monotonicNs();
    a.end_ns = duration_s > 0 ? a.t0 + static_cast<std::int64_t>(duration_s * 1e9) : 0;
    net.startBoot(a.t0);
    loop.start(a.t0 + fw::kTickNs);
    g_heap_locked = true;
    while (a.phase != App::Phase::Done) {
        if (loop.step() != hal::Status::Ok) break;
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
    return a.exit_code;
}
