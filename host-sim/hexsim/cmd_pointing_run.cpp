// hexsim pointing-run [--stars N] [--hexpol LIST] [--seed S] [--plant-seed P] [--errors FILE] [--set FILE] --out RUN.csv:
// a simulated optical pointing run against the simulated mount (docs/pointing.md).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "host-sim/pointing/pointing_sim.hpp"
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/text_file.hpp"

namespace {
const char* kUsage =
    "usage: hexsim pointing-run [--stars N] [--hexpol LIST] [--seed S] [--plant-seed P] [--errors FILE] [--set FILE] --out RUN.csv";
int usage(const std::string& why) {
    std::fprintf(stderr, "hexsim pointing-run: %s (%s)\n", why.c_str(), kUsage);
    return 2;
}
bool readFile(const std::string& p, const sim::TextLimits& lim, std::string& text, std::string& err) {
    return sim::readTextFile(p, lim, text, err);
}

int cmdPointingRun(int argc, char** argv) {
    sim::PointingRunOptions opt;
    std::string out;
    for (int a = 0; a < argc; ++a) {
        const std::string o = argv[a];
        if (a + 1 >= argc) return usage(o + (o.rfind("--", 0) == 0 ? " needs a value" : ": unexpected argument"));
        const std::string v = argv[++a];
        char* end = nullptr;
        if (o == "--stars") {
            const long n = std::strtol(v.c_str(), &end, 10);
            if (*end || v.empty() || n < 10 || n > 2000) return usage("--stars must be a whole number 10..2000, got '" + v + "'");
            opt.stars = static_cast<int>(n);
        } else if (o == "--seed") {
            const unsigned long s = std::strtoul(v.c_str(), &end, 10);
            if (*end || v.empty()) return usage("--seed is not a whole number: '" + v + "'");
            opt.seed = static_cast<unsigned>(s);
        } else if (o == "--plant-seed") {
            const unsigned long s = std::strtoul(v.c_str(), &end, 10);
            if (*end || v.empty()) return usage("--plant-seed is not a whole number: '" + v + "'");
            opt.plant_seed = static_cast<unsigned>(s);
        } else if (o == "--hexpol") {
            opt.hexpol_deg.clear();
            std::stringstream ss(v);
            std::string item;
            while (std::getline(ss, item, ',')) {
                const double h = std::strtod(item.c_str(), &end);
                if (item.empty() || *end || !std::isfinite(h) || std::fabs(h) > 30.0)
                    return usage("--hexpol wants a comma list of deg within +-30, got '" + item + "'");
                opt.hexpol_deg.push_back(h);
            }
            if (opt.hexpol_deg.empty()) return usage("--hexpol is empty");
        } else if (o == "--errors") {
            std::string text, err;
            std::string rerr;
            if (!readFile(v, sim::kSmallTextLimits, text, rerr)) return usage("errors file: " + rerr);
            if (!sim::parsePointingErrors(text, v, opt.errors, err)) return usage(err);
        } else if (o == "--set") {
            std::string rerr;
            if (!readFile(v, sim::kCorrectionFileLimits, opt.set_text, rerr)) return usage("correction set: " + rerr);
        } else if (o == "--out") {
            out = v;
        } else {
            return usage("unknown option '" + o + "'");
        }
    }
    if (out.empty()) return usage("--out RUN.csv is required");
    sim::PointingRun run;
    sim::PointingRunStats st;
    std::string err;
    if (!sim::simulatePointingRun(opt, run, st, err)) {
        std::fprintf(stderr, "hexsim pointing-run: %s\n", err.c_str());
        return 2;
    }
    std::ofstream f(out);
    if (!f) return usage("cannot write '" + out + "'");
    f << sim::formatPointingRun(run);
    std::printf("images %zu count\npresets %d count\nrejected %d count\nsim_time %.1f s\nwall_time %.2f s\n",
                run.rows.size(), st.presets, st.rejected, st.sim_time_s, st.wall_s);
    return 0;
}

const sim::CliRegistrar kRegPointingRun(sim::hexsimCommands(),
                                        {"pointing-run", cmdPointingRun,
                                         "pointing-run [--stars N] [--hexpol LIST] [--seed S] [--plant-seed P] [--errors FILE] [--set FILE] --out RUN.csv: simulated optical pointing run"});
}  // namespace
