#include "firmware/trajectory.hpp"

#include <cmath>

namespace fw {

kin::Pose setpointPose(const kin::Geometry& g, const Setpoint& sp) {
    kin::Pose p = kin::poseFromMount(g, sp.angles);
    p.t.z() += sp.lift_m;
    return p;
}

void Profile::plan(double distance, double vmax, double amax) {
    m_D = distance < 0 ? 0 : distance;
    m_v = vmax;
    m_a = amax;
    m_stopping = false;
    double ta = vmax / amax;
    if (amax * ta * ta > m_D) {  // triangular: never reaches vmax
        ta = std::sqrt(m_D / amax);
        m_v = amax * ta;
    }
    m_ta = ta;
    m_tc = m_v > 0 ? (m_D - m_v * ta) / m_v : 0;
    if (m_tc < 0) m_tc = 0;
    m_T = 2 * m_ta + m_tc;
}

double Profile::position(double t) const {
    if (m_stopping && t >= m_t0) {
        const double ts = m_v0 / m_a;
        const double u = t - m_t0 < ts ? t - m_t0 : ts;
        return m_s0 + m_v0 * u - 0.5 * m_a * u * u;
    }
    if (t <= 0) return 0;
    if (t >= m_T) return m_D;
    if (t < m_ta) return 0.5 * m_a * t * t;
    if (t < m_ta + m_tc) return 0.5 * m_a * m_ta * m_ta + m_v * (t - m_ta);
    const double r = m_T - t;
    return m_D - 0.5 * m_a * r * r;
}

void Profile::stopAt(double t) {
    if (m_stopping || t >= m_T) return;
    double v;
    if (t <= 0) v = 0;
    else if (t < m_ta) v = m_a * t;
    else if (t < m_ta + m_tc) v = m_v;
    else v = m_a * (m_T - t);
    m_s0 = position(t);
    m_v0 = v;
    m_t0 = t;
    m_stopping = true;
    m_T = t + v / m_a;
}

void Segment::lift(double z0, double z1, double speed_mps, double accel_mps2) {
    m_kind = SegmentKind::Lift;
    m_z0 = z0;
    m_z1 = z1;
    m_distance = std::fabs(z1 - z0);
    m_a = m_b = kin::MountAngles{0, kin::kPi / 2, 0};
    m_profile.plan(m_distance, speed_mps, accel_mps2);
}

void Segment::slew(const kin::MountAngles& a, const kin::MountAngles& b, double rate, double accel) {
    m_kind = SegmentKind::Slew;
    m_a = a;
    m_b = b;
    m_geo = kin::Geodesic(a, b);
    m_distance = std::fmax(m_geo.angle(), std::fabs(b.hexpol - a.hexpol));
    m_profile.plan(m_distance, rate, accel);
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

}  // namespace fw
