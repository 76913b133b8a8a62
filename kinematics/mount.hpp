// Mount angles (Az, El, hexpol) <-> platform pose (docs/geometry.md), the platform twist from
// mount-angle rates, and geodesic interpolation between two orientations for the Preset planner.
#pragma once
#include "kinematics/geometry.hpp"

namespace kin {

// R = Rz(-Az) Rx(-(90deg - El)) Rz(Az) Rz(hexpol): a pure tilt toward Az, then hexpol about the axis.
Mat3 mountRotation(const MountAngles& m);

// Pose for mount angles; `axial_m` is an optional translation along the pointing axis (m).
Pose poseFromMount(const Geometry& g, const MountAngles& m, double axial_m = 0.0);

// The pointing vector of a pose: the best-fit-plane normal of the six upper joints, R n0.
Vec3 pointingVector(const Geometry& g, const Pose& pose);

enum class AzimuthStatus {
    Defined,  // Az computed from the pose
    Zenith    // pointing within 1e-12 rad of the zenith: Az is undefined; the previous Az was kept
};
// Mount angles of a pose. At the exact zenith Az is undefined: `previous_az` is kept; hexpol is the
// platform's rotation about z there (R = Rz(hexpol) for any Az), so ObsPol follows the kept Az.
AzimuthStatus mountFromPose(const Geometry& g, const Pose& pose, double previous_az, MountAngles& out);

// Mount-angle rates (rad/s) and accelerations (rad/s^2).
struct MountRates {
    double az = 0.0, el = 0.0, hexpol = 0.0;
};
// Angular velocity of the platform for mount-angle rates (closed form):
// w = -dAz e_z + dEl (cos Az, -sin Az, 0) + (dAz + dhexpol) p.
Vec3 mountAngularVelocity(const MountAngles& m, const MountRates& rate);
// Its time derivative for given accelerations.
Vec3 mountAngularAcceleration(const MountAngles& m, const MountRates& rate, const MountRates& acc);
// Platform twist about the geometry's rotation point (no translation): v = 0.
Twist mountTwist(const MountAngles& m, const MountRates& rate);

// Unit vector toward (Az, El): (cos El sin Az, cos El cos Az, sin El).
Vec3 directionFromAzEl(double az, double el);

// Great-circle interpolation from `a` to `b`: the pointing moves along the geodesic, hexpol linearly.
// `s` in [0, 1]. The angle of the whole arc (rad) is returned by geodesicAngle.
class Geodesic {
public:
    Geodesic(const MountAngles& a, const MountAngles& b);
    double angle() const { return m_angle; }  // rad, on the sky
    // Mount angles at fraction s; Az kept continuous through the zenith (the previous value is used
    // exactly at it).
    MountAngles at(double s) const;
private:
    MountAngles m_a, m_b;
    Vec3 m_pa, m_axis;  // start direction and rotation axis of the arc
    double m_angle = 0.0;
};

}  // namespace kin
