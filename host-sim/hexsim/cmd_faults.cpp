// `hexsim faults [--seed N] [--only TEXT]`: the fault-injection campaign table (issue 8, docs/faults.md).
#include <cstdio>
#include <cstdlib>
#include <string>
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/fault_campaign.hpp"

namespace {

bool parseU64(const char* s, std::uint64_t& out) {
    if (!s || !*s) return false;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s, &end, 10);
    if (*end != '\0' || s[0] == '-') return false;
    out = v;
    return true;
}

int cmdFaults(int argc, char** argv) {
    std::uint64_t seed = 1;
    bool progress = false;
    std::string only;
    for (int a = 0; a < argc; ++a) {
        const std::string o = argv[a];
        if (o == "--seed") {
            if (a + 1 >= argc || !parseU64(argv[a + 1], seed)) {
                std::fprintf(stderr, "hexsim faults: --seed needs a non-negative integer, got '%s'\n", a + 1 < argc ? argv[a + 1] : "");
                return 2;
            }
            ++a;
        } else if (o == "--only") {
            if (a + 1 >= argc || argv[a + 1][0] == '\0') {
                std::fprintf(stderr, "hexsim faults: --only needs the text of a fault name (e.g. 'bus-off')\n");
                return 2;
            }
            only = argv[++a];
        } else if (o == "--progress") {
            progress = true;
        } else {
            std::fprintf(stderr, "hexsim faults: unknown option '%s' (usage: faults [--seed N] [--only TEXT] [--progress])\n", o.c_str());
            return 2;
        }
    }
    const auto rows = sim::runFaultCampaign(seed, progress, only);
    if (rows.empty()) {
        std::fprintf(stderr, "hexsim faults: no fault class matches --only '%s'\n", only.c_str());
        return 2;
    }
    const int failed = sim::printFaultTable(stdout, rows);
    return failed == 0 ? 0 : 1;
}

const sim::CliRegistrar kRegFaults(sim::hexsimCommands(),
    {"faults", cmdFaults, "faults [--seed N] [--only TEXT] [--progress]: fault-injection campaign table (only the classes whose name contains TEXT); exit 1 if a row fails"});

}  // namespace
