#include "host-sim/sim/jack_plant.hpp"

#include <cmath>

namespace sim {

JackPlant::JackPlant(const JackPlantParams& params, double initial_length_m)
    : m_params(params), m_lag_factor(std::exp(-params.dt_s / params.tau_s)), m_length_m(initial_length_m),
      m_mech_on(params.mech.enabled),
      m_mech(params.mech, params.pitch_m, params.worm_ratio, params.bevel_ratio) {
    setLength(initial_length_m);
}

void JackPlant::setLoad(double compression_n) {
    if (!m_mech_on || !std::isfinite(compression_n)) return;
    m_mech.setLoad(m_ms, compression_n);
    m_length_m = m_mech.trueLength(m_ms);
}

void JackPlant::setLength(double length_m) {
    if (!std::isfinite(length_m)) length_m = m_params.min_length_m;
    m_length_m = std::fmin(std::fmax(length_m, m_params.min_length_m), m_params.max_length_m);
    m_velocity_mps = 0.0;
    if (m_mech_on) {  // at rest at that true length under the present load
        m_ms.v_mps = m_ms.v_ref_mps = m_ms.integ_n = 0.0;
        m_ms.stuck = true;
        m_ms.worm_m = m_length_m - m_ms.gap_m + m_ms.load_n / m_params.mech.stiffness_npm;
    }
}

hal::Status JackPlant::commandEnable() {
    switch (m_state) {
        case hal::DriveState::Fault: return hal::Status::Fault;
        case hal::DriveState::QuickStopActive: return hal::Status::NotReady;
        case hal::DriveState::OperationEnabled: return hal::Status::Ok;
        default:
            m_enable_requested = true;
            return hal::Status::Ok;
    }
}

hal::Status JackPlant::commandDisable() {
    if (m_state != hal::DriveState::Fault) m_state = hal::DriveState::SwitchOnDisabled;
    m_enable_requested = false;
    m_enable_progress = 0;
    m_setpoint_mps = 0.0;
    return hal::Status::Ok;
}

hal::Status JackPlant::commandQuickStop() {
    m_enable_requested = false;
    m_enable_progress = 0;
    m_setpoint_mps = 0.0;
    if (m_state == hal::DriveState::OperationEnabled) {
        m_state = hal::DriveState::QuickStopActive;
    } else if (m_state == hal::DriveState::ReadyToSwitchOn || m_state == hal::DriveState::SwitchedOn) {
        m_state = hal::DriveState::SwitchOnDisabled;
    }
    return hal::Status::Ok;
}

hal::Status JackPlant::commandFaultReset() {
    if (m_state == hal::DriveState::Fault) {
        m_state = hal::DriveState::SwitchOnDisabled;
        m_fault_code = hal::drive_fault::kNone;
    }
    return hal::Status::Ok;
}

hal::Status JackPlant::commandVelocity(double speed_mps) {
    if (!std::isfinite(speed_mps)) return hal::Status::Invalid;
    if (m_state == hal::DriveState::Fault) return hal::Status::Fault;
    if (m_state != hal::DriveState::OperationEnabled) return hal::Status::NotReady;
    const double vmax = m_params.max_speed_mps;
    m_setpoint_mps = speed_mps > vmax ? vmax : (speed_mps < -vmax ? -vmax : speed_mps);
    return hal::Status::Ok;
}

void JackPlant::injectFault(std::uint16_t code) {
    m_state = hal::DriveState::Fault;
    m_fault_code = code == hal::drive_fault::kNone ? kInjectedFault : code;
    m_enable_requested = false;
    m_enable_progress = 0;
    m_setpoint_mps = 0.0;
}

// Constant deceleration to standstill; the length integral is exact for the ramp (stops mid-step).
void JackPlant::rampToZero(double decel_mps2) {
    const double v = m_velocity_mps;
    const double dv = decel_mps2 * m_params.dt_s;
    if (std::fabs(v) <= dv) {
        m_length_m += 0.5 * v * std::fabs(v) / decel_mps2;  // v * t_stop / 2 with t_stop = |v| / a
        m_velocity_mps = 0.0;
    } else {
        const double v1 = v - std::copysign(dv, v);
        m_length_m += 0.5 * (v + v1) * m_params.dt_s;
        m_velocity_mps = v1;
    }
}

// First-order lag toward the setpoint, discretised exactly over dt (zero-order-hold setpoint):
//   v1 = s + (v0 - s) e,  e = exp(-dt/tau),  dL = s dt + (v0 - s) tau (1 - e).
// When that velocity change would exceed max_accel * dt the step is a constant-acceleration ramp
// instead (exact trapezoid). The lag never overshoots its setpoint, so |v| <= max_speed holds.
void JackPlant::followSetpoint() {
    const double v0 = m_velocity_mps;
    const double s = m_setpoint_mps;
    const double dt = m_params.dt_s;
    const double v_lag = s + (v0 - s) * m_lag_factor;
    const double dv_max = m_params.max_accel_mps2 * dt;
    if (std::fabs(v_lag - v0) <= dv_max) {
        m_length_m += s * dt + (v0 - s) * m_params.tau_s * (1.0 - m_lag_factor);
        m_velocity_mps = v_lag;
    } else {
        const double v1 = v0 + std::copysign(dv_max, v_lag - v0);
        m_length_m += 0.5 * (v0 + v1) * dt;
        m_velocity_mps = v1;
    }
}

// The drive train in substeps: the drive's acceleration-limited reference (profile velocity), its
// PI velocity loop, quick-stop ramp or brake; the stops act on the worm side.
void JackPlant::stepMechanics() {
    const JackMechParams& mp = m_params.mech;
    const int n = mp.substep_s > 0 ? static_cast<int>(std::lround(m_params.dt_s / mp.substep_s)) : 1;
    const double h = m_params.dt_s / (n < 1 ? 1 : n);
    m_peak_torque_nm = 0.0;
    for (int k = 0; k < n; ++k) {
        double& vr = m_ms.v_ref_mps;
        auto ramp = [&](double target, double a) {
            const double dv = a * h;
            vr = std::fabs(target - vr) <= dv ? target : vr + std::copysign(dv, target - vr);
        };
        switch (m_state) {
            case hal::DriveState::OperationEnabled:
                ramp(m_setpoint_mps, m_params.max_accel_mps2);
                m_mech.stepVelocity(m_ms, vr, false);
                break;
            case hal::DriveState::QuickStopActive:
                ramp(0.0, m_params.quick_stop_decel_mps2);
                m_mech.stepVelocity(m_ms, vr, false);
                if (vr == 0.0 && std::fabs(m_ms.v_mps) < 1e-7) m_state = hal::DriveState::SwitchOnDisabled;
                break;
            default:
                vr = 0.0;
                m_mech.stepVelocity(m_ms, 0.0, true);
                break;
        }
        m_peak_torque_nm = std::fmax(m_peak_torque_nm, std::fabs(m_mech.torqueNm(m_ms)));
        if (m_ms.worm_m <= m_params.min_length_m && m_ms.v_mps <= 0.0) {
            m_ms.worm_m = m_params.min_length_m;
            m_ms.v_mps = 0.0;
        } else if (m_ms.worm_m >= m_params.max_length_m && m_ms.v_mps >= 0.0) {
            m_ms.worm_m = m_params.max_length_m;
            m_ms.v_mps = 0.0;
        }
    }
    m_length_m = m_mech.trueLength(m_ms);
    m_velocity_mps = m_ms.v_mps;
}

void JackPlant::step() {
    ++m_steps;
    // Power state machine: one state per step while enabling.
    if (m_enable_requested) {
        ++m_enable_progress;
        const std::uint32_t n = m_params.enable_ticks == 0 ? 1 : m_params.enable_ticks;
        if (m_enable_progress >= n) {
            m_state = hal::DriveState::OperationEnabled;
            m_enable_requested = false;
            m_enable_progress = 0;
            m_setpoint_mps = 0.0;
        } else if (m_enable_progress * 3 >= n * 2) {
            m_state = hal::DriveState::SwitchedOn;
        } else {
            m_state = hal::DriveState::ReadyToSwitchOn;
        }
    }

    if (m_mech_on) {
        stepMechanics();
        return;
    }
    switch (m_state) {
        case hal::DriveState::OperationEnabled: followSetpoint(); break;
        case hal::DriveState::QuickStopActive:
            rampToZero(m_params.quick_stop_decel_mps2);
            if (m_velocity_mps == 0.0) m_state = hal::DriveState::SwitchOnDisabled;
            break;
        default: rampToZero(m_params.brake_decel_mps2); break;
    }

    // Physical stops: the jack cannot pass them; velocity into the stop is lost.
    if (m_length_m <= m_params.min_length_m) {
        m_length_m = m_params.min_length_m;
        if (m_velocity_mps < 0.0) m_velocity_mps = 0.0;
    } else if (m_length_m >= m_params.max_length_m) {
        m_length_m = m_params.max_length_m;
        if (m_velocity_mps > 0.0) m_velocity_mps = 0.0;
    }
}

}  // namespace sim
