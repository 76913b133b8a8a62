#include "CppUTest/TestHarness.h"
#include "kinematics/ik.hpp"
#include "tests/kinematics/kin_test_util.hpp"
#include "tests/support/alloc_counter.hpp"

using namespace kin;

TEST_GROUP(KinIk) {
    const Geometry& g = kintest::geometry();
};

TEST(KinIk, PureLiftMatchesClosedForm) {
    Pose p;
    p.t = Vec3(0, 0, -0.5);
    LegSet legs;
    inverseKinematics(g, p, legs);
    for (int i = 0; i < 6; ++i) {
        Vec3 d = g.platform[i] - g.base[i];
        double expect = std::sqrt(d.x() * d.x() + d.y() * d.y() + (d.z() - 0.5) * (d.z() - 0.5));
        DOUBLES_EQUAL(expect, legs.length[i], 1e-12);
        DOUBLES_EQUAL(1.0, legs.unit[i].norm(), 1e-15);
    }
}

// Each Jacobian column against a central difference of IK (translation, then a small rotation).
TEST(KinIk, JacobianMatchesFiniteDifferences) {
    Pose p = poseFromMount(g, MountAngles{200 * kDeg, 40 * kDeg, 20 * kDeg});
    LegSet legs;
    inverseKinematics(g, p, legs);
    Mat6 J;
    jacobian(legs, J);
    const double h = 1e-6;
    for (int c = 0; c < 6; ++c) {
        Pose a = p, b = p;
        Vec3 e = Vec3::Zero();
        e(c % 3) = h;
        if (c < 3) { a.t += e; b.t -= e; }
        else {
            a.R = Eigen::AngleAxisd(h, e.normalized()).toRotationMatrix() * p.R;
            b.R = Eigen::AngleAxisd(-h, e.normalized()).toRotationMatrix() * p.R;
        }
        LegSet la, lb;
        inverseKinematics(g, a, la);
        inverseKinematics(g, b, lb);
        for (int i = 0; i < 6; ++i) DOUBLES_EQUAL((la.length[i] - lb.length[i]) / (2 * h), J(i, c), 1e-8);
    }
}

// Leg rates and accelerations along a slew with acceleration, against finite differences of IK.
TEST(KinIk, LegRatesAndAccelerationsMatchFiniteDifferencesAlongSlew) {
    const MountAngles m0{30 * kDeg, 50 * kDeg, -10 * kDeg};
    const MountRates rate{0.5 * kDeg, -0.3 * kDeg, 0.1 * kDeg};   // rad/s
    const MountRates acc{0.05 * kDeg, 0.02 * kDeg, -0.03 * kDeg}; // rad/s^2
    auto at = [&](double t) {
        return MountAngles{m0.az + rate.az * t + 0.5 * acc.az * t * t, m0.el + rate.el * t + 0.5 * acc.el * t * t,
                           m0.hexpol + rate.hexpol * t + 0.5 * acc.hexpol * t * t};
    };
    auto lengths = [&](double t) {
        LegSet l;
        inverseKinematics(g, poseFromMount(g, at(t)), l);
        return l.length;
    };
    double worst_rate = 0, worst_acc = 0;
    for (double t = 0; t <= 20; t += 2.5) {
        MountAngles m = at(t);
        MountRates r{rate.az + acc.az * t, rate.el + acc.el * t, rate.hexpol + acc.hexpol * t};
        LegSet legs;
        inverseKinematics(g, poseFromMount(g, m), legs);
        Twist tw = mountTwist(m, r);
        Twist dtw;
        dtw.w = mountAngularAcceleration(m, r, acc);
        Lengths rates, accs;
        legRates(legs, tw, rates);
        legAccelerations(legs, tw, dtw, accs);
        const double h = 1e-3;
        Lengths lp = lengths(t + h), lm = lengths(t - h), l0 = lengths(t);
        for (int i = 0; i < 6; ++i) {
            worst_rate = std::fmax(worst_rate, std::fabs((lp[i] - lm[i]) / (2 * h) - rates[i]));
            worst_acc = std::fmax(worst_acc, std::fabs((lp[i] - 2 * l0[i] + lm[i]) / (h * h) - accs[i]));
        }
    }
    CHECK(worst_rate < 1e-9);  // m/s (difference error ~h^2)
    CHECK(worst_acc < 1e-6);   // m/s^2 (limited by rounding in the second difference)
}

// The angles reconstruct the leg direction: frame * Rx(a1) Ry(a2) e_z = u, lower and upper.
TEST(KinIk, UJointAnglesReconstructLegDirection) {
    kintest::forWorkspace(45, 15, 15, [&](double az, double el, double hp) {
        Pose p = poseFromMount(g, MountAngles{az, el, hp});
        LegSet legs;
        inverseKinematics(g, p, legs);
        UJointSet uj;
        ujointAngles(g, p, legs, uj);
        for (int i = 0; i < 6; ++i) {
            auto rebuild = [](const Mat3& f, const UJointAngles& a) {
                return Vec3(f * (Eigen::AngleAxisd(a.a1, Vec3::UnitX()) * Eigen::AngleAxisd(a.a2, Vec3::UnitY()) *
                                 Vec3::UnitZ()));
            };
            CHECK((rebuild(g.lower_frame[i], uj.lower[i]) - legs.unit[i]).norm() < 1e-12);
            CHECK((rebuild(p.R * g.upper_frame[i], uj.upper[i]) - legs.unit[i]).norm() < 1e-12);
        }
    });
}

// The max-only form agrees with the largest of the twelve decomposed angles, over the workspace and
// beyond it (poses rotated 70 deg off the pointing, where some joints pass 52 deg), and for a leg
// direction behind a joint's frame (l_z <= 0: |a1| above 90 deg).
TEST(KinIk, UJointMaxAngleIsTheLargestOfTheTwelve) {
    double worst = 0, largest = 0;
    kintest::forWorkspace(10, 5, 10, [&](double az, double el, double hp) {
        for (double tilt : {0.0, 0.6, 1.2}) {
            Pose p = poseFromMount(g, MountAngles{az, el, hp});
            p.R = Mat3(Eigen::AngleAxisd(tilt, Vec3::UnitX())) * p.R;
            LegSet legs;
            inverseKinematics(g, p, legs);
            UJointSet uj;
            ujointAngles(g, p, legs, uj);
            worst = std::fmax(worst, std::fabs(ujointMaxAngle(g, p, legs) - uj.max_abs));
            largest = std::fmax(largest, uj.max_abs);
        }
    });
    CHECK(worst < 1e-14);
    CHECK(largest > 60 * kDeg);  // the scan did reach beyond the joints' range
    Pose p = poseFromMount(g, MountAngles{0, 60 * kDeg, 0});
    LegSet legs;
    inverseKinematics(g, p, legs);
    legs.unit[2] = -legs.unit[2];  // a leg pointing back through its lower joint
    UJointSet uj;
    ujointAngles(g, p, legs, uj);
    CHECK(uj.max_abs > 90 * kDeg);
    DOUBLES_EQUAL(uj.max_abs, ujointMaxAngle(g, p, legs), 1e-14);
}

// Twist about the leg: F_l^T F_u is a rotation about z by beta (independent computation).
TEST(KinIk, LegTwistIsTheRelativeRotationAboutTheLeg) {
    Pose p = poseFromMount(g, MountAngles{75 * kDeg, 35 * kDeg, 25 * kDeg});
    LegSet legs;
    inverseKinematics(g, p, legs);
    UJointSet uj;
    ujointAngles(g, p, legs, uj);
    Lengths beta;
    legTwist(g, p, legs, beta);
    double spread = 0;
    for (int i = 0; i < 6; ++i) {
        auto carried = [](const Mat3& f, const UJointAngles& a) {
            return Mat3(f * Eigen::AngleAxisd(a.a1, Vec3::UnitX()) * Eigen::AngleAxisd(a.a2, Vec3::UnitY()));
        };
        Mat3 rel = carried(g.lower_frame[i], uj.lower[i]).transpose() * carried(p.R * g.upper_frame[i], uj.upper[i]);
        DOUBLES_EQUAL(1.0, rel(2, 2), 1e-12);  // both carry z along the leg
        DOUBLES_EQUAL(std::atan2(rel(1, 0), rel(0, 0)), beta[i], 1e-12);
        spread = std::fmax(spread, std::fabs(beta[i]));
    }
    CHECK(spread > 1e-3);  // the pose does twist the legs
}

TEST(KinIk, AllocatesNothing) {
    Pose p = poseFromMount(g, MountAngles{1, 0.8, 0.2});
    LegSet legs;
    UJointSet uj;
    Mat6 J;
    Lengths r;
    testsupport::AllocationScope scope;
    inverseKinematics(g, p, legs);
    ujointAngles(g, p, legs, uj);
    jacobian(legs, J);
    legRates(legs, mountTwist(MountAngles{1, 0.8, 0.2}, MountRates{0.01, 0.01, 0}), r);
    CHECK_EQUAL(0u, scope.count());
}
