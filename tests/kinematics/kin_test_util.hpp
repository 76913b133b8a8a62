// Helpers shared by the kinematics tests: the default geometry, rotation error, workspace loops.
#pragma once
#include "kinematics/fk.hpp"
#include "kinematics/mount.hpp"

namespace kintest {
inline const kin::Geometry& geometry() {
    static kin::Geometry g = [] {
        kin::Geometry x;
        kin::buildGeometry(kin::kDefaultGeometry, x);
        return x;
    }();
    return g;
}
// Rotation angle between two rotations (rad), accurate for tiny angles (uses the skew part).
inline double rotationError(const kin::Mat3& a, const kin::Mat3& b) {
    kin::Mat3 d = a * b.transpose();
    kin::Vec3 v(d(2, 1) - d(1, 2), d(0, 2) - d(2, 0), d(1, 0) - d(0, 1));
    return std::atan2(0.5 * v.norm(), 0.5 * (d.trace() - 1.0));
}
// Calls f(az, el, hexpol) in rad over the workspace scan: Az 0..355 step daz, El 30..90, hexpol -30..30.
template <class F>
void forWorkspace(double daz_deg, double del_deg, double dhp_deg, F f) {
    for (double az = 0; az < 360 - 1e-9; az += daz_deg)
        for (double el = 30; el <= 90 + 1e-9; el += del_deg)
            for (double hp = -30; hp <= 30 + 1e-9; hp += dhp_deg) f(az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg);
}
}  // namespace kintest
