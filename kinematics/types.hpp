// Basic kinematic types shared by the kinematics library: fixed-size Eigen vectors, the platform
// pose, mount angles, and angle constants. Header-only, no heap.
#pragma once
#include <array>
#include <cmath>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace kin {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
constexpr int kJacks = 6;                 // jacks (legs) of the hexapod: the one count every per-jack array uses
constexpr std::size_t kJackCount = kJacks;  // the same, as an array size
using Lengths = std::array<double, kJackCount>;  // jack lengths, m
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;             // rad per degree
constexpr double kArcsec = kDeg / 3600.0;        // rad per arcsec

// Platform pose: upper joint j is at C + R (p_j0 - C) + t (docs/geometry.md).
struct Pose {
    Mat3 R = Mat3::Identity();
    Vec3 t = Vec3::Zero();  // m
};

// Mount angles (rad): Az from North through East, El above horizon, hexpol right-handed about the
// pointing axis (counter-clockwise seen from the sky). ObsPol = Az + hexpol.
struct MountAngles {
    double az = 0.0;
    double el = kPi / 2;
    double hexpol = 0.0;
};

// Platform twist: velocity of the rotation point (m/s) and angular velocity (rad/s), base frame.
struct Twist {
    Vec3 v = Vec3::Zero();
    Vec3 w = Vec3::Zero();
};

// sqrt(x^2 + y^2) for the magnitudes of this project (metres, unit vectors; no overflow guard): a
// correctly rounded sqrt of an unfused sum gives the same bits on every architecture, where glibc's
// hypot differs in the last bit between x86-64 and aarch64 (it fuses where the target has FMA).
inline double planarNorm(double x, double y) { return std::sqrt(x * x + y * y); }

// Wraps an angle to [0, 2 pi).
inline double wrap2pi(double a) {
    double r = std::fmod(a, 2 * kPi);
    return r < 0 ? r + 2 * kPi : r;
}
// Wraps an angle to (-pi, pi].
inline double wrapPi(double a) {
    double r = wrap2pi(a);
    return r > kPi ? r - 2 * kPi : r;
}

}  // namespace kin
