// hexsim ticks [--scenario FILE] [--hours H] [--alloc-after-init new|malloc]: the full tick's execution
// time distribution (all tasks, the scheduler's own measurement on CLOCK_MONOTONIC) over H simulated
// hours of a scenario repeated back to back, with the allocation trap armed over the whole tick loop.
// The scenario is driven here tick by tick (sim::runScenario has no per-tick hook and allocates in its
// phase bookkeeping); `protrack raster` is not supported here (use hexsim run).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "firmware/alloc_trap.hpp"
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/plant_file.hpp"
#include "host-sim/sim/scenario.hpp"
#include "host-sim/sim/sim_board.hpp"

namespace {

void* volatile g_sink = nullptr;

constexpr const char* kUsage =
    "usage: hexsim ticks [--scenario FILE] [--hours H] [--repeat N] [--alloc-after-init new|malloc] [--plant FILE]";

int usage(const std::string& why) {
    std::fprintf(stderr, "hexsim ticks: %s (%s)\n", why.c_str(), kUsage);
    return 2;
}

// Histogram of execution times: 10 ns bins up to 2 ms, the exact maximum kept apart.
constexpr std::int64_t kBinNs = 10;
constexpr std::size_t kBins = 200'000;

struct Histogram {
    std::vector<std::uint32_t> bins = std::vector<std::uint32_t>(kBins, 0);
    std::uint64_t n = 0, over = 0;
    std::int64_t max_ns = 0;
    double sum_ns = 0;
    void add(std::int64_t ns) {
        if (ns < 0) ns = 0;
        const std::size_t b = static_cast<std::size_t>(ns / kBinNs);
        if (b < kBins) ++bins[b];
        else ++over;
        ++n;
        sum_ns += static_cast<double>(ns);
        if (ns > max_ns) max_ns = ns;
    }
    // Upper edge of the bin holding quantile q (us); the maximum when it lies in the overflow.
    double quantileUs(double q) const {
        const double want = std::ceil(q * static_cast<double>(n));
        double acc = 0;
        for (std::size_t b = 0; b < kBins; ++b) {
            acc += bins[b];
            if (acc >= want) return std::fmin(static_cast<double>((b + 1) * kBinNs), static_cast<double>(max_ns)) / 1e3;
        }
        return static_cast<double>(max_ns) / 1e3;
    }
};

// The machine's own tail: a fixed arithmetic workload calibrated to `median_us`, timed `n` times back to
// back with the same clock, in the same histogram. What it shows above its median is the machine
// (timer interrupts, the hypervisor, other guests), not the code measured.
volatile double g_work = 1.0;
std::int64_t fixedWork(int iterations) {
    const auto t0 = std::chrono::steady_clock::now();
    double x = g_work;
    for (int k = 0; k < iterations; ++k) x = std::sqrt(x + k);
    g_work = x;
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
}
// A timing (ns) as kept per tick: 32 bits, saturated.
std::uint32_t ns32(std::int64_t ns) { return static_cast<std::uint32_t>(std::clamp<std::int64_t>(ns, 0, 0xFFFFFFFF)); }

// Iterations of fixedWork whose median time is `median_us` (the median of 201 timings against it).
int calibrate(double median_us) {
    int it = 64;
    for (int k = 0; k < 30; ++k) {
        std::int64_t t[201];
        for (auto& x : t) x = fixedWork(it);
        std::nth_element(t, t + 100, t + 201);
        const double r = median_us * 1e3 / static_cast<double>(t[100] > 0 ? t[100] : 1);
        if (std::fabs(r - 1.0) < 0.02) break;
        it = std::max(1, static_cast<int>(it * r));
    }
    return it;
}
// fixedWork(it) timed n times into *h and each timing's minimum into (*min_ns)[k] (either may be null).
void baseline(int it, std::uint64_t n, Histogram* h, std::vector<std::uint32_t>* min_ns) {
    for (std::uint64_t k = 0; k < n; ++k) {
        const std::int64_t ns = fixedWork(it);
        if (h) h->add(ns);
        if (min_ns) (*min_ns)[k] = std::min((*min_ns)[k], ns32(ns));
    }
}

// The scenario's command for a step (the subset of host-sim/sim/run.cpp's commandOf that needs no heap).
bool commandOf(const sim::ScenarioStep& st, fw::Source src, std::int64_t utc_now, fw::Command& c) {
    c = fw::Command();
    c.source = src;
    const double d = kin::kDeg;
    using K = sim::ScenarioStep::Kind;
    switch (st.kind) {
        case K::Preset:
            c.kind = fw::Command::Kind::Preset;
            c.az = st.az_deg * d;
            c.el = st.el_deg * d;
            c.hexpol = st.hexpol_deg * d;
            return true;
        case K::Stow: c.kind = fw::Command::Kind::Stow; return true;
        case K::Stop: c.kind = fw::Command::Kind::Stop; return true;
        case K::Neutral: c.kind = fw::Command::Kind::Neutral; return true;
        case K::Local: c.kind = fw::Command::Kind::SetLocal; c.source = fw::Source::Local; return true;
        case K::Remote: c.kind = fw::Command::Kind::SetRemote; c.source = fw::Source::Local; return true;
        case K::Track:
            c.pol = st.skypol ? fw::PolMode::SkypolConst : fw::PolMode::HexpolConst;
            c.pol_value = st.pol_deg * d;
            if (st.target == sim::ScenarioStep::Target::RaDec) {
                c.kind = fw::Command::Kind::TrackRaDec;
                c.ra = st.a_deg * d;
                c.dec = st.b_deg * d;
                c.pmra_masyr = st.pmra_masyr;
                c.pmdec_masyr = st.pmdec_masyr;
            } else if (st.target == sim::ScenarioStep::Target::HaDec) {
                c.kind = fw::Command::Kind::TrackHaDec;
                c.ha = st.a_deg * d;
                c.dec = st.b_deg * d;
            } else {
                c.kind = fw::Command::Kind::TrackAzEl;
                c.az = st.a_deg * d;
                c.el = st.b_deg * d;
            }
            return true;
        case K::Offset:
            c.kind = fw::Command::Kind::Offsets;
            c.az = st.daz_as * kin::kArcsec;
            c.el = st.del_as * kin::kArcsec;
            c.hexpol = st.hexpol_deg * d;
            return true;
        case K::ProtrackClear: c.kind = fw::Command::Kind::ProtrackClear; return true;
        case K::ProtrackStart: c.kind = fw::Command::Kind::ProtrackStart; return true;
        case K::ProtrackPoint:
            c.kind = fw::Command::Kind::ProtrackAppend;
            c.utc_ns = utc_now + static_cast<std::int64_t>(std::llround(st.t_s * 1e9));
            c.az = st.az_deg * d;
            c.el = st.el_deg * d;
            c.hexpol = st.hexpol_deg * d;
            return true;
        case K::End:
        case K::Wind:  // the caller's: the simulated weather, no command
        case K::ClockStep:  // the caller's: the simulated clock
        case K::ProtrackRaster: return false;
    }
    return false;
}

// Samples over 20 us in a histogram, and as a percent of its samples.
std::uint64_t over20(const Histogram& h) {
    std::uint64_t over = h.over;
    for (std::size_t b = 20'000 / kBinNs; b < kBins; ++b) over += h.bins[b];
    return over;
}
double over20Percent(const Histogram& h) {
    return 100.0 * static_cast<double>(over20(h)) / static_cast<double>(h.n ? h.n : 1);
}

// One run of `total_ticks` ticks of the scenario on a fresh board: every tick's execution time into
// `tick_ns` (its minimum over the runs so far: the runs are the same ticks, see cmdTicks), the first
// run's histograms into `r`.
struct TickRun {
    Histogram hist, rest, at_phase[4];
    std::uint32_t repetitions = 1;
    double wall_s = 0;
    std::uint64_t heap_calls = 0;
    kin::Pose final_pose;
    std::uint64_t first_tick = 0;  // the board's tick counter when the loop started
    std::string tasks;  // "name max/mean ..." (us)
};
// fw::Controller's comms task: the apparent place at phase 7, its slow parts at 57 and 157, the time to
// limit's search starts at 107.
constexpr std::uint32_t kAstroPhases[] = {7, 57, 107, 157};

const sim::PlantFile* g_plant = nullptr;  // hexsim ticks --plant FILE (nullptr: the ideal plant)

bool runTicks(const sim::Scenario& sc, std::uint64_t total_ticks, const std::string& alloc_kind,
              std::vector<std::uint32_t>& tick_ns, TickRun& r) {
    sim::SimConfig cfg;
    cfg.real_cpu_timer = true;
    if (g_plant) {  // --plant: the realistic plant, its wind and the servo gains of its [servo] section
        cfg.plant.mech = g_plant->mech;
        cfg.plant_mass = g_plant->mass;
        cfg.wind = g_plant->wind;
        if (g_plant->has_servo) fw::applyGains(g_plant->gains, cfg.servo);
    }
    sim::SimBoard board(cfg);
    if (!board.init()) {
        std::fprintf(stderr, "hexsim: ticks: the controller could not establish its position\n");
        return false;
    }
    fw::Controller& ctrl = board.controller();
    r.first_tick = board.tick();
    const std::uint64_t calls0 = fw::alloc_trap::calls();

    // The tick loop: no heap from here on (the trap aborts on any heap call).
    auto w0 = std::chrono::steady_clock::now();
    fw::alloc_trap::arm("hexsim ticks: tick loop");
    std::size_t next = 0;
    double rep_start_s = board.timeS(), motion_end_s = rep_start_s;
    bool was_moving = false;
    std::uint32_t id = 0;
    fw::Source source = fw::Source::Local;
    fw::TelemetryRecord rec;
    for (std::uint64_t k = 0; k < total_ticks; ++k) {
        const double now = board.timeS();
        while (next < sc.steps.size()) {
            const sim::ScenarioStep& st = sc.steps[next];
            const bool due = st.timing == sim::ScenarioStep::Timing::At
                                 ? now + 1e-9 >= rep_start_s + st.time_s
                                 : (!ctrl.modes().moving() && !ctrl.commandPending() && now + 1e-9 >= motion_end_s + st.time_s);
            if (!due) break;
            ++next;
            if (st.kind == sim::ScenarioStep::Kind::Wind) {
                board.setWind(st.wind_mps, st.wind_from_deg);
                continue;
            }
            if (st.kind == sim::ScenarioStep::Kind::ClockStep) {
                board.clock().setUtc(board.clock().utcNs() + std::llround(st.clock_step_s * 1e9));
                continue;
            }
            fw::Command c;
            if (!commandOf(st, source, board.clock().utcNs(), c)) {
                // End: the scenario starts over from here.
                next = 0;
                rep_start_s = motion_end_s = now;
                ++r.repetitions;
                break;
            }
            if (st.kind == sim::ScenarioStep::Kind::Local) source = fw::Source::Local;
            if (st.kind == sim::ScenarioStep::Kind::Remote) source = fw::Source::Remote;
            c.id = ++id;
            ctrl.submit(c);
            was_moving = true;
            motion_end_s = 1e300;
        }
        if (!alloc_kind.empty() && k == 10) {
            // Debug option for the trap's test: one deliberate allocation after init.
            // Kept in a volatile global so that the compiler cannot elide the pair.
            if (alloc_kind == "new") g_sink = ::operator new(16);
            else g_sink = std::malloc(16);
        }
        const std::uint32_t phase = board.tick() % fw::kTicksPerSecond;  // the tick about to run
        board.step();
        const std::int64_t exec_ns = ctrl.scheduler().stats().last_tick_exec_ns;
        tick_ns[k] = std::min(tick_ns[k], ns32(exec_ns));
        r.hist.add(exec_ns);
        bool astro = false;
        for (int i = 0; i < 4; ++i)
            if (phase == kAstroPhases[i]) {
                r.at_phase[i].add(exec_ns);
                astro = true;
            }
        if (!astro) r.rest.add(exec_ns);
        if (was_moving && !ctrl.modes().moving() && !ctrl.commandPending()) {
            motion_end_s = board.timeS();
            was_moving = false;
        }
        while (ctrl.telemetry().pop(rec)) {
        }
    }
    fw::alloc_trap::disarm();
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    r.heap_calls = fw::alloc_trap::calls() - calls0;
    r.final_pose = board.truth().pose;
    fw::Scheduler& s = ctrl.scheduler();
    char buf[96];
    for (std::size_t i = 0; i < s.taskCount(); ++i) {
        const fw::TaskStats& t = s.taskStats(i);
        std::snprintf(buf, sizeof buf, " %s %.1f/%.2f", s.task(i).name, t.max_ns / 1e3,
                      t.runs ? static_cast<double>(t.total_ns) / static_cast<double>(t.runs) / 1e3 : 0.0);
        r.tasks += buf;
    }
    return true;
}

void printHistogram(const char* what, const Histogram& h) {
    std::printf("%s (us): p50 %.2f p99 %.2f p99.9 %.2f max %.2f mean %.2f; over 20 us %.4f %%\n", what,
                h.quantileUs(0.5), h.quantileUs(0.99), h.quantileUs(0.999), h.max_ns / 1e3,
                h.n ? h.sum_ns / static_cast<double>(h.n) / 1e3 : 0.0, over20Percent(h));
}

int cmdTicks(int argc, char** argv) {
    std::string scenario_file;
    double hours = 1.0;
    int repeat = 1;
    std::string alloc_kind;
    for (int a = 0; a < argc; ++a) {
        const std::string o = argv[a];
        if (a + 1 >= argc && (o == "--scenario" || o == "--hours" || o == "--alloc-after-init" || o == "--repeat" ||
                              o == "--plant"))
            return usage("option needs a value: " + o);
        if (o == "--scenario") scenario_file = argv[++a];
        else if (o == "--plant") {
            static sim::PlantFile plant;
            std::string err;
            if (!sim::loadPlant(argv[++a], plant, err)) {
                std::fprintf(stderr, "hexsim: %s\n", err.c_str());
                return 2;
            }
            g_plant = &plant;
        }
        else if (o == "--hours") {
            const char* v = argv[++a];
            char* end = nullptr;
            hours = std::strtod(v, &end);
            if (!*v || *end || !(hours > 0) || hours > 1000)
                return usage(std::string("--hours is not a number in (0, 1000]: '") + v + "'");
        } else if (o == "--repeat") {
            const char* v = argv[++a];
            char* end = nullptr;
            const long n = std::strtol(v, &end, 10);
            if (!*v || *end || n < 1 || n > 10) return usage(std::string("--repeat is not an integer in [1, 10]: '") + v + "'");
            repeat = static_cast<int>(n);
        } else if (o == "--alloc-after-init") {
            alloc_kind = argv[++a];
            if (alloc_kind != "new" && alloc_kind != "malloc")
                return usage("--alloc-after-init takes new or malloc: '" + alloc_kind + "'");
        } else {
            return usage("unknown option '" + o + "'");
        }
    }
    const std::string name = scenario_file.empty() ? std::string("default") : scenario_file;
    sim::Scenario sc;
    std::string err;
    if (!sim::loadScenario(scenario_file, sc, err)) {
        std::fprintf(stderr, "hexsim: ticks: %s\n", err.c_str());
        return 2;
    }
    for (const auto& st : sc.steps)
        if (st.kind == sim::ScenarioStep::Kind::ProtrackRaster)
            return usage(name + ":" + std::to_string(st.line) + ": protrack raster is not supported by ticks (use hexsim run)");

    const std::uint64_t total_ticks = static_cast<std::uint64_t>(std::llround(hours * 3600.0 * fw::kTicksPerSecond));
    std::vector<std::uint32_t> tick_ns(total_ticks, 0xFFFFFFFFu);  // per tick, the minimum over the runs
    TickRun r;
    if (!runTicks(sc, total_ticks, alloc_kind, tick_ns, r)) return 1;
    const double sim_s = static_cast<double>(total_ticks) / fw::kTicksPerSecond;
    std::printf("ticks: scenario %s, %.3f h simulated (%llu ticks, %u repetitions) in %.3f s wall: %.0fx real time\n",
                name.c_str(), sim_s / 3600.0, static_cast<unsigned long long>(total_ticks), r.repetitions, r.wall_s,
                sim_s / r.wall_s);
    std::printf("full tick execution time (us): p50 %.2f p99 %.2f p99.9 %.2f max %.2f mean %.2f (bins %lld ns)\n",
                r.hist.quantileUs(0.5), r.hist.quantileUs(0.99), r.hist.quantileUs(0.999), r.hist.max_ns / 1e3,
                r.hist.n ? r.hist.sum_ns / static_cast<double>(r.hist.n) / 1e3 : 0.0, static_cast<long long>(kBinNs));
    std::printf("  without the 1 Hz astrometry ticks (tick %% 200 == 7, 57, 107, 157): p50 %.2f p99 %.2f p99.9 %.2f max %.2f (%llu ticks)\n",
                r.rest.quantileUs(0.5), r.rest.quantileUs(0.99), r.rest.quantileUs(0.999), r.rest.max_ns / 1e3,
                static_cast<unsigned long long>(r.rest.n));
    for (int i = 0; i < 4; ++i)
        std::printf("  at tick %% 200 == %u: p50 %.2f p99 %.2f max %.2f (%llu ticks)\n", kAstroPhases[i],
                    r.at_phase[i].quantileUs(0.5), r.at_phase[i].quantileUs(0.99), r.at_phase[i].max_ns / 1e3,
                    static_cast<unsigned long long>(r.at_phase[i].n));
    std::printf("ticks over 20 us: %llu of %llu (%.4f %%)\n",
                static_cast<unsigned long long>(over20(r.hist)),
                static_cast<unsigned long long>(r.hist.n), over20Percent(r.hist));
    Histogram base;
    const int work = calibrate(r.hist.quantileUs(0.5));
    baseline(work, r.hist.n, &base, nullptr);
    std::printf("machine baseline, a fixed workload of the same median, %llu times: p50 %.2f p99 %.2f p99.9 %.2f max %.2f; over 20 us %.4f %%\n",
                static_cast<unsigned long long>(base.n), base.quantileUs(0.5), base.quantileUs(0.99),
                base.quantileUs(0.999), base.max_ns / 1e3, over20Percent(base));
    std::printf("task max / mean execution time (us):%s\n", r.tasks.c_str());
    std::printf("alloc trap: armed over %llu ticks, %llu heap calls, C calls %s\n",
                static_cast<unsigned long long>(total_ticks), static_cast<unsigned long long>(r.heap_calls),
                fw::alloc_trap::cWrapped() ? "wrapped (--wrap=malloc,calloc,realloc,free)" : "not wrapped (operator new/delete only)");
    if (repeat > 1) {
        // The same ticks again: a run is deterministic (same commands at the same ticks, same plant), so tick
        // k does the same work in every run, and its minimum over the runs is its execution time without
        // what the machine added in some of them (this guest loses about 20 us about 1.4 times per ms to
        // its host: a 2-3 us tick is hit with a probability of about 0.3 %, in all of 3 runs about 3e-8).
        bool same = true;
        for (int n = 1; n < repeat; ++n) {
            TickRun again;
            if (!runTicks(sc, total_ticks, alloc_kind, tick_ns, again)) return 1;
            same = same && again.final_pose.t == r.final_pose.t && again.final_pose.R == r.final_pose.R &&
                   again.repetitions == r.repetitions;
        }
        Histogram replay;
        for (std::uint32_t ns : tick_ns) replay.add(ns);
        // The baseline treated the same way: the minimum over `repeat` passes of each of its timings.
        Histogram base_min;
        {
            std::vector<std::uint32_t> b(base.n, 0xFFFFFFFFu);
            for (int n = 0; n < repeat; ++n) baseline(work, base.n, nullptr, &b);
            for (std::uint32_t ns : b) base_min.add(ns);
        }
        std::printf("replayed %d times, %s\n", repeat,
                    same ? "every run the same ticks (final true pose bit for bit equal)"
                         : "RUNS DIVERGED (final true pose differs): the per-tick minimum below is not meaningful");
        printHistogram("  per-tick minimum over the runs", replay);
        const std::size_t worst = static_cast<std::size_t>(std::max_element(tick_ns.begin(), tick_ns.end()) - tick_ns.begin());
        std::printf("  slowest: tick %zu of the loop (%.3f s after init, tick %% 200 == %zu): %.2f us in every run\n", worst,
                    static_cast<double>(worst) / fw::kTicksPerSecond, (worst + r.first_tick) % fw::kTicksPerSecond,
                    tick_ns[worst] / 1e3);
        printHistogram("  machine baseline, per-timing minimum over as many passes", base_min);
        if (!same) return 1;
    }
    return 0;
}

const sim::CliRegistrar kRegTicks(
    sim::hexsimCommands(),
    {"ticks", cmdTicks,
     "ticks [--scenario FILE] [--hours H] [--repeat N] [--alloc-after-init new|malloc] [--plant FILE]: full-tick execution time p50/p99/p99.9/max over H simulated hours, allocation trap armed; with N > 1 the same ticks N times and each tick's minimum"});

}  // namespace
