// hal::EncoderScale: counts <-> metres for the main and auxiliary encoders, rounding and saturation.
#include "hal/encoder.hpp"

#include "CppUTest/TestHarness.h"

namespace {
constexpr hal::EncoderScale kMain = hal::mainEncoderScale();
constexpr hal::EncoderScale kAux = hal::auxEncoderScale();
// Usable at compile time (targets in constexpr tables).
static_assert(kMain.toCounts(kMain.offset_m) == 0, "count 0 at the offset");
static_assert(kMain.max_count == (std::int64_t{1} << 25) - 1, "13 bit x 4096 turns");
}  // namespace

TEST_GROUP(HalEncoderScale) {};

TEST(HalEncoderScale, MainResolutionIsSeedValue) {
    // 20 mm / 10.67 / 8192 = 0.2288 um ("0.23 um" in the seed).
    DOUBLES_EQUAL(0.2288e-6, kMain.metres_per_count, 0.0001e-6);
    LONGS_EQUAL(0, kMain.min_count);
    // Full range 2^25 counts = 4096 worm turns = 7.68 m: covers the 2.8-6.2 m travel.
    DOUBLES_EQUAL(4096 * 0.020 / 10.67, kMain.maxMetres() - kMain.minMetres() + kMain.metres_per_count, 1e-9);
    CHECK(kMain.minMetres() < 2.8);
    CHECK(kMain.maxMetres() > 6.2);
}

TEST(HalEncoderScale, AuxIsCoarserWithOwnOffset) {
    DOUBLES_EQUAL(2.0 * kMain.metres_per_count, kAux.metres_per_count, 1e-15);
    LONGS_EQUAL((std::int64_t{1} << 24) - 1, kAux.max_count);
    CHECK(kAux.offset_m != kMain.offset_m);
    CHECK(kAux.minMetres() < 2.8);
    CHECK(kAux.maxMetres() > 6.2);
}

TEST(HalEncoderScale, RoundTripAtTheTravelEnds) {
    for (double L : {2.8, 4.8, 6.2}) {
        const std::int64_t c = kMain.toCounts(L);
        DOUBLES_EQUAL(L, kMain.toMetres(c), 0.5 * kMain.metres_per_count + 1e-12);
        const std::int64_t a = kAux.toCounts(L);
        DOUBLES_EQUAL(L, kAux.toMetres(a), 0.5 * kAux.metres_per_count + 1e-12);
    }
}

TEST(HalEncoderScale, RoundsToNearestCount) {
    const double q = kMain.metres_per_count;
    const double base = kMain.toMetres(1000);
    LONGS_EQUAL(1000, kMain.toCounts(base + 0.49 * q));
    LONGS_EQUAL(1001, kMain.toCounts(base + 0.51 * q));
    LONGS_EQUAL(1000, kMain.toCounts(base - 0.49 * q));
    LONGS_EQUAL(999, kMain.toCounts(base - 0.51 * q));
}

TEST(HalEncoderScale, ExtremesOfTheCountRange) {
    LONGS_EQUAL(0, kMain.toCounts(kMain.minMetres()));
    LONGS_EQUAL(kMain.max_count, kMain.toCounts(kMain.maxMetres()));
    LONGS_EQUAL(kMain.max_count - 1, kMain.toCounts(kMain.toMetres(kMain.max_count - 1)));
    LONGS_EQUAL(1, kMain.toCounts(kMain.toMetres(1)));
    CHECK_FALSE(kMain.saturates(kMain.minMetres()));
    CHECK_FALSE(kMain.saturates(kMain.maxMetres()));
}

TEST(HalEncoderScale, SaturatesOutsideTheRange) {
    LONGS_EQUAL(0, kMain.toCounts(kMain.minMetres() - 1.0));
    LONGS_EQUAL(kMain.max_count, kMain.toCounts(kMain.maxMetres() + 1.0));
    LONGS_EQUAL(kMain.max_count, kMain.toCounts(1e300));
    LONGS_EQUAL(0, kMain.toCounts(-1e300));
    CHECK(kMain.saturates(kMain.minMetres() - kMain.metres_per_count));
    CHECK(kMain.saturates(kMain.maxMetres() + kMain.metres_per_count));
    // Counts outside the device range are clamped before converting.
    DOUBLES_EQUAL(kMain.maxMetres(), kMain.toMetres(kMain.max_count + 12345), 1e-12);
    DOUBLES_EQUAL(kMain.minMetres(), kMain.toMetres(-5), 1e-12);
}

TEST(HalEncoderScale, NanGivesMinCountAndSaturates) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    LONGS_EQUAL(0, kMain.toCounts(nan));
    CHECK(kMain.saturates(nan));
}

TEST(HalEncoderScale, NegativeRangeFloorsCorrectly) {
    // A signed device (range symmetric around 0) rounds to nearest on both sides of zero.
    constexpr hal::EncoderScale s{1e-6, 0.0, -1000, 1000};
    LONGS_EQUAL(-3, s.toCounts(-3.4e-6));
    LONGS_EQUAL(-4, s.toCounts(-3.6e-6));
    LONGS_EQUAL(0, s.toCounts(-0.4e-6));
    LONGS_EQUAL(3, s.toCounts(3.4e-6));
    LONGS_EQUAL(-1000, s.toCounts(-1.0));
}
