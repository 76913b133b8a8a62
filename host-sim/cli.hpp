// Forwarding header for hextool's pointing command, which still includes the command registry at its
// old path; the registry lives in host-sim/sim/cli.hpp.
#pragma once
#include "host-sim/sim/cli.hpp"
