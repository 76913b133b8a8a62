#include "host-sim/sim/plant_file.hpp"

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

namespace sim {

namespace {
struct Key {
    const char* section;
    const char* name;
    double* dst;
    int count;  // 1 or 3
    double lo, hi;
};

bool parseNumbers(std::istringstream& in, double* v, int n) {
    for (int k = 0; k < n; ++k) {
        std::string w;
        if (!(in >> w)) return false;
        char* end = nullptr;
        v[k] = std::strtod(w.c_str(), &end);
        if (*end || !std::isfinite(v[k])) return false;
    }
    std::string extra;
    return !(in >> extra);
}
}  // namespace

bool parsePlant(const std::string& text, const std::string& name, PlantFile& out, std::string& error) {
    PlantFile p = out;
    JackMechParams& m = p.mech;
    double com[3] = {p.mass.com_m.x(), p.mass.com_m.y(), p.mass.com_m.z()};
    double cp[3] = {p.wind.pressure_centre_m.x(), p.wind.pressure_centre_m.y(), p.wind.pressure_centre_m.z()};
    double components = p.wind.components;
    const Key keys[] = {
        {"jack", "substep_s", &m.substep_s, 1, 1e-5, 0.005},
        {"jack", "inertia_kgm2", &m.inertia_kgm2, 1, 1e-5, 10.0},
        {"jack", "torque_limit_nm", &m.torque_limit_nm, 1, 0.01, 1e4},
        {"jack", "vel_bandwidth_hz", &m.vel_bandwidth_hz, 1, 0.1, 200.0},
        {"jack", "vel_integral_time_s", &m.vel_integral_time_s, 1, 0.0, 10.0},
        {"jack", "coulomb_nm", &m.coulomb_nm, 1, 0.0, 1e3},
        {"jack", "viscous_nms", &m.viscous_nms, 1, 0.0, 10.0},
        {"jack", "load_friction", &m.load_friction, 1, 0.0, 5.0},
        {"jack", "backlash_m", &m.backlash_m, 1, 0.0, 1e-3},
        {"jack", "spindle_friction_n", &m.spindle_friction_n, 1, 0.0, 1e5},
        {"jack", "stiffness_npm", &m.stiffness_npm, 1, 1e5, 1e12},
        {"jack", "cyclic_error_m", &m.cyclic_error_m, 1, 0.0, 1e-4},
        {"jack", "cyclic_error2_m", &m.cyclic_error2_m, 1, 0.0, 1e-4},
        {"jack", "brake_nm", &m.brake_nm, 1, 0.0, 1e4},
        {"platform", "mass_kg", &p.mass.mass_kg, 1, 0.0, 1e5},
        {"platform", "com_m", com, 3, -10.0, 10.0},
        {"platform", "joint_mass_kg", &p.mass.joint_mass_kg, 1, 0.0, 1e4},
        {"platform", "gravity_mps2", &p.mass.gravity_mps2, 1, 9.7, 9.9},
        {"wind", "speed_mps", &p.wind.speed_mps, 1, 0.0, 100.0},
        {"wind", "from_deg", &p.wind.from_deg, 1, -360.0, 360.0},
        {"wind", "air_density_kgpm3", &p.wind.air_density_kgpm3, 1, 0.1, 2.0},
        {"wind", "drag_area_face_m2", &p.wind.drag_area_face_m2, 1, 0.0, 1e3},
        {"wind", "drag_area_edge_m2", &p.wind.drag_area_edge_m2, 1, 0.0, 1e3},
        {"wind", "pressure_centre_m", cp, 3, -10.0, 10.0},
        {"wind", "turbulence_intensity", &p.wind.turbulence_intensity, 1, 0.0, 1.0},
        {"wind", "length_scale_m", &p.wind.length_scale_m, 1, 1.0, 1e4},
        {"wind", "components", &components, 1, 0.0, WindField::kMaxComponents},
        {"wind", "f_min_hz", &p.wind.f_min_hz, 1, 1e-5, 10.0},
        {"wind", "f_max_hz", &p.wind.f_max_hz, 1, 1e-4, 100.0},
    };
    std::istringstream in(text);
    std::string line, section;
    int line_no = 0;
    std::vector<std::string> seen;
    auto fail = [&](const std::string& why) {
        error = name + ":" + std::to_string(line_no) + ": " + why;
        return false;
    };
    while (std::getline(in, line)) {
        ++line_no;
        const std::size_t hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        std::istringstream ls(line);
        std::string key;
        if (!(ls >> key)) continue;
        if (key.front() == '[') {
            std::string extra;
            if (key.back() != ']' || (ls >> extra)) return fail("bad section header '" + line + "'");
            section = key.substr(1, key.size() - 2);
            if (section != "jack" && section != "platform" && section != "wind" && section != "servo")
                return fail("unknown section [" + section + "] (jack, platform, wind, servo)");
            continue;
        }
        if (section == "servo") continue;  // fw::parseServoGains reads it below
        if (section.empty()) return fail("'" + key + "' before any section");
        const Key* k = nullptr;
        for (const Key& c : keys)
            if (section == c.section && key == c.name) k = &c;
        if (!k) return fail("unknown key '" + key + "' in [" + section + "]");
        for (const std::string& s : seen)
            if (s == section + "." + key) return fail("'" + key + "' given twice in [" + section + "]");
        seen.push_back(section + "." + key);
        double v[3];
        if (!parseNumbers(ls, v, k->count))
            return fail(std::string("'") + key + "' needs " + (k->count == 1 ? "one number" : "three numbers"));
        for (int i = 0; i < k->count; ++i) {
            if (!(v[i] >= k->lo && v[i] <= k->hi)) {
                char b[160];
                std::snprintf(b, sizeof b, "'%s' = %g outside %g..%g", key.c_str(), v[i], k->lo, k->hi);
                return fail(b);
            }
            k->dst[i] = v[i];
        }
    }
    if (!(p.wind.f_max_hz > p.wind.f_min_hz)) {
        line_no = 0;
        return fail("[wind] f_max_hz must exceed f_min_hz");
    }
    if (components != std::floor(components)) {
        line_no = 0;
        return fail("[wind] components must be a whole number");
    }
    fw::GainsError ge;
    fw::ServoGains g = p.gains;
    bool found = false;
    if (!fw::parseServoGains(text.data(), text.size(), g, ge, &found)) {
        line_no = ge.line;
        return fail(std::string("[servo] ") + ge.reason);
    }
    p.gains = g;
    p.has_servo = found;
    p.mass.com_m = kin::Vec3(com[0], com[1], com[2]);
    p.wind.pressure_centre_m = kin::Vec3(cp[0], cp[1], cp[2]);
    p.wind.components = static_cast<int>(components);
    p.mech.enabled = true;
    p.path = name;
    out = p;
    return true;
}

bool loadPlant(const std::string& path, PlantFile& out, std::string& error) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0) {
        error = "cannot read plant file '" + path + "'";
        return false;
    }
    if (!S_ISREG(st.st_mode)) {
        error = "plant file '" + path + "' is not a regular file";
        return false;
    }
    if (static_cast<std::size_t>(st.st_size) > kMaxPlantFileBytes) {
        error = "plant file '" + path + "' is larger than " + std::to_string(kMaxPlantFileBytes) + " bytes";
        return false;
    }
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        error = "cannot read plant file '" + path + "'";
        return false;
    }
    std::string text(kMaxPlantFileBytes + 1, '\0');
    const std::size_t n = std::fread(&text[0], 1, text.size(), f);
    std::fclose(f);
    if (n > kMaxPlantFileBytes) {
        error = "plant file '" + path + "' is larger than " + std::to_string(kMaxPlantFileBytes) + " bytes";
        return false;
    }
    text.resize(n);
    return parsePlant(text, path, out, error);
}

}  // namespace sim
