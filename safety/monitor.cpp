#include "safety/monitor.hpp"

namespace safety {

static_assert(hal::kNodeSlots == static_cast<std::size_t>(kMaxNodes), "node-health slots are the supervisor's node table");
static_assert(hal::kNodeAbsent == kNodeNotMonitored, "an absent slot is a node not monitored");

SafetyMonitor::SafetyMonitor(const kin::Geometry& g, const MonitorDevices& dev, const Limits& lim,
                             const hal::EncoderScale& aux_scale)
    : SafetyMonitor(g, dev, lim, std::array<hal::EncoderScale, kin::kJackCount>{{aux_scale, aux_scale, aux_scale, aux_scale, aux_scale, aux_scale}}) {}

SafetyMonitor::SafetyMonitor(const kin::Geometry& g, const MonitorDevices& dev, const Limits& lim,
                             const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale)
    : m_dev(dev), m_sup(g, lim, aux_scale) {
    bool ok = m_dev.limits != nullptr;
    for (int i = 0; i < kin::kJacks; ++i) ok = ok && m_dev.aux[static_cast<std::size_t>(i)] && m_dev.drives[static_cast<std::size_t>(i)];
    m_configured = ok;
    m_unconfigured.veto = true;
    m_unconfigured.quick_stop = true;
    m_unconfigured.state = State::Fault;
}

const Output& SafetyMonitor::tick(const ServoSnapshot& s) {
    if (!m_configured) return m_unconfigured;
    Input& in = m_in;
    in.now_ns = s.now_ns;
    for (int i = 0; i < kin::kJacks; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        in.aux[k] = m_dev.aux[k]->read();
        in.drive_state[k] = m_dev.drives[k]->state();
        in.drive_fault[k] = m_dev.drives[k]->faultCode();
    }
    hal::LimitSnapshot ls{};
    if (m_dev.limits->read(ls) != hal::Status::Ok) ls.valid = false;  // fail safe: treated as tripped
    in.limits = ls;
    in.main_m = s.main_m;
    in.main_valid = s.main_valid;
    in.velocity_cmd_mps = s.velocity_cmd_mps;
    in.servo_consecutive_overruns = s.consecutive_overruns;
    in.heartbeat_age_ms = s.nodes.heartbeat_age_ms;
    in.pdo_age_ms = s.nodes.pdo_age_ms;
    in.emcy_code = s.nodes.emcy_code;
    in.hpc_age_ms = s.nodes.hpc_age_ms;
    in.hpc_clear = s.nodes.hpc_clear;
    in.has_target = s.has_target;
    in.target = s.target;
    in.weather_fitted = m_dev.weather != nullptr;
    if (in.weather_fitted) {
        hal::WeatherReading w{};
        const bool ok = m_dev.weather->read(w) == hal::Status::Ok;
        in.wind_mps = w.wind_speed_mps;
        in.wind_valid = ok && w.valid;
    }
    in.ambient_fitted = m_dev.temperatures != nullptr;
    if (in.ambient_fitted) {
        hal::TemperatureSnapshot t{};
        const bool ok = m_dev.temperatures->read(t) == hal::Status::Ok;
        in.ambient_k = t.ambient.kelvin;
        in.ambient_valid = ok && t.ambient.valid;
    }
    return m_sup.tick(in);
}

}  // namespace safety
