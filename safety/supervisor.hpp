// safety::Supervisor: the independent safety path as pure logic. Aux encoders -> its own forward
// kinematics -> limits, discrepancy, interlocks, timeouts, watchdog, environment -> veto, quick stop,
// allowed velocities, latched fault log, state machine (docs/safety.md).
#pragma once
#include <array>
#include <cstdint>
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"
#include "hal/limit_switches.hpp"
#include "kinematics/fk.hpp"
#include "kinematics/lu6.hpp"
#include "safety/types.hpp"

namespace safety {

constexpr int kMaxNodes = 16;  // CANopen nodes monitored (6 drives, 6 aux encoders, I/O, spare)
constexpr std::int32_t kNodeNotMonitored = -1;

// Everything the supervisor looks at in one tick.
struct Input {
    std::int64_t now_ns = 0;  // monotonic
    std::array<hal::EncoderReading, kin::kJackCount> aux{};  // auxiliary encoders (second bus)
    kin::Lengths main_m{};                      // main encoder lengths as the servo reports them
    bool main_valid = true;
    hal::LimitSnapshot limits{};
    std::array<hal::DriveState, kin::kJackCount> drive_state{};
    std::array<std::uint16_t, kin::kJackCount> drive_fault{};
    kin::Lengths velocity_cmd_mps{};            // the setpoints about to be sent
    std::uint32_t servo_consecutive_overruns = 0;
    // Per node ages in ms; kNodeNotMonitored (-1) for nodes not on the bus (host-sim: 0).
    std::array<std::int32_t, kMaxNodes> heartbeat_age_ms{};
    std::array<std::int32_t, kMaxNodes> pdo_age_ms{};
    std::array<std::uint16_t, kMaxNodes> emcy_code{};  // last EMCY error code per node, 0 = none
    // The HPC: kNodeNotMonitored (-1) when none is fitted, else the age of its state PDO in ms, and
    // whether it says the envelope is clear.
    std::int32_t hpc_age_ms = kNodeNotMonitored;
    bool hpc_clear = false;
    bool weather_fitted = true;  // false: no station in this build (wind checks off)
    double wind_mps = 0.0;
    bool wind_valid = false;
    bool ambient_fitted = true;  // false: no ambient sensor in this build
    double ambient_k = 288.15;
    bool ambient_valid = false;
    bool has_target = true;      // false: no setpoint yet (target check off)
    kin::MountAngles target;     // the commanded setpoint's mount angles
};

struct Output {
    bool veto = false;        // send zero velocity to every drive
    bool quick_stop = false;  // quick stop every drive and keep the servo off
    bool restricted = false;  // allowed differs from the commanded velocities (envelope, recovery)
    kin::Lengths allowed_mps{};  // what may be sent this tick (zero when vetoed)
    State state = State::Normal;
    bool stow_request = false;    // wind or temperature hold: the controller must stow
    bool unstow_inhibit = false;  // refuse every command except Stow and Stop
    std::uint32_t active = 0;     // causeBit() of every condition seen this tick
    std::uint32_t latched = 0;    // causeBit() of every latched fault cause
    Cause first_cause = Cause::None;
    int log_size = 0;
    // Diagnostics from the independent path (valid when aux_pose_valid).
    bool aux_pose_valid = false;
    kin::MountAngles aux_angles;
    kin::Lengths aux_m{};
    double ujoint_max_rad = 0.0;
    double main_aux_max_m = 0.0;
    double main_aux_pointing_rad = 0.0;
    double aux_speed_max_mps = 0.0;
};

enum class [[nodiscard]] ResetResult : std::uint8_t {
    Accepted,          // back to Normal/Warning, or into Recovery when outside the soft limits
    NothingToReset,
    CausePersists,     // a latched non-position cause is still present (see refusal cause)
    EStopPressed,
    LimitNeedsOverride // a limit switch is still open: reset with override to recover
};
const char* resetResultName(ResetResult r);

enum class [[nodiscard]] CommandCheck : std::uint8_t {
    Ok,
    NotANumber,
    BelowElevationLimit,
    AboveZenith,
    HexpolOutOfRange,
    UnstowInhibited,  // wind/temperature hold or wind sensor invalid
    SupervisorFault   // Fault or EStop: no new motion commands (Recovery accepts them, moves limited)
};
const char* commandCheckName(CommandCheck c);

// The stopping pose to first order: one Newton step from `pose` (its legs `legs`, the Jacobian
// kin::jacobian(legs) factored in `lu`) to the lengths Ls. At the largest stopping distance (4.5 mm of
// leg from 20 mm/s) its mount and u-joint angles are within 5e-5 rad of the full FK's (measured
// 4.2e-5, second order in the distance: test SafetyStopPose.FirstOrderStopPoseIsWithinItsBound); the
// supervisor uses it only inside every soft limit by kStopApproxMargin_rad (docs/performance.md).
kin::Pose stopPoseFirstOrder(const kin::Pose& pose, const kin::LegSet& legs, const kin::Lu6& lu,
                             const kin::Lengths& Ls);
constexpr double kStopApproxMargin_rad = 1e-3;    // 0.057 deg: 20 times the error bound
constexpr double kStopApproxMaxEl_rad = 89.0 * kin::kDeg;  // Az (and hexpol) ill-conditioned near the zenith

class Supervisor {
public:
    // The geometry is copied: the supervisor owns its geometry, its FK and its state.
    explicit Supervisor(const kin::Geometry& g, const Limits& lim = Limits(),
                        const hal::EncoderScale& aux_scale = hal::auxEncoderScale());
    // Each jack's auxiliary encoder with its own calibration.
    Supervisor(const kin::Geometry& g, const Limits& lim, const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale);

    // One tick. Never allocates. The returned reference stays valid until the next call.
    const Output& tick(const Input& in);

    // Explicit reset, judged on the last tick's conditions. `limit_override`: accept a reset with a
    // limit switch still open (operator key) so that Recovery can move the mount off the switch.
    ResetResult reset(std::int64_t now_ns, bool limit_override = false);
    Cause resetRefusalCause() const { return m_refusal; }

    // Pre-check of a Preset target (the comms side calls it before accepting the command).
    CommandCheck checkCommand(const kin::MountAngles& target) const;
    // Stow and Stop are always allowed except in EStop.
    bool stowAllowed() const { return m_state != State::EStop; }

    State state() const { return m_state; }
    const FaultLog& log() const { return m_log; }
    const Output& output() const { return m_out; }
    const Limits& limits() const { return m_lim; }

private:
    struct Excess {  // amounts beyond a limit (>= 0), per constraint
        double leg = 0, el = 0, hexpol = 0, ujoint = 0;
        bool any() const { return leg > 0 || el > 0 || hexpol > 0 || ujoint > 0; }
    };
    void raise(Cause c, int index, double value, double limit);
    bool auxPose(const Input& in);
    bool readAuxLengths(const Input& in);
    bool solveAuxPose();
    void checkAuxLimits();
    void checkAuxSpeed(const Input& in);
    Excess hardExcess(const kin::Lengths& L, const kin::MountAngles& m, double ujoint) const;
    Excess softExcess(const kin::Lengths& L, const kin::MountAngles& m, double ujoint) const;
    bool predictStop(const kin::Lengths& v, kin::Lengths& Lstop, kin::MountAngles& m, double& uj) const;
    void envelope(const Input& in, kin::Lengths& allowed);
    void recoveryMove(const Input& in, kin::Lengths& allowed);
    void environment(const Input& in);
    void updateState();
    // The stages of tick(), in their order.
    void checkInterlocks(const Input& in);
    void checkDevices(const Input& in);
    void checkMainAgainstAux(const Input& in, bool pose_ok, Output& o);
    void checkCommands(const Input& in);
    void checkTarget(const Input& in);
    void fillOutputs(const Input& in, bool pose_ok, Output& o);

    kin::Geometry m_g;
    Limits m_lim;
    std::array<hal::EncoderScale, kin::kJackCount> m_scale;
    kin::ForwardKinematics m_fk;
    Output m_out;
    FaultLog m_log;
    State m_state = State::Normal;
    std::uint32_t m_active = 0;   // this tick
    std::uint32_t m_latched = 0;
    Cause m_refusal = Cause::None;
    // Independent path state.
    bool m_have_pose = false;
    kin::Pose m_pose;
    kin::LegSet m_legs;
    double m_uj_max = 0.0;  // rad, largest u-joint angle of the aux pose
    kin::MountAngles m_angles;
    kin::Lengths m_L{};
    // The aux FK's warm state. Its factors are the supervisor's J(m_legs): refactored at the aux pose
    // every tick that pose and the main lengths are good (m_lu_ok), so the next tick's FK, which
    // starts at that pose, takes its first Newton step with them instead of factoring the same J.
    kin::FkWarm m_aux_warm;
    bool m_lu_at_legs = false;  // m_aux_warm.lu = the factors of J(m_legs), this m_legs (kept at rest)
    bool m_lu_ok = false;
    // Times of the last ticks (ring): a reading is stale when older than max-age ticks, so a late
    // tick (the loop's own delay, the watchdog's business) does not age the data it could not ask for.
    std::array<std::int64_t, 16> m_tick_ns{};
    std::uint32_t m_ticks_seen = 0;
    // Aux speed: ring of the last lengths and times.
    static constexpr int kSpeedRing = 16;
    std::array<kin::Lengths, kSpeedRing> m_hist{};
    std::array<std::int64_t, kSpeedRing> m_hist_t{};
    int m_hist_n = 0, m_hist_head = 0;
    kin::Lengths m_prev_cmd{};
    std::int64_t m_now = 0;
    hal::LimitSnapshot m_last_limits{};
    // Recovery: the position causes present at the accepted reset (not re-latched while recovering).
    std::uint32_t m_exempt = 0;
    std::uint16_t m_exempt_ujoint = 0;
    std::uint8_t m_exempt_low = 0, m_exempt_high = 0;
    // Environment holds.
    bool m_wind_hold = false;
    std::int64_t m_wind_calm_since = -1;
    bool m_ambient_hold = false;
    std::int64_t m_ambient_ok_since = -1;
    bool m_wind_sensor_bad = false;
};

}  // namespace safety
