#include "firmware/modes.hpp"

#include <cmath>

#include "hal/clock.hpp"

namespace fw {

const char* modeName(Mode m) {
    switch (m) {
        case Mode::Idle: return "idle";
        case Mode::Preset: return "preset";
        case Mode::Stow: return "stow";
        case Mode::Stop: return "stop";
        case Mode::Hold: return "hold";
        case Mode::Neutral: return "neutral";
        case Mode::Track: return "track";
        case Mode::Protrack: return "protrack";
    }
    return "?";
}

const char* commandResultText(CommandResult r) {
    switch (r) {
        case CommandResult::Ok: return "ok";
        case CommandResult::BelowElevationLimit: return "elevation below the 30 deg limit";
        case CommandResult::HexpolOutOfRange: return "hexpol outside +-30 deg";
        case CommandResult::LegOutOfRange: return "a jack would leave its travel (2.8-6.2 m less margin)";
        case CommandResult::UJointOutOfRange: return "a u-joint would exceed its 52 deg limit";
        case CommandResult::NotANumber: return "not a finite number";
        case CommandResult::NotReady: return "not ready (no position, no UTC clock or no apparent place)";
        case CommandResult::LimitTooSoon: return "the track would reach a limit too soon (min_track_s)";
        case CommandResult::NotInControl: return "refused: the other side (local/remote) has control";
        case CommandResult::RemoteOnly: return "protrack is allowed only in remote control, from the TCS";
        case CommandResult::StackFull: return "protrack stack full (2000 points)";
        case CommandResult::TimeNotIncreasing: return "protrack point time not after the last point (or in the past)";
        case CommandResult::TooFastOnSky: return "protrack points faster than 0.67 deg/s on the sky";
        case CommandResult::TooFastForJacks: return "protrack points faster than a jack can follow";
        case CommandResult::NotEnoughPoints: return "protrack needs at least two points";
        case CommandResult::FirstPointTooSoon: return "the slew cannot reach the first protrack point in time";
        case CommandResult::NotTracking: return "offsets only in star-track or protrack";
        case CommandResult::BadArgument: return "argument out of range";
        case CommandResult::SafetyRefused: return "refused by the safety supervisor";
        case CommandResult::ResetRefused: return "fault reset refused: a cause persists";
        case CommandResult::SyncWhileSlewing: return "sync refused while the mount slews or joins a track";
        case CommandResult::BusDown: return "fault reset refused: a CAN bus with lost nodes is off or down";
        case CommandResult::NodeSilent: return "fault reset refused: a lost CAN node is silent (no heartbeat)";
        case CommandResult::DriveStillInFault: return "fault reset refused: a drive is still in Fault 500 ms after its fault reset";
        case CommandResult::HpcNotClear: return "fault reset refused: the HPC is not clear 500 ms after its reset";
    }
    return "?";
}

const char* modeEventText(ModeEvent e) {
    switch (e) {
        case ModeEvent::None: return "none";
        case ModeEvent::Arrived: return "arrived";
        case ModeEvent::Stopped: return "stopped on command";
        case ModeEvent::ElevationLimit: return "stopped: the track reached the 30 deg elevation limit";
        case ModeEvent::HexpolLimit: return "stopped: the track reached the +-30 deg hexpol limit";
        case ModeEvent::ProtrackEnded: return "protrack ended: last point reached, holding";
    }
    return "?";
}

namespace {
bool finite3(double a, double b, double c) { return std::isfinite(a) && std::isfinite(b) && std::isfinite(c); }
std::int64_t ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }
}  // namespace

ModeManager::ModeManager(const kin::Geometry& g, const ModeLimits& lim) : m_g(g), m_lim(lim) {
    m_off_profile.plan(0, 1, 1);
}

void ModeManager::initFrom(const Setpoint& actual) {
    m_hold = actual;
    m_count = 0;
    m_index = 0;
    m_t = 0;
    m_elapsed = 0;
    m_overlay_on = false;
    m_overlay_lead = 0;
    m_mode = Mode::Idle;
    m_init = true;
    ++m_motion_gen;
}

void ModeManager::event(ModeEvent e) {
    m_event = e;
    m_event_utc = m_utc;
}

bool ModeManager::moving() const {
    if (m_count > 0 || m_overlay_on) return true;
    return m_mode == Mode::Track || m_mode == Mode::Protrack;
}

// ---- setpoints ----------------------------------------------------------------------------------

void ModeManager::offsetAt(double t, double out[3]) const {
    const double D = m_off_profile.duration() > 0 ? 1.0 : 0.0;
    double f = 1.0;
    if (D > 0) {
        double dist = 0;
        for (int i = 0; i < 3; ++i) dist = std::fmax(dist, std::fabs(m_off_to[i] - m_off_from[i]));
        f = dist > 0 ? m_off_profile.position(t) / dist : 1.0;
    }
    for (int i = 0; i < 3; ++i) out[i] = m_off_from[i] + f * (m_off_to[i] - m_off_from[i]);
}

void ModeManager::offsets(double& daz_sky, double& del, double& dhexpol) const {
    double o[3];
    offsetAt(m_off_t, o);
    daz_sky = o[0];
    del = o[1];
    dhexpol = o[2];
}

void ModeManager::applyOffsets(kin::MountAngles& m, double t) const {
    double o[3];
    offsetAt(t, o);
    o[0] += m_sync[0];
    o[1] += m_sync[1];
    if (o[0] == 0 && o[1] == 0 && o[2] == 0) return;
    m.el += o[1];
    const double c = std::cos(m.el > 89.9 * kin::kDeg ? 89.9 * kin::kDeg : m.el);
    m.az = kin::wrap2pi(m.az + o[0] / c);
    m.hexpol += o[2];
}

Setpoint ModeManager::trackAt(std::int64_t utc) const {
    TargetPlace p;
    if (!m_tracker.place(m_target, utc, p)) return m_hold;
    Setpoint sp;
    sp.angles = p.angles;
    return sp;
}

Setpoint ModeManager::pathAt(double dt) const {
    double t = m_t + dt;
    int i = m_index, n = m_count;
    while (n > 1 && t > m_seg[i].duration()) {
        t -= m_seg[i].duration();
        ++i;
        --n;
    }
    Setpoint sp = m_seg[i].at(t);
    if (m_mode == Mode::Track) {
        // Join a moving target: the slew goes to where the target will be at arrival; the target's
        // own motion is blended in with zero slope at both ends, so the setpoint leaves at rest and
        // arrives with the target's velocity.
        const double tp = m_elapsed + dt;
        const double T = (m_arrive_utc - m_path_utc0) * 1e-9;
        if (tp > m_slew_start && T > m_slew_start) {
            const double w = smoothstep((tp - m_slew_start) / (T - m_slew_start));
            TargetPlace p;
            if (w > 0 && m_tracker.place(m_target, m_path_utc0 + ns(tp), p)) {
                sp.angles.az = kin::wrap2pi(sp.angles.az + w * kin::wrapPi(p.angles.az - m_arrive_place.angles.az));
                sp.angles.el += w * (p.angles.el - m_arrive_place.angles.el);
                sp.angles.hexpol += w * kin::wrapPi(p.angles.hexpol - m_arrive_place.angles.hexpol);
            }
        }
    }
    return sp;
}

Setpoint ModeManager::peek(double dt) const {
    if (!m_init) return m_hold;
    Setpoint sp;
    const double tp = m_elapsed + dt;
    if (m_count > 0) {
        sp = pathAt(dt);
    } else if (m_mode == Mode::Track) {
        sp = trackAt(m_utc + ns(dt));
    } else if (m_mode == Mode::Protrack) {
        double rates[3];
        if (m_stack.eval(m_utc + ns(dt), sp.angles, rates) == ProtrackStack::Where::Empty) sp = m_hold;
    } else {
        sp = m_hold;
    }
    if (m_mode == Mode::Track || m_mode == Mode::Protrack) applyOffsets(sp.angles, m_off_t + dt);
    const double to = tp + m_overlay_lead;  // the overlay may have begun while the plan was made
    if (m_overlay_on && to < m_overlay.duration()) {
        kin::Vec3 dp;
        double dh = 0, dl = 0;
        m_overlay.remaining(to, dp, dh, dl);
        const double az = sp.angles.az;
        anglesFromPointing((pointingOf(sp.angles) + dp).normalized(), az, sp.angles);
        sp.angles.hexpol += dh;
        sp.lift_m += dl;
    }
    return sp;
}

Motion ModeManager::motionNow() const {
    const double h = hal::kTickS;  // one tick ahead
    Motion m;
    m.at = peek(0.0);
    const Setpoint b = peek(h);
    m.dp = (pointingOf(b.angles) - pointingOf(m.at.angles)) / h;
    m.dhexpol = kin::wrapPi(b.angles.hexpol - m.at.angles.hexpol) / h;
    m.dlift = (b.lift_m - m.at.lift_m) / h;
    return m;
}

double ModeManager::skySpeed() const {
    const Motion m = motionNow();
    return std::fmax(m.dp.norm(), std::fabs(m.dhexpol));
}

double ModeManager::coastTime(const Motion& m) const {
    const double v = std::fmax(m.dp.norm(), std::fabs(m.dhexpol));
    double T = std::fmax(kin::kPi * v / (2 * m_lim.sky_accel), kin::kPi * std::sqrt(v / (2 * m_lim.sky_jerk)));
    T = std::fmax(T, kin::kPi * std::fabs(m.dlift) / (2 * m_lim.lift_accel_mps2));
    return std::fmax(T, 0.1);
}

void ModeManager::advance(double dt) {
    if (!m_init) return;
    m_elapsed += dt;
    m_off_t += dt;
    if (m_overlay_on && m_elapsed + m_overlay_lead >= m_overlay.duration()) m_overlay_on = false;
    if (m_count > 0) {
        m_t += dt;
        while (m_count > 0 && m_t >= m_seg[m_index].duration()) {
            m_hold = m_seg[m_index].at(m_seg[m_index].duration());
            m_t -= m_seg[m_index].duration();
            ++m_index;
            --m_count;
        }
        if (m_count == 0) {
            m_t = 0;
            m_index = 0;
        }
    }
    if (m_mode == Mode::Track && m_count == 0) {
        // Limit watch: stop while the coast still ends inside the limits.
        const Motion mo = motionNow();
        const double T = coastTime(mo);
        Setpoint ahead = trackAt(m_utc + ns(dt + T));
        applyOffsets(ahead.angles, m_off_t + dt + T);
        const bool el_out = ahead.angles.el < m_lim.el_min || mountBelowLimit(ahead.angles, 0.0);
        const bool hp_out = std::fabs(ahead.angles.hexpol) > m_lim.hexpol_max;
        if (el_out || hp_out) {
            m_limit_cross_utc = m_utc + ns(dt + T);
            coastStop(el_out ? ModeEvent::ElevationLimit : ModeEvent::HexpolLimit);
        }
        return;
    }
    if (m_mode == Mode::Protrack && m_count == 0) {
        m_stack.consume(m_utc + ns(dt));
        if (m_stack.size() == 0 || m_utc + ns(dt) >= m_stack.lastUtc()) {
            m_hold = peek(0.0);  // the last point, at rest (zero end slope)
            m_overlay_on = false;
            m_mode = Mode::Hold;
            event(ModeEvent::ProtrackEnded);
        }
        return;
    }
    if (m_count == 0 && !m_overlay_on &&
        (m_mode == Mode::Preset || m_mode == Mode::Stow || m_mode == Mode::Neutral || m_mode == Mode::Stop)) {
        if (m_mode == Mode::Stop) m_hold = peek(0.0);  // the stop's reason was recorded when it began
        else event(ModeEvent::Arrived);
        m_mode = Mode::Hold;
        m_elapsed = 0;
    }
}

double ModeManager::remaining() const {
    double r = 0;
    if (m_count > 0) {
        r = m_seg[m_index].duration() - m_t;
        for (int k = 1; k < m_count; ++k) r += m_seg[m_index + k].duration();
    }
    if (m_overlay_on) r = std::fmax(r, m_overlay.duration() - m_elapsed - m_overlay_lead);
    return r;
}

// ---- checks and planning ------------------------------------------------------------------------

bool ModeManager::mountOf(const kin::MountAngles& sky, kin::MountAngles& mount) const {
    mount = sky;
    if (!m_frame) return true;
    return m_frame->toMount(sky, mount) && finite3(mount.az, mount.el, mount.hexpol);
}

bool ModeManager::mountBelowLimit(const kin::MountAngles& sky, double tol) const {
    kin::MountAngles m;
    return !mountOf(sky, m) || m.el < m_lim.el_min - tol;
}

double ModeManager::mountElOffset(const kin::MountAngles& sky) const {
    kin::MountAngles m;
    return (m_frame && mountOf(sky, m)) ? sky.el - m.el : 0.0;
}

CommandResult ModeManager::checkTarget(const Setpoint& sp_sky) const {
    // Legs and u-joints are mechanical: checked where the mount will be (the mount frame). A lift or
    // stow setpoint is commanded uncorrected (Servo::targetLengths), so it is checked as it is.
    Setpoint sp = sp_sky;
    if (sp.lift_m == 0.0 && !mountOf(sp_sky.angles, sp.angles)) return CommandResult::NotANumber;
    kin::Pose p = setpointPose(m_g, sp);
    kin::LegSet legs;
    kin::inverseKinematics(m_g, p, legs);
    for (double L : legs.length)
        if (!(L >= m_g.leg_min + m_lim.leg_margin_m && L <= m_g.leg_max - m_lim.leg_margin_m))
            return CommandResult::LegOutOfRange;
    if (kin::ujointMaxAngle(m_g, p, legs) > m_g.ujoint_max) return CommandResult::UJointOutOfRange;
    return CommandResult::Ok;
}

CommandResult ModeManager::checkAngles(const kin::MountAngles& m) const {
    if (!finite3(m.az, m.el, m.hexpol)) return CommandResult::NotANumber;
    if (m.el < m_lim.el_min - 1e-12 || m.el > kin::kPi / 2 + 1e-12) return CommandResult::BelowElevationLimit;
    if (std::fabs(m.hexpol) > m_lim.hexpol_max + 1e-12) return CommandResult::HexpolOutOfRange;
    // The mount's El as well: a true El just above 30 deg may need the mount below it (optical mode,
    // the OT tilt), where the supervisor would stop it.
    if (mountBelowLimit(m, 1e-12)) return CommandResult::BelowElevationLimit;
    Setpoint sp;
    sp.angles = m;
    return checkTarget(sp);
}

void ModeManager::planBegin(const Setpoint& from, const kin::MountAngles& b, PlanWork& w) const {
    w = PlanWork();
    w.a = from.angles;
    w.b = b;
    if (from.lift_m < -1e-9) {  // below neutral (stowed or on the way): lift first, at hexpol 0
        w.seg[w.n++].lift(from.lift_m, 0.0, m_lim.leg_speed_mps, m_lim.lift_accel_mps2, m_lim.lift_accel_mps2);
        w.a = kin::MountAngles{b.az, kin::kPi / 2, 0.0};
    }
    w.rate = m_lim.sky_rate;
    w.acc = m_lim.sky_accel;
    w.jerk = m_lim.sky_jerk;
    w.slew.slew(w.a, b, w.rate, w.acc, w.jerk);
    w.stage = PlanWork::Stage::Extremes;
}

// Extremes: the largest leg rate (m/s) and acceleration (m/s^2) along the slew, from central
// differences of the inverse kinematics over 20 ms at path_samples + 1 instants; after each pass
// the whole profile is slowed down where a jack would exceed its planned speed or acceleration (leg
// rates scale with k and accelerations with k^2 when the profile's rate, accel, jerk scale by k,
// k^2, k^3), at most 4 passes. Check: the slew against the workspace at path_samples + 1 instants.
bool ModeManager::planStep(PlanWork& w, int& units) const {
    const int samples = m_lim.path_samples;
    while (units > 0 && w.stage != PlanWork::Stage::Done) {
        const double T = w.slew.duration();
        if (w.stage == PlanWork::Stage::Extremes) {
            bool pass_done = !(T > 0);
            if (!pass_done) {
                const double h = 0.02, t = T * w.k / samples;
                kin::LegSet la, lb, lc;
                kin::inverseKinematics(m_g, setpointPose(m_g, w.slew.at(t - h)), la);
                kin::inverseKinematics(m_g, setpointPose(m_g, w.slew.at(t)), lb);
                kin::inverseKinematics(m_g, setpointPose(m_g, w.slew.at(t + h)), lc);
                for (int i = 0; i < kin::kJacks; ++i) {
                    w.lv = std::fmax(w.lv, std::fabs(lc.length[i] - la.length[i]) / (2 * h));
                    w.la = std::fmax(w.la, std::fabs(lc.length[i] - 2 * lb.length[i] + la.length[i]) / (h * h));
                }
                units -= PlanCost::kExtremesSample;
                pass_done = ++w.k > samples;
            }
            if (!pass_done) continue;
            double k = 1.0;
            if (w.lv > m_lim.leg_speed_mps) k = std::fmin(k, m_lim.leg_speed_mps / w.lv);
            if (w.la > m_lim.leg_accel_mps2) k = std::fmin(k, std::sqrt(m_lim.leg_accel_mps2 / w.la));
            w.k = 0;
            w.lv = w.la = 0;
            if (k >= 0.999) {
                w.stage = PlanWork::Stage::Check;
                continue;
            }
            k *= 0.99;
            w.rate *= k;
            w.acc *= k * k;
            w.jerk *= k * k * k;
            w.slew.slew(w.a, w.b, w.rate, w.acc, w.jerk);
            if (++w.pass == 4) w.stage = PlanWork::Stage::Check;
            continue;
        }
        // Check: one sample of the path.
        const Setpoint sp = w.slew.at(T * w.k / samples);
        units -= PlanCost::kCheckSample;
        CommandResult r = checkTarget(sp);
        if (r == CommandResult::Ok && w.slew.kind() == SegmentKind::Slew) {
            if (sp.angles.el < m_lim.el_min - 1e-9 || mountBelowLimit(sp.angles, 1e-9)) r = CommandResult::BelowElevationLimit;
            else if (std::fabs(sp.angles.hexpol) > m_lim.hexpol_max + 1e-9) r = CommandResult::HexpolOutOfRange;
        }
        if (r != CommandResult::Ok) {
            w.result = r;
            w.stage = PlanWork::Stage::Done;
        } else if (++w.k > samples) {
            w.seg[w.n++] = w.slew;
            w.result = CommandResult::Ok;
            w.stage = PlanWork::Stage::Done;
        }
    }
    return w.stage == PlanWork::Stage::Done;
}

CommandResult ModeManager::planTo(const Setpoint& from, const kin::MountAngles& b, Segments& seg, int& n) const {
    PlanWork w;
    planBegin(from, b, w);
    int units = kUnbounded;
    (void)planStep(w, units);
    seg = w.seg;
    n = w.n;
    return w.result;
}

Setpoint ModeManager::beginFromMotion() {
    // Only called once a command has been accepted: it replaces the overlay.
    if (!moving()) {
        m_overlay_on = false;
        return current();
    }
    const Motion mo = motionNow();
    Coast c;
    c.start(mo, coastTime(mo));
    m_overlay = c;
    m_overlay_on = true;
    m_overlay_lead = 0;
    m_elapsed = 0;  // the overlay's time starts now (install keeps it at 0)
    return c.end();
}

void ModeManager::install(Mode m, const Segments& seg, int n) {
    // An overlay begun while the plan was made goes on from where it is.
    m_overlay_lead = m_overlay_on ? m_overlay_lead + m_elapsed : 0.0;
    ++m_motion_gen;
    m_seg = seg;
    m_count = n;
    m_index = 0;
    m_t = 0;
    m_elapsed = 0;
    m_mode = m;
    for (int i = 0; i < 3; ++i) m_off_from[i] = m_off_to[i] = 0;
    m_off_profile.plan(0, 1, 1);
    m_off_t = 0;
}

namespace {
// Where a plan would start (the end of the blend from the current motion), without changing state.
Setpoint blendEnd(const ModeManager& mm, const Motion& mo, double T, bool moving) {
    if (!moving) return mm.current();
    Coast c;
    c.start(mo, T);
    return c.end();
}
}  // namespace

CommandResult ModeManager::preset(const kin::MountAngles& target) {
    int units = kUnbounded;
    return startPreset(target, units);
}

CommandResult ModeManager::neutral() {
    int units = kUnbounded;
    return startNeutral(units);
}

CommandResult ModeManager::startPreset(const kin::MountAngles& target, int& units) {
    if (!m_init) return CommandResult::NotReady;
    kin::MountAngles b{kin::wrap2pi(target.az), target.el, target.hexpol};
    units -= PlanCost::kStart;
    CommandResult r = checkAngles(b);
    if (r != CommandResult::Ok) return r;
    m_plan = CommandPlan();
    m_plan.kind = PlanKind::Preset;
    m_plan.target = b;
    restartPlan();
    return runPlan(units);
}

CommandResult ModeManager::startNeutral(int& units) {
    if (!m_init) return CommandResult::NotReady;
    m_plan = CommandPlan();
    m_plan.kind = PlanKind::Neutral;
    restartPlan();
    return runPlan(units);
}

// ---- planning over ticks ------------------------------------------------------------------------

// From the motion now: where the plan starts (the blend's end), and the plan's first step.
void ModeManager::restartPlan() {
    CommandPlan& p = m_plan;
    const Motion mo = motionNow();
    p.from = blendEnd(*this, mo, coastTime(mo), moving());
    p.coasting = false;
    p.gen = m_motion_gen;
    switch (p.kind) {
        case PlanKind::Preset: planBegin(p.from, p.target, p.work); break;
        case PlanKind::Neutral: planBegin(p.from, kin::MountAngles{p.from.angles.az, kin::kPi / 2, 0.0}, p.work); break;
        case PlanKind::ProtrackStart: {
            const ProtrackPoint& p0 = m_stack.point(0);
            planBegin(p.from, kin::MountAngles{kin::wrap2pi(p0.az), p0.el, p0.hexpol}, p.work);
            break;
        }
        case PlanKind::Track:
            if (p.iter >= 0) {  // the time to limit is the target's, not the motion's: kept
                p.iter = 0;
                p.T = 0;
                p.arrive = p.now;
                p.work = PlanWork();
            }
            break;
        case PlanKind::None: break;
    }
}

// Star-track: the next arrival iteration, where the target will be after the last one's duration.
CommandResult ModeManager::beginArrival() {
    CommandPlan& p = m_plan;
    if (!m_tracker.place(p.track, p.utc0 + ns(p.T), p.arrive)) return CommandResult::NotReady;
    const CommandResult r = checkAngles(p.arrive.angles);
    if (r != CommandResult::Ok) return r;
    planBegin(p.from, p.arrive.angles, p.work);
    return CommandResult::Ok;
}

bool ModeManager::stepPlan(int& units, CommandResult& result) {
    result = CommandResult::Ok;
    if (!planning()) return true;
    if (m_plan.gen != m_motion_gen) restartPlan();  // the motion changed under the plan
    result = runPlan(units);
    return !planning();
}

CommandResult ModeManager::runPlan(int& units) {
    CommandPlan& p = m_plan;
    const int before = units;
    bool done = false;
    CommandResult r = CommandResult::Ok;
    if (p.kind == PlanKind::Track) {
        while (!done && units > 0) {
            if (p.iter == -2) {  // waiting for the first apparent place or a restart's (no work meanwhile)
                if (!m_tracker.current()) break;
                r = beginTrack(units);
                done = r != CommandResult::Ok;
                continue;
            }
            if (p.iter < 0) {  // the time-to-limit search at the command's UTC
                const int evals = p.ttl_search.evaluations();
                const int n = units / PlanCost::kLimitEval > 0 ? units / PlanCost::kLimitEval : 1;
                const bool found = p.ttl_search.run(m_tracker, n);
                units -= (p.ttl_search.evaluations() - evals) * PlanCost::kLimitEval;
                if (!found) continue;
                p.ttl = p.ttl_search.result();
                if (p.ttl >= 0 && p.ttl < m_lim.min_track_s) {
                    r = CommandResult::LimitTooSoon;
                    done = true;
                    break;
                }
                p.iter = 0;
                p.T = 0;
                p.arrive = p.now;
                units -= PlanCost::kStart;
                r = beginArrival();
                done = r != CommandResult::Ok;
                continue;
            }
            if (!planStep(p.work, units)) continue;
            r = p.work.result;
            if (r != CommandResult::Ok) {
                done = true;
                break;
            }
            p.T = 0;
            for (int k = 0; k < p.work.n; ++k) p.T += p.work.seg[k].duration();
            if (++p.iter == 3) {
                done = true;
                break;
            }
            units -= PlanCost::kStart;
            r = beginArrival();
            done = r != CommandResult::Ok;
        }
    } else if (planStep(p.work, units)) {
        done = true;
        r = p.work.result;
    }
    m_plan_units += static_cast<std::uint64_t>(before - units);
    if (!done) {
        // Not done in this call: a moving mount blends to a stop at the point the plan starts from.
        if (!p.coasting && moving()) {
            coastStop(ModeEvent::None);
            p.coasting = true;
            p.gen = m_motion_gen;
        }
        return CommandResult::Ok;
    }
    const PlanKind kind = p.kind;
    p.kind = PlanKind::None;
    if (r != CommandResult::Ok) return r;  // a blend begun for the plan ends holding where it ends
    double T = 0;
    for (int k = 0; k < p.work.n; ++k) T += p.work.seg[k].duration();
    if (kind == PlanKind::ProtrackStart && m_utc + ns(T) > m_stack.point(0).utc_ns) return CommandResult::FirstPointTooSoon;
    if (!p.coasting) beginFromMotion();
    switch (kind) {
        case PlanKind::Preset: install(Mode::Preset, p.work.seg, p.work.n); break;
        case PlanKind::Neutral: install(Mode::Neutral, p.work.seg, p.work.n); break;
        case PlanKind::ProtrackStart: install(Mode::Protrack, p.work.seg, p.work.n); break;
        case PlanKind::Track:
            install(Mode::Track, p.work.seg, p.work.n);
            m_target = p.track;
            m_ttl_search = LimitSearch();  // a search for the previous target is void
            m_path_utc0 = m_utc;           // the join starts now (the blend takes up the target's motion meanwhile)
            m_arrive_utc = m_utc + ns(p.T);
            m_arrive_place = p.arrive;
            m_slew_start = p.work.n == 2 ? p.work.seg[0].duration() : 0.0;
            m_ttl = p.ttl;
            m_ttl_utc = p.utc0;
            m_ttl_at_start = p.ttl;
            m_track_start_utc = p.utc0;
            m_limit_cross_utc = 0;
            break;
        case PlanKind::None: break;
    }
    return CommandResult::Ok;
}

CommandResult ModeManager::stow() {
    if (!m_init) return CommandResult::NotReady;
    const Setpoint from = beginFromMotion();
    Segments seg;
    int n = 0;
    double z = from.lift_m;
    if (from.angles.el < kin::kPi / 2 - 1e-12 || std::fabs(from.angles.hexpol) > 1e-12) {
        seg[n++].slew(from.angles, kin::MountAngles{from.angles.az, kin::kPi / 2, 0.0}, m_lim.sky_rate, m_lim.sky_accel,
                      m_lim.sky_jerk);
        z = 0.0;
    }
    const double approach = m_g.stow_dz + m_lim.stow_approach_m;
    if (z > approach) {
        seg[n++].lift(z, approach, m_lim.leg_speed_mps, m_lim.lift_accel_mps2, m_lim.lift_accel_mps2);
        z = approach;
    }
    seg[n++].lift(z, m_g.stow_dz, m_lim.stow_approach_speed_mps, m_lim.lift_accel_mps2, m_lim.lift_accel_mps2);
    install(Mode::Stow, seg, n);
    return CommandResult::Ok;
}

void ModeManager::coastStop(ModeEvent why) {
    const Motion mo = motionNow();
    Coast c;
    c.start(mo, coastTime(mo));
    m_overlay = c;
    m_overlay_on = true;
    m_overlay_lead = 0;
    m_hold = c.end();
    m_count = 0;
    m_index = 0;
    m_t = 0;
    m_elapsed = 0;
    m_mode = Mode::Stop;
    ++m_motion_gen;
    if (why != ModeEvent::None) event(why);  // None: the blend while a new plan is made
}

CommandResult ModeManager::stop() {
    if (!m_init) return CommandResult::NotReady;
    const bool path_mode = m_mode == Mode::Preset || m_mode == Mode::Stow || m_mode == Mode::Neutral || m_mode == Mode::Stop;
    if (path_mode && m_count > 0) {
        m_seg[m_index].stopAt(m_t);  // along the path itself
        m_count = 1;                 // drop what follows
        m_mode = Mode::Stop;
        ++m_motion_gen;
        event(ModeEvent::Stopped);
    } else if (moving()) {
        coastStop(ModeEvent::Stopped);
    } else {
        m_mode = Mode::Hold;
    }
    return CommandResult::Ok;
}

// ---- Star-track ---------------------------------------------------------------------------------

void ModeManager::updateAstrometry(bool defer_fresh) {
    if (m_have_utc) m_tracker.update(m_utc, defer_fresh);
}

void ModeManager::pumpAstrometry(bool post) {
    if (!m_have_utc) return;
    m_tracker.collect(m_utc);
    if (post) (void)m_tracker.post();  // false: nothing due
}

void ModeManager::advanceAstrometry() {
    if (m_have_utc) m_tracker.advance();
}

void ModeManager::updateTimeToLimit() {
    if (m_mode != Mode::Track || !m_tracker.ready()) return;
    double o[3];
    offsetAt(m_off_t, o);
    const double del_mount = mountElOffset(current().angles);
    m_ttl_search.start(m_target, m_utc, m_lim.el_min + del_mount - o[1] - m_sync[1], m_lim.hexpol_max, o[2], m_lim.limit_horizon_s);
    stepTimeToLimit();
}

void ModeManager::stepTimeToLimit() {
    if (!m_ttl_search.busy()) return;
    if (m_mode != Mode::Track) {  // the track ended meanwhile: drop the search
        m_ttl_search = LimitSearch();
        return;
    }
    if (m_ttl_search.run(m_tracker, kLimitStepsPerTick)) {
        m_ttl = m_ttl_search.result();
        m_ttl_utc = m_ttl_search.utc();
    }
}

double ModeManager::timeToLimit() const {
    if (m_mode != Mode::Track || m_ttl < 0) return -1;
    const double r = m_ttl - (m_utc - m_ttl_utc) * 1e-9;
    return r > 0 ? r : 0;
}

bool ModeManager::targetNow(TargetPlace& out) const {
    if (m_mode != Mode::Track) return false;
    if (!m_tracker.place(m_target, m_utc, out)) return false;
    applyOffsets(out.angles, m_off_t);
    return true;
}

CommandResult ModeManager::track(const TrackTarget& t) {
    int units = kUnbounded;
    return startTrack(t, units);
}

CommandResult ModeManager::startTrack(const TrackTarget& t, int& units) {
    if (!m_init || !m_have_utc) return CommandResult::NotReady;
    if (!std::isfinite(t.pol_value)) return CommandResult::NotANumber;
    switch (t.kind) {
        case TargetKind::RaDec:
            if (!finite3(t.star.ra_rad, t.star.dec_rad, t.star.pmra_masyr) ||
                !finite3(t.star.pmdec_masyr, t.star.parallax_mas, t.star.rv_kms))
                return CommandResult::NotANumber;
            if (std::fabs(t.star.dec_rad) > kin::kPi / 2) return CommandResult::BadArgument;
            break;
        case TargetKind::HaDec:
            if (!std::isfinite(t.ha) || !std::isfinite(t.dec)) return CommandResult::NotANumber;
            if (std::fabs(t.dec) > kin::kPi / 2) return CommandResult::BadArgument;
            break;
        case TargetKind::AzEl:
            if (!std::isfinite(t.az) || !std::isfinite(t.el)) return CommandResult::NotANumber;
            break;
    }
    // No apparent place yet: planned over ticks, the first one is the background's job (its
    // collect at phase 57 or 157 of the second; a restart's after a clock jump, the next tick's); at
    // once, it is computed here.
    const bool over_ticks = units < kUnbounded / 2;
    if (!m_tracker.current() || std::llabs(m_utc - m_tracker.updateUtcNs()) > 2 * kin::kNsPerSecond)
        if (m_tracker.update(m_utc, over_ticks) == kin::TimeStatus::BadDate) return CommandResult::NotReady;
    m_plan = CommandPlan();
    m_plan.kind = PlanKind::Track;
    m_plan.track = t;
    m_plan.iter = -2;
    if (m_tracker.current()) {
        const CommandResult r = beginTrack(units);
        if (r != CommandResult::Ok) {
            m_plan.kind = PlanKind::None;
            return r;
        }
    }
    restartPlan();
    return runPlan(units);
}

// The target's place now and its checks, then the time to limit first (LimitTooSoon), then the slew
// to where the target will be on arrival: three fixed-point iterations on the duration.
CommandResult ModeManager::beginTrack(int& units) {
    CommandPlan& p = m_plan;
    if (!m_tracker.place(p.track, m_utc, p.now)) return CommandResult::NotReady;
    units -= PlanCost::kStart;
    const CommandResult r = checkAngles(p.now.angles);
    if (r != CommandResult::Ok) return r;
    p.utc0 = m_utc;
    p.iter = -1;
    p.ttl_search.start(p.track, m_utc, m_lim.el_min + mountElOffset(p.now.angles), m_lim.hexpol_max, 0.0,
                       m_lim.limit_horizon_s);
    return CommandResult::Ok;
}

CommandResult ModeManager::setOffsets(double daz_sky, double del, double dhexpol) {
    if (!finite3(daz_sky, del, dhexpol)) return CommandResult::NotANumber;
    if (m_mode != Mode::Track && m_mode != Mode::Protrack) return CommandResult::NotTracking;
    if (std::fabs(del) > 10 * kin::kDeg || std::fabs(daz_sky) > 10 * kin::kDeg) return CommandResult::BadArgument;
    if (std::fabs(dhexpol) > m_lim.hexpol_max) return CommandResult::BadArgument;  // as the ICD's +-30 deg
    double o[3];
    offsetAt(m_off_t, o);
    const double to[3] = {daz_sky, del, dhexpol};
    double dist = 0;
    for (int i = 0; i < 3; ++i) {
        m_off_from[i] = o[i];
        m_off_to[i] = to[i];
        dist = std::fmax(dist, std::fabs(to[i] - o[i]));
    }
    m_off_profile.plan(dist, m_lim.sky_rate, m_lim.sky_accel, m_lim.sky_jerk);
    m_off_t = 0;
    return CommandResult::Ok;
}

CommandResult ModeManager::addOffsets(double ddaz_sky, double ddel) {
    if (!std::isfinite(ddaz_sky) || !std::isfinite(ddel)) return CommandResult::NotANumber;
    if (m_mode != Mode::Track && m_mode != Mode::Protrack) return CommandResult::NotTracking;
    const double az = m_off_to[0] + ddaz_sky, el = m_off_to[1] + ddel;
    if (std::fabs(az) > kMaxOffsetTotal || std::fabs(el) > kMaxOffsetTotal) return CommandResult::BadArgument;
    return setOffsets(az, el, m_off_to[2]);
}

CommandResult ModeManager::sync(const TrackTarget& t) {
    if (!m_init || !m_have_utc) return CommandResult::NotReady;
    if (t.kind != TargetKind::RaDec || !finite3(t.star.ra_rad, t.star.dec_rad, t.pol_value)) return CommandResult::NotANumber;
    if (std::fabs(t.star.dec_rad) > kin::kPi / 2) return CommandResult::BadArgument;
    const bool tracking = m_mode == Mode::Track;
    if (joining() || (moving() && !tracking)) return CommandResult::SyncWhileSlewing;
    // The first apparent place and a clock jump's restart are the background's job (collected within
    // half a second, a restart in the next tick): computing one here would make this a tick of about
    // 740 000 instructions. Refused meanwhile (NotReady: the client sends it again).
    if (!m_tracker.current()) {
        if (!m_tracker.jobPending()) (void)m_tracker.update(m_utc, true);  // posts it; BadDate: nothing posted
        return CommandResult::NotReady;
    }
    if (std::llabs(m_utc - m_tracker.updateUtcNs()) > 2 * kin::kNsPerSecond)
        if (m_tracker.update(m_utc) == kin::TimeStatus::BadDate) return CommandResult::NotReady;
    TargetPlace p;
    if (!m_tracker.place(t, m_utc, p)) return CommandResult::NotReady;
    const kin::MountAngles cur = current().angles;  // includes the offsets and the old sync in a track
    double o[3] = {0, 0, 0};
    if (tracking) offsetAt(m_off_t, o);
    const double el = cur.el > 89.9 * kin::kDeg ? 89.9 * kin::kDeg : cur.el;  // as applyOffsets
    const double s_az = kin::wrapPi(cur.az - p.angles.az) * std::cos(el) - o[0];
    const double s_el = cur.el - p.angles.el - o[1];
    if (!std::isfinite(s_az) || !std::isfinite(s_el)) return CommandResult::NotANumber;
    if (std::fabs(s_az) > kMaxOffsetTotal || std::fabs(s_el) > kMaxOffsetTotal) return CommandResult::BadArgument;
    m_sync[0] = s_az;
    m_sync[1] = s_el;
    if (tracking) {
        // Continue on `t` from here: its place plus the new sync (and the offsets) is the setpoint now.
        TrackTarget nt = t;
        nt.pol = m_target.pol;
        nt.pol_value = m_target.pol_value;
        m_target = nt;
        m_ttl_search = LimitSearch();
        m_ttl = -1;
    }
    return CommandResult::Ok;
}

// ---- Protrack -----------------------------------------------------------------------------------

CommandResult ModeManager::protrackClear() {
    if (m_mode == Mode::Protrack) {
        const CommandResult r = stop();
        if (r != CommandResult::Ok) return r;
    }
    m_stack.clear();
    return CommandResult::Ok;
}

CommandResult ModeManager::protrackAppend(const ProtrackPoint& p) {
    if (!m_init) return CommandResult::NotReady;
    kin::MountAngles m{kin::wrap2pi(p.az), p.el, p.hexpol};
    CommandResult r = checkAngles(m);
    if (r != CommandResult::Ok) return r;
    if (m_stack.full()) return CommandResult::StackFull;
    if (m_stack.size() > 0) {
        const ProtrackPoint& q = m_stack.back();
        const double dt = (p.utc_ns - q.utc_ns) * 1e-9;
        if (!(dt > 0)) return CommandResult::TimeNotIncreasing;
        const kin::MountAngles a{kin::wrap2pi(q.az), q.el, q.hexpol};
        const double arc = kin::Geodesic(a, m).angle();
        if (arc / dt > m_lim.sky_rate * (1 + 1e-9) || std::fabs(m.hexpol - a.hexpol) / dt > m_lim.sky_rate * (1 + 1e-9))
            return CommandResult::TooFastOnSky;
        Setpoint sa, sb;
        sa.angles = a;
        sb.angles = m;
        kin::LegSet la, lb;
        kin::inverseKinematics(m_g, setpointPose(m_g, sa), la);
        kin::inverseKinematics(m_g, setpointPose(m_g, sb), lb);
        for (int i = 0; i < kin::kJacks; ++i)
            if (std::fabs(lb.length[i] - la.length[i]) / dt > m_lim.leg_speed_mps) return CommandResult::TooFastForJacks;
    } else if (m_mode == Mode::Protrack && p.utc_ns <= m_utc) {
        return CommandResult::TimeNotIncreasing;
    }
    m_stack.push(ProtrackPoint{p.utc_ns, m.az, m.el, m.hexpol});
    return CommandResult::Ok;
}

CommandResult ModeManager::protrackStart() {
    int units = kUnbounded;
    return startProtrackStart(units);
}

CommandResult ModeManager::startProtrackStart(int& units) {
    if (!m_init || !m_have_utc) return CommandResult::NotReady;
    if (m_stack.size() < 2) return CommandResult::NotEnoughPoints;
    m_plan = CommandPlan();
    m_plan.kind = PlanKind::ProtrackStart;
    restartPlan();
    return runPlan(units);
}

// ---- local / remote -----------------------------------------------------------------------------

CommandResult ModeManager::permit(Source from, CommandClass c) const {
    switch (c) {
        case CommandClass::Stop: return CommandResult::Ok;  // either side may always stop
        case CommandClass::TakeLocal: return from == Source::Local ? CommandResult::Ok : CommandResult::NotInControl;
        case CommandClass::GiveRemote:
            return from == Source::Local || m_control == Source::Remote ? CommandResult::Ok : CommandResult::NotInControl;
        case CommandClass::Motion: return from == m_control ? CommandResult::Ok : CommandResult::NotInControl;
        case CommandClass::Protrack:
            return from == Source::Remote && m_control == Source::Remote ? CommandResult::Ok : CommandResult::RemoteOnly;
    }
    return CommandResult::NotInControl;
}

CommandResult ModeManager::setControl(Source from, Source to) {
    const CommandResult r = permit(from, to == Source::Local ? CommandClass::TakeLocal : CommandClass::GiveRemote);
    if (r == CommandResult::Ok) m_control = to;
    return r;
}

}  // namespace fw
