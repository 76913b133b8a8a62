// kin statics: the axial leg forces that hold a platform wrench (Jacobian transpose, J^T f = -W),
// and the gravity wrench of a platform with its centre of mass and point masses at the upper joints.
// Pure: no state, no allocation (fixed-size Eigen).
#pragma once
#include "kinematics/ik.hpp"

namespace kin {

// A rigid platform's mass model: mass and centre of mass (platform frame, from the centroid of the
// upper joints), plus a point mass at each upper joint (the joint and the jack's upper share).
struct MassModel {
    double mass_kg = 0.0;
    Vec3 com_m = Vec3::Zero();
    double joint_mass_kg = 0.0;
    double gravity_mps2 = 9.79;
};

// Quasi-steady drag of a wind on the platform: 1/2 rho u^2 CdA along the wind, CdA between the
// face-on and edge-on values by the angle between the platform normal and the wind, applied at the
// centre of pressure (platform frame, from the upper-joint centroid).
struct DragModel {
    double air_density_kgpm3 = 0.85;
    double drag_area_face_m2 = 0.0;
    double drag_area_edge_m2 = 0.0;
    Vec3 pressure_centre_m = Vec3::Zero();
};

// Force and torque about the moved rotation point (centre = C + pose.t) that act on the platform.
struct Wrench {
    Vec3 force = Vec3::Zero();   // N, base frame
    Vec3 torque = Vec3::Zero();  // N m about the moved rotation point
};

// The platform's upper-joint centroid, base frame.
Vec3 platformCentroid(const LegSet& legs);
// Gravity (-z) on the mass model at the pose; legs from kin::inverseKinematics of that pose.
Wrench gravityWrench(const MassModel& m, const Pose& pose, const LegSet& legs);
// A force applied at the point p (base frame), as a wrench about the moved rotation point.
Wrench forceAt(const Vec3& force, const Vec3& p, const LegSet& legs);
struct Wrench;
// The drag of wind speed u (m/s) blowing from from_rad (North through East) at the pose.
Wrench dragWrench(const DragModel& d, double u_mps, double from_rad, const Pose& pose, const LegSet& legs);
// Leg forces holding the wrench: compression positive (the leg pushes the platform outward along
// its unit vector). False when the legs are singular (the forces are left at zero).
bool legForces(const LegSet& legs, const Wrench& w, Lengths& compression_n);

}  // namespace kin
