#include "host-sim/sim/mount_file.hpp"

#include <vector>

namespace sim {

bool loadMountFile(const std::string& path, MountFile& out, std::string& err) {
    std::vector<char> cbuf(fw::kConfigMaxBytes), gbuf(kin::kMaxGeometryFileBytes);
    std::unique_ptr<MountFile> m(new MountFile());
    char why[600];
    if (!fw::loadMount(path.c_str(), cbuf.data(), gbuf.data(), gbuf.size(), m->cfg, m->geometry, m->setup, why, sizeof why)) {
        err = why;
        return false;
    }
    out = *m;
    return true;
}

void applyMount(const MountFile& m, SimConfig& cfg, bool controller_builtin) {
    cfg.true_geometry = m.geometry;
    cfg.plant_scales = true;
    cfg.plant_main_scale = m.setup.servo.main_scale;
    cfg.plant_aux_scale = m.setup.aux_scale;
    cfg.plant.min_length_m = m.geometry.leg_min_m - 0.01;  // the retracted stop 10 mm beyond the travel
    cfg.plant.max_length_m = m.geometry.leg_max_m;
    cfg.nodes = m.setup.network.nodes;
    cfg.limits = m.setup.modes;
    cfg.safety = m.setup.safety;
    if (controller_builtin) return;  // the controller keeps the built-in geometry and nominal encoders
    cfg.controller_geometry = m.setup.geometry;
    cfg.servo.main_scale = m.setup.servo.main_scale;
    cfg.servo.has_default_weather = m.setup.servo.has_default_weather;
    cfg.servo.default_weather = m.setup.servo.default_weather;
    cfg.aux_scale = m.setup.aux_scale;
}

}  // namespace sim
