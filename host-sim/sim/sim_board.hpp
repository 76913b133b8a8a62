// The simulation's board file: the plant (six jacks, the true geometry, limit switches), the
// simulated HAL on it, and the controller wired to those devices, stepped in lock-step per 5 ms tick.
#pragma once
#include <array>
#include <memory>
#include "corrections/correction_set.hpp"
#include "firmware/controller.hpp"
#include "hal/posix_clock.hpp"
#include "host-sim/sim/can_nodes.hpp"
#include "host-sim/sim/jack_plant.hpp"
#include "host-sim/sim/sim_clock.hpp"
#include "host-sim/sim/sim_hal.hpp"
#include "host-sim/sim/wind.hpp"

namespace sim {

struct SimConfig {
    kin::GeometryParams true_geometry = kin::kDefaultGeometry;        // the plant's
    kin::GeometryParams controller_geometry = kin::kDefaultGeometry;  // what the controller believes
    // Jack-level errors of the plant (B1 pitch, B2 thermal, B3 rotation physics): the plant's jack
    // integrates worm rotation; its true length is that plus these terms (nullptr: none).
    const corr::JackParams* plant_jack_errors = nullptr;
    double plant_temperature_k = 290.15;  // every jack and cone sensor, and the jacks' true temperature
    JackPlantParams plant;
    bool start_stowed = true;
    bool real_cpu_timer = true;   // task timings from CLOCK_MONOTONIC (else deterministic zeros)
    // The controller's devices: false = the simulated HAL directly; true = the firmware's CANopen
    // master and CiA 402/406/401 drivers over the in-process bus to simulated nodes on the plant
    // (measurements then arrive one tick later, as on the mount).
    bool canopen = false;
    // With canopen: the HPC (safety::Hpc, sim::SimHpcNode) on both buses, the drives' STO wired to it,
    // and the ACU gated on its state (docs/safety.md, "Two levels").
    bool hpc = true;
    fw::ServoConfig servo;
    fw::ModeLimits limits;
    // The supervisor's limits and each aux encoder's calibration in the controller (fw::MountSetup).
    safety::Limits safety;
    std::array<hal::EncoderScale, 6> aux_scale{{hal::auxEncoderScale(), hal::auxEncoderScale(), hal::auxEncoderScale(),
                                                hal::auxEncoderScale(), hal::auxEncoderScale(), hal::auxEncoderScale()}};
    // The encoders as built, per jack (the plant's counts), and the node ids on the simulated buses.
    bool plant_scales = false;  // false: plant.main_scale / plant.aux_scale for every jack
    std::array<hal::EncoderScale, 6> plant_main_scale{}, plant_aux_scale{};
    fw::canopen::NodeIds nodes;
    // Realistic plant (plant.mech.enabled): the platform's mass model for the jack loads, and the
    // wind (mean and von Karman gusts from wind_seed) on it and at the anemometer (docs/plant.md).
    kin::MassModel plant_mass;
    WindParams wind;
    std::uint64_t wind_seed = 1;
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
    double ujoint_max = 0; // rad, the largest u-joint angle (exact as kin::ujointAngles near the limit)
    bool limit_tripped = false;
    // Realistic plant only (mech): loads, torques and what the encoders do not see.
    bool mech = false;
    kin::Lengths load_n{};         // axial load, compression positive
    kin::Lengths torque_nm{};      // largest |motor torque| over the last step
    kin::Lengths unseen_m{};       // true length - (worm-side length + the servo's unseen estimate)
    double wind_mps = 0;           // wind speed at the platform now
    kin::MountAngles believed;     // pointing of the worm-side lengths plus the servo's estimate (true geometry)
};

class SimBoard {
public:
    explicit SimBoard(const SimConfig& cfg = SimConfig());
    // The lifecycle's boot and init in lock-step (fw::Acu); false when the controller has no position.
    bool init();
    void step();  // one lifecycle cycle (the controller's tick), then the plant integrates over the tick
    // The application lifecycle on this board: attach a TCS to it before init() (hexsim serve).
    fw::Acu& acu() { return *m_acu; }

    fw::Controller& controller() { return *m_ctrl; }
    const fw::Controller& controller() const { return *m_ctrl; }
    const Truth& truth() const { return m_truth; }
    std::uint32_t tick() const { return m_tick; }
    double timeS() const { return m_tick * fw::kTickS; }
    const kin::Geometry& nominalGeometry() const { return m_nominal; }
    // The controller's correction sets: load() a text into it, or fill beginLoad() and publish().
    corr::CorrectionBuffer& corrections() { return *m_corrections; }
    SimTemperatures& temperatures() { return *m_temps; }
    SimWeather& weather() { return *m_weather; }
    SimClock& clock() { return m_clock; }
    // Devices, for fault injection.
    SimAuxEncoder& aux(int i) { return *m_aux[i]; }
    SimMainEncoder& mainEncoder(int i) { return *m_main[i]; }
    SimJackDrive& drive(int i) { return *m_drives[i]; }
    SimLimitSwitches& limits() { return *m_limits; }
    // ACU failures (fault campaign): Frozen, the process stopped (SIGSTOP: no receive, tick or
    // transmit, its sockets stay); Killed, gone (its endpoints detached); LoopStopped, its SYNC and
    // PDOs stop while its heartbeat runs. The nodes, the HPC and the plants go on.
    enum class AcuFailure : std::uint8_t { None, Frozen, Killed, LoopStopped };
    void setAcuFailure(AcuFailure f);
    AcuFailure acuFailure() const { return m_acu_failure; }
    // The servo bug after the supervisor (canopen with hpc): jack `jack` (-1: all) gets the bug.
    void setRunaway(int jack, RunawayDrive::Bug bug);
    // The deterministic CPU timer (SimConfig::real_cpu_timer = false): charge() it to inject overruns.
    SimCpuTimer& simCpu() { return m_sim_cpu; }
    // The CANopen link (nullptr unless SimConfig::canopen): nodes, buses and the master, for faults.
    SimCanopenLink* canopen() { return m_link.get(); }
    const kin::Geometry& trueGeometry() const { return m_true; }
    std::array<JackPlant, 6>& plants() { return m_plants; }
    // Mean wind from now on (scenario `wind`, --wind): the gusts are drawn again from the seed.
    void setWind(double speed_mps, double from_deg);
    const WindField& wind() const { return m_wind; }

private:
    void updateTruth();
    void applyLoads();  // realistic plant: gravity and wind on the platform -> jack loads, anemometer
    kin::Lengths trueLengths(const kin::Pose& near);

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
    std::unique_ptr<SimCanopenLink> m_link;
    std::array<RunawayDrive, 6> m_runaway;
    AcuFailure m_acu_failure = AcuFailure::None;
    std::unique_ptr<SimTemperatures> m_temps;
    std::unique_ptr<SimWeather> m_weather;
    std::unique_ptr<corr::CorrectionBuffer> m_corrections;
    std::unique_ptr<fw::Controller> m_ctrl;
    std::unique_ptr<LockstepBoard> m_acu_board;
    std::unique_ptr<fw::Acu> m_acu;
    std::unique_ptr<kin::ForwardKinematics> m_true_fk;
    kin::FkWarm m_true_warm;  // updateTruth's FK: the true pose followed tick by tick
    Truth m_truth;
    std::uint32_t m_tick = 0;
    WindField m_wind;
    double m_wind_t0 = 0;  // s: when the present wind field started
    std::unique_ptr<kin::ForwardKinematics> m_seen_fk;
    kin::FkWarm m_seen_warm;
    kin::Pose m_seen_pose;
};

}  // namespace sim
