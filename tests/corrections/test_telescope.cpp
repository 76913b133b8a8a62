#include "CppUTest/TestHarness.h"
#include "corrections/correction_set.hpp"
#include "kinematics/fk.hpp"
#include "kinematics/mount.hpp"
#include "tests/support/alloc_counter.hpp"

namespace corrtest {
const corr::CorrectionSet& richSet();
corr::Inputs richInputs();
}

using namespace corr;
using kin::kArcsec;
using kin::kDeg;

namespace {
const double kAs = kArcsec;
Switches only(unsigned bits, Mode mode = Mode::Radio) {
    Switches s;
    s.enabled = bits;
    s.mode = mode;
    return s;
}
}  // namespace

TEST_GROUP(CorrRefraction) {};

// B6 by hand for 680 hPa, 5 C, 40 %:
// exponent 7.5 * 5 / 242.3 = 0.154766818; P_sat = 6.1078 * 10^0.154766818 = 8.7227139 hPa;
// w_v = 0.4 * 8.7227139 = 3.4890855 hPa; T = 278.15 K; 7.8e-5 * 680 = 0.05304;
// 0.39 * 3.4890855 / 278.15 = 0.0048921207; N - 1 = 0.0579321207 / 278.15 = 2.08276544e-4;
// ref0 = (N^2 - 1)/(2 N^2) = 2.08211493e-4 rad = 42.9467"; at El 45 deg R = 42.9467", at 30 deg 74.3859".
TEST(CorrRefraction, RadioHandValue) {
    RefractionParams r;
    Weather w{680.0, 5.0, 40.0};
    DOUBLES_EQUAL(3.4890855, waterVapourHpa(r, w), 1e-6);
    const double ref0 = radioRef0(r, w);
    DOUBLES_EQUAL(2.08211493e-4, ref0, 1e-12);
    DOUBLES_EQUAL(42.9467, radioRefraction(ref0, 45 * kDeg) / kAs, 1e-3);
    DOUBLES_EQUAL(74.3859, radioRefraction(ref0, 30 * kDeg) / kAs, 1e-3);
    DOUBLES_EQUAL(0.0, radioRefraction(ref0, 90 * kDeg) / kAs, 1e-9);
}

// B7 by hand, 680 hPa, 5 C, factor 1: scale = 680/1013.2 * 283.15/278.15 = 0.68320531;
// El 45: 0.68320531 * (60.101 - 0.0668) = 41.0157"; El 30: tan z = 1.7320508,
// 60.101 * 1.7320508 - 0.0668 * 5.1961524 = 103.74798 -> 70.8832".
TEST(CorrRefraction, OpticalHandValue) {
    RefractionParams r;
    Weather w{680.0, 5.0, 40.0};
    const double k = opticalScale(r, w);
    DOUBLES_EQUAL(0.68320531, k, 1e-8);
    DOUBLES_EQUAL(41.0157, opticalRefraction(k, 45 * kDeg) / kAs, 1e-3);
    DOUBLES_EQUAL(70.8832, opticalRefraction(k, 30 * kDeg) / kAs, 1e-3);
}

// Independent check: ERFA's eraRefco (radio for wavelength > 100 um; 1e6 um = 1 mm) at Mauna Loa.
TEST(CorrRefraction, RadioWithinThreePercentOfErfa) {
    RefractionParams r;
    double worst = 0;
    for (double tc = 0; tc <= 10; tc += 5)
        for (double rh = 10; rh <= 80; rh += 35) {
            Weather w{680.0, tc, rh};
            double refa, refb;
            eraRefco(680.0, tc, rh / 100.0, 1e6, &refa, &refb);
            const double ref0 = radioRef0(r, w);
            for (double el = 30; el <= 89; el += 1) {
                const double tz = std::tan((90 - el) * kDeg);
                const double erfa = refa * tz + refb * tz * tz * tz;
                const double ours = radioRefraction(ref0, el * kDeg);
                worst = std::fmax(worst, std::fabs(ours / erfa - 1));
            }
        }
    CHECK(worst < 0.03);
}

// B7 against ERFA at 0.55 um: within 5 % with factor 1 (Seidelmann's 60.1" vs ERFA's 58.3" at
// standard conditions); the seed's printed factor 1.2 would be about 24 % high.
TEST(CorrRefraction, OpticalNearErfa) {
    RefractionParams r;
    for (double tc = 0; tc <= 10; tc += 5) {
        Weather w{680.0, tc, 40};
        double refa, refb;
        eraRefco(680.0, tc, 0.4, 0.55, &refa, &refb);
        for (double el = 30; el <= 89; el += 1) {
            const double tz = std::tan((90 - el) * kDeg);
            const double erfa = refa * tz + refb * tz * tz * tz;
            CHECK(std::fabs(opticalRefraction(opticalScale(r, w), el * kDeg) / erfa - 1) < 0.05);
        }
    }
}

// Refraction raises the apparent elevation: the command path raises the mount by R, the telemetry
// term (true minus mount) is -R, and R shrinks toward the zenith.
TEST(CorrRefraction, RaisesApparentElevation) {
    TelescopeParams p;
    Inputs in;
    double prev = 1e9;
    for (double el = 30; el <= 85; el += 5) {
        double az, elm;
        Values v;
        LONGS_EQUAL(static_cast<int>(Status::Ok),
                    static_cast<int>(telescopeInverse(p, only(kRefraction), in, 1.0, el * kDeg, az, elm, v)));
        const double raise = elm - el * kDeg;
        CHECK(raise > 0);
        DOUBLES_EQUAL(-raise, v.del_refraction, 1e-3 * kAs);
        CHECK(raise < prev);
        prev = raise;
        DOUBLES_EQUAL(1.0, az, 1e-15);
    }
}

TEST_GROUP(CorrOt) {};

// B8/B9 by hand: H = (300", -420"), Az 30, hexpol 15 (Az + pol = 45 deg, c = s = 0.70710678), El 60:
// xi = 300 c - 420 s = -84.85281"; dAz = xi / cos 60 = -169.70563"; dEl = -420 c - 300 s = -509.11688".
TEST(CorrOt, HandValue) {
    TelescopeParams p;
    p.ot.hx = 300 * kAs;
    p.ot.hy = -420 * kAs;
    Inputs in;
    in.hexpol = 15 * kDeg;
    Values v;
    telescopeSample(p, only(kOt, Mode::Optical), in, 30 * kDeg, 60 * kDeg, &v);
    DOUBLES_EQUAL(-169.70563, v.daz_ot / kAs, 1e-4);
    DOUBLES_EQUAL(-509.11688, v.del_ot / kAs, 1e-4);
    // Radio mode: no OT collimation whatever the enable bit says.
    telescopeSample(p, only(kOt, Mode::Radio), in, 30 * kDeg, 60 * kDeg, &v);
    DOUBLES_EQUAL(0.0, v.daz_ot, 0.0);
    DOUBLES_EQUAL(0.0, v.del_ot, 0.0);
}

// B8/B9 is a rigid tilt of the OT in the platform frame: the OT axis R (e_z + (a, b, 0)) seen from
// the mount's axis R e_z, with H_x = a and H_y = -b (platform x and -y at neutral), for the pose
// convention of kin::mountRotation. Small tilts (6") keep the second-order residue below 0.001".
TEST(CorrOt, RigidPlatformTilt) {
    const double a = 4 * kAs, b = -4.5 * kAs;
    TelescopeParams p;
    p.ot.hx = a;
    p.ot.hy = -b;
    for (double az = 0; az < 360; az += 40)
        for (double el = 30; el <= 88; el += 14.5)
            for (double hp = -30; hp <= 30; hp += 20) {
                kin::MountAngles m{az * kDeg, el * kDeg, hp * kDeg};
                const kin::Mat3 R = kin::mountRotation(m);
                const kin::Vec3 d = (R * kin::Vec3(a, b, 1.0)).normalized();
                const double az_true = std::atan2(d.x(), d.y()), el_true = std::asin(d.z());
                Inputs in;
                in.hexpol = m.hexpol;
                Values v;
                telescopeSample(p, only(kOt, Mode::Optical), in, m.az, m.el, &v);
                // Residue ~H^2 tan El / 2 (0.0025" at 88 deg); a sign slip would leave ~9".
                DOUBLES_EQUAL(0.0, kin::wrapPi(az_true - m.az - v.daz_ot) * std::cos(m.el) / kAs, 0.005);
                DOUBLES_EQUAL(0.0, (el_true - m.el - v.del_ot) / kAs, 0.005);
            }
}

TEST_GROUP(CorrIt) {
    InterpolationTable t;
    // g = 1 + 0.1 az + 0.2 el - 0.05 pol (arcsec, angles in deg): multilinear, so trilinear
    // interpolation inside a cell reproduces it exactly, up to the float nodes' rounding (2^-24 of
    // the value: 2e-6" for 33", hence the 1e-5" tolerances).
    static double g(double az, double el, double pol) { return 1 + 0.1 * az + 0.2 * el - 0.05 * pol; }
    void setup() override {
        const double az[] = {10, 100, 250}, el[] = {30, 60, 80}, pol[] = {-20, 20};
        t.n_az = 3;
        t.n_el = 3;
        t.n_pol = 2;
        for (int k = 0; k < 3; ++k) { t.az[k] = az[k] * kDeg; t.el[k] = el[k] * kDeg; }
        for (int k = 0; k < 2; ++k) t.pol[k] = pol[k] * kDeg;
        for (int ip = 0; ip < 2; ++ip)
            for (int ie = 0; ie < 3; ++ie)
                for (int ia = 0; ia < 3; ++ia) {
                    const int idx = InterpolationTable::index(ia, ie, ip);
                    t.daz[idx] = g(az[ia], el[ie], pol[ip]) * kAs;
                    t.del[idx] = -2 * g(az[ia], el[ie], pol[ip]) * kAs;
                }
    }
};

// Inside a cell: (55, 45, 0) -> 1 + 5.5 + 9 - 0 = 15.5"; (175, 70, 10) -> 1 + 17.5 + 14 - 0.5 = 32".
TEST(CorrIt, InsideCells) {
    ItSample s = interpolate(t, 55 * kDeg, 45 * kDeg, 0);
    DOUBLES_EQUAL(15.5, s.daz / kAs, 1e-5);
    DOUBLES_EQUAL(-31.0, s.del / kAs, 1e-5);
    s = interpolate(t, 175 * kDeg, 70 * kDeg, 10 * kDeg);
    DOUBLES_EQUAL(32.0, s.daz / kAs, 1e-5);
    // Partials: 0.1"/deg in Az and 0.2"/deg in El, as rad/rad.
    DOUBLES_EQUAL(0.1 / kDeg * kAs, s.daz_az, 1e-10);
    DOUBLES_EQUAL(0.2 / kDeg * kAs, s.daz_el, 1e-10);
}

// Az wraps from the last node (250) to the first + 360 (370), a 120 deg segment:
// at 310, t = 0.5: (g(250) + g(10))/2 with el 30, pol -20: g(250) = 1 + 25 + 6 + 1 = 33, g(10) = 9
// -> 21"; at 0 (= 360): t = 110/120, 33/12 + 9 * 11/12 = 11". Continuous at the first node.
TEST(CorrIt, AzimuthWraps) {
    DOUBLES_EQUAL(21.0, interpolate(t, 310 * kDeg, 30 * kDeg, -20 * kDeg).daz / kAs, 1e-5);
    DOUBLES_EQUAL(11.0, interpolate(t, 0.0, 30 * kDeg, -20 * kDeg).daz / kAs, 1e-5);
    DOUBLES_EQUAL(11.0, interpolate(t, 2 * kin::kPi, 30 * kDeg, -20 * kDeg).daz / kAs, 1e-5);
    DOUBLES_EQUAL(11.0, interpolate(t, -2 * kin::kPi, 30 * kDeg, -20 * kDeg).daz / kAs, 1e-5);
    const double below = interpolate(t, 10 * kDeg - 1e-9, 30 * kDeg, -20 * kDeg).daz;
    const double above = interpolate(t, 10 * kDeg + 1e-9, 30 * kDeg, -20 * kDeg).daz;
    DOUBLES_EQUAL(below, above, 1e-12);  // slope * 2e-9 rad ~ 6e-14
}

// El and hexpol are clamped at the edges (value held, partial zero).
// The nodes are floats (InterpolationTable::daz, del). A full-size 73 x 31 x 13 table (irregular El)
// holding a multilinear function spanning the file's whole +-3600" range, which trilinear
// interpolation reproduces exactly in double arithmetic, is interpolated within 0.001" of it at
// 20000 points: the bound is half a float ulp of 3600", 2^-24 x 3600" = 2.1e-4".
TEST(CorrIt, FloatNodesWithinAMilliArcsec) {
    static InterpolationTable big;  // 236 kB: static, not on the stack
    big.n_az = kItMaxAz;
    big.n_el = kItMaxEl;
    big.n_pol = kItMaxPol;
    for (int k = 0; k < big.n_az; ++k) big.az[k] = k * 360.0 / big.n_az * kDeg;
    for (int k = 0; k < big.n_el; ++k) big.el[k] = (30 + 60 * std::sqrt(k / 30.0)) * kDeg;
    for (int k = 0; k < big.n_pol; ++k) big.pol[k] = (-30 + 5 * k) * kDeg;
    // In [-3600", 3600"]: a, e, p in [0, 1] along each axis.
    auto f = [](double az, double el, double pol, double sign) {
        const double a = az / (2 * kin::kPi), e = (el - 30 * kDeg) / (60 * kDeg), p = (pol + 30 * kDeg) / (60 * kDeg);
        return sign * (-3600 + 7200 * (0.3 * a + 0.35 * e + 0.2 * p + 0.15 * a * e * p)) * kAs;
    };
    for (int ip = 0; ip < big.n_pol; ++ip)
        for (int ie = 0; ie < big.n_el; ++ie)
            for (int ia = 0; ia < big.n_az; ++ia) {
                const int idx = InterpolationTable::index(ia, ie, ip);
                big.daz[idx] = static_cast<ItValue>(f(big.az[ia], big.el[ie], big.pol[ip], 1));
                big.del[idx] = static_cast<ItValue>(f(big.az[ia], big.el[ie], big.pol[ip], -1));
            }
    double worst = 0;
    for (int k = 0; k < 20000; ++k) {  // inside the table (no Az wrap segment), not on the nodes
        const double az = big.az[0] + (big.az[big.n_az - 1] - big.az[0]) * std::fmod(0.6180339887 * k, 1.0);
        const double el = (30 + 60 * std::fmod(0.7548776662 * k + 0.1, 1.0)) * kDeg;
        const double pol = (-30 + 60 * std::fmod(0.5698402910 * k + 0.2, 1.0)) * kDeg;
        const ItSample s = interpolate(big, az, el, pol);
        worst = std::fmax(worst, std::fmax(std::fabs(s.daz - f(az, el, pol, 1)), std::fabs(s.del - f(az, el, pol, -1))));
    }
    std::printf("\n  float IT nodes: worst interpolation error %.3g arcsec (bound 2.1e-4)\n", worst / kAs);
    CHECK(worst < 2.2e-4 * kAs);
    CHECK(worst < 0.001 * kAs);
}

// The prepared axes (TelescopeSlow: reciprocal widths and a bin -> cell map) against a plain
// linear search and divisions written out here, on axes with cells much narrower than a bin (the
// map's start is then several cells off and the walk finds the cell), over the Az wrap segment and
// beyond the clamped edges: the same values and partials to 1e-12 of their size.
TEST(CorrIt, PreparedAxesMatchSearchAndDivision) {
    InterpolationTable u;
    const double az[] = {5, 5.01, 5.02, 5.5, 90, 91, 200, 350};
    const double el[] = {20, 20.001, 20.3, 21, 60, 89};
    const double pol[] = {-40, -39.99, 0, 40};
    u.n_az = 8;
    u.n_el = 6;
    u.n_pol = 4;
    for (int k = 0; k < u.n_az; ++k) u.az[k] = az[k] * kDeg;
    for (int k = 0; k < u.n_el; ++k) u.el[k] = el[k] * kDeg;
    for (int k = 0; k < u.n_pol; ++k) u.pol[k] = pol[k] * kDeg;
    for (int ip = 0; ip < u.n_pol; ++ip)
        for (int ie = 0; ie < u.n_el; ++ie)
            for (int ia = 0; ia < u.n_az; ++ia) {
                const int idx = InterpolationTable::index(ia, ie, ip);
                u.daz[idx] = static_cast<ItValue>(std::sin(1.3 * ia + 0.7 * ie * ie + 2.1 * ip) * 30 * kAs);
                u.del[idx] = static_cast<ItValue>(std::cos(0.9 * ia * ia + 1.1 * ie + 0.4 * ip) * 20 * kAs);
            }
    // Cell and fraction by search: lower node, upper node, t, dt/dx (clamped: t = 0, dt = 0).
    struct Pos { int i, i1; double t, dt; };
    auto clamped = [](const double* x, int n, double v) -> Pos {
        if (v <= x[0]) return {0, 0, 0, 0};
        if (v >= x[n - 1]) return {n - 1, n - 1, 0, 0};
        int k = 0;
        while (!(v < x[k + 1])) ++k;
        return {k, k + 1, (v - x[k]) / (x[k + 1] - x[k]), 1 / (x[k + 1] - x[k])};
    };
    const ItPrepared q = itPrepared(u);
    double worst = 0;
    int samples = 0;
    for (double a = -10; a < 370; a += 0.731)
        for (double e = 15; e < 92; e += 0.1237)
            for (double h = -45; h < 46; h += 17.3) {
                // Into [x0, x0 + 2 pi) by the code's own reduction (a different one moves the point by
                // an ulp of 2 pi, 1e-11 of the narrowest cell).
                double d = a * kDeg - u.az[0];
                if (d < 0) d += 2 * kin::kPi;
                if (d >= 2 * kin::kPi) d -= 2 * kin::kPi;
                const double aw = d + u.az[0];
                Pos pa;
                if (aw >= u.az[u.n_az - 1]) {
                    const double w = u.az[0] + 2 * kin::kPi - u.az[u.n_az - 1];
                    pa = {u.n_az - 1, 0, (aw - u.az[u.n_az - 1]) / w, 1 / w};
                } else {
                    pa = clamped(u.az.data(), u.n_az, aw);
                }
                const Pos pe = clamped(u.el.data(), u.n_el, e * kDeg), pp = clamped(u.pol.data(), u.n_pol, h * kDeg);
                auto node = [&](const std::array<ItValue, kItMaxNodes>& f, int ia, int ie, int ip) {
                    return static_cast<double>(f[InterpolationTable::index(ia, ie, ip)]);
                };
                auto tri = [&](const std::array<ItValue, kItMaxNodes>& f, double ta, double te) {
                    double sum = 0;
                    for (int i = 0; i < 2; ++i)
                        for (int j = 0; j < 2; ++j)
                            for (int k = 0; k < 2; ++k)
                                sum += (i ? ta : 1 - ta) * (j ? te : 1 - te) * (k ? pp.t : 1 - pp.t) *
                                       node(f, i ? pa.i1 : pa.i, j ? pe.i1 : pe.i, k ? pp.i1 : pp.i);
                    return sum;
                };
                // Partials by the multilinear form's exact differences: f(t=1) - f(t=0) along the axis.
                const ItSample s = interpolate(u, q, a * kDeg, e * kDeg, h * kDeg);
                const double ref[6] = {tri(u.daz, pa.t, pe.t), tri(u.del, pa.t, pe.t),
                                       (tri(u.daz, 1, pe.t) - tri(u.daz, 0, pe.t)) * pa.dt,
                                       (tri(u.daz, pa.t, 1) - tri(u.daz, pa.t, 0)) * pe.dt,
                                       (tri(u.del, 1, pe.t) - tri(u.del, 0, pe.t)) * pa.dt,
                                       (tri(u.del, pa.t, 1) - tri(u.del, pa.t, 0)) * pe.dt};
                const double got[6] = {s.daz, s.del, s.daz_az, s.daz_el, s.del_az, s.del_el};
                for (int k = 0; k < 6; ++k)
                    worst = std::fmax(worst, std::fabs(got[k] - ref[k]) / (std::fabs(ref[k]) + (k < 2 ? kAs : 1e-3)));
                ++samples;
            }
    std::printf("\n  IT prepared axes: %d samples, worst relative difference to search + division %.2g\n", samples,
                worst);
    CHECK(samples > 10000);
    CHECK(worst < 1e-12);
}

TEST(CorrIt, ClampedEdges) {
    ItSample lo = interpolate(t, 55 * kDeg, 20 * kDeg, -40 * kDeg);
    DOUBLES_EQUAL(g(55, 30, -20), lo.daz / kAs, 1e-5);
    DOUBLES_EQUAL(0.0, lo.daz_el, 0.0);
    ItSample hi = interpolate(t, 55 * kDeg, 89 * kDeg, 40 * kDeg);
    DOUBLES_EQUAL(g(55, 80, 20), hi.daz / kAs, 1e-5);
}

TEST_GROUP(CorrModel) {
    Inputs in = corrtest::richInputs();  // rates 0.05 and -0.02 deg/s, wind 8 m/s from 75 deg
    // Az 30, El 60, hexpol 10: sin Az = 0.5, cos Az = cos El... = 0.8660254, cos El = 0.5.
    SkyOffset at(const ModelCoefficients& m) {
        Angles a = makeAngles(30 * kDeg, 60 * kDeg, 10 * kDeg, std::sin(10 * kDeg), std::cos(10 * kDeg));
        Inputs x = in;
        x.hexpol = 10 * kDeg;
        return modelOffset(m, a, prepareModel(m, x));
    }
};

// One golden value per term (arcsec), worked by hand from the basis functions in model.hpp.
TEST(CorrModel, GoldenValues) {
    ModelCoefficients m;
    m.ia = 60 * kAs;  // xi = 60 cos 60 = 30
    DOUBLES_EQUAL(30.0, at(m).xi / kAs, 1e-9);
    m = ModelCoefficients();
    m.an = 12 * kAs;  // xi = -12 sin60 sin30 = -5.1961524, eta = -12 cos30 = -10.3923048
    DOUBLES_EQUAL(-5.1961524, at(m).xi / kAs, 1e-6);
    DOUBLES_EQUAL(-10.3923048, at(m).eta / kAs, 1e-6);
    m = ModelCoefficients();
    m.aw = -8 * kAs;  // xi = -8 sin60 cos30 = -6, eta = +8 sin30 = 4
    DOUBLES_EQUAL(-6.0, at(m).xi / kAs, 1e-9);
    DOUBLES_EQUAL(4.0, at(m).eta / kAs, 1e-9);
    m = ModelCoefficients();
    m.ca_x = 20 * kAs;  // Az + pol = 40: c = 0.76604444, s = 0.64278761
    m.ca_y = -15 * kAs; // xi = 15.3208889 - 9.6418141 = 5.6790748; eta = -11.4906666 - 12.8557522
    DOUBLES_EQUAL(5.6790748, at(m).xi / kAs, 1e-6);
    DOUBLES_EQUAL(-24.3464188, at(m).eta / kAs, 1e-6);
    m = ModelCoefficients();
    m.npae = 10 * kAs;  // xi = 10 sin60
    DOUBLES_EQUAL(8.6602540, at(m).xi / kAs, 1e-6);
    m = ModelCoefficients();
    m.gc = 25 * kAs;  // eta = 25 * 0.5 - 6 * 0.8660254 = 7.3038476
    m.gs = -6 * kAs;
    DOUBLES_EQUAL(7.3038476, at(m).eta / kAs, 1e-6);
    DOUBLES_EQUAL(0.0, at(m).xi, 0.0);
    m = ModelCoefficients();
    m.tc = 4 * kAs;  // xi = 4 cos120 - 3 sin120 = -2 - 2.5980762
    m.ts = -3 * kAs;
    DOUBLES_EQUAL(-4.5980762, at(m).xi / kAs, 1e-6);
    m = ModelCoefficients();
    m.hp_xi = 0.5 * kAs / kDeg;  // 0.5"/deg * 10 deg = 5; -0.3 * 10 = -3
    m.hp_eta = -0.3 * kAs / kDeg;
    DOUBLES_EQUAL(5.0, at(m).xi / kAs, 1e-9);
    DOUBLES_EQUAL(-3.0, at(m).eta / kAs, 1e-9);
    m = ModelCoefficients();
    m.wa = -0.54 * kAs;  // xi = -0.54 * 0.5 * tanh(5) = -0.26997548
    m.we = -0.99 * kAs;  // eta = -0.99 * tanh(-2) = 0.95438730
    DOUBLES_EQUAL(-0.26997548, at(m).xi / kAs, 1e-7);
    DOUBLES_EQUAL(0.95438730, at(m).eta / kAs, 1e-7);
    m = ModelCoefficients();
    m.ea = 1.4 * kAs;  // xi = 1.4 * 0.5 * cos60 = 0.35; eta = 0.8 cos120 = -0.4
    m.ee = 0.8 * kAs;
    DOUBLES_EQUAL(0.35, at(m).xi / kAs, 1e-9);
    DOUBLES_EQUAL(-0.4, at(m).eta / kAs, 1e-9);
    m = ModelCoefficients();
    m.kx = 0.02 * kAs;  // Az - Az_w = -45: xi = 0.02 * 64 * 0.5 = 0.64; eta = -0.01 * 32 = -0.32
    m.ke = -0.01 * kAs;
    DOUBLES_EQUAL(0.64, at(m).xi / kAs, 1e-9);
    DOUBLES_EQUAL(-0.32, at(m).eta / kAs, 1e-9);
}

// Sign convention: AN, AW are a rigid tilt of the cone, top toward North / East by the coefficient.
// The true direction of a mount direction p is S p with S the small rotation tilting e_z that way.
TEST(CorrModel, ConeTiltIsRigidRotation) {
    ModelCoefficients m;
    m.an = 2 * kAs;  // small, so that the second-order residue stays below 0.001"
    m.aw = -3 * kAs;
    // e_z -> north by AN: rotation about +x by -AN; -> east by AW: rotation about +y by +AW.
    const kin::Mat3 S = (Eigen::AngleAxisd(-m.an, kin::Vec3::UnitX()) * Eigen::AngleAxisd(m.aw, kin::Vec3::UnitY())).toRotationMatrix();
    DOUBLES_EQUAL(m.an, (S * kin::Vec3::UnitZ()).y(), 1e-9);  // the cone axis leans north...
    DOUBLES_EQUAL(m.aw, (S * kin::Vec3::UnitZ()).x(), 1e-9);  // ...and east
    for (double az = 0; az < 360; az += 30)
        for (double el = 30; el <= 85; el += 11) {
            const kin::Vec3 d = S * kin::directionFromAzEl(az * kDeg, el * kDeg);
            Angles a = makeAngles(az * kDeg, el * kDeg, 0, 0, 1);
            SkyOffset o = modelOffset(m, a, prepareModel(m, Inputs()));
            // A sign slip would leave ~4".
            DOUBLES_EQUAL(kin::wrapPi(std::atan2(d.x(), d.y()) - az * kDeg) * std::cos(el * kDeg), o.xi, 0.001 * kAs);
            DOUBLES_EQUAL(std::asin(d.z()) - el * kDeg, o.eta, 0.001 * kAs);
        }
}

// Windup follows the direction of motion, and is smooth (zero) at rest: no limit cycle.
TEST(CorrModel, WindupSignAndSmoothness) {
    ModelCoefficients m;
    m.wa = 2 * kAs;
    m.we = 1 * kAs;
    Angles a = makeAngles(0.3, 0.9, 0, 0, 1);
    Inputs x;
    x.az_rate = x.el_rate = 0;
    DOUBLES_EQUAL(0.0, modelOffset(m, a, prepareModel(m, x)).xi, 0.0);
    x.az_rate = 1 * kDeg;
    x.el_rate = -1 * kDeg;
    SkyOffset o = modelOffset(m, a, prepareModel(m, x));
    DOUBLES_EQUAL(2 * kAs * std::cos(0.9), o.xi, 1e-6 * kAs);
    DOUBLES_EQUAL(-1 * kAs, o.eta, 1e-6 * kAs);
    x.az_rate = 0.001 * kDeg;  // a tenth of the rate scale: tanh(0.1) = 0.0996680
    DOUBLES_EQUAL(2 * std::cos(0.9) * 0.0996680, modelOffset(m, a, prepareModel(m, x)).xi / kAs, 1e-6);
}

// Every term's partials against central differences (they drive the Newton inverse).
// Without partials (the feedback path, the inverse's final check) the values are the same bits and
// the partials are not computed (zero); the forward path gives what the sample with Jacobian gives.
TEST(CorrModel, ValuesWithoutPartialsAreTheSame) {
    ModelCoefficients m = corrtest::richSet().telescope.model;
    for (double az = 0; az < 360; az += 23)
        for (double el = 5; el < 90; el += 7) {
            const Angles a = makeAngles(az * kDeg, el * kDeg, 0.2, std::sin(0.2), std::cos(0.2));
            const ModelPrepared w = prepareModel(m, in);
            const SkyOffset full = modelOffset(m, a, w), values = modelOffset(m, a, w, false);
            DOUBLES_EQUAL(full.xi, values.xi, 0.0);
            DOUBLES_EQUAL(full.eta, values.eta, 0.0);
            CHECK(full.xi_az != 0 && full.xi_el != 0 && full.eta_az != 0 && full.eta_el != 0);
            DOUBLES_EQUAL(0.0, std::fabs(values.xi_az) + std::fabs(values.xi_el) + std::fabs(values.eta_az) +
                                   std::fabs(values.eta_el), 0.0);
        }
    for (int mode = 0; mode < 2; ++mode) {
        Switches sw;
        sw.mode = mode ? Mode::Optical : Mode::Radio;
        Inputs x = in;
        for (double az = 0; az < 360; az += 37)
            for (double el = 20; el < 90; el += 9) {
                double a1, e1;
                Values v;
                telescopeForward(corrtest::richSet().telescope, sw, x, az * kDeg, el * kDeg, a1, e1, v);
                const TelescopeSample s = telescopeSample(corrtest::richSet().telescope, sw, x, az * kDeg, el * kDeg);
                DOUBLES_EQUAL(s.daz, v.daz_tot, 0.0);
                DOUBLES_EQUAL(s.del, v.del_tot, 0.0);
            }
    }
}

TEST(CorrModel, PartialsMatchDifferences) {
    const ModelCoefficients& m = corrtest::richSet().telescope.model;
    const double h = 1e-6;
    for (double az = 5; az < 360; az += 50)
        for (double el = 31; el <= 89; el += 9) {
            auto eval = [&](double A, double E) {
                Angles a = makeAngles(A, E, in.hexpol, std::sin(in.hexpol), std::cos(in.hexpol));
                return modelOffset(m, a, prepareModel(m, in));
            };
            const double A = az * kDeg, E = el * kDeg;
            SkyOffset o = eval(A, E);
            SkyOffset pa = eval(A + h, E), ma = eval(A - h, E), pe = eval(A, E + h), me = eval(A, E - h);
            DOUBLES_EQUAL((pa.xi - ma.xi) / (2 * h), o.xi_az, 1e-9);
            DOUBLES_EQUAL((pe.xi - me.xi) / (2 * h), o.xi_el, 1e-9);
            DOUBLES_EQUAL((pa.eta - ma.eta) / (2 * h), o.eta_az, 1e-9);
            DOUBLES_EQUAL((pe.eta - me.eta) / (2 * h), o.eta_el, 1e-9);
        }
}

TEST_GROUP(CorrTelescope) {
    const CorrectionSet& set = corrtest::richSet();
    Inputs in = corrtest::richInputs();
};

// B11/B12 sums, B14/B15 application, and each enable bit.
TEST(CorrTelescope, SumsAndSwitches) {
    Switches sw;
    sw.mode = Mode::Optical;
    Values v;
    double az, el;
    telescopeForward(set.telescope, sw, in, 1.0, 0.8, az, el, v);
    DOUBLES_EQUAL(v.daz_ot + v.daz_it + v.daz_model, v.daz_tot, 1e-18);
    DOUBLES_EQUAL(v.del_refraction + v.del_ot + v.del_it + v.del_model, v.del_tot, 1e-18);
    DOUBLES_EQUAL(1.0 + v.daz_tot, az, 1e-15);
    DOUBLES_EQUAL(0.8 + v.del_tot, el, 1e-15);
    CHECK(v.del_refraction < 0 && v.daz_ot != 0 && v.daz_it != 0 && v.daz_model != 0);
    const unsigned bits[4] = {kRefraction, kOt, kIt, kModel};
    for (unsigned b : bits) {
        Switches off = sw;
        off.enabled &= ~b;
        Values w;
        telescopeForward(set.telescope, off, in, 1.0, 0.8, az, el, w);
        const double zero_el = b == kRefraction ? w.del_refraction : b == kOt ? w.del_ot : b == kIt ? w.del_it : w.del_model;
        DOUBLES_EQUAL(0.0, zero_el, 0.0);
        // The other terms are unchanged.
        if (b != kIt) DOUBLES_EQUAL(v.daz_it, w.daz_it, 0.0);
        if (b != kModel) DOUBLES_EQUAL(v.del_model, w.del_model, 0.0);
    }
    // Radio mode: radio refraction (B6), no OT.
    Switches radio;
    telescopeForward(set.telescope, radio, in, 1.0, 0.8, az, el, v);
    DOUBLES_EQUAL(0.0, v.daz_ot, 0.0);
    DOUBLES_EQUAL(-radioRefraction(radioRef0(set.telescope.refraction, in.weather), 0.8), v.del_refraction, 1e-18);
}

// The analytic Jacobian of all corrections together against central differences.
TEST(CorrTelescope, JacobianMatchesDifferences) {
    Switches sw;
    sw.mode = Mode::Optical;
    const double h = 1e-7;
    for (double az = 3; az < 360; az += 37)  // off the IT nodes, where the slopes jump
        for (double el = 31; el <= 89; el += 6.3) {
            const double A = az * kDeg, E = el * kDeg;
            TelescopeSample s = telescopeSample(set.telescope, sw, in, A, E);
            TelescopeSample pa = telescopeSample(set.telescope, sw, in, A + h, E);
            TelescopeSample ma = telescopeSample(set.telescope, sw, in, A - h, E);
            TelescopeSample pe = telescopeSample(set.telescope, sw, in, A, E + h);
            TelescopeSample me = telescopeSample(set.telescope, sw, in, A, E - h);
            DOUBLES_EQUAL((pa.daz - ma.daz) / (2 * h), s.j[0][0], 1e-6);
            DOUBLES_EQUAL((pe.daz - me.daz) / (2 * h), s.j[0][1], 1e-5);
            DOUBLES_EQUAL((pa.del - ma.del) / (2 * h), s.j[1][0], 1e-6);
            DOUBLES_EQUAL((pe.del - me.del) / (2 * h), s.j[1][1], 1e-6);
        }
}

// Command path then feedback path over the workspace (Az 0-360, El 30-90, hexpol +-30), all
// corrections on, both modes: the input back within 0.001", in at most 5 Newton steps.
TEST(CorrTelescope, RoundTripOverWorkspace) {
    int worst = 0;
    double worst_err = 0;
    for (int mode = 0; mode < 2; ++mode) {
        Switches sw;
        sw.mode = mode ? Mode::Optical : Mode::Radio;
        for (double az = 0; az < 360; az += 7.5)
            for (double el = 30; el <= 90 + 1e-9; el += 2.5)
                for (double hp = -30; hp <= 30 + 1e-9; hp += 15) {
                    Inputs x = in;
                    x.hexpol = hp * kDeg;
                    double maz, mel, aaz, ael;
                    Values v;
                    const Status st = telescopeInverse(set.telescope, sw, x, az * kDeg, el * kDeg, maz, mel, v);
                    if (st != Status::Ok) {
                        char msg[96];
                        std::snprintf(msg, sizeof msg, "no convergence at %g %g %g mode %d", az, el, hp, mode);
                        FAIL(msg);
                    }
                    worst = std::max(worst, v.telescope_iterations);
                    telescopeForward(set.telescope, sw, x, maz, mel, aaz, ael, v);
                    const double e = std::fmax(std::fabs(kin::wrapPi(aaz - az * kDeg)), std::fabs(ael - el * kDeg));
                    worst_err = std::fmax(worst_err, e);
                }
    }
    CHECK(worst_err < 0.001 * kAs);
    CHECK(worst <= kTelescopeMaxIterations);
}

// Full chain with the kinematics: desired -> telescope inverse -> pose (cone-expanded geometry) ->
// IK -> jack inverse -> encoder lengths; then jack forward -> FK -> mount angles -> telescope
// forward: the desired position back within 0.001" and the actual lengths within 1 nm.
TEST(CorrTelescope, FullChainRoundTrip) {
    kin::Geometry g;
    LONGS_EQUAL(static_cast<int>(kin::GeometryError::Ok),
                static_cast<int>(coneGeometry(kin::kDefaultGeometry, set.jack, 26.0, g)));
    kin::ForwardKinematics fk(g);
    Switches sw;
    sw.mode = Mode::Optical;
    const double els[] = {30, 45, 60, 75, 89.5};
    for (double az = 0; az < 360; az += 45)
        for (double el : els)
            for (double hp = -30; hp <= 30; hp += 30) {
                Inputs x = in;
                x.hexpol = hp * kDeg;
                Values v;
                double maz, mel;
                CHECK(telescopeInverse(set.telescope, sw, x, az * kDeg, el * kDeg, maz, mel, v) == Status::Ok);
                const kin::MountAngles m{maz, mel, hp * kDeg};
                const kin::Pose pose = kin::poseFromMount(g, m);
                kin::LegSet legs;
                kin::inverseKinematics(g, pose, legs);
                kin::legTwist(g, pose, legs, x.beta);
                Lengths enc, act;
                CHECK(jackInverse(set.jack, sw, x, legs.length, enc, v) == Status::Ok);
                jackForward(set.jack, sw, x, enc, act, v);
                for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(legs.length[i], act[i], 1e-9);
                kin::Pose back;
                kin::FkResult r = fk.solve(act, pose, back);
                CHECK(r.status == kin::FkStatus::Ok);
                kin::MountAngles mb;
                kin::mountFromPose(g, back, maz, mb);
                double aaz, ael;
                telescopeForward(set.telescope, sw, x, mb.az, mb.el, aaz, ael, v);
                DOUBLES_EQUAL(0.0, kin::wrapPi(aaz - az * kDeg) / kAs, 0.001 / std::fmax(std::cos(el * kDeg), 1e-3));
                DOUBLES_EQUAL(el * kDeg, ael, 0.001 * kAs);
            }
}

TEST(CorrTelescope, NonFiniteInputReported) {
    double az, el;
    Values v;
    CHECK(telescopeInverse(set.telescope, Switches(), in, std::nan(""), 1.0, az, el, v) == Status::BadInput);
}

TEST(CorrTelescope, NoAllocation) {
    Switches sw;
    sw.mode = Mode::Optical;
    Values v;
    double maz, mel, aaz, ael;
    testsupport::AllocationScope scope;
    for (int k = 0; k < 2000; ++k) {
        telescopeInverse(set.telescope, sw, in, 0.01 * k, 0.6 + 0.0004 * k, maz, mel, v);
        telescopeForward(set.telescope, sw, in, maz, mel, aaz, ael, v);
    }
    LONGS_EQUAL(0, static_cast<long>(scope.count()));
}

// The slow terms prepared once (TelescopeSlow, as the servo does at 1 Hz and on a set swap) give bit
// for bit the per-call overloads' results. A warm start from the previous point's correction (the
// servo's: a track moving 0.01 deg in Az per 5 ms tick) reaches the cold start's solution within the
// tolerance and saves evaluations; a poor start (1 deg off) still converges.
TEST(CorrTelescope, PreparedSlowTermsAndWarmStart) {
    int cold_steps = 0, warm_steps = 0;
    double worst = 0;
    for (int mode = 0; mode < 2; ++mode) {
        Switches sw;
        sw.mode = mode ? Mode::Optical : Mode::Radio;
        const TelescopeSlow slow = telescopeSlow(set.telescope, in);
        for (double az = 0; az < 360; az += 10)
            for (double el = 30; el <= 88; el += 4) {
                double x1, y1, x2, y2, xp, yp, x3, y3;
                Values v1, v2, vp, v3;
                CHECK(telescopeInverse(set.telescope, sw, in, az * kDeg, el * kDeg, x1, y1, v1) == Status::Ok);
                CHECK(telescopeInverse(set.telescope, slow, sw, in, az * kDeg, el * kDeg, x2, y2, v2) == Status::Ok);
                DOUBLES_EQUAL(x1, x2, 0.0);
                DOUBLES_EQUAL(y1, y2, 0.0);
                double a1, e1, a2, e2;
                telescopeForward(set.telescope, sw, in, x1, y1, a1, e1, v1);
                telescopeForward(set.telescope, slow, sw, in, x1, y1, a2, e2, v2);
                DOUBLES_EQUAL(a1, a2, 0.0);
                DOUBLES_EQUAL(e1, e2, 0.0);
                // Warm: the previous tick's solution 0.01 deg back in Az gives the start.
                const double az_prev = (az - 0.01) * kDeg, el_prev = (el - 0.002) * kDeg;
                CHECK(telescopeInverse(set.telescope, slow, sw, in, az_prev, el_prev, xp, yp, vp) == Status::Ok);
                CHECK(telescopeInverse(set.telescope, slow, sw, in, az * kDeg, el * kDeg, x3, y3, v3,
                                       kin::wrapPi(az_prev - xp), el_prev - yp) == Status::Ok);
                worst = std::fmax(worst, std::fmax(std::fabs(kin::wrapPi(x3 - x1)) * std::cos(y1), std::fabs(y3 - y1)));
                cold_steps += v2.telescope_iterations;
                warm_steps += v3.telescope_iterations;
                CHECK(v3.telescope_iterations <= v2.telescope_iterations);
                // A poor start converges all the same.
                CHECK(telescopeInverse(set.telescope, slow, sw, in, az * kDeg, el * kDeg, x3, y3, v3, 1 * kDeg,
                                       -1 * kDeg) == Status::Ok);
            }
    }
    std::printf("\n  telescope inverse: %d Newton steps cold, %d warm; warm against cold within %.2g arcsec\n",
                cold_steps, warm_steps, worst / kAs);
    CHECK(worst < 3e-5 * kAs);
    CHECK(warm_steps < cold_steps);
}

// The inverse computes the Jacobian only where a step follows (evaluating a failed check's point
// again with it): the same iterates as a Newton iteration with the Jacobian at every point, written
// out here with telescopeSample, from cold starts (2-3 steps) over the sky in both modes.
TEST(CorrTelescope, InverseMatchesNewtonWithJacobianEverywhere) {
    int multi = 0, points = 0;
    for (int mode = 0; mode < 2; ++mode) {
        Switches sw;
        sw.mode = mode ? Mode::Optical : Mode::Radio;
        const TelescopeSlow slow = telescopeSlow(set.telescope, in);
        for (double az = 5; az < 360; az += 25)
            for (double el = 25; el <= 89; el += 8) {
                const double ta = az * kDeg, te = el * kDeg;
                double x, y;
                Values v;
                CHECK(telescopeInverse(set.telescope, slow, sw, in, ta, te, x, y, v) == Status::Ok);
                double px = ta, py = te;
                int k = 0;
                for (;; ++k) {
                    const TelescopeSample s = telescopeSample(set.telescope, sw, in, px, py);
                    const double fx = kin::wrapPi(px + s.daz - ta), fy = py + s.del - te;
                    if ((std::fabs(fx) <= kTelescopeTolerance && std::fabs(fy) <= kTelescopeTolerance) ||
                        k == kTelescopeMaxIterations)
                        break;
                    const double ja = 1 + s.j[0][0], jb = s.j[0][1], jc = s.j[1][0], jd = 1 + s.j[1][1];
                    const double det = ja * jd - jb * jc;
                    px += -(jd * fx - jb * fy) / det;
                    py += -(-jc * fx + ja * fy) / det;
                }
                LONGS_EQUAL(k, v.telescope_iterations);
                DOUBLES_EQUAL(0.0, kin::wrapPi(x - px), 1e-14);
                DOUBLES_EQUAL(py, y, 1e-14);
                multi += k >= 2;
                ++points;
            }
    }
    std::printf("\n  telescope inverse, cold: %d of %d points took 2 or more steps\n", multi, points);
    CHECK(multi > points / 4);  // the re-evaluation with the Jacobian after a failed check is exercised
}

// The servo's cache follows the weather: a prepared TelescopeSlow holds the weather it was made
// from (refraction unchanged by later inputs), a new one the new weather.
TEST(CorrTelescope, PreparedSlowTermsFollowTheirWeather) {
    const Switches sw = only(kRefraction);
    const TelescopeSlow slow = telescopeSlow(set.telescope, in);
    Inputs dense = in;
    dense.weather.pressure_hpa = 1000.0;
    double az, el;
    Values v0, v1, v2;
    telescopeForward(set.telescope, slow, sw, in, 1.0, 0.7, az, el, v0);
    telescopeForward(set.telescope, slow, sw, dense, 1.0, 0.7, az, el, v1);
    DOUBLES_EQUAL(v0.del_refraction, v1.del_refraction, 0.0);
    telescopeForward(set.telescope, telescopeSlow(set.telescope, dense), sw, dense, 1.0, 0.7, az, el, v2);
    CHECK(v2.del_refraction < 1.3 * v0.del_refraction);  // denser air: more refraction (negative dEl)
}
