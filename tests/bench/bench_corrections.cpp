// All corrections of one tick: command path (telescope inverse, jack inverse) and feedback path
// (jack forward, telescope forward), with every correction on and a non-trivial set. Target <= 1 us.
#include <benchmark/benchmark.h>
#include <cmath>
#include <cstdio>
#include "corrections/correction_set.hpp"

namespace {

using kin::kArcsec;
using kin::kDeg;

corr::CorrectionSet& benchSet() {
    static corr::CorrectionSet s;
    static bool done = false;
    if (done) return s;
    done = true;
    for (int i = 0; i < 6; ++i) {
        for (int k = 0; k < corr::kPitchOrder; ++k) s.jack.pitch[i].a[k] = ((k % 2) ? -1.0 : 1.0) * 25e-6 / (k + 1);
        s.jack.beta_ref[i] = (10.0 * i - 25.0) * kDeg;
    }
    corr::TelescopeParams& t = s.telescope;
    t.ot.hx = 300 * kArcsec;
    t.ot.hy = -420 * kArcsec;
    corr::ModelCoefficients& m = t.model;
    m.ia = 60 * kArcsec; m.an = 12 * kArcsec; m.aw = -8 * kArcsec; m.ca_x = 20 * kArcsec; m.ca_y = -15 * kArcsec;
    m.npae = 10 * kArcsec; m.gc = 25 * kArcsec; m.gs = -6 * kArcsec; m.tc = 4 * kArcsec; m.ts = -3 * kArcsec;
    m.hp_xi = 0.5 * kArcsec / kDeg; m.wa = -0.54 * kArcsec; m.we = -0.99 * kArcsec; m.ea = 1.4 * kArcsec;
    m.ee = 0.8 * kArcsec; m.kx = 0.02 * kArcsec; m.ke = -0.01 * kArcsec;
    // Full-size IT: 73 x 31 x 13 (irregular in El).
    corr::InterpolationTable& it = t.it;
    it.n_az = corr::kItMaxAz;
    it.n_el = corr::kItMaxEl;
    it.n_pol = corr::kItMaxPol;
    for (int k = 0; k < it.n_az; ++k) it.az[k] = k * 360.0 / it.n_az * kDeg;
    for (int k = 0; k < it.n_el; ++k) it.el[k] = (30 + 60 * std::sqrt(k / 30.0)) * kDeg;
    for (int k = 0; k < it.n_pol; ++k) it.pol[k] = (-30 + 5 * k) * kDeg;
    for (int k = 0; k < corr::kItMaxNodes; ++k) {
        it.daz[k] = 30 * std::sin(0.37 * k) * kArcsec;
        it.del[k] = 20 * std::cos(0.21 * k) * kArcsec;
    }
    return s;
}

void BM_CorrectionsTick(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;
    sw.mode = state.range(0) ? corr::Mode::Optical : corr::Mode::Radio;
    corr::Inputs in;
    for (int i = 0; i < 6; ++i) in.jack_temp_c[i] = {8.0 + i, 5.5, 3.0};
    for (int i = 0; i < 6; ++i) in.beta[i] = (12.0 * i - 20.0) * kDeg;
    in.hexpol = 10 * kDeg;
    in.az_rate = 0.05 * kDeg;
    in.el_rate = -0.02 * kDeg;
    in.wind_speed_mps = 8;
    in.wind_from = 1.0;
    corr::Values v;
    double az = 0.1, el = 0.9, maz, mel, aaz, ael;
    corr::Lengths lact, lenc, lback;
    long failures = 0;
    int k = 0;
    for (auto _ : state) {
        // A tracking-like input that moves every tick, so nothing is cached.
        az = kin::wrap2pi(az + 1e-3);
        el = 0.55 + 0.5 * (0.5 + 0.5 * std::sin(1e-3 * k));
        ++k;
        if (corr::telescopeInverse(set.telescope, sw, in, az, el, maz, mel, v) != corr::Status::Ok) ++failures;
        for (int i = 0; i < 6; ++i) lact[i] = 4.0 + 0.1 * i + 0.5 * (mel - 1.0);  // stands in for IK
        if (corr::jackInverse(set.jack, sw, in, lact, lenc, v) != corr::Status::Ok) ++failures;
        corr::jackForward(set.jack, sw, in, lenc, lback, v);
        corr::telescopeForward(set.telescope, sw, in, maz, mel, aaz, ael, v);
        benchmark::DoNotOptimize(aaz);
        benchmark::DoNotOptimize(lback);
    }
    state.counters["failures"] = static_cast<double>(failures);
    state.counters["tel_iter"] = v.telescope_iterations;
    state.counters["jack_iter"] = v.jack_iterations;
}
BENCHMARK(BM_CorrectionsTick)->Arg(0)->Arg(1)->ArgNames({"optical"});

void BM_ItLookup(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    double az = 0.1;
    for (auto _ : state) {
        az = kin::wrap2pi(az + 1e-3);
        benchmark::DoNotOptimize(corr::interpolate(set.telescope.it, az, 1.0, 0.1));
    }
}
BENCHMARK(BM_ItLookup);

}  // namespace

namespace {
void BM_TelescopeInverse(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;
    corr::Inputs in;
    in.hexpol = 0.1;
    corr::Values v;
    double az = 0.1, maz, mel;
    for (auto _ : state) {
        az = kin::wrap2pi(az + 1e-3);
        corr::telescopeInverse(set.telescope, sw, in, az, 0.9, maz, mel, v);
        benchmark::DoNotOptimize(maz);
    }
}
BENCHMARK(BM_TelescopeInverse);

void BM_JackInverse(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;
    corr::Inputs in;
    for (int i = 0; i < 6; ++i) in.jack_temp_c[i] = {8.0 + i, 5.5, 3.0};
    corr::Values v;
    corr::Lengths lact, lenc;
    double x = 0;
    for (auto _ : state) {
        x += 1e-6;
        for (int i = 0; i < 6; ++i) lact[i] = 4.0 + 0.1 * i + x;
        corr::jackInverse(set.jack, sw, in, lact, lenc, v);
        benchmark::DoNotOptimize(lenc);
    }
}
BENCHMARK(BM_JackInverse);
}  // namespace
