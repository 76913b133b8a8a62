// kin::Lu6: LU with partial pivoting of the leg Jacobian (6x6, rows [u_i^T, (arm_i x u_i)^T] as
// kin::jacobian), unrolled for that size: the FK's Newton steps and the supervisor's small twists.
#pragma once
#include <cmath>
#include <utility>
#include "kinematics/geometry.hpp"

namespace kin {

// LU with partial pivoting of the 6x6 Jacobian (rows [u_i^T, (arm_i x u_i)^T], the rows of
// kin::jacobian), written straight into the factor (no Mat6 and no copy). Fixed bounds, loops
// unrolled: at this size loop control and copies cost as much as the arithmetic. Rows are never
// moved: perm[k] names the row holding the k-th pivot, so a row exchange swaps two ints instead of
// 2 x 6 doubles. The reciprocal pivots are kept so that the substitutions multiply instead of
// dividing (the divisions would sit on the critical path of the back substitution).
struct Lu6 {
    double a[kJacks][kJacks];  // row perm[k]: U_k (columns >= k) and the multipliers L_k (columns < k)
    double inv_pivot[kJacks] = {};  // 1 / U_kk (initialised: GCC cannot see that factor() runs first)
    int perm[kJacks];

    // Returns the pivot ratio min|U_kk| / max|U_kk| (0 for an exactly singular matrix).
    double factor(const Vec3* unit, const Vec3* arm) {
        for (int r = 0; r < kJacks; ++r) {
            const Vec3 m = arm[r].cross(unit[r]);
            for (int c = 0; c < 3; ++c) {
                a[r][c] = unit[r](c);
                a[r][c + 3] = m(c);
            }
            perm[r] = r;
        }
        double umin = 1e300, umax = 0.0;
#pragma GCC unroll 6
        for (int k = 0; k < kJacks; ++k) {
            int p = k;
            double best = std::fabs(a[perm[k]][k]);
#pragma GCC unroll 6
            for (int r = k + 1; r < kJacks; ++r)
                if (std::fabs(a[perm[r]][k]) > best) { best = std::fabs(a[perm[r]][k]); p = r; }
            std::swap(perm[k], perm[p]);
            umin = best < umin ? best : umin;
            umax = best > umax ? best : umax;
            if (!(best > 0.0)) return 0.0;  // exactly singular (or NaN): reported as NearSingular
            const double* pivot_row = a[perm[k]];
            const double inv = 1.0 / pivot_row[k];
            inv_pivot[k] = inv;
#pragma GCC unroll 6
            for (int r = k + 1; r < kJacks; ++r) {
                double* row = a[perm[r]];
                const double l = row[k] * inv;
                row[k] = l;
#pragma GCC unroll 6
                for (int c = k + 1; c < kJacks; ++c) row[c] -= l * pivot_row[c];
            }
        }
        return umin / umax;
    }
    // x = J^-1 b.
    void solve(const double b[kJacks], double x[kJacks]) const {
        double nb[kJacks];
        for (int i = 0; i < kJacks; ++i) nb[i] = -b[i];
        solveNegated(nb, x);
    }
    // x = -J^-1 f: the Newton step for the residual f.
    void solveNegated(const double f[kJacks], double x[kJacks]) const {
        double y[kJacks];
#pragma GCC unroll 6
        for (int r = 0; r < kJacks; ++r) {
            const double* row = a[perm[r]];
            double s = -f[perm[r]];
#pragma GCC unroll 6
            for (int c = 0; c < r; ++c) s -= row[c] * y[c];
            y[r] = s;
        }
#pragma GCC unroll 6
        for (int r = kJacks - 1; r >= 0; --r) {
            const double* row = a[perm[r]];
            double s = y[r];
#pragma GCC unroll 6
            for (int c = r + 1; c < kJacks; ++c) s -= row[c] * x[c];
            x[r] = s * inv_pivot[r];
        }
    }
};

}  // namespace kin
