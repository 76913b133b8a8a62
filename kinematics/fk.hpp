// Forward kinematics: six leg lengths -> platform pose by Newton's method (multiplicative rotation
// step, LU with partial pivoting), warm start from the previous pose, cold start from a stored seed
// table, and explicit failure results (no convergence, near-singular, non-physical, jump).
#pragma once
#include "kinematics/ik.hpp"

namespace kin {

enum class FkStatus {
    Ok,
    BadInput,       // a length is not finite or outside the physical range
    NoConvergence,  // the iteration cap was reached
    NearSingular,   // the Jacobian's pivots collapsed: a singular configuration
    NonPhysical,    // converged, but to an assembly the mount cannot be in (u-joints, platform below)
    Jump            // converged, but too far from the previous pose to be the same assembly
};
const char* fkStatusText(FkStatus s);

struct FkOptions {
    int max_iterations = 12;
    double tolerance_m = 1e-11;          // max |leg residual| at convergence
    double max_jump_rad = 2.0 * kDeg;    // warm start: largest rotation from the previous pose
    double max_jump_m = 0.05;            // warm start: largest translation from the previous pose
    double physical_ujoint_rad = 60.0 * kDeg;  // beyond this a u-joint cannot be (mechanical end)
    double physical_hexpol_rad = 40.0 * kDeg;  // hexpol hard limit +-30 deg plus margin
    double physical_lateral_m = 0.25;          // horizontal translation: the mount only lowers (stow)
    double length_margin_m = 0.05;       // accepted beyond leg_min/leg_max (measured lengths)
    double min_pivot_ratio = 1e-9;       // smallest/largest |U_ii| of the LU
};

// // LU with partial pivoting of a 6x6 matrix, unrolled by the compiler (fixed bounds); Eigen's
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

// Factors of the Jacobian kept between calls by one FK user (the servo, the supervisor): a warm
// start reuses them, so a tracking solve needs no factorisation while the pose moves slowly.
struct FkCache {
    Lu6 lu;
    Mat3 at = Mat3::Identity();  // rotation where the factors were taken
    bool valid = false;
};

struct FkResult {
    FkStatus status = FkStatus::NoConvergence;
    int iterations = 0;       // Newton steps (LU solves) taken
    double residual_m = 0.0;  // max |L_i(pose) - L_i| at the end
    int seed = -1;            // cold start: index of the seed pose used
};

class ForwardKinematics {
public:
    explicit ForwardKinematics(const Geometry& g, const FkOptions& opt = FkOptions());

    // Newton from `start` (the previous solution). On Ok, `out` holds the pose; otherwise `out` is
    // left as it was.
    // With a cache, the factors of an earlier call are reused while they still converge fast.
    FkResult solve(const Lengths& lengths, const Pose& start, Pose& out, FkCache* cache = nullptr) const;

    // Cold start: Newton from the stored seed poses nearest in leg-length space; the first
    // solution that passes the physical checks is returned. Other assembly branches are rejected.
    FkResult solveCold(const Lengths& lengths, Pose& out) const;

    // Newton iteration only, no physical or jump check (for tests and diagnostics).
    FkResult iterate(const Lengths& lengths, const Pose& start, Pose& out, FkCache* cache = nullptr) const;

    // Physical check of a converged pose: platform above the base, pointing above the horizon, u-joints,
    // hexpol and horizontal translation within what the mechanism can reach.
    bool isPhysical(const Pose& pose) const;

    static constexpr int kSeeds = 12 * 4 * 3 + 3 + 1;  // Az x El (30-75) x hexpol, zenith x hexpol, stow

private:
    bool lengthsValid(const Lengths& L) const;

    const Geometry& m_g;
    FkOptions m_opt;
    double m_cos_jump;  // cos(max_jump_rad)
    std::array<Pose, kSeeds> m_seed_pose;
    std::array<Lengths, kSeeds> m_seed_len;
};

}  // namespace kin
