#include "CppUTest/TestHarness.h"
#include "host-sim/pointing/pointing_shepard.hpp"

#include <random>

using namespace sim;

namespace {
constexpr double kD = 3.14159265358979323846 / 180.0;
double cubic(double x, double y) {
    return 0.3 + 1.2 * x - 0.7 * y + 0.4 * x * x - 0.9 * x * y + 0.25 * y * y + 0.6 * x * x * x - 0.2 * x * x * y +
           0.35 * x * y * y - 0.45 * y * y * y;
}
// A smooth field on the sphere: a component of a rotation-like vector field plus a quadrupole.
double skyField(double az, double el) {
    const double x = std::cos(el) * std::sin(az), y = std::cos(el) * std::cos(az), z = std::sin(el);
    return 0.5 * x - 0.3 * y + 0.2 * z + 0.4 * x * y - 0.1 * z * z + 0.6 * x * y * z + 0.3 * std::sin(2 * x + y);
}
// Nodes evenly in solid angle over El 30-90 (a Fibonacci spiral).
void skyNodes(int n, std::vector<double>& az, std::vector<double>& el) {
    const double s0 = 0.5, golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        el.push_back(std::asin(1.0 - (1.0 - s0) * (i + 0.5) / n));
        az.push_back(std::fmod(i * golden, 2 * 3.14159265358979323846));
    }
}
}  // namespace

TEST_GROUP(PointingShepard) {
    std::string err;
    CubicShepard sh;
};

TEST(PointingShepard, PlanarExactAtNodesAndReproducesCubics) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> x, y;
    Eigen::MatrixXd f(60, 2);
    for (int i = 0; i < 60; ++i) {
        x.push_back(u(rng));
        y.push_back(u(rng));
        f(i, 0) = cubic(x[i], y[i]);
        f(i, 1) = std::sin(3 * x[i]) * std::cos(2 * y[i]);  // not a cubic: exact only at the nodes
    }
    CHECK_TEXT(sh.buildPlanar(x, y, f, ShepardOptions(), err), err.c_str());
    for (int i = 0; i < 60; ++i) {
        Eigen::VectorXd v = sh.eval(x[i], y[i]);
        DOUBLES_EQUAL(f(i, 0), v(0), 1e-15);
        DOUBLES_EQUAL(f(i, 1), v(1), 1e-15);
    }
    double worst_cubic = 0, worst_other = 0;
    for (int j = 0; j < 200; ++j) {
        const double a = 0.8 * u(rng), b = 0.8 * u(rng);
        Eigen::VectorXd v = sh.eval(a, b);
        worst_cubic = std::fmax(worst_cubic, std::fabs(v(0) - cubic(a, b)));
        worst_other = std::fmax(worst_other, std::fabs(v(1) - std::sin(3 * a) * std::cos(2 * b)));
    }
    CHECK_TEXT(worst_cubic < 1e-10, std::to_string(worst_cubic).c_str());
    CHECK(worst_other > 1e-6);   // the second column really is interpolated, not reproduced
    CHECK_TEXT(worst_other < 0.2, std::to_string(worst_other).c_str());  // but well (60 nodes, amplitude 1)
}

TEST(PointingShepard, RejectsBadNodes) {
    std::vector<double> x(12), y(12);
    Eigen::MatrixXd f = Eigen::MatrixXd::Zero(12, 1);
    for (int i = 0; i < 12; ++i) x[i] = i, y[i] = i * i;
    x[7] = x[3], y[7] = y[3];
    CHECK_FALSE(sh.buildPlanar(x, y, f, ShepardOptions(), err));
    CHECK_TEXT(err.find("nodes 4 and 8 coincide") != std::string::npos, err.c_str());
    CHECK_FALSE(sh.buildPlanar(std::vector<double>(5), std::vector<double>(5), Eigen::MatrixXd::Zero(5, 1), ShepardOptions(), err));
    CHECK_TEXT(err.find("at least 10 nodes") != std::string::npos, err.c_str());
    x[7] = 100;
    f(2, 0) = NAN;
    CHECK_FALSE(sh.buildPlanar(x, y, f, ShepardOptions(), err));
    CHECK_TEXT(err.find("not finite") != std::string::npos, err.c_str());
}

TEST(PointingShepard, SkyExactAtNodesPeriodicAndRegularAtZenith) {
    std::vector<double> az, el;
    skyNodes(100, az, el);
    Eigen::MatrixXd f(100, 1);
    for (int i = 0; i < 100; ++i) f(i, 0) = skyField(az[i], el[i]);
    CHECK_TEXT(sh.buildSky(az, el, f, ShepardOptions(), err), err.c_str());
    for (int i = 0; i < 100; ++i) DOUBLES_EQUAL(f(i, 0), sh.eval(az[i], el[i])(0), 1e-15);
    for (double e = 32; e < 90; e += 7) {
        // Periodic: Az 0 and 360 are the same point; continuous across the seam.
        DOUBLES_EQUAL(sh.eval(0.0, e * kD)(0), sh.eval(2 * 3.14159265358979323846, e * kD)(0), 1e-12);
        DOUBLES_EQUAL(sh.eval(-1e-7, e * kD)(0), sh.eval(1e-7, e * kD)(0), 1e-6);
    }
    // At the zenith every Az is one point.
    const double z0 = sh.eval(0.0, 90 * kD)(0);
    for (double a = 10; a < 360; a += 37) DOUBLES_EQUAL(z0, sh.eval(a * kD, 90 * kD)(0), 1e-12);
    // Accurate for a smooth field (amplitude ~1): worst error over a grid.
    double worst = 0;
    for (double a = 0; a < 360; a += 5)
        for (double e = 32; e <= 90; e += 2) worst = std::fmax(worst, std::fabs(sh.eval(a * kD, e * kD)(0) - skyField(a * kD, e * kD)));
    CHECK_TEXT(worst < 0.01, std::to_string(worst).c_str());
}

TEST(PointingShepard, SkyErrorShrinksWithMoreNodes) {
    auto worstFor = [&](int n) {
        std::vector<double> az, el;
        skyNodes(n, az, el);
        Eigen::MatrixXd f(n, 1);
        for (int i = 0; i < n; ++i) f(i, 0) = skyField(az[i], el[i]);
        CubicShepard s;
        CHECK(s.buildSky(az, el, f, ShepardOptions(), err));
        double w = 0;
        for (double a = 0; a < 360; a += 7)
            for (double e = 40; e <= 88; e += 4) w = std::fmax(w, std::fabs(s.eval(a * kD, e * kD)(0) - skyField(a * kD, e * kD)));
        return w;
    };
    const double w100 = worstFor(100), w400 = worstFor(400);
    // Cubic nodal functions: error ~ h^4, h ~ n^-1/2, so 4x the nodes should gain well over 4x.
    CHECK_TEXT(w400 < w100 / 4, (std::to_string(w100) + " " + std::to_string(w400)).c_str());
}
