#include "safety/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/LU>
#include "kinematics/mount.hpp"

namespace safety {

namespace {
constexpr std::uint32_t kPositionMask = causeBit(Cause::LegLength) | causeBit(Cause::Elevation) |
                                        causeBit(Cause::Hexpol) | causeBit(Cause::UJoint) |
                                        causeBit(Cause::LimitSwitch);
constexpr double kEps = 1e-12;

bool finite(double x) { return std::isfinite(x); }
double dmax(double a, double b) { return a > b ? a : b; }
double dmin(double a, double b) { return a < b ? a : b; }

// Largest speed from which a jack stops within d: v t_r + v^2 / (2 a) = d.
double stoppingSpeed(double d, double t_r, double a) {
    if (!(d > 0)) return 0.0;
    return a * (-t_r + std::sqrt(t_r * t_r + 2.0 * d / a));
}
}  // namespace

const char* stateName(State s) {
    switch (s) {
        case State::Normal: return "Normal";
        case State::Warning: return "Warning";
        case State::Recovery: return "Recovery";
        case State::Fault: return "Fault";
        case State::EStop: return "EStop";
    }
    return "?";
}

const char* causeName(Cause c) {
    switch (c) {
        case Cause::None: return "None";
        case Cause::EStop: return "EStop";
        case Cause::LimitSwitch: return "LimitSwitch";
        case Cause::LimitIoLost: return "LimitIoLost";
        case Cause::LegLength: return "LegLength";
        case Cause::Elevation: return "Elevation";
        case Cause::Hexpol: return "Hexpol";
        case Cause::UJoint: return "UJoint";
        case Cause::AuxInvalid: return "AuxInvalid";
        case Cause::AuxFk: return "AuxFk";
        case Cause::MainInvalid: return "MainInvalid";
        case Cause::SpeedCommand: return "SpeedCommand";
        case Cause::SpeedMeasured: return "SpeedMeasured";
        case Cause::AccelCommand: return "AccelCommand";
        case Cause::MainAuxJack: return "MainAuxJack";
        case Cause::MainAuxPointing: return "MainAuxPointing";
        case Cause::Heartbeat: return "Heartbeat";
        case Cause::PdoTimeout: return "PdoTimeout";
        case Cause::DriveFault: return "DriveFault";
        case Cause::Emcy: return "Emcy";
        case Cause::Watchdog: return "Watchdog";
        case Cause::TargetOutside: return "TargetOutside";
        case Cause::SoftLimit: return "SoftLimit";
        case Cause::WindHigh: return "WindHigh";
        case Cause::WindSensor: return "WindSensor";
        case Cause::AmbientRange: return "AmbientRange";
        case Cause::AmbientSensor: return "AmbientSensor";
        case Cause::Hpc: return "Hpc";
        case Cause::Count: break;
    }
    return "?";
}

Severity causeSeverity(Cause c) {
    switch (c) {
        case Cause::EStop: return Severity::EStop;
        case Cause::LimitSwitch:
        case Cause::LimitIoLost:
        case Cause::SpeedMeasured:
        case Cause::Heartbeat:
        case Cause::DriveFault:
        case Cause::Hpc:
        case Cause::Watchdog: return Severity::Trip;
        case Cause::SoftLimit:
        case Cause::WindHigh:
        case Cause::WindSensor:
        case Cause::AmbientRange:
        case Cause::AmbientSensor:
        case Cause::None:
        case Cause::Count: return Severity::Warning;
        default: return Severity::Veto;
    }
}

bool causeIsPosition(Cause c) { return (causeBit(c) & kPositionMask) != 0; }

const char* resetResultName(ResetResult r) {
    switch (r) {
        case ResetResult::Accepted: return "Accepted";
        case ResetResult::NothingToReset: return "NothingToReset";
        case ResetResult::CausePersists: return "CausePersists";
        case ResetResult::EStopPressed: return "EStopPressed";
        case ResetResult::LimitNeedsOverride: return "LimitNeedsOverride";
    }
    return "?";
}

const char* commandCheckName(CommandCheck c) {
    switch (c) {
        case CommandCheck::Ok: return "Ok";
        case CommandCheck::NotANumber: return "NotANumber";
        case CommandCheck::BelowElevationLimit: return "BelowElevationLimit";
        case CommandCheck::AboveZenith: return "AboveZenith";
        case CommandCheck::HexpolOutOfRange: return "HexpolOutOfRange";
        case CommandCheck::UnstowInhibited: return "UnstowInhibited";
        case CommandCheck::SupervisorFault: return "SupervisorFault";
    }
    return "?";
}

// The aux encoders resolve 0.46 um: legs fitted to 10 nm (a pose to about 0.002") are exact for every
// check here, and a warm solve from the last tick then takes one Newton step instead of two.
namespace {
kin::FkOptions supervisorFkOptions() {
    kin::FkOptions o;
    o.tolerance_m = 1e-8;
    return o;
}
}  // namespace

Supervisor::Supervisor(const kin::Geometry& g, const Limits& lim, const hal::EncoderScale& aux_scale)
    : m_g(g), m_lim(lim), m_scale{{aux_scale, aux_scale, aux_scale, aux_scale, aux_scale, aux_scale}},
      m_fk(m_g, supervisorFkOptions()) {}

Supervisor::Supervisor(const kin::Geometry& g, const Limits& lim, const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale)
    : m_g(g), m_lim(lim), m_scale(aux_scale), m_fk(m_g, supervisorFkOptions()) {}

void Supervisor::raise(Cause c, int index, double value, double limit) {
    const std::uint32_t bit = causeBit(c);
    if (m_active & bit) return;  // one report per cause and tick (the first index found)
    m_active |= bit;
    if (causeSeverity(c) == Severity::Warning) return;
    if (m_state == State::Recovery && (m_exempt & bit)) return;  // the violation being recovered
    if (m_latched & bit) return;
    m_latched |= bit;
    FaultEntry e;
    e.time_ns = m_now;
    e.cause = c;
    e.index = static_cast<std::int8_t>(index);
    e.value = value;
    e.limit = limit;
    m_log.add(e);
}

Supervisor::Excess Supervisor::hardExcess(const kin::Lengths& L, const kin::MountAngles& m, double uj) const {
    Excess x;
    const double tl = m_lim.leg_tolerance_m, ta = m_lim.angle_tolerance_rad;
    for (int i = 0; i < kin::kJacks; ++i) {
        x.leg = dmax(x.leg, (m_lim.leg_min_m - tl) - L[i]);
        x.leg = dmax(x.leg, L[i] - (m_lim.leg_max_m + tl));
    }
    x.el = dmax(0.0, (m_lim.el_min_rad - ta) - m.el);
    x.hexpol = dmax(0.0, std::fabs(m.hexpol) - (m_lim.hexpol_max_rad + ta));
    x.ujoint = dmax(0.0, uj - (m_lim.ujoint_max_rad + ta));
    return x;
}

Supervisor::Excess Supervisor::softExcess(const kin::Lengths& L, const kin::MountAngles& m, double uj) const {
    Excess x;
    for (int i = 0; i < kin::kJacks; ++i) {
        x.leg = dmax(x.leg, m_lim.leg_min_m - L[i]);
        x.leg = dmax(x.leg, L[i] - m_lim.leg_max_m);
    }
    x.el = dmax(0.0, m_lim.el_soft_rad - m.el);
    x.hexpol = dmax(0.0, std::fabs(m.hexpol) - m_lim.hexpol_soft_rad);
    x.ujoint = dmax(0.0, uj - m_lim.ujoint_soft_rad);
    return x;
}

// The independent position path: aux lengths -> own FK -> limits -> measured speeds. False (and the
// pose and speed history dropped) when a reading or the FK fails.
bool Supervisor::auxPose(const Input& in) {
    if (!readAuxLengths(in) || !solveAuxPose()) {
        m_have_pose = false;
        m_hist_n = 0;
        return false;
    }
    checkAuxLimits();
    checkAuxSpeed(in);
    return true;
}

// The six aux readings into m_L (valid, fresh, inside the encoder's range), then the leg lengths.
bool Supervisor::readAuxLengths(const Input& in) {
    bool ok = true;
    // Stale: older than aux_max_age_s and older than the tick that many nominal ticks back.
    const std::int64_t max_age_ns = static_cast<std::int64_t>(m_lim.aux_max_age_s * 1e9);
    std::int64_t oldest_ok_ns = in.now_ns - max_age_ns;
    const std::uint32_t back = static_cast<std::uint32_t>(m_lim.aux_max_age_s / m_lim.dt_s + 0.5);
    if (back >= 1 && back < m_tick_ns.size() && m_ticks_seen >= back)
        oldest_ok_ns = std::min(oldest_ok_ns, m_tick_ns[(m_ticks_seen - back) % m_tick_ns.size()]);
    m_tick_ns[m_ticks_seen % m_tick_ns.size()] = in.now_ns;
    ++m_ticks_seen;
    for (int i = 0; i < kin::kJacks; ++i) {
        const hal::EncoderReading& r = in.aux[static_cast<std::size_t>(i)];
        if (!r.valid) {
            raise(Cause::AuxInvalid, i, 0.0, 0.0);
            ok = false;
        } else if (r.timestamp_ns < oldest_ok_ns) {
            raise(Cause::AuxInvalid, i, static_cast<double>(in.now_ns - r.timestamp_ns) * 1e-9, m_lim.aux_max_age_s);
            ok = false;
        } else if (r.counts <= m_scale[static_cast<std::size_t>(i)].min_count ||
                   r.counts >= m_scale[static_cast<std::size_t>(i)].max_count) {
            // At (or beyond) the end of the encoder's range the reading is saturated: out of range.
            raise(Cause::AuxInvalid, i, static_cast<double>(r.counts), 0.0);
            ok = false;
        } else {
            m_L[static_cast<std::size_t>(i)] = m_scale[static_cast<std::size_t>(i)].toMetres(r.counts);
        }
    }
    if (!ok) return false;
    for (int i = 0; i < kin::kJacks; ++i) {
        const double L = m_L[static_cast<std::size_t>(i)];
        if (L < m_lim.leg_min_m - m_lim.leg_tolerance_m) raise(Cause::LegLength, i, L, m_lim.leg_min_m);
        else if (L > m_lim.leg_max_m + m_lim.leg_tolerance_m) raise(Cause::LegLength, i, L, m_lim.leg_max_m);
    }
    return true;
}

// The own FK, warm from the last pose (cold when that fails), and what follows from the pose.
bool Supervisor::solveAuxPose() {
    kin::Pose pose;
    kin::FkResult fr;
    fr.status = kin::FkStatus::NoConvergence;
    if (m_have_pose) fr = m_fk.solve(m_L, m_pose, pose, m_aux_warm);
    const bool warm = fr.status == kin::FkStatus::Ok;
    if (!warm) fr = m_fk.solveCold(m_L, pose);
    if (fr.status != kin::FkStatus::Ok) {
        raise(Cause::AuxFk, -1, static_cast<double>(fr.status), 0.0);
        return false;
    }
    // At rest the warm solve returns last tick's pose itself: its legs, u-joint angle and mount
    // angles are last tick's (mountFromPose of the same pose from the Az it gave is that Az again).
    const bool at_rest = warm && pose.t == m_pose.t && pose.R == m_pose.R;
    if (!at_rest) {
        m_lu_at_legs = false;  // the legs change (and the solve may have refactored m_aux_warm.lu)
        m_pose = pose;
        if (warm) m_legs = m_fk.solutionLegs(m_aux_warm);  // inverseKinematics(m_pose), bit for bit
        else kin::inverseKinematics(m_g, m_pose, m_legs);
        m_uj_max = kin::ujointMaxAngle(m_g, m_pose, m_legs);
        kin::mountFromPose(m_g, m_pose, m_have_pose ? m_angles.az : 0.0, m_angles);
    }
    m_have_pose = true;
    return true;
}

// Elevation, hexpol and u-joint limits (hard and soft) of the aux pose.
void Supervisor::checkAuxLimits() {
    const double ta = m_lim.angle_tolerance_rad;
    if (m_angles.el < m_lim.el_min_rad - ta) raise(Cause::Elevation, -1, m_angles.el, m_lim.el_min_rad);
    if (std::fabs(m_angles.hexpol) > m_lim.hexpol_max_rad + ta)
        raise(Cause::Hexpol, -1, m_angles.hexpol, m_lim.hexpol_max_rad);
    if (m_uj_max > m_lim.ujoint_max_rad + ta) raise(Cause::UJoint, -1, m_uj_max, m_lim.ujoint_max_rad);
    if (m_angles.el < m_lim.el_soft_rad || std::fabs(m_angles.hexpol) > m_lim.hexpol_soft_rad ||
        m_uj_max > m_lim.ujoint_soft_rad)
        raise(Cause::SoftLimit, -1, m_angles.el, m_lim.el_soft_rad);
}

void Supervisor::checkAuxSpeed(const Input& in) {
    // Aux speed over a window of ticks (quantisation 0.46 um / 20 ms = 0.02 mm/s).
    const int w = m_lim.speed_window_ticks < 1 ? 1 : (m_lim.speed_window_ticks >= kSpeedRing ? kSpeedRing - 1 : m_lim.speed_window_ticks);
    m_hist[static_cast<std::size_t>(m_hist_head)] = m_L;
    m_hist_t[static_cast<std::size_t>(m_hist_head)] = in.now_ns;  // the tick's time: one stale node must not skew the others
    const int head = m_hist_head;
    m_hist_head = (m_hist_head + 1) % kSpeedRing;
    if (m_hist_n < kSpeedRing) ++m_hist_n;
    m_out.aux_speed_max_mps = 0.0;
    if (m_hist_n > w) {
        const int old = (head - w + kSpeedRing) % kSpeedRing;
        const double dt = static_cast<double>(m_hist_t[static_cast<std::size_t>(head)] - m_hist_t[static_cast<std::size_t>(old)]) * 1e-9;
        if (dt > 0) {
            for (int i = 0; i < kin::kJacks; ++i) {
                const double v = (m_hist[static_cast<std::size_t>(head)][static_cast<std::size_t>(i)] -
                                  m_hist[static_cast<std::size_t>(old)][static_cast<std::size_t>(i)]) / dt;
                m_out.aux_speed_max_mps = dmax(m_out.aux_speed_max_mps, std::fabs(v));
                if (std::fabs(v) > m_lim.speed_meas_max_mps) raise(Cause::SpeedMeasured, i, v, m_lim.speed_meas_max_mps);
            }
        }
    }
}

kin::Pose stopPoseFirstOrder(const kin::Pose& pose, const kin::LegSet& legs, const kin::Lu6& lu,
                             const kin::Lengths& Ls) {
    double dL[kin::kJackCount], tw[kin::kJackCount];
    for (int i = 0; i < kin::kJacks; ++i) dL[i] = Ls[static_cast<std::size_t>(i)] - legs.length[i];
    lu.solve(dL, tw);  // (v, w): dL_i = u_i . (v + w x arm_i), as kin::ForwardKinematics
    kin::Pose p = pose;
    p.t += kin::Vec3(tw[0], tw[1], tw[2]);
    const kin::Vec3 w(tw[3], tw[4], tw[5]);
    const double th = w.norm();
    if (th > 0) p.R = Eigen::AngleAxisd(th, w / th).toRotationMatrix() * pose.R;
    return p;
}

// Stopping point of each jack from `v` (reaction, then constant deceleration) and its pose. First
// order from the aux pose when that lands inside every soft limit by kStopApproxMargin_rad (then the
// full FK's pose is inside them too and every excess the callers compare is the same: zero for the
// angles, the exact Ls for the legs); otherwise, or without this tick's Jacobian, the full FK.
bool Supervisor::predictStop(const kin::Lengths& v, kin::Lengths& Ls, kin::MountAngles& m, double& uj) const {
    for (int i = 0; i < kin::kJacks; ++i) {
        const double s = std::fabs(v[static_cast<std::size_t>(i)]);
        const double d = s * m_lim.reaction_s + s * s / (2.0 * m_lim.stop_decel_mps2);
        Ls[static_cast<std::size_t>(i)] = m_L[static_cast<std::size_t>(i)] + (v[static_cast<std::size_t>(i)] < 0 ? -d : d);
    }
    // Only where it will be trusted: the pose now inside the soft limits and below the zenith band by
    // a degree (the stop moves the angles by at most about 0.3 deg), else straight to the full FK.
    const double pre = 1.0 * kin::kDeg;
    if (m_lu_ok && m_angles.el > m_lim.el_soft_rad + pre && m_angles.el < kStopApproxMaxEl_rad - pre &&
        std::fabs(m_angles.hexpol) < m_lim.hexpol_soft_rad - pre && m_uj_max < m_lim.ujoint_soft_rad - pre) {
        const kin::Pose a = stopPoseFirstOrder(m_pose, m_legs, m_aux_warm.lu, Ls);
        kin::LegSet legs;
        kin::inverseKinematics(m_g, a, legs);
        uj = kin::ujointMaxAngle(m_g, a, legs);
        kin::mountFromPose(m_g, a, m_angles.az, m);
        const double k = kStopApproxMargin_rad;
        if (m.el > m_lim.el_soft_rad + k && m.el < kStopApproxMaxEl_rad &&
            std::fabs(m.hexpol) < m_lim.hexpol_soft_rad - k && uj < m_lim.ujoint_soft_rad - k)
            return true;
    }
    // The full FK from the aux pose: its first Newton step would factor J(m_pose), which m_aux_warm
    // holds this tick (m_lu_ok); a copy, so that a refactor does not replace the supervisor's own.
    kin::Pose p;
    kin::FkWarm w;
    if (m_lu_ok) {
        w.lu = m_aux_warm.lu;
        w.pivot_ratio = m_aux_warm.pivot_ratio;
    }
    if (m_fk.solve(Ls, m_pose, p, w).status != kin::FkStatus::Ok) return false;
    uj = kin::ujointMaxAngle(m_g, p, m_fk.solutionLegs(w));
    kin::mountFromPose(m_g, p, m_angles.az, m);
    return true;
}

// Normal and Warning: leg soft margins (outward speed limited near the ends, all six scaled
// together), then the stopping-distance envelope: a move whose stopping pose lies further beyond
// a hard limit than the pose now is not sent.
void Supervisor::envelope(const Input& in, kin::Lengths& allowed) {
    allowed = in.velocity_cmd_mps;
    double k = 1.0;
    bool moving = false;
    for (int i = 0; i < kin::kJacks; ++i) {
        const double v = allowed[static_cast<std::size_t>(i)];
        const double L = m_L[static_cast<std::size_t>(i)];
        if (v == 0.0) continue;
        moving = true;
        const double d = v < 0 ? L - m_lim.leg_min_m : m_lim.leg_max_m - L;  // distance to the end moved to
        if (d >= m_lim.leg_soft_margin_m) continue;
        const double lim = dmin(m_lim.leg_creep_mps, stoppingSpeed(d, m_lim.reaction_s, m_lim.stop_decel_mps2));
        if (std::fabs(v) > lim) k = dmin(k, lim / std::fabs(v));
    }
    if (!moving) return;
    if (k < 1.0)
        for (double& v : allowed) v *= k;
    kin::Lengths Ls;
    kin::MountAngles m;
    double uj = 0;
    const Excess now = hardExcess(m_L, m_angles, m_uj_max);
    bool ok = predictStop(allowed, Ls, m, uj);
    if (ok) {
        const Excess pred = hardExcess(Ls, m, uj);
        ok = pred.leg <= now.leg + kEps && pred.el <= now.el + kEps && pred.hexpol <= now.hexpol + kEps &&
             pred.ujoint <= now.ujoint + kEps;
    }
    if (!ok) allowed.fill(0.0);
}

// Recovery: at most recovery_speed per jack (all six scaled together), and only moves whose
// stopping pose is no further beyond any soft limit than the pose now.
void Supervisor::recoveryMove(const Input& in, kin::Lengths& allowed) {
    allowed = in.velocity_cmd_mps;
    double vmax = 0;
    for (double v : allowed) vmax = dmax(vmax, std::fabs(v));
    if (vmax == 0.0) return;
    if (vmax > m_lim.recovery_speed_mps)
        for (double& v : allowed) v *= m_lim.recovery_speed_mps / vmax;
    kin::Lengths Ls;
    kin::MountAngles m;
    double uj = 0;
    const Excess now = softExcess(m_L, m_angles, m_uj_max);
    bool ok = predictStop(allowed, Ls, m, uj);
    if (ok) {
        const Excess pred = softExcess(Ls, m, uj);
        ok = pred.leg <= now.leg + kEps && pred.el <= now.el + kEps && pred.hexpol <= now.hexpol + kEps &&
             pred.ujoint <= now.ujoint + kEps;
    }
    // A limit switch being recovered from: only moves that shorten the path back (no further
    // outward on a jack at its end switch).
    if (ok && (m_exempt & causeBit(Cause::LimitSwitch))) {
        for (int i = 0; i < kin::kJacks; ++i) {
            const double v = allowed[static_cast<std::size_t>(i)];
            if ((in.limits.jackLow(i) && v < 0) || (in.limits.jackHigh(i) && v > 0)) ok = false;
        }
    }
    if (!ok) allowed.fill(0.0);
}

void Supervisor::environment(const Input& in) {
    const std::int64_t now = in.now_ns;
    m_wind_sensor_bad = false;
    if (in.weather_fitted) {
        const double w = in.wind_mps;
        if (!in.wind_valid || !finite(w) || w < 0.0 || w > m_lim.wind_max_plausible_mps) {
            m_wind_sensor_bad = true;
            m_wind_calm_since = -1;  // calm cannot be confirmed
            raise(Cause::WindSensor, -1, w, m_lim.wind_max_plausible_mps);
        } else if (w > m_lim.wind_stow_mps) {
            m_wind_hold = true;
            m_wind_calm_since = -1;
        } else if (m_wind_hold) {
            if (w < m_lim.wind_unstow_mps) {
                if (m_wind_calm_since < 0) m_wind_calm_since = now;
                if (static_cast<double>(now - m_wind_calm_since) * 1e-9 >= m_lim.wind_calm_s) m_wind_hold = false;
            } else {
                m_wind_calm_since = -1;
            }
        }
        if (m_wind_hold) raise(Cause::WindHigh, -1, w, m_lim.wind_stow_mps);
    }
    if (in.ambient_fitted) {
        const double t = in.ambient_k;
        if (!in.ambient_valid || !finite(t) || t < 200.0 || t > 350.0) {
            raise(Cause::AmbientSensor, -1, t, 0.0);
        } else if (t < m_lim.ambient_min_k || t > m_lim.ambient_max_k) {
            m_ambient_hold = true;
            m_ambient_ok_since = -1;
        } else if (m_ambient_hold) {
            if (t >= m_lim.ambient_min_k + m_lim.ambient_hysteresis_k && t <= m_lim.ambient_max_k - m_lim.ambient_hysteresis_k) {
                if (m_ambient_ok_since < 0) m_ambient_ok_since = now;
                if (static_cast<double>(now - m_ambient_ok_since) * 1e-9 >= m_lim.ambient_settle_s) m_ambient_hold = false;
            } else {
                m_ambient_ok_since = -1;
            }
        }
        if (m_ambient_hold) raise(Cause::AmbientRange, -1, t, t < m_lim.ambient_min_k ? m_lim.ambient_min_k : m_lim.ambient_max_k);
    }
}

const Output& Supervisor::tick(const Input& in) {
    m_now = in.now_ns;
    m_active = 0;
    m_lu_ok = false;
    m_last_limits = in.limits;
    Output& o = m_out;
    checkInterlocks(in);
    checkDevices(in);
    const bool pose_ok = auxPose(in);  // the independent position path
    checkMainAgainstAux(in, pose_ok, o);
    checkCommands(in);
    checkTarget(in);
    environment(in);
    updateState();
    fillOutputs(in, pose_ok, o);
    return o;
}

// Interlocks first: e-stop and switches (fail safe on a lost I/O node).
void Supervisor::checkInterlocks(const Input& in) {
    if (!in.limits.valid) {
        raise(Cause::LimitIoLost, -1, 0.0, 0.0);
    } else {
        if (in.limits.estop) raise(Cause::EStop, -1, 1.0, 0.0);
        for (int j = 0; j < hal::kUJointCount; ++j)
            if (in.limits.ujoint(j)) raise(Cause::LimitSwitch, j, static_cast<double>(in.limits.ujoint_mask), 0.0);
        for (int i = 0; i < kin::kJacks; ++i) {
            if (in.limits.jackLow(i)) raise(Cause::LimitSwitch, hal::jackLowSwitch(i), static_cast<double>(in.limits.jack_low_mask), 0.0);
            if (in.limits.jackHigh(i)) raise(Cause::LimitSwitch, hal::jackHighSwitch(i), static_cast<double>(in.limits.jack_high_mask), 0.0);
        }
        // In Recovery the switches open at the reset are exempt; any other one is a new fault.
        if (m_state == State::Recovery && (m_active & causeBit(Cause::LimitSwitch))) {
            const bool subset = (in.limits.ujoint_mask & ~m_exempt_ujoint) == 0 &&
                                (in.limits.jack_low_mask & ~m_exempt_low) == 0 &&
                                (in.limits.jack_high_mask & ~m_exempt_high) == 0;
            if (!subset && !(m_latched & causeBit(Cause::LimitSwitch))) {
                m_exempt &= ~causeBit(Cause::LimitSwitch);
                m_active &= ~causeBit(Cause::LimitSwitch);
                raise(Cause::LimitSwitch, -1, static_cast<double>(in.limits.ujoint_mask), 0.0);
            }
        }
    }
}

// Drives, watchdog, bus.
void Supervisor::checkDevices(const Input& in) {
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::uint16_t code = in.drive_fault[static_cast<std::size_t>(i)];
        if (in.drive_state[static_cast<std::size_t>(i)] == hal::DriveState::Fault || code != hal::drive_fault::kNone)
            raise(Cause::DriveFault, i, static_cast<double>(code), 0.0);
    }
    if (in.servo_consecutive_overruns >= m_lim.overrun_max)
        raise(Cause::Watchdog, -1, static_cast<double>(in.servo_consecutive_overruns), static_cast<double>(m_lim.overrun_max));
    for (int n = 0; n < kMaxNodes; ++n) {
        const std::int32_t hb = in.heartbeat_age_ms[static_cast<std::size_t>(n)];
        const std::int32_t pdo = in.pdo_age_ms[static_cast<std::size_t>(n)];
        if (hb != kNodeNotMonitored && (hb < 0 || hb > m_lim.heartbeat_timeout_ms))
            raise(Cause::Heartbeat, n, static_cast<double>(hb), static_cast<double>(m_lim.heartbeat_timeout_ms));
        if (pdo != kNodeNotMonitored && (pdo < 0 || pdo > m_lim.pdo_timeout_ms))
            raise(Cause::PdoTimeout, n, static_cast<double>(pdo), static_cast<double>(m_lim.pdo_timeout_ms));
        if (in.emcy_code[static_cast<std::size_t>(n)] != 0)
            raise(Cause::Emcy, n, static_cast<double>(in.emcy_code[static_cast<std::size_t>(n)]), 0.0);
    }
    // The HPC: silent (state PDO older than its timeout, heartbeat lost) or not clear.
    if (in.hpc_age_ms != kNodeNotMonitored &&
        (in.hpc_age_ms < 0 || in.hpc_age_ms > m_lim.hpc_timeout_ms || !in.hpc_clear))
        raise(Cause::Hpc, -1, static_cast<double>(in.hpc_age_ms), static_cast<double>(m_lim.hpc_timeout_ms));
}

// Main encoders (as the servo reports them) against the aux path.
void Supervisor::checkMainAgainstAux(const Input& in, bool pose_ok, Output& o) {
    o.main_aux_max_m = 0.0;
    o.main_aux_pointing_rad = 0.0;
    bool main_ok = in.main_valid;
    for (double L : in.main_m) main_ok = main_ok && finite(L);
    if (!main_ok) {
        raise(Cause::MainInvalid, -1, 0.0, 0.0);
    } else if (pose_ok) {
        double dL[kin::kJackCount];
        for (int i = 0; i < kin::kJacks; ++i) {
            const double d = in.main_m[static_cast<std::size_t>(i)] - m_L[static_cast<std::size_t>(i)];
            dL[i] = d;
            o.main_aux_max_m = dmax(o.main_aux_max_m, std::fabs(d));
            if (std::fabs(d) > m_lim.main_aux_jack_max_m) raise(Cause::MainAuxJack, i, d, m_lim.main_aux_jack_max_m);
        }
        // Pointing: the small twist that maps aux lengths to main lengths; its rotation across
        // the pointing axis is the pointing disagreement.
        kin::FkWarm& aw = m_aux_warm;
        // At rest m_legs are last tick's bits, and so would be their factors: kept (m_lu_at_legs).
        if (!m_lu_at_legs) aw.pivot_ratio = aw.lu.factor(m_legs.unit.data(), m_legs.arm.data());
        m_lu_at_legs = true;
        m_lu_ok = aw.pivot_ratio > 0.0;  // 0: exactly singular
        double tw[kin::kJackCount];
        aw.lu.solve(dL, tw);
        const kin::Vec3 w(tw[3], tw[4], tw[5]);
        const kin::Vec3 p = kin::pointingVector(m_g, m_pose);
        const double perp = (w - w.dot(p) * p).norm();
        o.main_aux_pointing_rad = m_lu_ok && finite(perp) ? perp : 1.0;
        if (!(o.main_aux_pointing_rad <= m_lim.main_aux_pointing_max_rad))
            raise(Cause::MainAuxPointing, -1, o.main_aux_pointing_rad, m_lim.main_aux_pointing_max_rad);
    }
}

// Commanded velocities: speed and acceleration (only increases of speed; stops are fine).
void Supervisor::checkCommands(const Input& in) {
    for (int i = 0; i < kin::kJacks; ++i) {
        const double v = in.velocity_cmd_mps[static_cast<std::size_t>(i)];
        const double prev = m_prev_cmd[static_cast<std::size_t>(i)];
        if (!finite(v) || std::fabs(v) > m_lim.speed_cmd_max_mps) {
            raise(Cause::SpeedCommand, i, v, m_lim.speed_cmd_max_mps);
            continue;
        }
        const double inc = (v * prev > 0) ? std::fabs(v) - std::fabs(prev) : std::fabs(v);
        if (inc > m_lim.accel_cmd_max_mps2 * m_lim.dt_s)
            raise(Cause::AccelCommand, i, inc / m_lim.dt_s, m_lim.accel_cmd_max_mps2);
    }
    for (int i = 0; i < kin::kJacks; ++i) {
        const double v = in.velocity_cmd_mps[static_cast<std::size_t>(i)];
        m_prev_cmd[static_cast<std::size_t>(i)] = finite(v) ? v : 0.0;
    }
}

// The commanded target against the workspace.
void Supervisor::checkTarget(const Input& in) {
    if (in.has_target) {
        const kin::MountAngles& t = in.target;
        const double ta = m_lim.angle_tolerance_rad;
        if (!finite(t.az) || !finite(t.el) || !finite(t.hexpol))
            raise(Cause::TargetOutside, -1, 0.0, 0.0);
        else if (t.el < m_lim.el_min_rad - ta)
            raise(Cause::TargetOutside, -1, t.el, m_lim.el_min_rad);
        else if (t.el > kin::kPi / 2 + ta)
            raise(Cause::TargetOutside, -1, t.el, kin::kPi / 2);
        else if (std::fabs(t.hexpol) > m_lim.hexpol_max_rad + ta)
            raise(Cause::TargetOutside, -1, t.hexpol, m_lim.hexpol_max_rad);
    }
}

// What the monitor acts on: state, causes, the aux path's figures, the stow and quick-stop requests,
// the veto or the allowed speeds.
void Supervisor::fillOutputs(const Input& in, bool pose_ok, Output& o) {
    o.state = m_state;
    o.active = m_active;
    o.latched = m_latched;
    o.first_cause = m_log.firstCause();
    o.log_size = m_log.size();
    o.aux_pose_valid = pose_ok;
    o.aux_angles = m_angles;
    o.aux_m = m_L;
    o.ujoint_max_rad = m_uj_max;
    o.stow_request = m_wind_hold || m_ambient_hold;
    o.unstow_inhibit = o.stow_request || m_wind_sensor_bad;
    o.quick_stop = false;
    for (int c = 1; c < kCauseCount; ++c) {
        const Severity s = causeSeverity(static_cast<Cause>(c));
        if ((m_latched & (1u << c)) && (s == Severity::Trip || s == Severity::EStop)) o.quick_stop = true;
    }
    if (m_state == State::Fault || m_state == State::EStop || !pose_ok) {
        o.veto = true;
        o.allowed_mps.fill(0.0);
    } else {
        o.veto = false;
        if (m_state == State::Recovery) recoveryMove(in, o.allowed_mps);
        else envelope(in, o.allowed_mps);
    }
    o.restricted = false;
    for (int i = 0; i < kin::kJacks; ++i)
        if (o.allowed_mps[static_cast<std::size_t>(i)] != in.velocity_cmd_mps[static_cast<std::size_t>(i)]) o.restricted = true;
}

void Supervisor::updateState() {
    const std::uint32_t warn_mask = causeBit(Cause::SoftLimit) | causeBit(Cause::WindHigh) | causeBit(Cause::WindSensor) |
                                    causeBit(Cause::AmbientRange) | causeBit(Cause::AmbientSensor);
    if (m_latched & causeBit(Cause::EStop)) {
        m_state = State::EStop;
    } else if (m_latched) {
        m_state = State::Fault;
    } else if (m_state == State::Recovery) {
        // Done when every recovered violation has cleared and the pose is inside the soft limits.
        const bool inside = m_have_pose && !softExcess(m_L, m_angles, m_uj_max).any() &&
                            (m_active & m_exempt) == 0;
        if (inside) {
            m_exempt = 0;
            m_state = (m_active & warn_mask) ? State::Warning : State::Normal;
        }
    } else {
        m_state = (m_active & warn_mask) ? State::Warning : State::Normal;
    }
}

ResetResult Supervisor::reset(std::int64_t now_ns, bool limit_override) {
    m_refusal = Cause::None;
    if (m_latched == 0) return ResetResult::NothingToReset;
    if (m_active & causeBit(Cause::EStop)) {
        m_refusal = Cause::EStop;
        return ResetResult::EStopPressed;
    }
    const std::uint32_t persist = m_latched & m_active;
    const std::uint32_t other = persist & ~kPositionMask;
    if (other) {
        for (int c = 1; c < kCauseCount; ++c)
            if (other & (1u << c)) {
                m_refusal = static_cast<Cause>(c);
                break;
            }
        return ResetResult::CausePersists;
    }
    if ((persist & causeBit(Cause::LimitSwitch)) && !limit_override) {
        m_refusal = Cause::LimitSwitch;
        return ResetResult::LimitNeedsOverride;
    }
    (void)now_ns;
    m_latched = 0;
    m_log.clear();
    m_exempt = persist;
    const hal::LimitSnapshot& ls = m_last_limits;
    m_exempt_ujoint = ls.ujoint_mask;
    m_exempt_low = ls.jack_low_mask;
    m_exempt_high = ls.jack_high_mask;
    const bool outside = !m_have_pose || softExcess(m_L, m_angles, m_uj_max).any();
    m_state = (persist != 0 || outside) ? State::Recovery : State::Normal;
    m_out.state = m_state;
    m_out.latched = 0;
    m_out.first_cause = Cause::None;
    m_out.log_size = 0;
    return ResetResult::Accepted;
}

CommandCheck Supervisor::checkCommand(const kin::MountAngles& t) const {
    if (!finite(t.az) || !finite(t.el) || !finite(t.hexpol)) return CommandCheck::NotANumber;
    if (t.el < m_lim.el_min_rad) return CommandCheck::BelowElevationLimit;
    if (t.el > kin::kPi / 2) return CommandCheck::AboveZenith;
    if (std::fabs(t.hexpol) > m_lim.hexpol_max_rad) return CommandCheck::HexpolOutOfRange;
    if (m_state == State::Fault || m_state == State::EStop) return CommandCheck::SupervisorFault;
    if (m_out.unstow_inhibit) return CommandCheck::UnstowInhibited;
    return CommandCheck::Ok;
}

}  // namespace safety
