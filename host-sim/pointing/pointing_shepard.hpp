// Cubic Shepard interpolation after Renka's CSHEP2D (ACM TOMS 25, 1999): local cubic nodal functions
// fitted by weighted least squares, blended with weights ((R - d)_+ / (R d))^2. Planar nodes, or
// nodes on the sky (Az, El) with great-circle distances and local tangent-plane coordinates, so the
// interpolant is periodic in Az and has no singularity at the zenith. Several value columns share
// one set of nodes.
#pragma once
#include <string>
#include <vector>
#include <Eigen/Dense>

namespace sim {

struct ShepardOptions {
    int nc = 17;  // nodes in each nodal function's least-squares fit (Renka: 17)
    int nw = 30;  // nodes within each node's radius of influence (Renka: 30)
    // false: Renka's interpolant (Q_k(x_k) = f_k, rows weighted (R - d)/(R d)). true: a smoother for
    // noisy values: each Q_k is a full cubic (its constant fitted too) by least squares over the node and
    // its nc nearest neighbours with weights (1 - (d/R)^2)^2, so the interpolant no longer passes through
    // the nodes; larger nc smooths more.
    bool smooth = false;
};

class CubicShepard {
public:
    // Planar nodes (x, y), values f (n x m). Needs at least 10 nodes, no two coincident.
    bool buildPlanar(const std::vector<double>& x, const std::vector<double>& y, const Eigen::MatrixXd& f,
                     const ShepardOptions& opt, std::string& err);
    // Nodes on the sky: az, el in rad; distances are great-circle angles (rad), nodal functions are
    // cubics in orthographic coordinates of the tangent plane at each node.
    bool buildSky(const std::vector<double>& az, const std::vector<double>& el, const Eigen::MatrixXd& f,
                  const ShepardOptions& opt, std::string& err);

    // Interpolated values at a point ((x, y) planar, (az, el) rad on the sky). Outside every node's
    // radius of influence the nearest node's nodal function extrapolates; `outside` (optional) says so.
    Eigen::VectorXd eval(double a, double b, bool* outside = nullptr) const;
    int nodes() const { return static_cast<int>(m_pos.size()); }
    int columns() const { return static_cast<int>(m_f.cols()); }

private:
    bool build(const std::vector<Eigen::Vector3d>& pos, const Eigen::MatrixXd& f, const ShepardOptions& opt,
               std::string& err);
    Eigen::Vector3d point(double a, double b) const;
    double distance(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;
    void local(int k, const Eigen::Vector3d& pk, const Eigen::Vector3d& q, double& s, double& t) const;  // unscaled

    bool m_sky = false;
    std::vector<Eigen::Vector3d> m_pos;          // planar: (x, y, 0); sky: unit vectors
    std::vector<Eigen::Vector3d> m_e1, m_e2;     // sky: tangent basis at each node
    Eigen::MatrixXd m_f;                          // n x m node values
    std::vector<Eigen::MatrixXd> m_coef;          // per node: 9 x m cubic coefficients (scaled coords)
    std::vector<double> m_rc, m_rw;               // per node: fit radius (coordinate scale), influence radius
};

}  // namespace sim
