// hexsim run [--scenario FILE] [--seed N] [--telemetry FILE.csv] [--realtime] [--timings] [--direct] [--corrections FILE]: a scenario
// in lock-step against the simulated mount, with a summary table (docs/sim.md).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>

#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/run.hpp"

namespace {
int usage(const char* why) {
    std::fprintf(stderr, "hexsim: %s\nusage: hexsim run [--scenario FILE] [--seed N] [--telemetry FILE.csv] [--realtime] [--timings] [--direct] [--corrections FILE]\n", why);
    return 2;
}

int cmdRun(int argc, char** argv) {
    int a = 0;
    std::string scenario_file, csv = "build/sim/telemetry.csv";
    bool realtime = false, timings = false, direct = false;
    std::string corrections_file;
    unsigned long seed = 1;
    for (; a < argc; ++a) {
        std::string o = argv[a];
        auto value = [&](const char* name) -> const char* {
            if (a + 1 >= argc) { usage((std::string(name) + " needs a value").c_str()); std::exit(2); }
            return argv[++a];
        };
        if (o == "--scenario") scenario_file = value("--scenario");
        else if (o == "--telemetry") csv = value("--telemetry");
        else if (o == "--seed") {
            const char* v = value("--seed");
            char* end = nullptr;
            seed = std::strtoul(v, &end, 10);
            if (*end || !*v) return usage((std::string("--seed is not a whole number: '") + v + "'").c_str());
        } else if (o == "--realtime") realtime = true;
        else if (o == "--timings") timings = true;
        else if (o == "--direct") direct = true;
        else if (o == "--corrections") corrections_file = value("--corrections");
        else return usage((std::string("unknown option '") + o + "'").c_str());
    }
    (void)seed;  // no random element in the default plant yet; kept for scenarios with noise
    sim::Scenario sc;
    std::string err;
    if (!sim::loadScenario(scenario_file, sc, err)) {
        std::fprintf(stderr, "hexsim: %s\n", err.c_str());
        return 2;
    }
    if (csv == "build/sim/telemetry.csv") { mkdir("build", 0755); mkdir("build/sim", 0755); }
    std::FILE* f = std::fopen(csv.c_str(), "w");
    if (!f) return usage((std::string("cannot write telemetry '") + csv + "'").c_str());
    sim::writeCsvHeader(f, timings);

    sim::SimConfig cfg;
    cfg.canopen = !direct;  // the firmware's CANopen path unless --direct
    sim::SimBoard board(cfg);
    if (!corrections_file.empty()) {  // a correction set at start-up (docs/corrections.md)
        std::ifstream cin(corrections_file);
        if (!cin) return usage((std::string("cannot read corrections '") + corrections_file + "'").c_str());
        std::stringstream cs;
        cs << cin.rdbuf();
        const std::string ctext = cs.str();
        corr::ParseError cerr;
        if (!board.corrections().load(ctext.data(), ctext.size(), cerr)) {
            std::fprintf(stderr, "hexsim: %s:%d: %s\n", corrections_file.c_str(), cerr.line, cerr.reason);
            return 2;
        }
        board.corrections().swapIfPending();
        board.controller().servo().setCorrections(&board.corrections());
    }
    if (!board.init()) {
        std::fprintf(stderr, "hexsim: the controller could not establish its position\n");
        return 1;
    }
    sim::RunOptions opt;
    opt.telemetry_csv = f;
    opt.csv_timings = timings;
    opt.progress = isatty(2);
    opt.realtime = realtime;
    auto w0 = std::chrono::steady_clock::now();
    sim::RunResult r = sim::runScenario(board, sc, opt);
    auto w1 = std::chrono::steady_clock::now();
    std::fclose(f);
    const double wall = std::chrono::duration<double>(w1 - w0).count();
    sim::printSummary(stdout, r);
    std::printf("\nsimulated %.1f s in %.3f s wall: %.0fx real time; %llu telemetry records -> %s\n", r.sim_time_s, wall,
                r.sim_time_s / wall, static_cast<unsigned long long>(r.telemetry_records), csv.c_str());
    fw::Scheduler& s = board.controller().scheduler();
    std::printf("task max execution time (us):");
    for (std::size_t i = 0; i < s.taskCount(); ++i)
        std::printf(" %s %.1f", s.task(i).name, s.taskStats(i).max_ns / 1e3);
    std::printf("\n");
    if (r.timed_out) { std::fprintf(stderr, "hexsim: scenario did not end within %.0f s\n", opt.max_time_s); return 1; }
    return 0;
}

const sim::CliRegistrar kRegRun(sim::hexsimCommands(),
                                {"run", cmdRun, "run [--scenario FILE] [--seed N] [--telemetry FILE.csv] [--realtime] [--timings] [--direct] [--corrections FILE]: a scenario against the simulated mount"});
}  // namespace
