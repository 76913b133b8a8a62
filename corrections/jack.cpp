#include "corrections/jack.hpp"

#include <cmath>

namespace corr {

const char* statusText(Status s) {
    switch (s) {
        case Status::Ok: return "ok";
        case Status::NoConvergence: return "inverse did not converge";
        case Status::BadInput: return "non-finite input";
    }
    return "unknown";
}

PitchPrepared pitchPrepared(const PitchPolynomial& p) {
    PitchPrepared q;
    q.centre = p.centre_m;
    q.inv_half = 1.0 / p.half_range_m;
    q.a = p.a;
    for (int k = 0; k < kPitchOrder; ++k) q.da[k] = (k + 1) * p.a[k] * q.inv_half;
    for (int k = 1; k < kPitchOrder; ++k) q.curvature += (k + 1) * k * std::fabs(p.a[k]);
    q.curvature *= q.inv_half * q.inv_half;
    return q;
}

namespace {
// dL = u Q(u), Q(u) = a_1 + a_2 u + ... + a_10 u^9, by Horner in w = u^2 on the even and odd halves,
// Q = E(w) + u O(w) (two independent chains of five: half the latency of plain Horner, same accuracy
// for |u| <= 1). The slope d(uQ)/dL = sum k a_k u^(k-1) / h the same way from the prepared da, in
// the same pass (four independent chains).
template <bool kSlope>
inline double pitchAt(const PitchPrepared& p, double length, double& slope) {
    double u = (length - p.centre) * p.inv_half;
    bool clamped = false;
    if (u > 1.0) { u = 1.0; clamped = true; }
    if (u < -1.0) { u = -1.0; clamped = true; }
    const double w = u * u;
    const auto& a = p.a;
    const double e = (((a[8] * w + a[6]) * w + a[4]) * w + a[2]) * w + a[0];
    const double o = (((a[9] * w + a[7]) * w + a[5]) * w + a[3]) * w + a[1];
    if (kSlope) {
        const auto& d = p.da;
        const double de = (((d[8] * w + d[6]) * w + d[4]) * w + d[2]) * w + d[0];
        const double dO = (((d[9] * w + d[7]) * w + d[5]) * w + d[3]) * w + d[1];
        slope = clamped ? 0.0 : de + u * dO;
    }
    return u * (e + u * o);
}
}  // namespace

double pitchCorrection(const PitchPrepared& p, double length, double* slope) {
    double s = 0.0;
    const double d = slope ? pitchAt<true>(p, length, s) : pitchAt<false>(p, length, s);
    if (slope) *slope = s;
    return d;
}

double pitchCorrection(const PitchPolynomial& p, double length, double* slope) {
    return pitchCorrection(pitchPrepared(p), length, slope);
}

namespace {
// dT(x) and its antiderivative G(x) (G(P1) = 0).
inline void profileAt(const ThermalProfile& t, double x, double& dT, double& G) {
    const auto& P = t.pos;
    if (x <= P[0]) {
        dT = t.dt[0];
        G = dT * (x - P[0]);
    } else if (x <= P[1]) {
        dT = t.dt[0] + t.k12 * (x - P[0]);
        G = 0.5 * (x - P[0]) * (t.dt[0] + dT);
    } else if (x <= P[2]) {
        dT = t.dt[1] + t.k23 * (x - P[1]);
        G = t.g2 + 0.5 * (x - P[1]) * (t.dt[1] + dT);
    } else {
        dT = t.dt[2];
        G = t.g3 + dT * (x - P[2]);
    }
}
}  // namespace

ThermalProfile thermalProfile(const std::array<double, 3>& P, const std::array<double, 3>& temp_c, double alpha,
                              double reference_c) {
    ThermalProfile t;
    t.pos = P;
    for (int k = 0; k < 3; ++k) t.dt[k] = temp_c[k] - reference_c;
    t.k12 = (t.dt[1] - t.dt[0]) / (P[1] - P[0]);
    t.k23 = (t.dt[2] - t.dt[1]) / (P[2] - P[1]);
    t.g2 = 0.5 * (P[1] - P[0]) * (t.dt[0] + t.dt[1]);
    t.g3 = t.g2 + 0.5 * (P[2] - P[1]) * (t.dt[1] + t.dt[2]);
    t.alpha = alpha;
    double dT0;
    profileAt(t, 0.0, dT0, t.g0);  // the integral from 0 to L is G(L) - G(0)
    return t;
}

namespace {
inline double thermalAt(const ThermalProfile& t, double length, double& slope) {
    double dT, G;
    profileAt(t, length, dT, G);
    slope = t.alpha * dT;
    return t.alpha * (G - t.g0);
}
}  // namespace

double thermalCorrection(const ThermalProfile& t, double length, double* slope) {
    double s;
    const double d = thermalAt(t, length, s);
    if (slope) *slope = s;
    return d;
}

double thermalCorrection(const std::array<double, 3>& P, const std::array<double, 3>& temp_c, double alpha,
                         double reference_c, double length, double* slope) {
    return thermalCorrection(thermalProfile(P, temp_c, alpha, reference_c), length, slope);
}

double rotationCorrection(double beta_ref, double beta, double screw_pitch_m) {
    double d = beta_ref - beta;
    if (!(d > -kin::kPi && d <= kin::kPi)) d = kin::wrapPi(d);  // fmod only where a wrap is needed
    return d * screw_pitch_m / (2.0 * kin::kPi);
}

JackSlow jackSlow(const JackParams& p, const Inputs& in) {
    JackSlow s;
    for (int i = 0; i < kJacks; ++i) {
        s.thermal[i] = thermalProfile(p.sensor_pos_m[i], in.jack_temp_c[i], p.alpha_per_k, p.reference_c);
        s.pitch[i] = pitchPrepared(p.pitch[i]);
        s.thermal_curvature[i] = std::fabs(p.alpha_per_k) * std::fmax(std::fabs(s.thermal[i].k12), std::fabs(s.thermal[i].k23));
    }
    return s;
}

namespace {
// dL_tot of jack i at encoder length L (rotation passed in: it does not depend on L), its B1 and B2
// parts, and (kSlope) its slope d(dL_tot)/dL.
template <bool kSlope>
inline double jackTotal(const JackSlow& s, bool pitch_on, bool thermal_on, int i, double L, double rot,
                        double& pitch, double& thermal, double& slope, double* pitch_slope = nullptr) {
    double sp = 0.0, st = 0.0;
    pitch = pitch_on ? pitchAt<kSlope>(s.pitch[i], L, sp) : 0.0;
    thermal = thermal_on ? thermalAt(s.thermal[i], L, st) : 0.0;
    if (kSlope) slope = sp + st;
    if (pitch_slope) *pitch_slope = sp;
    return pitch + thermal + rot;
}
double rotationOf(const JackParams& p, const Switches& sw, const Inputs& in, int i) {
    return sw.on(kRotation) ? rotationCorrection(p.beta_ref[i], in.beta[i], p.screw_pitch_m) : 0.0;
}
}  // namespace

void jackTerms(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in, const Lengths& l_enc,
               Values& v) {
    const bool pitch_on = sw.on(kPitch), thermal_on = sw.on(kThermal);
    double unused;
    for (int i = 0; i < kJacks; ++i) {
        const double rot = rotationOf(p, sw, in, i);
        v.dl_rotation[i] = rot;
        v.dl_tot[i] = jackTotal<false>(slow, pitch_on, thermal_on, i, l_enc[i], rot, v.dl_pitch[i], v.dl_thermal[i],
                                       unused);
    }
}

void jackForward(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in, const Lengths& l_enc,
                 Lengths& l_act, Values& v) {
    jackTerms(p, slow, sw, in, l_enc, v);
    for (int i = 0; i < kJacks; ++i) l_act[i] = l_enc[i] + v.dl_tot[i];
}

Status jackInverse(const JackParams& p, const JackSlow& slow, const Switches& sw, const Inputs& in,
                   const Lengths& l_act, Lengths& l_enc, Values& v, const Lengths* dl0) {
    // The fixed point L = L_act - dL(L) contracts (|d dL/dL| <= ~0.01: the parser bounds the pitch
    // slope, alpha dT ~ 1e-4); each step is taken in Newton form, L -= F / (1 + dL'), which needs one
    // evaluation less than the plain step for the same 1e-10 m. Value and slope come from one pass
    // (pitchAt), the slope only where a step follows (the value is the same with or without it): the
    // check after the last step needs none, and none at all where the remainder bound certifies the
    // step (jack.hpp): from a warm start, one evaluation per jack. Jack by jack: the six are
    // independent, so their (latency-bound) evaluations overlap in the processor all the same.
    for (int i = 0; i < kJacks; ++i)
        if (!std::isfinite(l_act[i]) || !std::isfinite(in.beta[i])) {
            l_enc = l_act;
            return Status::BadInput;
        }
    const bool pitch_on = sw.on(kPitch), thermal_on = sw.on(kThermal);
    bool ok = true;
    int worst = 0;
    for (int i = 0; i < kJacks; ++i) {
        const double rot = rotationOf(p, sw, in, i);
        const double target = l_act[i];
        const PitchPrepared& pp = slow.pitch[i];
        // Half the curvature bound of dL_tot where B1 is not clamped (B2's slope is continuous).
        const double half_m = 0.5 * ((pitch_on ? pp.curvature : 0.0) + (thermal_on ? slow.thermal_curvature[i] : 0.0));
        auto side = [&pp](double L) {  // B1's regime: clamped below, inside, clamped above
            const double u = (L - pp.centre) * pp.inv_half;
            return u > 1.0 ? 1 : u < -1.0 ? -1 : 0;
        };
        double& pitch = v.dl_pitch[i];
        double& thermal = v.dl_thermal[i];
        double L = target, slope = 0.0, sp = 0.0;
        if (dl0 && std::fabs((*dl0)[i]) < 0.01) L -= (*dl0)[i];  // warm start (one beyond 1 cm is ignored)
        double d = jackTotal<true>(slow, pitch_on, thermal_on, i, L, rot, pitch, thermal, slope, &sp);
        bool have_slope = true;
        int it = 0;
        for (;; ++it) {
            const double f = L + d - target;
            const bool converged = std::fabs(f) <= kJackTolerance;
            if (converged && !have_slope) break;
            if (!converged && it == kJackMaxIterations) {  // the last iterate stays consistent with v.dl_*
                ok = false;
                break;
            }
            if (!have_slope) jackTotal<true>(slow, pitch_on, thermal_on, i, L, rot, pitch, thermal, slope, &sp);
            const double den = 1.0 + slope;
            const bool newton = den > 0.5 && den < 1.5;
            const double step = newton ? -f / den : -f;  // plain fixed-point step if the slope is odd
            // Newton's remainder: |F(L + step)| <= curvature/2 step^2 when dL's slope is Lipschitz
            // between the ends (one side of B1's clamp): then the end needs no evaluation. Taken also
            // from a start already within the tolerance (a warm start), as it costs no evaluation.
            if (newton && half_m * step * step <= 0.1 * kJackTolerance && (!pitch_on || side(L) == side(L + step))) {
                pitch += sp * step;
                thermal += (slope - sp) * step;
                L += step;
                d = pitch + thermal + rot;
                ++it;
                break;
            }
            if (converged) break;
            L += step;
            d = jackTotal<false>(slow, pitch_on, thermal_on, i, L, rot, pitch, thermal, slope);
            have_slope = false;
        }
        l_enc[i] = L;
        v.dl_rotation[i] = rot;
        v.dl_tot[i] = d;
        if (it > worst) worst = it;
    }
    v.jack_iterations = worst;
    return ok ? Status::Ok : Status::NoConvergence;
}

void coneParams(const kin::GeometryParams& reference, const JackParams& p, double cone_temp_c,
                kin::GeometryParams& out) {
    out = reference;
    const double s = 1.0 + p.cone_alpha_per_k * (cone_temp_c - p.cone_reference_c);
    for (int i = 0; i < kJacks; ++i) {
        out.base[i][0] = reference.base[i][0] * s;
        out.base[i][1] = reference.base[i][1] * s;
    }
}

kin::GeometryError coneGeometry(const kin::GeometryParams& reference, const JackParams& p, double cone_temp_c,
                                kin::Geometry& out) {
    kin::GeometryParams shifted;
    coneParams(reference, p, cone_temp_c, shifted);
    return kin::buildGeometry(shifted, out);
}

bool coneTemperature(const double* temps_c, int n, double& mean_c) {
    double sum = 0.0;
    int k = 0;
    for (int i = 0; i < n; ++i)
        if (std::isfinite(temps_c[i])) { sum += temps_c[i]; ++k; }
    if (k == 0) return false;
    mean_c = sum / k;
    return true;
}

}  // namespace corr
