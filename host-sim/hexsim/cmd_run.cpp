// hexsim run [--config FILE] [--scenario FILE] [--seed N] [--telemetry FILE.csv] [--realtime] [--timings] [--direct] [--uncalibrated] [--corrections FILE|none] [--plant FILE] [--wind SPEED_MPS[,FROM_DEG]]: a scenario
// in lock-step against the simulated mount (the configured one with --config: docs/configuration.md),
// with a summary table (docs/sim.md).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <sys/stat.h>

#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/mount_file.hpp"
#include "host-sim/sim/plant_file.hpp"
#include "host-sim/sim/run.hpp"
#include "host-sim/sim/text_file.hpp"

namespace {
int usage(const char* why) {
    std::fprintf(stderr, "hexsim run: %s (usage: hexsim run --help)\n", why);
    return 2;
}

int cmdRun(int argc, char** argv) {
    int a = 0;
    std::string scenario_file, csv = "build/sim/telemetry.csv";
    bool realtime = false, timings = false, direct = false, uncalibrated = false;
    std::string corrections_file, plant_file, config_file;
    double wind_mps = -1, wind_from_deg = 0;
    unsigned long seed = 1;
    for (; a < argc; ++a) {
        std::string o = argv[a];
        auto value = [&](const char* name) -> const char* {
            if (a + 1 >= argc) { usage((std::string(name) + " needs a value").c_str()); std::exit(2); }
            return argv[++a];
        };
        if (o == "--scenario") scenario_file = value("--scenario");
        else if (o == "--config") config_file = value("--config");
        else if (o == "--telemetry") csv = value("--telemetry");
        else if (o == "--seed") {
            const char* v = value("--seed");
            char* end = nullptr;
            seed = std::strtoul(v, &end, 10);
            if (*end || !*v) return usage((std::string("--seed is not a whole number: '") + v + "'").c_str());
        } else if (o == "--realtime") realtime = true;
        else if (o == "--timings") timings = true;
        else if (o == "--direct") direct = true;
        else if (o == "--uncalibrated") uncalibrated = true;
        else if (o == "--corrections") corrections_file = value("--corrections");
        else if (o == "--plant") plant_file = value("--plant");
        else if (o == "--wind") {
            const std::string v = value("--wind");
            char* end = nullptr;
            wind_mps = std::strtod(v.c_str(), &end);
            if (end != v.c_str() && *end == ',') {
                const char* d = end + 1;
                wind_from_deg = std::strtod(d, &end);
                if (end == d) return usage(("--wind: FROM_DEG is not a number in '" + v + "'").c_str());
            }
            if (end == v.c_str() || *end || !(wind_mps >= 0 && wind_mps <= 100) || !std::isfinite(wind_from_deg))
                return usage(("--wind needs SPEED_MPS[,FROM_DEG] with 0 <= SPEED_MPS <= 100, got '" + v + "'").c_str());
        }
        else return usage((std::string("unknown option '") + o + "'").c_str());
    }
    sim::PlantFile plant;  // the realistic plant when --plant is given (docs/plant.md); else the ideal one
    if (!plant_file.empty()) {
        std::string perr;
        if (!sim::loadPlant(plant_file, plant, perr)) {
            std::fprintf(stderr, "hexsim: %s\n", perr.c_str());
            return 2;
        }
    }
    std::unique_ptr<sim::MountFile> mount;  // the configured mount (docs/configuration.md)
    if (!config_file.empty()) {
        mount.reset(new sim::MountFile());
        std::string merr;
        if (!sim::loadMountFile(config_file, *mount, merr)) {
            std::fprintf(stderr, "hexsim: %s\n", merr.c_str());
            return 2;
        }
        if (corrections_file.empty()) corrections_file = mount->cfg.corrections_file;
    } else if (uncalibrated) {
        return usage("--uncalibrated is for a configured mount: give --config FILE too");
    }
    if (corrections_file == "none") corrections_file.clear();  // no set, not even the configured one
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
    // The task times the scheduler measures feed the supervisor's overrun watchdog (3 servo runs over
    // 1 ms in a row trip it): from the host's clock, a loaded or slow host (or the instruction counter,
    // HEXSIM_ICOUNT) would change the run. So the simulated CPU timer (every task 0 ns), the same
    // telemetry on every host; --timings asks for the real times (CSV columns, the summary line) and
    // accepts that the host's speed then enters the run, as on the target.
    cfg.real_cpu_timer = timings;
    if (const char* ic = std::getenv("HEXSIM_ICOUNT"); ic && *ic) cfg.real_cpu_timer = false;
    if (!plant_file.empty()) {
        cfg.plant.mech = plant.mech;
        cfg.plant_mass = plant.mass;
        cfg.wind = plant.wind;
        if (plant.has_servo) fw::applyGains(plant.gains, cfg.servo);
    }
    if (mount) sim::applyMount(*mount, cfg, uncalibrated);
    cfg.wind_seed = seed;  // the gusts (realistic plant)
    if (wind_mps >= 0) {
        cfg.wind.speed_mps = wind_mps;
        cfg.wind.from_deg = wind_from_deg;
    }
    sim::SimBoard board(cfg);
    if (mount) board.controller().modes().tracker().setSite(mount->setup.site, 0.0);
    if (!corrections_file.empty()) {  // a correction set at start-up (docs/corrections.md)
        std::string ctext, rerr;
        if (!sim::readTextFile(corrections_file, sim::kCorrectionFileLimits, ctext, rerr)) {
            std::fprintf(stderr, "hexsim run: corrections: %s\n", rerr.c_str());
            return 2;
        }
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
    sim::printPlantSummary(stdout, r);
    std::printf("\nsimulated %.1f s in %.3f s wall: %.0fx real time; %llu telemetry records -> %s\n", r.sim_time_s, wall,
                r.sim_time_s / wall, static_cast<unsigned long long>(r.telemetry_records), csv.c_str());
    fw::Scheduler& s = board.controller().scheduler();
    if (cfg.real_cpu_timer) {
        std::printf("task max execution time (us):");
        for (std::size_t i = 0; i < s.taskCount(); ++i)
            std::printf(" %s %.1f", s.task(i).name, s.taskStats(i).max_ns / 1e3);
        std::printf("\n");
    } else {
        std::printf("task max execution time: not measured (the simulated CPU timer; --timings measures them)\n");
    }
    if (r.timed_out) { std::fprintf(stderr, "hexsim: scenario did not end within %.0f s\n", opt.max_time_s); return 1; }
    for (const sim::RunRefusal& x : r.refusals)
        std::fprintf(stderr, "hexsim: %s:%d: '%s' refused: %s\n", scenario_file.empty() ? "default" : scenario_file.c_str(), x.line,
                     x.command.c_str(), x.reason.c_str());
    if (!r.refusals.empty()) return 1;
    return 0;
}

const sim::CliRegistrar kRegRun(sim::hexsimCommands(),
                                {"run", cmdRun, "run [--config FILE] [--scenario FILE] [--seed N] [--telemetry FILE.csv] [--realtime] [--timings] [--direct] [--uncalibrated] [--corrections FILE|none] [--plant FILE] [--wind SPEED_MPS[,FROM_DEG]]: a scenario against the simulated mount"});
}  // namespace
