// The servo's control-law parts beyond the proportional loop (docs/plant.md "Servo law"): integral
// action on the following error with anti-windup, and the gravity-statics load compensation of the
// length the main encoders cannot see (jack compression and the worm's backlash). fw::ServoGains is
// the one struct of the servo's gains, with the [servo] section parser for any configuration file.
#pragma once
#include <cstddef>
#include "kinematics/statics.hpp"

namespace fw {

struct ServoConfig;

struct ServoLawParams {
    double ki_per_s2 = 0.0;             // integral gain on the following error (1/s^2); 0: off
    double integral_limit_mps = 2e-4;   // anti-windup: the integral term's clamp (m/s)
    // Load model: mass 0 turns the compensation off.
    kin::MassModel load;
    double stiffness_npm = 0.0;         // jack axial stiffness (N/m); 0: no compression term
    double backlash_m = 0.0;            // worm backlash (total play, m): b/2 by the load's sign
    double backlash_min_load_n = 300.0; // below this |load| the spindle's side is unknown: no term
    // Wind feed-forward: the drag of the wind the weather station reports (1 Hz) added to the load
    // model's wrench; drag areas 0: off.
    kin::DragModel wind;
    double wind_smoothing_s = 1.0;      // first-order filter on the 1 Hz readings (no step per second)
};

// The servo's gains as a configuration file sets them (the [servo] section).
struct ServoGains {
    double kp_per_s = 8.0;
    double lag_s = 0.020;
    ServoLawParams law;
};
ServoGains gainsOf(const ServoConfig& cfg);
void applyGains(const ServoGains& g, ServoConfig& cfg);

struct GainsError {
    int line = 0;
    char reason[160] = {};
};
// Parses the [servo] section of text (size bytes; other sections skipped; '#' comments; lines
// "key value..."). Keys missing keep out's values. Returns false with the line and reason on the
// first bad line, leaving out untouched; found tells whether the section was there.
bool parseServoGains(const char* text, std::size_t size, ServoGains& out, GainsError& err, bool* found = nullptr);

class ServoLaw {
public:
    void configure(const ServoLawParams& p) { m_p = p; reset(); }
    const ServoLawParams& params() const { return m_p; }
    bool loadModelOn() const { return m_p.load.mass_kg > 0.0 || m_p.load.joint_mass_kg > 0.0; }

    // Integral term for jack i (m/s): integrates the following error while the loop may act on it
    // (active: drives enabled and last tick's command not saturated, or the error unwinds it), clamped.
    double integral(int i, double following_m, double dt_s, bool active, bool saturated);
    void resetIntegral();

    // Predicted true-minus-encoder length of each jack at the pose (m): backlash side minus
    // compression, from the gravity statics of the load model. Heap-free (fixed-size LU).
    // wind_mps, wind_from_rad: the weather station's last reading (used when the wind model is on).
    // dt_s: time since the last call (the filter's step; 0 takes the reading as it is).
    void updateUnseen(const kin::Geometry& g, const kin::Pose& pose, double wind_mps = 0.0, double wind_from_rad = 0.0,
                      double dt_s = 0.0);
    const kin::Lengths& unseen() const { return m_unseen; }
    // Encoder lengths -> estimated true lengths (nothing without the load model).
    void addUnseen(kin::Lengths& L) const {
        if (loadModelOn())
            for (int i = 0; i < 6; ++i) L[static_cast<std::size_t>(i)] += m_unseen[static_cast<std::size_t>(i)];
    }
    const kin::Lengths& loadN() const { return m_load; }
    void reset() {
        resetIntegral();
        m_unseen.fill(0.0);
        m_load.fill(0.0);
        m_wind_mps = -1.0;
    }

private:
    ServoLawParams m_p;
    kin::Lengths m_integ{};
    kin::Lengths m_unseen{};
    kin::Lengths m_load{};
    double m_wind_mps = -1.0;  // filtered wind speed (-1: none yet)
};

}  // namespace fw
