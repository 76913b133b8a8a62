// Tests of kinematics/sky: time conversion, sidereal time, hd2ae / parallactic angle against the seed's
// Appendix C, the skypol sign from the platform geometry, and the apparent place against full eraAtco13.
#include "kinematics/sky.hpp"
#include "tests/support/alloc_counter.hpp"

#include "CppUTest/TestHarness.h"

namespace {

constexpr double kPi = kin::kPi;
constexpr double kDeg = kin::kDeg;
constexpr double kMas = kin::kArcsec / 1000.0;
constexpr double kPressureZero = 0.0;

std::int64_t calNs(int y, int mo, int d, int h, int mi, int s, std::int64_t ns = 0) {
    std::int64_t t = 0;
    const kin::TimeStatus st = kin::utcNsFromCalendar(y, mo, d, h, mi, s, ns, &t);
    CHECK(st != kin::TimeStatus::BadDate);
    return t;
}

// Reference: ERFA's one-call pipeline eraAtco13 (phpa = 0) on a date built by eraDtf2d.
struct Ref {
    double az, el, ha, dec, pa;
};
Ref refAtco13(const kin::Star& s, double utc1, double utc2, double dut1, const kin::Site& site) {
    const double c = std::cos(s.dec_rad);
    const double pr = std::fabs(c) < 1e-12 ? 0.0 : s.pmra_masyr * kMas / c;  // mu_alpha* -> dRA/dt
    double aob, zob, hob, dob, rob, eo;
    const int j = eraAtco13(s.ra_rad, s.dec_rad, pr, s.pmdec_masyr * kMas, s.parallax_mas / 1000.0, s.rv_kms,
                            utc1, utc2, dut1, site.lon_rad, site.lat_rad, site.height_m, 0.0, 0.0,
                            kPressureZero, 0.0, 0.0, 1.0e6, &aob, &zob, &hob, &dob, &rob, &eo);
    CHECK(j >= 0);
    return Ref{aob, kPi / 2 - zob, hob, dob, eraHd2pa(hob, dob, site.lat_rad)};
}
Ref refAtco13Ns(const kin::Star& s, std::int64_t utc_ns, double dut1, const kin::Site& site) {
    const kin::TwoPartJd jd = kin::utcNsToJd(utc_ns);
    return refAtco13(s, jd.jd1, jd.jd2, dut1, site);
}
double sepAzEl(const kin::Observed& o, const Ref& r) { return eraSeps(o.az_rad, o.el_rad, r.az, r.el); }
double sepHaDec(const kin::Observed& o, const Ref& r) { return eraSeps(-o.ha_rad, o.dec_rad, -r.ha, r.dec); }

// 16 dates spread over 2026-2027, at varied times of day, with sub-second parts.
struct CalDate {
    int y, mo, d, h, mi, s;
    std::int64_t ns;
};
std::array<CalDate, 16> yearOfDates() {
    std::array<CalDate, 16> out{};
    constexpr int months[8] = {1, 3, 4, 6, 7, 9, 10, 12};
    for (int k = 0; k < 16; ++k)
        out[k] = CalDate{2026 + k / 8, months[k % 8], 1 + (3 + 5 * k) % 28, (7 * k) % 24, (13 * k) % 60,
                         (17 * k) % 60, (123456789LL * k) % 1000000000LL};
    return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
TEST_GROUP(SkyTime){};

TEST(SkyTime, UnixEpochAndJ2000AreExact) {
    const kin::TwoPartJd e = kin::utcNsToJd(0);
    DOUBLES_EQUAL(2440587.5, e.jd1, 0.0);
    DOUBLES_EQUAL(0.0, e.jd2, 0.0);
    // 2000-01-01T12:00:00 UTC = 946728000 s Unix: JD 2451545.0 = 2451544.5 + 0.5 exactly.
    const kin::TwoPartJd j = kin::utcNsToJd(946728000LL * kin::kNsPerSecond);
    DOUBLES_EQUAL(2451544.5, j.jd1, 0.0);
    DOUBLES_EQUAL(0.5, j.jd2, 0.0);
}

TEST(SkyTime, NegativeTimesFloorToThePreviousDay) {
    const kin::TwoPartJd a = kin::utcNsToJd(-1);
    DOUBLES_EQUAL(2440586.5, a.jd1, 0.0);
    DOUBLES_EQUAL(static_cast<double>(kin::kNsPerDay - 1) / static_cast<double>(kin::kNsPerDay), a.jd2, 0.0);
    const kin::TwoPartJd b = kin::utcNsToJd(-kin::kNsPerDay);
    DOUBLES_EQUAL(2440586.5, b.jd1, 0.0);
    DOUBLES_EQUAL(0.0, b.jd2, 0.0);
}

TEST(SkyTime, CalendarGivesKnownUnixInstants) {
    CHECK_EQUAL(946684800LL * kin::kNsPerSecond, calNs(2000, 1, 1, 0, 0, 0));       // Y2K
    CHECK_EQUAL(2147483648LL * kin::kNsPerSecond, calNs(2038, 1, 19, 3, 14, 8));    // 2^31 s
    CHECK_EQUAL(-kin::kNsPerSecond + 999999999LL, calNs(1969, 12, 31, 23, 59, 59, 999999999));
    CHECK_EQUAL(951782400LL * kin::kNsPerSecond, calNs(2000, 2, 29, 0, 0, 0));      // leap day
}

TEST(SkyTime, NanosecondsSurviveTheRoundTripThroughErfa) {
    // ERFA's own calendar split of our JD must give back the nanoseconds we put in.
    const std::int64_t t = calNs(2026, 12, 14, 20, 0, 0, 123456789);
    const kin::TwoPartJd jd = kin::utcNsToJd(t);
    int iy, im, id, ihmsf[4];
    CHECK_EQUAL(0, eraD2dtf("UTC", 9, jd.jd1, jd.jd2, &iy, &im, &id, ihmsf));
    CHECK_EQUAL(2026, iy);
    CHECK_EQUAL(12, im);
    CHECK_EQUAL(14, id);
    CHECK_EQUAL(20, ihmsf[0]);
    CHECK_EQUAL(0, ihmsf[1]);
    CHECK_EQUAL(0, ihmsf[2]);
    CHECK_EQUAL(123456789, ihmsf[3]);
    // And it agrees with eraDtf2d's JD to the last bits of the fraction.
    double d1, d2;
    eraDtf2d("UTC", 2026, 12, 14, 20, 0, 0.123456789, &d1, &d2);
    DOUBLES_EQUAL(d1, jd.jd1, 0.0);
    DOUBLES_EQUAL(d2, jd.jd2, 2e-16);
}

TEST(SkyTime, BadDatesAreErrors) {
    std::int64_t t = 42;
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 13, 1, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 0, 1, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 2, 29, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 4, 31, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 24, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 0, 60, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 0, 0, 60, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 0, 0, -1, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 0, 0, 0, 1000000000, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2026, 6, 1, 0, 0, 0, -1, &t));
    // A real leap second (2016-12-31T23:59:60) is valid UTC but has no Unix time.
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2016, 12, 31, 23, 59, 60, 0, &t));
    // Outside the int64 ns range.
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(2300, 1, 1, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate == kin::utcNsFromCalendar(1600, 1, 1, 0, 0, 0, 0, &t));
    CHECK_EQUAL(42, t);  // untouched on error
    CHECK(kin::TimeStatus::BadDate != kin::utcNsFromCalendar(2028, 2, 29, 0, 0, 0, 0, &t));
    CHECK(kin::TimeStatus::BadDate != kin::utcNsFromCalendar(2016, 12, 31, 23, 59, 59, 999999999, &t));
}

TEST(SkyTime, PreUtcDatesAreFlaggedDubiousButComputed) {
    double last = -1.0;
    CHECK(kin::TimeStatus::Dubious == kin::localApparentSiderealTime(calNs(1955, 6, 1, 0, 0, 0), 0.0, 0.0, &last));
    CHECK(last >= 0.0 && last < 2 * kPi);
    CHECK(kin::TimeStatus::Ok == kin::localApparentSiderealTime(calNs(2020, 6, 1, 0, 0, 0), 0.0, 0.0, &last));
}

// ---------------------------------------------------------------------------------------------------
TEST_GROUP(SkySidereal){};

TEST(SkySidereal, MatchesErfaGst06aPlusLongitude) {
    for (const CalDate& c : yearOfDates()) {
        for (double lon : {kin::kMaunaLoa.lon_rad, 0.0, 2.5, -3.1}) {
            const double dut1 = 0.05 * c.mi / 60.0 - 0.02;
            double last = 0.0;
            const std::int64_t t = calNs(c.y, c.mo, c.d, c.h, c.mi, c.s, c.ns);
            CHECK(kin::TimeStatus::BadDate != kin::localApparentSiderealTime(t, dut1, lon, &last));
            // Independent chain from ERFA's own calendar conversion.
            double u1, u2, ut1a, ut1b, tai1, tai2, tt1, tt2;
            eraDtf2d("UTC", c.y, c.mo, c.d, c.h, c.mi, c.s + c.ns * 1e-9, &u1, &u2);
            eraUtcut1(u1, u2, dut1, &ut1a, &ut1b);
            eraUtctai(u1, u2, &tai1, &tai2);
            eraTaitt(tai1, tai2, &tt1, &tt2);
            const double want = eraAnp(eraGst06a(ut1a, ut1b, tt1, tt2) + lon);
            DOUBLES_EQUAL(0.0, eraAnpm(last - want), 1e-11);  // 1e-11 rad = 2 uas
        }
    }
}

TEST(SkySidereal, GmstAtJ2000MatchesThePublishedValue) {
    // GMST at 2000-01-01T12:00:00 UT1 = 18.697374558 h (IAU 1982, USNO; given to 1e-9 h = 3.6 us).
    // IAU 2006 GMST (ERFA) adds a constant 0.014506" = 0.967 ms; the rest (TT-argument term 6 us,
    // rounding of the published value 1.2 us) is within 10 us.
    const std::int64_t t = 946728000LL * kin::kNsPerSecond;  // UTC 12:00:00, DUT1 = 0 -> UT1 12:00:00
    double last = 0.0;
    CHECK(kin::TimeStatus::Ok == kin::localApparentSiderealTime(t, 0.0, 0.0, &last));
    kin::TwoPartJd ut1{}, tt{};
    kin::ut1AndTt(t, 0.0, &ut1, &tt);
    DOUBLES_EQUAL(2451545.0, ut1.jd1 + ut1.jd2, 1e-12);
    const double gmst_rad = eraAnp(last - eraEe06a(tt.jd1, tt.jd2));
    const double gmst_s = gmst_rad / (2 * kPi) * 86400.0;
    const double published_s = 18.697374558 * 3600.0;
    const double iau2006_offset_s = 0.014506 / 15.0;
    DOUBLES_EQUAL(iau2006_offset_s, gmst_s - published_s, 10e-6);
}

TEST(SkySidereal, ApparentSiderealTimeMatchesMeeusExample) {
    // Meeus, Astronomical Algorithms, ex. 12.a: 1987-04-10 0h UT, apparent GST = 13h10m46.1351s
    // (IAU 1982 GMST + IAU 1980 nutation). IAU 2006/2000A differs by a few ms then (precession-rate
    // correction); 5 ms = 0.075" bounds it.
    double last = 0.0;
    CHECK(kin::TimeStatus::Ok == kin::localApparentSiderealTime(calNs(1987, 4, 10, 0, 0, 0), 0.0, 0.0, &last));
    const double gast_s = last / (2 * kPi) * 86400.0;
    DOUBLES_EQUAL(13 * 3600 + 10 * 60 + 46.1351, gast_s, 5e-3);
    // Longitude adds directly: 90 deg east is 6 h later.
    double last_e = 0.0;
    kin::localApparentSiderealTime(calNs(1987, 4, 10, 0, 0, 0), 0.0, kPi / 2, &last_e);
    DOUBLES_EQUAL(0.0, eraAnpm(last_e - last - kPi / 2), 1e-15);
}

// ---------------------------------------------------------------------------------------------------
TEST_GROUP(SkyHorizon){};

// The seed's Appendix C, evaluated here without ERFA.
static void appendixC(double ha, double dec, double lat, double* az, double* el, double* pa) {
    const double sin_el = std::sin(lat) * std::sin(dec) + std::cos(lat) * std::cos(dec) * std::cos(ha);
    const double cel_caz = std::cos(lat) * std::sin(dec) - std::sin(lat) * std::cos(dec) * std::cos(ha);
    const double cel_saz = -std::cos(dec) * std::sin(ha);
    *az = std::atan2(cel_saz, cel_caz);
    if (*az < 0) *az += 2 * kPi;
    *el = std::atan2(sin_el, std::hypot(cel_caz, cel_saz));
    *pa = std::atan2(std::cos(lat) * std::sin(ha),
                     std::sin(lat) * std::cos(dec) - std::cos(lat) * std::sin(dec) * std::cos(ha));
}

TEST(SkyHorizon, Hd2aeAndParallacticAngleMatchAppendixC) {
    int n = 0;
    for (double lat_deg : {19.536, 0.0, -33.0, 60.0, 89.0}) {
        const double lat = lat_deg * kDeg;
        for (int i = 0; i < 48; ++i) {
            const double ha = -kPi + (i + 0.37) * (2 * kPi / 48);
            for (int j = 0; j <= 36; ++j) {
                const double dec = (-89.0 + j * (178.0 / 36)) * kDeg;
                double az, el, az_c, el_c, pa_c;
                kin::hd2ae(ha, dec, lat, &az, &el);
                appendixC(ha, dec, lat, &az_c, &el_c, &pa_c);
                const double pa = kin::parallacticAngle(ha, dec, lat);
                DOUBLES_EQUAL(el_c, el, 1e-12);
                if (std::cos(el) > 1e-3) DOUBLES_EQUAL(0.0, eraAnpm(az - az_c) * std::cos(el), 1e-12);
                if (std::cos(el) > 1e-3) DOUBLES_EQUAL(0.0, eraAnpm(pa - pa_c), 1e-12);
                CHECK(az >= 0.0 && az < 2 * kPi);
                ++n;
            }
        }
    }
    CHECK_EQUAL(5 * 48 * 37, n);
}

TEST(SkyHorizon, SignsWestIsPositiveHourAngle) {
    const double lat = kin::kMaunaLoa.lat_rad;
    double az, el;
    kin::hd2ae(1.0, lat, lat, &az, &el);  // an hour-angle west of the meridian at dec = lat
    CHECK(az > kPi && az < 2 * kPi);      // west of the meridian
    CHECK(kin::parallacticAngle(1.0, lat, lat) > 0.0);
    kin::hd2ae(-1.0, lat, lat, &az, &el);
    CHECK(az > 0.0 && az < kPi);
    CHECK(kin::parallacticAngle(-1.0, lat, lat) < 0.0);
    kin::hd2ae(0.0, lat - 0.3, lat, &az, &el);  // on the meridian south of the zenith
    DOUBLES_EQUAL(kPi, az, 1e-15);
    DOUBLES_EQUAL(kPi / 2 - 0.3, el, 1e-15);
}

TEST(SkyHorizon, Ae2hdInvertsHd2ae) {
    const double lat = kin::kMaunaLoa.lat_rad;
    for (int i = 0; i < 24; ++i)
        for (int j = 0; j < 17; ++j) {
            const double ha = -kPi + (i + 0.5) * (2 * kPi / 24);
            const double dec = (-80.0 + 10.0 * j) * kDeg;
            double az, el, ha2, dec2;
            kin::hd2ae(ha, dec, lat, &az, &el);
            kin::ae2hd(az, el, lat, &ha2, &dec2);
            DOUBLES_EQUAL(0.0, eraAnpm(ha2 - ha) * std::cos(dec), 1e-12);
            DOUBLES_EQUAL(dec, dec2, 1e-12);
            CHECK(ha2 > -kPi && ha2 <= kPi);
        }
}

// ---------------------------------------------------------------------------------------------------
TEST_GROUP(SkyPol){};

// Angle from a to b, right-handed about p (a, b perpendicular to p).
static double angleAbout(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& p) {
    return std::atan2(a.cross(b).dot(p), a.dot(b));
}
static Eigen::Matrix3d rz(double t) { return Eigen::AngleAxisd(t, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
static Eigen::Matrix3d rx(double t) { return Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()).toRotationMatrix(); }

TEST(SkyPol, ReferenceAxisAngleFromNcpIsObsPolMinusParallacticAngle) {
    const double lat = kin::kMaunaLoa.lat_rad;
    const Eigen::Vector3d zenith(0, 0, 1);
    const Eigen::Vector3d ncp(0, std::cos(lat), std::sin(lat));  // x East, y North, z Up
    int n = 0;
    for (int i = 0; i < 36; ++i) {
        const double ha = -kPi + (i + 0.25) * (2 * kPi / 36);
        for (int j = 0; j < 15; ++j) {
            const double dec = (-60.0 + 10.0 * j + 0.3) * kDeg;
            double az, el;
            kin::hd2ae(ha, dec, lat, &az, &el);
            if (el < 1 * kDeg || el > 89 * kDeg) continue;  // below / at the zenith the angles are undefined
            const double pa = kin::parallacticAngle(ha, dec, lat);
            for (double hexpol : {-30 * kDeg, 0.0, 12 * kDeg, 30 * kDeg}) {
                const Eigen::Matrix3d r = rz(-az) * rx(-(kPi / 2 - el)) * rz(az) * rz(hexpol);
                const Eigen::Vector3d p = r * Eigen::Vector3d(0, 0, 1);
                const Eigen::Vector3d s = r * Eigen::Vector3d(0, -1, 0);  // South at neutral
                // The pose points where hd2ae says.
                const Eigen::Vector3d want_p(std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el));
                CHECK((p - want_p).norm() < 1e-12);
                const Eigen::Vector3d to_zen = (zenith - zenith.dot(p) * p).normalized();
                const Eigen::Vector3d to_ncp = (ncp - ncp.dot(p) * p).normalized();
                const double obspol = angleAbout(to_zen, s, p);
                const double sky = angleAbout(to_ncp, s, p);
                DOUBLES_EQUAL(0.0, kin::wrapPi(obspol - kin::obsPol(az, hexpol)), 1e-12);
                DOUBLES_EQUAL(0.0, kin::wrapPi(sky - kin::skypol(kin::obsPol(az, hexpol), pa)), 1e-12);
                ++n;
            }
        }
    }
    CHECK(n > 500);
}

TEST(SkyPol, SkypolWrapsAndHexpolInvertsIt) {
    DOUBLES_EQUAL(kPi, kin::skypol(kPi, 0.0), 0.0);  // (-pi, pi]: +pi stays
    DOUBLES_EQUAL(kPi, kin::skypol(0.0, kPi), 1e-15);
    DOUBLES_EQUAL(-0.5, kin::skypol(2 * kPi - 0.2, 0.3), 1e-12);
    for (double az : {0.1, 2.0, 4.0, 6.2})
        for (double pa : {-2.5, -0.4, 0.7, 3.0}) {
            const double hp = kin::hexpolForSkypol(0.3, az, pa);
            DOUBLES_EQUAL(0.3, kin::skypol(kin::obsPol(az, hp), pa), 1e-12);
        }
}

// ---------------------------------------------------------------------------------------------------
TEST_GROUP(SkyApparentPlace){};

TEST(SkyApparentPlace, HextoolPathMatchesAtco13OverAYearAndTheWholeSky) {
    constexpr double decs_deg[] = {-90.0, -89.9, -75.0, -45.0, -20.0, 0.0, 19.5, 40.0, 65.0, 85.0, 89.99, 90.0};
    double worst_azel = 0, worst_hadec = 0, worst_pa = 0;
    int below = 0, above = 0, n = 0;
    const kin::Site sites[] = {kin::kMaunaLoa, kin::Site{-30.0 * kDeg, 70.0 * kDeg, 2200.0}};
    for (const CalDate& c : yearOfDates()) {
        const double dut1 = -0.3 + 0.04 * c.d / 3.0;
        double u1, u2;
        eraDtf2d("UTC", c.y, c.mo, c.d, c.h, c.mi, c.s + c.ns * 1e-9, &u1, &u2);
        const std::int64_t t = calNs(c.y, c.mo, c.d, c.h, c.mi, c.s, c.ns);
        for (const kin::Site& site : sites)
            for (int i = 0; i < 12; ++i)
                for (double dd : decs_deg) {
                    kin::Star s{(i * 2.0 + 0.3) * 15 * kDeg, dd * kDeg};
                    if (std::fabs(dd) < 90.0) {
                        s.pmra_masyr = 800.0 * std::sin(i + dd);
                        s.pmdec_masyr = -600.0 * std::cos(2.0 * i);
                    }
                    s.parallax_mas = 50.0 * (i % 4);
                    s.rv_kms = -40.0 + 7.0 * i;
                    kin::Observed o{};
                    CHECK(kin::TimeStatus::BadDate != kin::observeStar(s, t, dut1, site, &o));
                    const Ref r = refAtco13(s, u1, u2, dut1, site);
                    worst_azel = std::max(worst_azel, sepAzEl(o, r));
                    worst_hadec = std::max(worst_hadec, sepHaDec(o, r));
                    if (std::fabs(o.dec_rad) < 89.0 * kDeg)
                        worst_pa = std::max(worst_pa, std::fabs(eraAnpm(o.pa_rad - r.pa)));
                    (o.el_rad < 0 ? below : above)++;
                    ++n;
                }
    }
    CHECK_EQUAL(16 * 2 * 12 * 12, n);
    CHECK(below > 100 && above > 100);  // the grid covers both sides of the horizon
    CHECK(worst_azel < 1.0 * kMas);
    CHECK(worst_hadec < 1.0 * kMas);
    CHECK(worst_pa < 1.0 * kMas);
}

TEST(SkyApparentPlace, OneHertzUpdatePerTickObserveTracksAtco13ForAnHour) {
    const kin::Site site = kin::kMaunaLoa;
    const kin::Star crab{(5.0 + 34.0 / 60 + 31.94 / 3600) * 15 * kDeg, (22.0 + 52.1 / 3600) * kDeg, -11.5, 2.0, 0.5, 0.0};
    const double dut1 = 0.0871;
    const std::int64_t t0 = calNs(2026, 12, 14, 8, 0, 0);
    constexpr std::int64_t kTickNs = 5000000;
    constexpr int kTicks = 3600 * 200;
    const double era_rate = 2 * kPi * 1.00273781191135448 / 86400.0;  // rad per UT1 second
    kin::ApparentPlace ap;
    double prev_eral = 0, worst = 0, worst_step = 0;
    int compared = 0;
    for (int k = 0; k < kTicks; ++k) {
        const std::int64_t t = t0 + k * kTickNs;
        if (k % 200 == 0) CHECK(kin::TimeStatus::BadDate != ap.update(t, dut1, site));
        kin::Observed o{};
        CHECK(ap.observe(crab, t, &o));
        if (k > 0) worst_step = std::max(worst_step, std::fabs(eraAnpm(o.eral_rad - prev_eral) - era_rate * 5e-3));
        prev_eral = o.eral_rad;
        if (k < 2000 || k % 97 == 0) {
            worst = std::max(worst, sepAzEl(o, refAtco13Ns(crab, t, dut1, site)));
            ++compared;
        }
    }
    CHECK(compared > 9000);
    CHECK(worst_step < 1e-12);  // ERA advanced by 5 ms every tick, across updates too
    CHECK(worst < 1.0 * kMas);
}

TEST(SkyApparentPlace, StaleEarthRotationWouldBeArcsecondsOff) {
    const kin::Site site = kin::kMaunaLoa;
    const kin::Star s{83.6 * kDeg, 5.0 * kDeg};
    const std::int64_t t0 = calNs(2026, 9, 20, 11, 30, 0);
    const std::int64_t t = t0 + 900 * 1000000LL;  // 0.9 s after the update
    kin::ApparentPlace ap;
    CHECK(kin::TimeStatus::BadDate != ap.update(t0, 0.1, site));
    kin::Observed o{};
    CHECK(ap.observe(s, t, &o));
    const Ref r = refAtco13Ns(s, t, 0.1, site);
    CHECK(sepAzEl(o, r) < 1.0 * kMas);
    DOUBLES_EQUAL(0.9 * 2 * kPi * 1.00273781191135448 / 86400.0, eraAnpm(o.eral_rad - ap.astrom().eral), 1e-12);
    // The same ERFA calls on the 1 Hz astrom, without eraAper13: wrong by the 0.9 s of rotation.
    eraASTROM stale = ap.astrom();
    double ri, di, aob, zob, hob, dob, rob;
    eraAtciq(s.ra_rad, s.dec_rad, 0, 0, 0, 0, &stale, &ri, &di);
    eraAtioq(ri, di, &stale, &aob, &zob, &hob, &dob, &rob);
    CHECK(eraSeps(aob, kPi / 2 - zob, r.az, r.el) > 10.0 * kin::kArcsec);
}

TEST(SkyApparentPlace, ObserveNeedsAnUpdateFirst) {
    kin::ApparentPlace ap;
    kin::Observed o{};
    CHECK_FALSE(ap.valid());
    CHECK_FALSE(ap.observe(kin::Star{1.0, 0.2}, 0, &o));
    CHECK_FALSE(ap.observeCirs(1.0, 0.2, 0, &o));
    CHECK(kin::TimeStatus::BadDate != ap.update(calNs(2026, 3, 1, 0, 0, 0), 0.0, kin::kMaunaLoa));
    CHECK(ap.valid());
    CHECK(ap.observe(kin::Star{1.0, 0.2}, calNs(2026, 3, 1, 0, 0, 0), &o));
}

TEST(SkyApparentPlace, ObserveCirsMatchesAtio13) {
    const kin::Site site = kin::kMaunaLoa;
    const std::int64_t t0 = calNs(2027, 5, 5, 5, 5, 5);
    kin::ApparentPlace ap;
    CHECK(kin::TimeStatus::BadDate != ap.update(t0, -0.2, site));
    const kin::TwoPartJd jd = kin::utcNsToJd(t0 + 400000000LL);
    for (int i = 0; i < 20; ++i) {
        const double ri = i * 0.31, di = -1.2 + i * 0.13;
        kin::Observed o{};
        CHECK(ap.observeCirs(ri, di, t0 + 400000000LL, &o));
        double aob, zob, hob, dob, rob;
        CHECK(eraAtio13(ri, di, jd.jd1, jd.jd2, -0.2, site.lon_rad, site.lat_rad, site.height_m, 0, 0, 0, 0, 0,
                        1e6, &aob, &zob, &hob, &dob, &rob) >= 0);
        CHECK(eraSeps(o.az_rad, o.el_rad, aob, kPi / 2 - zob) < 1.0 * kMas);
    }
}

TEST(SkyApparentPlace, PmraIsDividedByCosDec) {
    DOUBLES_EQUAL(100.0 * kMas / std::cos(1.0), kin::raRateFromPmra(100.0, 1.0), 1e-22);
    DOUBLES_EQUAL(0.0, kin::raRateFromPmra(100.0, kPi / 2), 0.0);
    // Over 27 years from J2000, a star with mu_alpha* = 1000 mas/yr moves 27" on the sky, whatever dec.
    const std::int64_t t = calNs(2027, 1, 1, 0, 0, 0);
    for (double dec : {0.0, 1.0, 1.4}) {
        kin::Observed a{}, b{};
        kin::observeStar(kin::Star{2.0, dec}, t, 0.0, kin::kMaunaLoa, &a);
        kin::observeStar(kin::Star{2.0, dec, 1000.0}, t, 0.0, kin::kMaunaLoa, &b);
        DOUBLES_EQUAL(27.0, eraSeps(a.az_rad, a.el_rad, b.az_rad, b.el_rad) / kin::kArcsec, 0.1);
    }
}

TEST(SkyApparentPlace, UpdateAndObserveDoNotAllocate) {
    kin::ApparentPlace ap;
    const kin::Star s{1.0, 0.3, 10.0, -5.0, 3.0, 12.0};
    const std::int64_t t0 = calNs(2026, 7, 1, 0, 0, 0);
    kin::Observed o{};
    double last = 0;
    testsupport::AllocationScope scope;
    for (int k = 0; k < 2000; ++k) {
        const std::int64_t t = t0 + k * 5000000LL;
        if (k % 200 == 0) ap.update(t, 0.1, kin::kMaunaLoa);
        ap.observe(s, t, &o);
        ap.observeCirs(1.0, 0.3, t, &o);
    }
    kin::localApparentSiderealTime(t0, 0.1, 1.0, &last);
    kin::observeStar(s, t0, 0.1, kin::kMaunaLoa, &o);
    CHECK_EQUAL(static_cast<std::uint64_t>(0), scope.count());
}

// ---------------------------------------------------------------------------------------------------
// The slow part of the apparent place (EarthOrientation) and assemble(): update() is eraApco13 in two
// pieces, bit for bit; linear interpolation of the slow part over 60 s stays far below 1 uas.
TEST_GROUP(SkySlowPart){};

namespace {
void checkAstromEqual(const eraASTROM& a, const eraASTROM& b) {
    const double* pa[] = {&a.pmt, a.eb, a.eh, &a.em, a.v, &a.bm1, &a.along, &a.phi, &a.xpl, &a.ypl, &a.sphi,
                          &a.cphi, &a.diurab, &a.eral, &a.refa, &a.refb};
    const double* pb[] = {&b.pmt, b.eb, b.eh, &b.em, b.v, &b.bm1, &b.along, &b.phi, &b.xpl, &b.ypl, &b.sphi,
                          &b.cphi, &b.diurab, &b.eral, &b.refa, &b.refb};
    const int n[] = {1, 3, 3, 1, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    for (std::size_t f = 0; f < sizeof(n) / sizeof(n[0]); ++f)
        for (int i = 0; i < n[f]; ++i) DOUBLES_EQUAL(pa[f][i], pb[f][i], 0.0);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) DOUBLES_EQUAL(a.bpn[i][j], b.bpn[i][j], 0.0);
}
}  // namespace

TEST(SkySlowPart, UpdateIsApco13BitForBit) {
    const kin::Site site = kin::kMaunaLoa;
    for (const CalDate& c : yearOfDates()) {
        const std::int64_t t = calNs(c.y, c.mo, c.d, c.h, c.mi, c.s, c.ns);
        kin::ApparentPlace ap;
        CHECK(kin::TimeStatus::BadDate != ap.update(t, 0.1, site));
        const kin::TwoPartJd jd = kin::utcNsToJd(t);
        eraASTROM ref{};
        double eo = 0;
        CHECK(eraApco13(jd.jd1, jd.jd2, 0.1, site.lon_rad, site.lat_rad, site.height_m, 0, 0, 0, 0, 0, 1e6, &ref,
                        &eo) >= 0);
        checkAstromEqual(ap.astrom(), ref);
        // assemble() with the slow part computed apart at the same TT: the same bits again.
        kin::TwoPartJd ut1{}, tt{};
        kin::ut1AndTt(t, 0.1, &ut1, &tt);
        kin::EarthOrientation e;
        kin::earthMotion(tt, &e);
        kin::cipAndCio(tt, &e);
        kin::ApparentPlace ap2;
        CHECK(kin::TimeStatus::BadDate != ap2.assemble(t, 0.1, site, e));
        checkAstromEqual(ap2.astrom(), ref);
    }
}

TEST(SkySlowPart, InterpolationOverSixtySecondsIsBelowAHundredthOfAMicroarcsecond) {
    constexpr double kUas = kMas / 1000.0;
    constexpr double kCAuPerDay = 173.1446326846693;  // speed of light, au/day (ERFA's ERFA_CMPS * DAYSEC / ERFA_DAU)
    double worst_xys = 0, worst_v = 0, worst_p = 0, held_xys = 0, held_v = 0;
    for (const CalDate& c : yearOfDates()) {
        const std::int64_t t0 = calNs(c.y, c.mo, c.d, c.h, c.mi, c.s, c.ns);
        kin::EarthOrientation a, b, mid;
        kin::TwoPartJd ut1{}, tt0{}, tt1{}, ttm{};
        kin::ut1AndTt(t0, 0.0, &ut1, &tt0);
        kin::ut1AndTt(t0 + 60 * kin::kNsPerSecond, 0.0, &ut1, &tt1);
        kin::earthMotion(tt0, &a);
        kin::cipAndCio(tt0, &a);
        kin::earthMotion(tt1, &b);
        kin::cipAndCio(tt1, &b);
        for (int k = 1; k < 12; ++k) {  // every 5 s between the epochs
            kin::ut1AndTt(t0 + k * 5 * kin::kNsPerSecond, 0.0, &ut1, &ttm);
            kin::earthMotion(ttm, &mid);
            kin::cipAndCio(ttm, &mid);
            const kin::EarthOrientation i = kin::interpolate(a, b, ttm);
            worst_xys = std::max({worst_xys, std::fabs(i.x - mid.x), std::fabs(i.y - mid.y), std::fabs(i.s - mid.s)});
            held_xys = std::max({held_xys, std::fabs(a.x - mid.x), std::fabs(a.y - mid.y)});
            for (int j = 0; j < 3; ++j) {
                worst_v = std::max(worst_v, std::fabs(i.vb[j] - mid.vb[j]) / kCAuPerDay);  // rad of aberration
                held_v = std::max(held_v, std::fabs(a.vb[j] - mid.vb[j]) / kCAuPerDay);
                worst_p = std::max({worst_p, std::fabs(i.pb[j] - mid.pb[j]), std::fabs(i.ph[j] - mid.ph[j])});
            }
        }
    }
    // Measured: 0.0018 uas (X, Y, s), 0.0004 uas (v / c), 1.8e-11 au (docs/sky.md).
    CHECK(worst_xys < 0.01 * kUas);  // X, Y, s: rad
    CHECK(worst_v < 0.01 * kUas);    // aberration (v / c): rad
    CHECK(worst_p < 1e-9);           // au: 150 m, 1e-9 arcsec of parallax for a star at 1 pc
    // Holding the slow part instead would be 100 times worse within the minute (81 and 225 uas).
    CHECK(held_xys > 100 * worst_xys);
    CHECK(held_v > 100 * worst_v);
}
