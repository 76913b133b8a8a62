// sim::JackPlant: one jack's physics for host-sim (drive velocity loop as a first-order lag with speed
// and acceleration limits, CiA 402 power states, spindle/worm/bevel gearing, end stops, both encoders);
// with JackPlantParams::mech enabled the drive train of sim::JackMechanics instead of the lag.
#pragma once
#include <cstdint>
#include "hal/clock.hpp"
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"
#include "hal/status.hpp"
#include "host-sim/sim/jack_mechanics.hpp"

namespace sim {

// The fault code of an injected drive fault given without a cause (injectFault(kNone)); 0xFFxx are
// the project's own codes (hal/jack_drive.hpp), 0xFFFF the simulation's.
constexpr std::uint16_t kInjectedFault = 0xFFFF;

struct JackPlantParams {
    double dt_s = hal::kTickS;            // integration step = the 5 ms tick
    double tau_s = 0.020;                 // drive velocity loop time constant
    double max_speed_mps = 0.020;         // stroke rate limit (seed: 0-20 mm/s); setpoints are clamped
    double max_accel_mps2 = 0.050;        // acceleration limit of the velocity loop
    double quick_stop_decel_mps2 = 0.100; // quick-stop ramp
    double brake_decel_mps2 = 0.500;      // disable / fault: power off, brake (self-locking worm) stops it
    double min_length_m = 2.8;            // physical stops
    double max_length_m = 6.2;
    double end_switch_margin_m = 0.002;   // end switch closes this far before the stop
    std::uint32_t enable_ticks = 3;       // SwitchOnDisabled -> ReadyToSwitchOn -> SwitchedOn -> OperationEnabled
    double pitch_m = hal::kSpindlePitch_m;
    double worm_ratio = hal::kWormRatio;
    double bevel_ratio = hal::kBevelRatio;
    // The encoders as built (true scales: a pitch or offset error is injected by changing these).
    hal::EncoderScale main_scale = hal::mainEncoderScale();
    hal::EncoderScale aux_scale = hal::auxEncoderScale();
    // The realistic drive train (plant file, docs/plant.md); disabled: the lag above.
    JackMechParams mech;
};

class JackPlant {
public:
    explicit JackPlant(const JackPlantParams& params = JackPlantParams{}, double initial_length_m = 4.8);

    // Advance one dt: power state machine, velocity, length, end stops.
    void step();

    // Drive commands (what the drive electronics receive). Same return codes as hal::JackDrive.
    hal::Status commandEnable();
    hal::Status commandDisable();
    hal::Status commandQuickStop();
    hal::Status commandFaultReset();
    hal::Status commandVelocity(double speed_mps);
    // Fault injection: the drive drops into Fault with this code (power off, brake).
    void injectFault(std::uint16_t code);

    hal::DriveState driveState() const { return m_state; }
    std::uint16_t faultCode() const { return m_fault_code; }

    double lengthM() const { return m_length_m; }
    double velocityMps() const { return m_velocity_mps; }
    double setpointMps() const { return m_setpoint_mps; }  // clamped setpoint in force
    double wormTurns() const { return (wormLengthM() - m_params.main_scale.offset_m) / (m_params.pitch_m / m_params.worm_ratio); }
    double motorSpeedRps() const { return m_velocity_mps / m_params.pitch_m * m_params.worm_ratio * m_params.bevel_ratio; }

    // Encoder outputs: the worm shaft's length (ideal plant: the true length; the main encoder with
    // its cyclic error) quantised to the nearest count, saturated at the range.
    std::int64_t mainCounts() const {
        return m_params.main_scale.toCounts(m_mech_on ? m_mech.encoderLength(m_ms) : m_length_m);
    }
    std::int64_t auxCounts() const { return m_params.aux_scale.toCounts(wormLengthM()); }

    // Realistic plant (mech enabled): the worm shaft as length, the axial load (compression
    // positive, set by the board from the pose's statics before each step), the motor torque.
    bool mechanical() const { return m_mech_on; }
    double wormLengthM() const { return m_mech_on ? m_ms.worm_m : m_length_m; }
    void setLoad(double compression_n);
    double loadN() const { return m_ms.load_n; }
    double torqueNm() const { return m_mech_on ? m_mech.torqueNm(m_ms) : 0.0; }
    double peakTorqueNm() const { return m_peak_torque_nm; }  // largest |torque| in the last step
    double torqueLimitNm() const { return m_params.mech.torque_limit_nm; }
    double backlashGapM() const { return m_ms.gap_m; }
    const JackMechState& mechState() const { return m_ms; }

    bool lowEndSwitch() const { return m_length_m <= m_params.min_length_m + m_params.end_switch_margin_m; }
    bool highEndSwitch() const { return m_length_m >= m_params.max_length_m - m_params.end_switch_margin_m; }

    // Scenario set-up: put the jack at a length, at rest (clamped to the stops).
    void setLength(double length_m);
    const JackPlantParams& params() const { return m_params; }
    std::uint64_t steps() const { return m_steps; }

private:
    void rampToZero(double decel_mps2);
    void followSetpoint();
    void stepMechanics();

    JackPlantParams m_params;
    double m_lag_factor;  // exp(-dt / tau), computed once
    double m_length_m;
    double m_velocity_mps = 0.0;
    double m_setpoint_mps = 0.0;
    hal::DriveState m_state = hal::DriveState::SwitchOnDisabled;
    bool m_enable_requested = false;
    std::uint32_t m_enable_progress = 0;
    std::uint16_t m_fault_code = hal::drive_fault::kNone;
    std::uint64_t m_steps = 0;
    bool m_mech_on = false;
    JackMechanics m_mech;
    JackMechState m_ms;
    double m_peak_torque_nm = 0;
};

}  // namespace sim
