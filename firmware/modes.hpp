// The mode manager: Stop, Stow and Preset (geodesic), holding after arrival. It owns the motion path
// and its time; the servo asks for setpoints ahead and advances the path time (time-scaled when a
// jack saturates, so the platform stays on its path).
#pragma once
#include <array>
#include <cstdint>
#include "firmware/trajectory.hpp"
#include "kinematics/ik.hpp"

namespace fw {

enum class Mode : std::uint8_t { Idle, Preset, Stow, Stop, Hold };
const char* modeName(Mode m);

enum class CommandResult : std::uint8_t {
    Ok,
    BelowElevationLimit,  // El < 30 deg
    HexpolOutOfRange,     // |hexpol| > 30 deg
    LegOutOfRange,        // a leg outside its travel less the margin at the target or on the path
    UJointOutOfRange,     // a u-joint beyond its limit at the target or on the path
    NotANumber,
    NotReady              // the controller has no position yet
};
const char* commandResultText(CommandResult r);

struct ModeLimits {
    double el_min = 30.0 * kin::kDeg;        // rad
    double hexpol_max = 30.0 * kin::kDeg;    // rad
    double leg_margin_m = 0.05;              // kept from both ends of travel
    double sky_rate = 0.67 * kin::kDeg;      // rad/s, the slew limit on the sky
    double sky_accel = 0.2 * kin::kDeg;      // rad/s^2
    double leg_speed_mps = 0.018;            // planned jack speed (90% of the 20 mm/s drive limit)
    double lift_accel_mps2 = 0.010;
    int path_samples = 48;                   // checks of the path against the workspace
};

class ModeManager {
public:
    ModeManager(const kin::Geometry& g, const ModeLimits& lim = ModeLimits());

    // Holds at `actual` (the measured position at start-up); the mode is Idle until a command.
    void initFrom(const Setpoint& actual);
    bool initialised() const { return m_init; }

    CommandResult preset(const kin::MountAngles& target);
    CommandResult stow();
    CommandResult stop();

    // Setpoint `dt` seconds of path time ahead of now, without advancing.
    Setpoint peek(double dt) const;
    // Advances the path time by dt (s); finishing the last segment switches to Hold.
    void advance(double dt);
    Setpoint current() const { return peek(0.0); }

    Mode mode() const { return m_mode; }
    bool moving() const { return m_count > 0; }
    // Time left on the path (s), 0 when holding.
    double remaining() const;
    // Checks a pose target against the workspace (the same checks a Preset makes).
    CommandResult checkTarget(const Setpoint& sp) const;

private:
    CommandResult checkPath(const Segment& s) const;
    void start(Mode m);

    const kin::Geometry& m_g;
    ModeLimits m_lim;
    bool m_init = false;
    Mode m_mode = Mode::Idle;
    std::array<Segment, 2> m_seg;
    int m_count = 0;        // segments left, starting at m_index
    int m_index = 0;
    double m_t = 0.0;       // time within the current segment (s)
    Setpoint m_hold;        // where we are when not moving
};

}  // namespace fw
