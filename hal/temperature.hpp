// hal::TemperatureSensors: 3 sensors along each jack, 4 on the support cone, 1 ambient, in kelvin,
// each with a validity flag (an open or shorted sensor reads NaN or out of range -> invalid).
#pragma once
#include <array>
#include <cstdint>
#include "hal/limit_switches.hpp"
#include "hal/status.hpp"

namespace hal {

constexpr int kSensorsPerJack = 3;
constexpr int kConeSensorCount = 4;
// Plausible range of a working sensor; outside it the sensor is broken (site: -30..30 C).
constexpr double kTemperatureMin_K = 200.0;
constexpr double kTemperatureMax_K = 350.0;
constexpr double kCelsiusZero_K = 273.15;

struct TemperatureReading {
    double kelvin = 0.0;
    bool valid = false;

    // The single rule for validity: finite and in the plausible range.
    static constexpr TemperatureReading fromKelvin(double k) {
        return TemperatureReading{k, k >= kTemperatureMin_K && k <= kTemperatureMax_K};  // false for NaN
    }
    constexpr double celsius() const { return kelvin - kCelsiusZero_K; }
};

struct TemperatureSnapshot {
    // jack[i][s]: jack i, sensor s from the lower end (positions along the jack are configuration).
    std::array<std::array<TemperatureReading, kSensorsPerJack>, kJackCount> jack{};
    std::array<TemperatureReading, kConeSensorCount> cone{};
    TemperatureReading ambient{};
    std::int64_t timestamp_ns = 0;
};

class TemperatureSensors {
protected:
    ~TemperatureSensors() = default;  // not deleted through a TemperatureSensors*: no deleting destructor, no operator delete
public:
    // Latest values into out (always written). Ok, or Timeout when the sensor node is lost
    // (then every reading is invalid).
    virtual Status read(TemperatureSnapshot& out) = 0;
};

}  // namespace hal
