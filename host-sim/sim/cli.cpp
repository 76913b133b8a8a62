#include "host-sim/sim/cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>

namespace sim {

CliRegistry& hextoolCommands() {
    static CliRegistry r;
    return r;
}
CliRegistry& hexsimCommands() {
    static CliRegistry r;
    return r;
}

bool parseNumber(const char* s, double& v) {
    char* end = nullptr;
    errno = 0;
    v = std::strtod(s, &end);
    return end != s && *end == '\0' && errno == 0 && std::isfinite(v);
}

void CliRegistry::usage(const char* program) const {
    std::printf("usage: %s COMMAND [ARGS]\n", program);
    std::vector<CliCommand> sorted = m_cmds;
    std::sort(sorted.begin(), sorted.end(), [](const CliCommand& a, const CliCommand& b) { return std::strcmp(a.name, b.name) < 0; });
    for (const auto& c : sorted) std::printf("  %s\n", c.help);
}

int CliRegistry::dispatch(const char* program, int argc, char** argv, const char* fallback) const {
    const char* name = argc >= 2 ? argv[1] : fallback;
    int skip = argc >= 2 ? 2 : 1;
    if (argc >= 2 && argv[1][0] == '-' && fallback && std::strcmp(argv[1], "--help") && std::strcmp(argv[1], "-h")) {
        name = fallback;  // options only: they belong to the default command
        skip = 1;
    }
    if (!name) {
        std::fprintf(stderr, "%s: missing command (try: %s help)\n", program, program);
        return 2;
    }
    if (!std::strcmp(name, "help") || !std::strcmp(name, "--help") || !std::strcmp(name, "-h")) {
        usage(program);
        return 0;
    }
    for (const auto& c : m_cmds) {
        if (std::strcmp(name, c.name)) continue;
        // -h or --help anywhere after the command: its usage line on stdout, exit 0, nothing run.
        for (int a = skip; a < argc; ++a)
            if (!std::strcmp(argv[a], "-h") || !std::strcmp(argv[a], "--help")) {
                std::printf("usage: %s %s\n", program, c.help);
                return 0;
            }
        return c.fn(argc - skip, argv + skip);
    }
    std::fprintf(stderr, "%s: unknown command '%s' (try: %s help)\n", program, name, program);
    return 2;
}

}  // namespace sim
