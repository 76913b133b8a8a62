#include "firmware/canopen/pdo.hpp"

#include "firmware/canopen/frames.hpp"

namespace fw {
namespace canopen {

namespace {
bool plainOf(const hal::CanFrame& f, std::uint32_t fn, std::uint8_t dlc) {
    return !f.isExt() && !f.isRtr() && !f.isError() && functionOf(f.cobId()) == fn && validNodeId(nodeOf(f.cobId())) &&
           f.dlc == dlc;
}
}  // namespace

hal::CanFrame encodeDriveRpdo(std::uint8_t node, const DriveRpdo& p) {
    hal::CanFrame f;
    f.id = kCobRpdo1 + (node & 0x7F);
    f.dlc = kDriveRpdoDlc;
    putU16(&f.data[0], p.controlword);
    putU32(&f.data[2], static_cast<std::uint32_t>(p.target_velocity));
    f.data[6] = static_cast<std::uint8_t>(p.mode);
    return f;
}

bool decodeDriveRpdo(const hal::CanFrame& f, DriveRpdo& p) {
    if (!plainOf(f, kCobRpdo1, kDriveRpdoDlc)) return false;
    p.controlword = getU16(&f.data[0]);
    p.target_velocity = static_cast<std::int32_t>(getU32(&f.data[2]));
    p.mode = static_cast<std::int8_t>(f.data[6]);
    return true;
}

hal::CanFrame encodeDriveTpdo(std::uint8_t node, const DriveTpdo& p) {
    hal::CanFrame f;
    f.id = kCobTpdo1 + (node & 0x7F);
    f.dlc = kDriveTpdoDlc;
    putU16(&f.data[0], p.statusword);
    putU32(&f.data[2], static_cast<std::uint32_t>(p.position));
    f.data[6] = static_cast<std::uint8_t>(p.mode_display);
    return f;
}

bool decodeDriveTpdo(const hal::CanFrame& f, DriveTpdo& p) {
    if (!plainOf(f, kCobTpdo1, kDriveTpdoDlc)) return false;
    p.statusword = getU16(&f.data[0]);
    p.position = static_cast<std::int32_t>(getU32(&f.data[2]));
    p.mode_display = static_cast<std::int8_t>(f.data[6]);
    return true;
}

hal::CanFrame encodeEncoderTpdo(std::uint8_t node, std::uint32_t position) {
    hal::CanFrame f;
    f.id = kCobTpdo1 + (node & 0x7F);
    f.dlc = kEncoderTpdoDlc;
    putU32(&f.data[0], position);
    return f;
}

bool decodeEncoderTpdo(const hal::CanFrame& f, std::uint32_t& position) {
    if (!plainOf(f, kCobTpdo1, kEncoderTpdoDlc)) return false;
    position = getU32(&f.data[0]);
    return true;
}

void limitsToWire(const hal::LimitSnapshot& s, std::uint8_t out[4]) {
    const std::uint16_t uj = static_cast<std::uint16_t>(~s.ujoint_mask & hal::kUJointAllMask);
    out[0] = static_cast<std::uint8_t>(uj & 0xFF);
    out[1] = static_cast<std::uint8_t>(0xF0 | (uj >> 8));
    out[2] = static_cast<std::uint8_t>(0xC0 | (~s.jack_low_mask & hal::kJackAllMask));
    out[3] = static_cast<std::uint8_t>(0x40 | (~s.jack_high_mask & hal::kJackAllMask) | (s.estop ? 0x00 : 0x80));
}

void wireToLimits(const std::uint8_t in[4], hal::LimitSnapshot& s) {
    const std::uint16_t closed = static_cast<std::uint16_t>(in[0] | ((in[1] & 0x0F) << 8));
    s.ujoint_mask = static_cast<std::uint16_t>(~closed & hal::kUJointAllMask);
    s.jack_low_mask = static_cast<std::uint8_t>(~in[2] & hal::kJackAllMask);
    s.jack_high_mask = static_cast<std::uint8_t>(~in[3] & hal::kJackAllMask);
    s.estop = (in[3] & 0x80) == 0;
}

hal::CanFrame encodeIoTpdo(std::uint8_t node, const hal::LimitSnapshot& s) {
    hal::CanFrame f;
    f.id = kCobTpdo1 + (node & 0x7F);
    f.dlc = kIoTpdoDlc;
    limitsToWire(s, f.data.data());
    return f;
}

bool decodeIoTpdo(const hal::CanFrame& f, hal::LimitSnapshot& s) {
    if (!plainOf(f, kCobTpdo1, kIoTpdoDlc)) return false;
    wireToLimits(f.data.data(), s);
    return true;
}

namespace {
struct SensorScale {
    double scale, offset, min_si, max_si;  // SI = raw * scale + offset; accepted SI range
};
SensorScale sensorScale(int ch) {
    constexpr double kPi = 3.14159265358979323846;
    if (ch >= kSensorChJack0 && ch <= kSensorChAirTemp) return {0.01, 273.15, 273.15 - 327.67, 273.15 + 327.67};
    if (ch == kSensorChPressure) return {10.0, 0.0, 0.0, 327670.0};
    if (ch == kSensorChHumidity) return {1e-4, 0.0, 0.0, 1.0};
    if (ch == kSensorChWindSpeed) return {0.01, 0.0, 0.0, 327.67};
    return {0.1 * kPi / 180.0, 0.0, 0.0, 2.0 * kPi};  // wind direction
}
}  // namespace

bool sensorFromWire(int channel, std::int16_t raw, double& si) {
    if (channel < 1 || channel > kSensorChannels || raw == kSensorNoReading) return false;
    const SensorScale k = sensorScale(channel);
    si = static_cast<double>(raw) * k.scale + k.offset;
    return true;
}

std::int16_t sensorToWire(int channel, double si) {
    if (channel < 1 || channel > kSensorChannels || !(si == si)) return kSensorNoReading;
    const SensorScale k = sensorScale(channel);
    if (!(si >= k.min_si && si <= k.max_si)) return kSensorNoReading;
    double r = (si - k.offset) / k.scale;
    r = r < 0 ? r - 0.5 : r + 0.5;
    long v = static_cast<long>(r);
    if (channel == kSensorChWindDir && v >= 3600) v -= 3600;  // 360.0 deg is 0.0 deg
    if (v <= -32768 || v > 32767) return kSensorNoReading;
    return static_cast<std::int16_t>(v);
}

double sensorResolution(int channel) { return sensorScale(channel).scale; }

std::uint32_t sensorTpdoCob(std::uint8_t node, int k) {
    const std::uint32_t base = k < 4 ? kCobTpdo1 + 0x100u * static_cast<std::uint32_t>(k)
                                     : kCobRpdo1 + 0x100u * static_cast<std::uint32_t>(k - 4);
    return base + (node & 0x7Fu);
}

int sensorTpdoIndex(std::uint8_t node, std::uint32_t cob) {
    for (int k = 0; k < kSensorTpdos; ++k)
        if (sensorTpdoCob(node, k) == cob) return k;
    return -1;
}

}  // namespace canopen
}  // namespace fw
