#include "kinematics/fk.hpp"

#include <algorithm>
#include "kinematics/mount.hpp"

namespace kin {

const char* fkStatusText(FkStatus s) {
    switch (s) {
        case FkStatus::Ok: return "ok";
        case FkStatus::BadInput: return "leg length not finite or outside the physical range";
        case FkStatus::NoConvergence: return "no convergence within the iteration cap";
        case FkStatus::NearSingular: return "near-singular configuration";
        case FkStatus::NonPhysical: return "solution is not a physical assembly of the mount";
        case FkStatus::Jump: return "solution jumps from the previous pose";
    }
    return "unknown";
}

ForwardKinematics::ForwardKinematics(const Geometry& g, const FkOptions& opt)
    : m_g(g), m_opt(opt), m_cos_jump(std::cos(opt.max_jump_rad)) {
    int k = 0;
    for (int a = 0; a < 12; ++a)
        for (int e = 0; e < 4; ++e)
            for (int h = 0; h < 3; ++h) {
                MountAngles m{a * 30.0 * kDeg, (30.0 + 15.0 * e) * kDeg, (h - 1) * 30.0 * kDeg};
                m_seed_pose[k++] = poseFromMount(g, m);
            }
    for (int h = 0; h < 3; ++h) m_seed_pose[k++] = poseFromMount(g, MountAngles{0, kPi / 2, (h - 1) * 30.0 * kDeg});
    Pose stow;
    stow.t = Vec3(0, 0, g.stow_dz);
    m_seed_pose[k++] = stow;
    LegSet legs;
    for (int i = 0; i < kSeeds; ++i) {
        inverseKinematics(g, m_seed_pose[i], legs);
        m_seed_len[i] = legs.length;
    }
}

bool ForwardKinematics::lengthsValid(const Lengths& L) const {
    for (double l : L)
        if (!std::isfinite(l) || l < m_g.leg_min - m_opt.length_margin_m || l > m_g.leg_max + m_opt.length_margin_m)
            return false;
    return true;
}

namespace {
// Rotation by the vector w (axis * angle), Rodrigues.
Mat3 expSo3(const Vec3& w) {
    double th2 = w.squaredNorm();
    Mat3 K;
    K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    double a, b;
    if (th2 < 1e-6) {  // series: the next terms are below th^6/5040 < 2e-22 here
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0;
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0;
    } else {
        double th = std::sqrt(th2);
        a = std::sin(th) / th;
        b = (1.0 - std::cos(th)) / th2;
    }
    return Mat3::Identity() + a * K + b * K * K;
}

// LU with partial pivoting of a 6x6 matrix, unrolled by the compiler (fixed bounds); Eigen's
// general PartialPivLU costs about twice as much at this size. Returns the pivot ratio
// min|U_ii| / max|U_ii| (0 for an exactly singular matrix).
struct Lu6 {
    double a[6][6];
    int perm[6];
    double factor(const Mat6& m) {
        for (int r = 0; r < 6; ++r)
            for (int c = 0; c < 6; ++c) a[r][c] = m(r, c);
        for (int r = 0; r < 6; ++r) perm[r] = r;
        double umin = 1e300, umax = 0.0;
        for (int k = 0; k < 6; ++k) {
            int p = k;
            double best = std::fabs(a[k][k]);
            for (int r = k + 1; r < 6; ++r)
                if (std::fabs(a[r][k]) > best) { best = std::fabs(a[r][k]); p = r; }
            if (p != k) {
                for (int c = 0; c < 6; ++c) std::swap(a[k][c], a[p][c]);
                std::swap(perm[k], perm[p]);
            }
            umin = best < umin ? best : umin;
            umax = best > umax ? best : umax;
            if (best == 0.0) return 0.0;
            const double inv = 1.0 / a[k][k];
            for (int r = k + 1; r < 6; ++r) {
                const double l = a[r][k] * inv;
                a[r][k] = l;
                for (int c = k + 1; c < 6; ++c) a[r][c] -= l * a[k][c];
            }
        }
        return umin / umax;
    }
    Vec6 solve(const Vec6& b) const {
        double y[6];
        for (int r = 0; r < 6; ++r) {
            double s = b(perm[r]);
            for (int c = 0; c < r; ++c) s -= a[r][c] * y[c];
            y[r] = s;
        }
        Vec6 x;
        for (int r = 5; r >= 0; --r) {
            double s = y[r];
            for (int c = r + 1; c < 6; ++c) s -= a[r][c] * x(c);
            x(r) = s / a[r][r];
        }
        return x;
    }
};

// Gram-Schmidt on the columns: keeps R a rotation over millions of warm starts.
void orthonormalize(Mat3& R) {
    Vec3 x = R.col(0).normalized();
    Vec3 y = (R.col(1) - x * x.dot(R.col(1))).normalized();
    R.col(0) = x;
    R.col(1) = y;
    R.col(2) = x.cross(y);
}
}  // namespace

FkResult ForwardKinematics::iterate(const Lengths& L, const Pose& start, Pose& out) const {
    FkResult res;
    if (!lengthsValid(L)) {
        res.status = FkStatus::BadInput;
        return res;
    }
    Pose p = start;
    orthonormalize(p.R);
    LegSet legs;
    Mat6 J;
    Vec6 f;
    Lu6 lu;
    bool factored = false;
    double previous = 1e300;
    for (int it = 0; it <= m_opt.max_iterations; ++it) {
        inverseKinematics(m_g, p, legs);
        double worst = 0.0;
        for (int i = 0; i < kJacks; ++i) {
            f(i) = legs.length[i] - L[i];
            worst = std::max(worst, std::fabs(f(i)));
        }
        res.residual_m = worst;
        if (worst <= m_opt.tolerance_m) {
            res.status = FkStatus::Ok;
            out = p;
            return res;
        }
        if (it == m_opt.max_iterations) break;
        // Refactor unless the last step shrank the residual 1000-fold: near the solution the
        // Jacobian barely changes, and the old factors (a chord step) converge as fast.
        if (!factored || worst > 1e-3 * previous) {
            jacobian(legs, J);
            if (!(lu.factor(J) > m_opt.min_pivot_ratio)) {
                res.status = FkStatus::NearSingular;
                return res;
            }
            factored = true;
        }
        const double ratio = worst / previous;  // contraction of the last step (previous = inf at first)
        previous = worst;
        const Vec6 step = lu.solve(-f);
        // The translation step moves the rotation point; the rotation step turns about it.
        p.t += step.head<3>();
        p.R = expSo3(step.tail<3>()) * p.R;
        ++res.iterations;
        // Deep in the quadratic/chord regime the next residual is about ratio * worst; when that is
        // 100 times below the tolerance the check costs more than it can find.
        if (it > 0 && ratio < 1e-3 && ratio * worst < 1e-2 * m_opt.tolerance_m) {
            res.residual_m = ratio * worst;
            res.status = FkStatus::Ok;
            out = p;
            return res;
        }
    }
    res.status = FkStatus::NoConvergence;
    return res;
}

bool ForwardKinematics::isPhysical(const Pose& pose) const {
    LegSet legs;
    inverseKinematics(m_g, pose, legs);
    for (int i = 0; i < kJacks; ++i)
        if (legs.upper[i].z() <= 0.0) return false;  // platform through the base plane: mirror branch
    if (pointingVector(m_g, pose).z() <= 0.0) return false;
    if (std::hypot(pose.t.x(), pose.t.y()) > m_opt.physical_lateral_m) return false;
    MountAngles m;
    mountFromPose(m_g, pose, 0.0, m);
    if (std::fabs(m.hexpol) > m_opt.physical_hexpol_rad) return false;
    UJointSet uj;
    ujointAngles(m_g, pose, legs, uj);
    return uj.max_abs <= m_opt.physical_ujoint_rad;
}

FkResult ForwardKinematics::solve(const Lengths& L, const Pose& start, Pose& out) const {
    Pose p;
    FkResult res = iterate(L, start, p);
    if (res.status != FkStatus::Ok) return res;
    // Jump: rotation angle between the poses and the translation difference.
    // trace(R Rs^T) = sum of the elementwise product = 1 + 2 cos(angle): compare cosines.
    if (0.5 * (p.R.cwiseProduct(start.R).sum() - 1.0) < m_cos_jump || (p.t - start.t).norm() > m_opt.max_jump_m) {
        res.status = FkStatus::Jump;
        return res;
    }
    out = p;
    return res;
}

FkResult ForwardKinematics::solveCold(const Lengths& L, Pose& out) const {
    FkResult res;
    if (!lengthsValid(L)) {
        res.status = FkStatus::BadInput;
        return res;
    }
    // Order the seeds by distance in length space (partial selection of the best few).
    constexpr int kTry = 4;
    std::array<int, kTry> best;
    std::array<double, kTry> best_d;
    best.fill(-1);
    best_d.fill(1e300);
    for (int s = 0; s < kSeeds; ++s) {
        double d = 0;
        for (int i = 0; i < kJacks; ++i) d += (m_seed_len[s][i] - L[i]) * (m_seed_len[s][i] - L[i]);
        for (int k = 0; k < kTry; ++k)
            if (d < best_d[k]) {
                for (int j = kTry - 1; j > k; --j) { best[j] = best[j - 1]; best_d[j] = best_d[j - 1]; }
                best[k] = s;
                best_d[k] = d;
                break;
            }
    }
    FkResult last;
    last.status = FkStatus::NoConvergence;
    int total = 0;
    for (int k = 0; k < kTry; ++k) {
        Pose p;
        FkResult r = iterate(L, m_seed_pose[best[k]], p);
        total += r.iterations;
        r.seed = best[k];
        if (r.status == FkStatus::Ok && !isPhysical(p)) r.status = FkStatus::NonPhysical;
        if (r.status == FkStatus::Ok) {
            r.iterations = total;
            out = p;
            return r;
        }
        last = r;
    }
    last.iterations = total;
    return last;
}

}  // namespace kin
