// hextool: the engineering tool (geometry, kinematics, sky coordinates). Output is machine-readable,
// one record per line; bad input exits 2 with one line on stderr.
#include <cstdio>
#include <cstring>
#include "host-sim/hextool/commands.hpp"

namespace {
struct Command { const char* name; int (*fn)(int, char**); const char* help; };
constexpr Command kCommands[] = {
    {"geometry", sim::hextool::cmdGeometry, "geometry [--file FILE]: the mount geometry"},
    {"ik", sim::hextool::cmdIk, "ik AZ EL HEXPOL: six jack lengths (m) and u-joint angles (deg)"},
    {"fk", sim::hextool::cmdFk, "fk L1 .. L6: AZ EL HEXPOL (deg) and iterations"},
    {"workspace", sim::hextool::cmdWorkspace, "workspace [--geometry FILE] [--step DEG]: leg and u-joint ranges over the sky"},
    {"corrections", sim::hextool::cmdCorrections, "corrections check FILE | apply [--set FILE] --az DEG --el DEG --hexpol DEG [...]"},
    {"sky", sim::hextool::cmdSky, "sky --utc ISO8601 --ra H --dec DEG [...]: observed AZ EL HA DEC PA"},
};
void usage(FILE* f) {
    std::fprintf(f, "usage: hextool COMMAND [ARGS]\n");
    for (const auto& c : kCommands) std::fprintf(f, "  %s\n", c.help);
}
}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) { std::fprintf(stderr, "hextool: missing command (try: hextool help)\n"); return 2; }
    if (!std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help")) { usage(stdout); return 0; }
    for (const auto& c : kCommands)
        if (!std::strcmp(argv[1], c.name)) return c.fn(argc - 2, argv + 2);
    std::fprintf(stderr, "hextool: unknown command '%s' (try: hextool help)\n", argv[1]);
    return 2;
}
