// fw::canopen::MountNetwork: the mount's two CANopen buses as one unit for a board file: can0 (six
// CiA 402 drives, their main encoders) and can1 (six CiA 406 aux encoders, the CiA 401 I/O node, the
// CiA 401 sensor node: temperatures and weather), with
// the per-tick order poll -> controller -> cycle (RPDOs, SYNC) and the boot of both buses.
#pragma once
#include <array>
#include <cstdint>
#include "firmware/canopen/cia401_io.hpp"
#include "firmware/canopen/cia401_sensors.hpp"
#include "firmware/canopen/cia402_drive.hpp"
#include "firmware/canopen/cia406_encoder.hpp"
#include "firmware/canopen/hpc_link.hpp"
#include "firmware/canopen/master.hpp"
#include "firmware/canopen/node_config.hpp"
#include "firmware/controller.hpp"

namespace fw {
namespace canopen {

struct NetworkParams {
    BusTiming timing;
    MasterConfig master;
    std::array<hal::EncoderScale, kin::kJackCount> main_scale{};  // per jack (calibration offsets)
    std::array<hal::EncoderScale, kin::kJackCount> aux_scale{};
    bool hpc = false;  // an HPC on can1: its state gates the drives (docs/safety.md, "Two levels")
    NodeIds nodes;
    NetworkParams() {
        main_scale.fill(hal::mainEncoderScale());
        aux_scale.fill(hal::auxEncoderScale());
    }
};

// The servo on this network (ServoConfig): the encoders' TPDOs answer the previous tick's SYNC, so
// a reading is one tick old; the drives apply a synchronous RPDO at the SYNC cycle() sends right
// after it, at once.
inline ServoConfig servoConfig(ServoConfig c = ServoConfig()) {
    c.measure_delay_ticks = 1;
    return c;
}

// Also the node-health source of the safety supervisor (hal::NodeHealth, slots of hal/node_health.hpp).
class MountNetwork final : public hal::NodeHealth {
public:
    MountNetwork(hal::CanBus& can0, hal::CanBus& can1, const NetworkParams& p = NetworkParams());
    MountNetwork(const MountNetwork&) = delete;
    MountNetwork& operator=(const MountNetwork&) = delete;

    void startBoot(std::int64_t now_ns);
    bool bootDone() const { return m_m0.bootDone() && m_m1.bootDone(); }
    bool bootFailed() const { return m_m0.bootFailed() || m_m1.bootFailed(); }
    bool anyLost() const { return m_m0.anyLost() || m_m1.anyLost(); }

    // Start of a tick: receive and dispatch both buses.
    void poll(std::int64_t now_ns);
    // End of a tick (after the controller): RPDOs and SYNC on both buses, heartbeats, timeouts.
    void cycle(std::int64_t now_ns);
    // Safe stop on everything still reachable: zero velocity, quick stop, then NMT stop of all nodes.
    void quickStopAll();
    void stopAllNodes();

    // The devices into a fw::Devices (drives, main, aux, limits, temperatures, weather, node health);
    // the others are left alone.
    void fillDevices(Devices& dev);
    // hal::NodeHealth: drives -> slots 0-5, aux encoders 6-11, I/O node 12 (Master::health()). The
    // sensor node's slot 13 stays absent: its loss reads as invalid sensors (warnings, docs/safety.md).
    void readHealth(hal::NodeHealthSnapshot& out) const override;
    void requestSafetyLevelReset(bool limit_override) override {
        if (m_hpc_fitted) m_hpc.requestReset(limit_override);
    }
    // The operator's reset on the buses: every lost node of both re-booted (Master::rebootLost), or
    // nothing when a bus with lost nodes is down or one of them silent (the bus and the node in why()).
    hal::NodeRecovery recoverNodes() override;
    bool nodesBooting() const override { return m_m0.booting() || m_m1.booting(); }
    // The last refusal of recoverNodes ("can1 bus off", "can1 node 0x11 silent"; "" none).
    const char* recoveryRefusal() const { return m_refusal; }
    // Master::stateName() of bus 0 or 1 (STATUS can=).
    const char* busStateName(int bus) const { return bus == 0 ? m_m0.stateName() : m_m1.stateName(); }
    // No HPC fitted, or it says the envelope is clear (the boot waits for it before the init).
    bool hpcReady() const { return !m_hpc_fitted || m_hpc.clear(m_m1.lastPollNs()); }
    bool hpcFitted() const { return m_hpc_fitted; }
    // Before the boot (a program's option): an HPC on can1 or none.
    void setHpcFitted(bool on) {
        m_hpc_fitted = on;
        m_m1.setForeignListener(on ? &m_hpc : nullptr);
    }
    const HpcLink& hpc() const { return m_hpc; }

    Master& master0() { return m_m0; }
    Master& master1() { return m_m1; }
    Cia402Drive& drive(int i) { return m_drive[static_cast<std::size_t>(i)]; }
    Cia406Encoder& aux(int i) { return m_aux[static_cast<std::size_t>(i)]; }
    Cia401Io& io() { return m_io; }
    Cia401Sensors& sensors() { return m_sensors; }

private:
    Master m_m0, m_m1;
    std::array<Cia402Drive, kin::kJackCount> m_drive;
    std::array<Cia406Encoder, kin::kJackCount> m_aux;
    Cia401Io m_io;
    Cia401Sensors m_sensors;
    hal::CanBus& m_can1;
    bool m_hpc_fitted;
    HpcLink m_hpc;
    // Health slot -> (master, node position in it), filled by the constructor from addNode().
    struct Slot {
        const Master* master = nullptr;  // nullptr: absent
        std::size_t node = 0;
    };
    std::array<Slot, hal::kNodeSlots> m_slots{};
    char m_refusal[48] = {};
};

}  // namespace canopen
}  // namespace fw
