// The 5 ms servo: encoders -> feedback path -> actual position; mode -> command path -> six encoder
// targets -> per-jack position loop with leg-rate feed-forward -> coordinated saturation -> drives.
#pragma once
#include <array>
#include <cstdint>
#include "corrections/correction_set.hpp"
#include "firmware/modes.hpp"
#include "firmware/servo_law.hpp"
#include "firmware/scheduler.hpp"
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"
#include "kinematics/fk.hpp"

namespace fw {

constexpr int kMaxDelayTicks = 3;

struct ServoConfig {
    double dt_s = kTickS;
    double kp_per_s = 8.0;          // position loop gain (1/s), well inside the 20 ms drive lag
    double lag_s = 0.020;           // drive velocity-loop lag (s), led by the feed-forward
    double vmax_mps = 0.020;        // jack stroke rate limit
    double amax_mps2 = 0.050;       // jack acceleration limit
    // Age of the encoder readings, in ticks (0..kMaxDelayTicks; 0 for the simulated HAL, 1 over
    // CANopen: fw::canopen::servoConfig). The following error compares each measurement with the
    // setpoint of the instant it was taken. (A setpoint acts at once on both: its RPDO goes out just
    // before the SYNC at which the drive applies it.)
    int measure_delay_ticks = 0;
    // Per jack (the calibration of each main encoder).
    std::array<hal::EncoderScale, kin::kJackCount> main_scale{{hal::mainEncoderScale(), hal::mainEncoderScale(),
                                                              hal::mainEncoderScale(), hal::mainEncoderScale(),
                                                              hal::mainEncoderScale(), hal::mainEncoderScale()}};
    // Weather for refraction while the weather station gives no reading (the mount configuration's);
    // unset: the correction set's annual means.
    bool has_default_weather = false;
    corr::Weather default_weather;
    // Integral action and load compensation (firmware/servo_law.hpp; defaults: off).
    ServoLawParams law;
};

// Fault bits the servo raises. Latched like the safety supervisor's: a bit stays set until a fault
// reset (requestFaultReset) finds its cause gone in the next tick; a cause still present keeps its bit.
enum ServoFault : std::uint32_t {
    kFaultEncoderInvalid = 1u << 0,
    kFaultFk = 1u << 1,
    kFaultDrive = 1u << 2,
    kFaultTarget = 1u << 3,  // IK of the setpoint failed or left the travel
};

// What the servo computed this tick, for telemetry and tests.
struct ServoState {
    kin::Lengths target{};       // encoder-length targets for this tick (m)
    kin::Lengths measured{};     // main encoders (m)
    kin::Lengths command{};      // velocity setpoints sent (m/s)
    kin::Lengths following{};    // target at the measurement's instant - measured (m)
    kin::MountAngles commanded;  // the setpoint's mount angles: where the mount should be at the tick's end
    kin::MountAngles measured_setpoint;  // the setpoint for the instant this tick's measurement was taken
    double commanded_lift_m = 0;
    kin::MountAngles actual;     // actual position: FK of the corrected lengths + telescope corrections
    kin::MountAngles mount;      // mount position (before telescope corrections, B14/B15)
    kin::Pose actual_pose;
    double time_scale = 1.0;     // path-time scaling applied (1 = on schedule)
    double saturation = 1.0;     // uniform velocity scaling applied (1 = none)
    int fk_iterations = 0;
    std::uint32_t faults = 0;
    bool enabled = false;        // all drives in OperationEnabled
    bool encoders_ok = false;    // the main encoders were read and valid this tick
    corr::Values corrections;    // feedback-path values in force this tick (telemetry)
    corr::Switches switches;     // mode and enabled corrections
    unsigned corrections_generation = 0;  // CorrectionBuffer generation in use (0: none)
};

class Servo final : public MountFrame {
public:
    Servo(const kin::Geometry& g, ModeManager& modes, const std::array<hal::JackDrive*, kin::kJackCount>& drives,
          const std::array<hal::AbsoluteEncoder*, kin::kJackCount>& main, const ServoConfig& cfg = ServoConfig());

    // Reads the encoders, finds the pose by a cold FK and hands it to the mode manager; enables the
    // drives. Returns false (and sets a fault) when the position cannot be established.
    bool init(bool enable_drives = true);  // enable_drives false: the independent safety level is not clear
    void tick();
    // Fault reset: at the end of the next tick the latched fault bits become that tick's causes (a
    // cause gone clears its bit, a persisting one keeps it).
    void requestFaultReset() { m_reset_request = true; }
    // The fault causes seen in the last tick (the bits a reset now would keep).
    std::uint32_t faultCauses() const { return m_causes; }
    // Zero velocity to every drive (used by the safety veto).
    void hold();
    // Replaces this tick's setpoints (safety recovery: only moves back inside the limits); the
    // acceleration ramp continues from what was really sent.
    void override(const kin::Lengths& v_mps);
    // 1 Hz: slowly varying inputs of the corrections (temperatures, weather, the cone geometry).
    void slowUpdate();

    // Corrections (seed Appendix B): the set in force is buffer->active(); a newly published set is
    // swapped in at the start of a tick. nullptr: no corrections (pass-through).
    void setCorrections(corr::CorrectionBuffer* buffer);
    // True once a correction set is in force (a buffer with a published set).
    bool hasSet() const { return set() != nullptr; }
    // Parameters of the nominal geometry (the cone correction rescales their lower joints); the
    // default geometry's unless a loaded geometry is used.
    void setNominalParams(const kin::GeometryParams& p) { m_nominal_params = p; }
    // Switch corrections on and off and choose radio/optical mode at run time.
    void setSwitches(const corr::Switches& sw) {
        m_state.switches = sw;
        resetWarmStart();  // the command path's warm start is for the old switches
        m_rehold = true;
    }
    // Sensors for the thermal corrections and refraction (optional; without them the reference
    // temperature and the set's annual-mean weather).
    void attachSensors(hal::TemperatureSensors* temps, hal::WeatherStation* weather);
    const kin::Geometry& geometry() const { return m_geo; }

    const ServoState& state() const { return m_state; }
    const ServoConfig& config() const { return m_cfg; }
    const ModeManager& modes() const { return m_modes; }
    const ServoLaw& law() const { return m_law; }

    // MountFrame: the telescope corrections inverted with this tick's set, switches and inputs (the
    // same as the command path, Servo::targetLengths).
    bool toMount(const kin::MountAngles& sky, kin::MountAngles& mount) const override;

private:
    void tickBody();
    // The stages of tickBody, in order (a bool stage returns false after it faulted and held).
    void takePendingSet();
    [[nodiscard]] bool readFeedback(kin::Lengths& L);
    [[nodiscard]] bool locatePose(const kin::Lengths& L, const corr::CorrectionSet* cs, kin::Pose& pose);
    void applyCorrections(const corr::CorrectionSet* cs, const kin::Pose& pose);
    [[nodiscard]] bool readDriveStates();
    [[nodiscard]] bool ensureTarget(const kin::Pose& pose);
    [[nodiscard]] bool advanceMode(bool enabled, kin::Lengths& next, Setpoint& sp);
    void recordCommand(const Setpoint& sp, bool had_target, const kin::MountAngles& prev_commanded);
    double jackVelocities(const kin::Lengths& L, const kin::Lengths& next, bool enabled, bool had_target,
                          kin::Lengths& v);
    double saturateAndWrite(const kin::Lengths& v, double vabs, bool enabled);
    bool readLengths(kin::Lengths& L);
    void updateTwist(const kin::Pose& pose);  // m_in.beta: the spindle twist of the pose (B3)
    // Encoder lengths -> actual lengths (B13) -> pose by FK (warm from *warm, else or on failure
    // cold); twist_stale: m_in.beta is not that of a nearby pose, refine it with the pose.
    kin::FkResult locate(const kin::Lengths& L, const corr::CorrectionSet* cs, const kin::Pose* warm, bool twist_stale,
                         kin::Pose& pose);
    // The setpoint that holds the mount where it is: at its actual position, or, lowered along z (on
    // the stow path), at the zenith, hexpol 0, with that lift (not below the stow, stow_dz m).
    static Setpoint holdSetpoint(const kin::Pose& pose, const kin::MountAngles& mount, const kin::MountAngles& actual,
                                 double stow_dz);
    bool targetLengths(const Setpoint& sp, kin::Lengths& L);
    // The set in force; nullptr before one has been loaded (generation 0): pass-through.
    const corr::CorrectionSet* set() const { return m_corr && m_corr->generation() > 0 ? &m_corr->active() : nullptr; }
    // Recomputes what the corrections take from the slow inputs and the set (m_jack_slow,
    // m_tel_slow): at each slowUpdate() and when a new set is in force (its generation changed).
    void prepareCorrections();
    const corr::CorrectionSet* preparedSet() {
        if (m_corr && m_corr->generation() != m_prepared_generation) prepareCorrections();
        return set();
    }

    const kin::Geometry& m_nominal;  // as loaded; m_geo is it with the cone's thermal shift (B4/B5)
    kin::Geometry m_geo;
    ModeManager& m_modes;
    std::array<hal::JackDrive*, kin::kJackCount> m_drives;
    std::array<hal::AbsoluteEncoder*, kin::kJackCount> m_main;
    ServoConfig m_cfg;
    kin::ForwardKinematics m_fk;
    kin::FkWarm m_fk_warm;  // the feedback FK's state (locate): s.actual_pose followed tick by tick
    ServoState m_state;
    std::uint32_t m_causes = 0;  // fault causes of the current / last tick
    bool m_reset_request = false;
    kin::Lengths m_prev_cmd{};
    kin::Lengths m_prev_rate{};  // last tick's leg rate of the path (m/s), for the lag compensation
    // The last targets sent (lengths and angles), newest at m_hist_head (this tick's "now"): the
    // measurement delay looks back in it.
    static constexpr int kHistory = kMaxDelayTicks + 1;
    std::array<kin::Lengths, kHistory> m_target_hist{};
    std::array<kin::MountAngles, kHistory> m_angles_hist{};
    int m_hist_head = 0;
    int histIndex(int ago) const { return (m_hist_head - ago + kHistory) % kHistory; }
    void pushHistory(const kin::Lengths& L, const kin::MountAngles& a);
    bool m_have_target = false;
    bool m_rehold = false;  // a set or switch changed: hold where the corrected readings say (if holding)
    corr::CorrectionBuffer* m_corr = nullptr;
    corr::Inputs m_in;
    corr::JackSlow m_jack_slow;      // from m_in's temperatures and the set in force
    corr::TelescopeSlow m_tel_slow;  // from m_in's weather and the set in force
    unsigned m_prepared_generation = 0;  // the set generation m_jack_slow, m_tel_slow were made for
    double m_cmd_daz = 0.0, m_cmd_del = 0.0;  // last command-path correction: the next inverse starts there
    kin::Lengths m_cmd_dl{};                  // the same for the jack inverse (dl_tot)
    void resetWarmStart() {
        m_cmd_daz = m_cmd_del = 0.0;
        m_cmd_dl.fill(0.0);
    }
    hal::TemperatureSensors* m_temps = nullptr;
    hal::WeatherStation* m_weather = nullptr;
    bool m_weather_live = false;  // m_in.weather read from the station; until then the set's annual means
    kin::GeometryParams m_nominal_params = kin::kDefaultGeometry;
    ServoLaw m_law;
};

}  // namespace fw
