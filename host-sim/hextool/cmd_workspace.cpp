// hextool workspace [--geometry FILE] [--step DEG]: leg-length and u-joint ranges over the sky.
// One line `AZ EL LMIN LMAX UJMAX` (deg, m, m, deg) per (Az, El), the extremes taken over hexpol
// -30..30 deg, then `summary LMIN LMAX UJMAX` over the whole scan.
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/text_file.hpp"
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "kinematics/ik.hpp"
#include "kinematics/mount.hpp"

namespace sim::hextool {

int cmdWorkspace(int argc, char** argv);

namespace {

constexpr double kElMinDeg = 30.0;
constexpr double kHexpolMaxDeg = 30.0;

int wsFail(const char* what, const char* arg = "") {
    std::fprintf(stderr, "hextool workspace: %s%s%s%s\n", what, *arg ? " '" : "", arg, *arg ? "'" : "");
    return 2;
}

bool wsNumber(const char* s, double& v) { return sim::parseNumber(s, v); }

// Number of grid points from lo to hi inclusive for `step` (hi included when it is within 1e-9 of a step).
int gridCount(double lo, double hi, double step) {
    return static_cast<int>(std::floor((hi - lo) / step + 1e-9)) + 1;
}

}  // namespace

int cmdWorkspace(int argc, char** argv) {
    kin::GeometryParams params = kin::kDefaultGeometry;
    const char* file = nullptr;
    double step_deg = 5.0;
    for (int i = 0; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--geometry") || !std::strcmp(argv[i], "--file")) {
            if (i + 1 >= argc) return wsFail("--geometry needs a FILE");
            file = argv[++i];
        } else if (!std::strcmp(argv[i], "--step")) {
            if (i + 1 >= argc) return wsFail("--step needs DEG");
            if (!wsNumber(argv[++i], step_deg)) return wsFail("--step is not a finite number:", argv[i]);
            if (!(step_deg >= 0.1 && step_deg <= 30.0)) return wsFail("--step must be within 0.1..30 deg:", argv[i]);
        } else {
            return wsFail("unknown argument (usage: workspace [--geometry FILE] [--step DEG]):", argv[i]);
        }
    }
    if (file) {
        std::string text, rerr;
        if (!sim::readTextFile(file, sim::kGeometryFileLimits, text, rerr)) return wsFail("geometry file", rerr.c_str());
        kin::ParseError err;
        if (!kin::parseGeometry(text.data(), text.size(), params, err)) {
            std::fprintf(stderr, "hextool workspace: %s:%d: %s\n", file, err.line, err.reason);
            return 2;
        }
    }
    kin::Geometry g;
    const kin::GeometryError ge = kin::buildGeometry(params, g);
    if (ge != kin::GeometryError::Ok) return wsFail("bad geometry:", kin::geometryErrorText(ge));

    const int n_az = gridCount(0.0, 360.0, step_deg);
    const int n_el = gridCount(kElMinDeg, 90.0, step_deg);
    const int n_hp = gridCount(-kHexpolMaxDeg, kHexpolMaxDeg, step_deg);
    double all_min = 1e300, all_max = -1e300, all_uj = 0.0;
    kin::LegSet legs;
    kin::UJointSet uj;
    for (int ia = 0; ia < n_az; ++ia) {
        const double az_deg = ia * step_deg;
        for (int ie = 0; ie < n_el; ++ie) {
            const double el_deg = kElMinDeg + ie * step_deg;
            double lmin = 1e300, lmax = -1e300, ujmax = 0.0;
            for (int ih = 0; ih < n_hp; ++ih) {
                const double hp_deg = -kHexpolMaxDeg + ih * step_deg;
                const kin::MountAngles m{az_deg * kin::kDeg, el_deg * kin::kDeg, hp_deg * kin::kDeg};
                const kin::Pose pose = kin::poseFromMount(g, m);
                kin::inverseKinematics(g, pose, legs);
                kin::ujointAngles(g, pose, legs, uj);
                for (double L : legs.length) {
                    lmin = std::fmin(lmin, L);
                    lmax = std::fmax(lmax, L);
                }
                ujmax = std::fmax(ujmax, uj.max_abs);
            }
            std::printf("%.3f %.3f %.6f %.6f %.4f\n", az_deg, el_deg, lmin, lmax, ujmax / kin::kDeg);
            all_min = std::fmin(all_min, lmin);
            all_max = std::fmax(all_max, lmax);
            all_uj = std::fmax(all_uj, ujmax);
        }
    }
    std::printf("summary %.6f %.6f %.4f\n", all_min, all_max, all_uj / kin::kDeg);
    return 0;
}

}  // namespace sim::hextool

namespace {
const sim::CliRegistrar kRegWorkspace(sim::hextoolCommands(), {"workspace", sim::hextool::cmdWorkspace, "workspace [--geometry FILE] [--step DEG]: leg and u-joint ranges over the sky"});
}  // namespace
