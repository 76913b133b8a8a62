// sim::formatFixed (the telemetry CSV's numbers) against printf's %.Nf and std::to_chars(fixed, N):
// the same characters for random values of every magnitude, exact ties, signed zeros, subnormals, the
// edge of its integer range and the values it hands to the library.
#include <charconv>
#include "CppUTest/TestHarness.h"
#include "hal/splitmix64.hpp"
#include "host-sim/fixed_format.hpp"

namespace {
std::string ours(double v, int precision) {
    char buf[400];
    return std::string(buf, sim::formatFixed(buf, buf + sizeof buf, v, precision));
}
std::string printfs(double v, int precision) {
    char buf[400];
    const int n = std::snprintf(buf, sizeof buf, "%.*f", precision, v);
    return std::string(buf, static_cast<std::size_t>(n));
}
std::string library(double v, int precision) {
    char buf[400];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision).ptr);
}
double fromBits(std::uint64_t b) {
    double v;
    std::memcpy(&v, &b, sizeof v);
    return v;
}
// Counts the disagreements (and shows the first few) so that one failure names the value.
int mismatches(const std::vector<double>& values, int precision) {
    int bad = 0;
    for (double v : values) {
        const std::string a = ours(v, precision), b = printfs(v, precision), c = library(v, precision);
        if (a != b || a != c) {
            if (++bad <= 5) std::fprintf(stderr, "%a %%.%df: ours %s printf %s to_chars %s\n", v, precision, a.c_str(), b.c_str(), c.c_str());
        }
    }
    return bad;
}
}  // namespace

TEST_GROUP(FixedFormat) {};

TEST(FixedFormat, RandomValuesOfEveryMagnitudeMatchPrintf) {
    hal::SplitMix64 rng(42);
    std::vector<double> values;
    for (int k = 0; k < 20000; ++k) {
        const double unit = static_cast<double>(rng.next() >> 11) / 9007199254740992.0;  // [0, 1)
        const double mag = std::pow(10.0, -12.0 + 26.0 * static_cast<double>(rng.next() >> 11) / 9007199254740992.0);
        values.push_back((rng.next() & 1 ? -1.0 : 1.0) * unit * mag);
    }
    for (int precision : {0, 1, 2, 3, 4, 6, 9}) CHECK_EQUAL(0, mismatches(values, precision));
}

TEST(FixedFormat, RandomBitPatternsMatchPrintf) {
    hal::SplitMix64 rng(7);
    std::vector<double> values;
    for (int k = 0; k < 20000; ++k) values.push_back(fromBits(rng.next()));  // NaNs, infinities, huge, tiny
    for (int precision : {0, 3, 9}) CHECK_EQUAL(0, mismatches(values, precision));
}

TEST(FixedFormat, ExactTiesRoundToEven) {
    // odd / 2^j: exactly halfway between two outputs at precision p when j = p + 1 .. (decimal 5 at the end)
    std::vector<double> values;
    for (int odd = 1; odd < 4000; odd += 2)
        for (int j = 1; j <= 12; ++j) values.push_back(std::ldexp(static_cast<double>(odd), -j));
    for (int precision = 0; precision <= 9; ++precision) CHECK_EQUAL(0, mismatches(values, precision));
    STRCMP_EQUAL("0.12", ours(0.125, 2).c_str());  // to even, down
    STRCMP_EQUAL("0.38", ours(0.375, 2).c_str());  // to even, up
    STRCMP_EQUAL("2", ours(2.5, 0).c_str());
    STRCMP_EQUAL("-4", ours(-3.5, 0).c_str());
}

TEST(FixedFormat, ZerosSubnormalsAndRangeEdges) {
    std::vector<double> values = {0.0, -0.0, 1e-300, -1e-300, fromBits(1), fromBits(0x800FFFFFFFFFFFFFull),
                                  std::numeric_limits<double>::denorm_min(), 4.5e-10, -4.5e-10, 5e-10, 1.0,
                                  std::ldexp(1.0, 52) - 0.5, std::ldexp(1.0, 52), std::ldexp(1.0, 52) + 1.0,
                                  1.8446744073709551e10, 1.8446744073709552e10, 1.8446744073709553e10, 1e15, -1e15,
                                  std::numeric_limits<double>::max(), -std::numeric_limits<double>::infinity(),
                                  std::numeric_limits<double>::quiet_NaN(), 0.1, 0.2, 0.3, 123456.789012345};
    for (int precision = 0; precision <= 9; ++precision) CHECK_EQUAL(0, mismatches(values, precision));
    CHECK_EQUAL(0, mismatches(values, 12));  // past the table: the library's conversion
    STRCMP_EQUAL("-0.000", ours(-0.0, 3).c_str());
    STRCMP_EQUAL("-0.000", ours(-0.0001, 3).c_str());
    STRCMP_EQUAL("0.000000001", ours(1e-9, 9).c_str());
}
