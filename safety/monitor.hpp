// safety::SafetyMonitor: reads the safety path's devices (aux encoders, limit switches, drive states,
// weather, ambient temperature) and feeds them with the servo's numbers to the safety::Supervisor.
#pragma once
#include <array>
#include "hal/encoder.hpp"
#include "hal/jack_drive.hpp"
#include "hal/limit_switches.hpp"
#include "hal/node_health.hpp"
#include "hal/temperature.hpp"
#include "hal/weather.hpp"
#include "safety/supervisor.hpp"

namespace safety {

// Devices by reference (not owned). aux, limits and drives are required; weather and temperatures
// may be nullptr (not fitted: those checks are off).
struct MonitorDevices {
    std::array<hal::AbsoluteEncoder*, kin::kJackCount> aux{};
    hal::LimitSwitches* limits = nullptr;
    std::array<hal::JackDrive*, kin::kJackCount> drives{};
    hal::WeatherStation* weather = nullptr;
    hal::TemperatureSensors* temperatures = nullptr;
};

// What the controller passes each tick (from the servo and the scheduler; bus ages from CAN).
struct ServoSnapshot {
    std::int64_t now_ns = 0;           // monotonic time of this tick
    kin::Lengths main_m{};             // fw::ServoState::measured
    bool main_valid = true;            // false when the servo could not read its encoders this tick
    kin::Lengths velocity_cmd_mps{};   // fw::ServoState::command (the setpoints about to leave)
    std::uint32_t consecutive_overruns = 0;  // fw::Scheduler::consecutiveOverruns(servo task)
    bool has_target = true;
    kin::MountAngles target;           // fw::ServoState::commanded
    // Field-bus node liveness (fw::Devices::nodes, the CANopen master); default: every slot absent
    // (hal::kNodeAbsent = kNodeNotMonitored), as on a board without a field bus.
    hal::NodeHealthSnapshot nodes;
};

class SafetyMonitor {
public:
    SafetyMonitor(const kin::Geometry& g, const MonitorDevices& dev, const Limits& lim = Limits(),
                  const hal::EncoderScale& aux_scale = hal::auxEncoderScale());
    SafetyMonitor(const kin::Geometry& g, const MonitorDevices& dev, const Limits& lim,
                  const std::array<hal::EncoderScale, kin::kJackCount>& aux_scale);

    // False when a required device is missing (then tick() vetoes everything).
    bool configured() const { return m_configured; }
    // Reads the devices, runs the supervisor. No allocation.
    const Output& tick(const ServoSnapshot& s);

    Supervisor& supervisor() { return m_sup; }
    const Supervisor& supervisor() const { return m_sup; }
    const Input& lastInput() const { return m_in; }

private:
    MonitorDevices m_dev;
    Supervisor m_sup;
    Input m_in;
    Output m_unconfigured;
    bool m_configured = false;
};

}  // namespace safety
