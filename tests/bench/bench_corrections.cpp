// All corrections of one servo tick, as Servo::tick calls them: feedback path (jack forward, B3's
// spindle twist, telescope forward) and command path (telescope inverse, jack inverse), every
// correction on, a full-size IT, along a tracked path. Target <= 1 us. Also the parts alone.
#include <benchmark/benchmark.h>
#include <cmath>
#include <cstdio>
#include <vector>
#include "corrections/correction_set.hpp"
#include "kinematics/ik.hpp"
#include "kinematics/mount.hpp"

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

// One point of a track, with what Servo::tick (firmware/servo.cpp) hands to the corrections there.
struct TickPoint {
    double az = 0, el = 0, hexpol = 0;  // desired (actual) direction: command-path input, rad
    corr::Lengths l_act{};              // IK of the commanded mount pose: jack-inverse input, m
    corr::Lengths l_enc{};              // the encoders at that pose: jack-forward input, m
    kin::Pose pose;                     // the pose the FK finds: B3's spindle twist
    double mount_az = 0, mount_el = 0;  // its mount angles: telescope-forward input, rad
};
struct TickOut {
    corr::Values v;                     // feedback-path telemetry
    corr::Lengths l_act{}, l_enc{};
    double az = 0, el = 0, maz = 0, mel = 0;
    double cmd_daz = 0, cmd_del = 0;    // the servo's warm start: last command-path correction
    corr::Lengths cmd_dl{};             // the same for the jack inverse
};
const kin::Geometry& benchGeometry() {
    static kin::Geometry g = [] { kin::Geometry x; kin::buildGeometry(kin::kDefaultGeometry, x); return x; }();
    return g;
}

corr::Inputs benchInputs() {
    corr::Inputs in;
    for (int i = 0; i < 6; ++i) in.jack_temp_c[i] = {8.0 + i, 5.5 - 0.5 * i, 3.0 + 0.2 * i};
    in.wind_speed_mps = 8;
    in.wind_from = 1.0;
    return in;
}

// The corrections' share of one servo tick, in the servo's order: feedback path (B13 at the
// encoders, B3's twist of the measured pose, B14/B15 at its mount angles), then the command path
// for the next setpoint (B14/B15 inverted from the previous tick's correction, the IK in between is
// the servo's, B13 inverted, also from the previous tick's correction). The slow terms are the
// servo's 1 Hz cache.
__attribute__((noinline)) int servoCorrections(const corr::CorrectionSet& set, const corr::JackSlow& jslow,
                                               const corr::TelescopeSlow& tslow, const corr::Switches& sw,
                                               corr::Inputs& in, const TickPoint& p, TickOut& o) {
    const kin::Geometry& g = benchGeometry();
    int failures = 0;
    corr::jackForward(set.jack, jslow, sw, in, p.l_enc, o.l_act, o.v);
    if (sw.on(corr::kRotation)) {
        kin::LegSet legs;
        kin::inverseKinematics(g, p.pose, legs);
        kin::legTwist(g, p.pose, legs, in.beta);
    }
    in.hexpol = p.hexpol;
    corr::telescopeForward(set.telescope, tslow, sw, in, p.mount_az, p.mount_el, o.az, o.el, o.v);
    corr::Values vc;  // the servo discards the command path's values
    if (corr::telescopeInverse(set.telescope, tslow, sw, in, p.az, p.el, o.maz, o.mel, vc, o.cmd_daz, o.cmd_del) ==
        corr::Status::Ok) {
        o.cmd_daz = kin::wrapPi(p.az - o.maz);
        o.cmd_del = p.el - o.mel;
    } else {
        ++failures;
        o.cmd_daz = o.cmd_del = 0;
    }
    if (corr::jackInverse(set.jack, jslow, sw, in, p.l_act, o.l_enc, vc, &o.cmd_dl) == corr::Status::Ok) {
        o.cmd_dl = vc.dl_tot;
    } else {
        ++failures;
        o.cmd_dl.fill(0.0);
    }
    return failures;
}

// A track sampled every 5 ms tick: Az at 2 deg/s round the circle, El 45 +- 40 deg and hexpol
// +-30 deg varying slowly, so successive ticks are as close as in a real run and the whole IT is
// crossed. The command path of each point is solved here, outside the timed loop.
const std::vector<TickPoint>& benchTrack(corr::Mode mode) {
    static std::vector<TickPoint> track[2];
    std::vector<TickPoint>& t = track[mode == corr::Mode::Optical];
    if (!t.empty()) return t;
    const corr::CorrectionSet& set = benchSet();
    const kin::Geometry& g = benchGeometry();
    corr::Switches sw;
    sw.mode = mode;
    corr::Inputs in = benchInputs();
    constexpr int kTicks = 36000;  // 180 s
    t.resize(kTicks);
    for (int k = 0; k < kTicks; ++k) {
        TickPoint& p = t[k];
        const double s = k * 0.005;
        p.az = kin::wrap2pi(2.0 * kDeg * s);
        p.el = (45 + 40 * std::sin(2 * kin::kPi * s / 90)) * kDeg;
        p.hexpol = 30 * std::sin(2 * kin::kPi * s / 60) * kDeg;
        in.hexpol = p.hexpol;
        corr::Values v;
        corr::telescopeInverse(set.telescope, sw, in, p.az, p.el, p.mount_az, p.mount_el, v);
        p.pose = kin::poseFromMount(g, kin::MountAngles{p.mount_az, p.mount_el, p.hexpol});
        kin::LegSet legs;
        kin::inverseKinematics(g, p.pose, legs);
        kin::legTwist(g, p.pose, legs, in.beta);
        p.l_act = legs.length;
        corr::jackInverse(set.jack, sw, in, p.l_act, p.l_enc, v);
    }
    return t;
}

void BM_CorrectionsTick(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;  // every correction on
    sw.mode = state.range(0) ? corr::Mode::Optical : corr::Mode::Radio;
    const std::vector<TickPoint>& track = benchTrack(sw.mode);
    corr::Inputs in = benchInputs();
    const corr::JackSlow jslow = corr::jackSlow(set.jack, in);
    const corr::TelescopeSlow tslow = corr::telescopeSlow(set.telescope, in);
    TickOut o;
    long failures = 0;
    std::size_t k = 0;
    for (auto _ : state) {
        failures += servoCorrections(set, jslow, tslow, sw, in, track[k], o);
        k = k + 1 == track.size() ? 0 : k + 1;
        benchmark::DoNotOptimize(o);
    }
    state.counters["failures"] = static_cast<double>(failures);
}
BENCHMARK(BM_CorrectionsTick)->Arg(0)->Arg(1)->ArgNames({"optical"});

// B3's input alone: the spindle twist of the measured pose (IK, then kin::legTwist).
void BM_CorrTwist(benchmark::State& state) {
    const std::vector<TickPoint>& track = benchTrack(corr::Mode::Radio);
    const kin::Geometry& g = benchGeometry();
    corr::Lengths beta;
    std::size_t k = 0;
    for (auto _ : state) {
        const kin::Pose& pose = track[k].pose;
        kin::LegSet legs;
        kin::inverseKinematics(g, pose, legs);
        kin::legTwist(g, pose, legs, beta);
        k = k + 1 == track.size() ? 0 : k + 1;
        benchmark::DoNotOptimize(beta);
    }
}
BENCHMARK(BM_CorrTwist);

void BM_CorrItLookup(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    const corr::ItPrepared axes = corr::itPrepared(set.telescope.it);  // as in TelescopeSlow
    double az = 0.1;
    for (auto _ : state) {
        az = kin::wrap2pi(az + 1e-3);
        benchmark::DoNotOptimize(corr::interpolate(set.telescope.it, axes, az, 1.0, 0.1));
    }
}
BENCHMARK(BM_CorrItLookup);

}  // namespace

namespace {
void BM_CorrTelescopeInverse(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;
    corr::Inputs in;
    in.hexpol = 0.1;
    const corr::TelescopeSlow slow = corr::telescopeSlow(set.telescope, in);  // the servo's 1 Hz cache
    corr::Values v;
    double az = 0.1, maz, mel;
    for (auto _ : state) {  // cold start: inputs 0.06 deg apart
        az = kin::wrap2pi(az + 1e-3);
        corr::telescopeInverse(set.telescope, slow, sw, in, az, 0.9, maz, mel, v);
        benchmark::DoNotOptimize(maz);
    }
}
BENCHMARK(BM_CorrTelescopeInverse);

void BM_CorrJackInverse(benchmark::State& state) {
    const corr::CorrectionSet& set = benchSet();
    corr::Switches sw;
    corr::Inputs in;
    for (int i = 0; i < 6; ++i) in.jack_temp_c[i] = {8.0 + i, 5.5, 3.0};
    const corr::JackSlow slow = corr::jackSlow(set.jack, in);  // the servo's 1 Hz cache
    corr::Values v;
    corr::Lengths lact, lenc;
    double x = 0;
    for (auto _ : state) {
        x += 1e-6;
        for (int i = 0; i < 6; ++i) lact[i] = 4.0 + 0.1 * i + x;
        corr::jackInverse(set.jack, slow, sw, in, lact, lenc, v);
        benchmark::DoNotOptimize(lenc);
    }
}
BENCHMARK(BM_CorrJackInverse);
}  // namespace
