// Motion paths of the mode manager: a Lift (translation along z at the zenith, to and from stow) or
// a Slew (geodesic in pointing, hexpol linear), each with a trapezoidal profile in its parameter.
#pragma once
#include "kinematics/geometry.hpp"
#include "kinematics/mount.hpp"

namespace fw {

// Target of one instant: mount angles and a translation along z (non-zero only at the zenith, on the
// way to and from stow). The pose is poseFromMount(g, angles) lifted by lift_m.
struct Setpoint {
    kin::MountAngles angles;
    double lift_m = 0.0;
};
kin::Pose setpointPose(const kin::Geometry& g, const Setpoint& sp);

// Trapezoidal profile over a distance D (>= 0) with speed and acceleration limits; time-scalable:
// advance() moves the path time by dt * k with k in (0, 1] given by the servo's saturation.
class Profile {
public:
    void plan(double distance, double vmax, double amax);
    double position(double t) const;     // 0 .. distance
    double duration() const { return m_T; }
    // Ends the motion early: decelerate from the speed at time t at amax, returns the new duration.
    void stopAt(double t);
private:
    double m_D = 0, m_v = 1, m_a = 1, m_ta = 0, m_tc = 0, m_T = 0;
    bool m_stopping = false;
    double m_t0 = 0, m_s0 = 0, m_v0 = 0;  // stop start
};

enum class SegmentKind : unsigned char { Lift, Slew };

// One segment of motion. Lift: z from z0 to z1 (m, translation at zenith, hexpol 0). Slew: from a
// to b on the geodesic, with the translation 0.
class Segment {
public:
    void lift(double z0, double z1, double speed_mps, double accel_mps2);
    // Slew on the sky at `rate` rad/s; the parameter is the larger of the arc and |d hexpol|.
    void slew(const kin::MountAngles& a, const kin::MountAngles& b, double rate, double accel);
    Setpoint at(double t) const;
    double duration() const { return m_profile.duration(); }
    void stopAt(double t) { m_profile.stopAt(t); }
    SegmentKind kind() const { return m_kind; }
    double distance() const { return m_distance; }
    const kin::MountAngles& target() const { return m_b; }
    double liftTarget() const { return m_z1; }
private:
    SegmentKind m_kind = SegmentKind::Lift;
    Profile m_profile;
    double m_z0 = 0, m_z1 = 0, m_distance = 0;
    kin::MountAngles m_a, m_b;
    kin::Geodesic m_geo{kin::MountAngles{}, kin::MountAngles{}};
};

}  // namespace fw
