// fw::canopen::Cia401Sensors: hal::TemperatureSensors and hal::WeatherStation on the sensor node's
// analogue inputs (can1, node 0x21, 28 channels in 7 TPDOs every 20th SYNC; layout and scaling in
// firmware/canopen/pdo.hpp). A channel reading 0x8000, a TPDO missing for 3 periods, or a lost node
// reads invalid.
#pragma once
#include <array>
#include <cstdint>
#include "firmware/canopen/master.hpp"
#include "firmware/canopen/pdo.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"

namespace fw {
namespace canopen {

class Cia401Sensors final : public hal::TemperatureSensors, public hal::WeatherStation, public NodeListener {
public:
    // stale_cycles: SYNCs without a TPDO before its channels read invalid (3 periods of 20 SYNCs).
    explicit Cia401Sensors(std::uint8_t node = 0x21, std::uint32_t stale_cycles = 3u * kSensorTransmissionType)
        : m_node(node), m_stale_limit(stale_cycles) {}

    // hal::TemperatureSensors: Timeout (every reading invalid) while the node is lost or has sent nothing.
    hal::Status read(hal::TemperatureSnapshot& out) override;
    // hal::WeatherStation: valid when all five weather channels are valid and fresh.
    hal::Status read(hal::WeatherReading& out) override;

    bool onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) override;
    void onCycle(std::int64_t now_ns) override;
    void onNodeLost(NodeLoss why) override;
    void onBootStart() override;

    std::uint8_t node() const { return m_node; }
    std::uint32_t badFrames() const { return m_bad; }
    bool lost() const { return m_lost; }

private:
    bool channel(int ch, double& si) const;  // valid and fresh

    std::uint8_t m_node;
    std::uint32_t m_stale_limit;
    // Per channel, converted when its TPDO arrives (read() runs every tick, the TPDOs every 20th):
    // the value in SI units and whether the wire held a reading.
    std::array<double, kSensorChannels> m_si{};
    std::array<bool, kSensorChannels> m_reading{};
    std::array<std::uint32_t, kSensorTpdos> m_missed{};
    std::array<bool, kSensorTpdos> m_have{};
    std::int64_t m_last_ns = 0;
    bool m_any = false, m_lost = false;
    // The temperatures as read() gives them, rebuilt after a change (a TPDO, one going stale, loss).
    hal::TemperatureSnapshot m_temps{};
    bool m_temps_dirty = true;
    std::uint32_t m_bad = 0;
};

}  // namespace canopen
}  // namespace fw
