// Kinematics benchmarks: IK, FK warm start (previous 5 ms tick of a 0.67 deg/s slew, cycling over the
// workspace), FK cold start, mount-angle conversions.
#include <benchmark/benchmark.h>
#include <vector>
#include "kinematics/fk.hpp"
#include "kinematics/mount.hpp"

using namespace kin;

namespace {
const Geometry& geometry() {
    static Geometry g = [] { Geometry x; buildGeometry(kDefaultGeometry, x); return x; }();
    return g;
}
struct WarmCase { Pose prev; Lengths L; };
// One case per workspace pose (Az step 15, El 30..85 step 5, hexpol -30..30 step 15).
const std::vector<WarmCase>& warmCases() {
    static std::vector<WarmCase> cases = [] {
        std::vector<WarmCase> v;
        const Geometry& g = geometry();
        const double step = 0.67 * kDeg * 0.005;
        for (double az = 0; az < 360; az += 15)
            for (double el = 30; el <= 85; el += 5)
                for (double hp = -30; hp <= 30; hp += 15) {
                    MountAngles a{az * kDeg, el * kDeg, hp * kDeg};
                    MountAngles b{a.az + 0.6 * step / std::cos(a.el), a.el - 0.8 * step, a.hexpol};
                    LegSet l;
                    inverseKinematics(g, poseFromMount(g, b), l);
                    v.push_back({poseFromMount(g, a), l.length});
                }
        return v;
    }();
    return cases;
}
}  // namespace

static void BM_IK(benchmark::State& st) {
    const Geometry& g = geometry();
    Pose p = poseFromMount(g, MountAngles{1.0, 0.8, 0.2});
    LegSet legs;
    for (auto _ : st) {
        benchmark::DoNotOptimize(p);
        inverseKinematics(g, p, legs);
        benchmark::DoNotOptimize(legs);
    }
}
BENCHMARK(BM_IK);

static void BM_IKWithUJointAngles(benchmark::State& st) {
    const Geometry& g = geometry();
    Pose p = poseFromMount(g, MountAngles{1.0, 0.8, 0.2});
    LegSet legs;
    UJointSet uj;
    for (auto _ : st) {
        benchmark::DoNotOptimize(p);
        inverseKinematics(g, p, legs);
        ujointAngles(g, p, legs, uj);
        benchmark::DoNotOptimize(uj);
    }
}
BENCHMARK(BM_IKWithUJointAngles);

static void BM_FKWarm(benchmark::State& st) {
    const Geometry& g = geometry();
    ForwardKinematics fk(g);
    const auto& cases = warmCases();
    size_t k = 0;
    int iters = 0, worst = 0;
    long n = 0;
    Pose out;
    for (auto _ : st) {
        const WarmCase& c = cases[k];
        FkResult r = fk.solve(c.L, c.prev, out);
        benchmark::DoNotOptimize(out);
        iters += r.iterations;
        worst = std::max(worst, r.iterations);
        ++n;
        if (++k == cases.size()) k = 0;
    }
    st.counters["iterations_mean"] = double(iters) / double(n);
    st.counters["iterations_worst"] = worst;
}
BENCHMARK(BM_FKWarm);

static void BM_FKCold(benchmark::State& st) {
    const Geometry& g = geometry();
    ForwardKinematics fk(g);
    const auto& cases = warmCases();
    size_t k = 0;
    Pose out;
    for (auto _ : st) {
        fk.solveCold(cases[k].L, out);
        benchmark::DoNotOptimize(out);
        if (++k == cases.size()) k = 0;
    }
}
BENCHMARK(BM_FKCold);

static void BM_MountToPose(benchmark::State& st) {
    const Geometry& g = geometry();
    MountAngles m{1.0, 0.8, 0.2};
    for (auto _ : st) {
        benchmark::DoNotOptimize(m);
        Pose p = poseFromMount(g, m);
        benchmark::DoNotOptimize(p);
    }
}
BENCHMARK(BM_MountToPose);

static void BM_PoseToMount(benchmark::State& st) {
    const Geometry& g = geometry();
    Pose p = poseFromMount(g, MountAngles{1.0, 0.8, 0.2});
    MountAngles m;
    for (auto _ : st) {
        benchmark::DoNotOptimize(p);
        mountFromPose(g, p, 0.0, m);
        benchmark::DoNotOptimize(m);
    }
}
BENCHMARK(BM_PoseToMount);
