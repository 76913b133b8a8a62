#include "firmware/canopen/mount_network.hpp"

namespace fw {
namespace canopen {

namespace {
DriveParams driveParams(int i, const NetworkParams& p) {
    DriveParams d;
    d.node = static_cast<std::uint8_t>(kDriveNodeBase + i);
    d.scale = p.main_scale[static_cast<std::size_t>(i)];
    return d;
}
EncoderParams encParams(int i, const NetworkParams& p) {
    EncoderParams e;
    e.node = static_cast<std::uint8_t>(kEncoderNodeBase + i);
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
      m_io(kIoNode),
      m_sensors(kSensorNode) {
    NodeConfig c;
    for (int i = 0; i < 6; ++i) {
        driveNodeConfig(static_cast<std::uint8_t>(kDriveNodeBase + i), p.timing, c);
        m_m0.addNode(c, &m_drive[static_cast<std::size_t>(i)]);
    }
    for (int i = 0; i < 6; ++i) {
        encoderNodeConfig(static_cast<std::uint8_t>(kEncoderNodeBase + i), p.timing, c);
        m_m1.addNode(c, &m_aux[static_cast<std::size_t>(i)]);
    }
    ioNodeConfig(kIoNode, p.timing, c);
    m_m1.addNode(c, &m_io);
    sensorNodeConfig(kSensorNode, p.timing, c);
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
}

void MountNetwork::quickStopAll() {
    for (auto& d : m_drive) {
        d.setVelocity(0.0);
        d.quickStop();
    }
}

void MountNetwork::stopAllNodes() {
    m_m0.sendNmt(NmtCommand::Stop, 0);
    m_m1.sendNmt(NmtCommand::Stop, 0);
}

void MountNetwork::fillDevices(Devices& dev) {
    for (std::size_t i = 0; i < 6; ++i) {
        dev.drives[i] = &m_drive[i];
        dev.main[i] = &m_drive[i];
        dev.aux[i] = &m_aux[i];
    }
    dev.limits = &m_io;
    dev.temperatures = &m_sensors;
    dev.weather = &m_sensors;
    dev.nodes = this;
}

void MountNetwork::readHealth(hal::NodeHealthSnapshot& out) const {
    out = hal::NodeHealthSnapshot();
    auto put = [&out](std::size_t slot, const Master& m, int id) {
        const int i = m.indexOf(static_cast<std::uint8_t>(id));
        if (i < 0) return;
        const NodeHealthEntry h = m.health(static_cast<std::size_t>(i));
        out.heartbeat_age_ms[slot] = h.heartbeat_age_ms;
        out.pdo_age_ms[slot] = h.pdo_age_ms;
        out.emcy_code[slot] = h.emcy_code;
    };
    for (std::size_t i = 0; i < 6; ++i) {
        put(hal::kSlotDrive0 + i, m_m0, kDriveNodeBase + static_cast<int>(i));
        put(hal::kSlotAux0 + i, m_m1, kEncoderNodeBase + static_cast<int>(i));
    }
    put(hal::kSlotIo, m_m1, kIoNode);
}

}  // namespace canopen
}  // namespace fw
