// hextool: the engineering tool (geometry, kinematics, sky coordinates, corrections). Output is
// machine-readable, one record per line; bad input exits 2 with one line on stderr. Each command
// registers itself from its own file in this folder (host-sim/sim/cli.hpp).
#include "host-sim/sim/cli.hpp"

int main(int argc, char** argv) { return sim::hextoolCommands().dispatch("hextool", argc, argv); }
