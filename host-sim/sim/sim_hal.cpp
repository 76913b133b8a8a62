#include "host-sim/sim/sim_hal.hpp"

#include <cmath>

namespace sim {

// ---- SimJackDrive ----
hal::Status SimJackDrive::gate() {
    if (m_offline) return hal::Status::Timeout;
    if (m_queue_full_requests > 0) {
        --m_queue_full_requests;
        return hal::Status::QueueFull;
    }
    return hal::Status::Ok;
}

hal::Status SimJackDrive::enable() {
    const hal::Status g = gate();
    return g != hal::Status::Ok ? g : m_plant.commandEnable();
}
hal::Status SimJackDrive::disable() {
    const hal::Status g = gate();
    return g != hal::Status::Ok ? g : m_plant.commandDisable();
}
hal::Status SimJackDrive::quickStop() {
    const hal::Status g = gate();
    return g != hal::Status::Ok ? g : m_plant.commandQuickStop();
}
hal::Status SimJackDrive::faultReset() {
    const hal::Status g = gate();
    return g != hal::Status::Ok ? g : m_plant.commandFaultReset();
}
hal::Status SimJackDrive::setVelocity(double speed_mps) {
    if (!std::isfinite(speed_mps)) return hal::Status::Invalid;
    const hal::Status g = gate();
    return g != hal::Status::Ok ? g : m_plant.commandVelocity(speed_mps);
}
hal::DriveState SimJackDrive::state() const {
    return m_offline ? hal::DriveState::NotReady : m_plant.driveState();
}
std::uint16_t SimJackDrive::faultCode() const {
    return m_offline ? hal::drive_fault::kNone : m_plant.faultCode();
}
void SimJackDrive::setOffline(bool offline) {
    if (offline && !m_offline) m_plant.injectFault(hal::drive_fault::kCommunication);
    m_offline = offline;
}

// ---- SimEncoder ----
const hal::EncoderScale& SimEncoder::scale() const {
    return m_channel == EncoderChannel::Main ? m_plant.params().main_scale : m_plant.params().aux_scale;
}

hal::EncoderReading SimEncoder::read() {
    hal::EncoderReading r;
    r.timestamp_ns = m_clock.monotonicNs();
    if (m_invalid) {
        r.valid = false;
        r.counts = m_last_counts;
        return r;
    }
    if (!(m_stuck && m_have_last)) {
        const hal::EncoderScale& s = scale();
        std::int64_t c = m_channel == EncoderChannel::Main ? m_plant.mainCounts() : m_plant.auxCounts();
        c += m_bias + m_rng.symmetric(m_noise_amplitude);
        if (c < s.min_count) c = s.min_count;
        if (c > s.max_count) c = s.max_count;
        m_last_counts = c;
        m_have_last = true;
    }
    r.counts = m_last_counts;
    r.valid = true;
    return r;
}

// ---- SimLimitSwitches ----
hal::Status SimLimitSwitches::read(hal::LimitSnapshot& out) {
    out = hal::LimitSnapshot{};
    out.timestamp_ns = m_clock.monotonicNs();
    if (m_offline) {
        out.valid = false;
        return hal::Status::Timeout;
    }
    std::uint8_t low = 0, high = 0;
    for (int i = 0; i < hal::kJackCount; ++i) {
        const JackPlant* p = m_plants[static_cast<std::size_t>(i)];
        if (p == nullptr) continue;
        if (p->lowEndSwitch()) low = static_cast<std::uint8_t>(low | (1u << i));
        if (p->highEndSwitch()) high = static_cast<std::uint8_t>(high | (1u << i));
    }
    out.ujoint_mask = static_cast<std::uint16_t>((m_ujoint_mask | m_force_on.ujoint_mask) & ~m_force_off.ujoint_mask);
    out.jack_low_mask = static_cast<std::uint8_t>((low | m_force_on.jack_low_mask) & ~m_force_off.jack_low_mask);
    out.jack_high_mask = static_cast<std::uint8_t>((high | m_force_on.jack_high_mask) & ~m_force_off.jack_high_mask);
    out.estop = (m_estop || m_force_on.estop) && !m_force_off.estop;
    out.valid = true;
    return hal::Status::Ok;
}

// ---- SimTemperatures ----
SimTemperatures::SimTemperatures(const hal::Clock& clock, double initial_k) : m_clock(clock), m_ambient_k(initial_k) {
    setAll(initial_k);
}

void SimTemperatures::setAll(double kelvin) {
    for (auto& jack : m_jack_k)
        for (double& k : jack) k = kelvin;
    for (double& k : m_cone_k) k = kelvin;
    m_ambient_k = kelvin;
}

hal::Status SimTemperatures::setJack(int jack, int sensor, double kelvin) {
    if (jack < 0 || jack >= hal::kJackCount || sensor < 0 || sensor >= hal::kSensorsPerJack) return hal::Status::Invalid;
    m_jack_k[static_cast<std::size_t>(jack)][static_cast<std::size_t>(sensor)] = kelvin;
    return hal::Status::Ok;
}

hal::Status SimTemperatures::setCone(int sensor, double kelvin) {
    if (sensor < 0 || sensor >= hal::kConeSensorCount) return hal::Status::Invalid;
    m_cone_k[static_cast<std::size_t>(sensor)] = kelvin;
    return hal::Status::Ok;
}

hal::Status SimTemperatures::read(hal::TemperatureSnapshot& out) {
    out = hal::TemperatureSnapshot{};
    out.timestamp_ns = m_clock.monotonicNs();
    if (m_offline) return hal::Status::Timeout;  // every reading left invalid
    for (std::size_t j = 0; j < m_jack_k.size(); ++j)
        for (std::size_t s = 0; s < m_jack_k[j].size(); ++s)
            out.jack[j][s] = hal::TemperatureReading::fromKelvin(m_jack_k[j][s]);
    for (std::size_t c = 0; c < m_cone_k.size(); ++c) out.cone[c] = hal::TemperatureReading::fromKelvin(m_cone_k[c]);
    out.ambient = hal::TemperatureReading::fromKelvin(m_ambient_k);
    return hal::Status::Ok;
}

// ---- SimWeather ----
SimWeather::SimWeather(const hal::Clock& clock) : m_clock(clock) {
    m_value.pressure_pa = 68'000.0;
    m_value.temperature_k = 278.15;
    m_value.relative_humidity = 0.30;
    m_value.wind_speed_mps = 0.0;
    m_value.wind_direction = 0.0;
}

hal::Status SimWeather::read(hal::WeatherReading& out) {
    out = m_value;
    out.timestamp_ns = m_clock.monotonicNs();
    out.valid = !m_offline && std::isfinite(m_value.pressure_pa) && std::isfinite(m_value.temperature_k) &&
                std::isfinite(m_value.relative_humidity) && std::isfinite(m_value.wind_speed_mps) &&
                std::isfinite(m_value.wind_direction);
    return m_offline ? hal::Status::Timeout : hal::Status::Ok;
}

}  // namespace sim
