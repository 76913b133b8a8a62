#include "host-sim/sim/jack_mechanics.hpp"

#include <cmath>

namespace sim {

namespace {
constexpr double kTwoPi = 6.283185307179586;
}

JackMechanics::JackMechanics(const JackMechParams& p, double pitch_m, double worm_ratio, double bevel_ratio) : m_p(p) {
    m_ax.rad_per_m = kTwoPi * worm_ratio * bevel_ratio / pitch_m;
    const double n2 = m_ax.rad_per_m * m_ax.rad_per_m;
    m_ax.mass_kg = p.inertia_kgm2 * n2;
    const double w = kTwoPi * p.vel_bandwidth_hz;
    const double ti = p.vel_integral_time_s > 0 ? p.vel_integral_time_s : 4.0 / w;
    m_ax.kp = m_ax.mass_kg * w;
    m_ax.ki = m_ax.kp / ti;
    m_ax.f_limit_n = p.torque_limit_nm * m_ax.rad_per_m;
    m_ax.f_coulomb_n = p.coulomb_nm * m_ax.rad_per_m;
    m_ax.viscous_nspm = p.viscous_nms * n2;
    m_ax.f_brake_n = p.brake_nm * m_ax.rad_per_m;
    m_stiff = p.stiffness_npm > 0 ? p.stiffness_npm : 1e300;
    m_turn_m = pitch_m / worm_ratio;
}

double JackMechanics::encoderLength(const JackMechState& s) const {
    const double ph = kTwoPi * s.worm_m / m_turn_m;
    return s.worm_m + m_p.cyclic_error_m * std::sin(ph) + m_p.cyclic_error2_m * std::sin(2.0 * ph + 0.7);
}

// Above the spindle's own friction the load holds the spindle on the flank it pushes toward
// (compression: the lower one, gap -b/2); below it the spindle stays where it is inside the play.
void JackMechanics::setLoad(JackMechState& s, double compression_n) const {
    s.load_n = compression_n;
    clampGap(s);
}

void JackMechanics::clampGap(JackMechState& s) const {
    const double h = 0.5 * m_p.backlash_m;
    if (std::fabs(s.load_n) > m_p.spindle_friction_n) s.gap_m = s.load_n > 0 ? -h : h;
    else s.gap_m = std::fmin(std::fmax(s.gap_m, -h), h);
}

// Semi-implicit step of M dv/dt = F_drive - F_transmitted - c v - F_c sign(v), with stiction at
// rest: the worm side starts only when the applied force exceeds the Coulomb force, and stops
// (sticks) when the velocity would change sign within the step.
void JackMechanics::integrate(JackMechState& s, double f_drive, double f_coulomb) const {
    const double h = m_p.substep_s;
    // The spindle passes its load to the worm only above its own friction (on the flank).
    const double f_tr = std::fabs(s.load_n) > m_p.spindle_friction_n ? s.load_n : 0.0;
    const double fa = f_drive - f_tr;
    const double v0 = s.v_mps;
    double v1;
    if (s.stuck || v0 == 0.0) {
        if (std::fabs(fa) <= f_coulomb) {
            s.stuck = true;
            s.v_mps = 0.0;
            return;
        }
        v1 = (fa - std::copysign(f_coulomb, fa)) / m_ax.mass_kg * h;
        s.stuck = false;
    } else {
        v1 = v0 + (fa - std::copysign(f_coulomb, v0) - m_ax.viscous_nspm * v0) / m_ax.mass_kg * h;
        if (v1 * v0 < 0.0) {  // friction reverses nothing: it stops the worm side
            v1 = 0.0;
            s.stuck = true;
        }
    }
    const double dx = 0.5 * (v0 + v1) * h;
    s.worm_m += dx;
    s.gap_m -= dx;  // the spindle stays unless a flank or its load moves it
    clampGap(s);
    s.v_mps = v1;
}

void JackMechanics::stepForce(JackMechState& s, double motor_force_n) const {
    s.force_n = motor_force_n;
    integrate(s, motor_force_n, m_ax.f_coulomb_n + m_p.load_friction * std::fabs(s.load_n));
}

void JackMechanics::stepVelocity(JackMechState& s, double v_ref_mps, bool brake_on) const {
    s.v_ref_mps = v_ref_mps;
    const double fc = m_ax.f_coulomb_n + m_p.load_friction * std::fabs(s.load_n);
    if (brake_on) {
        s.integ_n = 0.0;
        s.force_n = 0.0;
        integrate(s, 0.0, fc + m_ax.f_brake_n);
        return;
    }
    // PI velocity loop with the torque limit; anti-windup by back-calculation to the limit.
    const double e = v_ref_mps - s.v_mps;
    s.integ_n += m_ax.ki * e * m_p.substep_s;
    double f = m_ax.kp * e + s.integ_n;
    if (f > m_ax.f_limit_n) {
        f = m_ax.f_limit_n;
        s.integ_n = f - m_ax.kp * e;
    } else if (f < -m_ax.f_limit_n) {
        f = -m_ax.f_limit_n;
        s.integ_n = f - m_ax.kp * e;
    }
    s.force_n = f;
    integrate(s, f, fc);
}

}  // namespace sim
