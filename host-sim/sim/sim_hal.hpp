// host-sim implementations of the hal interfaces, backed by sim::JackPlant (drives, encoders, jack end
// switches) or by values the simulation sets (u-joint switches, e-stop, temperatures, weather), with
// fault-injection setters. Deterministic: noise comes from a seeded splitmix64, not <random>.
#pragma once
#include <array>
#include <cstdint>
#include "hal/clock.hpp"
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"
#include "hal/limit_switches.hpp"
#include "host-sim/sim/splitmix64.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"
#include "host-sim/sim/jack_plant.hpp"

namespace sim {

class SimJackDrive final : public hal::JackDrive {
public:
    explicit SimJackDrive(JackPlant& plant) : m_plant(plant) {}
    hal::Status enable() override;
    hal::Status disable() override;
    hal::Status quickStop() override;
    hal::Status faultReset() override;
    hal::Status setVelocity(double speed_mps) override;
    hal::DriveState state() const override;
    std::uint16_t faultCode() const override;

    // Fault injection.
    void injectFault(std::uint16_t code) { m_plant.injectFault(code); }
    // Bus lost: every request returns Timeout, state() reads NotReady (unknown), and the drive's own
    // communication watchdog trips it into Fault (drive_fault::kCommunication).
    void setOffline(bool offline);
    // The next n requests return QueueFull (transmit queue congestion), nothing is sent.
    void failNextRequests(std::uint32_t n) { m_queue_full_requests = n; }
    JackPlant& plant() { return m_plant; }

private:
    hal::Status gate();
    JackPlant& m_plant;
    bool m_offline = false;
    std::uint32_t m_queue_full_requests = 0;
};

enum class EncoderChannel : std::uint8_t { Main, Aux };

// An absolute encoder reading the plant's true length through its as-built scale.
class SimEncoder : public hal::AbsoluteEncoder {
public:
    SimEncoder(const JackPlant& plant, const hal::Clock& clock, EncoderChannel channel)
        : m_plant(plant), m_clock(clock), m_channel(channel) {}
    hal::EncoderReading read() override;

    // Fault injection (all combine; counts stay within the device range).
    void setStuck(bool stuck) { m_stuck = stuck; }           // repeats the last output, valid
    void setInvalid(bool invalid) { m_invalid = invalid; }   // valid=false (device error / timeout)
    void setBiasCounts(std::int64_t bias) { m_bias = bias; } // constant offset
    void setNoise(std::int64_t amplitude_counts, std::uint64_t seed) {
        m_noise_amplitude = amplitude_counts < 0 ? 0 : amplitude_counts;
        m_rng = SplitMix64(seed);
    }
    const hal::EncoderScale& scale() const;

private:
    const JackPlant& m_plant;
    const hal::Clock& m_clock;
    EncoderChannel m_channel;
    bool m_stuck = false;
    bool m_invalid = false;
    bool m_have_last = false;
    std::int64_t m_bias = 0;
    std::int64_t m_noise_amplitude = 0;
    std::int64_t m_last_counts = 0;
    SplitMix64 m_rng;
};

class SimMainEncoder final : public SimEncoder {
public:
    SimMainEncoder(const JackPlant& plant, const hal::Clock& clock) : SimEncoder(plant, clock, EncoderChannel::Main) {}
};
class SimAuxEncoder final : public SimEncoder {
public:
    SimAuxEncoder(const JackPlant& plant, const hal::Clock& clock) : SimEncoder(plant, clock, EncoderChannel::Aux) {}
};

// Jack end switches from the plants; u-joint switches and e-stop from setters (the simulation
// computes true u-joint angles and calls setUJointMask each tick).
class SimLimitSwitches final : public hal::LimitSwitches {
public:
    SimLimitSwitches(const std::array<const JackPlant*, hal::kJackCount>& plants, const hal::Clock& clock)
        : m_plants(plants), m_clock(clock) {}
    hal::Status read(hal::LimitSnapshot& out) override;

    void setUJointMask(std::uint16_t mask) { m_ujoint_mask = mask & hal::kUJointAllMask; }
    void setEstop(bool pressed) { m_estop = pressed; }
    // Fault injection: stuck switches (forced tripped / forced untripped, applied in that order).
    void forceTripped(const hal::LimitSnapshot& masks) { m_force_on = masks; }
    void forceClear(const hal::LimitSnapshot& masks) { m_force_off = masks; }
    void setOffline(bool offline) { m_offline = offline; }

private:
    std::array<const JackPlant*, hal::kJackCount> m_plants;
    const hal::Clock& m_clock;
    std::uint16_t m_ujoint_mask = 0;
    bool m_estop = false;
    bool m_offline = false;
    hal::LimitSnapshot m_force_on{};
    hal::LimitSnapshot m_force_off{};
};

// Temperatures as the simulation sets them (kelvin); NaN = open sensor (reads invalid).
class SimTemperatures final : public hal::TemperatureSensors {
public:
    explicit SimTemperatures(const hal::Clock& clock, double initial_k = 290.15);
    hal::Status read(hal::TemperatureSnapshot& out) override;

    void setAll(double kelvin);
    hal::Status setJack(int jack, int sensor, double kelvin);
    hal::Status setCone(int sensor, double kelvin);
    void setAmbient(double kelvin) { m_ambient_k = kelvin; }
    void setOffline(bool offline) { m_offline = offline; }

private:
    const hal::Clock& m_clock;
    std::array<std::array<double, hal::kSensorsPerJack>, hal::kJackCount> m_jack_k{};
    std::array<double, hal::kConeSensorCount> m_cone_k{};
    double m_ambient_k;
    bool m_offline = false;
};

// Weather as the simulation sets it; default: calm Mauna Loa night (680 hPa, 5 C, 30 %).
class SimWeather final : public hal::WeatherStation {
public:
    explicit SimWeather(const hal::Clock& clock);
    hal::Status read(hal::WeatherReading& out) override;
    // valid and timestamp_ns are filled in by read().
    void set(const hal::WeatherReading& w) { m_value = w; }
    void setWind(double speed_mps, double direction_rad) { m_value.wind_speed_mps = speed_mps; m_value.wind_direction = direction_rad; }
    void setOffline(bool offline) { m_offline = offline; }

private:
    const hal::Clock& m_clock;
    hal::WeatherReading m_value{};
    bool m_offline = false;
};

}  // namespace sim
