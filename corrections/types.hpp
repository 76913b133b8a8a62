// Shared types of the pointing-corrections library: the run-time switches (mode, per-correction
// enable bits), the per-tick inputs, and the telemetry values of every contribution. SI units.
#pragma once
#include <array>
#include "kinematics/types.hpp"

namespace corr {

using kin::Lengths;
using kin::kJacks;

constexpr double kSteelAlpha = 12.0e-6;   // 1/K, seed B2, B4
constexpr double kReferenceTempC = 17.0;  // C, seed B2, B4
constexpr double kScrewPitch = 0.020;     // m per spindle turn, seed B3

// Observing mode (seed section 3): radio = radio refraction, no OT collimation; optical = OT
// collimation and optical refraction. Everything else is the same in both.
enum class Mode { Radio, Optical };

// Enable bits, switchable at run time. A disabled correction contributes exactly 0.
enum : unsigned {
    kPitch = 1u << 0,       // B1
    kThermal = 1u << 1,     // B2
    kRotation = 1u << 2,    // B3
    kCone = 1u << 3,        // B4/B5 (applied by the caller through coneGeometry())
    kRefraction = 1u << 4,  // B6 or B7 by mode
    kOt = 1u << 5,          // B8/B9 (optical mode only)
    kIt = 1u << 6,          // interpolation table
    kModel = 1u << 7,       // model terms (docs/pointing-model.md)
    kAllCorrections = 0xFFu
};

struct Switches {
    Mode mode = Mode::Radio;
    unsigned enabled = kAllCorrections;
    bool on(unsigned bit) const { return (enabled & bit) != 0; }
};

// Site weather (refraction). The correction set holds annual means; live values may replace them.
struct Weather {
    double pressure_hpa = 680.0;
    double temp_c = 5.0;
    double humidity_pct = 40.0;
};

// Per-call inputs. Slow ones (temperatures, weather) change at 1 Hz; the rest per tick.
struct Inputs {
    std::array<std::array<double, 3>, kin::kJackCount> jack_temp_c{};  // C, sensor k (at P_k) of jack i
    Weather weather;
    Lengths beta{};                // rad, kin::legTwist at the current pose (B3)
    double hexpol = 0.0;           // rad
    double az_rate = 0.0;          // rad/s, mount Az rate (windup term)
    double el_rate = 0.0;          // rad/s
    double wind_speed_mps = 0.0;   // m/s
    double wind_from = 0.0;        // rad, direction the wind comes from, North through East
    Inputs() {
        for (auto& j : jack_temp_c) j.fill(kReferenceTempC);
    }
};

// Telemetry: each contribution's current value. Angles in rad, lengths in m. Every dAz is a
// coordinate correction of Az (on the sky it is dAz cos El); all are "true minus mount", so
// Az_act = Az~ + daz_tot and El_act = El~ + del_tot (B14, B15).
struct Values {
    double del_refraction = 0.0;  // negative: the mount looks higher than the true direction
    double daz_ot = 0.0, del_ot = 0.0;
    double daz_it = 0.0, del_it = 0.0;
    double daz_model = 0.0, del_model = 0.0;
    double daz_tot = 0.0, del_tot = 0.0;
    Lengths dl_pitch{}, dl_thermal{}, dl_rotation{}, dl_tot{};  // m, L_act = L_enc + dl_tot (B13)
    int telescope_iterations = 0;  // command path: Newton steps of the last inverse
    int jack_iterations = 0;       // command path: largest fixed-point count over the six jacks
};

enum class Status {
    Ok,
    NoConvergence,  // the inverse did not reach its tolerance in the bounded iteration count
    BadInput        // a non-finite input
};
const char* statusText(Status s);

}  // namespace corr
