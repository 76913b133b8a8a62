// Benchmarks of kinematics/sky: the per-tick observe() (every 5 ms), the 1 Hz update(), hd2ae and
// the parallactic angle.
#include <benchmark/benchmark.h>

#include "kinematics/sky.hpp"

namespace {

std::int64_t benchT0() {
    std::int64_t t = 0;
    kin::utcNsFromCalendar(2026, 12, 14, 8, 0, 0, 0, &t);
    return t;
}

void BM_ApparentPlacePerTick(benchmark::State& state) {
    kin::ApparentPlace ap;
    const std::int64_t t0 = benchT0();
    ap.update(t0, 0.087, kin::kMaunaLoa);
    const kin::Star crab{83.633 * kin::kDeg, 22.0145 * kin::kDeg, -11.5, 2.0, 0.5, 0.0};
    kin::Observed o{};
    std::int64_t k = 0;
    for (auto _ : state) {
        ap.observe(crab, t0 + (k++ % 200) * 5000000LL, &o);
        benchmark::DoNotOptimize(o);
    }
}
BENCHMARK(BM_ApparentPlacePerTick);

void BM_ApparentPlaceUpdate(benchmark::State& state) {
    kin::ApparentPlace ap;
    const std::int64_t t0 = benchT0();
    std::int64_t k = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(ap.update(t0 + (k++) * 1000000000LL, 0.087, kin::kMaunaLoa));
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_ApparentPlaceUpdate);

void BM_Hd2ae(benchmark::State& state) {
    double ha = -3.0, az = 0.0, el = 0.0;
    for (auto _ : state) {
        kin::hd2ae(ha, 0.4, kin::kMaunaLoa.lat_rad, &az, &el);
        benchmark::DoNotOptimize(az);
        benchmark::DoNotOptimize(el);
        ha = ha > 3.0 ? -3.0 : ha + 1e-3;
    }
}
BENCHMARK(BM_Hd2ae);

void BM_ParallacticAngle(benchmark::State& state) {
    double ha = -3.0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(kin::parallacticAngle(ha, 0.4, kin::kMaunaLoa.lat_rad));
        ha = ha > 3.0 ? -3.0 : ha + 1e-3;
    }
}
BENCHMARK(BM_ParallacticAngle);

void BM_LocalApparentSiderealTime(benchmark::State& state) {
    const std::int64_t t0 = benchT0();
    std::int64_t k = 0;
    double last = 0.0;
    for (auto _ : state) {
        kin::localApparentSiderealTime(t0 + (k++) * 5000000LL, 0.087, kin::kMaunaLoa.lon_rad, &last);
        benchmark::DoNotOptimize(last);
    }
}
BENCHMARK(BM_LocalApparentSiderealTime);

}  // namespace
