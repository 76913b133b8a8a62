#include "firmware/canopen/node_config.hpp"

#include "firmware/canopen/pdo.hpp"

namespace fw {
namespace canopen {

namespace {
constexpr std::uint32_t kCobInvalid = 0x80000000u;  // bit 31 of a PDO COB-ID: PDO not valid

// Disable, set type, remap, re-enable: the order CiA 301 requires for changing a mapping.
template <std::size_t N>
void mapPdo(NodeConfig& c, std::uint16_t comm, std::uint16_t map, std::uint32_t cob, const std::uint32_t (&entries)[N],
            std::uint8_t type = 1) {
    c.add(comm, 1, 4, kCobInvalid | cob);
    c.add(comm, 2, 1, type);  // synchronous, every `type`-th SYNC
    c.add(map, 0, 1, 0);
    for (std::size_t i = 0; i < N; ++i) c.add(map, static_cast<std::uint8_t>(i + 1), 4, entries[i]);
    c.add(map, 0, 1, static_cast<std::uint32_t>(N));
    c.add(comm, 1, 4, cob);
}

void common(std::uint8_t node, const char* name, std::uint32_t product, const BusTiming& t, NodeConfig& c) {
    c = NodeConfig{};
    c.id = node;
    c.name = name;
    c.vendor_id = kVendorId;
    c.product_code = product;
    c.heartbeat_ms = t.node_heartbeat_ms;
    c.add(0x1017, 0, 2, t.node_heartbeat_ms);
}
}  // namespace

void driveNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& c) {
    common(node, "drive", kProductDrive, t, c);
    c.add(0x1016, 1, 4, (static_cast<std::uint32_t>(t.master_id) << 16) | t.master_heartbeat_timeout_ms);
    c.add(0x1006, 0, 4, t.sync_period_us);
    c.add(0x1007, 0, 4, t.sync_window_us);
    c.add(kObjAbortConnection, 0, 2, static_cast<std::uint16_t>(t.comm_loss_reaction));
    c.add(kObjQuickStopOption, 0, 2, static_cast<std::uint16_t>(t.quick_stop_option));
    c.add(kObjModes, 0, 1, static_cast<std::uint8_t>(kModeCsv));
    mapPdo(c, 0x1400, 0x1600, kCobRpdo1 + node, kDriveRpdoMap);
    mapPdo(c, 0x1800, 0x1A00, kCobTpdo1 + node, kDriveTpdoMap);
    // The other PDOs off (drives ship with default mappings enabled).
    c.add(0x1401, 1, 4, kCobInvalid | (kCobRpdo2 + node));
    c.add(0x1402, 1, 4, kCobInvalid | (kCobRpdo3 + node));
    c.add(0x1403, 1, 4, kCobInvalid | (kCobRpdo4 + node));
    c.add(0x1801, 1, 4, kCobInvalid | (kCobTpdo2 + node));
    c.add(0x1802, 1, 4, kCobInvalid | (kCobTpdo3 + node));
    c.add(0x1803, 1, 4, kCobInvalid | (kCobTpdo4 + node));
}

void encoderNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& c) {
    common(node, "encoder", kProductEncoder, t, c);
    mapPdo(c, 0x1800, 0x1A00, kCobTpdo1 + node, kEncoderTpdoMap);
    c.add(0x1801, 1, 4, kCobInvalid | (kCobTpdo2 + node));
}

void ioNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& c) {
    common(node, "io", kProductIo, t, c);
    mapPdo(c, 0x1800, 0x1A00, kCobTpdo1 + node, kIoTpdoMap);
    c.add(0x1801, 1, 4, kCobInvalid | (kCobTpdo2 + node));
}

void sensorNodeConfig(std::uint8_t node, const BusTiming& t, NodeConfig& c) {
    common(node, "sensors", kProductSensors, t, c);
    c.tpdos_on_rpdo_cobs = true;  // TPDO5-7 use the RPDO1-3 COB-IDs of this node
    for (int k = 0; k < kSensorTpdos; ++k) {
        std::uint32_t map[kSensorChannelsPerTpdo];
        for (int j = 0; j < kSensorChannelsPerTpdo; ++j)
            map[j] = mapEntry(kObjAnalogInputs, static_cast<std::uint8_t>(1 + k * kSensorChannelsPerTpdo + j), 16);
        mapPdo(c, static_cast<std::uint16_t>(0x1800 + k), static_cast<std::uint16_t>(0x1A00 + k), sensorTpdoCob(node, k),
               map, kSensorTransmissionType);
    }
}

}  // namespace canopen
}  // namespace fw
