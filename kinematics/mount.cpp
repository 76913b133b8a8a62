#include "kinematics/mount.hpp"

namespace kin {

namespace {
inline Mat3 rz(double a) {
    double c = std::cos(a), s = std::sin(a);
    Mat3 m;
    m << c, -s, 0, s, c, 0, 0, 0, 1;
    return m;
}
inline Mat3 rx(double a) {
    double c = std::cos(a), s = std::sin(a);
    Mat3 m;
    m << 1, 0, 0, 0, c, -s, 0, s, c;
    return m;
}
}  // namespace

Mat3 mountRotation(const MountAngles& m) {
    // Rz(-Az) Rx(-zeta) Rz(Az + hexpol), zeta = 90 deg - El.
    return rz(-m.az) * rx(-(kPi / 2 - m.el)) * rz(m.az + m.hexpol);
}

Vec3 directionFromAzEl(double az, double el) {
    double ce = std::cos(el);
    return Vec3(ce * std::sin(az), ce * std::cos(az), std::sin(el));
}

Pose poseFromMount(const Geometry& g, const MountAngles& m, double axial_m) {
    Pose p;
    // The platform frame's z is the joint-plane normal n0: R e_z-frame rotation times align^T.
    p.R = mountRotation(m) * g.align.transpose();
    p.t = axial_m * (p.R * g.normal0);
    return p;
}

Vec3 pointingVector(const Geometry& g, const Pose& pose) { return pose.R * g.normal0; }

AzimuthStatus mountFromPose(const Geometry& g, const Pose& pose, double previous_az, MountAngles& out) {
    // Columns 0 and 2 of the rotation in the mount convention (platform z = normal), Rm = R align.
    const Vec3 c = pose.R * g.align.col(0);
    const Vec3 p = pose.R * g.align.col(2);
    double horiz = std::sqrt(p.x() * p.x() + p.y() * p.y());  // a unit vector's: no overflow to guard
    AzimuthStatus st = AzimuthStatus::Defined;
    double az, sa, ca;
    if (horiz < 1e-12) {
        az = previous_az;
        st = AzimuthStatus::Zenith;
        sa = std::sin(az);
        ca = std::cos(az);
    } else {
        az = wrap2pi(std::atan2(p.x(), p.y()));
        sa = p.x() / horiz;
        ca = p.y() / horiz;
    }
    double el = std::atan2(p.z(), horiz);
    // Rz(Az + hexpol) = Rx(-zeta)^T Rz(-Az)^T Rm = Rx(zeta) Rz(Az) Rm, zeta = 90 deg - El: its first
    // column from Rm's, with cos zeta = sin El and sin zeta = cos El taken from p (no trig).
    const double n = std::sqrt(horiz * horiz + p.z() * p.z());
    const double cz = p.z() / n, sz = horiz / n;
    const double vx = ca * c.x() - sa * c.y(), vy = sa * c.x() + ca * c.y();
    double obspol = std::atan2(cz * vy - sz * c.z(), vx);
    out.az = az;
    out.el = el;
    out.hexpol = wrapPi(obspol - az);
    return st;
}

Vec3 mountAngularVelocity(const MountAngles& m, const MountRates& r) {
    const Vec3 p = directionFromAzEl(m.az, m.el);
    const Vec3 a(std::cos(m.az), -std::sin(m.az), 0.0);
    return -r.az * Vec3::UnitZ() + r.el * a + (r.az + r.hexpol) * p;
}

Vec3 mountAngularAcceleration(const MountAngles& m, const MountRates& r, const MountRates& acc) {
    const Vec3 p = directionFromAzEl(m.az, m.el);
    const Vec3 a(std::cos(m.az), -std::sin(m.az), 0.0);
    const Vec3 da = -r.az * Vec3(std::sin(m.az), std::cos(m.az), 0.0);
    const Vec3 w = mountAngularVelocity(m, r);
    const Vec3 dp = w.cross(p);
    return -acc.az * Vec3::UnitZ() + acc.el * a + r.el * da + (acc.az + acc.hexpol) * p + (r.az + r.hexpol) * dp;
}

Twist mountTwist(const MountAngles& m, const MountRates& rate) {
    Twist t;
    t.w = mountAngularVelocity(m, rate);
    return t;
}

Geodesic::Geodesic(const MountAngles& a, const MountAngles& b) : m_a(a), m_b(b) {
    m_pa = directionFromAzEl(a.az, a.el);
    const Vec3 pb = directionFromAzEl(b.az, b.el);
    Vec3 n = m_pa.cross(pb);
    double s = n.norm();
    m_angle = std::atan2(s, m_pa.dot(pb));
    if (s > 1e-15) {
        m_axis = n / s;
    } else {
        // Same or opposite points: any perpendicular axis (opposite points cannot both be above El 30).
        Vec3 t = std::fabs(m_pa.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
        m_axis = m_pa.cross(t).normalized();
    }
}

MountAngles Geodesic::at(double s) const {
    MountAngles m;
    if (s <= 0) return m_a;
    if (s >= 1) return m_b;
    const double th = s * m_angle;
    // Rodrigues rotation of the start direction about the arc axis (the axis is perpendicular to it).
    const Vec3 p = m_pa * std::cos(th) + m_axis.cross(m_pa) * std::sin(th);
    double horiz = planarNorm(p.x(), p.y());
    m.az = horiz < 1e-12 ? m_a.az : wrap2pi(std::atan2(p.x(), p.y()));
    m.el = std::atan2(p.z(), horiz);
    m.hexpol = m_a.hexpol + s * (m_b.hexpol - m_a.hexpol);
    return m;
}

}  // namespace kin
