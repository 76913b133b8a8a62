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

#include "host-sim/alloc_trap.hpp"
#include "host-sim/cli.hpp"
#include "host-sim/scenario.hpp"
#include "host-sim/sim_board.hpp"

namespace {

void* volatile g_sink = nullptr;

constexpr const char* kUsage =
    "usage: hexsim ticks [--scenario FILE] [--hours H] [--alloc-after-init new|malloc]";

int usage(const std::string& why) {
    std::fprintf(stderr, "hexsim: ticks: %s\n%s\n", why.c_str(), kUsage);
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
void baseline(double median_us, std::uint64_t n, Histogram& h) {
    int it = 64;
    for (int k = 0; k < 30; ++k) {  // calibrate: the median of 201 timings against the target
        std::int64_t t[201];
        for (auto& x : t) x = fixedWork(it);
        std::nth_element(t, t + 100, t + 201);
        const double r = median_us * 1e3 / static_cast<double>(t[100] > 0 ? t[100] : 1);
        if (std::fabs(r - 1.0) < 0.02) break;
        it = std::max(1, static_cast<int>(it * r));
    }
    for (std::uint64_t k = 0; k < n; ++k) h.add(fixedWork(it));
}

// The scenario's command for a step (the subset of host-sim/run.cpp's commandOf that needs no heap).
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
        case K::ProtrackRaster: return false;
    }
    return false;
}

int cmdTicks(int argc, char** argv) {
    std::string scenario_file;
    double hours = 1.0;
    std::string alloc_kind;
    for (int a = 0; a < argc; ++a) {
        const std::string o = argv[a];
        if (a + 1 >= argc && (o == "--scenario" || o == "--hours" || o == "--alloc-after-init"))
            return usage("option needs a value: " + o);
        if (o == "--scenario") scenario_file = argv[++a];
        else if (o == "--hours") {
            const char* v = argv[++a];
            char* end = nullptr;
            hours = std::strtod(v, &end);
            if (!*v || *end || !(hours > 0) || hours > 1000)
                return usage(std::string("--hours is not a number in (0, 1000]: '") + v + "'");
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

    sim::SimConfig cfg;
    cfg.real_cpu_timer = true;
    sim::SimBoard board(cfg);
    if (!board.init()) {
        std::fprintf(stderr, "hexsim: ticks: the controller could not establish its position\n");
        return 1;
    }
    fw::Controller& ctrl = board.controller();
    // All ticks; the ticks without the 1 Hz astrometry work of the comms task; each of those phases.
    Histogram hist, rest;
    constexpr std::uint32_t kAstroPhases[] = {7, 57, 107, 157};
    Histogram at_phase[4];
    const std::uint64_t total_ticks = static_cast<std::uint64_t>(std::llround(hours * 3600.0 * fw::kTicksPerSecond));
    const std::uint64_t calls0 = sim::alloc_trap::calls();

    // The tick loop: no heap from here on (the trap aborts on any heap call).
    auto w0 = std::chrono::steady_clock::now();
    sim::alloc_trap::arm("hexsim ticks: tick loop");
    std::size_t next = 0;
    double rep_start_s = board.timeS(), motion_end_s = rep_start_s;
    bool was_moving = false;
    std::uint32_t repetitions = 1, id = 0;
    fw::Source source = fw::Source::Local;
    fw::TelemetryRecord rec;
    for (std::uint64_t k = 0; k < total_ticks; ++k) {
        const double now = board.timeS();
        while (next < sc.steps.size()) {
            const sim::ScenarioStep& st = sc.steps[next];
            const bool due = st.timing == sim::ScenarioStep::Timing::At
                                 ? now + 1e-9 >= rep_start_s + st.time_s
                                 : (!ctrl.modes().moving() && now + 1e-9 >= motion_end_s + st.time_s);
            if (!due) break;
            ++next;
            fw::Command c;
            if (!commandOf(st, source, board.clock().utcNs(), c)) {
                // End: the scenario starts over from here.
                next = 0;
                rep_start_s = motion_end_s = now;
                ++repetitions;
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
        hist.add(exec_ns);
        // fw::Controller's comms task: the apparent place at phase 7, its slow parts at 57 and 157, the
        // time to limit's search starts at 107.
        bool astro = false;
        for (int i = 0; i < 4; ++i)
            if (phase == kAstroPhases[i]) {
                at_phase[i].add(exec_ns);
                astro = true;
            }
        if (!astro) rest.add(exec_ns);
        if (was_moving && !ctrl.modes().moving()) {
            motion_end_s = board.timeS();
            was_moving = false;
        }
        while (ctrl.telemetry().pop(rec)) {
        }
    }
    sim::alloc_trap::disarm();
    auto w1 = std::chrono::steady_clock::now();
    const std::uint64_t heap_calls = sim::alloc_trap::calls() - calls0;

    const double wall = std::chrono::duration<double>(w1 - w0).count();
    const double sim_s = static_cast<double>(total_ticks) / fw::kTicksPerSecond;
    std::printf("ticks: scenario %s, %.3f h simulated (%llu ticks, %u repetitions) in %.3f s wall: %.0fx real time\n",
                name.c_str(), sim_s / 3600.0, static_cast<unsigned long long>(total_ticks), repetitions, wall,
                sim_s / wall);
    std::printf("full tick execution time (us): p50 %.2f p99 %.2f p99.9 %.2f max %.2f mean %.2f (bins %lld ns)\n",
                hist.quantileUs(0.5), hist.quantileUs(0.99), hist.quantileUs(0.999), hist.max_ns / 1e3,
                hist.n ? hist.sum_ns / static_cast<double>(hist.n) / 1e3 : 0.0, static_cast<long long>(kBinNs));
    std::printf("  without the 1 Hz astrometry ticks (tick %% 200 == 7, 57, 107, 157): p50 %.2f p99 %.2f p99.9 %.2f max %.2f (%llu ticks)\n",
                rest.quantileUs(0.5), rest.quantileUs(0.99), rest.quantileUs(0.999), rest.max_ns / 1e3,
                static_cast<unsigned long long>(rest.n));
    for (int i = 0; i < 4; ++i)
        std::printf("  at tick %% 200 == %u: p50 %.2f p99 %.2f max %.2f (%llu ticks)\n", kAstroPhases[i],
                    at_phase[i].quantileUs(0.5), at_phase[i].quantileUs(0.99), at_phase[i].max_ns / 1e3,
                    static_cast<unsigned long long>(at_phase[i].n));
    std::uint64_t over20 = hist.over;
    for (std::size_t b = 20'000 / kBinNs; b < kBins; ++b) over20 += hist.bins[b];
    std::printf("ticks over 20 us: %llu of %llu (%.4f %%)\n", static_cast<unsigned long long>(over20),
                static_cast<unsigned long long>(hist.n),
                100.0 * static_cast<double>(over20) / static_cast<double>(hist.n ? hist.n : 1));
    {
        Histogram base;
        baseline(hist.quantileUs(0.5), hist.n, base);
        std::uint64_t b20 = base.over;
        for (std::size_t b = 20'000 / kBinNs; b < kBins; ++b) b20 += base.bins[b];
        std::printf("machine baseline, a fixed workload of the same median, %llu times: p50 %.2f p99 %.2f p99.9 %.2f max %.2f; over 20 us %.4f %%\n",
                    static_cast<unsigned long long>(base.n), base.quantileUs(0.5), base.quantileUs(0.99),
                    base.quantileUs(0.999), base.max_ns / 1e3,
                    100.0 * static_cast<double>(b20) / static_cast<double>(base.n ? base.n : 1));
    }
    fw::Scheduler& s = ctrl.scheduler();
    std::printf("task max / mean execution time (us):");
    for (std::size_t i = 0; i < s.taskCount(); ++i) {
        const fw::TaskStats& t = s.taskStats(i);
        std::printf(" %s %.1f/%.2f", s.task(i).name, t.max_ns / 1e3,
                    t.runs ? static_cast<double>(t.total_ns) / static_cast<double>(t.runs) / 1e3 : 0.0);
    }
    std::printf("\n");
    std::printf("alloc trap: armed over %llu ticks, %llu heap calls, C calls %s\n",
                static_cast<unsigned long long>(total_ticks), static_cast<unsigned long long>(heap_calls),
                sim::alloc_trap::cWrapped() ? "wrapped (--wrap=malloc,calloc,realloc,free)" : "not wrapped (operator new/delete only)");
    return 0;
}

const sim::CliRegistrar kRegTicks(
    sim::hexsimCommands(),
    {"ticks", cmdTicks,
     "ticks [--scenario FILE] [--hours H] [--alloc-after-init new|malloc]: full-tick execution time p50/p99/p99.9/max over H simulated hours, allocation trap armed"});

}  // namespace
