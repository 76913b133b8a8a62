// Mount geometry: lower and upper u-joint positions, u-joint mounting axes, the rotation point, the
// leg and u-joint limits; the constexpr AMiBA-class default and the text format hextool prints.
#pragma once
#include <cstddef>
#include "kinematics/types.hpp"

namespace kin {

// Plain numbers, so that the default can be constexpr. Base frame: x East, y North, z Up (m).
struct GeometryParams {
    double rotation_point[3];
    double base[kin::kJackCount][3];           // lower u-joint centres on the support cone
    double platform[kin::kJackCount][3];       // upper u-joint centres at neutral (zenith, hexpol 0)
    double base_axis[kin::kJackCount][3];      // mounting axis of each lower u-joint (base frame, along the leg)
    double platform_axis[kin::kJackCount][3];  // mounting axis of each upper u-joint (platform frame = base frame at neutral)
    double stow_length_m;        // every leg at stow (fully retracted)
    double leg_min_m, leg_max_m; // jack travel
    double ujoint_max_deg;       // u-joint limit switches (each of the two angles)
};

// The default design (docs/geometry.md, host-sim/design_geometry.py): lower joints in three pairs on a
// 1.30 m circle (pairs at 90 + 120k deg, +-10 deg), upper joints on a 1.60 m circle 4.50 m up, each leg
// twisted by 90 deg; C on the axis 2.35 m up (2.15 m below the platform).
extern const GeometryParams kDefaultGeometry;

// Geometry prepared for computation: vectors, normalised axes, u-joint reference frames and the
// derived platform normal and stow translation.
struct Geometry {
    Vec3 c;                        // rotation point C
    std::array<Vec3, kin::kJackCount> base;      // b_i
    std::array<Vec3, kin::kJackCount> platform;  // p_i0 at neutral
    std::array<Vec3, kin::kJackCount> arm0;      // p_i0 - C
    // u-joint frames: columns x (first axis, tangential), y, z (mounting axis), lower in the base
    // frame, upper in the platform frame.
    std::array<Mat3, kin::kJackCount> lower_frame;
    std::array<Mat3, kin::kJackCount> upper_frame;
    Mat3 align = Mat3::Identity();  // rotation taking e_z to the platform normal n0 at neutral
    Vec3 normal0 = Vec3::UnitZ();   // best-fit plane normal of the upper joints at neutral
    double stow_dz = 0.0;           // translation along z at stow (m, negative: platform lowered)
    double stow_length = 2.8;
    double neutral_length[kin::kJackCount] = {};
    double leg_min = 2.8, leg_max = 6.2;  // m
    double ujoint_max = 52.0 * kDeg;      // rad
};

enum class GeometryError {
    Ok,
    BadAxis,        // a mounting axis of zero length
    Degenerate,     // joints collinear or coincident: no plane, singular at neutral
    BadLimits,      // leg_min >= leg_max, or u-joint limit outside (0, 90) deg
    StowUnreachable // no pure z translation brings the legs to the stow length
};

// Derives a Geometry from the parameters; Ok or the reason it is unusable.
GeometryError buildGeometry(const GeometryParams& p, Geometry& out);
const char* geometryErrorText(GeometryError e);

// Text format (one record per line, '#' comments, metres and degrees):
//   rotation_point X Y Z | base I X Y Z | platform I X Y Z | base_axis I X Y Z |
//   platform_axis I X Y Z | leg_range MIN MAX | ujoint_limit_deg A | stow L | neutral L
// `neutral` is derived; when present it is checked against the geometry (1 mm).
// Each scalar key (rotation_point, leg_range, ujoint_limit_deg, stow, neutral) at most once.
struct ParseError {
    int line = 0;             // 1-based; a whole-file error (a missing key, an unusable geometry) names the last line
    char reason[160] = {};
};
// The bounded reader's limits for a geometry file (textio/text_check.hpp).
constexpr std::size_t kMaxGeometryFileBytes = 1000000;
constexpr std::size_t kMaxGeometryLineBytes = 255;
// Parses `size` bytes of text into params; returns false with the line and reason on error (a NUL
// byte or an overlong line too), and leaves `out` untouched.
bool parseGeometry(const char* text, std::size_t size, GeometryParams& out, ParseError& err);
// The same for NUL-terminated text.
bool parseGeometry(const char* text, GeometryParams& out, ParseError& err);
// Writes the text format into buf; returns the number of characters (excluding NUL) or 0 if too small.
std::size_t formatGeometry(const GeometryParams& p, const Geometry& g, char* buf, std::size_t size);

}  // namespace kin
