// hexsim: the controller against the simulated mount. Commands register themselves from their own
// files in this folder (host-sim/sim/cli.hpp); with no command, or options only, it runs the default scenario.
#include "host-sim/sim/cli.hpp"

int main(int argc, char** argv) { return sim::hexsimCommands().dispatch("hexsim", argc, argv, "run"); }
