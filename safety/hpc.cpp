#include "safety/hpc.hpp"

#include <cmath>
#include "kinematics/mount.hpp"

namespace safety {

namespace {
using namespace hpc_bus;

std::uint16_t u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t u32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::int64_t ns(double s) { return static_cast<std::int64_t>(s * 1e9 + 0.5); }
// Fresh: heard, and no older than max_age (s).
bool fresh(std::int64_t t, std::int64_t now, double max_age_s) { return t >= 0 && now - t <= ns(max_age_s); }
double ageS(std::int64_t t, std::int64_t now) { return t < 0 ? -1.0 : static_cast<double>(now - t) * 1e-9; }
// The jack whose node id `base + node[i]` is cob, or -1.
int jackOf(std::uint32_t cob, std::uint32_t base, const std::array<std::uint8_t, kin::kJackCount>& node) {
    for (std::size_t i = 0; i < kin::kJackCount; ++i)
        if (cob == base + node[i]) return static_cast<int>(i);
    return -1;
}

kin::FkOptions hpcFkOptions() {
    kin::FkOptions o;
    o.tolerance_m = 1e-8;  // 10 nm of leg: the aux encoders resolve 0.46 um
    return o;
}
}  // namespace

const char* hpcStateName(HpcState s) {
    switch (s) {
        case HpcState::Waiting: return "waiting";
        case HpcState::Clear: return "clear";
        case HpcState::Tripped: return "tripped";
        case HpcState::Recovery: return "recovery";
    }
    return "?";
}

const char* hpcCauseName(HpcCause c) {
    switch (c) {
        case HpcCause::None: return "none";
        case HpcCause::AcuHeartbeat: return "AcuHeartbeat";
        case HpcCause::AcuSync: return "AcuSync";
        case HpcCause::AcuPdo: return "AcuPdo";
        case HpcCause::AuxStale: return "AuxStale";
        case HpcCause::IoStale: return "IoStale";
        case HpcCause::DriveStale: return "DriveStale";
        case HpcCause::EStop: return "EStop";
        case HpcCause::LimitSwitch: return "LimitSwitch";
        case HpcCause::LegLength: return "LegLength";
        case HpcCause::UJoint: return "UJoint";
        case HpcCause::Elevation: return "Elevation";
        case HpcCause::Hexpol: return "Hexpol";
        case HpcCause::JackSpeed: return "JackSpeed";
        case HpcCause::PlatformSpeed: return "PlatformSpeed";
        case HpcCause::Lateral: return "Lateral";
        case HpcCause::CommandSpeed: return "CommandSpeed";
        case HpcCause::MainAux: return "MainAux";
        case HpcCause::StopEnvelope: return "StopEnvelope";
        case HpcCause::AuxFk: return "AuxFk";
        case HpcCause::Count: break;
    }
    return "?";
}

bool hpcCauseIsPosition(HpcCause c) {
    return c == HpcCause::LimitSwitch || c == HpcCause::LegLength || c == HpcCause::UJoint ||
           c == HpcCause::Elevation || c == HpcCause::Hexpol || c == HpcCause::Lateral;
}

hal::CanFrame encodeHpcState(const HpcStatePdo& s) {
    hal::CanFrame f;
    f.id = kCobState;
    f.dlc = 8;
    f.data[0] = static_cast<std::uint8_t>(s.state);
    f.data[1] = static_cast<std::uint8_t>(s.first_cause);
    f.data[2] = static_cast<std::uint8_t>(s.index);
    f.data[3] = static_cast<std::uint8_t>((s.sto_released ? 1u : 0u) | (s.resettable ? 2u : 0u) |
                                          (s.acu_seen ? 4u : 0u) | (s.reset_refused ? 8u : 0u));
    std::int16_t el = -32768;
    if (std::isfinite(s.el_rad) && std::fabs(s.el_rad / kin::kDeg) < 300.0)
        el = static_cast<std::int16_t>(std::lround(s.el_rad / kin::kDeg * 100.0));
    const std::uint16_t e = static_cast<std::uint16_t>(el);
    f.data[4] = static_cast<std::uint8_t>(e);
    f.data[5] = static_cast<std::uint8_t>(e >> 8);
    f.data[6] = static_cast<std::uint8_t>(s.counter);
    f.data[7] = static_cast<std::uint8_t>(s.counter >> 8);
    return f;
}

bool decodeHpcState(const hal::CanFrame& f, HpcStatePdo& s) {
    if (f.isExt() || f.isRtr() || f.isError() || f.cobId() != kCobState || f.dlc != 8) return false;
    if (f.data[0] > static_cast<std::uint8_t>(HpcState::Recovery)) return false;
    if (f.data[1] >= static_cast<std::uint8_t>(HpcCause::Count)) return false;
    s.state = static_cast<HpcState>(f.data[0]);
    s.first_cause = static_cast<HpcCause>(f.data[1]);
    s.index = static_cast<std::int8_t>(f.data[2]);
    s.sto_released = (f.data[3] & 1u) != 0;
    s.resettable = (f.data[3] & 2u) != 0;
    s.acu_seen = (f.data[3] & 4u) != 0;
    s.reset_refused = (f.data[3] & 8u) != 0;
    const std::int16_t el = static_cast<std::int16_t>(u16(&f.data[4]));
    s.el_rad = el == -32768 ? std::nan("") : el * 0.01 * kin::kDeg;
    s.counter = u16(&f.data[6]);
    return true;
}

hal::CanFrame hpcResetRequest(bool limit_override) {
    hal::CanFrame f;
    f.id = kCobReset;
    f.dlc = 3;
    f.data[0] = kResetKey0;
    f.data[1] = kResetKey1;
    f.data[2] = limit_override ? 1 : 0;
    return f;
}

Hpc::Hpc(const kin::Geometry& g, const HpcLimits& lim, const HpcScales& sc, const HpcNodes& nodes)
    : m_g(g), m_lim(lim), m_sc(sc), m_nodes(nodes), m_fk(m_g, hpcFkOptions()) {
    m_aux_t.fill(-1);
    m_main_t.fill(-1);
    m_cmd_t.fill(-1);
    m_sync_t.fill(-1);
}

void Hpc::onFrame(int bus, const hal::CanFrame& f, std::int64_t now_ns) {
    if (f.isExt() || f.isRtr() || f.isError()) return;
    const std::uint32_t cob = f.cobId();
    if (cob == kCobSync) {
        if (f.dlc == 0 && bus >= 0 && bus < 2) m_sync_t[static_cast<std::size_t>(bus)] = now_ns;
        return;
    }
    if (cob == 0x700u + kAcuNode) {
        if (f.dlc == 1) m_acu_hb_t = now_ns;
        return;
    }
    if (cob == kCobReset) {
        if (f.dlc == 3 && f.data[0] == kResetKey0 && f.data[1] == kResetKey1) {
            m_reset_pending = true;
            m_reset_override = (f.data[2] & 1u) != 0;
        }
        return;
    }
    if (bus == kBusSafety) {
        if (const int j = jackOf(cob, 0x180u, m_nodes.aux); j >= 0) {
            const std::size_t i = static_cast<std::size_t>(j);
            m_aux_bad[i] = f.dlc != 4;
            if (f.dlc == 4) {
                m_aux_counts[i] = u32(f.data.data());
                m_aux_t[i] = now_ns;
            }
        } else if (cob == 0x180u + m_nodes.io) {
            m_io_bad = f.dlc != 4;
            if (f.dlc == 4) {
                for (std::size_t b = 0; b < 4; ++b) m_io[b] = f.data[b];
                m_io_t = now_ns;
            }
        }
    } else if (bus == kBusDrives) {
        const int tx = f.dlc == 7 ? jackOf(cob, 0x180u, m_nodes.drive) : -1;
        const int rx = f.dlc == 7 && tx < 0 ? jackOf(cob, 0x200u, m_nodes.drive) : -1;
        if (tx >= 0) {
            const std::size_t i = static_cast<std::size_t>(tx);
            m_main_counts[i] = static_cast<std::int32_t>(u32(&f.data[2]));
            m_main_t[i] = now_ns;
        } else if (rx >= 0) {
            const std::size_t i = static_cast<std::size_t>(rx);
            m_cmd_counts[i] = static_cast<std::int32_t>(u32(&f.data[2]));
            m_cmd_t[i] = now_ns;
        }
    }
}

void Hpc::raise(HpcCause c, int index, double value, double limit) {
    const std::uint32_t bit = hpcCauseBit(c);
    if (m_present & bit) return;  // the first index found this cycle
    m_present |= bit;
    if (m_state == HpcState::Waiting && !hpcCauseIsPosition(c) && c != HpcCause::EStop && c != HpcCause::AuxFk)
        return;  // not every input heard yet: only what the mount itself says trips
    if (m_state == HpcState::Recovery && (m_rec_exempt & bit)) return;
    if (m_latched & bit) return;
    m_latched |= bit;
    if (m_trip_count++ == 0) {
        m_first.time_ns = m_now;
        m_first.cause = c;
        m_first.index = static_cast<std::int8_t>(index);
        m_first.value = value;
        m_first.limit = limit;
    }
}

// The ACU's heartbeat and cycle, the nodes' PDOs. True when every input needed for a pose is fresh.
bool Hpc::checkLinks(std::int64_t now) {
    const HpcLimits& l = m_lim;
    bool ok = true;
    if (!fresh(m_acu_hb_t, now, l.acu_heartbeat_timeout_s)) {
        raise(HpcCause::AcuHeartbeat, -1, ageS(m_acu_hb_t, now), l.acu_heartbeat_timeout_s);
        ok = false;
    }
    for (int b = 0; b < 2; ++b) {
        const std::int64_t t = m_sync_t[static_cast<std::size_t>(b)];
        if (t >= 0 && !fresh(t, now, l.sync_max_age_s)) raise(HpcCause::AcuSync, b, ageS(t, now), l.sync_max_age_s);
    }
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::int64_t t = m_cmd_t[static_cast<std::size_t>(i)];
        if (t >= 0 && !fresh(t, now, l.rpdo_max_age_s)) {
            raise(HpcCause::AcuPdo, i, ageS(t, now), l.rpdo_max_age_s);
            break;
        }
    }
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::int64_t t = m_main_t[static_cast<std::size_t>(i)];
        if (!fresh(t, now, l.drive_max_age_s)) {
            raise(HpcCause::DriveStale, i, ageS(t, now), l.drive_max_age_s);
            ok = false;
            break;
        }
    }
    if (m_io_bad || !fresh(m_io_t, now, l.io_max_age_s)) {
        raise(HpcCause::IoStale, -1, ageS(m_io_t, now), l.io_max_age_s);
        ok = false;
    }
    return ok;
}

bool Hpc::readAux(std::int64_t now) {
    bool ok = true;
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const std::int64_t c = m_aux_counts[k];
        if (m_aux_bad[k] || !fresh(m_aux_t[k], now, m_lim.aux_max_age_s) || c <= m_sc.aux[k].min_count ||
            c >= m_sc.aux[k].max_count) {
            raise(HpcCause::AuxStale, i, ageS(m_aux_t[k], now), m_lim.aux_max_age_s);
            ok = false;
        } else {
            m_L[k] = m_sc.aux[k].toMetres(c);
        }
    }
    return ok;
}

bool Hpc::solvePose() {
    kin::Pose pose;
    kin::FkResult fr;
    fr.status = kin::FkStatus::NoConvergence;
    if (m_have_pose) fr = m_fk.solve(m_L, m_pose, pose, m_warm);
    if (fr.status != kin::FkStatus::Ok) fr = m_fk.solveCold(m_L, pose);
    if (fr.status != kin::FkStatus::Ok) {
        raise(HpcCause::AuxFk, -1, static_cast<double>(fr.status), 0.0);
        m_have_pose = false;
        return false;
    }
    const double prev_az = m_have_pose ? m_angles.az : 0.0;
    m_pose = pose;
    kin::inverseKinematics(m_g, m_pose, m_legs);
    m_uj_max = kin::ujointMaxAngle(m_g, m_pose, m_legs);
    (void)kin::mountFromPose(m_g, m_pose, prev_az, m_angles);  // Zenith keeps prev_az: still a pose
    // The rotation point's move across the pointing axis (a mount only rotates about it and moves
    // along the axis: stow).
    const kin::Vec3 p = kin::pointingVector(m_g, m_pose);
    const kin::Vec3 lat = m_pose.t - p * p.dot(m_pose.t);
    m_lateral_m = lat.norm();
    m_have_pose = true;
    return true;
}

Hpc::Excess Hpc::excessOf(const kin::Lengths& L, const kin::MountAngles& m, double uj) const {
    Excess e;
    for (double x : L) {
        e.leg = std::fmax(e.leg, m_lim.leg_min_m - m_lim.leg_tolerance_m - x);
        e.leg = std::fmax(e.leg, x - m_lim.leg_max_m - m_lim.leg_tolerance_m);
    }
    const double ta = m_lim.angle_tolerance_rad;
    e.el = std::fmax(0.0, m_lim.el_min_rad - ta - m.el);
    e.hexpol = std::fmax(0.0, std::fabs(m.hexpol) - m_lim.hexpol_max_rad - ta);
    e.ujoint = std::fmax(0.0, uj - m_lim.ujoint_max_rad - ta);
    return e;
}

void Hpc::checkPose() {
    const HpcLimits& l = m_lim;
    for (int i = 0; i < kin::kJacks; ++i) {
        const double x = m_L[static_cast<std::size_t>(i)];
        if (x < l.leg_min_m - l.leg_tolerance_m) { raise(HpcCause::LegLength, i, x, l.leg_min_m); break; }
        if (x > l.leg_max_m + l.leg_tolerance_m) { raise(HpcCause::LegLength, i, x, l.leg_max_m); break; }
    }
    const double ta = l.angle_tolerance_rad;
    if (m_uj_max > l.ujoint_max_rad + ta) raise(HpcCause::UJoint, -1, m_uj_max, l.ujoint_max_rad);
    if (m_angles.el < l.el_min_rad - ta) raise(HpcCause::Elevation, -1, m_angles.el, l.el_min_rad);
    if (std::fabs(m_angles.hexpol) > l.hexpol_max_rad + ta) raise(HpcCause::Hexpol, -1, m_angles.hexpol, l.hexpol_max_rad);
    if (m_lateral_m > l.lateral_max_m) raise(HpcCause::Lateral, -1, m_lateral_m, l.lateral_max_m);
    if (m_state == HpcState::Recovery) {
        // The excess present at the reset may shrink, never grow (the exempt causes above).
        const Excess e = excessOf(m_L, m_angles, m_uj_max);
        if (e.leg > m_rec.leg + l.recovery_slack_m) raise(HpcCause::LegLength, -1, e.leg, m_rec.leg);
        if (e.el > m_rec.el + l.recovery_slack_rad) raise(HpcCause::Elevation, -1, e.el, m_rec.el);
        if (e.hexpol > m_rec.hexpol + l.recovery_slack_rad) raise(HpcCause::Hexpol, -1, e.hexpol, m_rec.hexpol);
        if (e.ujoint > m_rec.ujoint + l.recovery_slack_rad) raise(HpcCause::UJoint, -1, e.ujoint, m_rec.ujoint);
    }
}

// Jack speeds and the platform's rotation rate over the window (the lengths and rotations of the
// last cycles with a pose).
void Hpc::checkSpeeds(std::int64_t now) {
    const int w = m_lim.speed_window;
    m_hist_head = (m_hist_head + 1) % kRing;
    m_hist_L[static_cast<std::size_t>(m_hist_head)] = m_L;
    m_hist_R[static_cast<std::size_t>(m_hist_head)] = m_pose.R;
    m_hist_t[static_cast<std::size_t>(m_hist_head)] = now;
    if (m_hist_n < kRing) ++m_hist_n;
    m_speed.fill(0.0);
    m_jack_speed_max = 0.0;
    m_platform_speed = 0.0;
    if (w < 1 || w >= kRing || m_hist_n <= w) return;
    const std::size_t old = static_cast<std::size_t>((m_hist_head - w + kRing) % kRing);
    const double dt = static_cast<double>(now - m_hist_t[old]) * 1e-9;
    if (!(dt > 0.0)) return;
    int worst = -1;
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        m_speed[k] = (m_L[k] - m_hist_L[old][k]) / dt;
        if (std::fabs(m_speed[k]) > m_jack_speed_max) { m_jack_speed_max = std::fabs(m_speed[k]); worst = i; }
    }
    if (m_jack_speed_max > m_lim.jack_speed_max_mps) raise(HpcCause::JackSpeed, worst, m_jack_speed_max, m_lim.jack_speed_max_mps);
    // Rotation angle of R_old^T R: acos((trace - 1) / 2).
    const double tr = (m_hist_R[old].transpose() * m_pose.R).trace();
    const double c = std::fmin(1.0, std::fmax(-1.0, 0.5 * (tr - 1.0)));
    m_platform_speed = std::acos(c) / dt;
    if (m_platform_speed > m_lim.platform_speed_max_rad_s)
        raise(HpcCause::PlatformSpeed, -1, m_platform_speed, m_lim.platform_speed_max_rad_s);
}

void Hpc::checkMainAux() {
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const double d = std::fabs(m_sc.main[k].toMetres(m_main_counts[k]) - m_L[k]);
        if (d > m_lim.main_aux_max_m) { raise(HpcCause::MainAux, i, d, m_lim.main_aux_max_m); break; }
    }
}

// The velocities the ACU commands (its RPDOs), whatever its own supervisor made of them.
void Hpc::checkCommands() {
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        if (m_cmd_t[k] < 0) continue;
        const double v = std::fabs(static_cast<double>(m_cmd_counts[k]) * m_sc.main[k].metres_per_count);
        if (v > m_lim.command_speed_max_mps) { raise(HpcCause::CommandSpeed, i, v, m_lim.command_speed_max_mps); break; }
    }
}

// The I/O node's inputs (normally closed, 1 = loop closed; docs/can.md): byte 0 u-joints 0-7, byte 1
// bits 0-3 u-joints 8-11, byte 2 bits 0-5 retracted ends, byte 3 bits 0-5 extended ends, bit 7 e-stop.
void Hpc::checkSwitches() {
    if (!(m_io[3] & 0x80u)) raise(HpcCause::EStop, -1, 1.0, 0.0);
    const std::uint8_t used[4] = {0xFF, 0x0F, 0x3F, 0x3F};
    for (int b = 0; b < 4; ++b) {
        std::uint8_t open = static_cast<std::uint8_t>(~m_io[static_cast<std::size_t>(b)] & used[b]);
        if (m_state == HpcState::Recovery) open = static_cast<std::uint8_t>(open & ~m_rec_io[static_cast<std::size_t>(b)]);
        if (!open) continue;
        int bit = 0;
        while (!((open >> bit) & 1u)) ++bit;
        const int index = b == 0 ? bit : b == 1 ? 8 + bit : b == 2 ? 12 + bit : 18 + bit;
        raise(HpcCause::LimitSwitch, index, static_cast<double>(open), 0.0);
        return;
    }
}

// Where the jacks would stop if STO dropped now (reaction, then the brake), through the FK: a stop
// that would end further beyond a hard limit than the pose now trips now.
void Hpc::checkStop() {
    kin::Lengths Ls = m_L;
    bool moving = false;
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const double v = m_speed[k];
        if (v == 0.0) continue;
        moving = true;
        Ls[k] += v * m_lim.stop_reaction_s + v * std::fabs(v) / (2.0 * m_lim.stop_decel_mps2);
    }
    if (!moving) return;
    kin::Pose ps;
    const kin::FkResult fr = m_fk.solve(Ls, m_pose, ps);
    if (fr.status != kin::FkStatus::Ok) return;  // no pose for the stop lengths: the legs' check says it
    kin::LegSet legs;
    kin::inverseKinematics(m_g, ps, legs);
    kin::MountAngles ms;
    (void)kin::mountFromPose(m_g, ps, m_angles.az, ms);  // Zenith keeps the Az: still the stop pose
    const Excess now = excessOf(m_L, m_angles, m_uj_max);
    const Excess st = excessOf(Ls, ms, kin::ujointMaxAngle(m_g, ps, legs));
    const double eps_m = 1e-9, eps_rad = 1e-9;
    if (st.leg > now.leg + eps_m) raise(HpcCause::StopEnvelope, 0, st.leg, now.leg);
    else if (st.el > now.el + eps_rad) raise(HpcCause::StopEnvelope, 1, ms.el, m_lim.el_min_rad);
    else if (st.hexpol > now.hexpol + eps_rad) raise(HpcCause::StopEnvelope, 2, ms.hexpol, m_lim.hexpol_max_rad);
    else if (st.ujoint > now.ujoint + eps_rad) raise(HpcCause::StopEnvelope, 3, st.ujoint, now.ujoint);
}

// A reset request of the last cycle, judged on this cycle's conditions.
void Hpc::handleReset() {
    if (!m_reset_pending) return;
    m_reset_pending = false;
    if (m_state != HpcState::Tripped && m_state != HpcState::Recovery) return;  // nothing latched
    std::uint32_t non_position = 0, position = 0;
    for (int c = 1; c < kHpcCauseCount; ++c) {
        const std::uint32_t bit = 1u << c;
        if (!(m_present & bit)) continue;
        if (hpcCauseIsPosition(static_cast<HpcCause>(c))) position |= bit;
        else non_position |= bit;
    }
    if (non_position || (position && !m_reset_override)) {
        m_reset_refused = true;
        return;
    }
    m_reset_refused = false;
    m_latched = 0;
    m_trip_count = 0;
    m_first = Trip();
    m_nmt_due = false;
    if (position) {
        m_state = HpcState::Recovery;
        m_rec_exempt = position;
        m_rec = excessOf(m_L, m_angles, m_uj_max);
        for (std::size_t b = 0; b < 4; ++b) m_rec_io[b] = static_cast<std::uint8_t>(~m_io[b]);
    } else {
        m_state = HpcState::Clear;
        m_rec_exempt = 0;
    }
}

void Hpc::updateState(bool inputs_fresh) {
    if (m_latched) {
        if (m_state != HpcState::Tripped) {
            m_state = HpcState::Tripped;
            m_nmt_due = true;
            m_nmt_next = m_now;
            m_nmt_sends = 0;
        }
        return;
    }
    if (m_state == HpcState::Waiting && inputs_fresh && m_present == 0) m_state = HpcState::Clear;
    if (m_state == HpcState::Recovery && m_present == 0) {  // back inside: the exemption ends
        m_state = HpcState::Clear;
        m_rec_exempt = 0;
    }
}

void Hpc::push(int bus, const hal::CanFrame& f) {
    if (m_out.tx_count >= kMaxTx) return;  // kMaxTx covers every frame of one cycle (emit)
    m_out.tx[static_cast<std::size_t>(m_out.tx_count++)] = TxFrame{bus, f};
}

// The frames of this cycle: the STO output (every cycle: the I/O node's watchdog drops it when they
// stop), the state PDO, the heartbeat every 50 ms; tripped: NMT Stop to the drives (can0 has only
// drives as NMT slaves) at once and every 50 ms while a drive still sends PDOs, for nmt_window_s.
void Hpc::emit(std::int64_t now) {
    Output& o = m_out;
    o.sto_released = m_state == HpcState::Clear || m_state == HpcState::Recovery;
    hal::CanFrame sto;
    sto.id = 0x200u + m_nodes.io;
    sto.dlc = 1;
    sto.data[0] = o.sto_released ? kStoRelease : 0;
    push(kBusSafety, sto);
    o.nmt_stop_sent = false;
    if (m_state == HpcState::Tripped && m_nmt_due && now >= m_nmt_next) {
        // The first at once, then again while a drive still sends PDOs after the last one.
        bool drive_alive = m_nmt_sends == 0;
        if (m_nmt_sends == 0) m_nmt_first = now;
        for (std::int64_t t : m_main_t)
            if (t > m_nmt_last) drive_alive = true;
        if (drive_alive && now - m_nmt_first <= ns(m_lim.nmt_window_s)) {
            hal::CanFrame nmt;
            nmt.id = kCobNmt;
            nmt.dlc = 2;
            nmt.data[0] = kNmtStop;
            nmt.data[1] = 0;
            push(kBusDrives, nmt);
            o.nmt_stop_sent = true;
            ++m_nmt_sends;
            m_nmt_last = now;
        }
        m_nmt_next = now + ns(m_lim.nmt_repeat_s);
    }
    HpcStatePdo& s = o.pdo;
    s.state = m_state;
    s.first_cause = m_first.cause;
    s.index = m_first.index;
    s.sto_released = o.sto_released;
    s.resettable = m_state == HpcState::Tripped && (m_present & ~positionMask()) == 0;
    s.acu_seen = fresh(m_acu_hb_t, now, m_lim.acu_heartbeat_timeout_s);
    s.reset_refused = m_reset_refused;
    s.el_rad = m_have_pose ? m_angles.el : std::nan("");
    s.counter = m_counter++;
    push(kBusSafety, encodeHpcState(s));
    if (now >= m_hb_next) {
        hal::CanFrame hb;
        hb.id = kCobHeartbeat;
        hb.dlc = 1;
        hb.data[0] = 0x05;  // Operational
        push(kBusSafety, hb);
        m_hb_next = now + ns(m_lim.heartbeat_period_s);
    }
}

std::uint32_t Hpc::positionMask() {
    std::uint32_t m = 0;
    for (int c = 1; c < kHpcCauseCount; ++c)
        if (hpcCauseIsPosition(static_cast<HpcCause>(c))) m |= 1u << c;
    return m;
}

const Hpc::Output& Hpc::cycle(std::int64_t now_ns) {
    m_now = now_ns;
    m_present = 0;
    m_out.tx_count = 0;
    const bool links = checkLinks(now_ns);
    bool pose = false;
    if (readAux(now_ns) && solvePose()) {
        pose = true;
        checkPose();
        checkSpeeds(now_ns);
        checkStop();
        if (links) checkMainAux();
    } else {
        m_hist_n = 0;
    }
    if (links) checkSwitches();
    checkCommands();
    handleReset();
    updateState(links && pose);
    emit(now_ns);
    return m_out;
}

}  // namespace safety
