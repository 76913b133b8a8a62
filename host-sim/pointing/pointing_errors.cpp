// Injected pointing errors: file format, plant setup, OT line of sight (docs/pointing.md).
#include "host-sim/pointing/pointing_errors.hpp"

#include "textio/text_check.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>

#include "kinematics/fk.hpp"
#include "kinematics/ik.hpp"
#include "kinematics/mount.hpp"

namespace sim {
namespace {
using kin::kDeg;
constexpr double kArcmin = kDeg / 60.0;

struct Key {
    const char* name;
    double PointingErrors::*m;
    double lo, hi;
};
constexpr Key kKeys[] = {
    {"ot_tilt_arcmin", &PointingErrors::ot_tilt_arcmin, 0, 60},
    {"ot_tilt_dir_deg", &PointingErrors::ot_tilt_dir_deg, -360, 360},
    {"cone_tilt_arcmin", &PointingErrors::cone_tilt_arcmin, 0, 30},
    {"cone_tilt_az_deg", &PointingErrors::cone_tilt_az_deg, -360, 360},
    {"north_arcmin", &PointingErrors::north_arcmin, -60, 60},
    {"cone_gravity_arcmin", &PointingErrors::cone_gravity_arcmin, -30, 30},
    {"ujoint_sigma_mm", &PointingErrors::ujoint_sigma_mm, 0, 5},
    {"pitch_um", &PointingErrors::pitch_um, 0, 1000},
    {"plant_temp_c", &PointingErrors::plant_temp_c, -30, 50},
    {"alpha_error_pct", &PointingErrors::alpha_error_pct, -50, 50},
    {"saddle_arcmin", &PointingErrors::saddle_arcmin, 0, 10},
    {"saddle_phase_deg", &PointingErrors::saddle_phase_deg, -360, 360},
    {"hexpol_el_arcmin_per_deg", &PointingErrors::hexpol_el_arcmin_per_deg, -1, 1},
    {"ca_arcmin", &PointingErrors::ca_arcmin, -30, 30},
    {"ie_arcmin", &PointingErrors::ie_arcmin, -30, 30},
    {"noise_arcsec", &PointingErrors::noise_arcsec, 0, 60},
    {"gamma_deg", &PointingErrors::gamma_deg, -180, 180},
};

kin::Vec3 rotate(const kin::Vec3& v, const kin::Vec3& axis, double angle) {
    return Eigen::AngleAxisd(angle, axis.normalized()) * v;
}
kin::Vec3 eAz(double az) { return kin::Vec3(std::cos(az), -std::sin(az), 0.0); }
kin::Vec3 eEl(double az, double el) {
    return kin::Vec3(-std::sin(el) * std::sin(az), -std::sin(el) * std::cos(az), std::cos(el));
}
}  // namespace

bool parsePointingErrors(const std::string& text, const std::string& name, PointingErrors& out, std::string& err) {
    PointingErrors e;
    std::set<std::string> seen;
    {
        textio::TextError te;
        if (!textio::checkText(text.data(), text.size(), 1000000, 4096, te)) {
            err = name + ":" + std::to_string(te.line) + ": " + te.reason;
            return false;
        }
    }
    std::istringstream in(text);
    std::string line;
    int ln = 0;
    while (std::getline(in, line)) {
        ++ln;
        const size_t hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        std::istringstream ls(line);
        std::string key, val, extra;
        if (!(ls >> key)) continue;
        auto fail = [&](const std::string& why) {
            err = name + ":" + std::to_string(ln) + ": " + why;
            return false;
        };
        const Key* k = nullptr;
        for (const Key& c : kKeys)
            if (key == c.name) k = &c;
        if (!k) return fail("unknown key '" + key + "'");
        if (!(ls >> val)) return fail(key + " needs a value");
        if (ls >> extra) return fail(key + " takes one value");
        if (!seen.insert(key).second) return fail(key + " given twice");
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(val.c_str(), &end);
        if (*end || errno || !std::isfinite(v)) return fail(key + " is not a finite number: '" + val + "'");
        if (v < k->lo || v > k->hi) {
            char buf[128];
            std::snprintf(buf, sizeof buf, "%s %g outside %g..%g", key.c_str(), v, k->lo, k->hi);
            return fail(buf);
        }
        e.*(k->m) = v;
    }
    out = e;
    return true;
}

std::string formatPointingErrors(const PointingErrors& e) {
    std::string s;
    char buf[128];
    for (const Key& k : kKeys) {
        std::snprintf(buf, sizeof buf, "%s %.10g\n", k.name, e.*(k.m));
        s += buf;
    }
    return s;
}

PlantErrors makePlantErrors(const PointingErrors& e, unsigned seed) {
    PlantErrors p;
    std::mt19937 rng(seed * 7919u + 17u);
    std::normal_distribution<double> n01(0.0, 1.0);
    p.true_geometry = kin::kDefaultGeometry;
    for (int j = 0; j < 6; ++j)
        for (int a = 0; a < 3; ++a) {
            p.true_geometry.base[j][a] += e.ujoint_sigma_mm * 1e-3 * n01(rng);
            p.true_geometry.platform[j][a] += e.ujoint_sigma_mm * 1e-3 * n01(rng);
        }
    const std::unique_ptr<corr::CorrectionSet> base = pointingBaseSet();
    p.jack = base->jack;
    for (int j = 0; j < 6; ++j)
        for (int k = 0; k < 3; ++k) p.jack.pitch[j].a[k] = e.pitch_um * 1e-6 * n01(rng) / (k + 1);
    p.jack.alpha_per_k = corr::kSteelAlpha * (1.0 + e.alpha_error_pct / 100.0);
    p.temperature_k = e.plant_temp_c + 273.15;
    return p;
}

std::unique_ptr<corr::CorrectionSet> pointingBaseSet() {
    auto s = std::make_unique<corr::CorrectionSet>();
    std::snprintf(s->label, sizeof s->label, "pointing run base: known jack corrections");
    s->defaults.mode = corr::Mode::Radio;
    s->defaults.enabled = corr::kPitch | corr::kThermal | corr::kRotation;
    kin::Geometry g;
    kin::buildGeometry(kin::kDefaultGeometry, g);
    const kin::Pose p0 = kin::poseFromMount(g, kin::MountAngles());
    kin::LegSet l0;
    kin::inverseKinematics(g, p0, l0);
    kin::Lengths b0;
    kin::legTwist(g, p0, l0, b0);
    for (int i = 0; i < 6; ++i) s->jack.beta_ref[i] = b0[i];
    return s;
}

namespace {
double phaseOf(double x, double y) { return std::atan2(-y, -x); }  // phi = direction + pi
}  // namespace
double EffectiveCollimation::otAmplitude() const { return std::hypot(ot_x, ot_y); }
double EffectiveCollimation::otPhase() const { return phaseOf(ot_x, ot_y); }
double EffectiveCollimation::axisAmplitude() const { return std::hypot(axis_x, axis_y); }
double EffectiveCollimation::amplitude() const { return std::hypot(ot_x + axis_x, ot_y + axis_y); }
double EffectiveCollimation::phase() const { return phaseOf(ot_x + axis_x, ot_y + axis_y); }
double EffectiveCollimation::cAz(const PointingErrors& e) const { return -e.ca_arcmin * kArcmin; }
double EffectiveCollimation::cEl(const PointingErrors& e) const { return -e.ie_arcmin * kArcmin; }

bool effectiveCollimation(const PointingErrors& e, const kin::GeometryParams& true_geometry,
                          const std::vector<kin::MountAngles>& poses, EffectiveCollimation& out, std::string& err) {
    if (poses.empty()) { err = "no poses"; return false; }
    kin::Geometry nom, tru;
    if (kin::buildGeometry(kin::kDefaultGeometry, nom) != kin::GeometryError::Ok ||
        kin::buildGeometry(true_geometry, tru) != kin::GeometryError::Ok) {
        err = "the true geometry is unusable";
        return false;
    }
    const kin::ForwardKinematics fk(tru);
    std::vector<kin::Vec3> v;
    std::vector<kin::Mat3> frames;
    for (const kin::MountAngles& m : poses) {
        kin::LegSet legs;
        kin::inverseKinematics(nom, kin::poseFromMount(nom, m), legs);
        kin::Pose p;
        if (fk.solve(legs.length, kin::poseFromMount(tru, m), p).status != kin::FkStatus::Ok) {
            err = "the true geometry's FK failed at a commanded pose";
            return false;
        }
        const kin::Mat3 R = p.R * tru.align;  // true platform frame, as otLineOfSight uses it
        v.push_back(R.transpose() * (kin::pointingVector(tru, p) - kin::directionFromAzEl(m.az, m.el)));
        frames.push_back(R);
    }
    kin::Vec3 mean = kin::Vec3::Zero();
    for (const auto& x : v) mean += x;
    mean /= static_cast<double>(v.size());
    double s2 = 0;
    for (const auto& x : v) s2 += (x - mean).head<2>().squaredNorm();
    EffectiveCollimation c;
    for (size_t i = 0; i < v.size(); ++i) {
        const kin::Vec3 rest = frames[i] * (v[i] - mean);
        c.sky_xi += rest.dot(eAz(poses[i].az)) / v.size();
        c.sky_eta += rest.dot(eEl(poses[i].az, poses[i].el)) / v.size();
    }
    const double t = e.ot_tilt_arcmin * kArcmin, td = e.ot_tilt_dir_deg * kDeg;
    c.ot_x = t * std::cos(td);
    c.ot_y = t * std::sin(td);
    c.axis_x = mean.x();
    c.axis_y = mean.y();
    c.axis_spread = std::sqrt(s2 / v.size());
    c.poses = static_cast<int>(v.size());
    out = c;
    return true;
}

void otLineOfSight(const PointingErrors& e, const kin::Geometry& g, const kin::Pose& pose, double az, double el,
                   double hexpol, kin::Vec3& los, kin::Vec3& ccd_x, kin::Vec3& ccd_y) {
    const kin::Vec3 axis = kin::pointingVector(g, pose);
    // Platform frame: the pose's rotation about the true neutral normal.
    const kin::Mat3 R = pose.R * g.align;
    // OT tilt and the saddle wiggle, both small tilts in the platform (x, y) plane.
    const double t = e.ot_tilt_arcmin * kArcmin, td = e.ot_tilt_dir_deg * kDeg;
    const double sad = e.saddle_arcmin * kArcmin * std::cos(el) / std::cos(60 * kDeg);
    const double sd = 2.0 * (az + hexpol) + e.saddle_phase_deg * kDeg;  // cos 2Az pattern on the platform
    const kin::Vec3 tilt_p(t * std::cos(td) + sad * std::cos(sd), t * std::sin(td) + sad * std::sin(sd), 0.0);
    kin::Vec3 d = (axis + R * tilt_p).normalized();
    // CCD axes: platform +x and -y (at Az 0, hexpol 0: the Az and El directions), rotated by gamma.
    const kin::Vec3 px = R.col(0), py = -R.col(1);
    const double cg = std::cos(e.gamma_deg * kDeg), sg = std::sin(e.gamma_deg * kDeg);
    kin::Vec3 cx = cg * px - sg * py, cy = sg * px + cg * py;
    // Structural errors rotate everything together (line of sight and CCD).
    auto all = [&](const kin::Vec3& ax, double ang) {
        d = rotate(d, ax, ang);
        cx = rotate(cx, ax, ang);
        cy = rotate(cy, ax, ang);
    };
    all(eAz(az), e.hexpol_el_arcmin_per_deg * kArcmin * hexpol / kDeg);           // Fig. 11: El up by k hexpol
    all(eAz(az), -e.cone_gravity_arcmin * kArcmin * std::cos(el));                 // tips toward Az: El down
    all(eAz(e.cone_tilt_az_deg * kDeg), -e.cone_tilt_arcmin * kArcmin);            // top toward cone_tilt_az
    all(kin::Vec3::UnitZ(), -e.north_arcmin * kArcmin);                            // Az true = Az + north
    all(eEl(az, el), -e.ca_arcmin * kArcmin);                                      // CA: toward larger Az
    all(eAz(az), e.ie_arcmin * kArcmin);                                           // IE: El up
    los = d;
    ccd_x = cx;
    ccd_y = cy;
}

}  // namespace sim
