// hextool pointing fit RUN.csv [--it-grid SPEC] [--out-set FILE] [--base-set FILE] [--tilt] [--tikhonov L]
// [--irls] [--folds K] [--pre-model TERMS|none] [--report DIR]: the seed's section 4.2 analysis of a pointing run (docs/pointing.md).
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "host-sim/cli.hpp"
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/pointing/pointing_fit.hpp"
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

void writeSamples(const std::string& path, const std::vector<sim::PointingSample>& raw,
                  const std::vector<sim::PointingSample>& res, const sim::CvResult& cv) {
    std::ofstream f(path);
    f << "az_deg,el_deg,hexpol_deg,raw_xi_arcmin,raw_eta_arcmin,res_xi_arcmin,res_eta_arcmin,cv_xi_arcmin,cv_eta_arcmin\n";
    char buf[256];
    for (size_t i = 0; i < raw.size(); ++i) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6f,%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", raw[i].az / kDeg, raw[i].el / kDeg,
                      raw[i].hexpol / kDeg, raw[i].xi / kArcmin, raw[i].eta / kArcmin, res[i].xi / kArcmin,
                      res[i].eta / kArcmin, cv.errors[i].xi / kArcmin, cv.errors[i].eta / kArcmin);
        f << buf;
    }
}

int cmdFit(int argc, char** argv) {
    if (argc < 1) return usage("fit needs RUN.csv");
    const std::string run_path = argv[0];
    sim::ItGridSpec grid;
    std::string out_set, base_set, report;
    bool tilt = false;
    sim::ModelFitOptions mopt;
    int folds = 10;
    sim::ModelFitOptions popt;  // the pre-IT model (docs/pointing.md, "Several hexpols")
    popt.terms = sim::defaultPreItTerms();
    std::string err;
    for (int a = 1; a < argc; ++a) {
        const std::string o = argv[a];
        if (o == "--tilt") { tilt = true; continue; }
        if (o == "--irls") { mopt.irls = true; continue; }
        if (a + 1 >= argc) return usage(o.rfind("--", 0) == 0 ? o + " needs a value" : "unexpected argument '" + o + "'");
        const std::string v = argv[++a];
        char* end = nullptr;
        if (o == "--it-grid") {
            if (!sim::parseItGridSpec(v, grid, err)) return usage(err);
        } else if (o == "--out-set") out_set = v;
        else if (o == "--base-set") base_set = v;
        else if (o == "--report") report = v;
        else if (o == "--tikhonov") {
            mopt.tikhonov = std::strtod(v.c_str(), &end);
            if (*end || v.empty() || !std::isfinite(mopt.tikhonov) || mopt.tikhonov < 0) return usage("--tikhonov must be a number >= 0, got '" + v + "'");
        } else if (o == "--pre-model") {
            popt.terms.clear();
            if (v != "none") {
                std::stringstream ss(v);
                std::string item;
                while (std::getline(ss, item, ',')) popt.terms.push_back(item);
                if (popt.terms.empty()) return usage("--pre-model wants a comma list of model terms or 'none'");
                for (const auto& t : popt.terms) {
                    double x, y;
                    if (!sim::modelBasis(t, 0, 1, 0, x, y)) return usage("--pre-model: unknown model term '" + t + "'");
                }
            }
        } else if (o == "--folds") {
            folds = static_cast<int>(std::strtol(v.c_str(), &end, 10));
            if (*end || v.empty() || folds < 2) return usage("--folds must be a whole number >= 2, got '" + v + "'");
        } else return usage("unknown option '" + o + "'");
    }
    sim::PointingRun run;
    if (!sim::readPointingRun(run_path, run, err)) return usage(err);
    std::unique_ptr<corr::CorrectionSet> base = sim::pointingBaseSet();
    if (!base_set.empty()) {
        std::ifstream f(base_set);
        if (!f) return usage("cannot read base set '" + base_set + "'");
        std::stringstream ss;
        ss << f.rdbuf();
        const std::string t = ss.str();
        corr::ParseError pe;
        if (!corr::parseCorrectionSet(t.data(), t.size(), *base, pe))
            return usage(base_set + ":" + std::to_string(pe.line) + ": " + pe.reason);
    }
    const auto raw = sim::rawErrors(run);
    sim::OtFit ot;
    if (!sim::fitOtSignature(raw, tilt, ot, err)) return usage(run_path + ": " + err);
    const auto res = sim::itResiduals(raw, ot);
    const auto pols = sim::hexpolSlices(raw);
    sim::ModelFit pre;
    std::vector<sim::PointingSample> it_in;
    if (!sim::fitPreItModel(res, popt, pre, it_in, err)) return usage(run_path + ": " + err);
    bool pre_used = false;
    for (const auto& t : pre.terms) pre_used = pre_used || t.determined;
    auto it = std::make_unique<corr::InterpolationTable>();
    sim::ShepardOptions sopt;
    if (!sim::buildIt(it_in, grid, pols, sopt, *it, err)) return usage(run_path + ": " + err);
    sim::CvResult cv;
    if (!sim::crossValidateIt(raw, tilt, grid, sopt, std::min<int>(folds, static_cast<int>(raw.size())), 1, cv, err,
                              pre_used ? popt.terms : std::vector<std::string>()))
        return usage(run_path + ": " + err);
    sim::ModelFit mf;
    if (!sim::fitModel(raw, mopt, mf, err)) return usage(run_path + ": " + err);
    // The table at the images themselves (not cross-validated): how well it fits its own nodes.
    double fit2 = 0;
    for (const auto& s : it_in) {
        double cx, ce;
        sim::itSkyCorrection(*it, s.az, s.el, s.hexpol, cx, ce);
        fit2 += (s.xi + cx) * (s.xi + cx) + (s.eta + ce) * (s.eta + ce);
    }
    std::printf("images %zu count\n", raw.size());
    std::printf("hexpol_slices %zu count\n", pols.size());
    std::printf("raw_rms_arcmin %.4f arcmin\n", sim::skyRms(raw) / kArcmin);
    std::printf("ot_amplitude_arcmin %.4f arcmin\n", ot.a / kArcmin);
    std::printf("ot_amplitude_sigma_arcmin %.4f arcmin\n", ot.s_a / kArcmin);
    std::printf("ot_phase_deg %.3f deg\n", ot.phi / kDeg);
    std::printf("ot_phase_sigma_deg %.3f deg\n", ot.s_phi / kDeg);
    std::printf("c_az_arcmin %.4f arcmin\n", ot.c_az / kArcmin);
    std::printf("c_el_arcmin %.4f arcmin\n", ot.c_el / kArcmin);
    std::printf("ot_hx_arcsec %.2f arcsec\n", ot.tilt().hx / kArcsec);
    std::printf("ot_hy_arcsec %.2f arcsec\n", ot.tilt().hy / kArcsec);
    if (tilt) {
        std::printf("tilt_amplitude_arcmin %.4f arcmin\n", ot.b / kArcmin);
        std::printf("tilt_phase_deg %.3f deg\n", ot.psi / kDeg);
    }
    // The truth a simulated run records (docs/pointing.md): printed beside the fit, never used by it.
    double eff_a = NAN, eff_phi = NAN;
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
    }
    if (std::isfinite(eff_a) && std::isfinite(eff_phi) && !acu_ot) {
        // Fitted minus injected effective collimation: amplitude, phase, and the 2-D vector difference.
        std::printf("ot_amplitude_error_arcmin %.4f arcmin\n", (ot.a - eff_a) / kArcmin);
        std::printf("ot_phase_error_deg %.3f deg\n", std::remainder(ot.phi - eff_phi, 2 * kin::kPi) / kDeg);
        std::printf("ot_vector_error_arcmin %.4f arcmin\n",
                    std::hypot(ot.a * std::cos(ot.phi) - eff_a * std::cos(eff_phi),
                               ot.a * std::sin(ot.phi) - eff_a * std::sin(eff_phi)) / kArcmin);
    }
    std::printf("ot_fit_rms_arcmin %.4f arcmin\n", ot.rms / kArcmin);
    std::printf("residual_rms_arcmin %.4f arcmin\n", sim::skyRms(res) / kArcmin);
    for (const auto& t : pre.terms) {
        if (!t.determined) continue;
        const bool hp = t.name.rfind("hp_", 0) == 0;
        const double u = hp ? kArcsec / kDeg : kArcsec;
        std::printf("pre_model_%s %.3f %s\npre_model_%s_sigma %.3f %s\n", t.name.c_str(), t.value / u,
                    hp ? "arcsec/deg" : "arcsec", t.name.c_str(), t.sigma / u, hp ? "arcsec/deg" : "arcsec");
    }
    if (pre_used) std::printf("it_input_rms_arcmin %.4f arcmin\n", sim::skyRms(it_in) / kArcmin);
    std::printf("it_fit_rms_arcmin %.4f arcmin\n", std::sqrt(fit2 / res.size()) / kArcmin);
    std::printf("it_cv_rms_arcmin %.4f arcmin\n", cv.rms / kArcmin);
    std::printf("it_cv_folds %d count\n", cv.folds);
    std::printf("model_cond %.1f ratio\n", mf.cond);
    std::printf("model_sky_rms_arcmin %.4f arcmin\n", mf.sky_rms / kArcmin);
    std::printf("model_psd_arcmin %.4f arcmin\n", mf.psd / kArcmin);
    std::printf("model_used %d count\nmodel_rejected %d count\n", mf.n_used, mf.n_rejected);
    for (const auto& t : mf.terms) {
        const bool hp = t.name.rfind("hp_", 0) == 0;
        const double u = hp ? kArcsec / kDeg : kArcsec;
        if (!t.determined) {
            std::printf("model_%s nan %s (not determined by this run)\n", t.name.c_str(), hp ? "arcsec/deg" : "arcsec");
            continue;
        }
        std::printf("model_%s %.3f %s\n", t.name.c_str(), t.value / u, hp ? "arcsec/deg" : "arcsec");
        std::printf("model_%s_sigma %.3f %s\n", t.name.c_str(), t.sigma / u, hp ? "arcsec/deg" : "arcsec");
    }
    if (!out_set.empty()) {
        std::unique_ptr<corr::CorrectionSet> set = sim::makeCorrectionSet(ot, *it, pre_used ? &pre : nullptr, "hextool pointing fit " + run_path);
        set->jack = base->jack;
        set->telescope.refraction = base->telescope.refraction;
        // The pre-IT model is applied with the IT; the full model is printed, not loaded (it overlaps the IT).
        set->defaults.enabled = base->defaults.enabled | corr::kOt | corr::kIt;
        if (pre_used) set->defaults.enabled |= corr::kModel;
        else set->defaults.enabled &= ~corr::kModel;
        const std::string text = sim::formatSet(*set);
        auto check = std::make_unique<corr::CorrectionSet>();
        corr::ParseError pe;
        if (text.empty() || !corr::parseCorrectionSet(text.data(), text.size(), *check, pe)) {
            std::fprintf(stderr, "hextool pointing: the set does not parse back (line %d: %s)\n", pe.line, pe.reason);
            return 1;
        }
        std::ofstream f(out_set);
        if (!f) return usage("cannot write '" + out_set + "'");
        f << text;
    }
    if (!report.empty()) {
        mkdir(report.c_str(), 0755);
        const std::string csv = report + "/pointing_samples.csv";
        writeSamples(csv, raw, res, cv);
        std::ofstream meta(report + "/pointing_fit.txt");
        char buf[256];
        std::snprintf(buf, sizeof buf, "ot_amplitude_arcmin %.6f\not_phase_deg %.6f\nc_az_arcmin %.6f\nc_el_arcmin %.6f\n",
                      ot.a / kArcmin, ot.phi / kDeg, ot.c_az / kArcmin, ot.c_el / kArcmin);
        meta << buf;
        meta.close();
        const std::string cmd = "/usr/bin/python3 host-sim/pointing/plot_pointing.py '" + report + "'";
        if (std::system(cmd.c_str()) != 0) {
            std::fprintf(stderr, "hextool pointing: the plot script failed (%s)\n", cmd.c_str());
            return 1;
        }
    }
    return 0;
}

int cmdPointing(int argc, char** argv) {
    if (argc < 1) return usage("needs a subcommand");
    const std::string sub = argv[0];
    if (sub == "fit") return cmdFit(argc - 1, argv + 1);
    return usage("unknown subcommand '" + sub + "'");
}

const sim::CliRegistrar kRegPointing(sim::hextoolCommands(),
                                     {"pointing", cmdPointing,
                                      "pointing fit RUN.csv [--it-grid SPEC] [--out-set FILE] [--report DIR] ...: OT signature, IT, model fit"});
}  // namespace
