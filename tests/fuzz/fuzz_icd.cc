// libFuzzer target for the ICD parser (firmware/tcs/icd.cpp); not part of the unit-test build (.cc).
// make test runs it for a few seconds (scripts/fuzz.sh --group fuzz_icd), make fuzz for FUZZ_RUNS inputs;
// seed corpus tests/fuzz/corpus/fuzz_icd/ (one command of each kind).
// Invariants: no crash or sanitizer report. A refused line leaves the request byte-for-byte untouched,
// has a known error code and a non-empty reason, and its ERR line fits. An accepted line writes only the
// fields of its command, each finite and inside exactly the parser's range (docs/icd.md): the request
// starts with every double a NaN, so a field the command sets must have become a finite number and a
// field it does not set must still be that NaN.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include "firmware/tcs/icd.hpp"

using namespace fw::tcs;

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;  // the parser's own unit constants
constexpr double kArcsec = kDeg / 3600.0;
constexpr double kHour = 15.0 * kDeg;

bool untouched(const double& x) {  // still the all-ones NaN of the starting pattern
    std::uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return b == ~std::uint64_t{0};
}
// Set by the command: finite and within [lo, hi] (the parser's bounds times the same unit).
void in(double x, double lo, double hi, double unit) {
    if (!std::isfinite(x) || !(x >= lo * unit && x <= hi * unit)) std::abort();
}
void same(const double& x) {
    if (!untouched(x)) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static Request req, copy;
    std::memset(static_cast<void*>(&req), 0xFF, sizeof req);  // every double: a NaN
    std::memcpy(static_cast<void*>(&copy), &req, sizeof req);
    ParseError err;
    const char* line = reinterpret_cast<const char*>(data);
    if (!parseLine(line, size, req, err)) {
        if (std::memcmp(&req, &copy, sizeof req) != 0) std::abort();
        const unsigned c = static_cast<unsigned>(err.code);
        if (!(c == 10 || c == 11 || c == 12 || c == 13 || c == 14 || c == 15)) std::abort();
        if (err.reason[0] == '\0' || std::strlen(err.reason) >= kMaxReason) std::abort();
        char buf[64];
        std::size_t n = formatError(buf, sizeof buf, err.code, err.reason);
        if (n >= sizeof buf || buf[n - 1] != '\n') std::abort();
        return 0;
    }
    const double* all[] = {&req.az, &req.el, &req.hexpol, &req.ra, &req.ha, &req.dec, &req.pmra_masyr, &req.pmdec_masyr,
                           &req.pol_value, &req.utc_s, &req.daz, &req.del, &req.rate_hz, &req.dut1_s, &req.lat,
                           &req.lon, &req.height_m};
    // Which doubles the command sets; every other one must be untouched.
    const double* set[8] = {};
    std::size_t n = 0;
    auto mark = [&](const double& x) { set[n++] = &x; };
    switch (req.op) {
    case Op::Subscribe: in(req.rate_hz, 0, 10, 1.0); mark(req.rate_hz); break;
    case Op::Preset:
        in(req.az, -360, 360, kDeg); in(req.el, 30, 90, kDeg); in(req.hexpol, -30, 30, kDeg);
        mark(req.az); mark(req.el); mark(req.hexpol);
        break;
    case Op::Track:
        in(req.pmra_masyr, -20000, 20000, 1.0); in(req.pmdec_masyr, -20000, 20000, 1.0);
        mark(req.pmra_masyr); mark(req.pmdec_masyr);
        if (req.frame == TrackFrame::RaDec) {
            if (!(std::isfinite(req.ra) && req.ra >= 0 && req.ra < 24 * kHour)) std::abort();
            in(req.dec, -90, 90, kDeg); mark(req.ra); mark(req.dec);
        } else if (req.frame == TrackFrame::HaDec) {
            if (req.pmra_masyr != 0 || req.pmdec_masyr != 0) std::abort();  // PM only with RADEC
            in(req.ha, -12, 12, kHour); in(req.dec, -90, 90, kDeg); mark(req.ha); mark(req.dec);
        } else if (req.frame == TrackFrame::AzEl) {
            if (req.pmra_masyr != 0 || req.pmdec_masyr != 0) std::abort();
            in(req.az, -360, 360, kDeg); in(req.el, 30, 90, kDeg); mark(req.az); mark(req.el);
        } else {
            std::abort();
        }
        if (req.pol == PolMode::Hexpol) in(req.pol_value, -30, 30, kDeg);
        else if (req.pol == PolMode::Skypol) in(req.pol_value, -180, 180, kDeg);
        else std::abort();
        mark(req.pol_value);
        break;
    case Op::ProtrackStart: in(req.utc_s, 0, 9.2e9, 1.0); mark(req.utc_s); break;
    case Op::ProtrackLoad:
    case Op::ProtrackAppend:
        in(req.utc_s, 0, 9.2e9, 1.0); in(req.az, -360, 360, kDeg); in(req.el, 30, 90, kDeg);
        in(req.hexpol, -30, 30, kDeg);
        mark(req.utc_s); mark(req.az); mark(req.el); mark(req.hexpol);
        break;
    case Op::Offset:
        in(req.daz, -7200, 7200, kArcsec); in(req.del, -7200, 7200, kArcsec); in(req.hexpol, -30, 30, kDeg);
        mark(req.daz); mark(req.del); mark(req.hexpol);
        break;
    case Op::Dut1: in(req.dut1_s, -0.9, 0.9, 1.0); mark(req.dut1_s); break;
    case Op::Site:
        in(req.lat, -90, 90, kDeg); in(req.lon, -180, 180, kDeg); in(req.height_m, -500, 9000, 1.0);
        mark(req.lat); mark(req.lon); mark(req.height_m);
        break;
    case Op::SimFault:
        if (req.jack < 1 || req.jack > 6 || req.fault_code < 1 || req.fault_code > 0xFFFF) std::abort();
        break;
    case Op::CorrLoad:
        if (std::strlen(req.path) > kMaxPath || req.path[0] == '\0') std::abort();
        break;
    default: break;
    }
    for (const double* x : all) {
        bool mine = false;
        for (std::size_t k = 0; k < n; ++k) mine = mine || set[k] == x;
        if (!mine) same(*x);
    }
    return 0;
}
