// libFuzzer target for the pointing-run CSV reader (host-sim/pointing/pointing_run.cpp, docs/pointing.md); not
// part of the unit-test build (.cc). The reader is host code, so it is compiled in here directly and
// `make fuzz` (scripts/fuzz.sh, loop-library sources only) needs no change. By hand, from the repo root:
//   clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -I. tests/fuzz/fuzz_pointing_run.cc \
//     -o build/fuzz/fuzz_pointing_run && build/fuzz/fuzz_pointing_run -runs=1000000 -max_len=8192
// Invariants checked: no crash or sanitizer report; a rejected text leaves the destination untouched
// and names "NAME:LINE: reason" with LINE within the text (+1); an accepted run has gamma and every row
// within the documented ranges, non-empty names, and survives format -> parse with the same rows.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "host-sim/pointing/pointing_run.cpp"
#include "host-sim/sim/text_file.cpp"  // readPointingRun reads through the bounded reader

namespace {
bool inRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

bool rowOk(const sim::PointingRow& r) {
    return !r.utc.empty() && !r.star.empty() && r.star.find(',') == std::string::npos && inRange(r.ra_h, 0, 24) &&
           inRange(r.dec_deg, -90, 90) && inRange(r.az_deg, 0, 360) && inRange(r.el_deg, 0, 90) &&
           inRange(r.hexpol_deg, -90, 90) && inRange(r.dx_arcsec, -3600, 3600) && inRange(r.dy_arcsec, -3600, 3600);
}

bool close(double a, double b, double tol) { return std::fabs(a - b) <= tol; }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    sim::PointingRun out;
    out.gamma_deg = 123.5;
    out.rows.resize(2);
    out.header.emplace_back("sentinel", "x");
    std::string err;
    if (!sim::parsePointingRun(text, "fuzz.csv", out, err)) {
        if (out.gamma_deg != 123.5 || out.rows.size() != 2 || out.header.size() != 1) std::abort();  // half-applied
        if (err.rfind("fuzz.csv:", 0) != 0) std::abort();
        char* end = nullptr;
        const long line = std::strtol(err.c_str() + 9, &end, 10);
        std::size_t lines = 1;
        for (char c : text) lines += c == '\n';
        if (end == err.c_str() + 9 || *end != ':' || line < 1 || static_cast<std::size_t>(line) > lines + 1) std::abort();
        if (std::strlen(end) < 3) std::abort();  // ": " and a reason
        return 0;
    }
    if (out.rows.empty() || !inRange(out.gamma_deg, -360, 360)) std::abort();
    for (const auto& r : out.rows)
        if (!rowOk(r)) std::abort();
    // Round trip: the writer's text is read back to the same run (to the writer's precision).
    const std::string again = sim::formatPointingRun(out);
    sim::PointingRun back;
    if (!sim::parsePointingRun(again, "again.csv", back, err)) {
        std::fprintf(stderr, "round trip rejected: %s\n", err.c_str());
        std::abort();
    }
    if (back.rows.size() != out.rows.size() || back.header.size() != out.header.size()) std::abort();
    if (!close(back.gamma_deg, out.gamma_deg, 1e-9 * (1 + std::fabs(out.gamma_deg)))) std::abort();
    for (std::size_t i = 0; i < out.rows.size(); ++i) {
        const sim::PointingRow &a = out.rows[i], &b = back.rows[i];
        if (a.utc != b.utc || a.star != b.star) std::abort();
        if (!close(a.ra_h, b.ra_h, 1e-10) || !close(a.dec_deg, b.dec_deg, 1e-9) || !close(a.az_deg, b.az_deg, 1e-9) ||
            !close(a.el_deg, b.el_deg, 1e-9) || !close(a.hexpol_deg, b.hexpol_deg, 1e-9) ||
            !close(a.dx_arcsec, b.dx_arcsec, 1e-4) || !close(a.dy_arcsec, b.dy_arcsec, 1e-4))
            std::abort();
    }
    for (std::size_t i = 0; i < out.header.size(); ++i)
        if (out.header[i] != back.header[i]) std::abort();
    return 0;
}
