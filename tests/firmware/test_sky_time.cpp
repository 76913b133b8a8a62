// fw::SkyTime: the loop's sky UTC. A slewing CLOCK_REALTIME (chrony's fastest, 83 ms/s) is followed
// exactly and is no step; a step is counted once and caught up with the time rate and its change
// bounded by half the sky limits for the target's speed; with nothing to follow it is taken at once.
#include <cmath>
#include "CppUTest/TestHarness.h"
#include "firmware/sky_time.hpp"
#include "hal/clock.hpp"

using namespace fw;

namespace {
constexpr std::int64_t kTick = hal::kTickNs;
constexpr double kSidereal = 7.2921150e-5;  // rad/s: a star's sky speed at the equator
const SkyTime::Limits kLim{0.67 * 3.14159265358979 / 180, 0.2 * 3.14159265358979 / 180};
}  // namespace

TEST_GROUP(FwSkyTime){};

TEST(FwSkyTime, SlewingClockIsFollowedExactly) {
    SkyTime t;
    const std::int64_t utc0 = 1'797'282'007'000'000'000;
    std::int64_t mono = 0, utc = utc0;
    for (int k = 0; k < 2000; ++k) {  // 10 s at +83 ms/s: 0.415 ms a tick
        CHECK_EQUAL(utc, t.update(mono, utc, kSidereal, kLim, hal::kTickS));
        mono += kTick;
        utc += kTick + 415'000;
    }
    CHECK_EQUAL(0u, t.steps());
    CHECK_FALSE(t.catchingUp());
}

TEST(FwSkyTime, AStepIsCaughtUpWithinTheRateAndItsChange) {
    SkyTime t;
    std::int64_t mono = 0, utc = 1'797'282'007'000'000'000;
    (void)t.update(mono, utc, kSidereal, kLim, hal::kTickS);
    const std::int64_t step = 3600 * 1'000'000'000LL;
    utc += step;
    const double vmax = 0.5 * kLim.sky_rate / kSidereal - 1, amax = 0.5 * kLim.sky_accel / kSidereal;
    std::int64_t prev = t.utcNs();
    double prev_rate = 1.0, max_rate = 0;
    int ticks = 0;
    for (; ticks < 200 * 200; ++ticks) {
        mono += kTick;
        utc += kTick;
        const std::int64_t sky = t.update(mono, utc, kSidereal, kLim, hal::kTickS);
        const double rate = static_cast<double>(sky - prev) / kTick;
        CHECK(rate - 1.0 <= vmax + 1e-6);
        // The catch-up's own change; the last tick lands on UTC from the braking curve's end.
        const double dv = std::fabs(rate - prev_rate);
        if (t.catchingUp()) CHECK(dv <= amax * hal::kTickS + 1e-6);
        else {
            UT_PRINT(StringFromFormat("last tick: rate change %.4f (amax dt %.4f)", dv, amax * hal::kTickS).asCharString());
            CHECK(dv <= 2 * amax * hal::kTickS);
        }
        max_rate = std::fmax(max_rate, rate);
        prev = sky;
        prev_rate = rate;
        if (!t.catchingUp()) break;
    }
    CHECK_EQUAL(1u, t.steps());
    CHECK_EQUAL(step, t.lastStepNs());
    CHECK_EQUAL(utc, t.utcNs());  // back on CLOCK_REALTIME exactly
    CHECK(max_rate > 0.9 * (vmax + 1));  // it used the rate it had
    const double t_catch = ticks * hal::kTickS;
    CHECK(t_catch > 3600 / (vmax + 1));  // no faster than the rate allows
    CHECK(t_catch < 3600 / vmax + 2 * vmax / amax + 1);
}

TEST(FwSkyTime, NothingToFollowTakesTheStepAtOnce) {
    SkyTime t;
    std::int64_t mono = 5, utc = 1'000'000'000'000;
    (void)t.update(mono, utc, 0, kLim, hal::kTickS);
    mono += kTick;
    utc += kTick - 2'000'000'000;  // -2 s
    CHECK(t.needsSpeed(mono, utc));
    CHECK_EQUAL(utc, t.update(mono, utc, 0.0, kLim, hal::kTickS));
    CHECK_EQUAL(1u, t.steps());
    CHECK_FALSE(t.catchingUp());
    mono += kTick;
    utc += kTick + 2'000'000;  // a 2 ms step with a NaN speed: taken at once too
    CHECK_EQUAL(utc, t.update(mono, utc, std::nan(""), kLim, hal::kTickS));
    CHECK_EQUAL(2u, t.steps());
    CHECK_FALSE(t.needsSpeed(mono + kTick, utc + kTick + 999'000));  // under 1 ms: no step
}
