// safety types: the fault causes with their severities, the supervisor's states, its thresholds
// (safety::Limits, documented in docs/safety.md) and the fixed-size, timestamped fault log.
#pragma once
#include <array>
#include <cstdint>
#include "hal/clock.hpp"
#include "kinematics/types.hpp"

namespace safety {

// Supervisor states (docs/safety.md, state machine).
enum class State : std::uint8_t {
    Normal,    // no condition active; setpoints pass (subject to the stopping-distance envelope)
    Warning,   // a warning condition (soft limit, wind/temperature stow hold, environment sensor)
    Recovery,  // after an accepted reset outside the soft limits: slow moves back inside only
    Fault,     // latched fault: every setpoint vetoed (zero velocity), maybe quick stop
    EStop      // e-stop pressed: quick stop, servo off
};
const char* stateName(State s);

// Every condition the supervisor detects. Order is only for names; severity is in causeSeverity().
enum class Cause : std::uint8_t {
    None = 0,
    EStop,            // e-stop pressed or its loop open
    LimitSwitch,      // a u-joint or jack end-of-travel switch open
    LimitIoLost,      // limit-switch I/O node not answering (snapshot invalid)
    LegLength,        // an aux-measured leg outside 2.8-6.2 m (+ tolerance)
    Elevation,        // aux-measured El below 30 deg (- tolerance)
    Hexpol,           // aux-measured |hexpol| above 30 deg (+ tolerance)
    UJoint,           // aux-measured u-joint angle above 52 deg (+ tolerance)
    AuxInvalid,       // an aux encoder invalid, stale, NaN or at the end of its range
    AuxFk,            // no physical pose for the aux lengths
    MainInvalid,      // the main lengths the servo reports are invalid or not finite
    SpeedCommand,     // commanded jack speed above the drive limit
    SpeedMeasured,    // aux-measured jack speed above the runaway threshold
    AccelCommand,     // commanded jack speed increasing faster than the acceleration limit
    MainAuxJack,      // main and aux length of one jack disagree
    MainAuxPointing,  // main and aux lengths disagree in pointing
    Heartbeat,        // a CANopen node's heartbeat older than its timeout
    PdoTimeout,       // a node's cyclic PDO older than its timeout
    DriveFault,       // a drive in Fault or reporting a fault code
    Emcy,             // an EMCY message with a non-zero error code
    Watchdog,         // consecutive servo overruns
    TargetOutside,    // the commanded target's mount angles outside the workspace or NaN
    // Warnings (not latched):
    SoftLimit,        // El, hexpol or u-joint inside the soft margin
    WindHigh,         // wind above the stow threshold (stow hold active)
    WindSensor,       // wind reading invalid or NaN (no unstow)
    AmbientRange,     // ambient outside -10..30 C (stow hold active)
    AmbientSensor,    // ambient reading invalid or NaN
    // Latched (Trip), after the warnings so that every other cause keeps its number:
    Hpc,              // the independent safety level (HPC) silent, or its state not clear
    Count
};
constexpr int kCauseCount = static_cast<int>(Cause::Count);
static_assert(kCauseCount <= 32, "causes are kept in a 32-bit mask");
constexpr std::uint32_t causeBit(Cause c) { return 1u << static_cast<unsigned>(c); }
const char* causeName(Cause c);

// Reaction class of a cause.
enum class Severity : std::uint8_t {
    Warning,  // reported, not latched; motion continues
    Veto,     // latched; zero velocity to every drive (drives stay enabled, hold position)
    Trip,     // latched; zero velocity and quick stop of every drive, servo off
    EStop     // latched; as Trip, state EStop
};
Severity causeSeverity(Cause c);
// Position causes may be reset into Recovery while still present (the mount must move back).
bool causeIsPosition(Cause c);

// Thresholds. Defaults are the documented values of docs/safety.md (SI units: m, rad, s, K).
struct Limits {
    double dt_s = hal::kTickS;  // tick
    // Leg length window (mechanical end of travel) and its soft margins.
    double leg_min_m = 2.8;
    double leg_max_m = 6.2;
    double leg_tolerance_m = 0.0005;    // fault beyond the window by more than this (stow sits on 2.8 m)
    double leg_soft_margin_m = 0.020;   // within this of an end, outward speed <= leg_creep_mps
    double leg_creep_mps = 0.005;
    // Sky limits (hard) and soft limits inside them.
    double el_min_rad = 30.0 * kin::kDeg;
    double el_soft_rad = 30.5 * kin::kDeg;
    double hexpol_max_rad = 30.0 * kin::kDeg;
    double hexpol_soft_rad = 29.5 * kin::kDeg;
    double ujoint_max_rad = 52.0 * kin::kDeg;
    double ujoint_soft_rad = 50.0 * kin::kDeg;
    double angle_tolerance_rad = 5.0 * kin::kArcsec;  // fault beyond a hard sky/u-joint limit by more
    // Stopping model for the envelope: reaction (a tick + drive lag) then constant deceleration.
    double reaction_s = 0.025;
    double stop_decel_mps2 = 0.050;
    // Jack speed and acceleration.
    double speed_cmd_max_mps = 0.020 + 1e-9;  // the drive limit; the servo saturates below it
    double speed_meas_max_mps = 0.025;        // runaway: 125 % of the drive limit
    int speed_window_ticks = 4;               // aux speed differenced over 4 ticks (20 ms)
    double accel_cmd_max_mps2 = 0.100;        // 2x the servo's 0.05 m/s^2 (only speed increases)
    // Main/aux discrepancy.
    double main_aux_jack_max_m = 0.001;
    double main_aux_pointing_max_rad = 60.0 * kin::kArcsec;
    // Freshness and timeouts.
    double aux_max_age_s = 0.020;             // 4 ticks
    std::int32_t heartbeat_timeout_ms = 300;  // backstop: 6 periods of 50 ms (the master's consumer declares at 125 ms)
    std::int32_t pdo_timeout_ms = 20;         // 4 SYNC periods of 5 ms
    std::uint32_t overrun_max = 3;            // consecutive servo overruns -> watchdog trip
    std::int32_t hpc_timeout_ms = 20;         // the HPC's state PDO (every 5 ms) older than this: Hpc
    // Wind: stow above stow threshold; no unstow until below the lower one for calm_s.
    double wind_stow_mps = 30.0;
    double wind_unstow_mps = 20.0;
    double wind_calm_s = 600.0;
    double wind_max_plausible_mps = 100.0;   // above: sensor invalid
    // Ambient operating range (-10..30 C); back inside by the hysteresis for settle_s to unstow.
    double ambient_min_k = 263.15;
    double ambient_max_k = 303.15;
    double ambient_hysteresis_k = 1.0;
    double ambient_settle_s = 600.0;
    // Recovery moves.
    double recovery_speed_mps = 0.005;
};

// One latched fault: when, what, which jack/node (-1: none), the value seen and the limit.
struct FaultEntry {
    std::int64_t time_ns = 0;
    Cause cause = Cause::None;
    std::int8_t index = -1;
    double value = 0.0;
    double limit = 0.0;
};

// Fixed-capacity log: the first cause and every later one in order; when full, later entries are
// counted as dropped (the first ones, with the first cause, are never overwritten).
class FaultLog {
public:
    static constexpr int kCapacity = 32;
    void add(const FaultEntry& e) {
        if (m_size < kCapacity) m_entries[static_cast<std::size_t>(m_size++)] = e;
        else ++m_dropped;
    }
    void clear() { m_size = 0; m_dropped = 0; }
    int size() const { return m_size; }
    std::uint32_t dropped() const { return m_dropped; }
    const FaultEntry& at(int i) const { return m_entries[static_cast<std::size_t>(i >= 0 && i < m_size ? i : 0)]; }
    Cause firstCause() const { return m_size > 0 ? m_entries[0].cause : Cause::None; }
private:
    std::array<FaultEntry, kCapacity> m_entries{};
    int m_size = 0;
    std::uint32_t m_dropped = 0;
};

}  // namespace safety
