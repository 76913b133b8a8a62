// The simulation's board file: the plant (six jacks, the true geometry, limit switches), the
// simulated HAL on it, and the controller wired to those devices, stepped in lock-step per 5 ms tick.
#pragma once
#include <array>
#include <memory>
#include "firmware/controller.hpp"
#include "hal/posix_clock.hpp"
#include "host-sim/jack_plant.hpp"
#include "host-sim/sim_clock.hpp"
#include "host-sim/sim_hal.hpp"

namespace sim {

struct SimConfig {
    kin::GeometryParams true_geometry = kin::kDefaultGeometry;  // the plant's; the controller has nominal
    JackPlantParams plant;
    bool start_stowed = true;
    bool real_cpu_timer = true;   // task timings from CLOCK_MONOTONIC (else deterministic zeros)
    fw::ServoConfig servo;
    fw::ModeLimits limits;
    SimConfig() {
        plant.min_length_m = 2.79;  // the retracted stop lies 10 mm beyond stow (2.80 m)
    }
};

// What the plant really does, for scoring the controller.
struct Truth {
    kin::Pose pose;
    kin::MountAngles angles;
    kin::Lengths length{};
    kin::Lengths speed{};  // m/s
    double ujoint_max = 0; // rad
    bool limit_tripped = false;
};

class SimBoard {
public:
    explicit SimBoard(const SimConfig& cfg = SimConfig());
    bool init();
    void step();  // controller tick, then the plant integrates over the tick

    fw::Controller& controller() { return *m_ctrl; }
    const Truth& truth() const { return m_truth; }
    std::uint32_t tick() const { return m_tick; }
    double timeS() const { return m_tick * 0.005; }
    const kin::Geometry& nominalGeometry() const { return m_nominal; }
    const kin::Geometry& trueGeometry() const { return m_true; }
    std::array<JackPlant, 6>& plants() { return m_plants; }

private:
    void updateTruth();

    SimConfig m_cfg;
    kin::Geometry m_nominal, m_true;
    SimClock m_clock;
    SimCpuTimer m_sim_cpu;
    hal::MonotonicCpuTimer m_real_cpu;
    std::array<JackPlant, 6> m_plants;
    std::array<std::unique_ptr<SimJackDrive>, 6> m_drives;
    std::array<std::unique_ptr<SimMainEncoder>, 6> m_main;
    std::array<std::unique_ptr<SimAuxEncoder>, 6> m_aux;
    std::unique_ptr<SimLimitSwitches> m_limits;
    std::unique_ptr<fw::Controller> m_ctrl;
    std::unique_ptr<kin::ForwardKinematics> m_true_fk;
    Truth m_truth;
    std::uint32_t m_tick = 0;
};

}  // namespace sim
