// Cubic Shepard interpolation (Renka 1999, CSHEP2D), planar and on the sky.
#include "host-sim/pointing/pointing_shepard.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace sim {
namespace {
// Monomials of the nodal cubic in scaled local coordinates (s, t), without the constant (Q_k(x_k) = f_k).
inline void cubicRow(double s, double t, double* r) {
    r[0] = s; r[1] = t;
    r[2] = s * s; r[3] = s * t; r[4] = t * t;
    r[5] = s * s * s; r[6] = s * s * t; r[7] = s * t * t; r[8] = t * t * t;
}
constexpr int kTerms = 9;
constexpr double kMaxSkyRadius = 80.0 * 3.14159265358979323846 / 180.0;  // keeps the tangent plane valid
}  // namespace

Eigen::Vector3d CubicShepard::point(double a, double b) const {
    if (!m_sky) return Eigen::Vector3d(a, b, 0.0);
    return Eigen::Vector3d(std::cos(b) * std::sin(a), std::cos(b) * std::cos(a), std::sin(b));
}

double CubicShepard::distance(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
    if (!m_sky) return (p - q).norm();
    return std::atan2(p.cross(q).norm(), p.dot(q));
}

void CubicShepard::local(int k, const Eigen::Vector3d& pk, const Eigen::Vector3d& q, double& s, double& t) const {
    if (!m_sky) {
        s = q.x() - pk.x();
        t = q.y() - pk.y();
    } else {
        s = q.dot(m_e1[k]);
        t = q.dot(m_e2[k]);
    }
}

bool CubicShepard::buildPlanar(const std::vector<double>& x, const std::vector<double>& y, const Eigen::MatrixXd& f,
                               const ShepardOptions& opt, std::string& err) {
    if (x.size() != y.size()) { err = "x and y differ in length"; return false; }
    std::vector<Eigen::Vector3d> pos(x.size());
    for (size_t i = 0; i < x.size(); ++i) pos[i] = Eigen::Vector3d(x[i], y[i], 0.0);
    const bool keep = m_sky;
    m_sky = false;
    if (build(pos, f, opt, err)) return true;
    m_sky = keep;
    return false;
}

bool CubicShepard::buildSky(const std::vector<double>& az, const std::vector<double>& el, const Eigen::MatrixXd& f,
                            const ShepardOptions& opt, std::string& err) {
    if (az.size() != el.size()) { err = "az and el differ in length"; return false; }
    const bool keep = m_sky;
    std::vector<Eigen::Vector3d> pos(az.size());
    for (size_t i = 0; i < az.size(); ++i)
        pos[i] = Eigen::Vector3d(std::cos(el[i]) * std::sin(az[i]), std::cos(el[i]) * std::cos(az[i]), std::sin(el[i]));
    std::vector<Eigen::Vector3d> e1(pos.size()), e2(pos.size());
    for (size_t i = 0; i < pos.size(); ++i) {
        // Any orthonormal tangent basis does: the weighted cubic fit is invariant under its rotation.
        Eigen::Vector3d ref = std::fabs(pos[i].z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
        e1[i] = ref.cross(pos[i]).normalized();
        e2[i] = pos[i].cross(e1[i]);
    }
    std::vector<Eigen::Vector3d> keep_e1 = m_e1, keep_e2 = m_e2;
    m_e1 = e1;
    m_e2 = e2;
    m_sky = true;
    if (!build(pos, f, opt, err)) {
        m_e1 = keep_e1;
        m_e2 = keep_e2;
        m_sky = keep;
        return false;
    }
    return true;
}

bool CubicShepard::build(const std::vector<Eigen::Vector3d>& pos, const Eigen::MatrixXd& f, const ShepardOptions& opt,
                         std::string& err) {
    const int n = static_cast<int>(pos.size());
    if (f.rows() != n) { err = "values and nodes differ in number"; return false; }
    if (f.cols() < 1) { err = "no value columns"; return false; }
    if (opt.nc < kTerms || opt.nw < 1) { err = "nc must be at least 9 and nw at least 1"; return false; }
    if (n < 10) { err = "at least 10 nodes are needed, got " + std::to_string(n); return false; }
    if (!f.allFinite()) { err = "a node value is not finite"; return false; }
    const int nc = std::min(opt.nc, n - 1), nw = std::min(opt.nw, n - 1);
    std::vector<Eigen::MatrixXd> coef(n);
    std::vector<double> rc(n), rw(n);
    std::vector<double> d(n);
    std::vector<int> order(n);
    Eigen::MatrixXd fs = f;  // the nodal values: f, or the smoother's fitted constants
    for (int k = 0; k < n; ++k) {
        for (int i = 0; i < n; ++i) d[i] = distance(pos[k], pos[i]);
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(), [&](int a, int b) { return d[a] < d[b] || (d[a] == d[b] && a < b); });
        if (order[0] != k || d[order[1]] <= 0.0) {
            err = "nodes " + std::to_string(std::min(k, order[1]) + 1) + " and " +
                  std::to_string(std::max(k, order[1]) + 1) + " coincide";
            return false;
        }
        // Radii: just beyond the nc-th (nw-th) neighbour, so that every one of them has a positive weight
        // (Renka takes the next node's distance; with fewer nodes, 10 % beyond the last).
        auto radius = [&](int m) { return m + 1 < n ? std::max(d[order[m + 1]], 1.0001 * d[order[m]]) : 1.1 * d[order[m]]; };
        rc[k] = radius(nc);
        rw[k] = radius(nw);
        if (m_sky) rw[k] = std::min(rw[k], kMaxSkyRadius), rc[k] = std::min(rc[k], kMaxSkyRadius);
        // Smoothing: one more column (the constant) and the node itself as a row.
        const int cols = opt.smooth ? kTerms + 1 : kTerms, c0 = opt.smooth ? 1 : 0;
        Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nc + 1, cols), B(nc + 1, f.cols());
        int rows = 0;
        for (int j = opt.smooth ? 0 : 1; j <= nc; ++j) {
            const int i = order[j];
            if (d[i] >= rc[k]) continue;
            const double u = d[i] / rc[k];
            // Row weight (squared in the normal equations): Renka's, or a bounded one for the smoother.
            const double w = opt.smooth ? (1 - u * u) * (1 - u * u) : (rc[k] - d[i]) / (rc[k] * d[i]);
            double s, t, r[kTerms];
            local(k, pos[k], pos[i], s, t);
            cubicRow(s / rc[k], t / rc[k], r);
            if (opt.smooth) A(rows, 0) = w;
            for (int c = 0; c < kTerms; ++c) A(rows, c0 + c) = w * r[c];
            B.row(rows) = opt.smooth ? Eigen::MatrixXd(w * f.row(i)) : Eigen::MatrixXd(w * (f.row(i) - f.row(k)));
            ++rows;
        }
        A.conservativeResize(rows, cols);
        B.conservativeResize(rows, f.cols());
        // Minimum-norm solution where the neighbourhood cannot determine all nine (e.g. nodes on a line).
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
        svd.setThreshold(1e-10);
        const Eigen::MatrixXd x = svd.solve(B);
        if (opt.smooth) fs.row(k) = x.row(0);
        coef[k] = x.bottomRows(kTerms);
    }
    m_pos = pos;
    m_f = fs;
    m_coef = std::move(coef);
    m_rc = std::move(rc);
    m_rw = std::move(rw);
    return true;
}

Eigen::VectorXd CubicShepard::eval(double a, double b, bool* outside) const {
    const Eigen::Vector3d q = point(a, b);
    const int n = nodes();
    Eigen::VectorXd num = Eigen::VectorXd::Zero(m_f.cols());
    double den = 0.0, best = 1e300;
    int nearest = 0;
    auto nodal = [&](int k) {
        double s, t, r[kTerms];
        local(k, m_pos[k], q, s, t);
        cubicRow(s / m_rc[k], t / m_rc[k], r);
        Eigen::VectorXd v = m_f.row(k).transpose();
        for (int c = 0; c < kTerms; ++c) v += r[c] * m_coef[k].row(c).transpose();
        return v;
    };
    for (int k = 0; k < n; ++k) {
        const double d = distance(q, m_pos[k]);
        if (d < best) best = d, nearest = k;
        if (d <= 1e-14) {  // at a node: its value exactly
            if (outside) *outside = false;
            return m_f.row(k).transpose();
        }
        if (d >= m_rw[k]) continue;
        const double w = (m_rw[k] - d) / (m_rw[k] * d);
        num += w * w * nodal(k);
        den += w * w;
    }
    if (outside) *outside = den <= 0.0;
    if (den <= 0.0) return nodal(nearest);
    return num / den;
}

}  // namespace sim
