// Sky coordinates: thin wrappers over ERFA in the mount's conventions (Az N->E, HA +West, PA as eraHd2pa),
// UTC as int64 ns, sidereal time, and the apparent place split (eraApco13 at 1 Hz, eraAper13 per tick).
#pragma once
#include <cstdint>
#include <erfa.h>
#include "kinematics/types.hpp"

namespace kin {

// Observatory site: geodetic latitude, longitude (east positive), height above the WGS84 ellipsoid.
struct Site {
    double lat_rad;
    double lon_rad;
    double height_m;
};
// Mauna Loa (the seed's "about 19.536 N, 155.576 W, 3396 m").
constexpr Site kMaunaLoa{19.536 * kDeg, -155.576 * kDeg, 3396.0};

// ERFA's status convention: Ok, Dubious (a warning; results are computed: UTC before 1960, or a date
// past the validity of ERFA's leap-second table), BadDate (nothing computed).
enum class TimeStatus : int { Ok = 0, Dubious = 1, BadDate = -1 };

constexpr std::int64_t kNsPerSecond = 1000000000;
constexpr std::int64_t kNsPerDay = 86400 * kNsPerSecond;
constexpr double kUnixEpochJd = 2440587.5;  // 1970-01-01T00:00:00 UTC as a Julian date

// A two-part Julian date (ERFA's date1 + date2).
struct TwoPartJd {
    double jd1;
    double jd2;
};

// UTC as int64 ns since 1970-01-01T00:00:00 UTC (Unix time: every day has 86400 s, a leap second is
// not representable) -> ERFA's two-part UTC quasi-JD. jd1 = 2440587.5 + whole days (exact), jd2 =
// the remaining ns / 86400e9 in [0, 1): both integers are exact in a double, one rounding in total.
constexpr TwoPartJd utcNsToJd(std::int64_t utc_ns) {
    std::int64_t days = utc_ns / kNsPerDay;
    std::int64_t rem = utc_ns % kNsPerDay;
    if (rem < 0) {  // floor division for dates before 1970
        rem += kNsPerDay;
        --days;
    }
    return TwoPartJd{kUnixEpochJd + static_cast<double>(days),
                     static_cast<double>(rem) / static_cast<double>(kNsPerDay)};
}

// Gregorian calendar UTC -> ns since 1970. BadDate for an invalid date or time (ERFA's eraCal2jd /
// eraDtf2d checks), for second 60 (a leap second is not representable in Unix time), nsec outside
// 0..999999999, or a date outside the int64 ns range (about 1677-09-22 to 2262-04-11).
TimeStatus utcNsFromCalendar(int year, int month, int day, int hour, int minute, int second,
                             std::int64_t nsec, std::int64_t* utc_ns);

// UT1 (from UTC and DUT1 = UT1 - UTC, s) and TT, as ERFA computes them (eraUtcut1, eraUtctai, eraTaitt).
TimeStatus ut1AndTt(std::int64_t utc_ns, double dut1_s, TwoPartJd* ut1, TwoPartJd* tt);

// Local apparent sidereal time (rad, [0, 2 pi)): eraGst06a (IAU 2006/2000A) + longitude (east +).
TimeStatus localApparentSiderealTime(std::int64_t utc_ns, double dut1_s, double lon_rad,
                                     double* last_rad);

// Hour angle (+West) / declination <-> azimuth (N through E, [0, 2 pi)) / elevation: eraHd2ae, eraAe2hd.
void hd2ae(double ha_rad, double dec_rad, double lat_rad, double* az_rad, double* el_rad);
void ae2hd(double az_rad, double el_rad, double lat_rad, double* ha_rad, double* dec_rad);
// Parallactic angle (rad, (-pi, pi]): eraHd2pa, positive west of the meridian.
double parallacticAngle(double ha_rad, double dec_rad, double lat_rad);
// skypol = ObsPol - PA, wrapped to (-pi, pi]; ObsPol = Az + hexpol (docs/geometry.md).
double skypol(double obspol_rad, double pa_rad);
inline double obsPol(double az_rad, double hexpol_rad) { return az_rad + hexpol_rad; }
// The hexpol that holds a given skypol at (Az, PA), wrapped to (-pi, pi] (Star-track, skypol = const).
double hexpolForSkypol(double skypol_rad, double az_rad, double pa_rad);

// A catalogue star: ICRS at epoch J2000.0 (ERFA's eraAtco13 convention). pmra_masyr is
// mu_alpha* = dRA/dt * cos(dec), as catalogues give it; ERFA wants dRA/dt (see raRateFromPmra).
struct Star {
    double ra_rad;
    double dec_rad;
    double pmra_masyr = 0.0;    // mu_alpha* (includes cos dec), mas/yr
    double pmdec_masyr = 0.0;   // mas/yr
    double parallax_mas = 0.0;  // mas
    double rv_kms = 0.0;        // radial velocity, km/s, positive receding
};

// dRA/dt (rad/yr, ERFA's pr) = mu_alpha* / cos(dec) * (mas -> rad). At |cos dec| < 1e-12 (the pole,
// where RA is undefined) it returns 0.
double raRateFromPmra(double pmra_masyr, double dec_rad);

// Observed place without refraction (pressure 0; corrections/ owns refraction).
struct Observed {
    double az_rad;    // [0, 2 pi), N through E
    double el_rad;    // pi/2 - ERFA's zenith distance
    double ha_rad;    // (-pi, pi], +West
    double dec_rad;
    double ra_rad;    // CIO-based observed RA, [0, 2 pi)
    double pa_rad;    // eraHd2pa(ha, dec, lat)
    double eral_rad;  // local Earth rotation angle used for this tick (ERFA's astrom.eral)
};

// The slowly varying, site-independent inputs of eraApco13 at one TT instant, in two pieces of about
// 35 us each (so that a 5 ms tick need never run both): earthMotion() = eraEpv00 (the Earth's
// barycentric position and velocity, heliocentric position) and cipAndCio() = eraPnm06a (IAU 2006
// precession, IAU 2000A nutation) + eraBpn2xy + eraS06 (CIP X, Y and the CIO locator s).
struct EarthOrientation {
    TwoPartJd tt{0.0, 0.0};
    double pb[3] = {0, 0, 0};  // barycentric position, au (BCRS)
    double vb[3] = {0, 0, 0};  // barycentric velocity, au/day
    double ph[3] = {0, 0, 0};  // heliocentric position, au
    double x = 0, y = 0, s = 0;  // CIP X, Y and CIO locator s, rad
};
void earthMotion(TwoPartJd tt, EarthOrientation* out);  // sets tt, pb, vb, ph
void cipAndCio(TwoPartJd tt, EarthOrientation* out);    // sets tt, x, y, s
// Linear in TT between a and b (b.tt after a.tt): a fraction outside [0, 1] extrapolates. Over a
// 60 s interval the error is below 1e-8 arcsec in X, Y, s and 1e-12 of the aberration (docs/sky.md).
EarthOrientation interpolate(const EarthOrientation& a, const EarthOrientation& b, TwoPartJd tt);

// The apparent place split ERFA's way. update() (1 Hz, about 80 us) runs eraApco13 (polar motion 0
// unless given, phpa = 0: no refraction) and keeps the eraASTROM; observe() (every tick, about 0.6 us)
// advances the Earth rotation angle to the tick's UT1 with eraAper13 on a copy, then eraAtciq +
// eraAtioq. Better than 1 mas within a few seconds of the last update(); observe() before any
// successful update() returns false. No heap, no I/O.
// assemble() is update() with the slow part given (about 2 us): the same ERFA calls as eraApco13
// after its eraEpv00 / eraPnm06a / eraS06 (eraEra00, eraSp00, eraRefco, eraApco), so update() ==
// assemble(earthMotion + cipAndCio at the same TT) bit for bit. The new state replaces the old one
// only when complete: an error leaves the previous one in use.
class ApparentPlace {
public:
    TimeStatus update(std::int64_t utc_ns, double dut1_s, const Site& site, double xp_rad = 0.0,
                      double yp_rad = 0.0);
    TimeStatus assemble(std::int64_t utc_ns, double dut1_s, const Site& site, const EarthOrientation& slow,
                        double xp_rad = 0.0, double yp_rad = 0.0);
    // ICRS catalogue star -> observed (Az, El, HA, Dec, RA, PA) at utc_ns.
    bool observe(const Star& star, std::int64_t utc_ns, Observed* out) const;
    // Apparent (CIRS, i.e. geocentric apparent in the CIO system) RA/Dec -> observed: skips eraAtciq.
    bool observeCirs(double ri_rad, double di_rad, std::int64_t utc_ns, Observed* out) const;

    bool valid() const { return m_valid; }
    std::int64_t updateUtcNs() const { return m_utc_ns; }
    const eraASTROM& astrom() const { return m_astrom; }  // as of update() (ERA not advanced)
    // UT1 for a tick: the UT1 of update() plus the elapsed time (SI seconds = UT1 seconds to 1e-8).
    TwoPartJd ut1At(std::int64_t utc_ns) const;

private:
    void finish(double aob, double zob, double hob, double dob, double rob, double eral,
                Observed* out) const;

    eraASTROM m_astrom{};
    TwoPartJd m_ut1{0.0, 0.0};
    std::int64_t m_utc_ns = 0;
    double m_lat_rad = 0.0;
    double m_diurab = 0.0;  // diurnal aberration for CIRS targets (eraApio13's)
    bool m_valid = false;
};

// One-shot: update() + observe() at the same instant (what hextool sky prints).
TimeStatus observeStar(const Star& star, std::int64_t utc_ns, double dut1_s, const Site& site,
                       Observed* out);

}  // namespace kin
