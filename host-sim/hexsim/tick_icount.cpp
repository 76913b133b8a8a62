// The per-tick instruction count (make icount-report, docs/benchmarks.md): hexsim is linked with
// fw::Controller::runTick wrapped (mk/icount.mk, -Wl,--wrap), and when HEXSIM_ICOUNT names a file the
// wrapper reads the guest instruction count of `valgrind --tool=icount` (host-sim/icount/) before and
// after every tick, histograms the differences and, at exit, writes the distribution to that file:
// ticks, p50, p99, p99.9, max and what the maximum tick was doing (tick, tick % 200, the mode before and
// after, commands taken), and the same for the ticks that took no command. Without HEXSIM_ICOUNT the wrapper only calls the tick.
#include <cinttypes>
#include <cstdio>
#include <cstdlib>

#include "firmware/controller.hpp"
#include "host-sim/icount/icount.h"

extern "C" void __real__ZN2fw10Controller7runTickEj(fw::Controller* self, std::uint32_t tick);

namespace {

// 100-instruction bins up to 4 000 000 instructions a tick; above that only the maximum is exact.
constexpr std::uint64_t kBin = 100;
constexpr std::size_t kBins = 40'000;

struct Probe {
    const char* path = nullptr;
    std::uint64_t bins[kBins] = {};
    std::uint64_t n = 0, over = 0, sum = 0, max = 0;
    std::uint64_t above_budget = 0;
    std::uint32_t max_tick = 0, max_index = 0;
    fw::Mode max_from = fw::Mode::Idle, max_to = fw::Mode::Idle;
    std::uint32_t max_cmds = 0;
    // The same over the ticks that took no command (the command's own work excluded: docs/scheduler.md).
    std::uint64_t max_nocmd = 0;
    std::uint32_t max_nocmd_tick = 0, max_nocmd_index = 0;
    fw::Mode max_nocmd_mode = fw::Mode::Idle;
    std::uint64_t overhead = 0;  // the two reads themselves, measured once
    // The first kListed ticks above the budget, each with what it was doing.
    struct Over {
        std::uint64_t count;
        std::uint32_t tick, index, cmds;
        fw::Mode from, to;
    };
    static constexpr std::size_t kListed = 64;
    Over listed[kListed] = {};
    std::size_t n_listed = 0;

    std::uint64_t quantile(double q) const {
        const std::uint64_t want = static_cast<std::uint64_t>(q * static_cast<double>(n) + 0.999999);
        std::uint64_t acc = 0;
        for (std::size_t b = 0; b < kBins; ++b) {
            acc += bins[b];
            if (acc >= want && acc > 0) return (b + 1) * kBin < max ? (b + 1) * kBin : max;
        }
        return max;
    }
    void write() const;
};

Probe g_probe;
constexpr std::uint64_t kBudget = 60'000;  // instructions a tick (issue 25)

void Probe::write() const {
    std::FILE* f = std::fopen(path, "w");
    if (!f) {
        std::fprintf(stderr, "hexsim: HEXSIM_ICOUNT: cannot write %s\n", path);
        return;
    }
    std::fprintf(f, "ticks %" PRIu64 "\nmean %.0f\np50 %" PRIu64 "\np99 %" PRIu64 "\np99.9 %" PRIu64 "\nmax %" PRIu64 "\n", n,
                 n ? static_cast<double>(sum) / static_cast<double>(n) : 0.0, quantile(0.5), quantile(0.99),
                 quantile(0.999), max);
    std::fprintf(f, "above %" PRIu64 " %" PRIu64 "\n", kBudget, above_budget);
    std::fprintf(f, "max_at tick %" PRIu32 " (call %" PRIu32 ", tick %% 200 = %" PRIu32 "), mode %s -> %s, %" PRIu32
                 " command(s) taken\n",
                 max_tick, max_index, max_tick % 200, fw::modeName(max_from), fw::modeName(max_to), max_cmds);
    std::fprintf(f, "max_nocmd %" PRIu64 " at tick %" PRIu32 " (call %" PRIu32 ", tick %% 200 = %" PRIu32 "), mode %s\n",
                 max_nocmd, max_nocmd_tick, max_nocmd_index, max_nocmd_tick % 200, fw::modeName(max_nocmd_mode));
    for (std::size_t k = 0; k < n_listed; ++k) {
        const Over& o = listed[k];
        std::fprintf(f, "over %" PRIu64 " tick %" PRIu32 " (call %" PRIu32 ", tick %% 200 = %" PRIu32 "), mode %s -> %s, %" PRIu32
                     " command(s) taken\n",
                     o.count, o.tick, o.index, o.tick % 200, fw::modeName(o.from), fw::modeName(o.to), o.cmds);
    }
    for (std::size_t b = 0; b < kBins; ++b)
        if (bins[b]) std::fprintf(f, "bin %zu %" PRIu64 "\n", b * kBin, bins[b]);
    if (over) std::fprintf(f, "bin_over %" PRIu64 "\n", over);
    std::fclose(f);
}

void writeAtExit() { g_probe.write(); }

// Runs before main: HEXSIM_ICOUNT without the icount tool is an error, not an empty histogram.
struct Arm {
    Arm() {
        const char* p = std::getenv("HEXSIM_ICOUNT");
        if (!p || !*p) return;
        const std::uint64_t a = ICOUNT_NOW();
        const std::uint64_t b = ICOUNT_NOW();
        if (a == 0) {
            std::fprintf(stderr, "hexsim: HEXSIM_ICOUNT=%s is set but hexsim is not running under "
                                 "valgrind --tool=icount (make icount-report)\n", p);
            std::exit(2);
        }
        g_probe.overhead = b - a;
        g_probe.path = p;
        std::atexit(writeAtExit);
    }
} g_arm;

}  // namespace

extern "C" void __wrap__ZN2fw10Controller7runTickEj(fw::Controller* self, std::uint32_t tick) {
    if (!g_probe.path) return __real__ZN2fw10Controller7runTickEj(self, tick);
    const fw::Mode from = self->modes().mode();
    const std::uint32_t taken = self->commandsTaken();
    const std::uint64_t a = ICOUNT_NOW();
    __real__ZN2fw10Controller7runTickEj(self, tick);
    const std::uint64_t b = ICOUNT_NOW();
    const std::uint64_t d = b - a - g_probe.overhead;
    Probe& p = g_probe;
    const std::uint64_t bin = d / kBin;
    if (bin < kBins) ++p.bins[bin];
    else ++p.over;
    ++p.n;
    p.sum += d;
    if (d > kBudget) {
        ++p.above_budget;
        if (p.n_listed < Probe::kListed)
            p.listed[p.n_listed++] = {d, tick, static_cast<std::uint32_t>(p.n - 1), self->commandsTaken() - taken, from,
                                      self->modes().mode()};
    }
    if (self->commandsTaken() == taken && d > p.max_nocmd) {
        p.max_nocmd = d;
        p.max_nocmd_tick = tick;
        p.max_nocmd_index = static_cast<std::uint32_t>(p.n - 1);
        p.max_nocmd_mode = self->modes().mode();
    }
    if (d > p.max) {
        p.max = d;
        p.max_tick = tick;
        p.max_index = static_cast<std::uint32_t>(p.n - 1);
        p.max_from = from;
        p.max_to = self->modes().mode();
        p.max_cmds = self->commandsTaken() - taken;
    }
}
