// hextool geometry / ik / fk.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/text_file.hpp"
#include "kinematics/fk.hpp"
#include "kinematics/mount.hpp"

namespace sim::hextool {
namespace {

int fail(const char* fmt, const char* a = "", const char* b = "") {
    std::fprintf(stderr, "hextool: ");
    std::fprintf(stderr, fmt, a, b);
    std::fprintf(stderr, "\n");
    return 2;
}

bool number(const char* s, double& v) { return sim::parseNumber(s, v); }

// Loads --geometry FILE if it leads the arguments; otherwise the default. Returns 0 or the exit code.
int loadGeometry(int& argc, char**& argv, kin::GeometryParams& params, kin::Geometry& g) {
    params = kin::kDefaultGeometry;
    if (argc >= 2 && (!std::strcmp(argv[0], "--geometry") || !std::strcmp(argv[0], "--file"))) {
        std::string text, rerr;
        if (!sim::readTextFile(argv[1], sim::kGeometryFileLimits, text, rerr)) return fail("geometry file %s", rerr.c_str());
        kin::ParseError err;
        if (!kin::parseGeometry(text.data(), text.size(), params, err)) {
            std::fprintf(stderr, "hextool: %s:%d: %s\n", argv[1], err.line, err.reason);
            return 2;
        }
        argc -= 2;
        argv += 2;
    }
    kin::GeometryError ge = kin::buildGeometry(params, g);
    if (ge != kin::GeometryError::Ok) return fail("bad geometry: %s", kin::geometryErrorText(ge));
    return 0;
}

}  // namespace

int cmdGeometry(int argc, char** argv) {
    kin::GeometryParams params;
    kin::Geometry g;
    if (int rc = loadGeometry(argc, argv, params, g)) return rc;
    if (argc != 0) return fail("geometry takes no arguments besides --file FILE (got '%s')", argv[0]);
    char buf[4096];
    if (!kin::formatGeometry(params, g, buf, sizeof buf)) return fail("geometry text too long");
    std::fputs(buf, stdout);
    return 0;
}

int cmdIk(int argc, char** argv) {
    kin::GeometryParams params;
    kin::Geometry g;
    if (int rc = loadGeometry(argc, argv, params, g)) return rc;
    if (argc != 3) return fail("ik needs AZ EL HEXPOL in degrees (got %s numbers)", std::to_string(argc).c_str());
    double v[3];
    const char* names[3] = {"AZ", "EL", "HEXPOL"};
    for (int i = 0; i < 3; ++i)
        if (!number(argv[i], v[i])) return fail("%s is not a finite number: '%s'", names[i], argv[i]);
    if (v[1] < 30 || v[1] > 90) return fail("unreachable pose: EL '%s' deg is outside the 30..90 deg workspace", argv[1]);
    if (std::fabs(v[2]) > 30) return fail("unreachable pose: HEXPOL '%s' deg is outside +-30 deg", argv[2]);
    kin::MountAngles m{v[0] * kin::kDeg, v[1] * kin::kDeg, v[2] * kin::kDeg};
    kin::Pose pose = kin::poseFromMount(g, m);
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::UJointSet uj;
    kin::ujointAngles(g, pose, legs, uj);
    for (int i = 0; i < 6; ++i)
        if (legs.length[i] < g.leg_min || legs.length[i] > g.leg_max) {
            char msg[160];
            std::snprintf(msg, sizeof msg, "unreachable pose: leg %d would be %.4f m, outside %.2f..%.2f m", i + 1,
                          legs.length[i], g.leg_min, g.leg_max);
            return fail("%s", msg);
        }
    if (uj.max_abs > g.ujoint_max) {
        char msg[160];
        std::snprintf(msg, sizeof msg, "unreachable pose: a u-joint would be at %.2f deg, beyond %.1f deg",
                      uj.max_abs / kin::kDeg, g.ujoint_max / kin::kDeg);
        return fail("%s", msg);
    }
    for (int i = 0; i < 6; ++i) std::printf("%s%.9f", i ? " " : "", legs.length[i]);
    std::printf("\nujoint_lower");
    for (const auto& a : uj.lower) std::printf(" %.6f %.6f", a.a1 / kin::kDeg, a.a2 / kin::kDeg);
    std::printf("\nujoint_upper");
    for (const auto& a : uj.upper) std::printf(" %.6f %.6f", a.a1 / kin::kDeg, a.a2 / kin::kDeg);
    std::printf("\n");
    return 0;
}

int cmdFk(int argc, char** argv) {
    kin::GeometryParams params;
    kin::Geometry g;
    if (int rc = loadGeometry(argc, argv, params, g)) return rc;
    if (argc != 6) return fail("fk needs six lengths L1..L6 in metres (got %s)", std::to_string(argc).c_str());
    kin::Lengths L;
    for (int i = 0; i < 6; ++i) {
        if (!number(argv[i], L[i])) return fail("length %s is not a finite number: '%s'", std::to_string(i + 1).c_str(), argv[i]);
        if (L[i] < g.leg_min || L[i] > g.leg_max) {
            char msg[128];
            std::snprintf(msg, sizeof msg, "length %d = %s m is outside the physical range %.2f..%.2f m", i + 1, argv[i],
                          g.leg_min, g.leg_max);
            return fail("%s", msg);
        }
    }
    kin::ForwardKinematics fk(g);
    kin::Pose pose;
    kin::FkResult r = fk.solveCold(L, pose);
    if (r.status != kin::FkStatus::Ok) return fail("no pose for these lengths: %s", kin::fkStatusText(r.status));
    kin::MountAngles m;
    kin::AzimuthStatus az = kin::mountFromPose(g, pose, 0.0, m);
    std::printf("%.9f %.9f %.9f\n", m.az / kin::kDeg, m.el / kin::kDeg, m.hexpol / kin::kDeg);
    std::printf("iterations %d\n", r.iterations);
    if ((pose.t).norm() > 1e-6) std::printf("translation %.9f %.9f %.9f\n", pose.t.x(), pose.t.y(), pose.t.z());
    if (az == kin::AzimuthStatus::Zenith) std::printf("azimuth_undefined 1\n");
    return 0;
}

}  // namespace sim::hextool

namespace {
const sim::CliRegistrar kRegGeometry(sim::hextoolCommands(), {"geometry", sim::hextool::cmdGeometry, "geometry [--file FILE]: the mount geometry"});
const sim::CliRegistrar kRegIk(sim::hextoolCommands(), {"ik", sim::hextool::cmdIk, "ik [--geometry FILE] AZ EL HEXPOL: six jack lengths (m) and u-joint angles (deg)"});
const sim::CliRegistrar kRegFk(sim::hextoolCommands(), {"fk", sim::hextool::cmdFk, "fk [--geometry FILE] L1 .. L6: AZ EL HEXPOL (deg) and iterations"});
}  // namespace
