#include "firmware/modes.hpp"

#include <cmath>

namespace fw {

const char* modeName(Mode m) {
    switch (m) {
        case Mode::Idle: return "idle";
        case Mode::Preset: return "preset";
        case Mode::Stow: return "stow";
        case Mode::Stop: return "stop";
        case Mode::Hold: return "hold";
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
        case CommandResult::NotReady: return "no position yet";
    }
    return "?";
}

ModeManager::ModeManager(const kin::Geometry& g, const ModeLimits& lim) : m_g(g), m_lim(lim) {}

void ModeManager::initFrom(const Setpoint& actual) {
    m_hold = actual;
    m_count = 0;
    m_index = 0;
    m_t = 0;
    m_mode = Mode::Idle;
    m_init = true;
}

Setpoint ModeManager::peek(double dt) const {
    if (m_count == 0) return m_hold;
    double t = m_t + dt;
    int i = m_index, n = m_count;
    while (n > 1 && t > m_seg[i].duration()) {
        t -= m_seg[i].duration();
        ++i;
        --n;
    }
    return m_seg[i].at(t);
}

void ModeManager::advance(double dt) {
    if (m_count == 0) return;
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
        m_mode = Mode::Hold;
    }
}

double ModeManager::remaining() const {
    if (m_count == 0) return 0;
    double r = m_seg[m_index].duration() - m_t;
    for (int k = 1; k < m_count; ++k) r += m_seg[m_index + k].duration();
    return r;
}

CommandResult ModeManager::checkTarget(const Setpoint& sp) const {
    kin::Pose p = setpointPose(m_g, sp);
    kin::LegSet legs;
    kin::inverseKinematics(m_g, p, legs);
    for (double L : legs.length)
        if (!(L >= m_g.leg_min + m_lim.leg_margin_m && L <= m_g.leg_max - m_lim.leg_margin_m))
            return CommandResult::LegOutOfRange;
    kin::UJointSet uj;
    kin::ujointAngles(m_g, p, legs, uj);
    if (uj.max_abs > m_g.ujoint_max) return CommandResult::UJointOutOfRange;
    return CommandResult::Ok;
}

CommandResult ModeManager::checkPath(const Segment& s) const {
    for (int k = 0; k <= m_lim.path_samples; ++k) {
        CommandResult r = checkTarget(s.at(s.duration() * k / m_lim.path_samples));
        if (r != CommandResult::Ok) return r;
    }
    return CommandResult::Ok;
}

void ModeManager::start(Mode m) {
    m_mode = m;
    m_index = 0;
    m_t = 0;
}

namespace {
// Largest leg rate per unit of path parameter along a slew, from differences of IK (m per rad).
double maxLegPerUnit(const kin::Geometry& g, const Segment& s, int samples) {
    double worst = 0;
    kin::LegSet a, b;
    const double T = s.duration();
    if (!(T > 0)) return 0;
    for (int k = 0; k < samples; ++k) {
        const double t0 = T * k / samples, t1 = T * (k + 1) / samples;
        kin::inverseKinematics(g, setpointPose(g, s.at(t0)), a);
        kin::inverseKinematics(g, setpointPose(g, s.at(t1)), b);
        for (int i = 0; i < 6; ++i) worst = std::fmax(worst, std::fabs(b.length[i] - a.length[i]) / (t1 - t0));
    }
    return worst;  // m/s at the planned rate
}
}  // namespace

CommandResult ModeManager::preset(const kin::MountAngles& target) {
    if (!m_init) return CommandResult::NotReady;
    if (!std::isfinite(target.az) || !std::isfinite(target.el) || !std::isfinite(target.hexpol))
        return CommandResult::NotANumber;
    if (target.el < m_lim.el_min - 1e-12 || target.el > kin::kPi / 2 + 1e-12) return CommandResult::BelowElevationLimit;
    if (std::fabs(target.hexpol) > m_lim.hexpol_max + 1e-12) return CommandResult::HexpolOutOfRange;
    kin::MountAngles b{kin::wrap2pi(target.az), target.el, target.hexpol};
    Setpoint from = current();
    std::array<Segment, 2> seg;
    int n = 0;
    kin::MountAngles a = from.angles;
    if (from.lift_m < -1e-9) {  // below neutral (stowed or on the way): lift first, at hexpol 0
        seg[n++].lift(from.lift_m, 0.0, m_lim.leg_speed_mps, m_lim.lift_accel_mps2);
        a = kin::MountAngles{b.az, kin::kPi / 2, 0.0};
    }
    Segment slew;
    slew.slew(a, b, m_lim.sky_rate, m_lim.sky_accel);
    // Slow the slew down where a jack would exceed the planned speed.
    double legmax = maxLegPerUnit(m_g, slew, m_lim.path_samples);
    if (legmax > m_lim.leg_speed_mps)
        slew.slew(a, b, m_lim.sky_rate * m_lim.leg_speed_mps / legmax, m_lim.sky_accel);
    CommandResult r = checkPath(slew);
    if (r != CommandResult::Ok) return r;
    seg[n++] = slew;
    m_seg = seg;
    m_count = n;
    start(Mode::Preset);
    return CommandResult::Ok;
}

CommandResult ModeManager::stow() {
    if (!m_init) return CommandResult::NotReady;
    Setpoint from = current();
    std::array<Segment, 2> seg;
    int n = 0;
    double z = from.lift_m;
    if (from.angles.el < kin::kPi / 2 - 1e-12 || std::fabs(from.angles.hexpol) > 1e-12) {
        seg[n++].slew(from.angles, kin::MountAngles{from.angles.az, kin::kPi / 2, 0.0}, m_lim.sky_rate, m_lim.sky_accel);
        z = 0.0;
    }
    seg[n++].lift(z, m_g.stow_dz, m_lim.leg_speed_mps, m_lim.lift_accel_mps2);
    m_seg = seg;
    m_count = n;
    start(Mode::Stow);
    return CommandResult::Ok;
}

CommandResult ModeManager::stop() {
    if (!m_init) return CommandResult::NotReady;
    if (m_count > 0) {
        m_seg[m_index].stopAt(m_t);
        m_count = 1;  // drop what follows
    }
    m_mode = m_count > 0 ? Mode::Stop : Mode::Hold;
    return CommandResult::Ok;
}

}  // namespace fw
