#include "firmware/canopen/cia401_sensors.hpp"

#include "firmware/canopen/frames.hpp"

namespace fw {
namespace canopen {

bool Cia401Sensors::channel(int ch, double& si) const {
    const int k = (ch - 1) / kSensorChannelsPerTpdo;
    if (m_lost || k < 0 || k >= kSensorTpdos || !m_have[static_cast<std::size_t>(k)] ||
        m_missed[static_cast<std::size_t>(k)] >= m_stale_limit)
        return false;
    if (!m_reading[static_cast<std::size_t>(ch - 1)]) return false;
    si = m_si[static_cast<std::size_t>(ch - 1)];
    return true;
}

hal::Status Cia401Sensors::read(hal::TemperatureSnapshot& out) {
    if (m_temps_dirty) {
        hal::TemperatureSnapshot& t = m_temps;
        t = hal::TemperatureSnapshot{};
        t.timestamp_ns = m_last_ns;
        auto get = [this](int ch) {
            double k = 0.0;
            return channel(ch, k) ? hal::TemperatureReading::fromKelvin(k) : hal::TemperatureReading{};
        };
        for (int i = 0; i < hal::kJackCount; ++i)
            for (int s = 0; s < hal::kSensorsPerJack; ++s)
                t.jack[static_cast<std::size_t>(i)][static_cast<std::size_t>(s)] = get(sensorJackChannel(i, s));
        for (int c = 0; c < hal::kConeSensorCount; ++c) t.cone[static_cast<std::size_t>(c)] = get(kSensorChCone0 + c);
        t.ambient = get(kSensorChAmbient);
        m_temps_dirty = false;
    }
    out = m_temps;
    return m_any && !m_lost ? hal::Status::Ok : hal::Status::Timeout;
}

hal::Status Cia401Sensors::read(hal::WeatherReading& out) {
    out = hal::WeatherReading{};
    out.timestamp_ns = m_last_ns;
    const bool ok = channel(kSensorChAirTemp, out.temperature_k) && channel(kSensorChPressure, out.pressure_pa) &&
                    channel(kSensorChHumidity, out.relative_humidity) && channel(kSensorChWindSpeed, out.wind_speed_mps) &&
                    channel(kSensorChWindDir, out.wind_direction);
    out.valid = ok;
    return m_any && !m_lost ? hal::Status::Ok : hal::Status::Timeout;
}

bool Cia401Sensors::onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) {
    const int k = sensorTpdoIndex(m_node, f.frame.cobId());
    if (k < 0 || f.frame.dlc != kSensorTpdoDlc || f.frame.isExt() || f.frame.isRtr()) {
        ++m_bad;
        return false;
    }
    for (int c = 0; c < kSensorChannelsPerTpdo; ++c) {
        const int ch = k * kSensorChannelsPerTpdo + c + 1;
        const auto raw = static_cast<std::int16_t>(getU16(&f.frame.data[static_cast<std::size_t>(2 * c)]));
        m_reading[static_cast<std::size_t>(ch - 1)] = sensorFromWire(ch, raw, m_si[static_cast<std::size_t>(ch - 1)]);
    }
    m_have[static_cast<std::size_t>(k)] = true;
    m_missed[static_cast<std::size_t>(k)] = 0;
    m_any = true;
    m_last_ns = now_ns;
    m_temps_dirty = true;
    return true;
}

void Cia401Sensors::onCycle(std::int64_t) {
    for (std::size_t k = 0; k < m_missed.size(); ++k)
        if (m_have[k] && m_missed[k] < m_stale_limit && ++m_missed[k] == m_stale_limit) m_temps_dirty = true;
}

void Cia401Sensors::onNodeLost(NodeLoss) {
    m_lost = true;
    m_temps_dirty = true;
}

void Cia401Sensors::onBootStart() {
    m_have.fill(false);  // every channel invalid until its TPDO arrives after the re-boot
    m_missed.fill(0);
    m_any = false;
    m_lost = false;
    m_temps_dirty = true;
}

}  // namespace canopen
}  // namespace fw
