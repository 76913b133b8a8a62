// CANopen (CiA 301) frame layouts: COB-IDs, NMT, SYNC, heartbeat, EMCY and expedited SDO encode/decode,
// SDO abort codes and their texts. Pure functions on hal::CanFrame; every decoder checks DLC and ranges.
#pragma once
#include <cstdint>
#include <cstring>
#include "hal/can.hpp"

namespace fw {
namespace canopen {

// Function codes of the predefined connection set (11-bit COB-ID = function code + node id).
constexpr std::uint32_t kCobNmt = 0x000;
constexpr std::uint32_t kCobSync = 0x080;
constexpr std::uint32_t kCobEmcy = 0x080;  // + node id 1..127
constexpr std::uint32_t kCobTpdo1 = 0x180, kCobRpdo1 = 0x200, kCobTpdo2 = 0x280, kCobRpdo2 = 0x300;
constexpr std::uint32_t kCobTpdo3 = 0x380, kCobRpdo3 = 0x400, kCobTpdo4 = 0x480, kCobRpdo4 = 0x500;
constexpr std::uint32_t kCobSdoTx = 0x580;  // server -> client (replies)
constexpr std::uint32_t kCobSdoRx = 0x600;  // client -> server (requests)
constexpr std::uint32_t kCobHeartbeat = 0x700;

constexpr bool validNodeId(std::uint32_t id) { return id >= 1 && id <= 127; }
constexpr std::uint8_t nodeOf(std::uint32_t cob) { return static_cast<std::uint8_t>(cob & 0x7F); }
constexpr std::uint32_t functionOf(std::uint32_t cob) { return cob & 0x780; }

// Little-endian helpers (CANopen is little-endian on the wire).
inline void putU16(std::uint8_t* p, std::uint16_t v) { p[0] = static_cast<std::uint8_t>(v); p[1] = static_cast<std::uint8_t>(v >> 8); }
inline void putU32(std::uint8_t* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
// 8 bytes as one little-endian word (a PDO's payload): one load / store on a little-endian host.
inline void putU64(std::uint8_t* p, std::uint64_t v) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    std::memcpy(p, &v, sizeof v);
#else
    for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
#endif
}
inline std::uint64_t getU64(const std::uint8_t* p) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    std::uint64_t v;
    std::memcpy(&v, p, sizeof v);
    return v;
#else
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
    return v;
#endif
}
inline std::uint16_t getU16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
inline std::uint32_t getU32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// --- NMT ---
enum class NmtCommand : std::uint8_t {
    Start = 0x01,
    Stop = 0x02,
    PreOperational = 0x80,
    ResetNode = 0x81,
    ResetCommunication = 0x82,
};
// NMT states as a heartbeat reports them.
enum class NmtState : std::uint8_t {
    BootUp = 0x00,
    Stopped = 0x04,
    Operational = 0x05,
    PreOperational = 0x7F,
    Unknown = 0xFF,  // not a wire value: nothing heard yet
};
const char* nmtStateName(NmtState s);
const char* nmtCommandName(NmtCommand c);

// COB-ID 0x000, DLC 2: [command, node] (node 0 = all nodes).
hal::CanFrame nmtFrame(NmtCommand cmd, std::uint8_t node);
bool decodeNmt(const hal::CanFrame& f, NmtCommand& cmd, std::uint8_t& node);

// COB-ID 0x080, DLC 0 (no counter).
hal::CanFrame syncFrame();
// Inline (every node tests every frame): 11-bit 0x080, no RTR/error flag, DLC 0.
constexpr bool isSync(const hal::CanFrame& f) {
    return (f.id & (hal::CanFrame::kExtFlag | hal::CanFrame::kRtrFlag | hal::CanFrame::kErrFlag | hal::CanFrame::kStdMask)) ==
               kCobSync && f.dlc == 0;
}

// COB-ID 0x700 + node, DLC 1: [state] (bit 7 is the toggle bit of node guarding: must be 0 here).
hal::CanFrame heartbeatFrame(std::uint8_t node, NmtState s);
bool decodeHeartbeat(const hal::CanFrame& f, std::uint8_t& node, NmtState& s);

// --- EMCY: COB-ID 0x080 + node, DLC 8: error code (u16), error register (0x1001), 5 vendor bytes ---
struct Emcy {
    std::uint16_t code = 0;  // 0x0000 = error reset / no error
    std::uint8_t error_register = 0;
    std::uint8_t vendor[5] = {};
};
hal::CanFrame emcyFrame(std::uint8_t node, const Emcy& e);
bool decodeEmcy(const hal::CanFrame& f, std::uint8_t& node, Emcy& e);
const char* emcyCodeText(std::uint16_t code);

// --- SDO, expedited transfers only (values of 1..4 bytes) ---
enum class SdoKind : std::uint8_t {
    DownloadRequest,   // client: write index/sub = value (size bytes)
    DownloadResponse,  // server: write done
    UploadRequest,     // client: read index/sub
    UploadResponse,    // server: value (size bytes; size 0 = size not indicated, 4 bytes taken)
    Abort,             // either side: abort_code
};
struct SdoMessage {
    SdoKind kind = SdoKind::Abort;
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::uint8_t size = 0;  // 1..4 for expedited data
    std::uint32_t value = 0;
    std::uint32_t abort_code = 0;
};
// Requests go to 0x600 + node, replies come from 0x580 + node; all are DLC 8.
hal::CanFrame sdoRequestFrame(std::uint8_t node, const SdoMessage& m);
hal::CanFrame sdoReplyFrame(std::uint8_t node, const SdoMessage& m);
// from_server: decode as a reply (0x580 + node) or as a request (0x600 + node). False for a frame that
// is not a well-formed expedited SDO of that direction (segmented and block transfers included).
bool decodeSdo(const hal::CanFrame& f, bool from_server, std::uint8_t& node, SdoMessage& m);

// Abort codes (CiA 301 table 22) this project uses or may see.
namespace sdo_abort {
constexpr std::uint32_t kToggle = 0x05030000, kTimeout = 0x05040000, kCommand = 0x05040001,
                        kUnsupportedAccess = 0x06010000, kWriteOnly = 0x06010001, kReadOnly = 0x06010002,
                        kNoObject = 0x06020000, kNoMap = 0x06040041, kMapLength = 0x06040042,
                        kParamIncompatible = 0x06040043, kHardware = 0x06060000, kLengthMismatch = 0x06070010,
                        kLengthHigh = 0x06070012, kLengthLow = 0x06070013, kNoSub = 0x06090011,
                        kValueRange = 0x06090030, kValueHigh = 0x06090031, kValueLow = 0x06090032,
                        kGeneral = 0x08000000, kStore = 0x08000020, kDeviceState = 0x08000022;
}  // namespace sdo_abort
const char* sdoAbortText(std::uint32_t code);

}  // namespace canopen
}  // namespace fw
