// The fixed PDO plan of the mount (docs/can.md): drive RPDO1/TPDO1 (CiA 402), aux encoder TPDO1
// (CiA 406), I/O node TPDO1 (CiA 401), their encode/decode, and the mapping entries written at
// configuration; the sensor node's analogue channels (temperatures, weather) and their scaling. Every
// PDO is synchronous (type 1: sampled / applied at each SYNC) except the sensor node's (every 20th SYNC).
#pragma once
#include <cstdint>
#include "hal/can.hpp"
#include "hal/limit_switches.hpp"

namespace fw {
namespace canopen {

// Mapping entry value of 0x16xx / 0x1Axx: index << 16 | sub << 8 | length in bits.
constexpr std::uint32_t mapEntry(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
    return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}

// CiA 402 objects.
constexpr std::uint16_t kObjControlword = 0x6040, kObjStatusword = 0x6041, kObjModes = 0x6060,
                        kObjModesDisplay = 0x6061, kObjPositionActual = 0x6064, kObjTargetVelocity = 0x60FF,
                        kObjAbortConnection = 0x6007, kObjQuickStopOption = 0x605A;
constexpr std::int8_t kModeCsv = 9;  // cyclic synchronous velocity
// CiA 406 / 401 objects.
constexpr std::uint16_t kObjEncoderPosition = 0x6004, kObjDigitalInputs = 0x6000;

// Drive RPDO1 (master -> drive, 0x200 + node), DLC 7: controlword u16 | target velocity i32
// (main encoder counts/s) | modes of operation i8.
constexpr std::uint8_t kDriveRpdoDlc = 7;
constexpr std::uint32_t kDriveRpdoMap[3] = {mapEntry(kObjControlword, 0, 16), mapEntry(kObjTargetVelocity, 0, 32),
                                            mapEntry(kObjModes, 0, 8)};
struct DriveRpdo {
    std::uint16_t controlword = 0;
    std::int32_t target_velocity = 0;
    std::int8_t mode = kModeCsv;
};
hal::CanFrame encodeDriveRpdo(std::uint8_t node, const DriveRpdo& p);
bool decodeDriveRpdo(const hal::CanFrame& f, DriveRpdo& p);

// Drive TPDO1 (drive -> master, 0x180 + node), DLC 7: statusword u16 | position actual i32 (main
// encoder counts) | modes of operation display i8.
constexpr std::uint8_t kDriveTpdoDlc = 7;
constexpr std::uint32_t kDriveTpdoMap[3] = {mapEntry(kObjStatusword, 0, 16), mapEntry(kObjPositionActual, 0, 32),
                                            mapEntry(kObjModesDisplay, 0, 8)};
struct DriveTpdo {
    std::uint16_t statusword = 0;
    std::int32_t position = 0;
    std::int8_t mode_display = 0;
};
hal::CanFrame encodeDriveTpdo(std::uint8_t node, const DriveTpdo& p);
bool decodeDriveTpdo(const hal::CanFrame& f, DriveTpdo& p);

// Encoder TPDO1 (0x180 + node), DLC 4: position value u32 (0x6004, aux encoder counts).
constexpr std::uint8_t kEncoderTpdoDlc = 4;
constexpr std::uint32_t kEncoderTpdoMap[1] = {mapEntry(kObjEncoderPosition, 0, 32)};
hal::CanFrame encodeEncoderTpdo(std::uint8_t node, std::uint32_t position);
bool decodeEncoderTpdo(const hal::CanFrame& f, std::uint32_t& position);

// I/O TPDO1 (0x180 + node), DLC 4: digital inputs 0x6000 sub 1..4, one byte each. The switches are
// normally closed and a wire bit is 1 while its loop is closed (healthy): an all-zero frame (every loop
// open, or a dead input card) reads as everything tripped.
//   byte 0: u-joints 0-7 (bit j = joint j), byte 1: u-joints 8-11 in bits 0-3 (bits 4-7 unused, 1),
//   byte 2: jack retracted-end switches, bit i = jack i (bits 6-7 unused, 1),
//   byte 3: jack extended-end switches in bits 0-5, bit 7 the e-stop loop (bit 6 unused, 1).
constexpr std::uint8_t kIoTpdoDlc = 4;
constexpr std::uint32_t kIoTpdoMap[4] = {mapEntry(kObjDigitalInputs, 1, 8), mapEntry(kObjDigitalInputs, 2, 8),
                                         mapEntry(kObjDigitalInputs, 3, 8), mapEntry(kObjDigitalInputs, 4, 8)};
hal::CanFrame encodeIoTpdo(std::uint8_t node, const hal::LimitSnapshot& s);
// Fills the masks and estop of s (not valid / timestamp).
bool decodeIoTpdo(const hal::CanFrame& f, hal::LimitSnapshot& s);
// The four wire bytes for a snapshot and back (used by the sim node's object dictionary).
void limitsToWire(const hal::LimitSnapshot& s, std::uint8_t out[4]);
void wireToLimits(const std::uint8_t in[4], hal::LimitSnapshot& s);

// Sensor node (can1, node 0x21): CiA 401 analogue inputs 16-bit, 0x6401:01..1C (INTEGER16), 28
// channels, 4 per TPDO (DLC 8) in 7 TPDOs sent every 20th SYNC (100 ms). TPDO1-4 on the pre-defined
// COB-IDs 0x180/0x280/0x380/0x480 + node, TPDO5-7 on 0x200/0x300/0x400 + node (the node has no RPDOs,
// so its RPDO COB-IDs are free). Channels (1-based sub-index):
//   1 + 3 i + s  jack i (0-5) sensor s (0-2, from the lower end)      0.01 K, 0 = 0 C (centi-Celsius)
//   19-22 cone 0-3, 23 ambient, 24 weather station air temperature    0.01 K, 0 = 0 C
//   25 air pressure 10 Pa (0.1 hPa); 26 relative humidity 0.01 %; 27 wind speed 0.01 m/s;
//   28 wind direction (from, North through East) 0.1 deg, 0..3599.
// 0x8000 (-32768) is "no reading" (open or shorted sensor, station fault): it decodes as invalid, and a
// value that does not fit a channel's range (or NaN) is sent as 0x8000, never clamped.
constexpr std::uint16_t kObjAnalogInputs = 0x6401;
constexpr int kSensorChannels = 28, kSensorTpdos = 7, kSensorChannelsPerTpdo = 4;
constexpr std::uint8_t kSensorTpdoDlc = 8;
constexpr std::uint8_t kSensorTransmissionType = 20;  // every 20th SYNC
constexpr std::int16_t kSensorNoReading = -32768;
constexpr int kSensorChJack0 = 1, kSensorChCone0 = 19, kSensorChAmbient = 23, kSensorChAirTemp = 24,
              kSensorChPressure = 25, kSensorChHumidity = 26, kSensorChWindSpeed = 27, kSensorChWindDir = 28;
constexpr int sensorJackChannel(int jack, int sensor) { return kSensorChJack0 + 3 * jack + sensor; }
// SI value = raw x scale + offset (K, Pa, fraction, m/s, rad); false for 0x8000 or a channel out of 1..28.
bool sensorFromWire(int channel, std::int16_t raw, double& si);
// Nearest raw count; kSensorNoReading for NaN/inf or a value outside the channel's range.
std::int16_t sensorToWire(int channel, double si);
// The resolution of a channel in SI units (half of it is the worst round-trip error).
double sensorResolution(int channel);
// TPDO k (0..6) of the sensor node: COB-ID, and the inverse (-1: not a sensor TPDO of that node).
std::uint32_t sensorTpdoCob(std::uint8_t node, int k);
int sensorTpdoIndex(std::uint8_t node, std::uint32_t cob);

}  // namespace canopen
}  // namespace fw
