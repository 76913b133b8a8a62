// Motion paths of the mode manager: a Lift (translation along z at the zenith, to and from stow), a
// Slew (geodesic in pointing, hexpol along with it) with a smooth S-curve profile, and a Coast (a
// controlled stop from a velocity in mount angles). Pure value types, no heap.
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

// S-curve profile over a distance D (>= 0): the speed rises and falls along half cosines, so the
// acceleration is continuous inside the motion and bounded by amax, the jerk bounded by jmax
// (pi^2 v / (2 ta^2) at the ends of a ramp). Ramp time ta = max(pi v / (2 amax), pi sqrt(v / (2 jmax))).
class Profile {
public:
    void plan(double distance, double vmax, double amax, double jmax = 1e9);
    double position(double t) const;     // 0 .. distance
    double velocity(double t) const;     // d position / dt
    double duration() const { return m_T; }
    double cruiseSpeed() const { return m_v; }
    double rampTime() const { return m_ta; }
    // Ends the motion early: from the speed at time t, a half-cosine deceleration at amax / jmax.
    void stopAt(double t);
private:
    double rampTimeFor(double v) const;
    double m_D = 0, m_v = 0, m_a = 1, m_j = 1e9, m_ta = 0, m_tc = 0, m_T = 0;
    bool m_stopping = false;
    double m_t0 = 0, m_s0 = 0, m_v0 = 0, m_ts = 0;  // stop start, speed and its ramp time
};

enum class SegmentKind : unsigned char { Lift, Slew };

// One segment of motion. Lift: z from z0 to z1 (m, translation at zenith, hexpol 0). Slew: from a
// to b on the geodesic, hexpol in proportion to the arc, with the translation 0.
class Segment {
public:
    void lift(double z0, double z1, double speed_mps, double accel_mps2, double jerk_mps3 = 1e9);
    // Slew on the sky at `rate` rad/s; the parameter is the larger of the arc and |d hexpol|.
    void slew(const kin::MountAngles& a, const kin::MountAngles& b, double rate, double accel, double jerk = 1e9);
    Setpoint at(double t) const;
    double duration() const { return m_profile.duration(); }
    void stopAt(double t) { m_profile.stopAt(t); }
    SegmentKind kind() const { return m_kind; }
    double distance() const { return m_distance; }
    double cruiseRate() const { return m_profile.cruiseSpeed(); }
    const kin::MountAngles& start() const { return m_a; }
    const kin::MountAngles& target() const { return m_b; }
    double liftTarget() const { return m_z1; }
    const Profile& profile() const { return m_profile; }
private:
    SegmentKind m_kind = SegmentKind::Lift;
    Profile m_profile;
    double m_z0 = 0, m_z1 = 0, m_distance = 0;
    kin::MountAngles m_a, m_b;
    kin::Geodesic m_geo{kin::MountAngles{}, kin::MountAngles{}};
};

// A controlled stop from a motion: the pointing (unit vector), hexpol and lift keep their velocity
// at the start and it falls to zero along a half cosine over `duration` s (displacement v T / 2).
// Working on the pointing vector, it is regular through the zenith.
struct Motion {
    Setpoint at;        // where the motion is now
    kin::Vec3 dp = kin::Vec3::Zero();  // d pointing / dt (1/s)
    double dhexpol = 0; // rad/s
    double dlift = 0;   // m/s
};
class Coast {
public:
    void start(const Motion& m, double duration_s);
    Setpoint at(double t) const;
    Setpoint end() const { return at(m_T); }
    double duration() const { return m_T; }
    // The coast's displacement still to come at t: at(t) - end(), as pointing, hexpol and lift.
    void remaining(double t, kin::Vec3& dp, double& dhexpol, double& dlift) const;
private:
    double f(double t) const;  // integral of the speed fraction over [0, t] (s)
    Motion m_m;
    kin::Vec3 m_p0 = kin::Vec3::UnitZ();
    double m_T = 0;
};

// Smoothstep 3u^2 - 2u^3 on [0, 1] (clamped): the weight of a join with zero slope at both ends.
double smoothstep(double u);

// Pointing (unit vector) and back; at the zenith the azimuth `az_hint` is kept.
kin::Vec3 pointingOf(const kin::MountAngles& m);
void anglesFromPointing(const kin::Vec3& p, double az_hint, kin::MountAngles& out);

}  // namespace fw
