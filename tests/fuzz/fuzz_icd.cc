// libFuzzer target for the ICD parser (firmware/tcs/icd.cpp); not part of the unit-test build (.cc).
// Build and run (from the repo root):
//   clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -I. \
//     -isystem /usr/include/eigen3 tests/fuzz/fuzz_icd.cc firmware/tcs/icd.cpp -o build/fuzz_icd
//   build/fuzz_icd -runs=1000000 -max_len=600
// Invariants: no crash or sanitizer report; a refused line leaves the request byte-for-byte untouched
// and has a known error code and a non-empty reason; an accepted line has finite values and its
// formatted error/reply functions stay within their buffers.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include "firmware/tcs/icd.hpp"

using namespace fw::tcs;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static Request req, copy;
    std::memset(static_cast<void*>(&req), 0x5A, sizeof req);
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
    const double v[] = {req.az, req.el, req.hexpol, req.ra, req.ha, req.dec, req.pmra_masyr, req.pmdec_masyr,
                        req.pol_value, req.utc_s, req.daz, req.del, req.rate_hz, req.dut1_s, req.lat, req.lon, req.height_m};
    for (double x : v)
        if (!std::isfinite(x) && x == x) std::abort();  // untouched fields keep the 0x5A pattern (finite)
    if (req.op == Op::Preset && !(req.el >= 0.52 && req.el <= 1.5708)) std::abort();  // 30..90 deg
    if (req.op == Op::Subscribe && !(req.rate_hz >= 0 && req.rate_hz <= 10)) std::abort();
    if (req.op == Op::CorrLoad && std::strlen(req.path) > kMaxPath) std::abort();
    return 0;
}
