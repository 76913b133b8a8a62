// Model first, IT on what is left: term selection by cross-validation, the joint OT, the combined CV and
// the noise estimate (docs/pointing.md).
#include "host-sim/pointing/pointing_model.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <random>

#include "corrections/model.hpp"
#include "kinematics/types.hpp"

namespace sim {
namespace {
Eigen::Vector3d eAz(double az) { return Eigen::Vector3d(std::cos(az), -std::sin(az), 0.0); }
Eigen::Vector3d eEl(double az, double el) {
    return Eigen::Vector3d(-std::sin(el) * std::sin(az), -std::sin(el) * std::cos(az), std::cos(el));
}
Eigen::Vector3d dirOf(double az, double el) {
    return Eigen::Vector3d(std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el));
}

corr::SkyOffset modelAt(const corr::ModelCoefficients& m, const PointingSample& s) {
    const corr::Angles a = corr::makeAngles(s.az, s.el, s.hexpol, std::sin(s.hexpol), std::cos(s.hexpol));
    return corr::modelOffset(m, a, corr::prepareModel(m, corr::Inputs()), false);
}

// Paired z of the improvement from `a` (without) to `b` (with): mean(|a_i|^2 - |b_i|^2) / its standard error.
double pairedZ(const CvResult& a, const CvResult& b) {
    const size_t n = a.errors.size();
    std::vector<double> d(n);
    for (size_t i = 0; i < n; ++i) {
        const PointingSample &x = a.errors[i], &y = b.errors[i];
        d[i] = x.xi * x.xi + x.eta * x.eta - y.xi * y.xi - y.eta * y.eta;
    }
    const double mean = std::accumulate(d.begin(), d.end(), 0.0) / n;
    double v = 0;
    for (double x : d) v += (x - mean) * (x - mean);
    const double se = std::sqrt(v / (n - 1) / n);
    return se > 0 ? mean / se : (mean > 0 ? INFINITY : 0.0);
}

bool contains(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }
}  // namespace


std::vector<std::string> baseModelTerms() { return {"ca_x", "ca_y", "ca", "ie", "an", "aw", "ia", "gc"}; }
std::vector<std::string> candidateModelTerms() { return {"npae", "gs", "tc", "ts", "ea", "ee", "hp_xi", "hp_eta"}; }

bool crossValidateModel(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms,
                        const std::vector<int>& fold, int k, CvResult& out, std::string& err) {
    const int n = static_cast<int>(raw.size());
    CvResult r;
    r.folds = k;
    r.errors = raw;
    double sum = 0;
    ModelFitOptions mo;
    mo.terms = terms;
    for (int f = 0; f < k; ++f) {
        const std::vector<PointingSample> train = trainingImages(raw, fold, f);
        ModelFit mf;
        if (!fitModel(train, mo, mf, err)) {
            err = "model CV fold " + std::to_string(f + 1) + ": " + err;
            return false;
        }
        for (int i = 0; i < n; ++i) {
            if (fold[i] != f) continue;
            const corr::SkyOffset o = modelAt(mf.coef, raw[i]);
            PointingSample& e = r.errors[i];
            e.xi = raw[i].xi + o.xi;
            e.eta = raw[i].eta + o.eta;
            sum += e.xi * e.xi + e.eta * e.eta;
            ++r.predicted;
        }
    }
    r.rms = std::sqrt(sum / r.predicted);
    out = std::move(r);
    return true;
}

bool selectModel(const std::vector<PointingSample>& raw, const SelectOptions& opt, ModelSelection& out, std::string& err) {
    const int n = static_cast<int>(raw.size());
    const int k = std::min(opt.folds, n);
    if (k < 2) { err = "term selection needs at least 2 images and 2 folds"; return false; }
    const std::vector<int> fold = cvFolds(n, k, opt.seed);
    const bool slices = hexpolSlices(raw).size() > 1;
    std::vector<std::string> cand;
    for (const auto& c : opt.candidates)
        if (slices || c.rfind("hp_", 0) != 0) cand.push_back(c);
    ModelSelection s;
    s.terms = baseModelTerms();
    if (!crossValidateModel(raw, s.terms, fold, k, s.cv, err)) return false;
    std::vector<SelectionStep> last(cand.size());
    for (size_t c = 0; c < cand.size(); ++c) last[c].term = cand[c];
    // Forward: the candidate with the lowest CV rms, while its improvement is significant.
    for (;;) {
        int best = -1;
        CvResult best_cv;
        for (size_t c = 0; c < cand.size(); ++c) {
            if (contains(s.terms, cand[c])) continue;
            std::vector<std::string> t = s.terms;
            t.push_back(cand[c]);
            CvResult cv;
            if (!crossValidateModel(raw, t, fold, k, cv, err)) return false;
            last[c].cv_without = s.cv.rms;
            last[c].cv_with = cv.rms;
            last[c].z = pairedZ(s.cv, cv);
            if (best < 0 || cv.rms < best_cv.rms) best = static_cast<int>(c), best_cv = std::move(cv);
        }
        if (best < 0 || !(last[best].z > opt.z_keep)) break;
        last[best].kept = true;
        s.terms.push_back(cand[best]);
        s.cv = std::move(best_cv);
    }
    // Backward: a term added early may be redundant once later ones are in.
    for (size_t c = 0; c < cand.size(); ++c) {
        if (!last[c].kept) continue;
        std::vector<std::string> t;
        for (const auto& x : s.terms)
            if (x != cand[c]) t.push_back(x);
        CvResult cv;
        if (!crossValidateModel(raw, t, fold, k, cv, err)) return false;
        last[c].cv_without = cv.rms;
        last[c].cv_with = s.cv.rms;
        last[c].z = pairedZ(cv, s.cv);
        if (last[c].z > opt.z_keep) continue;
        last[c].kept = false;
        s.terms = t;
        s.cv = std::move(cv);
    }
    s.steps = last;
    ModelFitOptions mo;
    mo.terms = s.terms;
    if (!fitModel(raw, mo, s.fit, err)) return false;
    out = std::move(s);
    return true;
}

JointOt jointOt(const ModelFit& f) {
    JointOt o;
    int ix = -1, iy = -1, ic = -1, ie = -1;
    for (size_t j = 0; j < f.terms.size(); ++j) {
        const std::string& t = f.terms[j].name;
        const int jj = static_cast<int>(j);
        if (t == "ca_x") ix = jj;
        if (t == "ca_y") iy = jj;
        if (t == "ca") ic = jj;
        if (t == "ie") ie = jj;
    }
    if (ix >= 0 && iy >= 0) {
        // hx = -A cos phi, hy = A sin phi (OtFit::tilt inverted).
        const double hx = f.terms[ix].value, hy = f.terms[iy].value;
        o.tilt.hx = hx;
        o.tilt.hy = hy;
        o.a = std::hypot(hx, hy);
        o.phi = std::atan2(hy, -hx);
        if (o.a > 0) {
            const Eigen::Vector2d ga(hx / o.a, hy / o.a), gp(hy / (o.a * o.a), -hx / (o.a * o.a));
            Eigen::Matrix2d c;
            c << f.cov(ix, ix), f.cov(ix, iy), f.cov(iy, ix), f.cov(iy, iy);
            o.s_a = std::sqrt(ga.dot(c * ga));
            o.s_phi = std::sqrt(gp.dot(c * gp));
        }
    }
    if (ic >= 0) o.c_az = -f.terms[ic].value, o.s_c_az = f.terms[ic].sigma;
    if (ie >= 0) o.c_el = -f.terms[ie].value, o.s_c_el = f.terms[ie].sigma;
    return o;
}

std::vector<PointingSample> modelResiduals(const std::vector<PointingSample>& raw, const corr::ModelCoefficients& m) {
    std::vector<PointingSample> out = raw;
    for (auto& x : out) {
        const corr::SkyOffset o = modelAt(m, x);
        x.xi += o.xi;
        x.eta += o.eta;
    }
    return out;
}

std::vector<ItChoice> itChoices(int slices) {
    std::vector<ItChoice> out;
    for (int shared = 0; shared <= (slices > 1 ? 1 : 0); ++shared) {
        const char* where = shared ? "_shared" : "";
        ItChoice c;
        c.shared = shared != 0;
        c.name = std::string("renka") + where;
        out.push_back(c);
        for (int nc : {30, 60}) {
            c.shepard.smooth = true;
            c.shepard.nc = nc;
            c.name = "smooth" + std::to_string(nc) + where;
            out.push_back(c);
        }
    }
    return out;
}

bool crossValidateCombined(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms,
                           const ItGridSpec& grid, const ItChoice& it, const std::vector<int>& fold, int k,
                           CvResult& out, std::string& err) {
    const int n = static_cast<int>(raw.size());
    const std::vector<double> pols = hexpolSlices(raw);
    auto table = std::make_unique<corr::InterpolationTable>();
    CvResult r;
    r.folds = k;
    r.errors = raw;
    double sum = 0;
    ModelFitOptions mo;
    mo.terms = terms;
    for (int f = 0; f < k; ++f) {
        const std::vector<PointingSample> train = trainingImages(raw, fold, f);
        ModelFit mf;
        if (!fitModel(train, mo, mf, err) ||
            !buildIt(modelResiduals(train, mf.coef), grid, pols, it.shepard, *table, err, it.shared)) {
            err = "combined CV (" + it.name + ") fold " + std::to_string(f + 1) + ": " + err;
            return false;
        }
        for (int i = 0; i < n; ++i) {
            if (fold[i] != f) continue;
            const corr::SkyOffset o = modelAt(mf.coef, raw[i]);
            double cx, ce;
            itSkyCorrection(*table, raw[i].az, raw[i].el, raw[i].hexpol, cx, ce);
            PointingSample& e = r.errors[i];
            e.xi = raw[i].xi + o.xi + cx;
            e.eta = raw[i].eta + o.eta + ce;
            sum += e.xi * e.xi + e.eta * e.eta;
            ++r.predicted;
        }
    }
    r.rms = std::sqrt(sum / r.predicted);
    out = std::move(r);
    return true;
}

double estimateNoise(const std::vector<PointingSample>& res, int neighbours) {
    const int n = static_cast<int>(res.size());
    double num = 0, den = 0;
    std::vector<std::pair<double, int>> d;
    for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p = dirOf(res[i].az, res[i].el), e1 = eAz(res[i].az), e2 = eEl(res[i].az, res[i].el);
        d.clear();
        for (int j = 0; j < n; ++j) {
            if (j == i || std::fabs(res[j].hexpol - res[i].hexpol) > kHexpolZeroTol) continue;
            const Eigen::Vector3d q = dirOf(res[j].az, res[j].el);
            d.emplace_back(std::atan2(p.cross(q).norm(), p.dot(q)), j);
        }
        const int m = std::min<int>(neighbours, static_cast<int>(d.size()));
        if (m < 4) continue;
        std::partial_sort(d.begin(), d.begin() + m, d.end());
        Eigen::MatrixXd X(m, 3), Y(m, 3);
        for (int r = 0; r < m; ++r) {
            const PointingSample& s = res[d[r].second];
            const Eigen::Vector3d q = dirOf(s.az, s.el);
            X.row(r) << 1.0, q.dot(e1), q.dot(e2);
            Y.row(r) = (s.xi * eAz(s.az) + s.eta * eEl(s.az, s.el)).transpose();
        }
        const Eigen::Matrix3d XtX = X.transpose() * X;
        if (std::fabs(XtX.determinant()) < 1e-18) continue;
        const Eigen::Matrix3d inv = XtX.inverse();
        const Eigen::Vector3d pred = (inv * X.transpose() * Y).row(0).transpose();
        const Eigen::Vector3d v = res[i].xi * e1 + res[i].eta * e2 - pred;
        const double ex = v.dot(e1), ey = v.dot(e2);  // the on-sky part
        num += ex * ex + ey * ey;
        den += 1.0 + inv(0, 0);
    }
    return den > 0 ? std::sqrt(num / den) : NAN;
}

}  // namespace sim
