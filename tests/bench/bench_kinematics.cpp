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

// FK with a caller-held kin::FkWarm along a path of 5 ms ticks (a 0.5 deg/s slew in Az, El and
// hexpol): chord steps with the state's factors from an extrapolated start, as the sim's truth,
// the servo and the supervisor run it. The lengths are precomputed; each benchmark iteration is one tick.
static void BM_FKWarmState(benchmark::State& st) {
    const Geometry& g = geometry();
    ForwardKinematics fk(g);
    static const std::vector<Lengths> path = [&] {
        std::vector<Lengths> v;
        MountAngles m{0.3, 40 * kDeg, -10 * kDeg};
        const double step = 0.5 * kDeg * 0.005;
        LegSet legs;
        for (int k = 0; k < 4000; ++k) {
            m.az += step;
            m.el += 0.7 * step;
            m.hexpol += 0.2 * step;
            inverseKinematics(g, poseFromMount(g, m), legs);
            v.push_back(legs.length);
        }
        return v;
    }();
    const Pose first = poseFromMount(g, MountAngles{0.3, 40 * kDeg, -10 * kDeg});
    FkWarm warm;
    Pose pose = first, out;
    size_t k = 0;
    long n = 0, iters = 0, factors = 0;
    for (auto _ : st) {
        FkResult r = fk.solve(path[k], pose, out, warm);
        benchmark::DoNotOptimize(out);
        pose = out;
        iters += r.iterations;
        factors += r.factorizations;
        ++n;
        if (++k == path.size()) {  // back to the start: a new path
            k = 0;
            pose = first;
            warm.reset();
        }
    }
    st.counters["iterations_mean"] = double(iters) / double(n);
    st.counters["factorizations_mean"] = double(factors) / double(n);
}
BENCHMARK(BM_FKWarmState);

static void BM_FKCold(benchmark::State& st) {
    const Geometry& g = geometry();
    ForwardKinematics fk(g);
    const auto& cases = warmCases();
    size_t k = 0;
    Pose out;
    for (auto _ : st) {
        benchmark::DoNotOptimize(fk.solveCold(cases[k].L, out));  // timed: the result is not checked here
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
