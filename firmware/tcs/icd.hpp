// The TCS interface control document (docs/icd.md) as code: one command line -> a Request (or an
// error code and reason), without heap, into fixed buffers; reply and status-line formatting.
#pragma once
#include <cstddef>
#include <cstdint>

namespace fw {
namespace tcs {

constexpr std::size_t kMaxLine = 256;    // bytes of one command line, without the line end
constexpr std::size_t kMaxReply = 1024;  // bytes of one reply or status line, with "\r\n"
constexpr std::size_t kMaxPath = 200;    // bytes of a path argument (CORR LOAD)
constexpr std::size_t kMaxReason = 160;  // bytes of an error reason

// Error codes of `ERR <code> <reason>` (docs/icd.md, "Errors").
enum class ErrCode : std::uint8_t {
    None = 0,
    Unknown = 10,       // unknown command or keyword
    Syntax = 11,        // wrong number of arguments, missing or extra keyword
    NotANumber = 12,    // an argument is not a finite decimal number
    OutOfRange = 13,    // a number outside its documented range
    TooLong = 14,       // line over kMaxLine bytes
    BadChar = 15,       // a byte outside printable ASCII
    NotAllowed = 20,    // the client is outside the allowlist: status only
    Local = 21,         // the ACU is under local control
    RateLimited = 30,   // more commands than the per-client rate allows
    Busy = 31,          // the controller's command queue is full; retry
    NotAvailable = 40,  // the command is defined here but this ACU cannot execute it yet
    Rejected = 50,      // the controller refused it (reason: the controller's CommandResult)
    NotReady = 51,      // the controller has no position yet
};

enum class Op : std::uint8_t {
    Ping, Status, Subscribe, Quit,
    Preset, Track, ProtrackClear, ProtrackLoad, ProtrackAppend, ProtrackStart,
    Offset, Stow, Neutral, Stop,
    CorrSwitch, CorrMode, CorrLoad, Dut1, Site, Reset, Control, SimFault,
    Info, Sync, Guide,
};
// The ICD's verb of an operation ("PRESET", "PROTRACK LOAD", ...).
const char* opName(Op op);
// Whether the command may move the mount or change a setting (refused outside the allowlist).
bool opChangesState(Op op);

enum class TrackFrame : std::uint8_t { RaDec, HaDec, AzEl };
enum class PolMode : std::uint8_t { Hexpol, Skypol };

// One parsed command. Angles in rad, times in s, unless the name says otherwise.
struct Request {
    Op op = Op::Ping;
    // Preset / Track / Offset / Protrack point
    double az = 0, el = 0, hexpol = 0;  // rad (Preset, Track AZEL, Protrack point, Offset dhexpol)
    TrackFrame frame = TrackFrame::RaDec;
    double ra = 0, ha = 0, dec = 0;     // rad
    double pmra_masyr = 0, pmdec_masyr = 0;  // mu_alpha* (with cos dec) and mu_delta, mas/yr
    PolMode pol = PolMode::Hexpol;
    double pol_value = 0;               // rad: the constant hexpol or skypol
    double utc_s = 0;                   // s since 1970 (Protrack point time; Protrack start, 0 = now)
    double daz = 0, del = 0;            // rad (Offset, Guide)
    bool sync_clear = false;            // Sync: SYNC CLEAR (else SYNC RADEC ra dec)
    double rate_hz = 0;                 // Subscribe
    unsigned corr_bits = 0;             // CorrSwitch: corr:: enable bits
    bool on = false;                    // CorrSwitch on/off; Control: true = remote
    bool optical = false;               // CorrMode
    double dut1_s = 0;
    double lat = 0, lon = 0, height_m = 0;  // Site
    int jack = 0;                       // SimFault: 1..6
    unsigned fault_code = 0;            // SimFault: 16-bit drive fault code
    char path[kMaxPath + 1] = {};       // CorrLoad
};

struct ParseError {
    ErrCode code = ErrCode::None;
    char reason[kMaxReason] = {};
};

// Parses one line (without its line end; a trailing '\r' is tolerated). Returns true and fills
// `out`, or false and fills `err` and leaves `out` untouched. Tokens are separated by blanks; verbs
// and keywords are case-insensitive.
bool parseLine(const char* line, std::size_t len, Request& out, ParseError& err);

// A number in the ICD's grammar (docs/icd.md, "Numbers"): [+-]digits[.digits][e[+-]digits], at most
// 32 characters, finite. False (value unchanged) otherwise. Scenario files use the same grammar.
bool parseDecimal(const char* text, double& value);

// "ERR <code> <reason>\r\n" into buf (truncated to fit); returns the length written.
std::size_t formatError(char* buf, std::size_t cap, ErrCode code, const char* reason);

}  // namespace tcs
}  // namespace fw
