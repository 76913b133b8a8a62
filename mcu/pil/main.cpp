// mcu-pil: the controller processor-in-the-loop on the Cortex-M7 (QEMU mps2-an500, docs/mcu.md). The
// loop libraries, ERFA and the simulation library's nodes and plant run inside the image, in lock-step
// as `hexsim run` (the CANopen path), through the default scenario and track30. Prints hexsim's summary
// per scenario, the heap calls per window, the controller tick's instruction distribution and the stack
// high-water mark; writes each scenario's telemetry CSV to the host (semihosting) when given a folder.
// Exit status: 0, 1 (a refusal, a time-out, a heap call or operator delete inside the loop), 2 (usage).
//
// Command line (qemu -append): [--out DIR] [--end S] [SCENARIO...]; SCENARIO is default or track30
// (both when none); --end S ends each run at S simulated seconds (a bounded part of the scenario).
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "host-sim/sim/run.hpp"
#include "mcu/board/board.hpp"
#include "textio/number.hpp"

extern "C" const char g_scn_track30[];

namespace {

// The controller's tick (fw::Controller::runTick, linked with --wrap): its instructions into a
// histogram; heap calls inside it and inside the board's step land in the Loop window.
struct TickStats {
    static constexpr std::uint32_t kFineBin = 1000, kFineBins = 200;      // 0..200 k in 1 k
    static constexpr std::uint32_t kCoarseBin = 50000, kCoarseBins = 60;  // 200 k..3.2 M in 50 k
    std::uint32_t fine[kFineBins] = {}, coarse[kCoarseBins] = {}, over = 0;
    std::uint64_t n = 0, sum = 0, max = 0, min = 0;  // all zero: in .bss, not .data
    std::uint32_t max_tick = 0, above_60k = 0;
    // Per tick % 200 (the place in the second, docs/scheduler.md): the largest tick and the ticks above 60 000.
    static constexpr std::uint32_t kPhases = 200;
    std::uint32_t phase_max[kPhases] = {}, phase_above[kPhases] = {};
    void add(std::uint64_t v, std::uint32_t tick) {
        ++n;
        const std::uint32_t ph = tick % kPhases;
        if (v > phase_max[ph]) phase_max[ph] = static_cast<std::uint32_t>(v > 0xffffffffu ? 0xffffffffu : v);
        if (v > 60000) ++phase_above[ph];
        sum += v;
        if (v > max) { max = v; max_tick = tick; }
        if (n == 1 || v < min) min = v;
        if (v > 60000) ++above_60k;
        if (v < kFineBin * kFineBins) ++fine[v / kFineBin];
        else if (v < kFineBin * kFineBins + std::uint64_t{kCoarseBin} * kCoarseBins)
            ++coarse[(v - kFineBin * kFineBins) / kCoarseBin];
        else ++over;
    }
    // Zeroed in place (a temporary of this size would land on the stack the run measures).
    void reset() { std::memset(this, 0, sizeof *this); }
    // Upper edge of the bin holding the q-quantile (instructions; the bins' width is the resolution).
    std::uint64_t quantile(double q) const {
        const std::uint64_t want = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
        std::uint64_t c = 0;
        for (std::uint32_t i = 0; i < kFineBins; ++i)
            if ((c += fine[i]) >= want) return std::uint64_t{i + 1} * kFineBin;
        for (std::uint32_t i = 0; i < kCoarseBins; ++i)
            if ((c += coarse[i]) >= want) return kFineBin * kFineBins + std::uint64_t{i + 1} * kCoarseBin;
        return max;
    }
};
TickStats g_ticks;
std::uint32_t g_in_tick = 0;

}  // namespace

extern "C" void __real__ZN2fw10Controller7runTickEm(void* self, std::uint32_t tick);
extern "C" void __wrap__ZN2fw10Controller7runTickEm(void* self, std::uint32_t tick) {
    const mcu::HeapWindow w = mcu::heapWindow();
    mcu::setHeapWindow(mcu::HeapWindow::Loop);
    const std::uint64_t i0 = mcu::instructions();
    __real__ZN2fw10Controller7runTickEm(self, tick);
    const std::uint64_t i1 = mcu::instructions();
    mcu::setHeapWindow(w);
    if (g_in_tick) g_ticks.add(i1 - i0, tick);
}
// SimBoard::step: the lifecycle cycle (bus, controller tick) and the simulated nodes and plant.
extern "C" void __real__ZN3sim8SimBoard4stepEv(void* self);
extern "C" void __wrap__ZN3sim8SimBoard4stepEv(void* self) {
    const mcu::HeapWindow w = mcu::heapWindow();
    mcu::setHeapWindow(mcu::HeapWindow::Loop);
    __real__ZN3sim8SimBoard4stepEv(self);
    mcu::setHeapWindow(w);
}

namespace {

unsigned long long ull(std::uint64_t v) { return v; }

int usage(const char* why) {
    std::fprintf(stderr, "mcu-pil: %s (usage: [--out DIR] [--end S] [default|track30]...)\n", why);
    return 2;
}

// Ends the scenario at `end_s` simulated seconds: the steps due before it, then `end`. Only the
// absolute (`at`) steps are known in advance, so the cut is after the last `at` step before end_s.
void cutAt(sim::Scenario& sc, double end_s) {
    std::size_t keep = 0;
    for (; keep < sc.steps.size(); ++keep) {
        const sim::ScenarioStep& st = sc.steps[keep];
        if (st.timing != sim::ScenarioStep::Timing::At || st.time_s >= end_s) break;
    }
    sc.steps.resize(keep);
    sim::ScenarioStep e;
    e.kind = sim::ScenarioStep::Kind::End;
    e.timing = sim::ScenarioStep::Timing::At;
    e.time_s = end_s;
    e.text = "end (--end)";
    sc.steps.push_back(e);
}

int runOne(const char* name, const char* text, const char* out_dir, double end_s) {
    mcu::setHeapWindow(mcu::HeapWindow::Init);
    const std::uint32_t loop0 = mcu::heapCalls(mcu::HeapWindow::Loop);
    const std::uint32_t harness0 = mcu::heapCalls(mcu::HeapWindow::Harness);
    sim::Scenario sc;
    std::string err;
    if (!sim::parseScenario(text, name, sc, err)) {
        std::fprintf(stderr, "mcu-pil: %s\n", err.c_str());
        return 2;
    }
    if (end_s > 0) cutAt(sc, end_s);
    std::FILE* csv = nullptr;
    static char csv_buf[8192];
    std::string path;
    if (out_dir) {
        path = std::string(out_dir) + "/telemetry_" + name + ".csv";
        csv = std::fopen(path.c_str(), "w");
        if (!csv) {
            std::fprintf(stderr, "mcu-pil: cannot write telemetry '%s' (semihosting)\n", path.c_str());
            return 2;
        }
        (void)std::setvbuf(csv, csv_buf, _IOFBF, sizeof csv_buf);  // no buffer allocated in the run
        sim::writeCsvHeader(csv, false);
    }
    sim::SimConfig cfg;
    cfg.canopen = true;  // as `hexsim run`: the firmware's CANopen path
    // The board (controller, correction sets, nodes, plant) is built on the heap before the loop and
    // freed after it, outside the loop window, so the next scenario reuses the memory.
    std::unique_ptr<sim::SimBoard> board(new sim::SimBoard(cfg));
    if (!board->init()) {
        std::fprintf(stderr, "mcu-pil: %s: the controller could not establish its position\n", name);
        return 1;
    }
    g_ticks.reset();
    g_in_tick = 1;
    sim::RunOptions opt;
    opt.telemetry_csv = csv;
    const std::uint32_t init_calls = mcu::heapCalls(mcu::HeapWindow::Init);
    mcu::setHeapWindow(mcu::HeapWindow::Harness);
    const std::uint64_t i0 = mcu::instructions();
    sim::RunResult r = sim::runScenario(*board, sc, opt);
    const std::uint64_t i1 = mcu::instructions();
    mcu::setHeapWindow(mcu::HeapWindow::Init);
    g_in_tick = 0;
    if (csv) std::fclose(csv);
    std::printf("== %s%s\n", name, end_s > 0 ? " (bounded by --end)" : "");
    sim::printSummary(stdout, r);
    const std::uint32_t loop_calls = mcu::heapCalls(mcu::HeapWindow::Loop) - loop0;
    textio::print("\nsimulated %.1f s in %llu instructions; %llu telemetry records%s%s\n", r.sim_time_s, ull(i1 - i0),
                ull(r.telemetry_records), csv ? " -> " : "", csv ? path.c_str() : "");
    std::printf("heap calls: %" PRIu32 " up to init (total), %" PRIu32 " in the loop (controller tick, nodes, plant), %" PRIu32
                " in the scenario harness\n",
                init_calls, loop_calls, mcu::heapCalls(mcu::HeapWindow::Harness) - harness0);
    const TickStats& t = g_ticks;
    textio::print("controller tick (instructions, %" PRIu32 "-instruction bins): n %llu min %llu mean %llu p50 %llu p99 %llu"
                " p99.9 %llu max %llu (tick %" PRIu32 "), above 60000: %" PRIu32 "\n",
                TickStats::kFineBin, ull(t.n), ull(t.n ? t.min : 0), ull(t.n ? t.sum / t.n : 0), ull(t.quantile(0.5)),
                ull(t.quantile(0.99)), ull(t.quantile(0.999)), ull(t.max), t.max_tick, t.above_60k);
    // The five heaviest places in the second (tick % 200: the largest tick there, the ticks above 60 000).
    std::printf("controller tick by tick %% 200 (the heaviest five, phase:largest:ticks above 60000):");
    bool used[TickStats::kPhases] = {};
    for (int k = 0; k < 5; ++k) {
        std::uint32_t best = 0, at = 0;
        for (std::uint32_t ph = 0; ph < TickStats::kPhases; ++ph)
            if (!used[ph] && t.phase_max[ph] >= best) { best = t.phase_max[ph]; at = ph; }
        used[at] = true;
        std::printf(" %" PRIu32 ":%" PRIu32 ":%" PRIu32, at, best, t.phase_above[at]);
    }
    std::printf("\n");
    int status = 0;
    if (r.timed_out) { textio::print(stderr, "mcu-pil: %s: scenario did not end within %.0f s\n", name, opt.max_time_s); status = 1; }
    for (const sim::RunRefusal& x : r.refusals) {
        std::fprintf(stderr, "mcu-pil: %s:%d: '%s' refused: %s\n", name, x.line, x.command.c_str(), x.reason.c_str());
        status = 1;
    }
    if (loop_calls) { std::fprintf(stderr, "mcu-pil: %s: %" PRIu32 " heap calls inside the loop\n", name, loop_calls); status = 1; }
    return status;
}

}  // namespace

int main() {
    mcu::sysTickStart();
    static char line[512];
    if (!mcu::commandLine(line, sizeof line)) line[0] = '\0';
    // argv[0] is the image's name (qemu puts the kernel's path first when -append is given).
    const char* out_dir = nullptr;
    double end_s = 0;
    const char* names[4];
    int n = 0;
    char* save = line;
    auto next = [&save]() -> char* {
        while (*save == ' ') ++save;
        if (!*save) return nullptr;
        char* w = save;
        while (*save && *save != ' ') ++save;
        if (*save) *save++ = '\0';
        return w;
    };
    (void)next();  // the image's name
    for (char* w = next(); w; w = next()) {
        if (std::strcmp(w, "--out") == 0) {
            out_dir = next();
            if (!out_dir) return usage("--out needs a folder");
        } else if (std::strcmp(w, "--end") == 0) {
            const char* v = next();
            if (!v || !textio::parseDouble(v, end_s) || !(end_s > 0)) return usage("--end needs a positive number of seconds");
        } else if (std::strcmp(w, "default") == 0 || std::strcmp(w, "track30") == 0) {
            if (n == 4) return usage("too many scenarios");
            names[n++] = w;
        } else {
            std::fprintf(stderr, "mcu-pil: unknown argument '%s'\n", w);
            return usage("unknown argument");
        }
    }
    if (n == 0) { names[n++] = "default"; names[n++] = "track30"; }
    int status = 0;
    for (int k = 0; k < n; ++k) {
        const bool dflt = std::strcmp(names[k], "default") == 0;
        const int s = runOne(names[k], dflt ? sim::kDefaultScenario : g_scn_track30, out_dir, end_s);
        if (s > status) status = s;
        std::printf("\n");
    }
    // newlib's printf has no %zu: sizes as unsigned long.
    std::printf("stack: %lu of %lu bytes used (high-water mark); heap: %lu bytes at most taken from sbrk\n",
                static_cast<unsigned long>(mcu::stackUsedBytes()), static_cast<unsigned long>(mcu::stackSizeBytes()),
                static_cast<unsigned long>(mcu::heapPeakBytes()));
    std::printf("mcu-pil: exit %d\n", status);
    return status;
}
