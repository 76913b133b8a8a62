// libFuzzer target for the correction-set parser (not part of the unit-test build: .cc).
// Build and run (from the repo root):
//   clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I. -isystem /usr/include/eigen3 \
//     tests/fuzz/fuzz_corrections.cc corrections/*.cpp kinematics/*.cpp -lerfa -o build/fuzz_corrections
//   build/fuzz_corrections -runs=1000000 -max_len=8192
// Invariants checked: no crash or sanitizer report; a rejected text leaves the destination
// untouched and names a line within the text (+1); an accepted set passes its own range checks and
// survives format -> parse unchanged in shape.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>
#include "corrections/correction_set.hpp"

namespace {
corr::CorrectionSet g_out, g_copy, g_again;
std::vector<char> g_buf(2u << 20);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const char* text = reinterpret_cast<const char*>(data);
    std::memset(static_cast<void*>(&g_out), 0x33, sizeof g_out);
    std::memcpy(static_cast<void*>(&g_copy), &g_out, sizeof g_out);
    corr::ParseError err;
    if (!corr::parseCorrectionSet(text, size, g_out, err)) {
        if (std::memcmp(&g_out, &g_copy, sizeof g_out) != 0) std::abort();
        std::size_t lines = 1;
        for (std::size_t i = 0; i < size; ++i) lines += text[i] == '\n';
        if (err.line < 1 || static_cast<std::size_t>(err.line) > lines + 1) std::abort();
        if (std::strlen(err.reason) == 0) std::abort();
        return 0;
    }
    const corr::InterpolationTable& t = g_out.telescope.it;
    if (t.n_az < 1 || t.n_az > corr::kItMaxAz || t.n_el < 1 || t.n_el > corr::kItMaxEl || t.n_pol < 1 ||
        t.n_pol > corr::kItMaxPol)
        std::abort();
    for (int k = 1; k < t.n_el; ++k)
        if (!(t.el[k] > t.el[k - 1])) std::abort();
    const std::size_t n = corr::formatCorrectionSet(g_out, g_buf.data(), g_buf.size());
    if (n == 0 || !corr::parseCorrectionSet(g_buf.data(), n, g_again, err)) std::abort();
    if (g_again.telescope.it.n_az != t.n_az || g_again.defaults.enabled != g_out.defaults.enabled) std::abort();
    // Exercise the per-tick paths on the accepted set.
    corr::Switches sw = g_out.defaults;
    corr::Inputs in;
    corr::Values v;
    double az, el;
    corr::telescopeInverse(g_out.telescope, sw, in, 1.0, 0.8, az, el, v);
    if (!std::isfinite(az) || !std::isfinite(el)) std::abort();
    return 0;
}
