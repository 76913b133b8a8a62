// The controller: mode manager, servo, a minimal supervisor, the command queue (local / remote
// commands), telemetry and the scheduler with its task table. Devices come in by reference from the board file of each build.
#pragma once
#include <array>
#include "firmware/scheduler.hpp"
#include "firmware/servo.hpp"
#include "firmware/sky_time.hpp"
#include "firmware/telemetry.hpp"
#include "hal/clock.hpp"
#include "hal/limit_switches.hpp"
#include "hal/node_health.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"
#include "safety/monitor.hpp"

namespace fw {

// A command for the mode manager, queued by the comms side and taken by the comms task. Angles in
// rad, times in UTC ns; `source` says who gave it (local operator or remote TCS).
struct Command {
    enum class Kind : std::uint8_t {
        Preset,          // az, el, hexpol
        Stow,
        Stop,
        Neutral,
        TrackRaDec,      // ra, dec (ICRS J2000), pmra_masyr (mu_alpha*), pmdec_masyr, parallax_mas, rv_kms; pol
        TrackHaDec,      // ha, dec (apparent); pol
        TrackAzEl,       // az, el; pol
        Offsets,         // az = dAz on the sky (dAz cos El), el = dEl, hexpol = d hexpol
        ProtrackClear,
        ProtrackAppend,  // utc_ns, az, el, hexpol
        ProtrackStart,
        SetLocal,        // the operator takes control
        SetRemote,       // control handed to the TCS
        Reset,           // fault reset (limit_override: recover from an open limit switch)
        Corrections,     // corrections_enabled (corr::k* bits), optical (radio when false)
        Sync,            // ra, dec (ICRS J2000): that star is where the mount points (sync_clear: zero it)
        OffsetsAdd       // az, el: added to the offsets in force (dAz cos El, dEl on the sky; guiding)
    } kind = Kind::Stop;
    Source source = Source::Local;
    double az = 0, el = 0, hexpol = 0;
    double ra = 0, dec = 0, ha = 0;
    double pmra_masyr = 0, pmdec_masyr = 0, parallax_mas = 0, rv_kms = 0;
    PolMode pol = PolMode::HexpolConst;
    double pol_value = 0;      // rad: hexpol or skypol
    std::int64_t utc_ns = 0;   // ProtrackAppend
    std::uint32_t id = 0;      // echoed in lastResultId()
    bool limit_override = false;         // Reset
    unsigned corrections_enabled = 0;    // Corrections
    bool optical = false;                // Corrections
    bool sync_clear = false;             // Sync
};

// Devices of one build, by reference.
struct Devices {
    std::array<hal::JackDrive*, kin::kJackCount> drives{};
    std::array<hal::AbsoluteEncoder*, kin::kJackCount> main{};
    std::array<hal::AbsoluteEncoder*, kin::kJackCount> aux{};
    hal::LimitSwitches* limits = nullptr;
    hal::TemperatureSensors* temperatures = nullptr;  // optional: thermal corrections
    hal::WeatherStation* weather = nullptr;           // optional: refraction, wind
    hal::Clock* clock = nullptr;                      // UTC for astronomy (optional until tracking)
    hal::CpuTimer* cpu = nullptr;
    hal::NodeHealth* nodes = nullptr;                 // optional: field-bus node liveness for the supervisor
};

class Controller {
public:
    Controller(const kin::Geometry& g, const Devices& dev, const ServoConfig& scfg = ServoConfig(),
               const ModeLimits& mlim = ModeLimits());
    // With the supervisor's limits and each jack's auxiliary encoder calibration (a configured mount).
    Controller(const kin::Geometry& g, const Devices& dev, const ServoConfig& scfg, const ModeLimits& mlim,
               const safety::Limits& slim, const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale);

    bool init();                         // finds the position and starts the drives (the HPC permitting)
    bool hpcPermits() const;             // no HPC fitted, or its fresh state says the envelope is clear
    // The HPC's state and first cause as names ("none" when none is fitted, "silent" when not heard).
    void hpcStatus(const char*& state, const char*& cause) const;
    void runTick(std::uint32_t tick);    // runs the tasks due at this tick
    // Background work outside the tick (docs/scheduler.md, "Background work"): the slow astrometry
    // a tick posted, whose result a later tick collects whole. The lifecycle calls it once a cycle,
    // after the setpoints left (fw::Acu::transmit); without it the collecting tick computes it.
    void runBackground() { m_modes.runBackground(); }
    bool submit(const Command& c);       // false when the queue is full
    // A command is done when its plan is installed or refused (docs/modes.md, "Planning over
    // ticks"): lastResult, lastResultId, commandsTaken and resultFor change then, not when it leaves
    // the queue. A queued command waits while the one before it is planned.
    CommandResult lastResult() const { return m_last_result; }
    std::uint32_t lastResultId() const { return m_last_id; }
    std::uint32_t commandsRejected() const { return m_rejected; }
    std::uint32_t commandsTaken() const { return m_taken; }
    // The result of the command with this id among the last kResults done (false: not done yet).
    bool resultFor(std::uint32_t id, CommandResult& r) const;
    static constexpr std::size_t kResults = 16;
    // A command waits in the queue or is being planned.
    bool commandPending() const { return m_queue.size() > 0 || m_modes.planning(); }
    // Work units (PlanCost) the comms task spends on commands in one tick, and in the ticks that
    // also run the 1 Hz astrometry (phases 7, 57, 107, 157 of the second: docs/scheduler.md).
    static constexpr int kCommandUnitsPerTick = 12;
    static constexpr int kCommandUnitsBusyTick = 0;
    // Replaces Devices::clock (UTC for Star-track and Protrack); nullptr: none.
    void setClock(hal::Clock* clock) { m_dev.clock = clock; }
    // Applies one command now, its plan made at once (a plan in progress is finished first).
    CommandResult execute(const Command& c);

    const Servo& servo() const { return m_servo; }
    Servo& servo() { return m_servo; }
    // Ticks run so far (the `tick` of the next telemetry record).
    std::uint32_t tick() const { return m_tick; }
    const ModeManager& modes() const { return m_modes; }
    ModeManager& modes() { return m_modes; }
    Scheduler& scheduler() { return m_sched; }
    TelemetryRing& telemetry() { return m_telemetry; }
    std::uint32_t safetyFaults() const { return m_safety_faults; }  // servo faults | latched causes
    const safety::SafetyMonitor& safety() const { return m_monitor; }
    const safety::Output& safetyOutput() const { return m_safety_out; }
    // The sky time (UTC of the astronomy) and its catch-up after a step of CLOCK_REALTIME.
    const SkyTime& skyTime() const { return m_sky; }

private:
    // The stages of execute: the supervisor's word, and the commands that are more than one call.
    [[nodiscard]] bool safetyPermits(const Command& cmd) const;
    // The permission and the supervisor's word (Ok, or the refusal).
    CommandResult admit(const Command& cmd) const;
    // execute() within a budget of work units: the result, or Ok with the plan going on (planning()).
    CommandResult start(const Command& cmd, int& units);
    // The comms task's share: the plan in progress, then queued commands, within `units`.
    void takeCommands(int units);
    // The plan in progress within `units`: true when there is none (any more).
    bool stepPlanned(int& units);
    void complete(const Command& cmd, CommandResult r);
    CommandResult executeSync(const Command& cmd, TrackTarget& t);
    CommandResult executeReset(const Command& cmd);
    CommandResult resetLatches(bool limit_override, std::int64_t now_ns);
    CommandResult executeCorrections(const Command& cmd);
    static void taskServo(void* self);
    static void taskSafety(void* self);
    static void taskComms(void* self);
    static void taskTelemetry(void* self);
    static void taskSlow(void* self);  // 1 Hz: slow corrections (thermal), apparent place

public:
    // The task table (docs/scheduler.md): period and offset in 5 ms ticks, budget in us. Safety runs
    // after the servo in the same tick, before the setpoints leave (the servo's setVelocity is vetoed
    // by safety's hold). Checked at compile time below (controller.cpp).
    static constexpr std::array<TaskSpec, 5> kTasks = {{
        {"servo", 1, 0, 1000, &Controller::taskServo, nullptr},
        {"safety", 1, 0, 200, &Controller::taskSafety, nullptr},
        {"comms", 1, 0, 200, &Controller::taskComms, nullptr},
        {"telemetry", 20, 1, 200, &Controller::taskTelemetry, nullptr},
        {"slow", 200, 3, 2000, &Controller::taskSlow, nullptr},
    }};

private:

    const kin::Geometry& m_g;
    Devices m_dev;
    ModeManager m_modes;
    Servo m_servo;
    safety::SafetyMonitor m_monitor;
    std::array<hal::EncoderScale, kin::kJackCount> m_aux_scale;  // telemetry's aux lengths
    safety::Output m_safety_out;
    bool m_pending_enable = false;  // after an accepted reset: re-enable the drives
    bool m_pending_reset = false;   // drive faults were reset: the supervisor's reset follows
    std::uint32_t m_pending_reset_ticks = 0;  // ticks since that fault reset (deadline kFaultResetDeadlineTicks)
    bool m_pending_override = false;
    bool m_pending_boot = false;    // a reset re-booted lost bus nodes: the latches are reset once they run
    std::uint32_t m_pending_boot_ticks = 0;  // ticks since that boot ended, waiting for the HPC
    Scheduler m_sched;
    TelemetryRing m_telemetry;
    SkyTime m_sky;
    Ring<Command, 16> m_queue;
    Command m_planned;  // the command being planned (ModeManager::planning())
    struct Done {
        std::uint32_t id;
        CommandResult result;
    };
    std::array<Done, kResults> m_done{};
    std::size_t m_done_next = 0;
    std::size_t m_done_count = 0;
    CommandResult m_last_result = CommandResult::Ok;
    std::uint32_t m_rejected = 0;
    std::uint32_t m_taken = 0;
    std::uint32_t m_last_id = 0;
    std::uint32_t m_safety_faults = 0;
    std::uint32_t m_tick = 0;
    int m_servo_task = 0;
};

}  // namespace fw
