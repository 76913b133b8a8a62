#include "CppUTest/TestHarness.h"
#include "corrections/correction_set.hpp"
#include "kinematics/mount.hpp"
#include "kinematics/ik.hpp"
#include "tests/support/alloc_counter.hpp"

namespace corrtest {
const corr::CorrectionSet& richSet();
corr::Inputs richInputs();
}

using namespace corr;

TEST_GROUP(CorrPitch) {};

// B1, Horner on u = (L - 4.5)/1.7. L = 5.35 m: u = 0.85/1.7 = 0.5.
// dL = 2e-5 * 0.5 - 1e-5 * 0.25 + 3e-6 * 0.5^10 = 1e-5 - 2.5e-6 + 2.9296875e-9 = 7.5029296875e-6 m.
// slope = (a1 + 2 a2 u + 10 a10 u^9)/h = (2e-5 - 1e-5 + 3e-5/512)/1.7 = 1.005859375e-5/1.7 = 5.9168198529e-6.
TEST(CorrPitch, HandValue) {
    PitchPolynomial p;
    p.centre_m = 4.5;
    p.half_range_m = 1.7;
    p.a[0] = 2e-5;
    p.a[1] = -1e-5;
    p.a[9] = 3e-6;
    double slope = 0;
    DOUBLES_EQUAL(7.5029296875e-6, pitchCorrection(p, 5.35, &slope), 1e-18);
    DOUBLES_EQUAL(5.9168198529e-6, slope, 1e-15);
    // Beyond the calibrated range the value at u = +-1 is held: a1 + a2 + a10 = 1.3e-5, slope 0.
    DOUBLES_EQUAL(1.3e-5, pitchCorrection(p, 7.0, &slope), 1e-18);
    DOUBLES_EQUAL(0.0, slope, 0.0);
    // u = -1: -a1 + a2 + a10 = -2e-5 - 1e-5 + 3e-6 = -2.7e-5.
    DOUBLES_EQUAL(-2.7e-5, pitchCorrection(p, 1.0), 1e-18);
}

// Horner against the plain power sum with all ten coefficients, and the slope against a difference.
TEST(CorrPitch, HornerMatchesPowerSumAndSlope) {
    const PitchPolynomial& p = corrtest::richSet().jack.pitch[2];
    for (double L = 2.8; L <= 6.2; L += 0.17) {
        double u = (L - p.centre_m) / p.half_range_m, sum = 0, uk = 1;
        for (int k = 0; k < kPitchOrder; ++k) { uk *= u; sum += p.a[k] * uk; }
        double slope;
        DOUBLES_EQUAL(sum, pitchCorrection(p, L, &slope), 1e-17);
        const double h = 1e-5;
        DOUBLES_EQUAL((pitchCorrection(p, L + h) - pitchCorrection(p, L - h)) / (2 * h), slope, 1e-10);
    }
}

// The prepared form (JackSlow: 1/h and the derivative's coefficients k a_k / h, value and slope in
// one pass) gives the same bits as the polynomial form, and its slope is the analytic derivative of
// the power sum (not only a finite difference) over the travel and beyond the calibrated range.
TEST(CorrPitch, PreparedFormMatchesPowerSumDerivative) {
    for (int i = 0; i < 6; ++i) {
        const PitchPolynomial& p = corrtest::richSet().jack.pitch[i];
        const PitchPrepared q = pitchPrepared(p);
        for (double L = 2.5; L <= 6.5; L += 0.0731) {
            double s1, s2;
            const double d1 = pitchCorrection(p, L, &s1), d2 = pitchCorrection(q, L, &s2);
            DOUBLES_EQUAL(d1, d2, 0.0);
            DOUBLES_EQUAL(s1, s2, 0.0);
            DOUBLES_EQUAL(d1, pitchCorrection(q, L), 0.0);  // the value does not depend on the slope
            const double u = (L - p.centre_m) / p.half_range_m;
            double ds = 0, uk = 1;  // sum k a_k u^(k-1) / h
            for (int k = 0; k < kPitchOrder; ++k) { ds += (k + 1) * p.a[k] * uk; uk *= u; }
            DOUBLES_EQUAL(std::fabs(u) <= 1 ? ds / p.half_range_m : 0.0, s2, 1e-15);
        }
    }
}

TEST_GROUP(CorrThermal) {
    std::array<double, 3> P{{0.5, 2.5, 4.5}};
    std::array<double, 3> T{{19.0, 21.0, 18.0}};  // dT = 2, 4, 1 K against 17 C
};

// Integral of the piecewise-linear dT from 0 to L, by hand:
// [0, 0.5]: 2 * 0.5 = 1.0; [0.5, 2.5]: (2 + 4)/2 * 2 = 6.0; [2.5, 4.5]: (4 + 1)/2 * 2 = 5.0;
// [4.5, 4.8]: 1 * 0.3 = 0.3. Sum 12.3 K m, times 12e-6/K = 1.476e-4 m.
TEST(CorrThermal, HandValues) {
    double slope;
    DOUBLES_EQUAL(1.476e-4, thermalCorrection(P, T, 12e-6, 17.0, 4.8, &slope), 1e-16);
    DOUBLES_EQUAL(12e-6 * 1.0, slope, 1e-18);
    // L = 1.5: 1.0 + (2 + 3)/2 * 1.0 = 3.5 K m (dT(1.5) = 2 + 2 * 1/2 = 3) -> 4.2e-5 m.
    DOUBLES_EQUAL(4.2e-5, thermalCorrection(P, T, 12e-6, 17.0, 1.5, &slope), 1e-16);
    DOUBLES_EQUAL(12e-6 * 3.0, slope, 1e-18);
    // L = 0.3, below P1: 2 * 0.3 = 0.6 K m -> 7.2e-6 m.
    DOUBLES_EQUAL(7.2e-6, thermalCorrection(P, T, 12e-6, 17.0, 0.3), 1e-17);
    // L = 3.5: 7.0 + (4 + 2.5)/2 * 1.0 = 10.25 K m (dT(3.5) = 4 - 3 * 1/2 = 2.5) -> 1.23e-4 m.
    DOUBLES_EQUAL(1.23e-4, thermalCorrection(P, T, 12e-6, 17.0, 3.5), 1e-16);
}

// Uniform temperature: alpha dT L exactly; the integral is continuous at the sensors.
TEST(CorrThermal, UniformAndContinuous) {
    std::array<double, 3> uniform{{27.0, 27.0, 27.0}};
    DOUBLES_EQUAL(12e-6 * 10.0 * 4.8, thermalCorrection(P, uniform, 12e-6, 17.0, 4.8), 1e-16);
    for (double x : P) {
        double a = thermalCorrection(P, T, 12e-6, 17.0, x - 1e-9), b = thermalCorrection(P, T, 12e-6, 17.0, x + 1e-9);
        DOUBLES_EQUAL(a, b, 1e-12);  // a jump would be ~alpha dT P ~ 1e-5 m
    }
}

// Physical sign: a warmer jack is longer, so for the same actual length it needs less encoder length.
TEST(CorrThermal, WarmerJackIsLonger) {
    std::array<double, 3> warm{{25.0, 26.0, 27.0}}, cold{{5.0, 6.0, 7.0}};
    CHECK(thermalCorrection(P, warm, kSteelAlpha, 17.0, 4.8) > 0);
    CHECK(thermalCorrection(P, cold, kSteelAlpha, 17.0, 4.8) < 0);
    JackParams jp;
    Switches sw;
    sw.enabled = kThermal;
    Inputs in;
    for (auto& t : in.jack_temp_c) t = warm;
    Lengths enc, act;
    enc.fill(4.8);
    Values v;
    jackForward(jp, sw, in, enc, act, v);
    for (int i = 0; i < 6; ++i) CHECK(act[i] > enc[i]);
    Lengths back;
    LONGS_EQUAL(static_cast<int>(Status::Ok), static_cast<int>(jackInverse(jp, sw, in, enc, back, v)));
    for (int i = 0; i < 6; ++i) CHECK(back[i] < enc[i]);
}

TEST_GROUP(CorrRotation) {};

// B3: (0.3 - 0.1) rad * 0.020 m / 2 pi = 6.366197723675814e-4 m.
TEST(CorrRotation, HandValueAndWrap) {
    DOUBLES_EQUAL(6.366197723675814e-4, rotationCorrection(0.3, 0.1, 0.020), 1e-18);
    // 3.1 - (-3.1) = 6.2 rad wraps to 6.2 - 2 pi = -0.083185307 rad -> * 0.0031830989 = -2.647871e-4 m.
    DOUBLES_EQUAL((6.2 - 2 * kin::kPi) * 0.020 / (2 * kin::kPi), rotationCorrection(3.1, -3.1, 0.020), 1e-18);
    DOUBLES_EQUAL(-2.647871e-4, rotationCorrection(3.1, -3.1, 0.020), 1e-10);
}

// With beta_ref taken from kin::legTwist at neutral, the rotation term is zero there and follows the
// twist elsewhere: dL_r = (beta_neutral - beta) p / 2 pi, and a pure lift does not twist the legs.
TEST(CorrRotation, FromLegTwist) {
    kin::Geometry g;
    kin::buildGeometry(kin::kDefaultGeometry, g);
    auto twist = [&](const kin::MountAngles& m, Lengths& beta) {
        kin::Pose pose = kin::poseFromMount(g, m);
        kin::LegSet legs;
        kin::inverseKinematics(g, pose, legs);
        kin::legTwist(g, pose, legs, beta);
    };
    Lengths b0, b1;
    twist(kin::MountAngles{0, kin::kPi / 2, 0}, b0);
    twist(kin::MountAngles{120 * kin::kDeg, 40 * kin::kDeg, 20 * kin::kDeg}, b1);
    JackParams jp;
    for (int i = 0; i < 6; ++i) jp.beta_ref[i] = b0[i];
    Switches sw;
    sw.enabled = kRotation;
    Inputs in;
    in.beta = b0;
    Lengths L, act;
    L.fill(4.8);
    Values v;
    jackForward(jp, sw, in, L, act, v);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(0.0, v.dl_rotation[i], 1e-15);
    in.beta = b1;
    jackForward(jp, sw, in, L, act, v);
    double largest = 0;
    for (int i = 0; i < 6; ++i) {
        DOUBLES_EQUAL(kin::wrapPi(b0[i] - b1[i]) * 0.020 / (2 * kin::kPi), v.dl_rotation[i], 1e-15);
        largest = std::fmax(largest, std::fabs(v.dl_rotation[i]));
    }
    CHECK(largest > 1e-6);  // the tilt does twist the spindles by a measurable amount
}

TEST_GROUP(CorrCone) {};

// B4/B5: at 27 C the scale is 1 + 12e-6 * 10 = 1.00012; z is unchanged; a warmer cone pushes the
// lower joints outward, a colder one inward.
TEST(CorrCone, ScalesLowerJointsRadially) {
    JackParams jp;
    kin::GeometryParams warm, cold;
    coneParams(kin::kDefaultGeometry, jp, 27.0, warm);
    coneParams(kin::kDefaultGeometry, jp, 7.0, cold);
    for (int i = 0; i < 6; ++i) {
        const double* b = kin::kDefaultGeometry.base[i];
        DOUBLES_EQUAL(b[0] * 1.00012, warm.base[i][0], 1e-15);
        DOUBLES_EQUAL(b[1] * 1.00012, warm.base[i][1], 1e-15);
        DOUBLES_EQUAL(b[2], warm.base[i][2], 0.0);
        const double r0 = std::hypot(b[0], b[1]);
        CHECK(std::hypot(warm.base[i][0], warm.base[i][1]) > r0);
        CHECK(std::hypot(cold.base[i][0], cold.base[i][1]) < r0);
        DOUBLES_EQUAL(r0 * 12e-6 * 10, std::hypot(warm.base[i][0], warm.base[i][1]) - r0, 1e-12);
        // The platform joints are untouched.
        DOUBLES_EQUAL(kin::kDefaultGeometry.platform[i][0], warm.platform[i][0], 0.0);
    }
    kin::Geometry g;
    LONGS_EQUAL(static_cast<int>(kin::GeometryError::Ok), static_cast<int>(coneGeometry(kin::kDefaultGeometry, jp, 27.0, g)));
    DOUBLES_EQUAL(kin::kDefaultGeometry.base[0][0] * 1.00012, g.base[0].x(), 1e-15);
}

TEST(CorrCone, MeanTemperatureSkipsBadSensors) {
    const double t[4] = {10.0, std::nan(""), 14.0, 18.0};
    double mean = 0;
    CHECK(coneTemperature(t, 4, mean));
    DOUBLES_EQUAL(14.0, mean, 1e-15);
    const double bad[2] = {std::nan(""), INFINITY};
    CHECK_FALSE(coneTemperature(bad, 2, mean));
}

TEST_GROUP(CorrJackPath) {
    const CorrectionSet& set = corrtest::richSet();
    Inputs in = corrtest::richInputs();
    Switches sw;
};

// B10/B13: the sum of the three terms, each one switchable.
TEST(CorrJackPath, SumAndSwitches) {
    Lengths enc, act;
    for (int i = 0; i < 6; ++i) enc[i] = 3.0 + 0.5 * i;
    Values v;
    jackForward(set.jack, sw, in, enc, act, v);
    for (int i = 0; i < 6; ++i) {
        DOUBLES_EQUAL(pitchCorrection(set.jack.pitch[i], enc[i]), v.dl_pitch[i], 0.0);
        DOUBLES_EQUAL(thermalCorrection(set.jack.sensor_pos_m[i], in.jack_temp_c[i], kSteelAlpha, 17.0, enc[i]),
                      v.dl_thermal[i], 0.0);
        DOUBLES_EQUAL(rotationCorrection(set.jack.beta_ref[i], in.beta[i], 0.020), v.dl_rotation[i], 0.0);
        DOUBLES_EQUAL(v.dl_pitch[i] + v.dl_thermal[i] + v.dl_rotation[i], v.dl_tot[i], 1e-18);
        DOUBLES_EQUAL(enc[i] + v.dl_tot[i], act[i], 1e-15);
        CHECK(v.dl_pitch[i] != 0 && v.dl_thermal[i] != 0 && v.dl_rotation[i] != 0);
    }
    const unsigned bits[3] = {kPitch, kThermal, kRotation};
    for (unsigned b : bits) {
        Switches off;
        off.enabled = kAllCorrections & ~b;
        jackForward(set.jack, off, in, enc, act, v);
        for (int i = 0; i < 6; ++i) {
            const double* term = b == kPitch ? &v.dl_pitch[i] : b == kThermal ? &v.dl_thermal[i] : &v.dl_rotation[i];
            DOUBLES_EQUAL(0.0, *term, 0.0);
        }
    }
    Switches none;
    none.enabled = 0;
    jackForward(set.jack, none, in, enc, act, v);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(enc[i], act[i], 0.0);
}

// Command path then feedback path returns the actual length within 1 nm over the whole travel.
TEST(CorrJackPath, RoundTripOverTravel) {
    int worst = 0;
    for (double L = 2.8; L <= 6.2 + 1e-9; L += 0.01) {
        Lengths act, enc, back;
        for (int i = 0; i < 6; ++i) act[i] = std::fmin(6.2, L + 0.003 * i);
        Values v;
        LONGS_EQUAL(static_cast<int>(Status::Ok), static_cast<int>(jackInverse(set.jack, sw, in, act, enc, v)));
        worst = std::max(worst, v.jack_iterations);
        jackForward(set.jack, sw, in, enc, back, v);
        for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(act[i], back[i], 1e-9);
    }
    CHECK(worst <= 4);
}

TEST(CorrJackPath, NonFiniteInputReported) {
    Lengths act, enc;
    act.fill(4.8);
    act[3] = std::nan("");
    Values v;
    LONGS_EQUAL(static_cast<int>(Status::BadInput), static_cast<int>(jackInverse(set.jack, sw, in, act, enc, v)));
}

TEST(CorrJackPath, NoAllocation) {
    Lengths act, enc, back;
    act.fill(4.8);
    Values v;
    testsupport::AllocationScope scope;
    for (int k = 0; k < 1000; ++k) {
        act[k % 6] = 3.0 + 0.003 * k;
        jackInverse(set.jack, sw, in, act, enc, v);
        jackForward(set.jack, sw, in, enc, back, v);
    }
    LONGS_EQUAL(0, static_cast<long>(scope.count()));
}

// kin::legTwist (closed form, no u-joint angles) gives the relative twist of the frames the u-joints
// carry along the leg as the decomposed angles build them (joint frame Rx(a1) Ry(a2)) over the
// workspace: Az 0-345 (15 deg), El 30-90 (5 deg), hexpol -30..30 (15 deg), all six jacks, to 1e-12 rad
// (dL_r to 3e-15 m).
TEST(CorrRotation, TwistMatchesKinematics) {
    kin::Geometry g;
    kin::buildGeometry(kin::kDefaultGeometry, g);
    double worst = 0, largest = 0;
    for (double az = 0; az < 360; az += 15)
        for (double el = 30; el <= 90; el += 5)
            for (double hp = -30; hp <= 30; hp += 15) {
                const kin::Pose pose = kin::poseFromMount(g, kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg});
                kin::LegSet legs;
                kin::inverseKinematics(g, pose, legs);
                kin::UJointSet uj;
                kin::ujointAngles(g, pose, legs, uj);
                Lengths ref, fast;
                auto carriedX = [](const kin::Mat3& f, const kin::UJointAngles& a) {
                    return kin::Vec3(f * kin::Vec3(std::cos(a.a2), std::sin(a.a1) * std::sin(a.a2), -std::cos(a.a1) * std::sin(a.a2)));
                };
                for (int i = 0; i < 6; ++i) {
                    const kin::Vec3 xl = carriedX(g.lower_frame[i], uj.lower[i]);
                    const kin::Vec3 xu = carriedX(pose.R * g.upper_frame[i], uj.upper[i]);
                    ref[i] = std::atan2(xl.cross(xu).dot(legs.unit[i]), xl.dot(xu));
                }
                kin::legTwist(g, pose, legs, fast);
                for (int i = 0; i < 6; ++i) {
                    worst = std::fmax(worst, std::fabs(kin::wrapPi(fast[i] - ref[i])));
                    largest = std::fmax(largest, std::fabs(ref[i]));
                }
            }
    std::printf("\n  spindle twist: largest %.3g rad, worst difference to the u-joint angles %.3g rad\n", largest, worst);
    CHECK(largest > 0.01);  // the comparison is not between zeros
    CHECK(worst < 1e-12);
}

// The slow terms prepared once (JackSlow, as the servo does at 1 Hz) give bit for bit what the
// per-call overloads give, on both paths; the prepared profile follows the temperatures it was made
// from, not later ones (the servo refreshes it each second).
TEST(CorrJackPath, PreparedSlowTermsGiveTheSameResult) {
    const JackSlow slow = jackSlow(set.jack, in);
    Lengths act, enc1, enc2, back1, back2;
    for (int i = 0; i < 6; ++i) act[i] = 3.1 + 0.45 * i;
    Values v1, v2;
    LONGS_EQUAL(static_cast<int>(Status::Ok), static_cast<int>(jackInverse(set.jack, sw, in, act, enc1, v1)));
    LONGS_EQUAL(static_cast<int>(Status::Ok), static_cast<int>(jackInverse(set.jack, slow, sw, in, act, enc2, v2)));
    jackForward(set.jack, sw, in, enc1, back1, v1);
    jackForward(set.jack, slow, sw, in, enc2, back2, v2);
    for (int i = 0; i < 6; ++i) {
        DOUBLES_EQUAL(enc1[i], enc2[i], 0.0);
        DOUBLES_EQUAL(back1[i], back2[i], 0.0);
        DOUBLES_EQUAL(v1.dl_thermal[i], v2.dl_thermal[i], 0.0);
    }
    Inputs warmer = in;
    for (auto& j : warmer.jack_temp_c) j.fill(30.0);
    jackForward(set.jack, slow, sw, warmer, enc2, back2, v2);  // still the old temperatures
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(v1.dl_thermal[i], v2.dl_thermal[i], 0.0);
    jackForward(set.jack, jackSlow(set.jack, warmer), sw, warmer, enc2, back2, v2);
    for (int i = 0; i < 6; ++i) CHECK(v2.dl_thermal[i] > v1.dl_thermal[i] + 1e-5);  // warmer: longer
}

// The slope is evaluated only where a step follows: the same iterate and values as with it always
// (checked against a plain Newton iteration written out here), and one step for the rich set.
TEST(CorrJackPath, InverseMatchesPlainNewton) {
    Lengths act, enc;
    for (int i = 0; i < 6; ++i) act[i] = 2.9 + 0.6 * i;
    Values v;
    LONGS_EQUAL(static_cast<int>(Status::Ok), static_cast<int>(jackInverse(set.jack, sw, in, act, enc, v)));
    for (int i = 0; i < 6; ++i) {
        double L = act[i];
        for (int k = 0; k < kJackMaxIterations; ++k) {
            double sp, st;
            const double d = pitchCorrection(set.jack.pitch[i], L, &sp) +
                             thermalCorrection(set.jack.sensor_pos_m[i], in.jack_temp_c[i], kSteelAlpha, 17.0, L, &st) +
                             rotationCorrection(set.jack.beta_ref[i], in.beta[i], 0.020);
            const double f = L + d - act[i];
            if (std::fabs(f) <= kJackTolerance) break;
            L -= f / (1 + sp + st);
        }
        DOUBLES_EQUAL(L, enc[i], 1e-15);
    }
}

// Warm start (the servo passes the previous tick's dl_tot) and the certified step (jack.hpp: a
// Newton step whose remainder bound is below tolerance / 10 needs no evaluation at its end). Over
// the travel, with the previous solution 5 um away: one certified step (taken even where the start
// is already within the tolerance: it costs no evaluation), so the residual is rounding (below
// 1e-12 m) and warm and cold results agree within the tolerance (1e-10 m); the values it reports
// (carried along their slopes) agree with a forward evaluation at the result to 1e-12 m. A set 40
// times steeper, where the bound fails from a cold start, the same; a nonsense warm start is ignored.
TEST(CorrJackPath, WarmStartAndCertifiedStep) {
    CorrectionSet steep = set;
    for (auto& p : steep.jack.pitch)
        for (double& a : p.a) a *= 40;
    const CorrectionSet* sets[2] = {&set, &steep};
    for (const CorrectionSet* cs : sets) {
        const JackSlow slow = jackSlow(cs->jack, in);
        double worst_cold = 0, worst_values = 0, worst_residual = 0;
        int warm_iterations = 0, n = 0;
        for (double L = 2.85; L <= 6.15; L += 0.0137) {
            Lengths prev, act, e_prev, e_cold, e_warm, back;
            for (int i = 0; i < 6; ++i) {
                act[i] = std::fmin(6.2, L + 0.004 * i);
                prev[i] = act[i] - 5e-6;
            }
            Values vp, vc, vw, vf;
            CHECK(jackInverse(cs->jack, slow, sw, in, prev, e_prev, vp) == Status::Ok);
            CHECK(jackInverse(cs->jack, slow, sw, in, act, e_cold, vc) == Status::Ok);
            CHECK(jackInverse(cs->jack, slow, sw, in, act, e_warm, vw, &vp.dl_tot) == Status::Ok);
            warm_iterations = std::max(warm_iterations, vw.jack_iterations);
            jackForward(cs->jack, slow, sw, in, e_warm, back, vf);
            for (int i = 0; i < 6; ++i) {
                worst_cold = std::fmax(worst_cold, std::fabs(e_warm[i] - e_cold[i]));
                worst_values = std::fmax(worst_values, std::fmax(std::fabs(vw.dl_pitch[i] - vf.dl_pitch[i]),
                                                                 std::fabs(vw.dl_thermal[i] - vf.dl_thermal[i])));
                worst_values = std::fmax(worst_values, std::fabs(vw.dl_tot[i] - vf.dl_tot[i]));
                worst_residual = std::fmax(worst_residual, std::fabs(back[i] - act[i]));
            }
            ++n;
        }
        std::printf("\n  jack inverse (%s): warm - cold %.2g m, reported - evaluated %.2g m, residual %.2g m, "
                    "warm steps <= %d\n", cs == &set ? "rich set" : "40x steeper", worst_cold, worst_values,
                    worst_residual, warm_iterations);
        CHECK(n > 200);
        CHECK(worst_residual < 1e-12);
        CHECK(worst_cold <= kJackTolerance);
        CHECK(worst_values < 1e-12);
        LONGS_EQUAL(1, warm_iterations);
    }
    // Nonsense warm starts (not finite, beyond 1 cm) are ignored: the cold result, bit for bit.
    Lengths act, e_cold, e_bad, bad;
    for (int i = 0; i < 6; ++i) act[i] = 3.3 + 0.4 * i;
    bad.fill(std::nan(""));
    bad[2] = 0.5;
    Values v;
    CHECK(jackInverse(set.jack, sw, in, act, e_cold, v) == Status::Ok);
    CHECK(jackInverse(set.jack, jackSlow(set.jack, in), sw, in, act, e_bad, v, &bad) == Status::Ok);
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(e_cold[i], e_bad[i], 0.0);
}
