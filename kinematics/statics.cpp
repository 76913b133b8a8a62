#include "kinematics/statics.hpp"

#include <Eigen/LU>
#include <cmath>

namespace kin {

Vec3 platformCentroid(const LegSet& legs) {
    Vec3 c = Vec3::Zero();
    for (int i = 0; i < kJacks; ++i) c += legs.upper[i];
    return c * (1.0 / kJacks);
}

Wrench forceAt(const Vec3& force, const Vec3& p, const LegSet& legs) {
    // The moved rotation point: every upper joint minus its arm.
    const Vec3 centre = legs.upper[0] - legs.arm[0];
    Wrench w;
    w.force = force;
    w.torque = (p - centre).cross(force);
    return w;
}

Wrench gravityWrench(const MassModel& m, const Pose& pose, const LegSet& legs) {
    const Vec3 down(0.0, 0.0, -m.gravity_mps2);
    Wrench w = forceAt(m.mass_kg * down, platformCentroid(legs) + pose.R * m.com_m, legs);
    if (m.joint_mass_kg != 0.0) {
        const Vec3 fj = m.joint_mass_kg * down;
        for (int i = 0; i < kJacks; ++i) {
            w.force += fj;
            w.torque += legs.arm[i].cross(fj);
        }
    }
    return w;
}

Wrench dragWrench(const DragModel& d, double u_mps, double from_rad, const Pose& pose, const LegSet& legs) {
    const Vec3 toward(-std::sin(from_rad), -std::cos(from_rad), 0.0);  // x East, y North
    const Vec3 normal = pose.R * Vec3::UnitZ();
    const double c = std::fabs(normal.dot(toward));
    const double cda = d.drag_area_face_m2 * c + d.drag_area_edge_m2 * std::sqrt(std::fmax(0.0, 1.0 - c * c));
    const double q = 0.5 * d.air_density_kgpm3 * u_mps * u_mps;
    return forceAt(q * cda * toward, platformCentroid(legs) + pose.R * d.pressure_centre_m, legs);
}

bool legForces(const LegSet& legs, const Wrench& w, Lengths& compression_n) {
    // Equilibrium: sum f_i u_i + F = 0 and sum f_i (arm_i x u_i) + T = 0, i.e. J^T f = -W with
    // J's rows [u_i^T, (arm_i x u_i)^T] (kin::jacobian).
    Mat6 J;
    jacobian(legs, J);
    Vec6 rhs;
    rhs << -w.force, -w.torque;
    const Eigen::PartialPivLU<Mat6> lu(J.transpose());
    const Vec6 f = lu.solve(rhs);
    bool ok = true;
    for (int i = 0; i < kJacks; ++i) ok = ok && std::isfinite(f(i));
    for (int i = 0; i < kJacks; ++i) compression_n[i] = ok ? f(i) : 0.0;
    return ok;
}

}  // namespace kin
