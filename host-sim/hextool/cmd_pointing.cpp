// hextool pointing fit RUN.csv [--it-grid SPEC] [--out-set FILE] [--base-set FILE] [--tilt] [--tikhonov L]
// [--irls] [--folds K] [--pre-model TERMS|none] [--report DIR]: the pointing analysis of a run
// (docs/pointing.md): the seed's OT fit + IT, the model with terms chosen by cross-validation, model + IT,
// and the set of the best of the three.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/text_file.hpp"
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/pointing/pointing_fit.hpp"
#include "host-sim/pointing/pointing_model.hpp"
#include "kinematics/types.hpp"

namespace {
using kin::kArcsec;
using kin::kDeg;
constexpr double kArcmin = kDeg / 60.0;
const char* kUsage =
    "usage: hextool pointing fit RUN.csv [--it-grid AZSTEP,ELMIN,ELMAX,ELSTEP] [--out-set FILE] [--base-set FILE] "
    "[--tilt] [--tikhonov L] [--irls] [--folds K] [--pre-model TERMS|none] [--report DIR]";
int usage(const std::string& why) {
    std::fprintf(stderr, "hextool pointing: %s (%s)\n", why.c_str(), kUsage);
    return 2;
}
void put(const char* name, double v, const char* unit, int digits = 4) { std::printf("%s %.*f %s\n", name, digits, v, unit); }

struct FitArgs {
    std::string run_path, out_set, base_set, report;
    sim::ItGridSpec grid;
    bool tilt = false;
    sim::ModelFitOptions mopt;  // --tikhonov, --irls: the final fit of the kept terms
    sim::ModelFitOptions popt;  // the seed path's pre-IT model (docs/pointing.md, "Several hexpols")
    int folds = 10;
};

// Stage 1: the command line. Returns 0, or the usage exit code.
int parseFitArgs(int argc, char** argv, FitArgs& a) {
    if (argc < 1) return usage("fit needs RUN.csv");
    a.run_path = argv[0];
    a.popt.terms = sim::defaultPreItTerms();
    std::string err;
    for (int i = 1; i < argc; ++i) {
        const std::string o = argv[i];
        if (o == "--tilt") { a.tilt = true; continue; }
        if (o == "--irls") { a.mopt.irls = true; continue; }
        if (i + 1 >= argc) return usage(o.rfind("--", 0) == 0 ? o + " needs a value" : "unexpected argument '" + o + "'");
        const std::string v = argv[++i];
        char* end = nullptr;
        if (o == "--it-grid") {
            if (!sim::parseItGridSpec(v, a.grid, err)) return usage(err);
        } else if (o == "--out-set") a.out_set = v;
        else if (o == "--base-set") a.base_set = v;
        else if (o == "--report") a.report = v;
        else if (o == "--tikhonov") {
            a.mopt.tikhonov = std::strtod(v.c_str(), &end);
            if (*end || v.empty() || !std::isfinite(a.mopt.tikhonov) || a.mopt.tikhonov < 0) return usage("--tikhonov must be a number >= 0, got '" + v + "'");
        } else if (o == "--pre-model") {
            a.popt.terms.clear();
            if (v == "none") continue;
            std::stringstream ss(v);
            std::string item;
            while (std::getline(ss, item, ',')) a.popt.terms.push_back(item);
            if (a.popt.terms.empty()) return usage("--pre-model wants a comma list of model terms or 'none'");
            for (const auto& t : a.popt.terms) {
                double x, y;
                if (!sim::modelBasis(t, 0, 1, 0, x, y)) return usage("--pre-model: unknown model term '" + t + "'");
            }
        } else if (o == "--folds") {
            a.folds = static_cast<int>(std::strtol(v.c_str(), &end, 10));
            if (*end || v.empty() || a.folds < 2) return usage("--folds must be a whole number >= 2, got '" + v + "'");
        } else return usage("unknown option '" + o + "'");
    }
    return 0;
}

bool readBaseSet(const std::string& path, corr::CorrectionSet& base, std::string& err) {
    std::string t, rerr;
    if (!sim::readTextFile(path, sim::kCorrectionFileLimits, t, rerr)) { err = "base set: " + rerr; return false; }
    corr::ParseError pe;
    if (corr::parseCorrectionSet(t.data(), t.size(), base, pe)) return true;
    err = path + ":" + std::to_string(pe.line) + ": " + pe.reason;
    return false;
}

// The seed's method: eq. (2) at hexpol 0, eq. (3), the pre-IT hexpol terms, the IT (Renka) and its CV.
struct SeedPath {
    sim::OtFit ot;
    std::vector<sim::PointingSample> res, it_in;
    sim::ModelFit pre;
    bool pre_used = false;
    std::unique_ptr<corr::InterpolationTable> it = std::make_unique<corr::InterpolationTable>();
    sim::CvResult cv;
    double fit_rms = 0;  // the table at its own images
};
bool seedPath(const FitArgs& a, const std::vector<sim::PointingSample>& raw, SeedPath& s, std::string& err) {
    if (!sim::fitOtSignature(raw, a.tilt, s.ot, err)) return false;
    s.res = sim::itResiduals(raw, s.ot);
    if (!sim::fitPreItModel(s.res, a.popt, s.pre, s.it_in, err)) return false;
    for (const auto& t : s.pre.terms) s.pre_used = s.pre_used || t.determined;
    const sim::ShepardOptions sopt;
    if (!sim::buildIt(s.it_in, a.grid, sim::hexpolSlices(raw), sopt, *s.it, err)) return false;
    if (!sim::crossValidateIt(raw, a.tilt, a.grid, sopt, std::min<int>(a.folds, static_cast<int>(raw.size())), 1, s.cv,
                              err, s.pre_used ? a.popt.terms : std::vector<std::string>()))
        return false;
    double fit2 = 0;
    for (const auto& x : s.it_in) {
        double cx, ce;
        sim::itSkyCorrection(*s.it, x.az, x.el, x.hexpol, cx, ce);
        fit2 += (x.xi + cx) * (x.xi + cx) + (x.eta + ce) * (x.eta + ce);
    }
    s.fit_rms = std::sqrt(fit2 / s.it_in.size());
    return true;
}

// Model first: the selection, the joint OT, the final fit (with --tikhonov/--irls), then model + IT for
// every IT variant, the best of them built on the full model residual.
struct ModelPath {
    sim::ModelSelection sel;
    sim::ModelFit fit;
    sim::JointOt ot;
    std::vector<std::pair<std::string, double>> combined;  // IT variant, CV rms
    int best = -1;
    sim::CvResult combined_cv;
    std::unique_ptr<corr::InterpolationTable> it = std::make_unique<corr::InterpolationTable>();
    double noise = 0;
};
bool modelPath(const FitArgs& a, const std::vector<sim::PointingSample>& raw, ModelPath& m, std::string& err) {
    sim::SelectOptions so;
    so.folds = a.folds;
    if (!sim::selectModel(raw, so, m.sel, err)) return false;
    sim::ModelFitOptions mo = a.mopt;
    mo.terms = m.sel.terms;
    if (!sim::fitModel(raw, mo, m.fit, err)) return false;
    m.ot = sim::jointOt(m.fit);
    const int k = std::min<int>(a.folds, static_cast<int>(raw.size()));
    const std::vector<int> fold = sim::cvFolds(static_cast<int>(raw.size()), k, 1);
    const auto pols = sim::hexpolSlices(raw);
    const auto choices = sim::itChoices(static_cast<int>(pols.size()));
    for (size_t c = 0; c < choices.size(); ++c) {
        sim::CvResult cv;
        if (!sim::crossValidateCombined(raw, m.sel.terms, a.grid, choices[c], fold, k, cv, err)) return false;
        m.combined.emplace_back(choices[c].name, cv.rms);
        if (m.best < 0 || cv.rms < m.combined_cv.rms) m.best = static_cast<int>(c), m.combined_cv = std::move(cv);
    }
    const auto res = sim::modelResiduals(raw, m.fit.coef);
    m.noise = sim::estimateNoise(res);
    return sim::buildIt(res, a.grid, pols, choices[m.best].shepard, *m.it, err, choices[m.best].shared);
}

void printSeedPath(const FitArgs& a, const SeedPath& s) {
    const sim::OtFit& ot = s.ot;
    put("eq2_ot_amplitude_arcmin", ot.a / kArcmin, "arcmin");
    put("eq2_ot_phase_deg", ot.phi / kDeg, "deg", 3);
    put("eq2_c_az_arcmin", ot.c_az / kArcmin, "arcmin");
    put("eq2_c_el_arcmin", ot.c_el / kArcmin, "arcmin");
    if (a.tilt) {
        put("tilt_amplitude_arcmin", ot.b / kArcmin, "arcmin");
        put("tilt_phase_deg", ot.psi / kDeg, "deg", 3);
    }
    put("ot_fit_rms_arcmin", ot.rms / kArcmin, "arcmin");
    put("residual_rms_arcmin", sim::skyRms(s.res) / kArcmin, "arcmin");
    for (const auto& t : s.pre.terms) {
        if (!t.determined) continue;
        const bool hp = t.name.rfind("hp_", 0) == 0;
        const double u = hp ? kArcsec / kDeg : kArcsec;
        std::printf("pre_model_%s %.3f %s\npre_model_%s_sigma %.3f %s\n", t.name.c_str(), t.value / u,
                    hp ? "arcsec/deg" : "arcsec", t.name.c_str(), t.sigma / u, hp ? "arcsec/deg" : "arcsec");
    }
    if (s.pre_used) put("it_input_rms_arcmin", sim::skyRms(s.it_in) / kArcmin, "arcmin");
    put("it_fit_rms_arcmin", s.fit_rms / kArcmin, "arcmin");
    put("it_cv_rms_arcmin", s.cv.rms / kArcmin, "arcmin");
    std::printf("it_cv_folds %d count\n", s.cv.folds);
}

void printJointOt(const sim::JointOt& o) {
    put("ot_amplitude_arcmin", o.a / kArcmin, "arcmin");
    put("ot_amplitude_sigma_arcmin", o.s_a / kArcmin, "arcmin");
    put("ot_phase_deg", o.phi / kDeg, "deg", 3);
    put("ot_phase_sigma_deg", o.s_phi / kDeg, "deg", 3);
    put("c_az_arcmin", o.c_az / kArcmin, "arcmin");
    put("c_az_sigma_arcmin", o.s_c_az / kArcmin, "arcmin");
    put("c_el_arcmin", o.c_el / kArcmin, "arcmin");
    put("c_el_sigma_arcmin", o.s_c_el / kArcmin, "arcmin");
    put("ot_hx_arcsec", o.tilt.hx / kArcsec, "arcsec", 2);
    put("ot_hy_arcsec", o.tilt.hy / kArcsec, "arcsec", 2);
}

// The truth a simulated run records (docs/pointing.md): printed beside the fit, never used by it.
void printTruth(const sim::PointingRun& run, const sim::JointOt& ot) {
    double eff_a = NAN, eff_phi = NAN, c_az = NAN, c_el = NAN, ot_a = NAN, ot_phi = NAN;
    bool acu_ot = false;
    for (const auto& kv : run.header) {
        if (kv.first == "acu_corrects_ot") acu_ot = kv.second == "1";
        if (kv.first.rfind("injected_", 0) != 0) continue;
        const bool deg = kv.first.size() > 4 && kv.first.compare(kv.first.size() - 4, 4, "_deg") == 0;
        std::printf("%s %s %s\n", kv.first.c_str(), kv.second.c_str(), deg ? "deg" : "arcmin");
        char* end = nullptr;
        const double v = std::strtod(kv.second.c_str(), &end);
        if (*end || kv.second.empty()) continue;
        if (kv.first == "injected_effective_amplitude_arcmin") eff_a = v * kArcmin;
        if (kv.first == "injected_effective_phase_deg") eff_phi = v * kDeg;
        if (kv.first == "injected_ot_amplitude_arcmin") ot_a = v * kArcmin;
        if (kv.first == "injected_ot_phase_deg") ot_phi = v * kDeg;
        if (kv.first == "injected_c_az_arcmin") c_az = v * kArcmin;
        if (kv.first == "injected_c_el_arcmin") c_el = v * kArcmin;
    }
    if (acu_ot) return;  // a verification run: the ACU already corrects what was injected
    // Against the injected OT tilt (the joint fit gives the cone-tilt-like share of the u-joint errors to
    // an, aw), and against the effective collimation (OT + the u-joints' fixed axis tilt: what eq. (2) sees).
    if (std::isfinite(ot_a) && std::isfinite(ot_phi)) {
        put("ot_amplitude_error_arcmin", (ot.a - ot_a) / kArcmin, "arcmin");
        put("ot_phase_error_deg", std::remainder(ot.phi - ot_phi, 2 * kin::kPi) / kDeg, "deg", 3);
    }
    if (std::isfinite(eff_a) && std::isfinite(eff_phi))
        put("ot_vector_error_arcmin", std::hypot(ot.a * std::cos(ot.phi) - eff_a * std::cos(eff_phi),
                                                 ot.a * std::sin(ot.phi) - eff_a * std::sin(eff_phi)) / kArcmin, "arcmin");
    if (std::isfinite(c_az)) put("c_az_error_arcmin", (ot.c_az - c_az) / kArcmin, "arcmin");
    if (std::isfinite(c_el)) put("c_el_error_arcmin", (ot.c_el - c_el) / kArcmin, "arcmin");
}

void printModelPath(const ModelPath& m) {
    for (const auto& s : m.sel.steps)
        std::printf("model_term_%s %s cv %.4f -> %.4f arcmin, z %.1f\n", s.term.c_str(), s.kept ? "kept" : "dropped",
                    s.cv_without / kArcmin, s.cv_with / kArcmin, s.z);
    std::printf("model_terms %s\n", [&] {
        std::string t;
        for (const auto& x : m.sel.terms) t += (t.empty() ? "" : ",") + x;
        return t;
    }().c_str());
    put("model_cond", m.fit.cond, "ratio", 1);
    put("model_sky_rms_arcmin", m.fit.sky_rms / kArcmin, "arcmin");
    put("model_psd_arcmin", m.fit.psd / kArcmin, "arcmin");
    std::printf("model_used %d count\nmodel_rejected %d count\n", m.fit.n_used, m.fit.n_rejected);
    for (const auto& t : m.fit.terms) {
        const bool hp = t.name.rfind("hp_", 0) == 0;
        const char* unit = hp ? "arcsec/deg" : "arcsec";
        const double u = hp ? kArcsec / kDeg : kArcsec;
        if (!t.determined) { std::printf("model_%s nan %s (not determined by this run)\n", t.name.c_str(), unit); continue; }
        std::printf("model_%s %.3f %s\nmodel_%s_sigma %.3f %s\n", t.name.c_str(), t.value / u, unit, t.name.c_str(), t.sigma / u, unit);
    }
    put("model_cv_rms_arcmin", m.sel.cv.rms / kArcmin, "arcmin");
    for (const auto& c : m.combined) std::printf("combined_cv_%s %.4f arcmin\n", c.first.c_str(), c.second / kArcmin);
    std::printf("combined_it %s\n", m.combined[m.best].first.c_str());
    put("combined_cv_rms_arcmin", m.combined_cv.rms / kArcmin, "arcmin");
    put("noise_estimate_arcmin", m.noise / kArcmin, "arcmin");
}

enum class Written { It, Model, Combined };
const char* writtenName(Written w) { return w == Written::It ? "it" : w == Written::Model ? "model" : "combined"; }

// The set of what was chosen: the seed's OT + IT (+ pre-IT terms); or the joint OT, the model's other terms
// and (combined) the IT on the model's residual. The base set's jack part and refraction are kept.
std::unique_ptr<corr::CorrectionSet> chosenSet(Written w, const FitArgs& a, const SeedPath& s, const ModelPath& m,
                                               const corr::CorrectionSet& base) {
    const std::string label = "hextool pointing fit " + a.run_path + " (" + writtenName(w) + ")";
    std::unique_ptr<corr::CorrectionSet> set;
    if (w == Written::It) {
        set = sim::makeCorrectionSet(s.ot, *s.it, s.pre_used ? &s.pre : nullptr, label);
        set->defaults.enabled = base.defaults.enabled | corr::kOt | corr::kIt;
        if (s.pre_used) set->defaults.enabled |= corr::kModel;
        else set->defaults.enabled &= ~corr::kModel;
    } else {
        sim::ModelFit mf = m.fit;
        mf.coef.ca_x = mf.coef.ca_y = 0;  // the collimation goes to the OT section (same form, B8/B9)
        set = sim::makeCorrectionSet(sim::OtFit(), *m.it, &mf, label);
        set->telescope.ot = m.ot.tilt;
        set->defaults.enabled = base.defaults.enabled | corr::kOt | corr::kModel | corr::kIt;
        if (w == Written::Model) {
            set->defaults.enabled &= ~corr::kIt;
            for (int i = 0; i < corr::kItMaxNodes; ++i) set->telescope.it.daz[i] = set->telescope.it.del[i] = 0;
        }
    }
    set->jack = base.jack;
    set->telescope.refraction = base.telescope.refraction;
    return set;
}

int writeSet(const std::string& path, const corr::CorrectionSet& set) {
    const std::string text = sim::formatSet(set);
    auto check = std::make_unique<corr::CorrectionSet>();
    corr::ParseError pe;
    if (text.empty() || !corr::parseCorrectionSet(text.data(), text.size(), *check, pe)) {
        std::fprintf(stderr, "hextool pointing: the set does not parse back (line %d: %s)\n", pe.line, pe.reason);
        return 1;
    }
    std::ofstream f(path);
    if (!f) return usage("cannot write '" + path + "'");
    f << text;
    return f.good() ? 0 : usage("cannot write '" + path + "'");
}

int writeReport(const std::string& dir, const std::vector<sim::PointingSample>& raw, const SeedPath& s,
                const sim::CvResult& best, const sim::JointOt& ot) {
    mkdir(dir.c_str(), 0755);
    std::ofstream f(dir + "/pointing_samples.csv");
    f << "az_deg,el_deg,hexpol_deg,raw_xi_arcmin,raw_eta_arcmin,res_xi_arcmin,res_eta_arcmin,cv_xi_arcmin,cv_eta_arcmin\n";
    char buf[256];
    for (size_t i = 0; i < raw.size(); ++i) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6f,%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", raw[i].az / kDeg, raw[i].el / kDeg,
                      raw[i].hexpol / kDeg, raw[i].xi / kArcmin, raw[i].eta / kArcmin, s.res[i].xi / kArcmin,
                      s.res[i].eta / kArcmin, best.errors[i].xi / kArcmin, best.errors[i].eta / kArcmin);
        f << buf;
    }
    f.close();
    std::ofstream meta(dir + "/pointing_fit.txt");
    std::snprintf(buf, sizeof buf, "ot_amplitude_arcmin %.6f\not_phase_deg %.6f\nc_az_arcmin %.6f\nc_el_arcmin %.6f\n",
                  ot.a / kArcmin, ot.phi / kDeg, ot.c_az / kArcmin, ot.c_el / kArcmin);
    meta << buf;
    meta.close();
    const std::string cmd = "/usr/bin/python3 host-sim/pointing/plot_pointing.py '" + dir + "'";
    if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "hextool pointing: the plot script failed (%s)\n", cmd.c_str());
        return 1;
    }
    return 0;
}

int cmdFit(int argc, char** argv) {
    FitArgs a;
    if (const int rc = parseFitArgs(argc, argv, a)) return rc;
    std::string err;
    sim::PointingRun run;
    if (!sim::readPointingRun(a.run_path, run, err)) return usage(err);
    std::unique_ptr<corr::CorrectionSet> base = sim::pointingBaseSet();
    if (!a.base_set.empty() && !readBaseSet(a.base_set, *base, err)) return usage(err);
    const auto raw = sim::rawErrors(run);
    SeedPath s;
    ModelPath m;
    if (!seedPath(a, raw, s, err) || !modelPath(a, raw, m, err)) return usage(a.run_path + ": " + err);
    std::printf("images %zu count\nhexpol_slices %zu count\n", raw.size(), sim::hexpolSlices(raw).size());
    put("raw_rms_arcmin", sim::skyRms(raw) / kArcmin, "arcmin");
    printJointOt(m.ot);
    printTruth(run, m.ot);
    printSeedPath(a, s);
    printModelPath(m);
    // What is written: the best of the three cross-validated figures.
    Written w = Written::It;
    const sim::CvResult* best = &s.cv;
    if (m.sel.cv.rms < best->rms) w = Written::Model, best = &m.sel.cv;
    if (m.combined_cv.rms < best->rms) w = Written::Combined, best = &m.combined_cv;
    std::printf("written %s\n", writtenName(w));
    put("cv_rms_arcmin", best->rms / kArcmin, "arcmin");
    put("cv_over_noise", best->rms / m.noise, "ratio", 3);
    if (!a.out_set.empty())
        if (const int rc = writeSet(a.out_set, *chosenSet(w, a, s, m, *base))) return rc;
    return a.report.empty() ? 0 : writeReport(a.report, raw, s, *best, m.ot);
}

int cmdPointing(int argc, char** argv) {
    if (argc < 1) return usage("needs a subcommand");
    const std::string sub = argv[0];
    if (sub == "fit") return cmdFit(argc - 1, argv + 1);
    return usage("unknown subcommand '" + sub + "'");
}

const sim::CliRegistrar kRegPointing(sim::hextoolCommands(),
                                     {"pointing", cmdPointing,
                                      "pointing fit RUN.csv [--it-grid SPEC] [--out-set FILE] [--report DIR] ...: OT and model terms, IT, the best set"});
}  // namespace
