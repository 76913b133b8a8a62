// Telescope-level corrections (seed Appendix B, B6-B9, B11, B12, B14, B15): radio and optical
// refraction, OT collimation, the interpolation table, the model terms, their sums, the feedback
// path (Az_act = Az~ + dAz_tot) and its inverse on the command path. Pure functions, no heap.
#pragma once
#include "corrections/model.hpp"

namespace corr {

// B6 and B7 constants; `weather` holds the annual means the seed uses (live values may replace them).
struct RefractionParams {
    Weather weather;
    double k_dry = 7.8e-5;   // K/hPa
    double k_wet = 0.39;     // K^2/hPa
    double sat_c0 = 6.1078;  // hPa
    double sat_c1 = 7.5;
    double sat_c2 = 237.3;   // C
    // B7 scale. The seed prints 1.2, which puts B7 24% above Seidelmann's and ERFA's values at
    // standard conditions; 1.0 reproduces them (docs/corrections.md). The file may set it.
    double optical_factor = 1.0;
};

// Water-vapour pressure (hPa) from relative humidity: H/100 c0 10^(c1 T/(c2 + T)), T in C.
double waterVapourHpa(const RefractionParams& r, const Weather& w);
// B6: ref0 = (N^2 - 1)/(2 N^2), N = 1 + (k_dry P + k_wet w_v / T)/T (the printed sign corrected: docs/corrections.md), T in K.
double radioRef0(const RefractionParams& r, const Weather& w);
// B7 factor: optical_factor P/1013.2 283.15/T (T in K).
double opticalScale(const RefractionParams& r, const Weather& w);
// Refraction R (rad, > 0 above the horizon): how much it raises the apparent elevation.
// Radio: ref0 / tan El. Optical: scale (60.101" tan z - 0.0668" tan^3 z), z = 90 deg - El.
double radioRefraction(double ref0, double el);
double opticalRefraction(double scale, double el);

// B8/B9 with tilts (H_x, H_y) (rad): on-sky offset; dAz_OT = xi / cos El.
struct OtTilt {
    double hx = 0.0, hy = 0.0;
};

// Interpolation table on a grid in (Az, El, hexpol), each axis strictly increasing with its own
// spacing. Az wraps at 360 deg (between the last node and the first + 360 deg); El and hexpol are
// clamped at the edges. Values: dAz (coordinate correction) and dEl, rad, stored as float: a node
// within the file's range (+-3600") is rounded by at most 2^-24 of 3600" = 2.1e-4" (1.0e-9 rad),
// and trilinear weights are convex, so an interpolated value is within 2.1e-4" of the double
// table's (test CorrIt.FloatNodesWithinAMilliArcsec). Halves a set: 235 kB instead of 471 kB.
// HEX_SMALL_RAM (the STM32H7-class build, docs/mcu.md): a table of up to 37 x 16 x 7 nodes (10 deg in
// Az, 6 deg in El, 30 deg in hexpol over the whole sky), 33 kB a set instead of 235 kB; a finer file is
// refused by the parser ("axis 'az_deg' needs 1..37 values").
#if defined(HEX_SMALL_RAM) && HEX_SMALL_RAM
constexpr int kItMaxAz = 37, kItMaxEl = 16, kItMaxPol = 7;
#else
constexpr int kItMaxAz = 73, kItMaxEl = 31, kItMaxPol = 13;
#endif
constexpr int kItMaxNodes = kItMaxAz * kItMaxEl * kItMaxPol;
using ItValue = float;
struct InterpolationTable {
    int n_az = 1, n_el = 1, n_pol = 1;
    std::array<double, kItMaxAz> az{};   // rad, in [0, 2 pi), span < 2 pi
    std::array<double, kItMaxEl> el{};   // rad
    std::array<double, kItMaxPol> pol{}; // rad
    std::array<ItValue, kItMaxNodes> daz{}, del{};
    static int index(int ia, int ie, int ip) { return (ip * kItMaxEl + ie) * kItMaxAz + ia; }
};
struct ItSample {
    double daz = 0.0, del = 0.0;
    double daz_az = 0.0, daz_el = 0.0, del_az = 0.0, del_el = 0.0;  // partials (rad/rad)
};
// An IT axis prepared once per set (TelescopeSlow): the reciprocal cell widths and, over kItBins
// equal bins of the axis' span, the cell where each bin starts, so that a lookup lands on or one
// cell before its cell (then walks) and has no division. Only indices below the table's own n are
// ever used: a stale preparation gives wrong weights, never an access outside the table.
constexpr int kItBins = 128;
static_assert(kItMaxAz >= kItMaxEl && kItMaxAz >= kItMaxPol && kItMaxAz <= 255, "ItAxis sizes");
struct ItAxis {
    double x0 = 0.0, bins_per_rad = 0.0;
    std::array<double, kItMaxAz> inv_w{};  // 1/rad, cell k = [x_k, x_k+1]; Az: cell n-1 is the wrap cell
    std::array<unsigned char, kItBins> cell{};
};
struct ItPrepared {
    ItAxis az, el, pol;
};
ItPrepared itPrepared(const InterpolationTable& t);
ItSample interpolate(const InterpolationTable& t, const ItPrepared& q, double az, double el, double hexpol);
// The same, preparing the axes on each call (tests, tools).
ItSample interpolate(const InterpolationTable& t, double az, double el, double hexpol);

struct TelescopeParams {
    RefractionParams refraction;
    OtTilt ot;
    ModelCoefficients model;
    InterpolationTable it;
};

// Within this of the zenith the coordinate form dAz = xi / cos El is evaluated with the cosine of
// this elevation (the coordinate form itself breaks down there; it keeps the inverse regular).
constexpr double kSecLimitEl = 89.5 * kin::kDeg;

// What the telescope corrections need from the slow inputs (weather, wind) and the set: computed at
// 1 Hz and whenever the set changes (Servo::slowUpdate, a set swap), not every tick: B6 alone is a
// pow() and a dozen divisions. The overloads below without it compute it on each call (tests, tools).
struct TelescopeSlow {
    double radio_ref0 = 0.0;     // radioRef0 at in.weather
    double optical_scale = 0.0;  // opticalScale at in.weather
    ModelPrepared model;         // wind terms; the windup rates are taken per call
    ItPrepared it;               // the IT's axes (depend on the set only)
};
TelescopeSlow telescopeSlow(const TelescopeParams& p, const Inputs& in);

// Feedback path (B11, B12, B14, B15): corrections at the mount position (az, el) from the kinematics;
// fills the telescope part of v and returns the actual position.
void telescopeForward(const TelescopeParams& p, const TelescopeSlow& slow, const Switches& sw, const Inputs& in,
                      double az, double el, double& az_act, double& el_act, Values& v);
inline void telescopeForward(const TelescopeParams& p, const Switches& sw, const Inputs& in, double az, double el,
                             double& az_act, double& el_act, Values& v) {
    telescopeForward(p, telescopeSlow(p, in), sw, in, az, el, az_act, el_act, v);
}

// Command path: the mount position whose actual position is (az_act, el_act). Newton iteration on
// Az~ + dAz(Az~, El~) = Az_act, El~ + dEl = El_act with the analytic 2x2 Jacobian of the corrections
// (a plain fixed-point step where it is singular), at most kTelescopeMaxIterations steps, to
// kTelescopeTolerance. v gets the terms at the solution; on failure az/el hold the last iterate.
// The iteration starts at (az_act - daz0, el_act - del0): 0, 0 (cold), or the correction of the
// previous tick's solution, which saves one evaluation when tracking (the result moves by less
// than the tolerance). Between iterations sin and cos of Az and El are advanced by the angle-sum
// formulas (steps below 2e-3 rad; a fresh sincos otherwise), to within 1e-15 of sin and cos.
constexpr int kTelescopeMaxIterations = 5;
constexpr double kTelescopeTolerance = 1e-5 * kin::kArcsec;  // rad
Status telescopeInverse(const TelescopeParams& p, const TelescopeSlow& slow, const Switches& sw, const Inputs& in,
                        double az_act, double el_act, double& az, double& el, Values& v, double daz0 = 0.0,
                        double del0 = 0.0);
inline Status telescopeInverse(const TelescopeParams& p, const Switches& sw, const Inputs& in, double az_act,
                               double el_act, double& az, double& el, Values& v) {
    return telescopeInverse(p, telescopeSlow(p, in), sw, in, az_act, el_act, az, el, v);
}

// The corrections (dAz_tot, dEl_tot) and their Jacobian at one point, for tests and tools.
struct TelescopeSample {
    double daz = 0.0, del = 0.0;
    double j[2][2] = {{0, 0}, {0, 0}};  // d(daz, del)/d(az, el)
};
TelescopeSample telescopeSample(const TelescopeParams& p, const Switches& sw, const Inputs& in, double az,
                                double el, Values* v = nullptr);

}  // namespace corr
