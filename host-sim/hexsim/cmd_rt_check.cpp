// hexsim rt-check SECONDS [--config FILE] [--start stow|neutral] [--sequence ...] [--listen ADDR:PORT [--allow CIDR,...]]
// [--clock real|sim] [--rt-priority N] [--rt-cpu N] [--phase-us N] [--counters] [--histogram FILE] [--log-dir DIR ...] [--iers FILE]: the target's loop (fw::AcuProgram, as in hexacu) against the simulated CANopen
// nodes on the in-process bus (sim::SimCanNetwork, sim::SimMountNodes, plants stepped at each SYNC,
// starting stowed or at neutral), printing the wake-up latency distribution and the missed deadlines
// (docs/performance.md). --clock sim runs the same cycles on the simulated clock, as fast as the host
// goes: the same work, no wall-clock dependence (the allocation-trap test). --counters reads the loop
// thread's getrusage at each wake-up and cycle end (page faults, context switches inside the cycle);
// --histogram writes the wake-up latencies as "US COUNT" lines (1 us bins, as cyclictest -h).
// --phase-us N puts the loop's deadlines at k x 5 ms + N us (default 500, clear of the kernel's tick;
// 0 meets the tick: make rt-trace RT_PHASE_US=0 shows what that costs).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "firmware/acu_program.hpp"
#include "firmware/alloc_trap.hpp"
#include "hal/posix_clock.hpp"
#include "host-sim/sim/can_nodes.hpp"
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/mount_file.hpp"
#include "kinematics/ik.hpp"

namespace {

// Bad input: one line on stderr, exit 2 (`hexsim rt-check --help` prints the usage).
int usage(const std::string& why) {
    std::fprintf(stderr, "hexsim rt-check: %s (usage: hexsim rt-check --help)\n", why.c_str());
    return 2;
}

// Wake-up latency histogram, 100 ns bins up to 20 ms (allocated before the loop).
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
// Each cycle's wake-up latency and its own execution time (TCS poll included).
struct CycleHistograms {
    LatencyHistogram lat, cyc;
    const fw::CycleCounters* counters = nullptr;
    std::uint64_t heap_calls = 0;  // the trap's count over the loop (it aborts on the first one)
    static void observe(void* self, std::int64_t latency_ns, std::int64_t cycle_ns) {
        static_cast<CycleHistograms*>(self)->lat.add(latency_ns);
        static_cast<CycleHistograms*>(self)->cyc.add(cycle_ns);
    }
};

struct Args {
    double seconds = 0;
    bool stowed = true;
    bool sim_clock = false;
    bool counters = false;
    const char* histogram = nullptr;
    const char* iers = nullptr;
    fw::AcuProgramOptions opt;
    std::string config;
    bool auto_sequence = false;  // the measurement's own sequence (no TCS named on the command line)
    bool listen_given = false;   // --listen (also off) overrides the configuration's tcs_listen
};

int parseArgs(int argc, char** argv, Args& a) {
    if (argc < 1) return usage("rt-check needs SECONDS");
    char* end = nullptr;
    a.seconds = std::strtod(argv[0], &end);
    if (*end || !(a.seconds > 0) || a.seconds > 86400)
        return usage(std::string("rt-check takes seconds in (0, 86400]: '") + argv[0] + "'");
    for (int i = 1; i < argc; ++i) {
        const std::string o = argv[i];
        if (o == "--counters") {
            a.counters = true;
            continue;
        }
        if (i + 1 >= argc) return usage("option needs a value: " + o);
        const char* v = argv[++i];
        char why[200];
        if (o == "--config") {
            a.config = v;
        } else if (o == "--rt-priority") {
            if (!fw::parseRtPriority(v, a.opt.rt.priority, why, sizeof why)) return usage(std::string("--rt-priority: ") + why);
        } else if (o == "--rt-cpu") {
            if (!fw::parseRtCpu(v, a.opt.rt.cpu, why, sizeof why) || fw::resolveLoopCpu(a.opt.rt, why, sizeof why) < 0)
                return usage(std::string("--rt-cpu: ") + why);
        } else if (o == "--phase-us") {
            if (!fw::parseRtPhaseUs(v, a.opt.rt.phase_ns, why, sizeof why)) return usage(std::string("--phase-us: ") + why);
        } else if (o == "--histogram") {
            a.histogram = v;
        } else if (o == "--sequence") {
            if (!a.opt.sequence.parse(v)) return usage(std::string("bad --sequence '") + v + "'");
        } else if (o == "--listen" || o == "--allow") {
            if (o == "--listen") a.listen_given = true;
            const char*& dst = o == "--listen" ? a.opt.listen : a.opt.allow;
            if (dst) return usage("repeated option '" + o + "'");
            dst = v;
        } else if (o == "--start") {
            if (std::strcmp(v, "stow") && std::strcmp(v, "neutral"))
                return usage(std::string("--start wants stow or neutral, not '") + v + "'");
            a.stowed = !std::strcmp(v, "stow");
        } else if (o == "--log-dir") {
            a.opt.log.dir = v;
        } else if (o == "--log-max-bytes" || o == "--log-files") {
            char* e = nullptr;
            const unsigned long long n = std::strtoull(v, &e, 10);
            if (*e || !*v || *v == '-') return usage(o + " is not a whole positive number: '" + v + "'");
            if (o == "--log-files") a.opt.log.files = n > 1000 ? 1000 : static_cast<int>(n);
            else a.opt.log.max_bytes = n;
        } else if (o == "--iers") {
            a.iers = v;
        } else if (o == "--clock") {
            if (std::strcmp(v, "real") && std::strcmp(v, "sim")) return usage(std::string("--clock wants real or sim, not '") + v + "'");
            a.sim_clock = !std::strcmp(v, "sim");
        } else {
            return usage("unknown option '" + o + "'");
        }
    }
    if (a.opt.listen && !std::strcmp(a.opt.listen, "off")) a.opt.listen = nullptr;
    if (a.opt.allow && !a.opt.listen) return usage("--allow is for the TCS interface: give --listen ADDR:PORT too");
    // A measurement with its own default sequence; with the TCS, control goes to it at once.
    if (a.opt.sequence.count == 0 && !a.opt.listen) {
        (void)a.opt.sequence.parse("preset:120:45:0,preset:300:75:20,stow");
        a.auto_sequence = true;
    }
    a.opt.duration_s = a.seconds;
    return 0;
}

// The simulated mount: six plants (stowed or at neutral) and the CANopen nodes on them, stepped at
// each SYNC. On the heap before init (they would add about 0.4 MB of statics).
class SimulatedMount final : public fw::InProcessNodes {
public:
    // mount: the configured one (geometry, encoders as calibrated, node ids); nullptr: the built-in.
    SimulatedMount(hal::CanBus& can0, hal::CanBus& can1, bool stowed, const sim::MountFile* mount) {
        kin::Geometry g;
        if (kin::buildGeometry(mount ? mount->geometry : kin::kDefaultGeometry, g) != kin::GeometryError::Ok)
            (void)kin::buildGeometry(kin::kDefaultGeometry, g);  // a loaded geometry was built by loadMount: not reached
        kin::Pose pose;  // neutral: the identity pose (zenith, hexpol 0)
        if (stowed) pose.t = kin::Vec3(0, 0, g.stow_dz);
        kin::LegSet legs;
        kin::inverseKinematics(g, pose, legs);
        sim::JackPlantParams pp;
        pp.min_length_m = g.leg_min - 0.01;  // the retracted stop 10 mm beyond stow, as in the simulation's board
        pp.max_length_m = g.leg_max;
        std::array<sim::JackPlant*, kin::kJacks> ptr{};
        for (int i = 0; i < kin::kJacks; ++i) {
            const std::size_t k = static_cast<std::size_t>(i);
            if (mount) {
                pp.main_scale = mount->setup.servo.main_scale[k];
                pp.aux_scale = mount->setup.aux_scale[k];
            }
            m_plants[k] = sim::JackPlant(pp, legs.length[i]);
            ptr[k] = &m_plants[k];
        }
        m_nodes = std::make_unique<sim::SimMountNodes>(ptr, can0, can1,
                                                       mount ? mount->setup.network.nodes : fw::canopen::NodeIds());
    }
    void powerOn(std::int64_t now_ns) override { m_nodes->powerOn(now_ns); }
    void afterTransmit(std::int64_t now_ns) override { m_nodes->process(now_ns, true); }

private:
    std::array<sim::JackPlant, kin::kJacks> m_plants;
    std::unique_ptr<sim::SimMountNodes> m_nodes;
};

// The in-process nodes run only when the loop does: a stall of the whole process (a loaded host; 100 ms
// seen on the 2-core VM, over 500 ms with several builds running) silences the nodes and the master
// together, which a heartbeat timeout would report as a lost node: here it measures the host's
// scheduling, not the nodes. 5 s both ways (the master consumes the nodes' 50 ms heartbeats, the drives
// the master's); the target's bus keeps 125 ms.
void rtCheckNetwork(fw::canopen::NetworkParams& np) {
    np.master.heartbeat_timeout_num = 100;
    np.master.heartbeat_timeout_den = 1;
    np.timing.master_heartbeat_timeout_ms = 5000;
}

void printReport(const Args& a, const fw::AcuRunStats& st, const CycleHistograms& h) {
    const LatencyHistogram& lat = h.lat;
    std::printf("rt-check: %.1f s, %llu cycles of %lld us: wake-up latency (us) p50 %.1f p99 %.1f p99.9 %.1f max %.1f "
                "mean %.1f; missed deadlines %u (late wake-ups %u, cycles ending after the next deadline %llu); "
                "max cycle %.1f us\n",
                static_cast<double>(lat.n + st.missed) * static_cast<double>(fw::kTickNs) / 1e9,  // run time (a signal may end it early)
                static_cast<unsigned long long>(lat.n), static_cast<long long>(fw::kTickNs / 1000),
                lat.quantileUs(0.5), lat.quantileUs(0.99), lat.quantileUs(0.999), static_cast<double>(lat.max_ns) / 1e3,
                lat.n ? lat.sum_ns / static_cast<double>(lat.n) / 1e3 : 0.0, st.missed, st.late_wakeups,
                static_cast<unsigned long long>(st.overdue), static_cast<double>(st.max_cycle_ns) / 1e3);
    if (a.counters && h.counters) {
        const fw::CycleCounters& c = *h.counters;
        std::printf("rt-check: loop thread inside the cycle (wake-up to sleep), %llu cycles after %llu of warm-up: "
                    "page faults %lld (minor %lld, major %lld; cycles with one %llu), voluntary context switches %lld "
                    "(cycles with one %llu), involuntary %lld; heap calls while armed %llu; getrusage errors %llu\n",
                    static_cast<unsigned long long>(c.cycles), static_cast<unsigned long long>(c.warmup),
                    static_cast<long long>(c.sum.minor_faults + c.sum.major_faults), static_cast<long long>(c.sum.minor_faults),
                    static_cast<long long>(c.sum.major_faults), static_cast<unsigned long long>(c.cycles_with_fault),
                    static_cast<long long>(c.sum.voluntary), static_cast<unsigned long long>(c.cycles_with_voluntary),
                    static_cast<long long>(c.sum.involuntary), static_cast<unsigned long long>(h.heap_calls),
                    static_cast<unsigned long long>(c.read_errors));
    }
    const LatencyHistogram& cyc = h.cyc;
    std::printf("rt-check: cycle cost (us) p50 %.1f p99 %.1f p99.9 %.1f max %.1f mean %.1f\n", cyc.quantileUs(0.5),
                cyc.quantileUs(0.99), cyc.quantileUs(0.999), static_cast<double>(cyc.max_ns) / 1e3,
                cyc.n ? cyc.sum_ns / static_cast<double>(cyc.n) / 1e3 : 0.0);
}

// The wake-up latencies in 1 us bins, "US COUNT" per non-empty bin, then "overflow N" (beyond 20 ms).
bool writeHistogram(const char* path, const LatencyHistogram& lat) {
    std::FILE* f = std::fopen(path, "w");
    if (!f) return false;
    std::uint64_t acc = 0;
    for (std::size_t b = 0; b < kLatBins; ++b) {
        acc += lat.bins[b];
        if ((b + 1) % 10 == 0) {
            if (acc) std::fprintf(f, "%zu %llu\n", b / 10, static_cast<unsigned long long>(acc));
            acc = 0;
        }
    }
    std::fprintf(f, "overflow %llu\n", static_cast<unsigned long long>(lat.over));
    return std::fclose(f) == 0;
}

int cmdRtCheck(int argc, char** argv) {
    Args a;
    if (const int rc = parseArgs(argc, argv, a)) return rc;
    std::unique_ptr<sim::MountFile> mount;  // the configured mount (docs/configuration.md)
    fw::MountSetup setup;
    if (!a.config.empty()) {
        mount.reset(new sim::MountFile());
        std::string err;
        if (!sim::loadMountFile(a.config, *mount, err)) return usage(err);
        setup = mount->setup;
        // The configuration's TCS address and allowlist unless the options name others.
        if (!a.listen_given && std::strcmp(mount->cfg.tcs_listen, "off")) {
            a.opt.listen = mount->cfg.tcs_listen;
            if (!a.opt.allow) a.opt.allow = mount->cfg.tcs_allow;
            if (a.auto_sequence) a.opt.sequence = fw::AcuSequence();  // with the TCS, control goes to it at once
        }
    }
    rtCheckNetwork(setup.network);
    static hal::PosixClock real_clock;
    static sim::SimClock sim_clock;
    hal::Clock& clock = a.sim_clock ? static_cast<hal::Clock&>(sim_clock) : real_clock;
    static hal::MonotonicCpuTimer cpu;
    static sim::SimCanNetwork n0("can0", clock), n1("can1", clock);
    static fw::AcuProgram acu(*n0.attach(), *n1.attach(), clock, cpu, setup);
    SimulatedMount nodes(*n0.attach(), *n1.attach(), a.stowed, mount.get());
    acu.setNodes(&nodes);
    if (mount) {
        char state[fw::kConfigPathBytes + 16] = {};
        if (mount->cfg.log_dir[0]) std::snprintf(state, sizeof state, "%s/active_set", mount->cfg.log_dir);
        char why[fw::kCorrPathBytes + 400];
        if (!acu.setupCorrections(mount->cfg.set_dir, state, mount->cfg.corrections_file, why, sizeof why))
            return usage(std::string("correction set refused, not starting: ") + why);
    }
    char why[256];
    if (a.opt.listen && !acu.listen(a.opt.listen, a.opt.allow, why, sizeof why)) return usage(why);
    if (!acu.openLogs(a.opt.log, why, sizeof why)) return usage(why);
    static fw::IersFile iers;  // as hexacu: read now (a bad file: exit 2), re-read by the log thread
    if (a.iers) {
        iers.setPath(a.iers);
        char msg[fw::EopTable::kErrorBytes];
        const fw::IersFile::Poll p = iers.poll(msg);
        if (p == fw::IersFile::Poll::Failed) return usage(std::string("IERS file ") + msg);
        std::printf("rt-check: IERS file %s\n", msg);
        acu.setIers(&iers);
    }
    CycleHistograms h;
    h.lat.bins = static_cast<std::uint32_t*>(std::calloc(kLatBins, sizeof(std::uint32_t)));
    h.cyc.bins = static_cast<std::uint32_t*>(std::calloc(kLatBins, sizeof(std::uint32_t)));
    if (!h.lat.bins || !h.cyc.bins) return usage("no memory for the latency histograms");
    static fw::CycleCounters counters;
    if (a.counters) {
        a.opt.counters = &counters;
        h.counters = &counters;
    }
    const std::uint64_t calls0 = fw::alloc_trap::calls();
    const int code = acu.run(a.opt, &CycleHistograms::observe, &h);
    h.heap_calls = fw::alloc_trap::calls() - calls0;
    printReport(a, acu.stats(), h);
    if (a.histogram && !writeHistogram(a.histogram, h.lat)) {
        std::fprintf(stderr, "hexsim rt-check: cannot write --histogram '%s': %s\n", a.histogram, std::strerror(errno));
        return code ? code : 1;
    }
    std::free(h.lat.bins);
    std::free(h.cyc.bins);
    return code;
}

const sim::CliRegistrar kRegRtCheck(sim::hexsimCommands(),
                                    {"rt-check", cmdRtCheck,
                                     "rt-check SECONDS [--config FILE] [--start stow|neutral] [--sequence ...] [--listen ADDR:PORT [--allow CIDR,...]] "
                                     "[--clock real|sim] [--rt-priority N] [--rt-cpu N] [--phase-us N] [--counters] [--histogram FILE] [--log-dir DIR [--log-max-bytes N] [--log-files N]] [--iers FILE]: the target's 5 ms loop against the simulated nodes (docs/performance.md)"});
}  // namespace
