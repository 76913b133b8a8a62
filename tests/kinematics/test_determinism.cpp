// The arithmetic the closed loop shares with every architecture it is built for: Eigen's products
// rounded term by term (never fused into multiply-adds) and kin::planarNorm. These run on x86-64 and
// under qemu on aarch64 (make test ARCH=aarch64), where a fused product would fail them.
#include "CppUTest/TestHarness.h"
#include "kinematics/types.hpp"

#include <cmath>
#include <cstdint>
#include <random>

using namespace kin;

TEST_GROUP(KinDeterminism) {
    // a * b = 1 - 2^-60 exactly, which rounds to 1: a * b - 1 is 0 when the product is rounded
    // first and -2^-60 when fused.
    const double a = 1 + std::ldexp(1.0, -30);
    const double b = 1 - std::ldexp(1.0, -30);
};

TEST(KinDeterminism, EigenProductsRoundEachProductAsWritten) {
    Eigen::Matrix2d m2;
    m2 << -1, a, -1, a;
    const Eigen::Vector2d r2 = m2 * Eigen::Vector2d(1, b);
    Mat3 m3;
    m3 << -1, a, 0, -1, a, 0, -1, a, 0;
    const Vec3 r3 = m3 * Vec3(1, b, 0);
    Eigen::Matrix<double, 6, 6> m6 = Eigen::Matrix<double, 6, 6>::Zero();
    m6.col(0).setConstant(-1);
    m6.col(5).setConstant(a);
    Eigen::Matrix<double, 6, 1> v6 = Eigen::Matrix<double, 6, 1>::Zero();
    v6(0) = 1;
    v6(5) = b;
    const Eigen::Matrix<double, 6, 1> r6 = m6 * v6;
    for (int i = 0; i < 2; ++i) DOUBLES_EQUAL(0.0, r2(i), 0.0);
    for (int i = 0; i < 3; ++i) DOUBLES_EQUAL(0.0, r3(i), 0.0);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(0.0, r6(i), 0.0);
    DOUBLES_EQUAL(0.0, Vec3(-1, a, 0).dot(Vec3(1, b, 0)), 0.0);
}

// Exact where the root is representable, within an ulp of hypot elsewhere (m and unit-vector scales).
TEST(KinDeterminism, PlanarNormIsTheRoundedRootOfTheUnfusedSum) {
    DOUBLES_EQUAL(5.0, planarNorm(3, -4), 0.0);
    DOUBLES_EQUAL(13.0, planarNorm(-5, 12), 0.0);
    DOUBLES_EQUAL(0.0, planarNorm(0, 0), 0.0);
    DOUBLES_EQUAL(1e-12, planarNorm(0, -1e-12), 0.0);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-3, 3);
    double worst_ulps = 0;
    for (int k = 0; k < 100000; ++k) {
        const double x = u(rng), y = u(rng) * (k % 2 ? 1.0 : 1e-9);
        const double h = std::hypot(x, y);
        worst_ulps = std::fmax(worst_ulps, std::fabs(planarNorm(x, y) - h) / (std::nextafter(h, 10.0) - h));
    }
    CHECK(worst_ulps <= 1.0);
}
