#include "corrections/telescope.hpp"

#include <cmath>

namespace corr {

using kin::kArcsec;
using kin::kPi;

double waterVapourHpa(const RefractionParams& r, const Weather& w) {
    const double psat = r.sat_c0 * std::pow(10.0, r.sat_c1 * w.temp_c / (r.sat_c2 + w.temp_c));
    return w.humidity_pct / 100.0 * psat;
}

double radioRef0(const RefractionParams& r, const Weather& w) {
    const double T = w.temp_c + 273.15;
    const double N = 1.0 + (r.k_dry * w.pressure_hpa + r.k_wet * waterVapourHpa(r, w) / T) / T;
    return (N * N - 1.0) / (2.0 * N * N);
}

double opticalScale(const RefractionParams& r, const Weather& w) {
    return r.optical_factor * (w.pressure_hpa / 1013.2) * (283.15 / (w.temp_c + 273.15));
}

double radioRefraction(double ref0, double el) { return ref0 * std::cos(el) / std::sin(el); }

double opticalRefraction(double scale, double el) {
    const double t = std::cos(el) / std::sin(el);  // tan z
    return scale * (60.101 * t - 0.0668 * t * t * t) * kArcsec;
}

namespace {

// Cheap wraps (no fmod, which costs more than the rest of an IT lookup): exact for the usual
// inputs within a turn or two, floor() for the rest.
inline double wrapTurn(double a) {  // [0, 2 pi)
    constexpr double kTwoPi = 2 * kPi;
    if (a >= 0 && a < kTwoPi) return a;
    double r = a - kTwoPi * std::floor(a / kTwoPi);
    return (r >= kTwoPi || r < 0) ? 0.0 : r;
}
inline double wrapHalf(double a) {  // [-pi, pi)
    return wrapTurn(a + kPi) - kPi;
}

// Position of x on a strictly increasing axis: lower node i, upper node i1, fraction t and dt/dx
// (0 where clamped).
struct AxisPos {
    int i = 0, i1 = 0;
    double t = 0.0, dt = 0.0;
};

// Bins over [x0, x[n-1]] and the cell each bin starts in; the widths' reciprocals; for Az also the
// wrap cell n-1 from the last node to the first + 2 pi.
ItAxis prepareAxis(const double* x, int n, bool wraps) {
    ItAxis q;
    q.x0 = x[0];
    if (n <= 1) return q;
    for (int k = 0; k + 1 < n; ++k) q.inv_w[k] = 1.0 / (x[k + 1] - x[k]);
    if (wraps) q.inv_w[n - 1] = 1.0 / (x[0] + 2 * kPi - x[n - 1]);
    q.bins_per_rad = kItBins / (x[n - 1] - x[0]);
    int k = 0;
    for (int b = 0; b < kItBins; ++b) {
        const double start = x[0] + b / q.bins_per_rad;
        while (k + 2 < n && x[k + 1] <= start) ++k;
        q.cell[b] = static_cast<unsigned char>(k);
    }
    return q;
}

AxisPos clampedAxis(const double* x, int n, const ItAxis& q, double v) {
    AxisPos p;
    if (n <= 1 || !(v > x[0])) return p;  // also catches NaN
    if (v >= x[n - 1]) {
        p.i = p.i1 = n - 1;
        return p;
    }
    // The bin's cell, then walk: 0-1 steps unless a cell is narrower than a bin; bounded by n.
    const double fb = (v - q.x0) * q.bins_per_rad;  // clamped before the conversion
    int lo = q.cell[fb > 0 ? (fb < kItBins ? static_cast<int>(fb) : kItBins - 1) : 0];
    if (lo > n - 2) lo = n - 2;
    while (lo > 0 && v < x[lo]) --lo;
    while (lo < n - 2 && v >= x[lo + 1]) ++lo;
    p.i = lo;  // x[lo] <= v < x[lo + 1]
    p.i1 = lo + 1;
    p.dt = q.inv_w[lo];
    p.t = (v - x[lo]) * p.dt;
    return p;
}

AxisPos azimuthAxis(const double* x, int n, const ItAxis& q, double az) {
    AxisPos p;
    if (n <= 1 || !std::isfinite(az)) return p;
    const double a = wrapTurn(az - x[0]) + x[0];  // in [x0, x0 + 2 pi)
    if (a >= x[n - 1]) {  // the wrap segment from the last node to the first + 2 pi
        p.i = n - 1;
        p.i1 = 0;
        p.dt = q.inv_w[n - 1];
        p.t = (a - x[n - 1]) * p.dt;
        return p;
    }
    return clampedAxis(x, n, q, a);
}

}  // namespace

ItPrepared itPrepared(const InterpolationTable& t) {
    ItPrepared q;
    q.az = prepareAxis(t.az.data(), t.n_az, true);
    q.el = prepareAxis(t.el.data(), t.n_el, false);
    q.pol = prepareAxis(t.pol.data(), t.n_pol, false);
    return q;
}

ItSample interpolate(const InterpolationTable& t, double az, double el, double hexpol) {
    return interpolate(t, itPrepared(t), az, el, hexpol);
}

ItSample interpolate(const InterpolationTable& t, const ItPrepared& q, double az, double el, double hexpol) {
    const AxisPos pa = azimuthAxis(t.az.data(), t.n_az, q.az, az);
    const AxisPos pe = clampedAxis(t.el.data(), t.n_el, q.el, el);
    const AxisPos pp = clampedAxis(t.pol.data(), t.n_pol, q.pol, hexpol);
    // Reduce along hexpol (4 corner pairs), then El (2), then Az (1); partials from the differences.
    double z[2][2], e[2][2];  // [az corner][el corner] after the hexpol step
    const int ia[2] = {pa.i, pa.i1}, ie[2] = {pe.i, pe.i1};
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            const int k0 = InterpolationTable::index(ia[i], ie[j], pp.i);
            const int k1 = InterpolationTable::index(ia[i], ie[j], pp.i1);
            const double z0 = t.daz[k0], z1 = t.daz[k1], e0 = t.del[k0], e1 = t.del[k1];  // in double
            z[i][j] = z0 + pp.t * (z1 - z0);
            e[i][j] = e0 + pp.t * (e1 - e0);
        }
    ItSample s;
    double za[2], ea[2];  // per Az corner, after the El step
    for (int i = 0; i < 2; ++i) {
        za[i] = z[i][0] + pe.t * (z[i][1] - z[i][0]);
        ea[i] = e[i][0] + pe.t * (e[i][1] - e[i][0]);
    }
    s.daz = za[0] + pa.t * (za[1] - za[0]);
    s.del = ea[0] + pa.t * (ea[1] - ea[0]);
    s.daz_az = (za[1] - za[0]) * pa.dt;
    s.del_az = (ea[1] - ea[0]) * pa.dt;
    const double wa0 = 1 - pa.t;
    s.daz_el = (wa0 * (z[0][1] - z[0][0]) + pa.t * (z[1][1] - z[1][0])) * pe.dt;
    s.del_el = (wa0 * (e[0][1] - e[0][0]) + pa.t * (e[1][1] - e[1][0])) * pe.dt;
    return s;
}

namespace {

// What stays constant while the inverse iterates: refraction coefficient, hexpol trig, windup.
struct Prepared {
    bool refraction = false, optical = false, ot = false, it = false, model = false;
    double ref_coeff = 0.0;
    double s_hp = 0.0, c_hp = 1.0;
    ModelPrepared model_in;
    const ItPrepared* it_axes = nullptr;
};

Prepared prepare(const TelescopeParams& p, const TelescopeSlow& slow, const Switches& sw, const Inputs& in) {
    Prepared q;
    q.optical = sw.mode == Mode::Optical;
    q.refraction = sw.on(kRefraction);
    q.ot = q.optical && sw.on(kOt);
    q.it = sw.on(kIt);
    q.model = sw.on(kModel);
    if (q.refraction) q.ref_coeff = q.optical ? slow.optical_scale : slow.radio_ref0;
    q.s_hp = std::sin(in.hexpol);
    q.c_hp = std::cos(in.hexpol);
    if (q.model) {
        q.model_in = slow.model;
        q.model_in.windup_az = std::tanh(in.az_rate / p.model.windup_rate);
        q.model_in.windup_el = std::tanh(in.el_rate / p.model.windup_rate);
    }
    q.it_axes = &slow.it;
    return q;
}

// The corrections at `a` into v; with `jacobian` also their partials in s.j (the feedback path and
// the inverse's final check need none).
TelescopeSample evaluate(const TelescopeParams& p, const Prepared& q, const Angles& a, Values& v, bool jacobian) {
    const double cmin = std::cos(kSecLimitEl);
    const bool open = a.c_el > cmin;
    const double sec = 1.0 / (open ? a.c_el : cmin);
    const double dsec = open ? a.s_el * sec * sec : 0.0;  // d sec / d El
    TelescopeSample s;
    v.del_refraction = 0.0;
    if (q.refraction) {
        // True minus mount = -R: the mount sees the apparent (raised) direction.
        const double inv_s = 1.0 / a.s_el;
        const double t = a.c_el * inv_s;  // cot El = tan z
        if (q.optical) {
            v.del_refraction = -q.ref_coeff * (60.101 * t - 0.0668 * t * t * t) * kArcsec;
            if (jacobian) s.j[1][1] += q.ref_coeff * (60.101 - 3 * 0.0668 * t * t) * kArcsec * (inv_s * inv_s);
        } else {
            v.del_refraction = -q.ref_coeff * t;
            if (jacobian) s.j[1][1] += q.ref_coeff * (inv_s * inv_s);
        }
    }
    v.daz_ot = v.del_ot = 0.0;
    if (q.ot) {
        const double xi = p.ot.hx * a.c_ap + p.ot.hy * a.s_ap;
        const double eta = p.ot.hy * a.c_ap - p.ot.hx * a.s_ap;
        v.daz_ot = xi * sec;
        v.del_ot = eta;
        if (jacobian) {
            s.j[0][0] += eta * sec;
            s.j[0][1] += xi * dsec;
            s.j[1][0] += -xi;
        }
    }
    v.daz_it = v.del_it = 0.0;
    if (q.it) {
        const ItSample t = interpolate(p.it, *q.it_axes, a.az, a.el, a.hexpol);
        v.daz_it = t.daz;
        v.del_it = t.del;
        if (jacobian) {
            s.j[0][0] += t.daz_az;
            s.j[0][1] += t.daz_el;
            s.j[1][0] += t.del_az;
            s.j[1][1] += t.del_el;
        }
    }
    v.daz_model = v.del_model = 0.0;
    if (q.model) {
        const SkyOffset o = modelOffset(p.model, a, q.model_in, jacobian);
        v.daz_model = o.xi * sec;
        v.del_model = o.eta;
        if (jacobian) {
            s.j[0][0] += o.xi_az * sec;
            s.j[0][1] += o.xi_el * sec + o.xi * dsec;
            s.j[1][0] += o.eta_az;
            s.j[1][1] += o.eta_el;
        }
    }
    // B11, B12 (with the model terms added to both sums).
    v.daz_tot = v.daz_ot + v.daz_it + v.daz_model;
    v.del_tot = v.del_refraction + v.del_ot + v.del_it + v.del_model;
    s.daz = v.daz_tot;
    s.del = v.del_tot;
    return s;
}

}  // namespace

TelescopeSlow telescopeSlow(const TelescopeParams& p, const Inputs& in) {
    TelescopeSlow s;
    s.radio_ref0 = radioRef0(p.refraction, in.weather);
    s.optical_scale = opticalScale(p.refraction, in.weather);
    s.model = prepareModel(p.model, in);
    s.it = itPrepared(p.it);
    return s;
}

TelescopeSample telescopeSample(const TelescopeParams& p, const Switches& sw, const Inputs& in, double az, double el,
                                Values* v) {
    Values tmp;
    const TelescopeSlow slow = telescopeSlow(p, in);
    const Prepared q = prepare(p, slow, sw, in);
    return evaluate(p, q, makeAngles(az, el, in.hexpol, q.s_hp, q.c_hp), v ? *v : tmp, true);
}

void telescopeForward(const TelescopeParams& p, const TelescopeSlow& slow, const Switches& sw, const Inputs& in,
                      double az, double el, double& az_act, double& el_act, Values& v) {
    const Prepared q = prepare(p, slow, sw, in);
    const TelescopeSample s = evaluate(p, q, makeAngles(az, el, in.hexpol, q.s_hp, q.c_hp), v, false);
    az_act = wrapTurn(az + s.daz);
    el_act = el + s.del;
}

Status telescopeInverse(const TelescopeParams& p, const TelescopeSlow& slow, const Switches& sw, const Inputs& in,
                        double az_act, double el_act, double& az, double& el, Values& v, double daz0, double del0) {
    if (!std::isfinite(az_act) || !std::isfinite(el_act) || !std::isfinite(in.hexpol)) return Status::BadInput;
    if (!std::isfinite(daz0) || !std::isfinite(del0)) daz0 = del0 = 0.0;
    const Prepared q = prepare(p, slow, sw, in);
    double x = az_act - daz0, y = el_act - del0;
    Angles a = makeAngles(x, y, in.hexpol, q.s_hp, q.c_hp);
    Status st = Status::NoConvergence;
    int steps = 0;
    for (int it = 0; it <= kTelescopeMaxIterations; ++it) {
        // The Jacobian only where a step is expected: at the start (a warm start too is a step
        // away when tracking), and after a check that failed (then the point is evaluated again).
        TelescopeSample s = evaluate(p, q, a, v, it == 0);
        const double fx = wrapHalf(x + s.daz - az_act);
        const double fy = y + s.del - el_act;
        if (!std::isfinite(fx) || !std::isfinite(fy)) break;
        if (std::fabs(fx) <= kTelescopeTolerance && std::fabs(fy) <= kTelescopeTolerance) {
            st = Status::Ok;
            break;
        }
        if (it == kTelescopeMaxIterations) break;
        if (it > 0) s = evaluate(p, q, a, v, true);  // the same values, with the Jacobian
        // Newton step with J = I + d(corrections)/d(az, el); fixed-point step if J is near singular.
        const double ja = 1 + s.j[0][0], jb = s.j[0][1], jc = s.j[1][0], jd = 1 + s.j[1][1];
        const double det = ja * jd - jb * jc;
        double dx = -fx, dy = -fy;
        if (std::fabs(det) > 1e-3) {
            dx = -(jd * fx - jb * fy) / det;
            dy = -(-jc * fx + ja * fy) / det;
        }
        x += dx;
        y += dy;
        advanceAngles(a, dx, dy, q.s_hp, q.c_hp);
        ++steps;
    }
    v.telescope_iterations = steps;
    az = wrapTurn(x);
    el = y;
    return st;
}

}  // namespace corr
