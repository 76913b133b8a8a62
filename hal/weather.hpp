// hal::WeatherStation: site weather for refraction and wind limits (SI: Pa, K, fraction, m/s, rad).
#pragma once
#include <cstdint>
#include "hal/status.hpp"

namespace hal {

struct WeatherReading {
    double pressure_pa = 0.0;
    double temperature_k = 0.0;
    double relative_humidity = 0.0;  // 0..1 (not percent)
    double wind_speed_mps = 0.0;
    double wind_direction = 0.0;     // rad, direction the wind comes FROM, North through East, [0, 2pi)
    bool valid = false;
    std::int64_t timestamp_ns = 0;   // monotonic time of the sample
};

class WeatherStation {
protected:
    ~WeatherStation() = default;  // not deleted through a WeatherStation*: no deleting destructor, no operator delete
public:
    // Latest values into out (always written). Ok, or Timeout when the station is lost
    // (out.valid = false; callers fall back to standard conditions and raise a warning).
    virtual Status read(WeatherReading& out) = 0;
};

}  // namespace hal
