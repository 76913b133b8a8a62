#include "firmware/tcs/icd.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "corrections/types.hpp"
#include "textio/number.hpp"

namespace fw {
namespace tcs {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kArcsec = kDeg / 3600.0;
constexpr double kHour = 15.0 * kDeg;
constexpr std::size_t kMaxTokens = 12;
constexpr std::size_t kMaxNumberChars = 32;  // bounds strtod's work (and keeps it off the heap)

struct Tokens {
    char buf[kMaxLine + 1];
    const char* t[kMaxTokens];
    std::size_t n = 0;
};

bool ieq(const char* a, const char* b) {
    for (; *a && *b; ++a, ++b) {
        char x = *a, y = *b;
        if (x >= 'a' && x <= 'z') x = static_cast<char>(x - 'a' + 'A');
        if (y >= 'a' && y <= 'z') y = static_cast<char>(y - 'a' + 'A');
        if (x != y) return false;
    }
    return *a == *b;
}

bool fail(ParseError& err, ErrCode code, const char* fmt, const char* a = "", const char* b = "", const char* c = "") {
    err.code = code;
    textio::format(err.reason, sizeof err.reason, fmt, a, b, c);
    return false;
}

// Strict decimal: [+-]digits[.digits][(e|E)[+-]digits]; digits on both sides of a '.' (".5" and
// "120." are refused), no hex, inf, nan.
bool decimal(const char* s, double& v) {
    std::size_t len = std::strlen(s);
    if (len == 0 || len > kMaxNumberChars) return false;
    std::size_t i = 0;
    if (s[i] == '+' || s[i] == '-') ++i;
    std::size_t digits = 0;
    while (s[i] >= '0' && s[i] <= '9') { ++i; ++digits; }
    if (digits == 0) return false;
    if (s[i] == '.') {
        ++i;
        std::size_t frac = 0;
        while (s[i] >= '0' && s[i] <= '9') { ++i; ++frac; }
        if (frac == 0) return false;
    }
    if (s[i] == 'e' || s[i] == 'E') {
        ++i;
        if (s[i] == '+' || s[i] == '-') ++i;
        std::size_t ed = 0;
        while (s[i] >= '0' && s[i] <= '9') { ++i; ++ed; }
        if (ed == 0) return false;
    }
    if (s[i] != '\0') return false;
    return textio::parseDouble(s, len, v);
}

// A number argument in [lo, hi] (inclusive), scaled by `unit` into `out`.
bool number(const char* verb, const char* what, const char* tok, double lo, double hi, const char* unit_name,
            double unit, double& out, ParseError& err) {
    double v = 0;
    if (!decimal(tok, v)) {
        err.code = ErrCode::NotANumber;
        std::snprintf(err.reason, sizeof err.reason, "%s %s '%.40s' is not a finite decimal number", verb, what, tok);
        return false;
    }
    if (!(v >= lo && v <= hi)) {
        err.code = ErrCode::OutOfRange;
        textio::format(err.reason, sizeof err.reason, "%s %s %.40s %s is outside %g..%g %s", verb, what, tok, unit_name, lo,
                      hi, unit_name);
        return false;
    }
    out = v * unit;
    return true;
}

// A whole number in [lo, hi], decimal or 0x hex.
bool integer(const char* verb, const char* what, const char* tok, long lo, long hi, long& out, ParseError& err) {
    std::size_t len = std::strlen(tok);
    bool ok = len > 0 && len <= 12;
    long v = 0;
    if (ok) {
        const bool hex = len > 2 && tok[0] == '0' && (tok[1] == 'x' || tok[1] == 'X');
        for (std::size_t i = hex ? 2 : 0; i < len && ok; ++i) {
            char c = tok[i];
            int d = -1;
            if (c >= '0' && c <= '9') d = c - '0';
            else if (hex && c >= 'a' && c <= 'f') d = c - 'a' + 10;
            else if (hex && c >= 'A' && c <= 'F') d = c - 'A' + 10;
            if (d < 0) ok = false;
            else v = v * (hex ? 16 : 10) + d;
        }
    }
    if (!ok) {
        err.code = ErrCode::NotANumber;
        std::snprintf(err.reason, sizeof err.reason, "%s %s '%.40s' is not a whole number", verb, what, tok);
        return false;
    }
    if (v < lo || v > hi) {
        err.code = ErrCode::OutOfRange;
        std::snprintf(err.reason, sizeof err.reason, "%s %s %.40s is outside %ld..%ld", verb, what, tok, lo, hi);
        return false;
    }
    out = v;
    return true;
}

bool argCount(const char* verb, const Tokens& tk, std::size_t first, std::size_t lo, std::size_t hi, const char* usage,
              ParseError& err) {
    const std::size_t n = tk.n - first;
    if (n >= lo && n <= hi) return true;
    err.code = ErrCode::Syntax;
    textio::format(err.reason, sizeof err.reason, "%s takes %s (got %zu argument%s)", verb, usage, n, n == 1 ? "" : "s");
    return false;
}

struct CorrName {
    const char* name;
    unsigned bits;
};
constexpr CorrName kCorrNames[] = {
    {"PITCH", corr::kPitch}, {"THERMAL", corr::kThermal}, {"ROTATION", corr::kRotation}, {"CONE", corr::kCone},
    {"REFRACTION", corr::kRefraction}, {"OT", corr::kOt}, {"IT", corr::kIt}, {"MODEL", corr::kModel},
    {"ALL", corr::kAllCorrections},
};

bool onOff(const char* verb, const char* tok, bool& on, ParseError& err) {
    if (ieq(tok, "ON")) { on = true; return true; }
    if (ieq(tok, "OFF")) { on = false; return true; }
    return fail(err, ErrCode::Syntax, "%s wants ON or OFF, not '%.40s'", verb, tok);
}

// Angle triple of PRESET / TRACK AZEL / protrack points.
bool azel(const char* verb, const char* a, const char* e, Request& r, ParseError& err) {
    return number(verb, "az", a, -360.0, 360.0, "deg", kDeg, r.az, err) &&
           number(verb, "el", e, 30.0, 90.0, "deg", kDeg, r.el, err);
}

bool parseTrack(const Tokens& tk, Request& r, ParseError& err) {
    const char* verb = "TRACK";
    const char* usage = "RADEC RA_H DEC_DEG [PM PMRA PMDEC] | HADEC HA_H DEC_DEG | AZEL AZ_DEG EL_DEG, then [HEXPOL DEG | SKYPOL DEG]";
    if (tk.n < 4) {
        argCount(verb, tk, 1, 3, 3, usage, err);
        return false;
    }
    std::size_t i = 4;
    if (ieq(tk.t[1], "RADEC")) {
        r.frame = TrackFrame::RaDec;
        if (!number("TRACK RADEC", "ra", tk.t[2], 0.0, 24.0, "h", kHour, r.ra, err)) return false;
        if (r.ra >= 24.0 * kHour) return fail(err, ErrCode::OutOfRange, "TRACK RADEC ra %.40s h must be below 24 h", tk.t[2]);
        if (!number("TRACK RADEC", "dec", tk.t[3], -90.0, 90.0, "deg", kDeg, r.dec, err)) return false;
        if (i < tk.n && ieq(tk.t[i], "PM")) {
            if (i + 2 >= tk.n) return fail(err, ErrCode::Syntax, "TRACK RADEC PM takes PMRA_MASYR PMDEC_MASYR");
            if (!number("TRACK RADEC", "pmra", tk.t[i + 1], -20000.0, 20000.0, "mas/yr", 1.0, r.pmra_masyr, err) ||
                !number("TRACK RADEC", "pmdec", tk.t[i + 2], -20000.0, 20000.0, "mas/yr", 1.0, r.pmdec_masyr, err))
                return false;
            i += 3;
        }
    } else if (ieq(tk.t[1], "HADEC")) {
        r.frame = TrackFrame::HaDec;
        if (!number("TRACK HADEC", "ha", tk.t[2], -12.0, 12.0, "h", kHour, r.ha, err) ||
            !number("TRACK HADEC", "dec", tk.t[3], -90.0, 90.0, "deg", kDeg, r.dec, err))
            return false;
    } else if (ieq(tk.t[1], "AZEL")) {
        r.frame = TrackFrame::AzEl;
        if (!azel("TRACK AZEL", tk.t[2], tk.t[3], r, err)) return false;
    } else {
        return fail(err, ErrCode::Unknown, "TRACK frame '%.40s' is not RADEC, HADEC or AZEL", tk.t[1]);
    }
    r.pol = PolMode::Hexpol;
    r.pol_value = 0;
    if (i < tk.n) {
        if (ieq(tk.t[i], "HEXPOL")) {
            if (i + 1 >= tk.n) return fail(err, ErrCode::Syntax, "TRACK HEXPOL takes DEG");
            if (!number("TRACK", "hexpol", tk.t[i + 1], -30.0, 30.0, "deg", kDeg, r.pol_value, err)) return false;
        } else if (ieq(tk.t[i], "SKYPOL")) {
            if (i + 1 >= tk.n) return fail(err, ErrCode::Syntax, "TRACK SKYPOL takes DEG");
            r.pol = PolMode::Skypol;
            if (!number("TRACK", "skypol", tk.t[i + 1], -180.0, 180.0, "deg", kDeg, r.pol_value, err)) return false;
        } else {
            return fail(err, ErrCode::Syntax, "TRACK: unexpected '%.40s' (wanted PM, HEXPOL or SKYPOL)", tk.t[i]);
        }
        i += 2;
    }
    if (i < tk.n) return fail(err, ErrCode::Syntax, "TRACK: unexpected '%.40s' after the polarisation", tk.t[i]);
    return true;
}

bool parseProtrack(const Tokens& tk, Request& r, ParseError& err) {
    if (tk.n < 2) return fail(err, ErrCode::Syntax, "PROTRACK takes CLEAR, LOAD, APPEND or START");
    const char* sub = tk.t[1];
    if (ieq(sub, "CLEAR")) {
        r.op = Op::ProtrackClear;
        return argCount("PROTRACK CLEAR", tk, 2, 0, 0, "no arguments", err);
    }
    if (ieq(sub, "START")) {
        r.op = Op::ProtrackStart;
        if (!argCount("PROTRACK START", tk, 2, 0, 1, "[UTC_S]", err)) return false;
        r.utc_s = 0;
        return tk.n == 2 || number("PROTRACK START", "utc", tk.t[2], 0.0, 9.2e9, "s", 1.0, r.utc_s, err);
    }
    const bool load = ieq(sub, "LOAD");
    if (!load && !ieq(sub, "APPEND"))
        return fail(err, ErrCode::Unknown, "PROTRACK '%.40s' is not CLEAR, LOAD, APPEND or START", sub);
    const char* verb = load ? "PROTRACK LOAD" : "PROTRACK APPEND";
    r.op = load ? Op::ProtrackLoad : Op::ProtrackAppend;
    if (!argCount(verb, tk, 2, 4, 4, "UTC_S AZ_DEG EL_DEG HEXPOL_DEG", err)) return false;
    return number(verb, "utc", tk.t[2], 0.0, 9.2e9, "s", 1.0, r.utc_s, err) && azel(verb, tk.t[3], tk.t[4], r, err) &&
           number(verb, "hexpol", tk.t[5], -30.0, 30.0, "deg", kDeg, r.hexpol, err);
}

bool parseCorr(const Tokens& tk, Request& r, ParseError& err) {
    if (tk.n < 3) return fail(err, ErrCode::Syntax, "CORR takes NAME ON|OFF, MODE RADIO|OPTICAL or LOAD PATH");
    if (tk.n > 3) return fail(err, ErrCode::Syntax, "CORR: unexpected '%.40s'", tk.t[3]);
    if (ieq(tk.t[1], "MODE")) {
        r.op = Op::CorrMode;
        if (ieq(tk.t[2], "RADIO")) r.optical = false;
        else if (ieq(tk.t[2], "OPTICAL")) r.optical = true;
        else return fail(err, ErrCode::Syntax, "CORR MODE wants RADIO or OPTICAL, not '%.40s'", tk.t[2]);
        return true;
    }
    if (ieq(tk.t[1], "LOAD")) {
        r.op = Op::CorrLoad;
        std::size_t len = std::strlen(tk.t[2]);
        if (len > kMaxPath) return fail(err, ErrCode::OutOfRange, "CORR LOAD path is longer than 200 bytes");
        std::memcpy(r.path, tk.t[2], len + 1);
        return true;
    }
    for (const CorrName& c : kCorrNames) {
        if (ieq(tk.t[1], c.name)) {
            r.op = Op::CorrSwitch;
            r.corr_bits = c.bits;
            return onOff("CORR", tk.t[2], r.on, err);
        }
    }
    return fail(err, ErrCode::Unknown,
                "CORR '%.40s' is not PITCH, THERMAL, ROTATION, CONE, REFRACTION, OT, IT, MODEL, ALL, MODE or LOAD", tk.t[1]);
}

bool parseSync(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Sync;
    r.sync_clear = tk.n == 2 && ieq(tk.t[1], "CLEAR");
    if (r.sync_clear) return true;
    if (tk.n < 2 || !ieq(tk.t[1], "RADEC")) return fail(err, ErrCode::Syntax, "SYNC takes RADEC RA_H DEC_DEG or CLEAR");
    if (!argCount("SYNC RADEC", tk, 2, 2, 2, "RA_H DEC_DEG", err) ||
        !number("SYNC RADEC", "ra", tk.t[2], 0.0, 24.0, "h", kHour, r.ra, err))
        return false;
    if (r.ra >= 24.0 * kHour) return fail(err, ErrCode::OutOfRange, "SYNC RADEC ra %.40s h must be below 24 h", tk.t[2]);
    return number("SYNC RADEC", "dec", tk.t[3], -90.0, 90.0, "deg", kDeg, r.dec, err);
}

bool parseGuide(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Guide;
    return argCount("GUIDE", tk, 1, 2, 2, "DAZ_ARCSEC DEL_ARCSEC", err) &&
           number("GUIDE", "daz", tk.t[1], -600.0, 600.0, "arcsec", kArcsec, r.daz, err) &&
           number("GUIDE", "del", tk.t[2], -600.0, 600.0, "arcsec", kArcsec, r.del, err);
}

bool parseSubscribe(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Subscribe;
    return argCount("SUBSCRIBE", tk, 1, 1, 1, "RATE_HZ", err) &&
           number("SUBSCRIBE", "rate", tk.t[1], 0.0, 10.0, "Hz", 1.0, r.rate_hz, err);
}

bool parsePreset(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Preset;
    r.hexpol = 0;
    return argCount("PRESET", tk, 1, 2, 3, "AZ_DEG EL_DEG [HEXPOL_DEG]", err) && azel("PRESET", tk.t[1], tk.t[2], r, err) &&
           (tk.n == 3 || number("PRESET", "hexpol", tk.t[3], -30.0, 30.0, "deg", kDeg, r.hexpol, err));
}

bool parseTrackVerb(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Track;
    r.pmra_masyr = r.pmdec_masyr = 0;
    return parseTrack(tk, r, err);
}

bool parseOffset(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Offset;
    r.hexpol = 0;
    return argCount("OFFSET", tk, 1, 2, 3, "DAZ_ARCSEC DEL_ARCSEC [DHEXPOL_DEG]", err) &&
           number("OFFSET", "daz", tk.t[1], -7200.0, 7200.0, "arcsec", kArcsec, r.daz, err) &&
           number("OFFSET", "del", tk.t[2], -7200.0, 7200.0, "arcsec", kArcsec, r.del, err) &&
           (tk.n == 3 || number("OFFSET", "dhexpol", tk.t[3], -30.0, 30.0, "deg", kDeg, r.hexpol, err));
}

bool parseDut1(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Dut1;
    return argCount("DUT1", tk, 1, 1, 1, "SECONDS", err) &&
           number("DUT1", "dut1", tk.t[1], -0.9, 0.9, "s", 1.0, r.dut1_s, err);
}

bool parseSite(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Site;
    return argCount("SITE", tk, 1, 3, 3, "LAT_DEG LON_DEG HEIGHT_M", err) &&
           number("SITE", "lat", tk.t[1], -90.0, 90.0, "deg", kDeg, r.lat, err) &&
           number("SITE", "lon", tk.t[2], -180.0, 180.0, "deg", kDeg, r.lon, err) &&
           number("SITE", "height", tk.t[3], -500.0, 9000.0, "m", 1.0, r.height_m, err);
}

bool parseControl(const Tokens& tk, Request& r, ParseError& err) {
    r.op = Op::Control;
    if (!argCount("CONTROL", tk, 1, 1, 1, "LOCAL or REMOTE", err)) return false;
    if (ieq(tk.t[1], "REMOTE")) r.on = true;
    else if (ieq(tk.t[1], "LOCAL")) r.on = false;
    else return fail(err, ErrCode::Syntax, "CONTROL wants LOCAL or REMOTE, not '%.40s'", tk.t[1]);
    return true;
}

bool parseSimFault(const Tokens& tk, Request& r, ParseError& err) {
    if (tk.n < 2 || !ieq(tk.t[1], "FAULT")) return fail(err, ErrCode::Unknown, "SIM takes FAULT JACK CODE");
    r.op = Op::SimFault;
    long jack = 0, code = 0;
    if (!argCount("SIM FAULT", tk, 2, 2, 2, "JACK CODE", err) || !integer("SIM FAULT", "jack", tk.t[2], 1, 6, jack, err) ||
        !integer("SIM FAULT", "code", tk.t[3], 1, 0xFFFF, code, err))
        return false;
    r.jack = static_cast<int>(jack);
    r.fault_code = static_cast<unsigned>(code);
    return true;
}

// The verbs without arguments, and the parser of each verb that takes some.
struct PlainVerb {
    const char* name;
    Op op;
};
constexpr PlainVerb kPlainVerbs[] = {{"PING", Op::Ping}, {"STATUS", Op::Status},   {"QUIT", Op::Quit},
                                     {"STOW", Op::Stow}, {"NEUTRAL", Op::Neutral}, {"STOP", Op::Stop},
                                     {"RESET", Op::Reset}, {"INFO", Op::Info}};
struct VerbParser {
    const char* name;
    bool (*parse)(const Tokens& tk, Request& r, ParseError& err);
};
constexpr VerbParser kVerbParsers[] = {
    {"SYNC", parseSync},     {"GUIDE", parseGuide},   {"SUBSCRIBE", parseSubscribe}, {"PRESET", parsePreset},
    {"TRACK", parseTrackVerb}, {"PROTRACK", parseProtrack}, {"OFFSET", parseOffset},   {"CORR", parseCorr},
    {"DUT1", parseDut1},     {"SITE", parseSite},     {"CONTROL", parseControl},     {"SIM", parseSimFault}};

bool dispatch(const Tokens& tk, Request& r, ParseError& err) {
    const char* v = tk.t[0];
    for (const PlainVerb& p : kPlainVerbs) {
        if (!ieq(v, p.name)) continue;
        r.op = p.op;
        return argCount(p.name, tk, 1, 0, 0, "no arguments", err);
    }
    for (const VerbParser& p : kVerbParsers)
        if (ieq(v, p.name)) return p.parse(tk, r, err);
    return fail(err, ErrCode::Unknown, "unknown command '%.40s'", v);
}
}  // namespace

const char* opName(Op op) {
    switch (op) {
        case Op::Ping: return "PING";
        case Op::Status: return "STATUS";
        case Op::Subscribe: return "SUBSCRIBE";
        case Op::Quit: return "QUIT";
        case Op::Preset: return "PRESET";
        case Op::Track: return "TRACK";
        case Op::ProtrackClear: return "PROTRACK CLEAR";
        case Op::ProtrackLoad: return "PROTRACK LOAD";
        case Op::ProtrackAppend: return "PROTRACK APPEND";
        case Op::ProtrackStart: return "PROTRACK START";
        case Op::Offset: return "OFFSET";
        case Op::Stow: return "STOW";
        case Op::Neutral: return "NEUTRAL";
        case Op::Stop: return "STOP";
        case Op::CorrSwitch: return "CORR";
        case Op::CorrMode: return "CORR MODE";
        case Op::CorrLoad: return "CORR LOAD";
        case Op::Dut1: return "DUT1";
        case Op::Site: return "SITE";
        case Op::Reset: return "RESET";
        case Op::Control: return "CONTROL";
        case Op::SimFault: return "SIM FAULT";
        case Op::Info: return "INFO";
        case Op::Sync: return "SYNC";
        case Op::Guide: return "GUIDE";
    }
    return "?";
}

bool opChangesState(Op op) {
    switch (op) {
        case Op::Ping:
        case Op::Status:
        case Op::Subscribe:
        case Op::Info:
        case Op::Quit: return false;
        default: return true;
    }
}

bool parseDecimal(const char* text, double& value) {
    double v = 0;
    if (!text || !decimal(text, v)) return false;
    value = v;
    return true;
}

bool parseLine(const char* line, std::size_t len, Request& out, ParseError& err) {
    err = ParseError();
    if (len > 0 && line[len - 1] == '\r') --len;
    if (len > kMaxLine) return fail(err, ErrCode::TooLong, "line is longer than 256 bytes");
    Tokens tk;
    for (std::size_t i = 0; i < len; ++i) {
        const unsigned char c = static_cast<unsigned char>(line[i]);
        if ((c < 0x20 && c != '\t') || c >= 0x7f) {
            err.code = ErrCode::BadChar;
            textio::format(err.reason, sizeof err.reason, "byte 0x%02x at column %zu is not printable ASCII", c, i + 1);
            return false;
        }
        tk.buf[i] = (c == '\t') ? ' ' : static_cast<char>(c);
    }
    tk.buf[len] = '\0';
    char* p = tk.buf;
    while (*p) {
        while (*p == ' ') *p++ = '\0';
        if (!*p) break;
        if (tk.n == kMaxTokens) return fail(err, ErrCode::Syntax, "too many arguments (at most 11)");
        tk.t[tk.n++] = p;
        while (*p && *p != ' ') ++p;
    }
    if (tk.n == 0) return fail(err, ErrCode::Syntax, "empty line");
    Request r = out;  // parse into a copy: `out` changes only on success
    if (!dispatch(tk, r, err)) return false;
    out = r;
    return true;
}

std::size_t formatError(char* buf, std::size_t cap, ErrCode code, const char* reason) {
    if (cap == 0) return 0;
    int n = std::snprintf(buf, cap, "ERR %u %s\r\n", static_cast<unsigned>(code), reason);
    if (n < 0) { buf[0] = '\0'; return 0; }
    if (static_cast<std::size_t>(n) >= cap) {  // truncated: keep the line end
        if (cap >= 3) { buf[cap - 3] = '\r'; buf[cap - 2] = '\n'; }
        return cap - 1;
    }
    return static_cast<std::size_t>(n);
}

}  // namespace tcs
}  // namespace fw
