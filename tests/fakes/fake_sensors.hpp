// Fakes for the read-only HAL devices (AbsoluteEncoder, LimitSwitches, TemperatureSensors,
// WeatherStation): they return what the test put in and count the reads.
#pragma once
#include "hal/encoder.hpp"
#include "hal/limit_switches.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"

namespace fakes {

class FakeEncoder final : public hal::AbsoluteEncoder {
public:
    hal::EncoderReading read() override { ++reads; return reading; }
    void set(std::int64_t counts, bool valid = true, std::int64_t timestamp_ns = 0) {
        reading = hal::EncoderReading{counts, valid, timestamp_ns};
    }
    hal::EncoderReading reading{};
    int reads = 0;
};

class FakeLimitSwitches final : public hal::LimitSwitches {
public:
    FakeLimitSwitches() { snapshot.valid = true; }
    hal::Status read(hal::LimitSnapshot& out) override { ++reads; out = snapshot; return result; }
    hal::LimitSnapshot snapshot{};
    hal::Status result = hal::Status::Ok;
    int reads = 0;
};

class FakeTemperatureSensors final : public hal::TemperatureSensors {
public:
    explicit FakeTemperatureSensors(double kelvin = 290.15) { setAll(kelvin); }
    hal::Status read(hal::TemperatureSnapshot& out) override { ++reads; out = snapshot; return result; }
    void setAll(double kelvin) {
        for (auto& jack : snapshot.jack)
            for (auto& t : jack) t = hal::TemperatureReading::fromKelvin(kelvin);
        for (auto& t : snapshot.cone) t = hal::TemperatureReading::fromKelvin(kelvin);
        snapshot.ambient = hal::TemperatureReading::fromKelvin(kelvin);
    }
    hal::TemperatureSnapshot snapshot{};
    hal::Status result = hal::Status::Ok;
    int reads = 0;
};

class FakeWeather final : public hal::WeatherStation {
public:
    FakeWeather() {
        reading.pressure_pa = 68'000.0;
        reading.temperature_k = 278.15;
        reading.relative_humidity = 0.3;
        reading.valid = true;
    }
    hal::Status read(hal::WeatherReading& out) override { ++reads; out = reading; return result; }
    hal::WeatherReading reading{};
    hal::Status result = hal::Status::Ok;
    int reads = 0;
};

}  // namespace fakes
