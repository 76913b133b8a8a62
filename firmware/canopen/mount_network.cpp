#include "firmware/canopen/mount_network.hpp"

#include <cstdio>

namespace fw {
namespace canopen {

namespace {
DriveParams driveParams(int i, const NetworkParams& p) {
    DriveParams d;
    d.node = p.nodes.drive[i];
    d.scale = p.main_scale[static_cast<std::size_t>(i)];
    return d;
}
EncoderParams encParams(int i, const NetworkParams& p) {
    EncoderParams e;
    e.node = p.nodes.encoder[i];
    e.scale = p.aux_scale[static_cast<std::size_t>(i)];
    return e;
}
}  // namespace

MountNetwork::MountNetwork(hal::CanBus& can0, hal::CanBus& can1, const NetworkParams& p)
    : m_m0(can0, p.master),
      m_m1(can1, p.master),
      m_drive{{Cia402Drive(driveParams(0, p)), Cia402Drive(driveParams(1, p)), Cia402Drive(driveParams(2, p)),
               Cia402Drive(driveParams(3, p)), Cia402Drive(driveParams(4, p)), Cia402Drive(driveParams(5, p))}},
      m_aux{{Cia406Encoder(encParams(0, p)), Cia406Encoder(encParams(1, p)), Cia406Encoder(encParams(2, p)),
             Cia406Encoder(encParams(3, p)), Cia406Encoder(encParams(4, p)), Cia406Encoder(encParams(5, p))}},
      m_io(p.nodes.io),
      m_sensors(p.nodes.sensor),
      m_can1(can1),
      m_hpc_fitted(p.hpc) {
    if (m_hpc_fitted) m_m1.setForeignListener(&m_hpc);
    NodeConfig c;
    auto slot = [this](std::size_t s, const Master& m, int node) {
        if (node >= 0) m_slots[s] = Slot{&m, static_cast<std::size_t>(node)};
    };
    for (int i = 0; i < kin::kJacks; ++i) {
        driveNodeConfig(p.nodes.drive[i], p.timing, c);
        slot(hal::kSlotDrive0 + static_cast<std::size_t>(i), m_m0, m_m0.addNode(c, &m_drive[static_cast<std::size_t>(i)]));
    }
    for (int i = 0; i < kin::kJacks; ++i) {
        encoderNodeConfig(p.nodes.encoder[i], p.timing, c);
        slot(hal::kSlotAux0 + static_cast<std::size_t>(i), m_m1, m_m1.addNode(c, &m_aux[static_cast<std::size_t>(i)]));
    }
    ioNodeConfig(p.nodes.io, p.timing, c);
    slot(hal::kSlotIo, m_m1, m_m1.addNode(c, &m_io));
    sensorNodeConfig(p.nodes.sensor, p.timing, c);
    m_m1.addNode(c, &m_sensors);
}

void MountNetwork::startBoot(std::int64_t now_ns) {
    m_m0.startBoot(now_ns);
    m_m1.startBoot(now_ns);
}

void MountNetwork::poll(std::int64_t now_ns) {
    m_m0.poll(now_ns);
    m_m1.poll(now_ns);
}

void MountNetwork::cycle(std::int64_t now_ns) {
    m_m0.cycle(now_ns);
    m_m1.cycle(now_ns);
    if (m_hpc_fitted) m_hpc.transmit(m_can1);
}

hal::NodeRecovery MountNetwork::recoverNodes() {
    m_refusal[0] = '\0';
    Master* const m[2] = {&m_m0, &m_m1};
    bool lost = false;
    // All or nothing: every bus with lost nodes must be up and each lost node heard, before either starts.
    for (int b = 0; b < 2; ++b) {
        const bool any = m[b]->anyLost() || m[b]->bootFailed();
        lost = lost || any;
        if (!any) continue;
        if (m[b]->busDown()) {
            std::snprintf(m_refusal, sizeof m_refusal, "%s bus %s", m[b]->bus().name(), m[b]->stateName());
            return hal::NodeRecovery::BusDown;
        }
        if (const std::uint8_t id = m[b]->silentLostNode()) {
            std::snprintf(m_refusal, sizeof m_refusal, "%s node %u silent", m[b]->bus().name(), id);
            return hal::NodeRecovery::NodeSilent;
        }
    }
    if (!lost) return nodesBooting() ? hal::NodeRecovery::Started : hal::NodeRecovery::NothingLost;
    for (int b = 0; b < 2; ++b) (void)m[b]->rebootLost();  // 0 on a bus without lost nodes
    return hal::NodeRecovery::Started;
}

void MountNetwork::quickStopAll() {
    for (auto& d : m_drive) {
        (void)d.setVelocity(0.0);
        (void)d.quickStop();  // refused by a drive not enabled or not reachable: nothing else stops it; the stop cycles repeat
    }
}

void MountNetwork::stopAllNodes() {
    m_m0.sendNmt(NmtCommand::Stop, 0);
    m_m1.sendNmt(NmtCommand::Stop, 0);
}

void MountNetwork::fillDevices(Devices& dev) {
    for (std::size_t i = 0; i < kin::kJackCount; ++i) {
        dev.drives[i] = &m_drive[i];
        dev.main[i] = &m_drive[i];
        dev.aux[i] = &m_aux[i];
    }
    dev.limits = &m_io;
    dev.temperatures = &m_sensors;
    dev.weather = &m_sensors;
    dev.nodes = this;
}

// Every slot written (no temporary snapshot): 13 Master::health() reads per tick through the slot table.
void MountNetwork::readHealth(hal::NodeHealthSnapshot& out) const {
    for (std::size_t s = 0; s < hal::kNodeSlots; ++s) {
        const Slot& sl = m_slots[s];
        if (!sl.master) {
            out.heartbeat_age_ms[s] = hal::kNodeAbsent;
            out.pdo_age_ms[s] = hal::kNodeAbsent;
            out.emcy_code[s] = 0;
            continue;
        }
        const NodeHealthEntry h = sl.master->health(sl.node);
        out.heartbeat_age_ms[s] = h.heartbeat_age_ms;
        out.pdo_age_ms[s] = h.pdo_age_ms;
        out.emcy_code[s] = h.emcy_code;
    }
    if (m_hpc_fitted) m_hpc.fill(out, m_m1.lastPollNs());
    else out.hpc_age_ms = hal::kNodeAbsent;
}

}  // namespace canopen
}  // namespace fw
