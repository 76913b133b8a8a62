// fw::MountConfig: the ACU's view of the one configuration of a mount (docs/configuration.md): the
// shared keys and parser (fw::MountKeys, firmware/mount_keys.hpp) with the values only the ACU checks
// (the operator sequence, the TCS allowlist), and the controller set-up derived from it
// (fw::MountSetup: geometry, CANopen network, servo, modes, supervisor limits).
// No heap: fixed-size fields, the caller's text buffer.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include "firmware/acu.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "firmware/modes.hpp"
#include "firmware/mount_keys.hpp"
#include "firmware/servo.hpp"
#include "kinematics/geometry.hpp"
#include "kinematics/sky.hpp"
#include "safety/types.hpp"

namespace fw {

// Geometry files and correction sets read by the target (below the parsers' own caps: the buffers are
// static and locked in memory with the rest of the program).
constexpr std::size_t kTargetGeometryMaxBytes = 65536;
constexpr std::size_t kTargetSetMaxBytes = 4u << 20;  // 4 MiB: the full-size IT at %.17g is about 1.5 MB
// IERS files (finals2000A.all is about 3.5 MB).
constexpr std::size_t kIersMaxBytes = 16u << 20;

// The shared keys and the sequence the ACU runs before the TCS takes over (from sequence_text).
struct MountConfig : MountKeys {
    AcuSequence sequence;
};

// parseMountKeys (firmware/mount_keys.hpp) with the ACU's checks, in file order: `sequence` must parse
// as an AcuSequence ("bad sequence 'SPEC'"), `tcs_allow` as the TCS allowlist ("tcs_allow: reason").
bool parseMountConfig(const char* file, const char* text, std::size_t size, MountConfig& cfg, ConfigError& err);
// readMountKeys with the same checks.
bool readMountConfig(const char* path, char* buf, std::size_t cap, MountConfig& cfg, ConfigError& err);

// What the configuration hands the controller.
struct MountSetup {
    kin::GeometryParams geometry = kin::kDefaultGeometry;  // the controller's (leg range = the soft limits)
    canopen::NetworkParams network;                        // node ids, encoder scales
    ServoConfig servo;                                     // main encoder scales, default weather
    ModeLimits modes;
    safety::Limits safety;
    std::array<hal::EncoderScale, kin::kJackCount> aux_scale{};
    kin::Site site = kin::kMaunaLoa;
    MountSetup() { aux_scale.fill(hal::auxEncoderScale()); }
};

// The set-up from a parsed configuration and its geometry (as parsed from geometry_file); false with
// the reason when a soft limit lies outside what the geometry allows (line of the key in err).
bool mountSetup(const MountConfig& cfg, const kin::GeometryParams& geometry, MountSetup& out, ConfigError& err);

// The whole mount of a configuration file: the file (cfg_buf, kConfigMaxBytes), the geometry file it
// names (geom_buf, geom_cap bytes; parsed and built), the set-up. False with "FILE:LINE: reason" (the
// configuration's or the geometry file's; line 0: the file itself) in why.
bool loadMount(const char* path, char* cfg_buf, char* geom_buf, std::size_t geom_cap, MountConfig& cfg,
               kin::GeometryParams& geometry, MountSetup& setup, char* why, std::size_t why_cap);

}  // namespace fw
