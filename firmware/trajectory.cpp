#include "firmware/trajectory.hpp"

#include <cmath>

namespace fw {

kin::Pose setpointPose(const kin::Geometry& g, const Setpoint& sp) {
    kin::Pose p = kin::poseFromMount(g, sp.angles);
    p.t.z() += sp.lift_m;
    return p;
}

double Profile::rampTimeFor(double v) const {
    const double by_a = kin::kPi * v / (2 * m_a);
    const double by_j = kin::kPi * std::sqrt(v / (2 * m_j));
    return by_a > by_j ? by_a : by_j;
}

void Profile::plan(double distance, double vmax, double amax, double jmax) {
    m_D = distance > 0 ? distance : 0;
    m_a = amax > 0 ? amax : 1e-9;
    m_j = jmax > 0 ? jmax : 1e-9;
    m_stopping = false;
    double v = vmax > 0 ? vmax : 1e-9;
    double ta = rampTimeFor(v);
    if (v * ta > m_D) {
        // Never reaches vmax: the largest v with v * ta(v) = D, by bisection (ta(v) is monotonic).
        double lo = 0, hi = v;
        for (int k = 0; k < 60; ++k) {
            const double mid = 0.5 * (lo + hi);
            if (mid * rampTimeFor(mid) > m_D) hi = mid;
            else lo = mid;
        }
        v = lo;
        ta = rampTimeFor(v);
    }
    m_v = v;
    m_ta = ta;
    m_tc = v > 0 ? (m_D - v * ta) / v : 0;
    if (m_tc < 0) m_tc = 0;
    m_T = m_D > 0 ? 2 * m_ta + m_tc : 0;
}

namespace {
// Half-cosine ramp from rest to v over ta: distance and speed at u in [0, ta].
double rampPos(double v, double ta, double u) { return ta > 0 ? 0.5 * v * (u - ta / kin::kPi * std::sin(kin::kPi * u / ta)) : 0; }
double rampVel(double v, double ta, double u) { return ta > 0 ? 0.5 * v * (1 - std::cos(kin::kPi * u / ta)) : v; }
}  // namespace

double Profile::position(double t) const {
    if (m_stopping && t >= m_t0) {
        const double u = t - m_t0 < m_ts ? t - m_t0 : m_ts;
        if (m_ts <= 0) return m_s0;
        return m_s0 + 0.5 * m_v0 * (u + m_ts / kin::kPi * std::sin(kin::kPi * u / m_ts));
    }
    if (t <= 0) return 0;
    if (t >= m_T) return m_D;
    if (t < m_ta) return rampPos(m_v, m_ta, t);
    if (t < m_ta + m_tc) return 0.5 * m_v * m_ta + m_v * (t - m_ta);
    return m_D - rampPos(m_v, m_ta, m_T - t);
}

double Profile::velocity(double t) const {
    if (m_stopping && t >= m_t0) {
        if (t - m_t0 >= m_ts || m_ts <= 0) return 0;
        return 0.5 * m_v0 * (1 + std::cos(kin::kPi * (t - m_t0) / m_ts));
    }
    if (t <= 0 || t >= m_T) return 0;
    if (t < m_ta) return rampVel(m_v, m_ta, t);
    if (t < m_ta + m_tc) return m_v;
    return rampVel(m_v, m_ta, m_T - t);
}

void Profile::stopAt(double t) {
    if (m_stopping || t >= m_T) return;
    if (t < 0) t = 0;
    const double v = velocity(t);
    m_s0 = position(t);
    m_v0 = v;
    m_t0 = t;
    m_ts = v > 0 ? rampTimeFor(v) : 0;
    m_stopping = true;
    m_T = t + m_ts;
    m_D = m_s0 + 0.5 * m_v0 * m_ts;  // where it comes to rest
}

void Segment::lift(double z0, double z1, double speed_mps, double accel_mps2, double jerk_mps3) {
    m_kind = SegmentKind::Lift;
    m_z0 = z0;
    m_z1 = z1;
    m_distance = std::fabs(z1 - z0);
    m_a = m_b = kin::MountAngles{0, kin::kPi / 2, 0};
    m_profile.plan(m_distance, speed_mps, accel_mps2, jerk_mps3);
}

void Segment::slew(const kin::MountAngles& a, const kin::MountAngles& b, double rate, double accel, double jerk) {
    m_kind = SegmentKind::Slew;
    m_a = a;
    m_b = b;
    m_geo = kin::Geodesic(a, b);
    m_distance = std::fmax(m_geo.angle(), std::fabs(b.hexpol - a.hexpol));
    m_profile.plan(m_distance, rate, accel, jerk);
}

Setpoint Segment::at(double t) const {
    Setpoint sp;
    const double s = m_distance > 0 ? m_profile.position(t) / m_distance : 1.0;
    if (m_kind == SegmentKind::Lift) {
        sp.angles = m_a;
        sp.lift_m = m_z0 + s * (m_z1 - m_z0);
    } else {
        sp.angles = m_geo.at(s);
    }
    return sp;
}

void Coast::start(const Motion& m, double duration_s) {
    m_m = m;
    m_p0 = pointingOf(m.at.angles);
    m_T = duration_s > 0 ? duration_s : 0;
}

double Coast::f(double t) const {
    if (t < 0) t = 0;
    if (t > m_T) t = m_T;
    return m_T > 0 ? 0.5 * (t + m_T / kin::kPi * std::sin(kin::kPi * t / m_T)) : 0;
}

Setpoint Coast::at(double t) const {
    const double s = f(t);
    Setpoint sp = m_m.at;
    anglesFromPointing((m_p0 + m_m.dp * s).normalized(), m_m.at.angles.az, sp.angles);
    sp.angles.hexpol = m_m.at.angles.hexpol + m_m.dhexpol * s;
    sp.lift_m = m_m.at.lift_m + m_m.dlift * s;
    return sp;
}

void Coast::remaining(double t, kin::Vec3& dp, double& dhexpol, double& dlift) const {
    const double s = f(t) - f(m_T);
    dp = (m_p0 + m_m.dp * f(t)).normalized() - (m_p0 + m_m.dp * f(m_T)).normalized();  // on the sphere
    dhexpol = m_m.dhexpol * s;
    dlift = m_m.dlift * s;
}

double smoothstep(double u) {
    if (u <= 0) return 0;
    if (u >= 1) return 1;
    return u * u * (3 - 2 * u);
}

kin::Vec3 pointingOf(const kin::MountAngles& m) { return kin::directionFromAzEl(m.az, m.el); }

void anglesFromPointing(const kin::Vec3& p, double az_hint, kin::MountAngles& out) {
    const double horiz = kin::planarNorm(p.x(), p.y());
    out.az = horiz < 1e-12 ? az_hint : kin::wrap2pi(std::atan2(p.x(), p.y()));
    out.el = std::atan2(p.z(), horiz);
}

}  // namespace fw
