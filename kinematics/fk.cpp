#include "kinematics/fk.hpp"

#include <algorithm>
#include "kinematics/lu6.hpp"
#include "kinematics/mount.hpp"

namespace kin {

const char* fkStatusText(FkStatus s) {
    switch (s) {
        case FkStatus::Ok: return "ok";
        case FkStatus::BadInput: return "leg length not finite or outside the physical range, or start pose not finite";
        case FkStatus::NoConvergence: return "no convergence within the iteration cap";
        case FkStatus::NearSingular: return "near-singular configuration";
        case FkStatus::NonPhysical: return "solution is not a physical assembly of the mount";
        case FkStatus::Jump: return "solution jumps from the previous pose";
    }
    return "unknown";
}

ForwardKinematics::ForwardKinematics(const Geometry& g, const FkOptions& opt)
    : m_g(g),
      m_opt(opt),
      m_cos_jump(std::cos(opt.max_jump_rad)),
      m_len_lo(g.leg_min - opt.length_margin_m),
      m_len_hi(g.leg_max + opt.length_margin_m) {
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
        if (!(l >= m_len_lo && l <= m_len_hi)) return false;  // also false for NaN; +-inf is out of range
    return true;
}

namespace {
// Left-multiplies R by the rotation exp([w]x) = I + a [w]x + b [w]x^2 (Rodrigues). With
// [w]x^2 = w w^T - |w|^2 I each column r of R becomes (1 - b |w|^2) r + a w x r + b w (w . r):
// one cross and one dot product per column, no 3x3 matrix products.
void rotateLeft(const Vec3& w, Mat3& R) {
    const double th2 = w.squaredNorm();
    double a, b;
    if (th2 < 1e-6) {  // series: the next terms are below th^6/5040 < 2e-22 here
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0;
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0;
    } else {
        const double th = std::sqrt(th2);
        a = std::sin(th) / th;
        b = (1.0 - std::cos(th)) / th2;
    }
    const double d = 1.0 - b * th2;
    for (int c = 0; c < 3; ++c) {
        const Vec3 r = R.col(c);
        R.col(c) = d * r + a * w.cross(r) + (b * w.dot(r)) * w;
    }
}

// f_i = L_i(pose) - L_i (m) and the legs of the pose, by inverseKinematics' arithmetic (the same
// operations in the same order: the same bits); returns max |f_i|. kAll: the whole LegSet (a warm
// state keeps it), else only what the step needs (arms and unit vectors).
template <bool kAll>
double residual(const Geometry& g, const Pose& p, const Lengths& L, LegSet& legs, double f[kJacks]) {
    const Vec3 centre = g.c + p.t;
    double worst = 0.0;
    for (int i = 0; i < kJacks; ++i) {
        legs.arm[i] = p.R * g.arm0[i];
        const Vec3 upper = centre + legs.arm[i];
        if (kAll) legs.upper[i] = upper;
        const Vec3 d = upper - g.base[i];
        const double len = d.norm();
        if (kAll) legs.length[i] = len;
        legs.unit[i] = d * (1.0 / len);
        f[i] = len - L[i];
        const double e = std::fabs(f[i]);
        if (!(e <= worst)) worst = e;  // NaN propagates (std::max would drop it)
    }
    return worst;
}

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
    return iterateFrom(L, start, out, nullptr);
}

FkResult ForwardKinematics::iterateFrom(const Lengths& L, const Pose& start, Pose& out, FkWarm* warm) const {
    FkResult res;
    if (!lengthsValid(L)) {
        res.status = FkStatus::BadInput;
        return res;
    }
    Pose p = start;
    if (warm && warm->have_step && start.t == warm->solution.t && start.R == warm->solution.R) {
        if (L == warm->lengths) {
            // The same lengths from the same pose (a mount at rest, quantised encoders): the last
            // solve's answer if its residual, evaluated again (the caller's geometry may have
            // changed since), still passes; it did not move this time.
            double f[kJacks];
            const double worst = residual<true>(m_g, start, L, warm->legs, f);
            if (worst <= m_opt.tolerance_m) {
                res.status = FkStatus::Ok;
                res.residual_m = worst;
                out = start;
                warm->residual_m = worst;
                warm->dR.setZero();
                warm->dt.setZero();
                warm->legs_current = true;
                return res;
            }
        } else {
            // Extrapolated start: the previous pose plus the last tick's change, linear in the
            // elements (its error, second order in the 1e-5 rad of a tick, orthonormalize removes from R).
            p.t += warm->dt;
            p.R += warm->dR;
        }
    }
    orthonormalize(p.R);
    LegSet own_legs;
    LegSet& legs = warm ? warm->legs : own_legs;  // of the last residual evaluation
    double f[kJacks], step[kJacks];
    Lu6 own;
    Lu6& lu = warm ? warm->lu : own;
    // The caller's factors (above the NearSingular bound) stand in for the first factorisation.
    bool factored = warm && warm->pivot_ratio > m_opt.min_pivot_ratio;
    double previous = 1e300;
    bool stepped_past_legs = false;
    for (int it = 0; it <= m_opt.max_iterations; ++it) {
        const double worst = warm ? residual<true>(m_g, p, L, legs, f) : residual<false>(m_g, p, L, legs, f);
        res.residual_m = worst;
        if (!std::isfinite(worst)) {  // the lengths are finite: a non-finite start, or a diverged step
            res.status = it == 0 ? FkStatus::BadInput : FkStatus::NoConvergence;
            return res;
        }
        if (worst <= m_opt.tolerance_m) break;
        if (it == m_opt.max_iterations) {
            res.status = FkStatus::NoConvergence;
            return res;
        }
        // Refactor unless the last step shrank the residual 1000-fold: near the solution the
        // Jacobian barely changes, and the old factors (a chord step) converge as fast.
        if (!factored || worst > 1e-3 * previous) {
            const double ratio = lu.factor(legs.unit.data(), legs.arm.data());
            ++res.factorizations;
            if (warm) warm->pivot_ratio = ratio > m_opt.min_pivot_ratio ? ratio : 0.0;
            if (!(ratio > m_opt.min_pivot_ratio)) {
                res.status = FkStatus::NearSingular;
                return res;
            }
            factored = true;
        }
        const double ratio = worst / previous;  // contraction of the last step (previous = inf at first)
        previous = worst;
        lu.solveNegated(f, step);
        // The translation step moves the rotation point; the rotation step turns about it.
        p.t += Vec3(step[0], step[1], step[2]);
        rotateLeft(Vec3(step[3], step[4], step[5]), p.R);
        ++res.iterations;
        // Deep in the quadratic/chord regime the next residual is about ratio * worst; when that is
        // 100 times below the tolerance the check costs more than it can find.
        if (it > 0 && ratio < 1e-3 && ratio * worst < 1e-2 * m_opt.tolerance_m) {
            res.residual_m = ratio * worst;
            stepped_past_legs = true;  // the last residual's legs are of the pose before the step
            break;
        }
    }
    res.status = FkStatus::Ok;
    out = p;
    if (warm) {
        warm->solution = p;
        warm->lengths = L;
        warm->residual_m = res.residual_m;
        warm->dR = p.R - start.R;
        warm->dt = p.t - start.t;
        warm->have_step = true;
        warm->legs_current = !stepped_past_legs;
    }
    return res;
}

const LegSet& ForwardKinematics::solutionLegs(FkWarm& warm) const {
    if (!warm.legs_current) {
        inverseKinematics(m_g, warm.solution, warm.legs);
        warm.legs_current = true;
    }
    return warm.legs;
}

bool ForwardKinematics::isPhysical(const Pose& pose) const {
    LegSet legs;
    inverseKinematics(m_g, pose, legs);
    for (int i = 0; i < kJacks; ++i)
        if (legs.upper[i].z() <= 0.0) return false;  // platform through the base plane: mirror branch
    if (pointingVector(m_g, pose).z() <= 0.0) return false;
    if (planarNorm(pose.t.x(), pose.t.y()) > m_opt.physical_lateral_m) return false;
    MountAngles m;
    mountFromPose(m_g, pose, 0.0, m);
    if (std::fabs(m.hexpol) > m_opt.physical_hexpol_rad) return false;
    return ujointMaxAngle(m_g, pose, legs) <= m_opt.physical_ujoint_rad;
}

FkResult ForwardKinematics::solveFrom(const Lengths& L, const Pose& start, Pose& out, FkWarm* warm) const {
    Pose p;
    FkResult res = iterateFrom(L, start, p, warm);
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

FkResult ForwardKinematics::solve(const Lengths& L, const Pose& start, Pose& out) const {
    return solveFrom(L, start, out, nullptr);
}

FkResult ForwardKinematics::solve(const Lengths& L, const Pose& start, Pose& out, FkWarm& warm) const {
    const bool had_state = warm.pivot_ratio > 0.0 || warm.have_step;
    const FkResult first = solveFrom(L, start, out, &warm);
    if (first.status == FkStatus::Ok || first.status == FkStatus::BadInput || !had_state) {
        if (first.status != FkStatus::Ok) warm.reset();
        return first;
    }
    // The warm attempt failed: from `start` with fresh factors, as solve() (the status is its status).
    warm.reset();
    FkResult res = solveFrom(L, start, out, &warm);
    res.iterations += first.iterations;
    res.factorizations += first.factorizations;
    if (res.status != FkStatus::Ok) warm.reset();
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
