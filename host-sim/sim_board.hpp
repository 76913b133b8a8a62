// Forwarding header for the off-line pointing analysis, which still includes the simulation's board
// at its old path; the board lives in host-sim/sim/sim_board.hpp.
#pragma once
#include "host-sim/sim/sim_board.hpp"
