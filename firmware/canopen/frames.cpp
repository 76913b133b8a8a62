#include "firmware/canopen/frames.hpp"

namespace fw {
namespace canopen {

const char* nmtStateName(NmtState s) {
    switch (s) {
        case NmtState::BootUp: return "BootUp";
        case NmtState::Stopped: return "Stopped";
        case NmtState::Operational: return "Operational";
        case NmtState::PreOperational: return "PreOperational";
        case NmtState::Unknown: return "Unknown";
    }
    return "?";
}

const char* nmtCommandName(NmtCommand c) {
    switch (c) {
        case NmtCommand::Start: return "Start";
        case NmtCommand::Stop: return "Stop";
        case NmtCommand::PreOperational: return "PreOperational";
        case NmtCommand::ResetNode: return "ResetNode";
        case NmtCommand::ResetCommunication: return "ResetCommunication";
    }
    return "?";
}

hal::CanFrame nmtFrame(NmtCommand cmd, std::uint8_t node) {
    hal::CanFrame f;
    f.id = kCobNmt;
    f.dlc = 2;
    f.data[0] = static_cast<std::uint8_t>(cmd);
    f.data[1] = node;
    return f;
}

bool decodeNmt(const hal::CanFrame& f, NmtCommand& cmd, std::uint8_t& node) {
    if (f.isExt() || f.isRtr() || f.isError() || f.cobId() != kCobNmt || f.dlc != 2 || f.data[1] > 127) return false;
    switch (f.data[0]) {
        case 0x01: case 0x02: case 0x80: case 0x81: case 0x82: break;
        default: return false;
    }
    cmd = static_cast<NmtCommand>(f.data[0]);
    node = f.data[1];
    return true;
}

hal::CanFrame syncFrame() {
    hal::CanFrame f;
    f.id = kCobSync;
    f.dlc = 0;
    return f;
}

hal::CanFrame heartbeatFrame(std::uint8_t node, NmtState s) {
    hal::CanFrame f;
    f.id = kCobHeartbeat + (node & 0x7F);
    f.dlc = 1;
    f.data[0] = static_cast<std::uint8_t>(s);
    return f;
}

bool decodeHeartbeat(const hal::CanFrame& f, std::uint8_t& node, NmtState& s) {
    if (f.isExt() || f.isRtr() || f.isError() || functionOf(f.cobId()) != kCobHeartbeat || f.dlc != 1) return false;
    const std::uint8_t n = nodeOf(f.cobId());
    if (!validNodeId(n)) return false;
    switch (f.data[0]) {
        case 0x00: case 0x04: case 0x05: case 0x7F: break;
        default: return false;
    }
    node = n;
    s = static_cast<NmtState>(f.data[0]);
    return true;
}

hal::CanFrame emcyFrame(std::uint8_t node, const Emcy& e) {
    hal::CanFrame f;
    f.id = kCobEmcy + (node & 0x7F);
    f.dlc = 8;
    putU16(&f.data[0], e.code);
    f.data[2] = e.error_register;
    for (int i = 0; i < 5; ++i) f.data[static_cast<std::size_t>(3 + i)] = e.vendor[i];
    return f;
}

bool decodeEmcy(const hal::CanFrame& f, std::uint8_t& node, Emcy& e) {
    if (f.isExt() || f.isRtr() || f.isError() || functionOf(f.cobId()) != kCobEmcy || f.dlc != 8) return false;
    const std::uint8_t n = nodeOf(f.cobId());
    if (!validNodeId(n)) return false;  // 0x080 itself is SYNC
    node = n;
    e.code = getU16(&f.data[0]);
    e.error_register = f.data[2];
    for (int i = 0; i < 5; ++i) e.vendor[i] = f.data[static_cast<std::size_t>(3 + i)];
    return true;
}

const char* emcyCodeText(std::uint16_t code) {
    if (code == 0x0000) return "error reset or no error";
    switch (code >> 12) {
        case 0x1: return "generic error";
        case 0x2: return "current";
        case 0x3: return "voltage";
        case 0x4: return "temperature";
        case 0x5: return "device hardware";
        case 0x6: return "device software";
        case 0x7: return "additional modules";
        case 0x8:
            if (code == 0x8110) return "CAN overrun";
            if (code == 0x8120) return "CAN error passive";
            if (code == 0x8130) return "life guard or heartbeat error";
            if (code == 0x8140) return "recovered from bus off";
            if ((code & 0xFF00) == 0x8600) return "positioning controller (following error)";
            return "monitoring / communication";
        case 0x9: return "external error";
        case 0xF: return "additional functions / device specific";
        default: return "unknown error code";
    }
}

namespace {
bool plain(const hal::CanFrame& f) { return !f.isExt() && !f.isRtr() && !f.isError() && f.dlc == 8; }

hal::CanFrame sdoFrame(std::uint32_t cob, const SdoMessage& m, bool from_server) {
    hal::CanFrame f;
    f.id = cob;
    f.dlc = 8;
    std::uint8_t cs = 0;
    std::uint32_t payload = 0;
    const std::uint8_t size = m.size >= 1 && m.size <= 4 ? m.size : 4;
    switch (m.kind) {
        case SdoKind::DownloadRequest:
            cs = static_cast<std::uint8_t>(0x20 | ((4 - size) << 2) | 0x03);
            payload = m.value;
            break;
        case SdoKind::DownloadResponse: cs = 0x60; break;
        case SdoKind::UploadRequest: cs = 0x40; break;
        case SdoKind::UploadResponse:
            cs = m.size >= 1 && m.size <= 4 ? static_cast<std::uint8_t>(0x40 | ((4 - size) << 2) | 0x03) : 0x42;
            payload = m.value;
            break;
        case SdoKind::Abort:
            cs = 0x80;
            payload = m.abort_code;
            break;
    }
    (void)from_server;
    f.data[0] = cs;
    putU16(&f.data[1], m.index);
    f.data[3] = m.sub;
    if (m.kind == SdoKind::DownloadRequest || m.kind == SdoKind::UploadResponse) {
        // Unused bytes of a short value are zero (CiA 301: "undefined"; zero keeps logs reproducible).
        const std::uint32_t mask = size == 4 ? 0xFFFFFFFFu : ((1u << (8 * size)) - 1u);
        payload &= mask;
    }
    putU32(&f.data[4], payload);
    return f;
}
}  // namespace

hal::CanFrame sdoRequestFrame(std::uint8_t node, const SdoMessage& m) { return sdoFrame(kCobSdoRx + (node & 0x7F), m, false); }
hal::CanFrame sdoReplyFrame(std::uint8_t node, const SdoMessage& m) { return sdoFrame(kCobSdoTx + (node & 0x7F), m, true); }

bool decodeSdo(const hal::CanFrame& f, bool from_server, std::uint8_t& node, SdoMessage& m) {
    if (!plain(f)) return false;
    const std::uint32_t fn = functionOf(f.cobId());
    if (fn != (from_server ? kCobSdoTx : kCobSdoRx)) return false;
    const std::uint8_t n = nodeOf(f.cobId());
    if (!validNodeId(n)) return false;
    SdoMessage r;
    const std::uint8_t cs = f.data[0];
    r.index = getU16(&f.data[1]);
    r.sub = f.data[3];
    const std::uint32_t payload = getU32(&f.data[4]);
    if (cs == 0x80) {
        r.kind = SdoKind::Abort;
        r.abort_code = payload;
    } else if (from_server) {
        if (cs == 0x60) {
            r.kind = SdoKind::DownloadResponse;
        } else if ((cs & 0xF0) == 0x40 && (cs & 0x02)) {  // expedited upload response
            r.kind = SdoKind::UploadResponse;
            r.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 0;
            const std::uint8_t sz = r.size ? r.size : 4;
            r.value = sz == 4 ? payload : (payload & ((1u << (8 * sz)) - 1u));
        } else {
            return false;  // segmented / block transfers are not used by this master
        }
    } else {
        if ((cs & 0xF0) == 0x20 && (cs & 0x02)) {
            r.kind = SdoKind::DownloadRequest;
            r.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 4;
            r.value = r.size == 4 ? payload : (payload & ((1u << (8 * r.size)) - 1u));
        } else if (cs == 0x40) {
            r.kind = SdoKind::UploadRequest;
        } else {
            return false;
        }
    }
    node = n;
    m = r;
    return true;
}

const char* sdoAbortText(std::uint32_t code) {
    switch (code) {
        case sdo_abort::kToggle: return "toggle bit not alternated";
        case sdo_abort::kTimeout: return "SDO protocol timed out";
        case sdo_abort::kCommand: return "client/server command specifier not valid or unknown";
        case sdo_abort::kUnsupportedAccess: return "unsupported access to an object";
        case sdo_abort::kWriteOnly: return "attempt to read a write only object";
        case sdo_abort::kReadOnly: return "attempt to write a read only object";
        case sdo_abort::kNoObject: return "object does not exist in the object dictionary";
        case sdo_abort::kNoMap: return "object cannot be mapped to the PDO";
        case sdo_abort::kMapLength: return "number and length of mapped objects exceed PDO length";
        case sdo_abort::kParamIncompatible: return "general parameter incompatibility";
        case sdo_abort::kHardware: return "access failed due to a hardware error";
        case sdo_abort::kLengthMismatch: return "data type does not match, length of service parameter does not match";
        case sdo_abort::kLengthHigh: return "data type does not match, length of service parameter too high";
        case sdo_abort::kLengthLow: return "data type does not match, length of service parameter too low";
        case sdo_abort::kNoSub: return "sub-index does not exist";
        case sdo_abort::kValueRange: return "invalid value for parameter";
        case sdo_abort::kValueHigh: return "value of parameter written too high";
        case sdo_abort::kValueLow: return "value of parameter written too low";
        case sdo_abort::kGeneral: return "general error";
        case sdo_abort::kStore: return "data cannot be transferred or stored to the application";
        case sdo_abort::kDeviceState: return "data cannot be transferred because of the present device state";
        default: return "unknown abort code";
    }
}

}  // namespace canopen
}  // namespace fw
