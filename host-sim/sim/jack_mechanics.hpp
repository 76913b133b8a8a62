// sim::JackMechanics: one jack's drive train for the realistic plant (docs/plant.md): the drive's PI
// velocity loop with a torque limit, motor + gear inertia, Coulomb (load-dependent) and viscous
// friction, worm-gear backlash, axial stiffness and the main encoder's cyclic error. Lengths are
// jack-axis metres, forces jack-axis newtons; the motor-side figures (Nm, kg m^2) are converted once.
#pragma once
#include <cstdint>

namespace sim {

// Parameters at the motor shaft as a data sheet gives them (plant file section [jack], docs/plant.md).
struct JackMechParams {
    bool enabled = false;              // false: the ideal plant (JackPlant's velocity lag)
    double substep_s = 0.0005;         // integration step inside the 5 ms tick
    double inertia_kgm2 = 0.0060;      // motor + brake + bevel + worm, reflected to the motor shaft
    double torque_limit_nm = 30.0;     // drive's current limit as motor torque
    double vel_bandwidth_hz = 15.0;    // drive velocity loop: Kp = J w, integral time 4 / w
    double vel_integral_time_s = 0.0;  // 0: 4 / (2 pi bandwidth)
    double coulomb_nm = 0.8;           // no-load drag torque (gear, seals, bearings) at the motor
    double viscous_nms = 0.0008;       // viscous torque per motor rad/s
    double load_friction = 0.30;       // extra Coulomb force per newton of axial load (1/eta - 1)
    double backlash_m = 20e-6;         // worm-gear backlash as jack length (total play)
    double spindle_friction_n = 300.0; // axial force below which the spindle stays put in the gap
    double stiffness_npm = 2.0e8;      // jack axial stiffness, nut to u-joint (N/m)
    double cyclic_error_m = 0.1e-6;    // main encoder: amplitude per worm turn (1st harmonic)
    double cyclic_error2_m = 0.05e-6;  // ... and the 2nd harmonic
    double brake_nm = 60.0;            // holding brake torque at the motor (power off)
};

// Derived jack-axis constants.
struct JackMechAxis {
    double rad_per_m = 0;  // motor rad per metre of length
    double mass_kg = 0;    // inertia reflected to the jack axis
    double kp = 0, ki = 0; // velocity loop, N/(m/s) and N/m
    double f_limit_n = 0, f_coulomb_n = 0, viscous_nspm = 0, f_brake_n = 0;
};

struct JackMechState {
    double worm_m = 0;     // worm shaft position as jack length (the main encoder's shaft)
    double v_mps = 0;      // worm-side velocity
    double gap_m = 0;      // spindle minus worm position inside the backlash, [-b/2, b/2]
    double v_ref_mps = 0;  // the drive's ramped velocity reference
    double integ_n = 0;    // velocity loop integrator (N)
    double force_n = 0;    // motor force commanded this substep (N, jack axis)
    double load_n = 0;     // axial load, compression positive (N)
    bool stuck = true;     // static friction holds the worm side
};

class JackMechanics {
public:
    JackMechanics() = default;
    JackMechanics(const JackMechParams& p, double pitch_m, double worm_ratio, double bevel_ratio);

    // One substep with the drive's velocity loop on (reference v_ref after the caller's ramp), or
    // with the power off (brake_on: no motor force, the brake's torque adds to the friction).
    void stepVelocity(JackMechState& s, double v_ref_mps, bool brake_on) const;
    // One substep with a given motor force (N, jack axis): the friction and backlash tests.
    void stepForce(JackMechState& s, double motor_force_n) const;

    // True jack length: worm position, plus the spindle's place in the backlash, minus compression.
    double trueLength(const JackMechState& s) const { return s.worm_m + s.gap_m - s.load_n / m_stiff; }
    // What the main encoder reads as length: the worm shaft with its cyclic error.
    double encoderLength(const JackMechState& s) const;
    double torqueNm(const JackMechState& s) const { return s.force_n / m_ax.rad_per_m; }
    // Sets the load and moves the spindle within the gap as the load and friction dictate.
    void setLoad(JackMechState& s, double compression_n) const;
    const JackMechAxis& axis() const { return m_ax; }
    const JackMechParams& params() const { return m_p; }

private:
    void integrate(JackMechState& s, double f_drive, double f_coulomb) const;
    void clampGap(JackMechState& s) const;
    JackMechParams m_p;
    JackMechAxis m_ax;
    double m_stiff = 1e300;
    double m_turn_m = 1;  // jack length per worm turn
};

}  // namespace sim
