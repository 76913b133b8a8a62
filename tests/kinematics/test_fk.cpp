#include "CppUTest/TestHarness.h"
#include "kinematics/fk.hpp"
#include "tests/kinematics/kin_test_util.hpp"
#include "tests/support/alloc_counter.hpp"
// Device calls whose acceptance is not what a test checks are discarded with (void): it checks their effect.

using namespace kin;

TEST_GROUP(KinFk) {
    const Geometry& g = kintest::geometry();
    Lengths lengthsOf(const Pose& p) {
        LegSet l;
        inverseKinematics(g, p, l);
        return l.length;
    }
    // Legs all vertical: rotation about z changes no length, the Jacobian is singular.
    void verticalLegs(Geometry& vertical) {
        GeometryParams p = kDefaultGeometry;
        for (int i = 0; i < 6; ++i) {
            p.platform[i][0] = p.base[i][0];
            p.platform[i][1] = p.base[i][1];
            for (int k = 0; k < 3; ++k) p.base_axis[i][k] = p.platform_axis[i][k] = (k == 2);
        }
        CHECK(buildGeometry(p, vertical) == GeometryError::Ok);
    }
};

// IK -> FK over the workspace scan from a cold start: 1e-10 m and 1e-5 arcsec.
TEST(KinFk, ColdRoundTripOverWorkspace) {
    ForwardKinematics fk(g);
    double worst_t = 0, worst_r = 0;
    int failures = 0;
    kintest::forWorkspace(5, 5, 10, [&](double az, double el, double hp) {
        Pose truth = poseFromMount(g, MountAngles{az, el, hp});
        Pose out;
        FkResult r = fk.solveCold(lengthsOf(truth), out);
        if (r.status != FkStatus::Ok) { ++failures; return; }
        worst_t = std::fmax(worst_t, (out.t - truth.t).norm());
        worst_r = std::fmax(worst_r, kintest::rotationError(out.R, truth.R));
    });
    CHECK_EQUAL(0, failures);
    CHECK(worst_t <= 1e-10);
    CHECK(worst_r <= 1e-5 * kArcsec);
}

// Warm start from the previous 5 ms tick of a 0.67 deg/s slew: at most 3 iterations anywhere.
TEST(KinFk, WarmStartAtMostThreeIterationsAnywhere) {
    ForwardKinematics fk(g);
    const double step = 0.67 * kDeg * 0.005;  // rad per tick on the sky
    int worst_it = 0, total = 0, n = 0;
    double worst_t = 0, worst_r = 0;
    kintest::forWorkspace(5, 5, 10, [&](double az, double el, double hp) {
        // Slew direction varies with the pose: along El below 89 deg, else along Az and hexpol.
        MountAngles a{az, el, hp}, b{az + step / std::cos(std::fmin(el, 89 * kDeg)) * 0.6, el - step * 0.8, hp};
        Pose prev = poseFromMount(g, a), truth = poseFromMount(g, b);
        Pose out;
        FkResult r = fk.solve(lengthsOf(truth), prev, out);
        CHECK(r.status == FkStatus::Ok);
        worst_it = std::max(worst_it, r.iterations);
        total += r.iterations;
        ++n;
        worst_t = std::fmax(worst_t, (out.t - truth.t).norm());
        worst_r = std::fmax(worst_r, kintest::rotationError(out.R, truth.R));
    });
    CHECK(worst_it <= 3);
    CHECK(worst_t <= 1e-10);
    CHECK(worst_r <= 1e-5 * kArcsec);
    std::printf("\n  warm start: %d poses, mean %.2f iterations, worst %d\n", n, double(total) / n, worst_it);
}

TEST(KinFk, ZenithAndHexpolEdges) {
    ForwardKinematics fk(g);
    const MountAngles cases[] = {{0, 90 * kDeg, 0}, {123 * kDeg, 90 * kDeg, 30 * kDeg}, {0, 90 * kDeg, -30 * kDeg},
                                 {10 * kDeg, 30 * kDeg, 30 * kDeg}, {190 * kDeg, 30 * kDeg, -30 * kDeg}};
    for (const auto& m : cases) {
        Pose truth = poseFromMount(g, m), out;
        FkResult r = fk.solveCold(lengthsOf(truth), out);
        CHECK(r.status == FkStatus::Ok);
        CHECK(kintest::rotationError(out.R, truth.R) < 1e-5 * kArcsec);
    }
    // Stow: a pure translation is recovered too.
    Pose stow, out;
    stow.t = Vec3(0, 0, g.stow_dz);
    CHECK(fk.solveCold(lengthsOf(stow), out).status == FkStatus::Ok);
    DOUBLES_EQUAL(g.stow_dz, out.t.z(), 1e-10);
}

TEST(KinFk, BadInputIsReportedAndOutputUntouched) {
    ForwardKinematics fk(g);
    Lengths L = lengthsOf(Pose());
    Pose out;
    out.t = Vec3(9, 9, 9);
    Lengths nan = L;
    nan[2] = std::nan("");
    CHECK(fk.solve(nan, Pose(), out).status == FkStatus::BadInput);
    Lengths longer = L;
    longer[0] = 7.0;  // beyond 6.2 m + margin
    CHECK(fk.solveCold(longer, out).status == FkStatus::BadInput);
    Lengths shorter = L;
    shorter[5] = 1.0;
    CHECK(fk.solve(shorter, Pose(), out).status == FkStatus::BadInput);
    DOUBLES_EQUAL(9.0, out.t.x(), 0);
}

TEST(KinFk, IterationCapGivesNoConvergence) {
    FkOptions opt;
    opt.max_iterations = 1;
    ForwardKinematics fk(g, opt);
    Pose far = poseFromMount(g, MountAngles{0, 35 * kDeg, 0}), out;
    FkResult r = fk.solve(lengthsOf(far), Pose(), out);
    CHECK(r.status == FkStatus::NoConvergence);
    CHECK_EQUAL(1, r.iterations);
}

TEST(KinFk, JumpFromPreviousPoseIsRejected) {
    ForwardKinematics fk(g);
    Pose prev = poseFromMount(g, MountAngles{0, 60 * kDeg, 0});
    Pose truth = poseFromMount(g, MountAngles{0, 55 * kDeg, 0}), out;  // 5 deg in one tick
    CHECK(fk.solve(lengthsOf(truth), prev, out).status == FkStatus::Jump);
    CHECK(fk.iterate(lengthsOf(truth), prev, out).status == FkStatus::Ok);  // Newton itself converged
}

// Legs all vertical: rotation about z changes no length, the Jacobian is singular.
TEST(KinFk, SingularConfigurationIsReported) {
    Geometry vertical;
    verticalLegs(vertical);
    ForwardKinematics fk(vertical);
    Lengths L;
    L.fill(4.4);
    Pose out;
    CHECK(fk.solve(L, Pose(), out).status == FkStatus::NearSingular);
}

// Other assembly branches exist for the same lengths at large tilt (found by Newton from scattered
// starts); each one is rejected as non-physical, and the cold start returns the true pose.
TEST(KinFk, ColdStartRejectsOtherAssemblyBranches) {
    ForwardKinematics fk(g);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    int others = 0, rejected = 0;
    for (double az = 0; az < 360; az += 45) {
        Pose truth = poseFromMount(g, MountAngles{az * kDeg, 32 * kDeg, 20 * kDeg});
        Lengths L = lengthsOf(truth);
        for (int k = 0; k < 40; ++k) {
            Pose start;
            Vec3 w(u(rng), u(rng), u(rng));
            start.R = Eigen::AngleAxisd(1.5 * w.norm(), w.normalized()).toRotationMatrix();
            start.t = Vec3(u(rng), u(rng), 2 * u(rng));
            Pose sol;
            if (fk.iterate(L, start, sol).status != FkStatus::Ok) continue;
            if (kintest::rotationError(sol.R, truth.R) < 1e-6 && (sol.t - truth.t).norm() < 1e-6) continue;
            ++others;
            if (!fk.isPhysical(sol)) ++rejected;
        }
        Pose cold;
        CHECK(fk.solveCold(L, cold).status == FkStatus::Ok);
        CHECK(kintest::rotationError(cold.R, truth.R) < 1e-5 * kArcsec);
    }
    CHECK(others > 10);  // the branches really are there
    CHECK_EQUAL(others, rejected);
    CHECK(fk.isPhysical(poseFromMount(g, MountAngles{0, 32 * kDeg, 20 * kDeg})));
}

// The mirror image of the (planar) platform through the base plane has the same six lengths: here a
// pure translation by -2 z_platform. Newton converges to it from nearby; the check rejects it.
TEST(KinFk, MirrorBranchBelowTheBaseIsNonPhysical) {
    ForwardKinematics fk(g);
    Pose truth;
    Pose mirror;
    mirror.t = Vec3(0, 0, -2 * g.platform[0].z());
    Lengths a = lengthsOf(truth), b = lengthsOf(mirror);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(a[i], b[i], 1e-12);
    Pose start = mirror, sol;
    start.t += Vec3(0.05, -0.03, 0.2);
    start.R = Eigen::AngleAxisd(0.05, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    CHECK(fk.iterate(a, start, sol).status == FkStatus::Ok);
    CHECK((sol.t - mirror.t).norm() < 1e-9);
    CHECK_FALSE(fk.isPhysical(sol));
    Pose cold;
    CHECK(fk.solveCold(a, cold).status == FkStatus::Ok);
    CHECK(cold.t.norm() < 1e-10);
}

TEST(KinFk, WarmSolveAllocatesNothing) {
    ForwardKinematics fk(g);
    Pose prev = poseFromMount(g, MountAngles{1, 0.9, 0.1}), out;
    Lengths L = lengthsOf(poseFromMount(g, MountAngles{1.00005, 0.9, 0.1}));
    testsupport::AllocationScope scope;
    FkResult r = fk.solve(L, prev, out);
    Pose cold;
    (void)fk.solveCold(L, cold);
    CHECK_EQUAL(0u, scope.count());
    CHECK(r.status == FkStatus::Ok);
}


// A start pose with a NaN (a corrupted previous solution) is bad input, not a converged pose: the
// residual's max must not drop the NaN, and the output stays untouched.
TEST(KinFk, NonFiniteStartPoseIsBadInput) {
    ForwardKinematics fk(g);
    Pose start = poseFromMount(g, MountAngles{1, 0.9, 0.1}), out;
    const Lengths L = lengthsOf(start);
    out.t = Vec3(9, 9, 9);
    const double keep = start.R(1, 0);
    start.R(1, 0) = std::nan("");  // column 0 (column 2 is rebuilt by the re-orthonormalisation)
    CHECK(fk.solve(L, start, out).status == FkStatus::BadInput);
    start.R(1, 0) = keep;
    start.t.y() = INFINITY;
    CHECK(fk.iterate(L, start, out).status == FkStatus::BadInput);
    DOUBLES_EQUAL(9.0, out.t.x(), 0);
}

// A caller-held FkWarm over a path of 5 ms ticks (a slew accelerating at 0.5 deg/s^2 to 0.5 deg/s in
// Az, El and hexpol together, cruising, then stopping at 2 deg/s^2): every pose is the stateless solve's to the tolerance, after the
// first tick nearly every step is a chord step with the state's factors, the extrapolated start
// saves iterations, and the state's legs are those of the solution.
TEST(KinFk, WarmStateFollowsAPathAsTheStatelessSolve) {
    ForwardKinematics fk(g);
    FkWarm warm;
    const double dt = 0.005;
    MountAngles m{0.3, 40 * kDeg, -10 * kDeg};
    Pose with = poseFromMount(g, m), without = with;
    int ticks = 0, reused = 0, factors = 0, iters_with = 0, iters_without = 0, worst_it = 0;
    double worst_t = 0, worst_r = 0, rate = 0;
    for (int k = 0; k < 3000; ++k, ++ticks) {
        rate = k < 2500 ? std::fmin(0.5 * kDeg, rate + 0.5 * kDeg * dt) : std::fmax(0.0, rate - 2.0 * kDeg * dt);
        m.az += rate * dt;
        m.el += 0.7 * rate * dt;
        m.hexpol += 0.2 * rate * dt;
        const Lengths L = lengthsOf(poseFromMount(g, m));
        Pose a, b;
        const FkResult rw = fk.solve(L, with, a, warm);
        const FkResult rc = fk.solve(L, without, b);
        CHECK(rw.status == FkStatus::Ok);
        CHECK(rc.status == FkStatus::Ok);
        CHECK(rw.residual_m <= FkOptions().tolerance_m);
        LegSet ik;  // the state's legs are inverseKinematics' of the solution, bit for bit
        inverseKinematics(g, a, ik);
        reused += warm.legs_current;
        const LegSet& legs = fk.solutionLegs(warm);
        for (int i = 0; i < 6; ++i) {
            CHECK(ik.length[i] == legs.length[i]);
            CHECK(ik.unit[i] == legs.unit[i] && ik.arm[i] == legs.arm[i] && ik.upper[i] == legs.upper[i]);
        }
        factors += rw.factorizations;
        iters_with += rw.iterations;
        iters_without += rc.iterations;
        worst_it = std::max(worst_it, rw.iterations);
        worst_t = std::fmax(worst_t, (a.t - b.t).norm());
        worst_r = std::fmax(worst_r, kintest::rotationError(a.R, b.R));
        with = a;
        without = b;
    }
    CHECK(worst_t <= 1e-10);
    CHECK(worst_r <= 1e-5 * kArcsec);
    CHECK(worst_it <= 3);
    std::printf("\n  warm state: %d ticks, %d factorizations, %.2f iterations (stateless %.2f)\n", ticks, factors,
                double(iters_with) / ticks, double(iters_without) / ticks);
    CHECK(reused * 10 > ticks * 9);           // the legs nearly always from the last residual
    CHECK(factors <= ticks / 20);             // the Jacobian moves slowly: refactored now and then
    CHECK(iters_with * 3 < iters_without * 2);  // the extrapolated start: a third fewer steps at least
}

// A state from far away (factors of a pose 15 deg off, an extrapolation step of 10 cm) still gives
// the stateless solve's pose: the chord contracts poorly, the Jacobian is refactored.
TEST(KinFk, WarmStateFromAFarPoseRefactorsAndConverges) {
    ForwardKinematics fk(g);
    const Pose far = poseFromMount(g, MountAngles{2.0, 75 * kDeg, 20 * kDeg});
    const Pose prev = poseFromMount(g, MountAngles{1.0, 60 * kDeg, 5 * kDeg});
    const Lengths L = lengthsOf(poseFromMount(g, MountAngles{1.0001, 60.0001 * kDeg, 5 * kDeg}));
    Pose ref;
    CHECK(fk.solve(L, prev, ref).status == FkStatus::Ok);
    FkWarm warm;
    Pose tmp;
    CHECK(fk.solve(lengthsOf(far), far, tmp, warm).status == FkStatus::Ok);  // factors near `far`
    Pose out;
    FkResult r = fk.solve(L, prev, out, warm);
    CHECK(r.status == FkStatus::Ok);
    CHECK(r.factorizations >= 1);
    CHECK((out.t - ref.t).norm() <= 1e-10);
    CHECK(kintest::rotationError(out.R, ref.R) <= 1e-5 * kArcsec);
    // A wild extrapolation (the state says the last solve moved 10 cm): Ok all the same.
    warm.solution = prev;
    warm.dt = Vec3(0.1, 0, 0);
    warm.dR.setZero();
    warm.have_step = true;
    r = fk.solve(L, prev, out, warm);
    CHECK(r.status == FkStatus::Ok);
    CHECK((out.t - ref.t).norm() <= 1e-10);
}

// The statuses keep their meaning with a state: a jump is a jump, a singular configuration is
// reported (the warm attempt falls back to the stateless solve), and the state is reset after.
TEST(KinFk, WarmStateKeepsTheFailureStatuses) {
    ForwardKinematics fk(g);
    FkWarm warm;
    const Pose prev = poseFromMount(g, MountAngles{0, 60 * kDeg, 0});
    Pose out;
    CHECK(fk.solve(lengthsOf(poseFromMount(g, MountAngles{0, 60.01 * kDeg, 0})), prev, out, warm).status ==
          FkStatus::Ok);
    CHECK(warm.have_step);
    CHECK(warm.pivot_ratio > 0.0);
    const Lengths five = lengthsOf(poseFromMount(g, MountAngles{0, 55 * kDeg, 0}));
    CHECK(fk.solve(five, prev, out, warm).status == FkStatus::Jump);
    CHECK_FALSE(warm.have_step);
    CHECK_EQUAL(0.0, warm.pivot_ratio);
    Lengths nan = lengthsOf(prev);
    nan[2] = std::nan("");
    CHECK(fk.solve(nan, prev, out, warm).status == FkStatus::BadInput);

    Geometry vertical;
    verticalLegs(vertical);  // singular, as in SingularConfigurationIsReported
    ForwardKinematics fkv(vertical);
    Lengths L;
    L.fill(4.4);
    FkWarm stale;  // the default geometry's factors: well conditioned, wrong for this mechanism
    CHECK(fk.solve(lengthsOf(prev), prev, out, stale).status == FkStatus::Ok);
    CHECK(fkv.solve(L, Pose(), out, stale).status == FkStatus::NearSingular);
    CHECK_EQUAL(0.0, stale.pivot_ratio);
}

// At rest (the same lengths again from the last solution) the state answers at once with that
// solution, certified by its residual; new lengths are solved again.
TEST(KinFk, WarmStateAtRestReturnsTheLastSolution) {
    ForwardKinematics fk(g);
    FkWarm warm;
    const Pose prev = poseFromMount(g, MountAngles{1, 0.9, 0.1});
    const Lengths L = lengthsOf(poseFromMount(g, MountAngles{1.0001, 0.9, 0.1}));
    Pose a, b;
    const FkResult first = fk.solve(L, prev, a, warm);
    CHECK(first.status == FkStatus::Ok);
    CHECK(first.iterations >= 1);
    const FkResult again = fk.solve(L, a, b, warm);
    CHECK(again.status == FkStatus::Ok);
    CHECK_EQUAL(0, again.iterations);
    CHECK(b.R == a.R && b.t == a.t);
    CHECK(again.residual_m <= FkOptions().tolerance_m);
    Lengths moved = L;
    moved[3] += 1e-6;
    Pose c;
    CHECK(fk.solve(moved, b, c, warm).iterations >= 1);
    CHECK(fk.solve(L, prev, c, warm).iterations >= 1);  // from another start: solved, not recalled
}

// The servo's geometry changes in place with the cone temperature (its ForwardKinematics holds a
// reference): at rest the last solution is not returned unless it still fits the geometry now.
TEST(KinFk, WarmStateAtRestFollowsAGeometryChangedInPlace) {
    Geometry geo = g;
    ForwardKinematics fk(geo);
    FkWarm warm;
    const Lengths L = lengthsOf(poseFromMount(g, MountAngles{1.0001, 0.9, 0.1}));
    Pose a, b;
    CHECK(fk.solve(L, poseFromMount(g, MountAngles{1, 0.9, 0.1}), a, warm).status == FkStatus::Ok);
    GeometryParams p = kDefaultGeometry;
    for (auto& b_i : p.base) b_i[2] += 50e-6;  // the support cone 50 um higher
    CHECK(buildGeometry(p, geo) == GeometryError::Ok);
    const FkResult r = fk.solve(L, a, b, warm);
    CHECK(r.status == FkStatus::Ok);
    CHECK(r.iterations >= 1);
    LegSet legs;
    inverseKinematics(geo, b, legs);
    for (int i = 0; i < kJacks; ++i) DOUBLES_EQUAL(L[i], legs.length[i], FkOptions().tolerance_m);
    DOUBLES_EQUAL(a.t.z() + 50e-6, b.t.z(), 1e-6);  // the platform rides up with the cone
    for (int i = 0; i < kJacks; ++i) CHECK(fk.solutionLegs(warm).length[i] == legs.length[i]);
}

TEST(KinFk, WarmStateSolveAllocatesNothing) {
    ForwardKinematics fk(g);
    FkWarm warm;
    Pose prev = poseFromMount(g, MountAngles{1, 0.9, 0.1}), out;
    testsupport::AllocationScope scope;
    for (int k = 1; k <= 10; ++k) {
        CHECK(fk.solve(lengthsOf(poseFromMount(g, MountAngles{1 + 5e-5 * k, 0.9, 0.1})), prev, out, warm).status ==
              FkStatus::Ok);
        prev = out;
    }
    CHECK_EQUAL(0u, scope.count());
}
