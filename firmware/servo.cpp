#include "firmware/servo.hpp"

#include <algorithm>
#include <cmath>

namespace fw {

Servo::Servo(const kin::Geometry& g, ModeManager& modes, const std::array<hal::JackDrive*, kin::kJackCount>& drives,
             const std::array<hal::AbsoluteEncoder*, kin::kJackCount>& main, const ServoConfig& cfg)
    : m_nominal(g), m_geo(g), m_modes(modes), m_drives(drives), m_main(main), m_cfg(cfg), m_fk(m_geo) {
    m_state.switches.enabled = 0;  // no set: pass-through
    m_cfg.measure_delay_ticks = std::clamp(m_cfg.measure_delay_ticks, 0, kMaxDelayTicks);
    m_law.configure(m_cfg.law);
    m_modes.setMountFrame(this);  // the mode manager checks targets where the mount will be
}

bool Servo::toMount(const kin::MountAngles& sky, kin::MountAngles& mount) const {
    mount = sky;
    const corr::CorrectionSet* cs = set();
    if (!cs) return true;
    corr::Inputs in = m_in;
    in.hexpol = sky.hexpol;
    corr::Values v;
    return corr::telescopeInverse(cs->telescope, m_tel_slow, m_state.switches, in, sky.az, sky.el, mount.az, mount.el, v) ==
           corr::Status::Ok;
}

void Servo::pushHistory(const kin::Lengths& L, const kin::MountAngles& a) {
    m_hist_head = (m_hist_head + 1) % kHistory;
    m_target_hist[static_cast<std::size_t>(m_hist_head)] = L;
    m_angles_hist[static_cast<std::size_t>(m_hist_head)] = a;
}

void Servo::setCorrections(corr::CorrectionBuffer* buffer) {
    m_corr = buffer;
    if (m_corr && m_corr->generation() > 0) {
        m_state.switches = m_corr->active().defaults;
        m_state.corrections_generation = m_corr->generation();
    } else {
        m_state.switches.enabled = 0;
    }
    prepareCorrections();
}

void Servo::prepareCorrections() {
    resetWarmStart();
    const corr::CorrectionSet* cs = set();
    m_prepared_generation = m_corr ? m_corr->generation() : 0;
    if (!cs) return;
    if (!m_weather_live)  // the configured default weather, else the set's annual means
        m_in.weather = m_cfg.has_default_weather ? m_cfg.default_weather : cs->telescope.refraction.weather;
    m_jack_slow = corr::jackSlow(cs->jack, m_in);
    m_tel_slow = corr::telescopeSlow(cs->telescope, m_in);
}

void Servo::attachSensors(hal::TemperatureSensors* temps, hal::WeatherStation* weather) {
    m_temps = temps;
    m_weather = weather;
}

Setpoint Servo::holdSetpoint(const kin::Pose& pose, const kin::MountAngles& mount, const kin::MountAngles& actual,
                             double stow_dz) {
    Setpoint sp;
    sp.angles = actual;
    // Lowered along z by more than 1 mm: on the stow path, which is at the zenith at hexpol 0 (ModeManager
    // stow()), lowered, no lower than the stow. A stow read through a geometry or corrections off by
    // tenths of a mm looks tilted and turned by minutes of arc and a little lower; held as the path's
    // own pose it moves by as much, into the travel rather than out of it.
    if (pose.t.z() < -1e-3) {
        sp.angles = kin::MountAngles{mount.az, kin::kPi / 2, 0.0};
        sp.lift_m = std::max(pose.t.z(), stow_dz);
    }
    return sp;
}

kin::FkResult Servo::locate(const kin::Lengths& L, const corr::CorrectionSet* cs, const kin::Pose* warm,
                            bool twist_stale, kin::Pose& pose) {
    // B3 takes the spindle twist of the last pose. A stale one (at init, after a set or switch
    // change) is found again from each pass's pose; it changes slowly with the pose, so the third
    // pass moves the pose by well under a nanometre.
    const int passes = cs && twist_stale && m_state.switches.on(corr::kRotation) ? 3 : 1;
    kin::FkResult fr;
    for (int k = 0; k < passes; ++k) {
        kin::Lengths Lact = L;
        if (cs) corr::jackForward(cs->jack, m_jack_slow, m_state.switches, m_in, L, Lact, m_state.corrections);  // B13
        fr = warm ? m_fk.solve(Lact, *warm, pose, m_fk_warm) : kin::FkResult{};
        if (fr.status != kin::FkStatus::Ok) fr = m_fk.solveCold(Lact, pose);
        if (fr.status != kin::FkStatus::Ok) return fr;
        if (k + 1 < passes) updateTwist(pose);
    }
    return fr;
}

void Servo::updateTwist(const kin::Pose& pose) {
    kin::LegSet legs;
    kin::inverseKinematics(m_geo, pose, legs);
    kin::legTwist(m_geo, pose, legs, m_in.beta);
}

bool Servo::readLengths(kin::Lengths& L) {
    for (int i = 0; i < kin::kJacks; ++i) {
        hal::EncoderReading r = m_main[i]->read();
        if (!r.valid) return false;
        L[i] = m_cfg.main_scale[static_cast<std::size_t>(i)].toMetres(r.counts);
    }
    return true;
}

// Command path: desired (actual) position -> telescope corrections inverted (B14/B15) -> mount
// angles -> pose -> IK -> actual lengths -> jack corrections inverted (B13) -> encoder lengths.
bool Servo::targetLengths(const Setpoint& sp, kin::Lengths& L) {
    Setpoint m = sp;
    const corr::CorrectionSet* cs = set();
    corr::Values v;
    if (cs && sp.lift_m == 0.0) {
        m_in.hexpol = sp.angles.hexpol;
        if (corr::telescopeInverse(cs->telescope, m_tel_slow, m_state.switches, m_in, sp.angles.az, sp.angles.el,
                                   m.angles.az, m.angles.el, v, m_cmd_daz, m_cmd_del) != corr::Status::Ok) {
            resetWarmStart();
            return false;
        }
        m_cmd_daz = kin::wrapPi(sp.angles.az - m.angles.az);
        m_cmd_del = sp.angles.el - m.angles.el;
    }
    kin::LegSet legs;
    kin::inverseKinematics(m_geo, setpointPose(m_geo, m), legs);
    if (cs) {
        if (corr::jackInverse(cs->jack, m_jack_slow, m_state.switches, m_in, legs.length, L, v, &m_cmd_dl) !=
            corr::Status::Ok) {
            resetWarmStart();
            return false;
        }
        m_cmd_dl = v.dl_tot;
    } else {
        L = legs.length;
    }
    // The travel limits are on the physical lengths; the encoder lengths differ by the corrections.
    for (int i = 0; i < kin::kJacks; ++i)
        if (!(legs.length[i] >= m_geo.leg_min - 1e-6 && legs.length[i] <= m_geo.leg_max)) return false;
    return true;
}

void Servo::slowUpdate() {
    if (m_temps) {
        hal::TemperatureSnapshot t{};
        if (m_temps->read(t) == hal::Status::Ok) {
            for (int i = 0; i < kin::kJacks; ++i)
                for (int k = 0; k < 3; ++k)
                    if (t.jack[i][k].valid) m_in.jack_temp_c[i][k] = t.jack[i][k].celsius();
            // B4/B5: the lower joints follow the cone's mean temperature.
            const corr::CorrectionSet* cs = set();
            double cone[hal::kConeSensorCount];
            for (int k = 0; k < hal::kConeSensorCount; ++k) cone[k] = t.cone[k].valid ? t.cone[k].celsius() : std::nan("");
            double mean_c;
            kin::Geometry g;
            if (cs && m_state.switches.on(corr::kCone) && corr::coneTemperature(cone, hal::kConeSensorCount, mean_c) &&
                corr::coneGeometry(m_nominal_params, cs->jack, mean_c, g) == kin::GeometryError::Ok)
                m_geo = g;
            else if (!(cs && m_state.switches.on(corr::kCone)))
                m_geo = m_nominal;
        }
    }
    if (m_weather) {
        hal::WeatherReading w{};
        if (m_weather->read(w) == hal::Status::Ok && w.valid) {
            m_weather_live = true;
            m_in.weather.pressure_hpa = w.pressure_pa / 100.0;
            m_in.weather.temp_c = w.temperature_k - 273.15;
            m_in.weather.humidity_pct = w.relative_humidity * 100.0;
            m_in.wind_speed_mps = w.wind_speed_mps;
            m_in.wind_from = w.wind_direction;
        }
    }
    prepareCorrections();
}

bool Servo::init(bool enable_drives) {
    slowUpdate();  // the corrections' temperatures and weather as they are now
    kin::Lengths L;
    if (!readLengths(L)) {
        m_state.faults |= kFaultEncoderInvalid;
        return false;
    }
    kin::Pose pose;
    const corr::CorrectionSet* cs = preparedSet();
    if (locate(L, cs, nullptr, true, pose).status != kin::FkStatus::Ok) {
        m_state.faults |= kFaultFk;
        return false;
    }
    if (m_law.loadModelOn()) {  // the encoders' unseen length at this pose, then the pose again
        m_law.updateUnseen(m_geo, pose, m_in.wind_speed_mps, m_in.wind_from);
        kin::Lengths La = L;
        m_law.addUnseen(La);
        if (locate(La, cs, nullptr, true, pose).status != kin::FkStatus::Ok) {
            m_state.faults |= kFaultFk;
            return false;
        }
    }
    m_state.actual_pose = pose;
    m_state.measured = L;
    kin::mountFromPose(m_geo, pose, 0.0, m_state.mount);
    m_state.actual = m_state.mount;
    if (cs && m_state.mount.el < kin::kPi / 2 - 1e-6) {
        m_in.hexpol = m_state.mount.hexpol;
        corr::telescopeForward(cs->telescope, m_tel_slow, m_state.switches, m_in, m_state.mount.az, m_state.mount.el,
                               m_state.actual.az, m_state.actual.el, m_state.corrections);
    }
    const Setpoint sp = holdSetpoint(pose, m_state.mount, m_state.actual, m_geo.stow_dz);
    m_state.actual = sp.angles;
    m_modes.initFrom(sp);
    if (enable_drives)
        for (auto* d : m_drives) (void)d->enable();  // refused: the servo's `enabled` stays false and nothing moves
    m_have_target = false;
    return true;
}



void Servo::override(const kin::Lengths& v) {
    for (int i = 0; i < kin::kJacks; ++i) {
        (void)m_drives[i]->setVelocity(v[i]);  // refused by a disabled drive: nothing moves (its state is read each tick)
        m_prev_cmd[i] = v[i];
        m_state.command[i] = v[i];
    }
}

void Servo::hold() {
    m_law.resetIntegral();
    for (int i = 0; i < kin::kJacks; ++i) {
        (void)m_drives[i]->setVelocity(0.0);  // refused by a disabled drive: it is not moving
        m_prev_cmd[i] = 0.0;
        m_state.command[i] = 0.0;
    }
}

void Servo::tick() {
    m_causes = 0;
    tickBody();
    m_state.faults |= m_causes;
    if (m_reset_request) {
        m_reset_request = false;
        m_state.faults = m_causes;
    }
}

// One tick of the servo, stage by stage: a stage that faults holds and ends the tick.
void Servo::tickBody() {
    ServoState& s = m_state;
    takePendingSet();
    kin::Lengths L;
    if (!readFeedback(L)) return;
    const corr::CorrectionSet* cs = preparedSet();
    kin::Pose pose;
    if (!locatePose(L, cs, pose)) return;
    applyCorrections(cs, pose);
    const bool enabled = readDriveStates();
    s.enabled = enabled;

    // Command path: the target for now is last tick's target for this instant; the next one is
    // the setpoint one tick ahead, time-scaled down when a jack would exceed its speed.
    const bool had_target = m_have_target;
    const kin::MountAngles prev_commanded = s.commanded;
    if (!ensureTarget(pose)) return;
    kin::Lengths next;
    Setpoint sp;
    if (!advanceMode(enabled, next, sp)) return;
    recordCommand(sp, had_target, prev_commanded);
    kin::Lengths v;
    const double vabs = jackVelocities(L, next, enabled, had_target, v);
    s.saturation = saturateAndWrite(v, vabs, enabled);
    s.target = next;
    pushHistory(next, sp.angles);
}

// A newly loaded correction set takes effect here, between ticks, never within one.
void Servo::takePendingSet() {
    if (m_corr && m_corr->swapIfPending()) {
        m_state.switches = m_corr->active().defaults;
        m_state.corrections_generation = m_corr->generation();
        m_rehold = true;
    }
}

// Feedback path, first step: encoders -> lengths (plus the load model's unseen length).
bool Servo::readFeedback(kin::Lengths& L) {
    ServoState& s = m_state;
    s.encoders_ok = readLengths(L);
    if (!s.encoders_ok) {
        m_causes |= kFaultEncoderInvalid;
        hold();
        return false;
    }
    s.measured = L;
    m_law.addUnseen(L);  // + the load model's length the encoders cannot see (off: nothing)
    return true;
}

// Feedback path: lengths -> FK (warm) -> pose -> mount angles.
bool Servo::locatePose(const kin::Lengths& L, const corr::CorrectionSet* cs, kin::Pose& pose) {
    ServoState& s = m_state;
    const kin::FkResult fr = locate(L, cs, &s.actual_pose, m_rehold, pose);
    if (fr.status != kin::FkStatus::Ok) {
        m_causes |= kFaultFk;
        hold();
        return false;
    }
    s.fk_iterations = fr.iterations;
    s.actual_pose = pose;
    m_law.updateUnseen(m_geo, pose, m_in.wind_speed_mps, m_in.wind_from, m_cfg.dt_s);  // next reading's unseen length (off: nothing)
    kin::mountFromPose(m_geo, pose, s.mount.az, s.mount);
    s.actual = s.mount;
    return true;
}

// Mount angles -> the telescope's actual position (the correction set's forward path).
void Servo::applyCorrections(const corr::CorrectionSet* cs, const kin::Pose& pose) {
    ServoState& s = m_state;
    if (!cs) return;
    // B3 needs the spindle twist of the current pose; B14/B15 give the actual position.
    if (s.switches.on(corr::kRotation)) updateTwist(pose);  // the twist feeds only B3
    m_in.hexpol = s.mount.hexpol;
    if (s.mount.el < kin::kPi / 2 - 1e-9 || s.commanded_lift_m == 0.0)
        corr::telescopeForward(cs->telescope, m_tel_slow, s.switches, m_in, s.mount.az, s.mount.el, s.actual.az,
                               s.actual.el, s.corrections);
}

// Latches a drive fault; true when every drive is in Operation Enabled.
bool Servo::readDriveStates() {
    bool enabled = true;
    for (auto* d : m_drives) {
        hal::DriveState st = d->state();
        if (st == hal::DriveState::Fault) m_causes |= kFaultDrive;
        if (st != hal::DriveState::OperationEnabled) enabled = false;
    }
    return enabled;
}

// The target history holds a target for now: re-hold after a new set or switch, and fill the
// history from the current setpoint when there is none.
bool Servo::ensureTarget(const kin::Pose& pose) {
    ServoState& s = m_state;
    // A new set or switch moves where these readings put the mount; holding, hold there (a hold
    // computed without them may lie a fraction of a mm outside the travel at the stow).
    if (m_rehold) {
        m_rehold = false;
        if (!m_modes.moving()) {
            m_modes.rehold(holdSetpoint(pose, s.mount, s.actual, m_geo.stow_dz));
            m_have_target = false;
        }
    }
    if (!m_have_target) {
        const Setpoint cur = m_modes.current();
        kin::Lengths first;
        if (!targetLengths(cur, first)) {
            m_causes |= kFaultTarget;
            hold();
            return false;
        }
        for (int j = 0; j < kHistory; ++j) pushHistory(first, cur.angles);
        m_have_target = true;
    }
    // The measurement is compared with the target of the instant it was taken, measure_delay_ticks ago.
    s.measured_setpoint = m_angles_hist[static_cast<std::size_t>(histIndex(m_cfg.measure_delay_ticks))];
    return true;
}

// Advances the mode by one tick, time-scaled so that no jack's feed-forward exceeds 95 % of
// its speed limit; sp and next are the setpoint one tick ahead and its jack lengths.
bool Servo::advanceMode(bool enabled, kin::Lengths& next, Setpoint& sp) {
    const double dt = m_cfg.dt_s;
    const kin::Lengths& now = m_target_hist[static_cast<std::size_t>(histIndex(0))];
    double k = enabled ? 1.0 : 0.0;  // the path waits until the drives are enabled
    sp = m_modes.peek(k * dt);
    if (!targetLengths(sp, next)) {
        m_causes |= kFaultTarget;
        hold();
        return false;
    }
    double ffmax = 0;
    for (int i = 0; i < kin::kJacks; ++i) ffmax = std::max(ffmax, std::fabs(next[i] - now[i]) / dt);
    const double vff = 0.95 * m_cfg.vmax_mps;  // leave room for the position loop
    if (ffmax > vff) {
        k *= vff / ffmax;
        sp = m_modes.peek(k * dt);
        if (!targetLengths(sp, next)) {
            m_causes |= kFaultTarget;
            hold();
            return false;
        }
    }
    m_modes.advance(k * dt);
    m_state.time_scale = k;
    return true;
}

// The commanded setpoint and its mount rates (for the windup model term of the next tick).
void Servo::recordCommand(const Setpoint& sp, bool had_target, const kin::MountAngles& prev_commanded) {
    ServoState& s = m_state;
    const double dt = m_cfg.dt_s;
    s.commanded = sp.angles;
    // Commanded mount rates for the windup model term (the next tick's corrections, both directions).
    m_in.az_rate = had_target ? kin::wrapPi(sp.angles.az - prev_commanded.az) / dt : 0.0;
    m_in.el_rate = had_target ? (sp.angles.el - prev_commanded.el) / dt : 0.0;
    s.commanded_lift_m = sp.lift_m;
}

// Per-jack loop: feed-forward of the leg rate over this tick (plus the drive lag's share of the
// change in rate), and a proportional (and integral) correction of the following error.
// Returns the largest |v| (m/s).
double Servo::jackVelocities(const kin::Lengths& L, const kin::Lengths& next, bool enabled, bool had_target,
                             kin::Lengths& v) {
    ServoState& s = m_state;
    const double dt = m_cfg.dt_s;
    const kin::Lengths& now = m_target_hist[static_cast<std::size_t>(histIndex(0))];
    const kin::Lengths& at_measurement = m_target_hist[static_cast<std::size_t>(histIndex(m_cfg.measure_delay_ticks))];
    double vabs = 0;
    for (int i = 0; i < kin::kJacks; ++i) {
        // The drive's first-order lag (lag_s) delays the rate it reaches: lead it by lag_s times the
        // rate's change (backward difference over the last tick).
        const double rate = (next[i] - now[i]) / dt;
        const double ff = rate + (had_target ? m_cfg.lag_s * (rate - m_prev_rate[i]) / dt : 0.0);
        m_prev_rate[i] = rate;
        s.following[i] = at_measurement[i] - L[i];
        v[i] = ff + m_cfg.kp_per_s * s.following[i] +
               m_law.integral(i, s.following[i], dt, enabled && had_target, s.saturation < 1.0);
        vabs = std::max(vabs, std::fabs(v[i]));
    }
    return vabs;
}

// Coordinated saturation: all six scaled together, for speed and then for acceleration; then
// written to the drives (zero while any is not enabled). Returns the combined scale (1: none).
double Servo::saturateAndWrite(const kin::Lengths& v, double vabs, bool enabled) {
    ServoState& s = m_state;
    const double dt = m_cfg.dt_s;
    double scale = 1.0;
    if (vabs > m_cfg.vmax_mps) scale = m_cfg.vmax_mps / vabs;
    double dvmax = 0;
    for (int i = 0; i < kin::kJacks; ++i) dvmax = std::max(dvmax, std::fabs(v[i] * scale - m_prev_cmd[i]));
    const double dvlim = m_cfg.amax_mps2 * dt;
    double ascale = dvmax > dvlim ? dvlim / dvmax : 1.0;
    for (int i = 0; i < kin::kJacks; ++i) {
        double out = m_prev_cmd[i] + (v[i] * scale - m_prev_cmd[i]) * ascale;
        if (!enabled) out = 0.0;
        s.command[i] = out;
        m_prev_cmd[i] = out;
        (void)m_drives[i]->setVelocity(out);  // refused by a disabled drive: nothing moves (its state is read each tick)
    }
    return scale * ascale;
}

}  // namespace fw
