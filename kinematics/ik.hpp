// Inverse kinematics: platform pose -> six leg lengths and unit vectors, u-joint angles, the 6x6
// Jacobian, leg rates from the platform twist and leg accelerations (het-sst eqs. 50 and 57).
#pragma once
#include "kinematics/geometry.hpp"

namespace kin {

// Per-leg state of one pose; the input of the Jacobian and of the rate forms.
struct LegSet {
    Lengths length{};              // m
    std::array<Vec3, kin::kJackCount> unit;      // unit vector from lower to upper joint
    std::array<Vec3, kin::kJackCount> arm;       // R (p_i0 - C): upper joint relative to the moved rotation point
    std::array<Vec3, kin::kJackCount> upper;     // upper joint position, base frame
};

// The two angles of a u-joint (rad): about its first (tangential) axis and about the second.
struct UJointAngles {
    double a1 = 0.0;
    double a2 = 0.0;
};
struct UJointSet {
    std::array<UJointAngles, kin::kJackCount> lower;
    std::array<UJointAngles, kin::kJackCount> upper;
    double max_abs = 0.0;  // largest |angle| of all 24 (rad)
};

// Six lengths, unit vectors and arms for a pose. No trigonometry: the hot path of IK.
void inverseKinematics(const Geometry& g, const Pose& pose, LegSet& out);

// u-joint angles for a pose whose legs are in `legs` (the leg direction in each joint's frame,
// decomposed as u = Rx(a1) Ry(a2) e_z).
void ujointAngles(const Geometry& g, const Pose& pose, const LegSet& legs, UJointSet& out);
// Only the largest |angle| of the twelve (UJointSet::max_abs), for the limit checks run every tick:
// a1 and a2 are monotonic in |l_y| / l_z and |l_x|, so two inverse trig calls instead of 24.
double ujointMaxAngle(const Geometry& g, const Pose& pose, const LegSet& legs);

// Row i: d L_i / d(twist) = [u_i^T, (arm_i x u_i)^T]; twist = (v of the rotation point, w).
void jacobian(const LegSet& legs, Mat6& J);

// Leg rates (m/s): dL_i/dt = u_i . (v + w x arm_i).
void legRates(const LegSet& legs, const Twist& twist, Lengths& rates);

// Leg accelerations (m/s^2): d2L_i/dt2 = u_i . a_i + (|v_i|^2 - (dL_i/dt)^2) / L_i with the joint
// acceleration a_i = dv + dw x arm_i + w x (w x arm_i) (het-sst eq. 57 written for a rigid platform).
void legAccelerations(const LegSet& legs, const Twist& twist, const Twist& twist_rate, Lengths& acc);

}  // namespace kin

namespace kin {
// Relative twist (rad) about each leg axis between the frame the lower u-joint gives the jack housing
// and the frame the upper u-joint gives the spindle: the spindle rotation the worm-shaft encoder does
// not see (seed B3: beta_i). From the leg directions alone: the frame a u-joint carries along the leg
// follows from the leg direction d = (dx, dy, dz) in the joint's frame as (r, -dx dy / r, -dx dz / r),
// r = sqrt(dy^2 + dz^2), so one atan2 per jack and no u-joint angles.
void legTwist(const Geometry& g, const Pose& pose, const LegSet& legs, Lengths& beta);
}  // namespace kin
