// The mode manager: Preset (geodesic, S-curve, blended from the current motion), Stow, Neutral, Stop,
// Star-track (hexpol or skypol const, time to limit, limit stop), Protrack (2000-point spline stack),
// offsets and local/remote control. It owns the motion path and its time; the servo asks for
// setpoints ahead (peek) and advances the path time (time-scaled when a jack saturates).
#pragma once
#include <array>
#include <cstdint>
#include "firmware/protrack.hpp"
#include "firmware/track.hpp"
#include "firmware/trajectory.hpp"
#include "kinematics/ik.hpp"

namespace fw {

enum class Mode : std::uint8_t { Idle, Preset, Stow, Stop, Hold, Neutral, Track, Protrack };
const char* modeName(Mode m);

enum class [[nodiscard]] CommandResult : std::uint8_t {
    Ok,
    BelowElevationLimit,  // El < 30 deg
    HexpolOutOfRange,     // |hexpol| > 30 deg
    LegOutOfRange,        // a leg outside its travel less the margin at the target or on the path
    UJointOutOfRange,     // a u-joint beyond its limit at the target or on the path
    NotANumber,
    NotReady,             // no position yet, or (tracking) no UTC clock / apparent place
    LimitTooSoon,         // the track would reach a limit within ModeLimits::min_track_s
    NotInControl,         // the other side (local / remote) has control
    RemoteOnly,           // Protrack: only from the TCS in remote control
    StackFull,            // Protrack: 2000 points already
    TimeNotIncreasing,    // Protrack: a point not after the last one
    TooFastOnSky,         // Protrack: faster than 0.67 deg/s between points
    TooFastForJacks,      // Protrack: a jack faster than its planned speed between points
    NotEnoughPoints,      // Protrack start: fewer than two points
    FirstPointTooSoon,    // Protrack start: the slew cannot reach the first point in time
    NotTracking,          // offsets outside Star-track / Protrack
    BadArgument,          // a value outside its range (e.g. Dec beyond +-90 deg)
    SafetyRefused,        // the supervisor refuses it (target outside its limits, stow hold, e-stop)
    ResetRefused,         // fault reset refused: a cause persists (see the supervisor's refusal cause)
    SyncWhileSlewing,     // sync refused: the mount is slewing or joining a track
    BusDown,              // fault reset refused: a CAN bus with lost nodes is off or down
    NodeSilent,           // fault reset refused: a lost CAN node has not been heard since
    DriveStillInFault,    // fault reset refused: a drive still in Fault at the fault reset's deadline
    HpcNotClear           // fault reset refused: the HPC not clear at the fault reset's deadline
};
const char* commandResultText(CommandResult r);

// What ended or changed a motion (the last one is kept, with its UTC).
enum class ModeEvent : std::uint8_t { None, Arrived, Stopped, ElevationLimit, HexpolLimit, ProtrackEnded };
const char* modeEventText(ModeEvent e);

// Who gives commands: the operator on the controller (local) or the TCS (remote).
enum class Source : std::uint8_t { Local, Remote };
enum class CommandClass : std::uint8_t { Stop, TakeLocal, GiveRemote, Motion, Protrack };

struct ModeLimits {
    double el_min = 30.0 * kin::kDeg;        // rad
    double hexpol_max = 30.0 * kin::kDeg;    // rad
    double leg_margin_m = 0.05;              // kept from both ends of travel
    double sky_rate = 0.67 * kin::kDeg;      // rad/s, the slew limit on the sky
    double sky_accel = 0.2 * kin::kDeg;      // rad/s^2 (peak of the S-curve)
    double sky_jerk = 0.2 * kin::kDeg;       // rad/s^3 (peak of the S-curve)
    double leg_speed_mps = 0.018;            // planned jack speed (90% of the 20 mm/s drive limit)
    double leg_accel_mps2 = 0.040;           // planned jack acceleration (80% of 50 mm/s^2)
    double lift_accel_mps2 = 0.010;
    // The last part of a stow at a crawl: the supervisor allows at most 5 mm/s of outward jack speed
    // within 20 mm of the end of travel (docs/safety.md), 40 mm of lift is about 27 mm of leg.
    double stow_approach_m = 0.040;
    double stow_approach_speed_mps = 0.003;
    int path_samples = 48;                   // checks of the path against the workspace and jack limits
    double min_track_s = 60.0;               // a track reaching a limit sooner is refused (s)
    double limit_horizon_s = 12 * 3600.0;    // time-to-limit search horizon (s)
};

// The mount frame of a target: the mechanical angles the mount must reach for the corrected (true)
// direction `sky` (the telescope corrections inverted, as the servo commands them). The El limit is a
// mechanical one and the supervisor checks it on the mount (docs/safety.md, "Which frame"); with a
// frame set, the mode manager checks El, legs and u-joints there too. Without one, sky = mount.
class MountFrame {
public:
    virtual bool toMount(const kin::MountAngles& sky, kin::MountAngles& mount) const = 0;

protected:
    ~MountFrame() = default;
};

// A motion is at most three segments: lift, slew, and the final stow approach.
using Segments = std::array<Segment, 3>;

// ModeManager's planning of a path (lift if below neutral, then the jack-limited slew, checked) as a
// job that can be resumed: the same arithmetic in the same order whatever the steps, so a plan made
// over many ticks is bit-identical to the one made at once. Work is counted in units (one inverse
// kinematics and its checks: kinematics/ik.hpp), never in time, so it is the same on every target.
struct PlanWork {
    enum class Stage : std::uint8_t { Extremes, Check, Done };
    Stage stage = Stage::Done;
    kin::MountAngles a, b;        // slew from a to b
    Segments seg;
    int n = 0;                    // segments planned (the lift, then the slew once checked)
    Segment slew;
    double rate = 0, acc = 0, jerk = 0;
    int pass = 0;                 // of the at most 4 passes of the jack-limit scaling
    int k = 0;                    // the next sample of the pass or of the check
    double lv = 0, la = 0;        // largest leg rate and acceleration of the pass so far
    CommandResult result = CommandResult::Ok;
    bool done() const { return stage == Stage::Done; }
};

// Work units of the planner (PlanWork, the Star-track's time-to-limit search): what one step costs.
struct PlanCost {
    static constexpr int kExtremesSample = 3;  // three inverse kinematics (central differences)
    static constexpr int kCheckSample = 2;     // inverse kinematics, u-joints and the mount frame
    static constexpr int kLimitEval = 4;       // one time-to-limit evaluation (one or two apparent places)
    static constexpr int kStart = 2;           // a command's own checks at the target
    // A path's plan at most (4 passes and the check, `samples` + 1 instants each).
    static constexpr int pathMax(int samples) { return (samples + 1) * (4 * kExtremesSample + kCheckSample); }
};

class ModeManager {
public:
    ModeManager(const kin::Geometry& g, const ModeLimits& lim = ModeLimits());

    // Holds at `actual` (the measured position at start-up); the mode is Idle until a command.
    void initFrom(const Setpoint& actual);
    // While holding (not moving), hold at `actual` instead: the servo calls it when a new correction
    // set or switch moves where the same encoder readings put the mount. The mode is kept.
    void rehold(const Setpoint& actual) {
        if (m_init && !moving()) {
            m_hold = actual;
            ++m_motion_gen;  // a plan from the old hold point starts over
        }
    }
    bool initialised() const { return m_init; }
    // The servo's correction path (nullptr: none, the true and the mount frame are the same).
    void setMountFrame(const MountFrame* f) { m_frame = f; }

    // UTC of this tick (the controller sets it before the servo runs); without it no tracking.
    void setUtc(std::int64_t utc_ns) { m_utc = utc_ns; m_have_utc = true; }
    bool haveUtc() const { return m_have_utc; }
    std::int64_t utc() const { return m_utc; }
    // 1 Hz steps, in ticks of their own: the apparent place (about 2 us), then the time to limit.
    void updateAstrometry(bool defer_fresh = false);
    // The slow part of the apparent place for the next epoch, one ERFA part (about 35 us) per call when
    // one is due (two calls a minute do work: Tracker::advance()).
    void advanceAstrometry();
    // The same slow parts as a background job (Tracker::post/collect): pumpAstrometry() in a tick
    // takes a finished job's result and posts the next one due; runBackground() computes it outside
    // the tick (the idle part of the cycle). updateAstrometry(true) posts a fresh start instead of
    // computing it (the apparent place is ready from the pump's next collect).
    // post false: collect only (a restart's tick; the next epoch is posted at 57 or 157).
    void pumpAstrometry(bool post = true);
    void runBackground() { m_tracker.runBackground(); }
    // A fresh start posted after a clock jump, to be collected in the next tick (Tracker::restartPending).
    bool astrometryRestartPending() const { return m_tracker.restartPending(); }
    // The time to limit: updateTimeToLimit() (1 Hz) starts a search, stepTimeToLimit() (every tick)
    // continues it, kLimitStepsPerTick steps at a time (a few us; 1 keeps a tracking tick under 60 000
    // instructions on the Cortex-M7 too, the telemetry's tick and a clock step's catch-up included,
    // docs/scheduler.md), and takes its result when done.
    void updateTimeToLimit();
    void stepTimeToLimit();
    static constexpr int kLimitStepsPerTick = 1;
    Tracker& tracker() { return m_tracker; }

    CommandResult preset(const kin::MountAngles& target);
    CommandResult stow();
    CommandResult neutral();
    CommandResult stop();
    CommandResult track(const TrackTarget& target);

    // The same commands planned over ticks (docs/modes.md, "Planning over ticks"): start*() makes
    // the checks at the target and returns their refusal at once, or begins the plan and works on
    // it until `units` (PlanCost, decremented) is spent: Ok with planning() true while it goes on,
    // Ok with it installed, or the plan's refusal. stepPlan() goes on with another budget and
    // returns true when the plan is done (`result`: Ok installed, or the refusal). The one-shot
    // calls above are start*() with kUnbounded units: the same plan, the same CommandResult. While a plan is made, a moving mount blends
    // to a stop at the point the plan starts from (the blend a new plan begins with anyway); a
    // change of the motion meanwhile (the supervisor's stow, a new hold point) starts the plan over
    // from the new motion.
    CommandResult startPreset(const kin::MountAngles& target, int& units);
    CommandResult startNeutral(int& units);
    CommandResult startTrack(const TrackTarget& target, int& units);
    CommandResult startProtrackStart(int& units);
    bool planning() const { return m_plan.kind != PlanKind::None; }
    bool stepPlan(int& units, CommandResult& result);
    void cancelPlan() { m_plan.kind = PlanKind::None; }
    static constexpr int kUnbounded = 1 << 30;
    // Work units done by the plans so far (a test's count of the bound per step).
    std::uint64_t planUnitsDone() const { return m_plan_units; }
    // Offsets on the sky (rad): dAz * cos(El) and dEl, and hexpol (rad); ramped in smoothly.
    CommandResult setOffsets(double daz_sky, double del, double dhexpol);
    // Adds to the offsets in force (rad on the sky; the new total at most kMaxOffsetTotal): guide
    // pulses and manual motion; only in Star-track / Protrack; a new track clears them (as OFFSET's).
    CommandResult addOffsets(double ddaz_sky, double ddel);
    static constexpr double kMaxOffsetTotal = 2.0 * kin::kDeg;  // the ICD's OFFSET range, 7200 arcsec
    // Sync: the star `t` is where the mount points now. The sync offset (dAz cos El, dEl on the sky,
    // rad) becomes what puts `t`'s place on the current setpoint; it is added to every sky target's
    // place, with OFFSET's, before the correction set (it changes no correction). In Star-track on
    // source the track continues on `t` from where it is (nothing moves); at rest it only changes
    // what later sky targets add. Refused while slewing or joining. At most kMaxOffsetTotal per axis.
    CommandResult sync(const TrackTarget& t);
    void clearSync() { m_sync[0] = m_sync[1] = 0; }
    void syncOffset(double& daz_sky, double& del) const {
        daz_sky = m_sync[0];
        del = m_sync[1];
    }
    // The offsets being ramped to (rad; what OFFSET / addOffsets last set).
    void offsetTarget(double& daz_sky, double& del) const {
        daz_sky = m_off_to[0];
        del = m_off_to[1];
    }
    CommandResult protrackClear();
    CommandResult protrackAppend(const ProtrackPoint& p);  // validated; a refused point changes nothing
    CommandResult protrackStart();
    const ProtrackStack& protrack() const { return m_stack; }

    // Local / remote: who may give which command.
    Source control() const { return m_control; }
    CommandResult permit(Source from, CommandClass c) const;
    CommandResult setControl(Source from, Source to);

    // Setpoint `dt` seconds of path time ahead of now, without advancing.
    Setpoint peek(double dt) const;
    // Advances the path time by dt (s); finishing a path switches to Hold (tracking modes go on).
    void advance(double dt);
    Setpoint current() const { return peek(0.0); }

    Mode mode() const { return m_mode; }
    bool moving() const;
    bool joining() const { return (m_mode == Mode::Track || m_mode == Mode::Protrack) && m_count > 0; }
    // Time left on the path (s), 0 when holding; in tracking modes the join's.
    double remaining() const;
    const ModeLimits& limits() const { return m_lim; }
    // The setpoint's sky speed now at the normal time rate (rad/s: the larger of pointing and hexpol rate).
    double skySpeed() const;
    // Checks a pose target against the workspace (the same checks a Preset makes).
    CommandResult checkTarget(const Setpoint& sp) const;

    // Seconds until the current track reaches a limit (-1: none known), as of this tick.
    double timeToLimit() const;
    // Time to limit predicted when the track was accepted, and the UTC it was predicted for.
    double predictedTimeToLimit() const { return m_ttl_at_start; }
    std::int64_t trackStartUtc() const { return m_track_start_utc; }
    ModeEvent lastEvent() const { return m_event; }
    std::int64_t lastEventUtc() const { return m_event_utc; }
    // For a limit stop: the UTC at which the commanded track would have crossed the limit.
    std::int64_t limitCrossingUtc() const { return m_limit_cross_utc; }
    // The target's place now (Track) incl. offsets; false outside Star-track.
    bool targetNow(TargetPlace& out) const;
    // Offsets in force now (rad).
    void offsets(double& daz_sky, double& del, double& dhexpol) const;

    // planTo as a resumable job: planBegin() sets it up, planStep() works until `units` is spent or
    // the job is done (returns true; w.result, w.seg, w.n).
    void planBegin(const Setpoint& from, const kin::MountAngles& b, PlanWork& w) const;
    bool planStep(PlanWork& w, int& units) const;

private:
    enum class PlanKind : std::uint8_t { None, Preset, Neutral, Track, ProtrackStart };
    // The command being planned over ticks.
    struct CommandPlan {
        PlanKind kind = PlanKind::None;
        std::uint32_t gen = 0;     // m_motion_gen it was planned against
        kin::MountAngles target;   // Preset
        Setpoint from;             // where the plan starts
        bool coasting = false;     // the mount blends to `from` while the plan is made
        PlanWork work;
        // Star-track: the target, its place now, the time-to-limit search, the arrival iterations.
        TrackTarget track;
        std::int64_t utc0 = 0;     // UTC of the command (the place and the time to limit are for it)
        TargetPlace now, arrive;
        double ttl = -1;
        LimitSearch ttl_search;
        int iter = 0;              // arrival iteration (3); -1: the time to limit; -2: waiting for the apparent place
        double T = 0;              // path duration of the last iteration (s)
    };
    void restartPlan();
    CommandResult runPlan(int& units);
    CommandResult beginArrival();
    CommandResult beginTrack(int& units);
    CommandResult checkAngles(const kin::MountAngles& m) const;
    // Where a new plan starts: the end of a blend from the current motion, which is kept as overlay.
    Setpoint beginFromMotion();
    Motion motionNow() const;
    // Plans (lift if below neutral) + slew from `from` to b; jack-limited; false with the reason.
    CommandResult planTo(const Setpoint& from, const kin::MountAngles& b, Segments& seg, int& n) const;
    void install(Mode m, const Segments& seg, int n);
    void coastStop(ModeEvent why);
    Setpoint pathAt(double dt) const;          // segments (+ the join blend)
    Setpoint trackAt(std::int64_t utc) const;  // target + offsets
    void applyOffsets(kin::MountAngles& m, double tp) const;
    void offsetAt(double t, double out[3]) const;
    void event(ModeEvent e);
    double coastTime(const Motion& m) const;

    // The mount frame of a sky direction (the sky one without a frame); false if the corrections fail.
    bool mountOf(const kin::MountAngles& sky, kin::MountAngles& mount) const;
    // El of the mount frame below the limit (the corrections at this direction taken into account).
    bool mountBelowLimit(const kin::MountAngles& sky, double tol) const;
    // True El minus mount El at this direction (0 without a frame): the El limit in the true frame is
    // el_min plus it (the time-to-limit search runs in the true frame).
    double mountElOffset(const kin::MountAngles& sky) const;

    const kin::Geometry& m_g;
    ModeLimits m_lim;
    const MountFrame* m_frame = nullptr;
    bool m_init = false;
    Mode m_mode = Mode::Idle;
    Source m_control = Source::Local;
    Segments m_seg;
    int m_count = 0;        // segments left, starting at m_index
    int m_index = 0;
    double m_t = 0.0;       // time within the current segment (s)
    double m_elapsed = 0.0; // path time since the plan started (s)
    Setpoint m_hold;        // where we are when not moving
    // Blend from the motion in progress when the plan started (its remaining displacement).
    Coast m_overlay;
    bool m_overlay_on = false;
    double m_overlay_lead = 0;      // overlay time at the plan's start (s): it began while planning
    std::uint32_t m_motion_gen = 0; // changes whenever the motion is replaced (a plan's check)
    CommandPlan m_plan;
    std::uint64_t m_plan_units = 0;

    // Time and astrometry.
    std::int64_t m_utc = 0;
    bool m_have_utc = false;
    Tracker m_tracker;

    // Star-track.
    TrackTarget m_target;
    std::int64_t m_path_utc0 = 0;    // UTC at the start of the join path
    std::int64_t m_arrive_utc = 0;   // UTC at which the join reaches the target
    double m_slew_start = 0;         // path time at which the join's slew segment starts (s)
    TargetPlace m_arrive_place;
    LimitSearch m_ttl_search;        // the 1 Hz time-to-limit search in progress
    double m_ttl = -1;               // time to limit at m_ttl_utc (s)
    std::int64_t m_ttl_utc = 0;
    double m_ttl_at_start = -1;
    std::int64_t m_track_start_utc = 0;
    std::int64_t m_limit_cross_utc = 0;

    // Protrack.
    ProtrackStack m_stack;

    // Offsets: from -> to along a profile, time since the change.
    double m_off_from[3] = {0, 0, 0}, m_off_to[3] = {0, 0, 0};
    Profile m_off_profile;
    double m_off_t = 0;
    double m_sync[2] = {0, 0};  // sync offset (rad on the sky: dAz cos El, dEl); kept across tracks

    ModeEvent m_event = ModeEvent::None;
    std::int64_t m_event_utc = 0;
};

}  // namespace fw
