#include "firmware/servo.hpp"

#include <algorithm>
#include <cmath>

namespace fw {

Servo::Servo(const kin::Geometry& g, ModeManager& modes, const std::array<hal::JackDrive*, 6>& drives,
             const std::array<hal::AbsoluteEncoder*, 6>& main, const ServoConfig& cfg)
    : m_g(g), m_modes(modes), m_drives(drives), m_main(main), m_cfg(cfg), m_fk(g) {}

bool Servo::readLengths(kin::Lengths& L) {
    for (int i = 0; i < 6; ++i) {
        hal::EncoderReading r = m_main[i]->read();
        if (!r.valid) return false;
        // Jack-level corrections (B13) hook in here: L_act = L_enc + dL_tot.
        L[i] = m_cfg.main_scale.toMetres(r.counts);
    }
    return true;
}

bool Servo::targetLengths(const Setpoint& sp, kin::Lengths& L) const {
    kin::LegSet legs;
    kin::inverseKinematics(m_g, setpointPose(m_g, sp), legs);
    for (int i = 0; i < 6; ++i) {
        // Inverse jack corrections hook in here: L_enc = L_act - dL_tot.
        L[i] = legs.length[i];
        if (!(L[i] >= m_g.leg_min - 1e-6 && L[i] <= m_g.leg_max)) return false;
    }
    return true;
}

bool Servo::init() {
    kin::Lengths L;
    if (!readLengths(L)) {
        m_state.faults |= kFaultEncoderInvalid;
        return false;
    }
    kin::Pose pose;
    if (m_fk.solveCold(L, pose).status != kin::FkStatus::Ok) {
        m_state.faults |= kFaultFk;
        return false;
    }
    m_state.actual_pose = pose;
    m_state.measured = L;
    Setpoint sp;
    kin::mountFromPose(m_g, pose, 0.0, sp.angles);
    // A pose at the zenith lowered along z is on the stow path: hold it as a lift.
    if (sp.angles.el > kin::kPi / 2 - 1e-6) {
        sp.lift_m = pose.t.z();
        sp.angles.el = kin::kPi / 2;
    }
    m_state.actual = sp.angles;
    m_modes.initFrom(sp);
    for (auto* d : m_drives) d->enable();
    m_have_target = false;
    return true;
}

void Servo::slowUpdate() {}

void Servo::hold() {
    for (int i = 0; i < 6; ++i) {
        m_drives[i]->setVelocity(0.0);
        m_prev_cmd[i] = 0.0;
        m_state.command[i] = 0.0;
    }
}

void Servo::tick() {
    ServoState& s = m_state;
    const double dt = m_cfg.dt_s;

    // Feedback path: encoders -> lengths -> FK (warm) -> mount angles.
    kin::Lengths L;
    if (!readLengths(L)) {
        s.faults |= kFaultEncoderInvalid;
        hold();
        return;
    }
    s.measured = L;
    kin::Pose pose;
    kin::FkResult fr = m_fk.solve(L, s.actual_pose, pose);
    if (fr.status != kin::FkStatus::Ok) fr = m_fk.solveCold(L, pose);
    if (fr.status != kin::FkStatus::Ok) {
        s.faults |= kFaultFk;
        hold();
        return;
    }
    s.fk_iterations = fr.iterations;
    s.actual_pose = pose;
    kin::mountFromPose(m_g, pose, s.actual.az, s.actual);

    bool enabled = true;
    for (auto* d : m_drives) {
        hal::DriveState st = d->state();
        if (st == hal::DriveState::Fault) s.faults |= kFaultDrive;
        if (st != hal::DriveState::OperationEnabled) enabled = false;
    }
    s.enabled = enabled;

    // Command path: the target for now is last tick's target for this instant; the next one is
    // the setpoint one tick ahead, time-scaled down when a jack would exceed its speed.
    if (!m_have_target) {
        if (!targetLengths(m_modes.current(), m_prev_target)) {
            s.faults |= kFaultTarget;
            hold();
            return;
        }
        m_have_target = true;
    }
    const kin::Lengths& now = m_prev_target;
    double k = enabled ? 1.0 : 0.0;  // the path waits until the drives are enabled
    kin::Lengths next;
    Setpoint sp = m_modes.peek(k * dt);
    if (!targetLengths(sp, next)) {
        s.faults |= kFaultTarget;
        hold();
        return;
    }
    double ffmax = 0;
    for (int i = 0; i < 6; ++i) ffmax = std::max(ffmax, std::fabs(next[i] - now[i]) / dt);
    const double vff = 0.95 * m_cfg.vmax_mps;  // leave room for the position loop
    if (ffmax > vff) {
        k *= vff / ffmax;
        sp = m_modes.peek(k * dt);
        if (!targetLengths(sp, next)) {
            s.faults |= kFaultTarget;
            hold();
            return;
        }
    }
    m_modes.advance(k * dt);
    s.time_scale = k;
    s.commanded = sp.angles;
    s.commanded_lift_m = sp.lift_m;

    // Per-jack loop: feed-forward of the leg rate over this tick (plus the drive lag's share of
    // the change in rate), and a proportional correction of the following error.
    kin::Lengths v;
    double vabs = 0;
    for (int i = 0; i < 6; ++i) {
        const double ff = (next[i] - now[i]) / dt;
        s.following[i] = now[i] - L[i];
        v[i] = ff + m_cfg.kp_per_s * s.following[i];
        vabs = std::max(vabs, std::fabs(v[i]));
    }
    // Coordinated saturation: all six scaled together, for speed and then for acceleration.
    double scale = 1.0;
    if (vabs > m_cfg.vmax_mps) scale = m_cfg.vmax_mps / vabs;
    double dvmax = 0;
    for (int i = 0; i < 6; ++i) dvmax = std::max(dvmax, std::fabs(v[i] * scale - m_prev_cmd[i]));
    const double dvlim = m_cfg.amax_mps2 * dt;
    double ascale = dvmax > dvlim ? dvlim / dvmax : 1.0;
    for (int i = 0; i < 6; ++i) {
        double out = m_prev_cmd[i] + (v[i] * scale - m_prev_cmd[i]) * ascale;
        if (!enabled) out = 0.0;
        s.command[i] = out;
        m_prev_cmd[i] = out;
        m_drives[i]->setVelocity(out);
    }
    s.saturation = scale * ascale;
    s.target = next;
    m_prev_target = next;
}

}  // namespace fw
