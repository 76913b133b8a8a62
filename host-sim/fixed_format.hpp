// sim::formatFixed: a double in fixed notation with a given number of decimals, the same characters as
// printf's "%.Nf" and std::to_chars(fixed, N) (exact value, ties to even), for the telemetry CSV writer.
#pragma once
#include <cstddef>

namespace sim {

// Writes v with `precision` decimals at p (no terminator) and returns the end; [p, end) must hold the
// result (to_chars' worst case: 309 digits + sign, point and precision). Exact integer arithmetic for
// 0 <= precision <= 9 and |v| * 10^precision < 2^64 with |v| < 2^52 (every telemetry field); any other
// value (NaN, infinities, larger values or precisions) goes through std::to_chars.
char* formatFixed(char* p, char* end, double v, int precision);

}  // namespace sim
