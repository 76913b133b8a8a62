// The configuration the master writes by SDO to each kind of node at boot (docs/can.md lists every
// object), the node-id plan of the mount, and the identities the master expects (0x1018).
#pragma once
#include <cstdint>
#include "firmware/canopen/master.hpp"

namespace fw {
namespace canopen {

// Node ids: can0 drives 1-6 (jack i = node 1 + i); can1 aux encoders 0x11-0x16, I/O node 0x20,
// sensor node 0x21 (temperatures, weather).
constexpr std::uint8_t kDriveNodeBase = 0x01;
constexpr std::uint8_t kEncoderNodeBase = 0x11;
constexpr std::uint8_t kIoNode = 0x20;
constexpr std::uint8_t kSensorNode = 0x21;
// The node ids of one mount (the plan above unless its configuration names others).
struct NodeIds {
    std::uint8_t drive[6] = {kDriveNodeBase + 0, kDriveNodeBase + 1, kDriveNodeBase + 2,
                             kDriveNodeBase + 3, kDriveNodeBase + 4, kDriveNodeBase + 5};
    std::uint8_t encoder[6] = {kEncoderNodeBase + 0, kEncoderNodeBase + 1, kEncoderNodeBase + 2,
                               kEncoderNodeBase + 3, kEncoderNodeBase + 4, kEncoderNodeBase + 5};
    std::uint8_t io = kIoNode;
    std::uint8_t sensor = kSensorNode;
};

// Identities (0x1018:01 vendor, :02 product) of the mount's nodes; the simulated nodes report these.
constexpr std::uint32_t kVendorId = 0x00A1B1BA;
constexpr std::uint32_t kProductDrive = 0x00000402, kProductEncoder = 0x00000406, kProductIo = 0x00000401,
                        kProductSensors = 0x00010401;

struct BusTiming {
    std::uint32_t sync_period_us = 5000;   // 0x1006 on the nodes (the master's tick)
    std::uint32_t sync_window_us = 2000;   // 0x1007: synchronous PDOs must be sent within this after SYNC
    std::uint16_t node_heartbeat_ms = 50;  // 0x1017 on every node
    std::uint8_t master_id = 0x7F;
    std::uint16_t master_heartbeat_timeout_ms = 125;  // 0x1016:01 on the drives (2.5 master periods of 50 ms)
    std::int16_t comm_loss_reaction = 3;   // 0x6007: 3 = quick stop on communication loss
    std::int16_t quick_stop_option = 2;    // 0x605A: 2 = quick-stop ramp, then Switch on disabled
};

// Fill cfg for one node (id, name, identity, heartbeat and the SDO write list).
void driveNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& cfg);
void encoderNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& cfg);
void ioNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& cfg);
void sensorNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& cfg);

}  // namespace canopen
}  // namespace fw
