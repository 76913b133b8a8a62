// Number text without the C library's allocating routines (textio/number.hpp): parseDouble's whole-token
// rule and its rejects, round trips at %.17g, and format/print giving exactly the C library's snprintf
// text for every format the loop code uses, over a few thousand values each.
#include <cfloat>
#include <climits>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include "textio/number.hpp"
#include "tests/support/alloc_counter.hpp"
#include "CppUTest/TestHarness.h"

namespace {
// Deterministic values over many magnitudes, both signs, with the rounding ties of short decimals
// (x.xxx5), integers, zero, -0, powers of ten and the limits.
struct Values {
    std::uint64_t s = 0x9E3779B97F4A7C15ull;
    std::uint64_t next() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        return s;
    }
    double operator()(int i) {
        const std::uint64_t r = next();
        switch (i % 8) {
        case 0: return static_cast<double>(static_cast<std::int64_t>(r)) / 9.2233720368547758e18 * 400.0;  // +-400
        case 1: return std::ldexp(static_cast<double>(r >> 11), -53) * std::pow(10.0, static_cast<int>(r % 40) - 20);
        case 2: return -std::ldexp(static_cast<double>(r >> 11), -53) * std::pow(10.0, static_cast<int>(r % 600) - 300);
        case 3: return static_cast<double>(static_cast<std::int64_t>(r % 2000001) - 1000000) / 1000.0 + 0.0005;  // ties
        case 4: return static_cast<double>(static_cast<std::int64_t>(r % 20001) - 10000) / 8.0;  // exact binary ties
        case 5: { double d; std::memcpy(&d, &r, sizeof d); return std::isfinite(d) ? d : 1.5; }  // any bit pattern
        case 6: return static_cast<double>(r % 1000000);
        default: return std::pow(10.0, static_cast<int>(r % 60) - 30) * ((r >> 32) & 1 ? -1 : 1);
        }
    }
};
const double kSpecial[] = {0.0, -0.0, 0.5, 1.5, 2.5, -2.5, 0.05, 0.15, 0.25, 1e-7, 9.9999995, 999999.5, 1e15, 1e16,
                           1e22, 1e300, DBL_MAX, -DBL_MAX, DBL_MIN, DBL_TRUE_MIN, 123456789.123456789, 3.14159265358979,
                           HUGE_VAL, -HUGE_VAL, NAN};

std::string viaC(const char* fmt, double v) {
    char b[512];
    std::snprintf(b, sizeof b, fmt, v);
    return b;
}
}  // namespace

// The formats are passed as variables on purpose: both sides read the same run-time text.
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
#pragma GCC diagnostic ignored "-Wformat-security"

namespace {
std::string one(const char* fmt, double v) {
    char b[512];
    const int n = textio::format(b, sizeof b, fmt, v);
    return n < 0 ? std::string("<error>") : std::string(b);
}
}  // namespace

TEST_GROUP(TextNumber) {};

TEST(TextNumber, FormatsLikeSnprintfForEveryFloatFormatOfTheLoop) {
    // Every float conversion the loop code writes (telemetry, TCS replies, correction sets, geometry,
    // logs, hexacu's reports), and the flags printf has for them.
    const char* const fmts[] = {"%f", "%.0f", "%.1f", "%.2f", "%.3f", "%.4f", "%.6f", "%.7f", "%.9f", "%.12f",
                                "%.17g", "%g", "%.6g", "%-16.10g", "%+.6f", "%7.1f", "%9.2f", "%9.3f", "%10.3f",
                                "%8.2f", "%e", "%.3e", "%E", "%G", "%.0e", "%.0g", "%012.4f", "%-12.3f|", "% .3f",
                                "%+g", "%F", "%.1g", "%20.17g", "%-+9.2e|"};
    Values gen;
    int checked = 0;
    for (const char* f : fmts) {
        for (int i = 0; i < 4000; ++i) {
            const double v = gen(i);
            const std::string want = viaC(f, v), got = one(f, v);
            if (want != got) FAIL((std::string(f) + " of " + viaC("%.17g", v) + ": snprintf '" + want + "', textio '" + got + "'").c_str());
            ++checked;
        }
        for (double v : kSpecial) {
            const std::string want = viaC(f, v), got = one(f, v);
            if (want != got) FAIL((std::string(f) + " of " + viaC("%.17g", v) + ": snprintf '" + want + "', textio '" + got + "'").c_str());
            ++checked;
        }
    }
    LONGS_EQUAL(34 * (4000 + 25), checked);
}

TEST(TextNumber, FormatsIntegersLikeSnprintf) {
    // Done by textio too (newlib-nano's printf has no long long): every flag, width and precision.
    const char* const ifmts[] = {"%d", "%5d", "%-5d|", "%05d", "%+d", "% d", "%.3d", "%8.3d", "%-+8.3d|", "%.0d", "%+.0d",
                                 "%x", "%X", "%#x", "%#X", "%08x", "%#010x", "%.4x", "%o", "%#o", "%#.0o", "%.0o", "%u",
                                 "%3u", "%-03d|", "%0+6d", "% 06d", "%#5.0x"};
    Values gen;
    char want[64], got[64];
    int checked = 0;
    for (const char* f : ifmts) {
        const bool is_signed = std::strpbrk(f, "di") != nullptr;
        for (int i = 0; i < 3000; ++i) {
            const std::uint64_t r = gen.next();
            const int v = i < 5 ? (i == 0 ? 0 : i == 1 ? -1 : i == 2 ? INT32_MIN : i == 3 ? INT32_MAX : 1)
                                : static_cast<int>(r >> (r % 60));
            if (is_signed) {
                std::snprintf(want, sizeof want, f, v);
                textio::format(got, sizeof got, f, v);
            } else {
                std::snprintf(want, sizeof want, f, static_cast<unsigned>(v));
                textio::format(got, sizeof got, f, static_cast<unsigned>(v));
            }
            if (std::strcmp(want, got)) FAIL((std::string(f) + ": snprintf '" + want + "', textio '" + got + "'").c_str());
            ++checked;
        }
    }
    LONGS_EQUAL(28 * 3000, checked);
    // The length modifiers at their limits.
    const long long ll[] = {0, -1, LLONG_MIN, LLONG_MAX, 1234567890123LL};
    for (long long v : ll) {
        std::snprintf(want, sizeof want, "%lld|%20lld|%llu|%llx|%-22llX|", v, v, static_cast<unsigned long long>(v),
                      static_cast<unsigned long long>(v), static_cast<unsigned long long>(v));
        textio::format(got, sizeof got, "%lld|%20lld|%llu|%llx|%-22llX|", v, v, static_cast<unsigned long long>(v),
                       static_cast<unsigned long long>(v), static_cast<unsigned long long>(v));
        STRCMP_EQUAL(want, got);
        std::snprintf(want, sizeof want, "%ld|%lu|%zu|%zd|%hhd|%hu|%hhx|%jd|%c|%3c|%-3c|", static_cast<long>(v),
                      static_cast<unsigned long>(v), static_cast<std::size_t>(v), static_cast<std::ptrdiff_t>(v),
                      static_cast<signed char>(v), static_cast<unsigned short>(v), static_cast<unsigned char>(v),
                      static_cast<std::intmax_t>(v), 'a' + static_cast<int>(v & 7), 'q', 'r');
        textio::format(got, sizeof got, "%ld|%lu|%zu|%zd|%hhd|%hu|%hhx|%jd|%c|%3c|%-3c|", static_cast<long>(v),
                       static_cast<unsigned long>(v), static_cast<std::size_t>(v), static_cast<std::ptrdiff_t>(v),
                       static_cast<signed char>(v), static_cast<unsigned short>(v), static_cast<unsigned char>(v),
                       static_cast<std::intmax_t>(v), 'a' + static_cast<int>(v & 7), 'q', 'r');
        STRCMP_EQUAL(want, got);
    }
}

TEST(TextNumber, MixedFormatsMatchSnprintf) {
    char want[400], got[400];
    const long long tick = 123456789012LL;
    const std::uint32_t faults = 0xBEEFu;
    const int a = std::snprintf(want, sizeof want, "%s utc=%lld.%06ld t=%.3f tick=%u faults=0x%08x %-6s| %5d%% %c %zu %" PRIu32 " %+.6f %.17g %x",
                                "STATUS", tick, 42L, 12.3456, 7u, 0xABu, "ab", -12, 'Z', sizeof(double), faults, -0.0000004, 0.1, 255u);
    const int b = textio::format(got, sizeof got, "%s utc=%lld.%06ld t=%.3f tick=%u faults=0x%08x %-6s| %5d%% %c %zu %" PRIu32 " %+.6f %.17g %x",
                                 "STATUS", tick, 42L, 12.3456, 7u, 0xABu, "ab", -12, 'Z', sizeof(double), faults, -0.0000004, 0.1, 255u);
    STRCMP_EQUAL(want, got);
    LONGS_EQUAL(a, b);
    // '*' width and precision, %.Ns of a longer string.
    std::snprintf(want, sizeof want, "[%*.*f] [%-*d] [%.3s] [%8.3s]", 10, 2, 3.14159, 5, 42, "abcdef", "abcdef");
    textio::format(got, sizeof got, "[%*.*f] [%-*d] [%.3s] [%8.3s]", 10, 2, 3.14159, 5, 42, "abcdef", "abcdef");
    STRCMP_EQUAL(want, got);
}

TEST(TextNumber, TruncatesAndCountsLikeSnprintf) {
    char b[8];
    std::memset(b, 'x', sizeof b);
    LONGS_EQUAL(std::snprintf(nullptr, 0, "%.3f|%s", 1234.5678, "tail"), textio::format(b, sizeof b, "%.3f|%s", 1234.5678, "tail"));
    STRCMP_EQUAL("1234.56", b);  // 7 bytes and the NUL
    LONGS_EQUAL(4, textio::format(nullptr, 0, "%.1f", 12.25));  // "12.2": the exact tie rounds to even, as printf
    char one_byte[1] = {'x'};
    LONGS_EQUAL(3, textio::format(one_byte, 1, "%d", 123));
    LONGS_EQUAL('\0', one_byte[0]);
}

TEST(TextNumber, RefusesConversionsItDoesNotProvide) {
    char b[32];
    double d = 1.0;
    LONGS_EQUAL(-1, textio::format(b, sizeof b, "x %a", d));
    LONGS_EQUAL(-1, textio::format(b, sizeof b, "x %p", static_cast<void*>(b)));
    LONGS_EQUAL(-1, textio::format(b, sizeof b, "x %#.3g", d));
    LONGS_EQUAL(-1, textio::format(b, sizeof b, "x %.9999f", d));  // over the 400-byte digit buffer
    STRCMP_EQUAL("x ", b);  // what came before the refused conversion
}

TEST(TextNumber, PrintWritesTheSameBytesToAFile) {
    std::FILE* f = std::tmpfile();
    CHECK(f != nullptr);
    const int n = textio::print(f, "%-22s %-16.10g %s|%.4f\n", "leg_min_m", 1.2345678901234, "m", -0.00005);
    char want[128], got[128] = {};
    std::snprintf(want, sizeof want, "%-22s %-16.10g %s|%.4f\n", "leg_min_m", 1.2345678901234, "m", -0.00005);
    LONGS_EQUAL(static_cast<long>(std::strlen(want)), n);
    std::rewind(f);
    CHECK(std::fgets(got, sizeof got, f) != nullptr);
    std::fclose(f);
    STRCMP_EQUAL(want, got);
}

TEST(TextNumber, ParsesWholeFiniteDecimalTokens) {
    double v = 7;
    CHECK(textio::parseDouble("0", v));
    CHECK(v == 0.0);
    CHECK(textio::parseDouble("-1.5e-3", v));
    CHECK(v == -1.5e-3);
    CHECK(textio::parseDouble("+2.25", v));
    CHECK(v == 2.25);
    CHECK(textio::parseDouble("1E+300", v));
    CHECK(v == 1e300);
    CHECK(textio::parseDouble(".5", v));  // the C grammar (strtod's): the ICD's stricter one is its own
    CHECK(v == 0.5);
    CHECK(textio::parseDouble("0.1000000000000000055511151231257827021181583404541015625000000001", v));
    CHECK(v == 0.1);
    const char tok[] = "12.5,rest";
    CHECK(textio::parseDouble(tok, 4, v));  // a length: the token inside a longer line
    CHECK(v == 12.5);
}

TEST(TextNumber, RejectsWithoutTouchingTheResult) {
    const char* const bad[] = {"",    " 1",   "1 ",     "1x",    "1.5.2", "--1",  "+-1",   "++1", "-",      "+",
                               "e5",  "1e",   "0x10",   "0x1p3", "nan",   "NaN",  "-nan",  "inf", "-inf",   "infinity",
                               "1e309", "-1e400", "1e-400", "1,5", "\t2",   "2\r", "1e+",   "."};
    for (const char* s : bad) {
        double v = 42.0;
        if (textio::parseDouble(s, v)) FAIL((std::string("accepted '") + s + "'").c_str());
        CHECK(v == 42.0);
    }
    double v = 42.0;
    CHECK_FALSE(textio::parseDouble(static_cast<const char*>(nullptr), v));
    CHECK_FALSE(textio::parseDouble("12", std::size_t{0}, v));
    CHECK(v == 42.0);
}

TEST(TextNumber, PrefixParseStopsAfterTheNumber) {
    const char line[] = "0.25 -3e2 x";
    const char* end = line + std::strlen(line);
    double v = 0;
    const char* p = textio::parseDoublePrefix(line, end, v);
    CHECK(p == line + 4);
    CHECK(v == 0.25);
    p = textio::parseDoublePrefix(p + 1, end, v);
    CHECK(p == line + 9);
    CHECK(v == -300.0);
    CHECK(textio::parseDoublePrefix(p + 1, end, v) == nullptr);  // 'x'
    CHECK(textio::parseDoublePrefix(line, line, v) == nullptr);
    CHECK(textio::parseDoublePrefix("inf", end, v) == nullptr);
    CHECK(v == -300.0);
}

TEST(TextNumber, RoundTripsAt17SignificantDigits) {
    Values gen;
    for (int i = 0; i < 20000; ++i) {
        const double v = gen(i);
        char b[64];
        const int n = textio::format(b, sizeof b, "%.17g", v);
        CHECK(n > 0);
        double back = 0;
        if (!textio::parseDouble(b, static_cast<std::size_t>(n), back) || std::memcmp(&back, &v, sizeof v) != 0)
            FAIL((std::string("round trip of ") + b).c_str());
        double c = std::strtod(b, nullptr);
        CHECK(std::memcmp(&c, &v, sizeof v) == 0);  // and the C library reads the same bits back
    }
}

TEST(TextNumber, AllocatesNothing) {
    char b[512];
    double v = 0;
    testsupport::AllocationScope scope;
    for (int i = 0; i < 200; ++i) {
        textio::format(b, sizeof b, "%.17g %.3f %g %e %s %d", i * 1.1e-7, i * 123.456, 1e300 / (i + 1), i * 0.5, "x", i);
        CHECK(textio::parseDouble(b, std::strcspn(b, " "), v));
    }
    LONGS_EQUAL(0, scope.count());
}
