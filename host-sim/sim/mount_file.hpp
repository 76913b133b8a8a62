// A mount configuration (docs/configuration.md) for the simulation: fw::loadMount on heap buffers, and
// the simulated mount built from it, so that `hexsim run|serve|rt-check --config FILE` runs exactly the
// configured mount: the plant gets the geometry file's joints and the encoders as calibrated, the
// controller the same geometry, calibration, limits, node ids and site.
#pragma once
#include <memory>
#include <string>

#include "firmware/mount_config.hpp"
#include "host-sim/sim/sim_board.hpp"

namespace sim {

struct MountFile {
    fw::MountConfig cfg;
    kin::GeometryParams geometry = kin::kDefaultGeometry;  // as measured (the geometry file)
    fw::MountSetup setup;
};

// False with "FILE:LINE: reason" in err.
bool loadMountFile(const std::string& path, MountFile& out, std::string& err);

// The plant's true geometry and as-built encoders, the controller's geometry, calibration, limits,
// node ids and default weather into cfg. The controller sees the set-up; `controller_builtin` gives
// the controller the built-in geometry and the nominal encoder offsets instead (what an uncalibrated
// controller would do on this mount).
void applyMount(const MountFile& m, SimConfig& cfg, bool controller_builtin = false);

}  // namespace sim
