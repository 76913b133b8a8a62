// `hexsim soak --hours H --seed N`: random valid/invalid commands with random faults, invariants checked.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/fault_campaign.hpp"

namespace {

int cmdSoak(int argc, char** argv) {
    double hours = 1.0;
    unsigned long long seed = 1;
    bool progress = false;
    for (int a = 0; a < argc; ++a) {
        const std::string o = argv[a];
        if ((o == "--hours" || o == "--seed") && a + 1 >= argc) {
            std::fprintf(stderr, "hexsim soak: %s needs a value\n", o.c_str());
            return 2;
        }
        if (o == "--hours") {
            char* end = nullptr;
            hours = std::strtod(argv[++a], &end);
            if (*end != '\0' || !std::isfinite(hours) || hours <= 0 || hours > 1000) {
                std::fprintf(stderr, "hexsim soak: --hours must be a number in (0, 1000], got '%s'\n", argv[a]);
                return 2;
            }
        } else if (o == "--seed") {
            char* end = nullptr;
            const char* v = argv[++a];
            seed = std::strtoull(v, &end, 10);
            if (*v == '\0' || *end != '\0' || v[0] == '-') {
                std::fprintf(stderr, "hexsim soak: --seed needs a non-negative integer, got '%s'\n", v);
                return 2;
            }
        } else if (o == "--progress") {
            progress = true;
        } else {
            std::fprintf(stderr, "hexsim soak: unknown option '%s' (usage: soak --hours H --seed N [--progress])\n", o.c_str());
            return 2;
        }
    }
    const sim::SoakResult r = sim::runSoak(hours, seed, progress);
    sim::printSoak(stdout, r);
    return r.violations == 0 ? 0 : 1;
}

const sim::CliRegistrar kRegSoak(sim::hexsimCommands(),
    {"soak", cmdSoak, "soak --hours H --seed N [--progress]: random commands and faults, invariants; exit 1 on a violation"});

}  // namespace
