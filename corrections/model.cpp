#include "corrections/model.hpp"

#include <cmath>

namespace corr {

Angles makeAngles(double az, double el, double hexpol, double s_hp, double c_hp) {
    Angles a;
    a.az = az;
    a.el = el;
    a.hexpol = hexpol;
    a.s_az = std::sin(az);
    a.c_az = std::cos(az);
    a.s_el = std::sin(el);
    a.c_el = std::cos(el);
    a.s_ap = a.s_az * c_hp + a.c_az * s_hp;
    a.c_ap = a.c_az * c_hp - a.s_az * s_hp;
    return a;
}

namespace {
void advanceTrig(double& s, double& c, double d) {
    const double d2 = d * d;
    const double sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0));
    const double cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0);
    const double s1 = s * cd + c * sd;
    c = c * cd - s * sd;
    s = s1;
}
}  // namespace

void advanceAngles(Angles& a, double daz, double del, double s_hp, double c_hp) {
    if (!(std::fabs(daz) <= kTrigStep && std::fabs(del) <= kTrigStep)) {
        a = makeAngles(a.az + daz, a.el + del, a.hexpol, s_hp, c_hp);
        return;
    }
    a.az += daz;
    a.el += del;
    advanceTrig(a.s_az, a.c_az, daz);
    advanceTrig(a.s_el, a.c_el, del);
    a.s_ap = a.s_az * c_hp + a.c_az * s_hp;
    a.c_ap = a.c_az * c_hp - a.s_az * s_hp;
}

ModelPrepared prepareModel(const ModelCoefficients& m, const Inputs& in) {
    ModelPrepared w;
    w.windup_az = std::tanh(in.az_rate / m.windup_rate);
    w.windup_el = std::tanh(in.el_rate / m.windup_rate);
    w.wind_v2 = in.wind_speed_mps * in.wind_speed_mps;
    w.s_wind = std::sin(in.wind_from);
    w.c_wind = std::cos(in.wind_from);
    return w;
}

SkyOffset modelOffset(const ModelCoefficients& m, const Angles& a, const ModelPrepared& w, bool partials) {
    // sin, cos of 2 El and 2 Az by the double-angle formulas from the shared ones.
    const double sA = a.s_az, cA = a.c_az, sE = a.s_el, cE = a.c_el;
    const double s2E = 2 * sE * cE, c2E = cE * cE - sE * sE;
    const double s2A = 2 * sA * cA, c2A = cA * cA - sA * sA;
    // Cone tilt (North, East): the small rotation w = (-AN, AW, 0) of the mount frame.
    const double tx = m.aw * cA - m.an * sA;
    // Collimation in the platform frame (rotates with ObsPol = Az + hexpol).
    const double cxi = m.ca_x * a.c_ap + m.ca_y * a.s_ap;
    const double ceta = m.ca_y * a.c_ap - m.ca_x * a.s_ap;
    const bool wind = m.kx != 0.0 || m.ke != 0.0;
    const double v2 = w.wind_v2;
    const double sd = sA * w.c_wind - cA * w.s_wind, cd = cA * w.c_wind + sA * w.s_wind;  // sin, cos (Az - Az_w)
    SkyOffset o;
    o.xi = m.ca;                                           // constants (zero partials)
    o.eta = m.ie;
    o.xi += m.ia * cE;                                     // cone azimuth misorientation
    o.xi += sE * tx;                                       // cone tilt
    o.eta += -(m.an * cA + m.aw * sA);
    o.xi += cxi;                                           // collimation
    o.eta += ceta;
    o.xi += m.npae * sE;                                   // tilt-axis skew
    o.eta += m.gc * cE + m.gs * sE;                        // gravity
    o.xi += m.tc * c2E + m.ts * s2E;                       // 2-phi twist
    o.xi += m.hp_xi * a.hexpol;                            // linear in hexpol
    o.eta += m.hp_eta * a.hexpol;
    o.xi += m.wa * cE * w.windup_az;                       // jack-encoder windup
    o.eta += m.we * w.windup_el;
    o.xi += m.ea * cE * c2A;                               // encoder alignment
    o.eta += m.ee * c2E;
    if (wind) {                                            // wind
        o.xi += m.kx * v2 * sd * sd;
        o.eta += m.ke * v2 * cd * cd;
    }
    if (!partials) return o;
    // The same terms' partials, in the same order (rates are inputs: the windup terms have no Az/El
    // derivative besides cos El).
    o.xi_el += -m.ia * sE;
    o.xi_az += sE * (-m.aw * sA - m.an * cA);
    o.xi_el += cE * tx;
    o.eta_az += m.an * sA - m.aw * cA;
    o.xi_az += ceta;
    o.eta_az += -cxi;
    o.xi_el += m.npae * cE;
    o.eta_el += -m.gc * sE + m.gs * cE;
    o.xi_el += -2 * m.tc * s2E + 2 * m.ts * c2E;
    o.xi_el += -m.wa * sE * w.windup_az;
    o.xi_az += -2 * m.ea * cE * s2A;
    o.xi_el += -m.ea * sE * c2A;
    o.eta_el += -2 * m.ee * s2E;
    if (wind) {
        o.xi_az += 2 * m.kx * v2 * sd * cd;
        o.eta_az += -2 * m.ke * v2 * sd * cd;
    }
    return o;
}

}  // namespace corr
