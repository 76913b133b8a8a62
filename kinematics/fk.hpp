// Forward kinematics: six leg lengths -> platform pose by Newton's method (multiplicative rotation
// step, LU with partial pivoting), warm start from the previous pose, cold start from a stored seed
// table, and explicit failure results (no convergence, near-singular, non-physical, jump).
#pragma once
#include "kinematics/ik.hpp"
#include "kinematics/lu6.hpp"

namespace kin {

enum class FkStatus {
    Ok,
    BadInput,       // a length is not finite or outside the physical range, or the start pose is not finite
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

struct [[nodiscard]] FkResult {
    FkStatus status = FkStatus::NoConvergence;
    int iterations = 0;       // Newton steps (LU solves) taken
    double residual_m = 0.0;  // max |L_i(pose) - L_i| at the end
    int seed = -1;            // cold start: index of the seed pose used
    int factorizations = 0;   // LU factorizations of the Jacobian (0: every step a chord step)
};

// Caller-held state of a pose being followed tick by tick (kinematics keeps none: the caller owns
// one per path it follows and resets it when the path breaks or the geometry changes). Poses 5 ms
// apart: the Jacobian moves by ~1e-5 relative per tick, so the factors of a recent tick serve for
// chord steps, and the last tick's displacement, added to the previous pose, starts the next solve
// closer to its solution. 1112 bytes.
struct FkWarm {
    Lu6 lu;                    // factors of the Jacobian at a recent pose (pivot_ratio > 0)
    double pivot_ratio = 0.0;  // of lu, as Lu6::factor returned it; 0: no factors
    Pose solution;             // the last pose this state solved for (have_step)
    Lengths lengths{};         // its lengths (m) and residual (m): the same lengths again from
    double residual_m = 0.0;   //   `solution` return it at once
    Mat3 dR;                   // its change from that solve's start, element by element (R, t in m):
    Vec3 dt;                   // start + (dR, dt), orthonormalised, extrapolates one more tick
    bool have_step = false;
    LegSet legs;               // the last residual evaluation's (ForwardKinematics::solutionLegs)
    bool legs_current = false; // legs are of solution
    void reset() {
        pivot_ratio = 0.0;
        have_step = false;
    }
};

class ForwardKinematics {
public:
    explicit ForwardKinematics(const Geometry& g, const FkOptions& opt = FkOptions());

    // Newton from `start` (the previous solution). On Ok, `out` holds the pose; otherwise `out` is
    // left as it was.
    FkResult solve(const Lengths& lengths, const Pose& start, Pose& out) const;

    // The same with the caller's warm state. When `start` is warm.solution: the same lengths as that
    // solve's return `start` after one residual evaluation (0 iterations; should it no longer pass, the
    // caller's geometry changed and the iteration runs from `start`), other lengths start the iteration
    // at start + (warm.dR, warm.dt) (the jump check stays against `start`). The first steps are chord
    // steps with warm.lu, refactored (into warm.lu) when a step shrinks the residual less than
    // 1000-fold. The result is certified to the tolerance as by solve(); should the warm attempt
    // fail, the state is reset and solve()'s cold-factor iteration from `start` gives the result.
    FkResult solve(const Lengths& lengths, const Pose& start, Pose& out, FkWarm& warm) const;

    // The legs of warm.solution after an Ok solve with `warm`: inverseKinematics' of that pose, bit
    // for bit, taken from the solve's last residual evaluation when that was at the solution (a
    // converged solve's usual end), else computed now.
    const LegSet& solutionLegs(FkWarm& warm) const;

    // Cold start: Newton from the stored seed poses nearest in leg-length space; the first
    // solution that passes the physical checks is returned. Other assembly branches are rejected.
    FkResult solveCold(const Lengths& lengths, Pose& out) const;

    // Newton iteration only, no physical or jump check (for tests and diagnostics).
    FkResult iterate(const Lengths& lengths, const Pose& start, Pose& out) const;

    // Physical check of a converged pose: platform above the base, pointing above the horizon, u-joints,
    // hexpol and horizontal translation within what the mechanism can reach.
    bool isPhysical(const Pose& pose) const;

    static constexpr int kSeeds = 12 * 4 * 3 + 3 + 1;  // Az x El (30-75) x hexpol, zenith x hexpol, stow

private:
    bool lengthsValid(const Lengths& L) const;
    FkResult iterateFrom(const Lengths& L, const Pose& start, Pose& out, FkWarm* warm) const;
    FkResult solveFrom(const Lengths& L, const Pose& start, Pose& out, FkWarm* warm) const;

    const Geometry& m_g;
    FkOptions m_opt;
    double m_cos_jump;  // cos(max_jump_rad)
    double m_len_lo, m_len_hi;  // accepted lengths (m): leg range widened by length_margin_m
    std::array<Pose, kSeeds> m_seed_pose;
    std::array<Lengths, kSeeds> m_seed_len;
};

}  // namespace kin
