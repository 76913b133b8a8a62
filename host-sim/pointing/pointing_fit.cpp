// Pointing-run analysis: OT signature, eq. (3) residuals, the IT by cubic Shepard, cross-validation,
// the model fit and the correction set (docs/pointing.md).
#include "host-sim/pointing/pointing_fit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>

#include "corrections/model.hpp"
#include "kinematics/types.hpp"

namespace sim {
namespace {
using kin::kArcsec;
using kin::kDeg;
using kin::kPi;

Eigen::Vector3d eAz(double az) { return Eigen::Vector3d(std::cos(az), -std::sin(az), 0.0); }
Eigen::Vector3d eEl(double az, double el) {
    return Eigen::Vector3d(-std::sin(el) * std::sin(az), -std::sin(el) * std::cos(az), std::cos(el));
}

double condition(const Eigen::MatrixXd& A) {
    Eigen::MatrixXd B = A;
    for (int j = 0; j < B.cols(); ++j) {
        const double n = B.col(j).norm();
        if (n > 0) B.col(j) /= n;
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(B);
    const auto& s = svd.singularValues();
    return s(s.size() - 1) > 0 ? s(0) / s(s.size() - 1) : INFINITY;
}

struct TermRef {
    const char* name;
    double corr::ModelCoefficients::*member;
};
constexpr TermRef kTerms[] = {
    {"ca", &corr::ModelCoefficients::ca},     {"ie", &corr::ModelCoefficients::ie},
    {"ia", &corr::ModelCoefficients::ia},     {"an", &corr::ModelCoefficients::an},
    {"aw", &corr::ModelCoefficients::aw},     {"ca_x", &corr::ModelCoefficients::ca_x},
    {"ca_y", &corr::ModelCoefficients::ca_y}, {"npae", &corr::ModelCoefficients::npae},
    {"gc", &corr::ModelCoefficients::gc},     {"gs", &corr::ModelCoefficients::gs},
    {"tc", &corr::ModelCoefficients::tc},     {"ts", &corr::ModelCoefficients::ts},
    {"hp_xi", &corr::ModelCoefficients::hp_xi}, {"hp_eta", &corr::ModelCoefficients::hp_eta},
    {"ea", &corr::ModelCoefficients::ea},     {"ee", &corr::ModelCoefficients::ee},
};
const TermRef* findTerm(const std::string& name) {
    for (const TermRef& t : kTerms)
        if (name == t.name) return &t;
    return nullptr;
}
}  // namespace

std::vector<PointingSample> rawErrors(const PointingRun& run) {
    std::vector<PointingSample> out;
    out.reserve(run.rows.size());
    for (size_t i = 0; i < run.rows.size(); ++i) {
        const PointingRow& r = run.rows[i];
        PointingSample s;
        s.az = r.az_deg * kDeg;
        s.el = r.el_deg * kDeg;
        s.hexpol = r.hexpol_deg * kDeg;
        const double beta = s.az + s.hexpol + run.gamma_deg * kDeg;
        const double dx = r.dx_arcsec * kArcsec, dy = r.dy_arcsec * kArcsec;
        s.xi = std::cos(beta) * dx + std::sin(beta) * dy;
        s.eta = -std::sin(beta) * dx + std::cos(beta) * dy;
        s.row = static_cast<int>(i);
        out.push_back(s);
    }
    return out;
}

void skyToCcd(double xi, double eta, double az, double hexpol, double gamma, double& dx, double& dy) {
    const double beta = az + hexpol + gamma;
    dx = std::cos(beta) * xi - std::sin(beta) * eta;
    dy = std::sin(beta) * xi + std::cos(beta) * eta;
}

corr::OtTilt OtFit::tilt() const {
    corr::OtTilt t;
    t.hx = -a * std::cos(phi);
    t.hy = a * std::sin(phi);
    return t;
}

bool fitOtSignature(const std::vector<PointingSample>& all, bool with_tilt, OtFit& out, std::string& err) {
    std::vector<const PointingSample*> s;
    for (const auto& x : all)
        if (std::fabs(x.hexpol) <= kHexpolZeroTol) s.push_back(&x);
    const int p = with_tilt ? 6 : 4, n = static_cast<int>(s.size());
    if (2 * n < p + 4) {
        err = "the OT fit needs at least " + std::to_string((p + 5) / 2) + " images at hexpol 0, got " + std::to_string(n);
        return false;
    }
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2 * n, p);
    Eigen::VectorXd y(2 * n);
    for (int i = 0; i < n; ++i) {
        const double a = s[i]->az + s[i]->hexpol, ca = std::cos(a), sa = std::sin(a), se = std::sin(s[i]->el);
        J(2 * i, 0) = 1; J(2 * i, 2) = ca; J(2 * i, 3) = -sa;
        J(2 * i + 1, 1) = 1; J(2 * i + 1, 2) = -sa; J(2 * i + 1, 3) = -ca;
        if (with_tilt) {
            const double c0 = std::cos(s[i]->az), s0 = std::sin(s[i]->az);
            J(2 * i, 4) = c0 * se; J(2 * i, 5) = -s0 * se;
            J(2 * i + 1, 4) = -s0; J(2 * i + 1, 5) = -c0;
        }
        y(2 * i) = s[i]->xi;
        y(2 * i + 1) = s[i]->eta;
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto& sv = svd.singularValues();
    if (sv(p - 1) < 1e-9 * sv(0)) {
        err = "the OT fit is singular: the hexpol-0 images do not cover enough azimuths";
        return false;
    }
    const Eigen::VectorXd x = svd.solve(y);
    const Eigen::VectorXd r = y - J * x;
    const double s2 = r.squaredNorm() / (2 * n - p);
    const Eigen::MatrixXd cov = s2 * (J.transpose() * J).inverse();
    OtFit f;
    f.with_tilt = with_tilt;
    f.n = n;
    f.c_az = x(0); f.c_el = x(1);
    f.s_c_az = std::sqrt(cov(0, 0)); f.s_c_el = std::sqrt(cov(1, 1));
    auto polar = [&](int i, double& amp, double& ph, double& s_amp, double& s_ph) {
        const double a = x(i), b = x(i + 1);
        amp = std::hypot(a, b);
        ph = std::atan2(b, a);
        if (amp > 0) {
            Eigen::Vector2d ga(a / amp, b / amp), gp(-b / (amp * amp), a / (amp * amp));
            Eigen::Matrix2d c = cov.block<2, 2>(i, i);
            s_amp = std::sqrt(ga.dot(c * ga));
            s_ph = std::sqrt(gp.dot(c * gp));
        }
    };
    polar(2, f.a, f.phi, f.s_a, f.s_phi);
    if (with_tilt) polar(4, f.b, f.psi, f.s_b, f.s_psi);
    f.rms = std::sqrt(r.squaredNorm() / n);
    f.cond = condition(J);
    out = f;
    return true;
}

void otSignature(const OtFit& f, double az, double hexpol, double& xi, double& eta) {
    const double a = az + hexpol + f.phi;
    xi = f.c_az + f.a * std::cos(a);
    eta = f.c_el + f.a * std::cos(a + kPi / 2);
}

std::vector<PointingSample> itResiduals(const std::vector<PointingSample>& s, const OtFit& f) {
    std::vector<PointingSample> out = s;
    for (auto& x : out) {
        double xi, eta;
        otSignature(f, x.az, x.hexpol, xi, eta);
        x.xi += -xi + f.c_az;
        x.eta += -eta + f.c_el;
    }
    return out;
}

double skyRms(const std::vector<PointingSample>& s) {
    if (s.empty()) return 0;
    double sum = 0;
    for (const auto& x : s) sum += x.xi * x.xi + x.eta * x.eta;
    return std::sqrt(sum / s.size());
}

bool parseItGridSpec(const std::string& spec, ItGridSpec& out, std::string& err) {
    double v[4];
    char tail = 0;
    if (std::sscanf(spec.c_str(), "%lf,%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &v[3], &tail) != 4) {
        err = "--it-grid wants AZSTEP,ELMIN,ELMAX,ELSTEP in deg, got '" + spec + "'";
        return false;
    }
    for (double x : v)
        if (!std::isfinite(x)) { err = "--it-grid has a non-finite value"; return false; }
    const double naz = 360.0 / v[0];
    if (v[0] <= 0 || std::fabs(naz - std::round(naz)) > 1e-9 || std::round(naz) > corr::kItMaxAz || std::round(naz) < 4) {
        err = "--it-grid AZSTEP must divide 360 deg into 4.." + std::to_string(corr::kItMaxAz) + " steps";
        return false;
    }
    if (!(v[1] >= 0 && v[2] <= 90 && v[1] < v[2])) { err = "--it-grid needs 0 <= ELMIN < ELMAX <= 90"; return false; }
    const double nel = (v[2] - v[1]) / v[3];
    if (v[3] <= 0 || std::fabs(nel - std::round(nel)) > 1e-9 || std::round(nel) + 1 > corr::kItMaxEl) {
        err = "--it-grid ELSTEP must divide ELMAX - ELMIN into at most " + std::to_string(corr::kItMaxEl - 1) + " steps";
        return false;
    }
    out = ItGridSpec{v[0], v[1], v[2], v[3]};
    return true;
}

std::vector<double> hexpolSlices(const std::vector<PointingSample>& s) {
    std::vector<double> p;
    for (const auto& x : s) p.push_back(x.hexpol);
    std::sort(p.begin(), p.end());
    std::vector<double> out;
    for (double v : p)
        if (out.empty() || v - out.back() > kHexpolZeroTol) out.push_back(v);
    return out;
}

namespace {
// The images of one slice (or all of them, `shared`) as Shepard nodes: the correction vector (true minus
// mount) at each direction; images within kMergeTol of each other (a star seen at several hexpols) merge
// into one node with the mean vector.
constexpr double kMergeTol = 1e-4;  // rad, 21"
void sliceNodes(const std::vector<PointingSample>& residuals, double pol, bool shared, std::vector<double>& az,
                std::vector<double>& el, Eigen::MatrixXd& f) {
    std::vector<Eigen::Vector3d> dir, v;
    std::vector<int> count;
    for (const auto& x : residuals) {
        if (!shared && std::fabs(x.hexpol - pol) > kHexpolZeroTol) continue;
        const Eigen::Vector3d p(std::cos(x.el) * std::sin(x.az), std::cos(x.el) * std::cos(x.az), std::sin(x.el));
        const Eigen::Vector3d c = -(x.xi * eAz(x.az) + x.eta * eEl(x.az, x.el));
        size_t j = 0;
        if (shared)
            while (j < dir.size() && (dir[j] - p).norm() > kMergeTol) ++j;
        else
            j = dir.size();
        if (j == dir.size()) {
            dir.push_back(p);
            v.push_back(c);
            count.push_back(1);
            az.push_back(x.az);
            el.push_back(x.el);
        } else {
            v[j] += c;
            ++count[j];
        }
    }
    f.resize(static_cast<Eigen::Index>(v.size()), 3);
    for (size_t i = 0; i < v.size(); ++i) f.row(static_cast<Eigen::Index>(i)) = (v[i] / count[i]).transpose();
}
}  // namespace

bool buildIt(const std::vector<PointingSample>& residuals, const ItGridSpec& grid, const std::vector<double>& pols,
             const ShepardOptions& opt, corr::InterpolationTable& t, std::string& err, bool shared) {
    const int n_az = static_cast<int>(std::lround(360.0 / grid.az_step_deg));
    const int n_el = static_cast<int>(std::lround((grid.el_max_deg - grid.el_min_deg) / grid.el_step_deg)) + 1;
    const int n_pol = static_cast<int>(pols.size());
    if (n_pol < 1 || n_pol > corr::kItMaxPol) {
        err = "the run has " + std::to_string(n_pol) + " hexpol slices; the IT holds 1.." + std::to_string(corr::kItMaxPol);
        return false;
    }
    corr::InterpolationTable out;
    out.n_az = n_az;
    out.n_el = n_el;
    out.n_pol = n_pol;
    for (int i = 0; i < n_az; ++i) out.az[i] = i * grid.az_step_deg * kDeg;
    for (int i = 0; i < n_el; ++i) out.el[i] = (grid.el_min_deg + i * grid.el_step_deg) * kDeg;
    for (int i = 0; i < n_pol; ++i) out.pol[i] = pols[i];
    CubicShepard sh;
    for (int ip = 0; ip < n_pol; ++ip) {
        if (!shared || ip == 0) {
            std::vector<double> az, el;
            Eigen::MatrixXd f;
            sliceNodes(residuals, pols[ip], shared, az, el, f);
            char what[64];
            std::snprintf(what, sizeof what, shared ? "all slices: " : "hexpol %g deg slice: ", pols[ip] / kDeg);
            if (!sh.buildSky(az, el, f, opt, err)) {
                err = what + err;
                return false;
            }
        }
        for (int ie = 0; ie < n_el; ++ie) {
            const double e = out.el[ie];
            for (int ia = 0; ia < n_az; ++ia) {
                const double a = out.az[ia];
                const Eigen::Vector3d c = sh.eval(a, e);
                const double xi = c.dot(eAz(a)), eta = c.dot(eEl(a, e));
                double daz;
                if (e <= corr::kSecLimitEl) {
                    daz = xi / std::cos(e);
                } else {
                    // The table is linear in El but dAz = xi sec El is not: choose the top node so the
                    // interpolation is exact halfway to the node below (or clamp when there is none).
                    const double below = ie > 0 ? out.el[ie - 1] : corr::kSecLimitEl;
                    daz = ie > 0 ? 2 * xi / std::cos(0.5 * (below + e)) - xi / std::cos(below) : xi / std::cos(below);
                }
                out.daz[corr::InterpolationTable::index(ia, ie, ip)] = daz;
                out.del[corr::InterpolationTable::index(ia, ie, ip)] = eta;
            }
        }
    }
    t = out;
    return true;
}

void itSkyCorrection(const corr::InterpolationTable& t, double az, double el, double hexpol, double& xi, double& eta) {
    const corr::ItSample s = corr::interpolate(t, az, el, hexpol);
    xi = s.daz * std::cos(el);
    eta = s.del;
}

std::vector<int> cvFolds(int n, int k, unsigned seed) {
    std::vector<int> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::mt19937 rng(seed);
    std::shuffle(idx.begin(), idx.end(), rng);
    std::vector<int> fold(n);
    for (int i = 0; i < n; ++i) fold[idx[i]] = i % k;
    return fold;
}

std::vector<PointingSample> trainingImages(const std::vector<PointingSample>& raw, const std::vector<int>& fold, int f) {
    std::vector<PointingSample> train;
    for (std::size_t i = 0; i < raw.size(); ++i)
        if (fold[i] != f) train.push_back(raw[i]);
    return train;
}

bool crossValidateIt(const std::vector<PointingSample>& raw, bool with_tilt, const ItGridSpec& grid,
                     const ShepardOptions& opt, int k, unsigned seed, CvResult& out, std::string& err,
                     const std::vector<std::string>& pre_terms) {
    const int n = static_cast<int>(raw.size());
    if (k < 2 || k > n) { err = "cross-validation needs 2 <= k <= images"; return false; }
    const std::vector<int> fold = cvFolds(n, k, seed);
    const std::vector<double> pols = hexpolSlices(raw);
    auto table = std::make_unique<corr::InterpolationTable>();
    CvResult r;
    r.folds = k;
    r.errors.resize(n);
    double sum = 0;
    for (int f = 0; f < k; ++f) {
        const std::vector<PointingSample> train = trainingImages(raw, fold, f);
        OtFit ot;
        ModelFit pre;
        ModelFitOptions popt;
        popt.terms = pre_terms;
        std::vector<PointingSample> adjusted;
        if (!fitOtSignature(train, with_tilt, ot, err) || !fitPreItModel(itResiduals(train, ot), popt, pre, adjusted, err) ||
            !buildIt(adjusted, grid, pols, opt, *table, err)) {
            err = "fold " + std::to_string(f + 1) + ": " + err;
            return false;
        }
        for (int i = 0; i < n; ++i) {
            if (fold[i] != f) continue;
            const PointingSample& s = raw[i];
            double sx, se, cx, ce;
            otSignature(ot, s.az, s.hexpol, sx, se);
            itSkyCorrection(*table, s.az, s.el, s.hexpol, cx, ce);
            if (!pre_terms.empty()) {
                const corr::Angles a = corr::makeAngles(s.az, s.el, s.hexpol, std::sin(s.hexpol), std::cos(s.hexpol));
                const corr::SkyOffset o = corr::modelOffset(pre.coef, a, corr::prepareModel(pre.coef, corr::Inputs()));
                cx += o.xi;
                ce += o.eta;
            }
            PointingSample e = s;
            e.xi = s.xi - (sx - ot.c_az - cx);
            e.eta = s.eta - (se - ot.c_el - ce);
            r.errors[i] = e;
            sum += e.xi * e.xi + e.eta * e.eta;
            ++r.predicted;
        }
    }
    r.rms = std::sqrt(sum / r.predicted);
    out = std::move(r);
    return true;
}

bool modelBasis(const std::string& term, double az, double el, double hexpol, double& xi, double& eta) {
    const TermRef* t = findTerm(term);
    if (!t) return false;
    corr::ModelCoefficients m;
    m.*(t->member) = 1.0;
    const corr::Angles a = corr::makeAngles(az, el, hexpol, std::sin(hexpol), std::cos(hexpol));
    const corr::SkyOffset o = corr::modelOffset(m, a, corr::prepareModel(m, corr::Inputs()));
    xi = o.xi;
    eta = o.eta;
    return true;
}

namespace {
// The model fit's stages: design matrix, the columns the data can see, the (weighted) solve, the figures.
void modelDesign(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms, Eigen::MatrixXd& J,
                 Eigen::VectorXd& y) {
    const int n = static_cast<int>(raw.size()), p0 = static_cast<int>(terms.size());
    J.resize(2 * n, p0);
    y.resize(2 * n);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < p0; ++j) modelBasis(terms[j], raw[i].az, raw[i].el, raw[i].hexpol, J(2 * i, j), J(2 * i + 1, j));
        y(2 * i) = -raw[i].xi;  // model terms are "true minus mount"
        y(2 * i + 1) = -raw[i].eta;
    }
}

// Terms the data cannot see (a zero column, e.g. hexpol terms in a hexpol-0 run, whose hexpol is 0 only to
// the servo's 1e-6 deg) are left out: relative to the largest column, and absolutely below an rms of
// kHexpolZeroTol (the bases are rad per rad, so a column that small is "hexpol 0").
std::vector<int> visibleColumns(const Eigen::MatrixXd& J) {
    std::vector<int> cols;
    double maxnorm = 0;
    for (int j = 0; j < J.cols(); ++j) maxnorm = std::max(maxnorm, J.col(j).norm());
    const double floor = kHexpolZeroTol * std::sqrt(static_cast<double>(J.rows()));
    for (int j = 0; j < J.cols(); ++j)
        if (J.col(j).norm() > std::max(1e-4 * maxnorm, floor)) cols.push_back(j);
    return cols;
}

ModelFit undeterminedFit(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms) {
    ModelFit f;
    for (const auto& t : terms) {
        TermEstimate te;
        te.name = t;
        te.determined = false;
        f.terms.push_back(te);
    }
    f.weights.assign(raw.size(), 1.0);
    f.cov = Eigen::MatrixXd::Zero(terms.size(), terms.size());
    f.n_used = static_cast<int>(raw.size());
    f.sky_rms = f.psd = skyRms(raw);
    return f;
}

struct WeightedSolve {
    Eigen::VectorXd xs, sv;  // normalised coefficients, singular values
    Eigen::MatrixXd V;
    std::vector<double> w;   // per image
};
// Tikhonov-regularised SVD solve; with IRLS, Tukey-biweight weights iterated to convergence.
WeightedSolve solveWeighted(const Eigen::MatrixXd& A, const Eigen::VectorXd& y, const ModelFitOptions& opt) {
    const int n = static_cast<int>(A.rows() / 2), p = static_cast<int>(A.cols());
    WeightedSolve s;
    s.w.assign(n, 1.0);
    const double lam2 = opt.tikhonov * opt.tikhonov;
    const int iters = opt.irls ? std::max(1, opt.irls_iterations) : 1;
    for (int it = 0; it < iters; ++it) {
        Eigen::MatrixXd Aw = A;
        Eigen::VectorXd yw = y;
        for (int i = 0; i < n; ++i) {
            const double sw = std::sqrt(s.w[i]);
            Aw.row(2 * i) *= sw; Aw.row(2 * i + 1) *= sw;
            yw(2 * i) *= sw; yw(2 * i + 1) *= sw;
        }
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(Aw, Eigen::ComputeThinU | Eigen::ComputeThinV);
        s.sv = svd.singularValues();
        s.V = svd.matrixV();
        const Eigen::VectorXd uty = svd.matrixU().transpose() * yw;
        Eigen::VectorXd g(p);
        for (int j = 0; j < p; ++j) g(j) = s.sv(j) / (s.sv(j) * s.sv(j) + lam2 + (lam2 == 0 && s.sv(j) < 1e-12 * s.sv(0) ? INFINITY : 0));
        s.xs = s.V * g.cwiseProduct(uty);
        if (!opt.irls) break;
        const Eigen::VectorXd r = y - A * s.xs;
        std::vector<double> rn(n);
        for (int i = 0; i < n; ++i) rn[i] = std::hypot(r(2 * i), r(2 * i + 1));
        std::vector<double> sorted = rn;
        std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
        const double sigma = sorted[n / 2] / 1.1774;  // Rayleigh median of a 2-D Gaussian error
        double change = 0;
        for (int i = 0; i < n; ++i) {
            const double u = sigma > 0 ? rn[i] / (4.685 * sigma) : 0.0;
            const double wn = u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
            change = std::max(change, std::fabs(wn - s.w[i]));
            s.w[i] = wn;
        }
        if (change < 1e-6) break;
    }
    return s;
}
}  // namespace

bool fitModel(const std::vector<PointingSample>& raw, const ModelFitOptions& opt, ModelFit& out, std::string& err) {
    const int n = static_cast<int>(raw.size());
    const int p0 = static_cast<int>(opt.terms.size());
    if (p0 == 0) { err = "no model terms"; return false; }
    for (const auto& t : opt.terms)
        if (!findTerm(t)) { err = "unknown or unfittable model term '" + t + "'"; return false; }
    if (!(opt.tikhonov >= 0) || !std::isfinite(opt.tikhonov)) { err = "tikhonov must be >= 0"; return false; }
    Eigen::MatrixXd J;
    Eigen::VectorXd y;
    modelDesign(raw, opt.terms, J, y);
    const std::vector<int> cols = visibleColumns(J);
    const int p = static_cast<int>(cols.size());
    if (p == 0) {  // nothing the data can see: every term undetermined, the model is zero
        out = undeterminedFit(raw, opt.terms);
        return true;
    }
    if (2 * n <= p) { err = "the model fit needs more than " + std::to_string(p) + " equations"; return false; }
    Eigen::MatrixXd A(2 * n, p);
    Eigen::VectorXd D(p);
    for (int j = 0; j < p; ++j) {
        D(j) = J.col(cols[j]).norm();
        A.col(j) = J.col(cols[j]) / D(j);
    }
    const WeightedSolve ws = solveWeighted(A, y, opt);
    const std::vector<double>& w = ws.w;
    const Eigen::VectorXd &xs = ws.xs, &sv = ws.sv;
    const double lam2 = opt.tikhonov * opt.tikhonov;
    ModelFit f;
    f.weights = w;
    double wsum = 0, sum2 = 0, rss = 0;
    const Eigen::VectorXd r = y - A * xs;
    for (int i = 0; i < n; ++i) {
        const double r2 = r(2 * i) * r(2 * i) + r(2 * i + 1) * r(2 * i + 1);
        rss += w[i] * r2;
        if (w[i] <= 0) { ++f.n_rejected; continue; }
        ++f.n_used;
        wsum += w[i];
        sum2 += r2;
    }
    f.sky_rms = std::sqrt(sum2 / f.n_used);
    f.psd = f.n_used > p / 2.0 ? std::sqrt(rss / wsum * f.n_used / (f.n_used - p / 2.0)) : INFINITY;
    f.cond = sv(p - 1) > 0 ? sv(0) / sv(p - 1) : INFINITY;
    const double s2 = 2 * wsum > p ? rss / (2 * wsum - p) : INFINITY;
    Eigen::VectorXd h(p);
    for (int j = 0; j < p; ++j) h(j) = sv(j) > 1e-12 * sv(0) ? sv(j) / (sv(j) * sv(j) + lam2) : 0.0;
    const Eigen::MatrixXd cov = s2 * ws.V * h.cwiseProduct(h).asDiagonal() * ws.V.transpose();
    f.cov = Eigen::MatrixXd::Zero(p0, p0);
    for (int a = 0; a < p; ++a)
        for (int b = 0; b < p; ++b) f.cov(cols[a], cols[b]) = cov(a, b) / (D(a) * D(b));
    for (int j = 0; j < p0; ++j) {
        TermEstimate te;
        te.name = opt.terms[j];
        auto at = std::find(cols.begin(), cols.end(), j);
        if (at == cols.end()) {
            te.determined = false;
        } else {
            const int c = static_cast<int>(at - cols.begin());
            te.value = xs(c) / D(c);
            te.sigma = std::sqrt(cov(c, c)) / D(c);
            f.coef.*(findTerm(te.name)->member) = te.value;
        }
        f.terms.push_back(te);
    }
    out = std::move(f);
    return true;
}

bool fitPreItModel(const std::vector<PointingSample>& residuals, const ModelFitOptions& opt, ModelFit& fit,
                   std::vector<PointingSample>& adjusted, std::string& err) {
    ModelFit f;
    std::vector<PointingSample> out = residuals;
    if (!opt.terms.empty()) {
        if (!fitModel(residuals, opt, f, err)) {
            err = "pre-IT model: " + err;
            return false;
        }
        // The model is "true minus mount" and cancels the residual: the IT gets residual + model.
        for (auto& x : out) {
            const corr::Angles a = corr::makeAngles(x.az, x.el, x.hexpol, std::sin(x.hexpol), std::cos(x.hexpol));
            const corr::SkyOffset o = corr::modelOffset(f.coef, a, corr::prepareModel(f.coef, corr::Inputs()));
            x.xi += o.xi;
            x.eta += o.eta;
        }
    }
    fit = std::move(f);
    adjusted = std::move(out);
    return true;
}

std::unique_ptr<corr::CorrectionSet> makeCorrectionSet(const OtFit& ot, const corr::InterpolationTable& it,
                                                       const ModelFit* model, const std::string& label) {
    auto s = std::make_unique<corr::CorrectionSet>();
    std::snprintf(s->label, sizeof s->label, "%s", label.c_str());
    s->defaults.mode = corr::Mode::Optical;
    s->defaults.enabled = corr::kOt | corr::kIt;
    s->telescope.ot = ot.tilt();
    s->telescope.it = it;
    if (model) {
        s->telescope.model = model->coef;
        s->defaults.enabled |= corr::kModel;
    }
    return s;
}

std::string formatSet(const corr::CorrectionSet& s) {
    std::vector<char> buf(4u << 20);
    const std::size_t n = corr::formatCorrectionSet(s, buf.data(), buf.size());
    return std::string(buf.data(), n);
}

}  // namespace sim
