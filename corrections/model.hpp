// Pointing-model terms (docs/pointing-model.md): small-angle perturbations after the GBT model
// (PTCS PN 53.1), translated to the hexapod. Each gives an on-sky offset (xi cross-elevation,
// eta elevation; "true minus mount", rad) and its partial derivatives in Az and El.
#pragma once
#include "corrections/types.hpp"

namespace corr {

// Coefficients, rad unless stated. Sign convention: a positive coefficient times a positive basis
// function means the true direction lies toward larger Az (xi) or larger El (eta) than the mount's.
struct ModelCoefficients {
    double ca = 0.0;          // constant cross-elevation offset (GBT CA): xi = CA
    double ie = 0.0;          // elevation zero (GBT IE, sign: true minus mount): eta = IE
    double ia = 0.0;          // cone azimuth misorientation: xi = IA cos El  (dAz = IA)
    double an = 0.0;          // cone tilt, top toward North: xi = -AN sin El sin Az, eta = -AN cos Az
    double aw = 0.0;          // cone tilt, top toward East:  xi = +AW sin El cos Az, eta = -AW sin Az
    double ca_x = 0.0;        // beam collimation in the platform frame (B8/B9 form, both modes)
    double ca_y = 0.0;
    double npae = 0.0;        // tilt-axis skew: xi = NPAE sin El
    double gc = 0.0;          // gravity: eta = GC cos El
    double gs = 0.0;          //          eta = GS sin El
    double tc = 0.0;          // 2-phi twist: xi = TC cos 2El
    double ts = 0.0;          //              xi = TS sin 2El
    double hp_xi = 0.0;       // linear in hexpol: xi = HP_XI hexpol (rad/rad)
    double hp_eta = 0.0;      //                   eta = HP_ETA hexpol
    double wa = 0.0;          // windup: xi = WA cos El tanh(dAz/dt / w0)
    double we = 0.0;          //         eta = WE tanh(dEl/dt / w0)
    double windup_rate = 0.01 * kin::kDeg;  // w0, rad/s
    double ea = 0.0;          // encoder alignment: xi = EA cos El cos 2Az
    double ee = 0.0;          //                    eta = EE cos 2El
    double kx = 0.0;          // wind: xi = KX (v sin(Az - Az_w))^2, rad/(m/s)^2
    double ke = 0.0;          //       eta = KE (v cos(Az - Az_w))^2
};

// On-sky offset and its partials (d/dAz, d/dEl).
struct SkyOffset {
    double xi = 0.0, eta = 0.0;
    double xi_az = 0.0, xi_el = 0.0, eta_az = 0.0, eta_el = 0.0;
};

// Trigonometry of one evaluation point, shared by all terms (one sincos each for Az, El, hexpol).
struct Angles {
    double az, el, hexpol;
    double s_az, c_az, s_el, c_el;
    double s_ap, c_ap;  // sin, cos (Az + hexpol)
};
Angles makeAngles(double az, double el, double hexpol, double s_hp, double c_hp);
// The same at (az + daz, el + del): for steps up to kTrigStep by the angle-sum formulas with sin, cos
// of the step from their Taylor series (first omitted terms d^7/7!, d^6/6! below 1e-19; the result
// within a few 1e-16 of sin, cos), otherwise a fresh makeAngles. The inverse's iterations use it.
constexpr double kTrigStep = 2e-3;  // rad
void advanceAngles(Angles& a, double daz, double del, double s_hp, double c_hp);

// What the terms need from the rate and wind inputs, prepared once per call (not per iteration).
struct ModelPrepared {
    double windup_az = 0.0, windup_el = 0.0;  // tanh(rate / w0)
    double wind_v2 = 0.0;                     // (m/s)^2
    double s_wind = 0.0, c_wind = 1.0;        // sin, cos of the wind direction
};
ModelPrepared prepareModel(const ModelCoefficients& m, const Inputs& in);
// Sum of all model terms at `a`; the partials only with `partials` (0 otherwise).
SkyOffset modelOffset(const ModelCoefficients& m, const Angles& a, const ModelPrepared& w, bool partials = true);

}  // namespace corr
