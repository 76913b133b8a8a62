#include "CppUTest/TestHarness.h"
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/pointing/pointing_fit.hpp"
#include "host-sim/pointing/pointing_sim.hpp"
#include "kinematics/fk.hpp"
#include "kinematics/mount.hpp"

#include <random>

using namespace sim;

// What the OT fit recovers (docs/pointing.md): the OT tilt plus the fixed axis tilt of the u-joint
// errors; and the pre-IT model of the hexpol-linear error for runs at several hexpols.
namespace {
constexpr double kD = 3.14159265358979323846 / 180.0, kAm = kD / 60.0, kAs = kD / 3600.0;

std::vector<kin::MountAngles> hexpolZeroStars(int n) {
    std::vector<kin::MountAngles> out;
    for (const auto& s : spiralStars(n)) {
        kin::MountAngles m;
        m.az = s.first;
        m.el = s.second;
        out.push_back(m);
    }
    return out;
}

// Only the OT tilt among the optical errors (everything else zero), for an independent chain.
PointingErrors otOnly(const PointingErrors& e) {
    PointingErrors o;
    o.ot_tilt_arcmin = e.ot_tilt_arcmin;
    o.ot_tilt_dir_deg = e.ot_tilt_dir_deg;
    o.ujoint_sigma_mm = e.ujoint_sigma_mm;
    o.cone_tilt_arcmin = o.north_arcmin = o.cone_gravity_arcmin = o.saddle_arcmin = 0;
    o.hexpol_el_arcmin_per_deg = o.noise_arcsec = 0;
    o.gamma_deg = e.gamma_deg;
    return o;
}

// A noise-free pointing run without the servo: the ACU's lengths (nominal IK at the commanded pose)
// through the true geometry's FK, the OT line of sight against the star at the commanded direction,
// projected on the CCD as the simulated run does, then eq. (1) and the eq. (2) fit.
OtFit fitTrueAxis(const PointingErrors& e, const kin::GeometryParams& true_params, int n) {
    kin::Geometry nom, tru;
    kin::buildGeometry(kin::kDefaultGeometry, nom);
    kin::buildGeometry(true_params, tru);
    const kin::ForwardKinematics fk(tru);
    PointingRun run;
    run.gamma_deg = e.gamma_deg;
    for (const kin::MountAngles& m : hexpolZeroStars(n)) {
        kin::LegSet legs;
        kin::inverseKinematics(nom, kin::poseFromMount(nom, m), legs);
        kin::Pose p;
        CHECK(fk.solve(legs.length, kin::poseFromMount(tru, m), p).status == kin::FkStatus::Ok);
        kin::Vec3 los, cx, cy;
        otLineOfSight(e, tru, p, m.az, m.el, m.hexpol, los, cx, cy);
        const kin::Vec3 star = kin::directionFromAzEl(m.az, m.el);
        const kin::Vec3 g = star / star.dot(los) - los;
        PointingRow r;
        r.utc = "t";
        r.star = "s";
        r.az_deg = m.az / kD;
        r.el_deg = m.el / kD;
        r.dx_arcsec = g.dot(cx) / kAs;
        r.dy_arcsec = g.dot(cy) / kAs;
        run.rows.push_back(r);
    }
    OtFit f;
    std::string err;
    CHECK_TEXT(fitOtSignature(rawErrors(run), false, f, err), err.c_str());
    return f;
}

double wrapDeg(double d) { return std::remainder(d, 360.0); }
}  // namespace

TEST_GROUP(PointingCollimation) {
    std::string err;
};

TEST(PointingCollimation, WithoutUjointErrorsOnlyTheOtTilt) {
    PointingErrors e;
    e.ujoint_sigma_mm = 0;
    e.ot_tilt_dir_deg = 100;
    const PlantErrors plant = makePlantErrors(e, 1);
    EffectiveCollimation c;
    CHECK_TEXT(effectiveCollimation(e, plant.true_geometry, hexpolZeroStars(100), c, err), err.c_str());
    CHECK_EQUAL(100, c.poses);
    CHECK(c.axisAmplitude() < 1e-6 * kAm);
    CHECK(c.axis_spread < 1e-6 * kAm);
    DOUBLES_EQUAL(9.0, c.amplitude() / kAm, 1e-9);
    DOUBLES_EQUAL(-80.0, c.phase() / kD, 1e-9);  // eq. (2) phase: the direction + 180 deg
    // The independent chain (sky projection and the eq. (2) fit) agrees on the phase convention.
    const OtFit f = fitTrueAxis(otOnly(e), plant.true_geometry, 100);
    DOUBLES_EQUAL(9.0, f.a / kAm, 1e-3);
    DOUBLES_EQUAL(-80.0, f.phi / kD, 0.01);
}

TEST(PointingCollimation, RigidRotationOfTheUpperJointsIsInvisible) {
    // The pointing axis is defined by the upper joints: rotating all six rigidly about C moves the
    // axis with them, and the same lengths put them back where they were: no collimation.
    PointingErrors e;
    kin::GeometryParams p = kin::kDefaultGeometry;
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(3.0 * kAm, Eigen::Vector3d(0.6, 0.8, 0).normalized()).toRotationMatrix();
    const kin::Vec3 C(p.rotation_point[0], p.rotation_point[1], p.rotation_point[2]);
    for (int j = 0; j < 6; ++j) {
        const kin::Vec3 q = C + Q * (kin::Vec3(p.platform[j][0], p.platform[j][1], p.platform[j][2]) - C);
        for (int a = 0; a < 3; ++a) p.platform[j][a] = q[a];
    }
    EffectiveCollimation c;
    CHECK_TEXT(effectiveCollimation(e, p, hexpolZeroStars(50), c, err), err.c_str());
    CHECK_TEXT(c.axisAmplitude() < 1e-4 * kAm, std::to_string(c.axisAmplitude() / kAm).c_str());
    // A non-rigid change (one upper joint 1 mm up) does tilt the axis against the nominal one.
    p = kin::kDefaultGeometry;
    p.platform[2][2] += 1e-3;
    CHECK(effectiveCollimation(e, p, hexpolZeroStars(50), c, err));
    CHECK_TEXT(c.axisAmplitude() > 0.1 * kAm, std::to_string(c.axisAmplitude() / kAm).c_str());
}

TEST(PointingCollimation, EffectiveCollimationIsWhatTheFitRecovers) {
    // Default u-joint errors (0.3 mm, plant seed 1): the eq. (2) fit of the true line of sight
    // recovers the OT tilt combined with the fixed axis tilt, not the 9' OT tilt alone.
    PointingErrors e;
    const PlantErrors plant = makePlantErrors(e, 1);
    EffectiveCollimation c;
    CHECK(effectiveCollimation(e, plant.true_geometry, hexpolZeroStars(100), c, err));
    CHECK_TEXT(c.axisAmplitude() > 0.1 * kAm, std::to_string(c.axisAmplitude() / kAm).c_str());
    CHECK(std::fabs(c.amplitude() / kAm - 9.0) > 0.1);
    const OtFit f = fitTrueAxis(otOnly(e), plant.true_geometry, 100);
    DOUBLES_EQUAL(c.amplitude() / kAm, f.a / kAm, 0.03);
    DOUBLES_EQUAL(0.0, wrapDeg((f.phi - c.phase()) / kD), 0.3);
    // ... and the collimation vector itself within 0.05' (amplitude and phase together).
    const double dx = f.a * std::cos(f.phi) - c.amplitude() * std::cos(c.phase());
    const double dy = f.a * std::sin(f.phi) - c.amplitude() * std::sin(c.phase());
    CHECK_TEXT(std::hypot(dx, dy) < 0.05 * kAm, std::to_string(std::hypot(dx, dy) / kAm).c_str());
}

TEST(PointingCollimation, EffectiveCollimationRejectsBadInput) {
    PointingErrors e;
    EffectiveCollimation c;
    c.poses = 7;
    CHECK_FALSE(effectiveCollimation(e, kin::kDefaultGeometry, {}, c, err));
    CHECK_EQUAL(7, c.poses);  // untouched
    kin::GeometryParams p = kin::kDefaultGeometry;
    for (int j = 0; j < 6; ++j) p.platform[j][0] = p.platform[j][1] = 0;  // all on the axis
    CHECK_FALSE(effectiveCollimation(e, p, hexpolZeroStars(10), c, err));
    CHECK_TEXT(err.find("true geometry") != std::string::npos, err.c_str());
}

namespace {
// Synthetic run at several hexpols: a smooth mount error, Fig. 11's hexpol-linear El error (constant
// per slice, 0.1'/deg) and noise; the OT signature is left out (it is tested in PointingFit).
std::vector<PointingSample> hexpolRun(double k_el, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0 * kAs);
    std::vector<PointingSample> out;
    for (double hp : {-20.0, -10.0, 0.0, 10.0, 20.0})
        for (const auto& s : spiralStars(100)) {
            PointingSample p;
            p.az = s.first;
            p.el = s.second;
            p.hexpol = hp * kD;
            p.xi = 0.3 * kAm * std::sin(p.el) * std::cos(p.az) + 0.1 * kAm * std::sin(2 * p.el) + n(rng);
            p.eta = -0.3 * kAm * std::sin(p.az) + 0.4 * kAm * std::cos(p.el) - k_el * p.hexpol + n(rng);
            p.row = static_cast<int>(out.size());
            out.push_back(p);
        }
    return out;
}
}  // namespace

TEST(PointingCollimation, PreItModelTakesTheHexpolLinearTermOffTheIt) {
    const double k = 0.1 * kAm / kD;  // 0.1'/deg = 6"/deg
    const auto s = hexpolRun(k, 4);
    ModelFit pre;
    std::vector<PointingSample> adj;
    ModelFitOptions opt;
    opt.terms = defaultPreItTerms();
    CHECK_TEXT(fitPreItModel(s, opt, pre, adj, err), err.c_str());
    CHECK_EQUAL(2u, pre.terms.size());
    // The model cancels the residual ("true minus mount"): hp_eta = +k for a residual of -k hexpol.
    DOUBLES_EQUAL(6.0, pre.coef.hp_eta / (kAs / kD), 0.1);
    DOUBLES_EQUAL(0.0, pre.coef.hp_xi / (kAs / kD), 0.1);
    CHECK(skyRms(adj) < 0.6 * kAm);
    CHECK(skyRms(s) > 1.0 * kAm);
    // Cross-validated: without the pre-IT model the zenith-singular constant dEl per slice defeats the
    // sky Shepard near the zenith; with it the IT is as good as at one hexpol.
    CvResult with, without;
    CHECK_TEXT(crossValidateIt(s, false, ItGridSpec(), ShepardOptions(), 10, 1, without, err), err.c_str());
    CHECK_TEXT(crossValidateIt(s, false, ItGridSpec(), ShepardOptions(), 10, 1, with, err, defaultPreItTerms()),
               err.c_str());
    CHECK_TEXT(without.rms > 0.1 * kAm, std::to_string(without.rms / kAm).c_str());
    CHECK_TEXT(with.rms < 0.05 * kAm, std::to_string(with.rms / kAm).c_str());
    // The set carries the pre-IT model, enabled beside the IT.
    OtFit ot;
    auto it = std::make_unique<corr::InterpolationTable>();
    CHECK(buildIt(adj, ItGridSpec(), hexpolSlices(s), ShepardOptions(), *it, err));
    const auto set = makeCorrectionSet(ot, *it, &pre, "t");
    CHECK(set->defaults.on(corr::kModel));
    CHECK(set->defaults.on(corr::kIt));
    DOUBLES_EQUAL(pre.coef.hp_eta, set->telescope.model.hp_eta, 0);
}

TEST(PointingCollimation, PreItModelAtOneHexpolIsZero) {
    // At hexpol 0 only the hexpol terms are not determined: the IT input is the residual unchanged.
    auto s = hexpolRun(0.0, 2);
    s.resize(100);  // one slice (k = 0: no hexpol term), moved to hexpol 0
    for (auto& x : s) x.hexpol = 0;
    ModelFit pre;
    std::vector<PointingSample> adj;
    ModelFitOptions opt;
    opt.terms = defaultPreItTerms();
    CHECK_TEXT(fitPreItModel(s, opt, pre, adj, err), err.c_str());
    CHECK_FALSE(pre.terms[0].determined);
    CHECK_FALSE(pre.terms[1].determined);
    DOUBLES_EQUAL(0.0, pre.coef.hp_eta, 0);
    CHECK_EQUAL(s.size(), adj.size());
    DOUBLES_EQUAL(s[17].eta, adj[17].eta, 0);
    opt.terms = {"bogus"};
    CHECK_FALSE(fitPreItModel(s, opt, pre, adj, err));
    CHECK_TEXT(err.find("pre-IT model: unknown") != std::string::npos, err.c_str());
}
