// Model first, IT on what is left (host-sim/pointing/pointing_model.hpp): term selection, the joint OT and
// constants, the combined fit on data with only model errors and with only local errors, the noise estimate.
#include <cmath>
#include <random>
#include "CppUTest/TestHarness.h"
#include "corrections/model.hpp"
#include "host-sim/pointing/pointing_model.hpp"
#include "host-sim/pointing/pointing_sim.hpp"

using namespace sim;

namespace {
constexpr double kD = 3.14159265358979323846 / 180.0, kAm = kD / 60.0, kAs = kD / 3600.0;

// The model errors of the synthetic runs (true minus mount): an 8' OT, constants, cone tilt, north,
// gravity and an encoder-alignment term; npae, gs, tc, ts, ee absent.
corr::ModelCoefficients trueModel() {
    corr::ModelCoefficients m;
    m.ca_x = 300 * kAs;
    m.ca_y = -380 * kAs;
    m.ca = 25 * kAs;
    m.ie = -18 * kAs;
    m.ia = 60 * kAs;
    m.an = 9 * kAs;
    m.aw = -12 * kAs;
    m.gc = 30 * kAs;
    m.ea = 20 * kAs;
    return m;
}

// Local structure: two Gaussian bumps on the sky (radius 12 deg), 0.5' and 0.4', as 3-D vectors.
Eigen::Vector3d bumps(double az, double el) {
    auto dir = [](double a, double e) { return Eigen::Vector3d(std::cos(e) * std::sin(a), std::cos(e) * std::cos(a), std::sin(e)); };
    const Eigen::Vector3d p = dir(az, el);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    const Eigen::Vector3d c1 = dir(40 * kD, 50 * kD), c2 = dir(220 * kD, 65 * kD);
    const double r = 12 * kD;
    v += 0.5 * kAm * std::exp(-(p - c1).squaredNorm() / (r * r)) * Eigen::Vector3d(1, 0, 0).cross(p).normalized();
    v += 0.4 * kAm * std::exp(-(p - c2).squaredNorm() / (r * r)) * Eigen::Vector3d(0, 1, 0).cross(p).normalized();
    return v;
}

// Raw errors (star minus boresight = -(true minus mount)) of `model`, `local` structure and noise per axis.
std::vector<PointingSample> synth(const corr::ModelCoefficients& model, bool local, double noise, unsigned seed, int stars = 100) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, noise);
    std::vector<PointingSample> out;
    for (const auto& s : spiralStars(stars)) {
        PointingSample p;
        p.az = s.first;
        p.el = s.second;
        const corr::Angles a = corr::makeAngles(p.az, p.el, 0, 0, 1);
        const corr::SkyOffset o = corr::modelOffset(model, a, corr::prepareModel(model, corr::Inputs()));
        p.xi = -o.xi + n(rng);
        p.eta = -o.eta + n(rng);
        if (local) {
            const Eigen::Vector3d v = bumps(p.az, p.el);
            p.xi += v.dot(Eigen::Vector3d(std::cos(p.az), -std::sin(p.az), 0));
            p.eta += v.dot(Eigen::Vector3d(-std::sin(p.el) * std::sin(p.az), -std::sin(p.el) * std::cos(p.az), std::cos(p.el)));
        }
        p.row = static_cast<int>(out.size());
        out.push_back(p);
    }
    return out;
}

bool kept(const ModelSelection& s, const std::string& t) {
    for (const auto& x : s.terms)
        if (x == t) return true;
    return false;
}
}  // namespace

TEST_GROUP(PointingModel) {
    std::string err;
};

// A term in the data is kept, the terms absent from it are dropped (3" noise per axis, 100 stars).
TEST(PointingModel, SelectionKeepsPresentAndDropsAbsentTerms) {
    const auto raw = synth(trueModel(), false, 3 * kAs, 7);
    ModelSelection s;
    CHECK_TEXT(selectModel(raw, SelectOptions(), s, err), err.c_str());
    CHECK(kept(s, "ea"));
    for (const char* t : {"npae", "gs", "tc", "ts", "ee"}) CHECK_TEXT(!kept(s, t), t);
    for (const auto& st : s.steps) CHECK_TEXT(st.kept == kept(s, st.term), st.term.c_str());
    // Without the term in the data it is dropped too.
    corr::ModelCoefficients m = trueModel();
    m.ea = 0;
    ModelSelection s0;
    CHECK(selectModel(synth(m, false, 3 * kAs, 7), SelectOptions(), s0, err));
    CHECK(!kept(s0, "ea"));
}

// The OT amplitude, phase and the constants of the joint fit are unbiased and their printed sigmas are
// the scatter: over 20 noise seeds each z = (fit - truth) / sigma has an rms within 0.6..1.5 and stays
// within 3.5; eq. (2) alone puts the north error into C_Az (by far more than its sigma).
TEST(PointingModel, JointOtAndConstantsWithinTheirSigmas) {
    const corr::ModelCoefficients m = trueModel();
    const double a = std::hypot(m.ca_x, m.ca_y), phi = std::atan2(m.ca_y, -m.ca_x);
    double z2[4] = {0, 0, 0, 0};
    const int seeds = 20;
    for (int seed = 3; seed < 3 + seeds; ++seed) {
        const auto raw = synth(m, false, 3 * kAs, seed);
        ModelSelection s;
        CHECK(selectModel(raw, SelectOptions(), s, err));
        const JointOt o = jointOt(s.fit);
        const double z[4] = {(o.a - a) / o.s_a, std::remainder(o.phi - phi, 2 * kin::kPi) / o.s_phi,
                             (o.c_az + m.ca) / o.s_c_az, (o.c_el + m.ie) / o.s_c_el};
        for (int q = 0; q < 4; ++q) {
            CHECK(std::fabs(z[q]) < 3.5);
            z2[q] += z[q] * z[q] / seeds;
        }
        CHECK(o.s_c_az < 0.1 * kAm && o.s_a < 0.1 * kAm);
        OtFit eq2;
        CHECK(fitOtSignature(raw, false, eq2, err));
        CHECK(std::fabs(eq2.c_az + m.ca) > 10 * eq2.s_c_az);
    }
    for (double v : z2) CHECK(std::sqrt(v) > 0.6 && std::sqrt(v) < 1.5);
}

// Only model errors: the IT adds nothing (every IT variant on the model's residual cross-validates worse
// than the model alone), the model reaches the noise, and the noise estimate finds the noise.
TEST(PointingModel, OnlyModelErrorsTheItAddsNothing) {
    const auto raw = synth(trueModel(), false, 3 * kAs, 11);
    ModelSelection s;
    CHECK(selectModel(raw, SelectOptions(), s, err));
    const double floor = std::sqrt(2.0) * 3 * kAs;
    CHECK(s.cv.rms < 1.1 * floor);
    const auto fold = cvFolds(static_cast<int>(raw.size()), 10, 1);
    for (const ItChoice& c : itChoices(1)) {
        CvResult cv;
        CHECK_TEXT(crossValidateCombined(raw, s.terms, ItGridSpec(), c, fold, 10, cv, err), err.c_str());
        CHECK_TEXT(cv.rms > s.cv.rms, c.name.c_str());
    }
    const double noise = estimateNoise(modelResiduals(raw, s.fit.coef));
    CHECK(std::fabs(noise / floor - 1) < 0.08);  // 1.03; without the leverage 1.12
}

// Only local errors: the model adds nothing (model + IT no better than the IT alone, no candidate kept,
// the model alone far worse), and the IT brings the rms down to near the noise.
TEST(PointingModel, OnlyLocalErrorsTheModelAddsNothing) {
    const auto raw = synth(corr::ModelCoefficients(), true, 1 * kAs, 13, 200);
    ModelSelection s;
    CHECK(selectModel(raw, SelectOptions(), s, err));
    CHECK_EQUAL(static_cast<int>(baseModelTerms().size()), static_cast<int>(s.terms.size()));
    const auto fold = cvFolds(static_cast<int>(raw.size()), 10, 1);
    double best = INFINITY;
    for (const ItChoice& c : itChoices(1)) {
        CvResult cv;
        CHECK(crossValidateCombined(raw, s.terms, ItGridSpec(), c, fold, 10, cv, err));
        best = std::min(best, cv.rms);
    }
    CvResult it;
    CHECK(crossValidateIt(raw, false, ItGridSpec(), ShepardOptions(), 10, 1, it, err));
    CHECK(best > 0.9 * it.rms);
    CHECK(s.cv.rms > 2 * best);
    CHECK(best < 3 * std::sqrt(2.0) * kAs);
}

// The smoother does not pass through noisy nodes but does reproduce a smooth field.
TEST(PointingModel, SmoothingShepardReproducesACubicAndSmoothsNoise) {
    std::vector<double> x, y;
    Eigen::MatrixXd f(200, 1), g(200, 1);
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> n(0, 0.1);
    for (int i = 0; i < 200; ++i) {
        x.push_back(u(rng));
        y.push_back(u(rng));
        f(i, 0) = 1 + x[i] - 2 * y[i] * y[i] + x[i] * x[i] * y[i];
        g(i, 0) = f(i, 0) + n(rng);
    }
    ShepardOptions o;
    o.smooth = true;
    o.nc = 30;
    CubicShepard exact, noisy;
    CHECK(exact.buildPlanar(x, y, f, o, err));
    CHECK(noisy.buildPlanar(x, y, g, o, err));
    DOUBLES_EQUAL(1 + 0.5 - 2 * 0.09 + 0.25 * 0.3, exact.eval(0.5, 0.3)(0), 1e-9);
    double dev = 0;
    for (int i = 0; i < 200; ++i) dev += std::pow(noisy.eval(x[i], y[i])(0) - f(i, 0), 2);
    CHECK(std::sqrt(dev / 200) < 0.06);  // the noise is 0.1
}

// The amplitude and phase sigmas are the covariance of (ca_x, ca_y) propagated through A, phi (compared
// with the propagation by central differences, on a strongly correlated covariance).
TEST(PointingModel, JointOtSigmasPropagateTheCovariance) {
    ModelFit f;
    for (const char* t : {"ca_x", "ca_y", "ca", "ie"}) {
        TermEstimate te;
        te.name = t;
        f.terms.push_back(te);
    }
    f.terms[0].value = 200 * kAs;
    f.terms[1].value = -350 * kAs;
    f.cov = Eigen::MatrixXd::Zero(4, 4);
    f.cov(0, 0) = std::pow(4 * kAs, 2);
    f.cov(1, 1) = std::pow(2 * kAs, 2);
    f.cov(0, 1) = f.cov(1, 0) = 0.9 * 4 * 2 * kAs * kAs;
    const JointOt o = jointOt(f);
    auto ap = [](double hx, double hy) { return Eigen::Vector2d(std::hypot(hx, hy), std::atan2(hy, -hx)); };
    const double h = 1e-3 * kAs;
    const double hx = f.terms[0].value, hy = f.terms[1].value;
    const Eigen::Vector2d gx = (ap(hx + h, hy) - ap(hx - h, hy)) / (2 * h), gy = (ap(hx, hy + h) - ap(hx, hy - h)) / (2 * h);
    for (int q = 0; q < 2; ++q) {
        const Eigen::Vector2d g(gx(q), gy(q));
        const double want = std::sqrt(g.dot(f.cov.topLeftCorner<2, 2>() * g));
        DOUBLES_EQUAL(want, q == 0 ? o.s_a : o.s_phi, 1e-6 * want);
    }
}
