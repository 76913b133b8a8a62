#include "CppUTest/TestHarness.h"
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/pointing/pointing_fit.hpp"
#include "host-sim/pointing/pointing_sim.hpp"

#include <random>

using namespace sim;

namespace {
constexpr double kD = 3.14159265358979323846 / 180.0, kAm = kD / 60.0, kAs = kD / 3600.0;
// Synthetic run: known OT signature (eq. 2 shifted by hexpol), a smooth mount error, noise.
std::vector<PointingSample> synthetic(double c_az, double c_el, double amp, double phi, double noise, unsigned seed,
                                      const std::vector<double>& pols = {0.0}) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, noise);
    std::vector<PointingSample> out;
    for (double hp : pols)
        for (const auto& s : spiralStars(100)) {
            PointingSample p;
            p.az = s.first; p.el = s.second; p.hexpol = hp * kD;
            const double a = p.az + p.hexpol + phi;
            // mount error: smooth in direction (a cone tilt-like field plus El droop)
            const double mx = 0.3 * kAm * std::sin(p.el) * std::cos(p.az) + 0.1 * kAm * std::sin(2 * p.el);
            const double me = -0.3 * kAm * std::sin(p.az) + 0.4 * kAm * std::cos(p.el);
            p.xi = c_az + amp * std::cos(a) + mx + n(rng);
            p.eta = c_el + amp * std::cos(a + 3.14159265358979323846 / 2) + me + n(rng);
            p.row = static_cast<int>(out.size());
            out.push_back(p);
        }
    return out;
}
}  // namespace

TEST_GROUP(PointingFit) {
    std::string err;
};

TEST(PointingFit, FrameRotationEq1RoundTrips) {
    PointingRun run;
    run.gamma_deg = 12.5;
    PointingRow r;
    r.utc = "t"; r.star = "s"; r.az_deg = 77; r.el_deg = 50; r.hexpol_deg = -15;
    double dx, dy;
    skyToCcd(30.0, -12.0, 77 * kD, -15 * kD, 12.5 * kD, dx, dy);
    r.dx_arcsec = dx; r.dy_arcsec = dy;
    run.rows.push_back(r);
    auto s = rawErrors(run);
    DOUBLES_EQUAL(30.0 * kAs, s[0].xi, 1e-12);
    DOUBLES_EQUAL(-12.0 * kAs, s[0].eta, 1e-12);
    // beta = 0: the CCD axes are the sky axes
    run.gamma_deg = -62; run.rows[0].hexpol_deg = -15; run.rows[0].dx_arcsec = 5; run.rows[0].dy_arcsec = 7;
    s = rawErrors(run);
    DOUBLES_EQUAL(5 * kAs, s[0].xi, 1e-12);
    DOUBLES_EQUAL(7 * kAs, s[0].eta, 1e-12);
}

TEST(PointingFit, OtSignatureRecoveredWithStandardErrors) {
    const auto s = synthetic(0.7 * kAm, -0.4 * kAm, 9.0 * kAm, 33.0 * kD, 1.0 * kAs, 5);
    OtFit f;
    // Without the 4.2.1 mount-tilt term the synthetic tilt (0.3') partly aliases into the signature.
    CHECK_TEXT(fitOtSignature(s, false, f, err), err.c_str());
    CHECK(std::fabs(f.a / kAm - 9.0) > 0.1);
    CHECK_TEXT(fitOtSignature(s, true, f, err), err.c_str());
    CHECK_EQUAL(100, f.n);
    DOUBLES_EQUAL(0.3, f.b / kAm, 0.05);
    DOUBLES_EQUAL(0.0, f.psi / kD, 10.0);
    DOUBLES_EQUAL(9.0, f.a / kAm, 0.1);
    DOUBLES_EQUAL(33.0, f.phi / kD, 1.0);
    // C absorbs the mean of the mount error (the seed: tilt and misorientation "contribute partly to
    // the constants").
    double mean_x = 0, mean_e = 0;
    for (const auto& x : s) mean_x += 0.1 * std::sin(2 * x.el) / s.size(), mean_e += 0.4 * std::cos(x.el) / s.size();
    DOUBLES_EQUAL(0.7 + mean_x, f.c_az / kAm, 0.05);
    DOUBLES_EQUAL(-0.4 + mean_e, f.c_el / kAm, 0.05);
    CHECK(f.s_a > 0 && f.s_a < 0.1 * kAm);
    CHECK(f.s_phi > 0 && f.s_phi < 1.0 * kD);
    // Noise only: the standard errors are honest (the fit is within 4 sigma of the truth).
    const auto p = synthetic(0, 0, 5.0 * kAm, -100 * kD, 3.0 * kAs, 9);
    std::vector<PointingSample> pure = p;
    for (auto& x : pure) {  // remove the smooth mount error, keep the noise
        x.xi -= 0.3 * kAm * std::sin(x.el) * std::cos(x.az) + 0.1 * kAm * std::sin(2 * x.el);
        x.eta -= -0.3 * kAm * std::sin(x.az) + 0.4 * kAm * std::cos(x.el);
    }
    CHECK(fitOtSignature(pure, false, f, err));
    CHECK(std::fabs(f.a - 5.0 * kAm) < 4 * f.s_a);
    CHECK(std::fabs(f.phi + 100 * kD) < 4 * f.s_phi);
    DOUBLES_EQUAL(3.0 * std::sqrt(2.0), f.rms / kAs, 0.6);
}

TEST(PointingFit, HexpolSignatureShiftAndResiduals) {
    const auto s = synthetic(0.2 * kAm, 0.1 * kAm, 9.0 * kAm, 33.0 * kD, 0.0, 1, {-20, 0, 20});
    OtFit f;
    CHECK(fitOtSignature(s, false, f, err));
    CHECK_EQUAL(100, f.n);  // only the hexpol-0 images
    const auto r = itResiduals(s, f);
    // The residuals are the mount error plus C at every hexpol: no 9' signature left.
    CHECK(skyRms(r) < 1.0 * kAm);
    CHECK(skyRms(s) > 8.0 * kAm);
    CHECK_EQUAL(3u, hexpolSlices(s).size());
}

TEST(PointingFit, OtFitNeedsHexpolZero) {
    auto s = synthetic(0, 0, 9 * kAm, 0, 0, 1, {10});
    OtFit f;
    CHECK_FALSE(fitOtSignature(s, false, f, err));
    CHECK_TEXT(err.find("images at hexpol 0, got 0") != std::string::npos, err.c_str());
}

TEST(PointingFit, ItCrossValidatedAndSetParses) {
    const auto s = synthetic(0.2 * kAm, 0.1 * kAm, 9.0 * kAm, 33.0 * kD, 1.0 * kAs, 3);
    CvResult cv;
    CHECK_TEXT(crossValidateIt(s, false, ItGridSpec(), ShepardOptions(), 10, 1, cv, err), err.c_str());
    CHECK_EQUAL(100, cv.predicted);
    CHECK_TEXT(cv.rms < 0.05 * kAm, std::to_string(cv.rms / kAm).c_str());
    OtFit f;
    CHECK(fitOtSignature(s, false, f, err));
    auto it = std::make_unique<corr::InterpolationTable>();
    CHECK(buildIt(itResiduals(s, f), ItGridSpec(), hexpolSlices(s), ShepardOptions(), *it, err));
    CHECK_EQUAL(36, it->n_az);
    CHECK_EQUAL(13, it->n_el);
    auto set = makeCorrectionSet(f, *it, nullptr, "test");
    const std::string text = formatSet(*set);
    auto back = std::make_unique<corr::CorrectionSet>();
    corr::ParseError pe;
    CHECK_TEXT(corr::parseCorrectionSet(text.data(), text.size(), *back, pe), pe.reason);
    DOUBLES_EQUAL(set->telescope.ot.hx, back->telescope.ot.hx, 1e-15);
    // The table cancels the residual at an image (mount error there, minus nothing else).
    double cx, ce;
    itSkyCorrection(back->telescope.it, s[40].az, s[40].el, 0.0, cx, ce);
    const auto r = itResiduals(s, f);
    DOUBLES_EQUAL(-r[40].xi / kAs, cx / kAs, 3.0);
    DOUBLES_EQUAL(-r[40].eta / kAs, ce / kAs, 3.0);
}

TEST(PointingFit, ItGridSpecRejectsBadValues) {
    ItGridSpec g;
    CHECK(parseItGridSpec("5,30,90,2", g, err));
    DOUBLES_EQUAL(5, g.az_step_deg, 0);
    CHECK_FALSE(parseItGridSpec("7,30,90,5", g, err));
    CHECK_TEXT(err.find("AZSTEP") != std::string::npos, err.c_str());
    CHECK_FALSE(parseItGridSpec("10,30,90,1", g, err));
    CHECK_TEXT(err.find("ELSTEP") != std::string::npos, err.c_str());
    CHECK_FALSE(parseItGridSpec("10,60,30,5", g, err));
    CHECK_FALSE(parseItGridSpec("10,30,90", g, err));
    DOUBLES_EQUAL(5, g.az_step_deg, 0);  // untouched
}

TEST(PointingFit, ModelTermsRecoveredWithSigmaAndOutliersRejected) {
    corr::ModelCoefficients truth;
    truth.ia = 40 * kAs; truth.an = -15 * kAs; truth.aw = 10 * kAs; truth.gc = 25 * kAs; truth.hp_eta = 6 * kAs / kD;
    std::mt19937 rng(4);
    std::normal_distribution<double> n(0.0, 1.0 * kAs);
    std::vector<PointingSample> s;
    ModelFitOptions opt;
    opt.terms = {"ia", "an", "aw", "gc", "gs", "npae", "hp_eta"};
    for (double hp : {-20.0, 0.0, 20.0})
        for (const auto& st : spiralStars(100)) {
            PointingSample p;
            p.az = st.first; p.el = st.second; p.hexpol = hp * kD;
            const corr::Angles a = corr::makeAngles(p.az, p.el, p.hexpol, std::sin(p.hexpol), std::cos(p.hexpol));
            const corr::SkyOffset o = corr::modelOffset(truth, a, corr::prepareModel(truth, corr::Inputs()));
            p.xi = -o.xi + n(rng);  // raw = star minus boresight = -(true minus mount)
            p.eta = -o.eta + n(rng);
            s.push_back(p);
        }
    ModelFit f;
    CHECK_TEXT(fitModel(s, opt, f, err), err.c_str());
    auto check = [&](const char* name, double want) {
        for (const auto& t : f.terms)
            if (t.name == name) {
                CHECK_TEXT(std::fabs(t.value - want) < 5 * t.sigma, name);
                CHECK(t.sigma > 0);
                return;
            }
        FAIL(name);
    };
    check("ia", truth.ia); check("an", truth.an); check("aw", truth.aw); check("gc", truth.gc);
    check("gs", 0); check("hp_eta", truth.hp_eta);
    DOUBLES_EQUAL(std::sqrt(2.0), f.sky_rms / kAs, 0.2);
    CHECK(f.psd > f.sky_rms);
    CHECK(f.cond > 1);
    // Outliers: ten images 2' off spoil plain least squares; IRLS rejects them.
    for (int i = 0; i < 10; ++i) s[i * 29].eta += 2 * kAm;
    ModelFit plain, robust;
    CHECK(fitModel(s, opt, plain, err));
    opt.irls = true;
    CHECK(fitModel(s, opt, robust, err));
    CHECK_EQUAL(0, plain.n_rejected);
    CHECK_EQUAL(10, robust.n_rejected);
    DOUBLES_EQUAL(std::sqrt(2.0), robust.sky_rms / kAs, 0.3);
    // Tikhonov shrinks the coefficients.
    opt.irls = false;
    opt.tikhonov = 10.0;
    ModelFit ridge;
    CHECK(fitModel(s, opt, ridge, err));
    CHECK(std::fabs(ridge.coef.ia) < std::fabs(plain.coef.ia));
    opt.terms = {"wa"};
    CHECK_FALSE(fitModel(s, opt, ridge, err));
    CHECK_TEXT(err.find("'wa'") != std::string::npos, err.c_str());
}

TEST(PointingFit, ErrorsFileParsesAndRejects) {
    PointingErrors e;
    CHECK(parsePointingErrors("ot_tilt_arcmin 5 # c\n\nnoise_arcsec 2\n", "e", e, err));
    DOUBLES_EQUAL(5, e.ot_tilt_arcmin, 0);
    DOUBLES_EQUAL(2, e.noise_arcsec, 0);
    DOUBLES_EQUAL(1.0, e.north_arcmin, 0);
    PointingErrors back;
    CHECK(parsePointingErrors(formatPointingErrors(e), "f", back, err));
    DOUBLES_EQUAL(e.saddle_arcmin, back.saddle_arcmin, 0);
    CHECK_FALSE(parsePointingErrors("bogus 1\n", "e", e, err));
    CHECK_TEXT(err.find("e:1: unknown key 'bogus'") != std::string::npos, err.c_str());
    CHECK_FALSE(parsePointingErrors("noise_arcsec 1\nnoise_arcsec 2\n", "e", e, err));
    CHECK_TEXT(err.find("e:2: noise_arcsec given twice") != std::string::npos, err.c_str());
    CHECK_FALSE(parsePointingErrors("ot_tilt_arcmin 99\n", "e", e, err));
    CHECK_TEXT(err.find("outside") != std::string::npos, err.c_str());
    CHECK_FALSE(parsePointingErrors("gamma_deg x\n", "e", e, err));
    DOUBLES_EQUAL(5, e.ot_tilt_arcmin, 0);  // untouched by the failures
}

TEST(PointingFit, SpiralEvenInSolidAngleHighToLow) {
    const auto s = spiralStars(100);
    CHECK_EQUAL(100u, s.size());
    int above60 = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        if (i) CHECK(s[i].second < s[i - 1].second);
        CHECK(s[i].second > 30 * kD);
        if (s[i].second > 60 * kD) ++above60;
    }
    // Solid angle above El 60 over El 30-90: (1 - sin 60)/(1 - sin 30) = 26.8 %.
    CHECK(above60 >= 25 && above60 <= 29);
}
