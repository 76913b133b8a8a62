// Jack-level corrections (seed Appendix B, B1-B5, B10, B13): pitch-error polynomial, thermal
// expansion along the jack, undetected spindle rotation, support-cone expansion, their sum, and its
// application on the feedback path and inversion on the command path. Pure functions, no heap.
#pragma once
#include "corrections/types.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/ik.hpp"

namespace corr {

constexpr int kPitchOrder = 10;

// B1, normalised (docs/corrections.md): u = (L - centre)/half_range, clamped to [-1, 1] (the
// calibrated range; beyond it the correction is held), dL = sum_{k=1..10} a[k-1] u^k, by Horner in
// u^2 on the even and odd halves.
struct PitchPolynomial {
    double centre_m = 4.5;
    double half_range_m = 1.7;
    std::array<double, kPitchOrder> a{};  // m
};

struct JackParams {
    std::array<PitchPolynomial, kin::kJackCount> pitch;
    std::array<std::array<double, 3>, kin::kJackCount> sensor_pos_m{};  // P1 < P2 < P3, m from the jack's zero
    double alpha_per_k = kSteelAlpha;                     // jack steel
    double reference_c = kReferenceTempC;
    std::array<double, kin::kJackCount> beta_ref{};                     // rad (B3)
    double screw_pitch_m = kScrewPitch;
    double cone_alpha_per_k = kSteelAlpha;                // support cone (B4, B5)
    double cone_reference_c = kReferenceTempC;
    JackParams() {
        for (auto& p : sensor_pos_m) p = {0.5, 2.5, 4.5};
    }
};

// B1 prepared once per set (JackSlow): 1/half_range and the derivative's coefficients
// k a_k / half_range, so that an evaluation has no division and value and slope come from one pass.
struct PitchPrepared {
    double centre = 0.0, inv_half = 0.0;  // m, 1/m
    std::array<double, kPitchOrder> a{};  // m
    std::array<double, kPitchOrder> da{}; // k a_k / half_range (dimensionless)
    double curvature = 0.0;               // 1/m, bound on |d2(dL)/dL2| where |u| <= 1: sum k (k-1) |a_k| / h^2
};
PitchPrepared pitchPrepared(const PitchPolynomial& p);
// B1 at encoder length L (m); `slope` (optional) gets d(dL)/dL. Both forms give the same bits.
double pitchCorrection(const PitchPrepared& p, double length, double* slope = nullptr);
double pitchCorrection(const PitchPolynomial& p, double length, double* slope = nullptr);

// B2: alpha * integral_0^L dT(x) dx with dT piecewise linear through (P_k, T_k - reference),
// constant beyond the outer sensors. `slope` (optional) gets alpha dT(L).
double thermalCorrection(const std::array<double, 3>& pos_m, const std::array<double, 3>& temp_c,
                         double alpha_per_k, double reference_c, double length, double* slope = nullptr);
// The same, prepared once per temperature reading (1 Hz): the profile dT(x) of one jack, its
// antiderivative at the sensors and at 0, so that a per-tick evaluation has no division.
struct ThermalProfile {
    std::array<double, 3> pos{};  // P1 < P2 < P3, m
    std::array<double, 3> dt{};   // T_k - reference, K
    double k12 = 0.0, k23 = 0.0;  // slopes of dT between P1, P2 and P2, P3, K/m
    double g2 = 0.0, g3 = 0.0;    // G(P2), G(P3) with G(P1) = 0, K m
    double g0 = 0.0;              // G(0), K m
    double alpha = 0.0;           // 1/K
};
ThermalProfile thermalProfile(const std::array<double, 3>& pos_m, const std::array<double, 3>& temp_c,
                              double alpha_per_k, double reference_c);
double thermalCorrection(const ThermalProfile& t, double length, double* slope = nullptr);

// B3: (beta_ref - beta) p / 2 pi, the difference wrapped to (-pi, pi].
double rotationCorrection(double beta_ref, double beta, double screw_pitch_m);

// What the jack corrections need from the slow inputs (the jack temperatures) and the set: computed
// at 1 Hz and whenever the set changes (Servo::slowUpdate, a set swap), not every tick. The
// overloads below without it compute it on each call (tests, tools).
struct JackSlow {
    std::array<ThermalProfile, kin::kJackCount> thermal;
    std::array<PitchPrepared, kin::kJackCount> pitch;
    std::array<double, kin::kJackCount> thermal_curvature{};  // 1/m, alpha max |dT'|: the bound on |d2(dL_thermal)/dL2|
};
JackSlow jackSlow(const JackParams& p, const Inputs& in);

// Per-jack terms at encoder lengths `l_enc` into v.dl_* (disabled ones are 0).
void jackTerms(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in,
               const Lengths& l_enc, Values& v);
inline void jackTerms(const JackParams& p, const Switches& sw, const Inputs& in, const Lengths& l_enc, Values& v) {
    jackTerms(p, jackSlow(p, in), sw, in, l_enc, v);
}

// Feedback path (B13): L_act = L_enc + dL_tot(L_enc). Fills v.dl_*.
void jackForward(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in,
                 const Lengths& l_enc, Lengths& l_act, Values& v);
inline void jackForward(const JackParams& p, const Switches& sw, const Inputs& in, const Lengths& l_enc,
                        Lengths& l_act, Values& v) {
    jackForward(p, jackSlow(p, in), sw, in, l_enc, l_act, v);
}

// Command path: solves L_enc + dL_tot(L_enc) = L_act per jack by fixed-point iteration, each step in
// Newton form with the analytic slope (at most kJackMaxIterations, to kJackTolerance). On failure
// l_enc holds the last iterate. The iteration starts at L_act - dl0 (dl0: the previous tick's
// dl_tot when tracking, which puts the start within a step of 1e-9 m of the solution; null: at
// L_act). A step whose remainder bound (curvature/2 step^2, the B1 and B2
// curvature bounds, both ends on the same side of B1's clamp) is below kJackTolerance / 10 is taken
// as converged without evaluating its end: the residual there is within that bound, and v.dl_* are
// the terms carried along their slopes, within the same bound of their values there.
constexpr int kJackMaxIterations = 10;
constexpr double kJackTolerance = 1e-10;  // m
Status jackInverse(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in,
                   const Lengths& l_act, Lengths& l_enc, Values& v, const Lengths* dl0 = nullptr);
inline Status jackInverse(const JackParams& p, const Switches& sw, const Inputs& in, const Lengths& l_act,
                          Lengths& l_enc, Values& v) {
    return jackInverse(p, jackSlow(p, in), sw, in, l_act, l_enc, v);
}


// B4/B5: the lower u-joints' x, y scaled by 1 + alpha (T - T0) with the cone's mean temperature.
// Off the loop (1 Hz), when kCone is on: the kinematics then uses the returned geometry.
void coneParams(const kin::GeometryParams& reference, const JackParams& p, double cone_temp_c,
                kin::GeometryParams& out);
kin::GeometryError coneGeometry(const kin::GeometryParams& reference, const JackParams& p,
                                double cone_temp_c, kin::Geometry& out);
// Mean of the finite readings among n cone sensors (C); false if none is finite.
bool coneTemperature(const double* temps_c, int n, double& mean_c);

}  // namespace corr
