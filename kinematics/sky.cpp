// Sky coordinates over ERFA: see sky.hpp. Every astronomical computation is ERFA's; this file only
// converts time, picks ERFA's parameters (no refraction) and wraps angles into our ranges.
#include "kinematics/sky.hpp"

#include <cmath>

namespace kin {
namespace {

constexpr double kMasToRad = kArcsec / 1000.0;
// Ambient parameters for eraApco13: pressure 0 switches refraction off (refa = refb = 0); the other
// three are then unused, wavelength > 100 um just keeps eraRefco on its radio branch.
constexpr double kPressureHpa = 0.0;
constexpr double kTempC = 0.0;
constexpr double kRelHumidity = 0.0;
constexpr double kWavelengthUm = 1.0e6;

TimeStatus fromErfa(int j) {
    if (j < 0) return TimeStatus::BadDate;
    return j > 0 ? TimeStatus::Dubious : TimeStatus::Ok;
}
TimeStatus worse(TimeStatus a, TimeStatus b) {
    if (a == TimeStatus::BadDate || b == TimeStatus::BadDate) return TimeStatus::BadDate;
    if (a == TimeStatus::Dubious || b == TimeStatus::Dubious) return TimeStatus::Dubious;
    return TimeStatus::Ok;
}

}  // namespace

TimeStatus utcNsFromCalendar(int year, int month, int day, int hour, int minute, int second,
                             std::int64_t nsec, std::int64_t* utc_ns) {
    if (second == 60 || nsec < 0 || nsec >= kNsPerSecond) return TimeStatus::BadDate;
    // eraDtf2d validates the calendar date (eraCal2jd) and the time of day; its JD is not used
    // because the ns are computed exactly from the integer MJD below.
    double d1 = 0.0, d2 = 0.0;
    const int jt = eraDtf2d("UTC", year, month, day, hour, minute, static_cast<double>(second), &d1, &d2);
    if (jt < 0) return TimeStatus::BadDate;
    double mjd0 = 0.0, mjd = 0.0;
    if (eraCal2jd(year, month, day, &mjd0, &mjd) < 0) return TimeStatus::BadDate;
    const double days_d = mjd - 40587.0;  // MJD of 1970-01-01 is 40587
    // int64 ns holds +-106751 days around 1970; stay one day inside so the time of day cannot overflow.
    if (!(days_d > -106750.0 && days_d < 106750.0)) return TimeStatus::BadDate;
    const auto days = static_cast<std::int64_t>(days_d);
    *utc_ns = days * kNsPerDay +
              (static_cast<std::int64_t>(hour) * 3600 + minute * 60 + second) * kNsPerSecond + nsec;
    return fromErfa(jt);
}

TimeStatus ut1AndTt(std::int64_t utc_ns, double dut1_s, TwoPartJd* ut1, TwoPartJd* tt) {
    const TwoPartJd utc = utcNsToJd(utc_ns);
    const int j1 = eraUtcut1(utc.jd1, utc.jd2, dut1_s, &ut1->jd1, &ut1->jd2);
    if (j1 < 0) return TimeStatus::BadDate;
    double tai1 = 0.0, tai2 = 0.0;
    const int j2 = eraUtctai(utc.jd1, utc.jd2, &tai1, &tai2);
    if (j2 < 0) return TimeStatus::BadDate;
    if (eraTaitt(tai1, tai2, &tt->jd1, &tt->jd2) < 0) return TimeStatus::BadDate;
    return worse(fromErfa(j1), fromErfa(j2));
}

TimeStatus localApparentSiderealTime(std::int64_t utc_ns, double dut1_s, double lon_rad,
                                     double* last_rad) {
    TwoPartJd ut1{}, tt{};
    const TimeStatus s = ut1AndTt(utc_ns, dut1_s, &ut1, &tt);
    if (s == TimeStatus::BadDate) return s;
    *last_rad = eraAnp(eraGst06a(ut1.jd1, ut1.jd2, tt.jd1, tt.jd2) + lon_rad);
    return s;
}

void hd2ae(double ha_rad, double dec_rad, double lat_rad, double* az_rad, double* el_rad) {
    eraHd2ae(ha_rad, dec_rad, lat_rad, az_rad, el_rad);
}

void ae2hd(double az_rad, double el_rad, double lat_rad, double* ha_rad, double* dec_rad) {
    eraAe2hd(az_rad, el_rad, lat_rad, ha_rad, dec_rad);
    *ha_rad = wrapPi(*ha_rad);
}

double parallacticAngle(double ha_rad, double dec_rad, double lat_rad) {
    return eraHd2pa(ha_rad, dec_rad, lat_rad);
}

double skypol(double obspol_rad, double pa_rad) { return wrapPi(obspol_rad - pa_rad); }

double hexpolForSkypol(double skypol_rad, double az_rad, double pa_rad) {
    return wrapPi(skypol_rad + pa_rad - az_rad);
}

double raRateFromPmra(double pmra_masyr, double dec_rad) {
    const double c = std::cos(dec_rad);
    if (std::fabs(c) < 1e-12) return 0.0;
    return pmra_masyr * kMasToRad / c;
}

void earthMotion(TwoPartJd tt, EarthOrientation* out) {
    double pvh[2][3], pvb[2][3];
    (void)eraEpv00(tt.jd1, tt.jd2, pvh, pvb);  // status 1: outside 1900-2100, results still computed
    out->tt = tt;
    for (int i = 0; i < 3; ++i) {
        out->pb[i] = pvb[0][i];
        out->vb[i] = pvb[1][i];
        out->ph[i] = pvh[0][i];
    }
}

void cipAndCio(TwoPartJd tt, EarthOrientation* out) {
    double r[3][3];
    eraPnm06a(tt.jd1, tt.jd2, r);
    double x = 0.0, y = 0.0;
    eraBpn2xy(r, &x, &y);
    out->tt = tt;
    out->x = x;
    out->y = y;
    out->s = eraS06(tt.jd1, tt.jd2, x, y);
}

EarthOrientation interpolate(const EarthOrientation& a, const EarthOrientation& b, TwoPartJd tt) {
    const double span = (b.tt.jd1 - a.tt.jd1) + (b.tt.jd2 - a.tt.jd2);
    const double f = span != 0.0 ? ((tt.jd1 - a.tt.jd1) + (tt.jd2 - a.tt.jd2)) / span : 0.0;
    auto lin = [f](double p, double q) { return p + f * (q - p); };
    EarthOrientation e;
    e.tt = tt;
    for (int i = 0; i < 3; ++i) {
        e.pb[i] = lin(a.pb[i], b.pb[i]);
        e.vb[i] = lin(a.vb[i], b.vb[i]);
        e.ph[i] = lin(a.ph[i], b.ph[i]);
    }
    e.x = lin(a.x, b.x);
    e.y = lin(a.y, b.y);
    e.s = lin(a.s, b.s);
    return e;
}

TimeStatus ApparentPlace::update(std::int64_t utc_ns, double dut1_s, const Site& site, double xp_rad,
                                 double yp_rad) {
    TwoPartJd ut1{}, tt{};
    if (ut1AndTt(utc_ns, dut1_s, &ut1, &tt) == TimeStatus::BadDate) return TimeStatus::BadDate;
    EarthOrientation slow;
    earthMotion(tt, &slow);
    cipAndCio(tt, &slow);
    return assemble(utc_ns, dut1_s, site, slow, xp_rad, yp_rad);
}

TimeStatus ApparentPlace::assemble(std::int64_t utc_ns, double dut1_s, const Site& site,
                                   const EarthOrientation& slow, double xp_rad, double yp_rad) {
    // eraApco13 after its slow part: the same calls with the same arguments.
    TwoPartJd ut1{}, tt{};
    const TimeStatus st = ut1AndTt(utc_ns, dut1_s, &ut1, &tt);
    if (st == TimeStatus::BadDate) return st;  // the previous astrom stays in use
    const double theta = eraEra00(ut1.jd1, ut1.jd2);
    const double sp = eraSp00(tt.jd1, tt.jd2);
    double refa = 0.0, refb = 0.0;
    eraRefco(kPressureHpa, kTempC, kRelHumidity, kWavelengthUm, &refa, &refb);
    double pvb[2][3], ph[3];
    for (int i = 0; i < 3; ++i) {
        pvb[0][i] = slow.pb[i];
        pvb[1][i] = slow.vb[i];
        ph[i] = slow.ph[i];
    }
    eraASTROM astrom{};
    eraApco(tt.jd1, tt.jd2, pvb, ph, slow.x, slow.y, slow.s, theta, site.lon_rad, site.lat_rad, site.height_m,
            xp_rad, yp_rad, sp, refa, refb, &astrom);
    // eraApco folds diurnal aberration into the observer velocity (diurab = 0); a CIRS target needs
    // it in eraAtioq, so take ERFA's value from eraApio (what eraApio13 computes).
    eraASTROM cirs{};
    eraApio(sp, theta, site.lon_rad, site.lat_rad, site.height_m, xp_rad, yp_rad, refa, refb, &cirs);
    m_diurab = cirs.diurab;
    m_astrom = astrom;
    m_ut1 = ut1;
    m_utc_ns = utc_ns;
    m_lat_rad = site.lat_rad;
    m_valid = true;
    return st;
}

TwoPartJd ApparentPlace::ut1At(std::int64_t utc_ns) const {
    const double dt_days = static_cast<double>(utc_ns - m_utc_ns) / static_cast<double>(kNsPerDay);
    return TwoPartJd{m_ut1.jd1, m_ut1.jd2 + dt_days};
}

void ApparentPlace::finish(double aob, double zob, double hob, double dob, double rob, double eral,
                           Observed* out) const {
    out->az_rad = wrap2pi(aob);
    out->el_rad = kPi / 2 - zob;
    out->ha_rad = wrapPi(hob);
    out->dec_rad = dob;
    out->ra_rad = wrap2pi(rob);
    out->pa_rad = eraHd2pa(hob, dob, m_lat_rad);
    out->eral_rad = eral;
}

bool ApparentPlace::observe(const Star& star, std::int64_t utc_ns, Observed* out) const {
    if (!m_valid) return false;
    // A copy, so observe() stays const and the 1 Hz state is never half-advanced.
    eraASTROM a = m_astrom;
    const TwoPartJd ut1 = ut1At(utc_ns);
    eraAper13(ut1.jd1, ut1.jd2, &a);
    double ri = 0.0, di = 0.0;
    eraAtciq(star.ra_rad, star.dec_rad, raRateFromPmra(star.pmra_masyr, star.dec_rad),
             star.pmdec_masyr * kMasToRad, star.parallax_mas / 1000.0, star.rv_kms, &a, &ri, &di);
    double aob = 0.0, zob = 0.0, hob = 0.0, dob = 0.0, rob = 0.0;
    eraAtioq(ri, di, &a, &aob, &zob, &hob, &dob, &rob);
    finish(aob, zob, hob, dob, rob, a.eral, out);
    return true;
}

bool ApparentPlace::observeCirs(double ri_rad, double di_rad, std::int64_t utc_ns, Observed* out) const {
    if (!m_valid) return false;
    eraASTROM a = m_astrom;
    a.diurab = m_diurab;
    const TwoPartJd ut1 = ut1At(utc_ns);
    eraAper13(ut1.jd1, ut1.jd2, &a);
    double aob = 0.0, zob = 0.0, hob = 0.0, dob = 0.0, rob = 0.0;
    eraAtioq(ri_rad, di_rad, &a, &aob, &zob, &hob, &dob, &rob);
    finish(aob, zob, hob, dob, rob, a.eral, out);
    return true;
}

TimeStatus observeStar(const Star& star, std::int64_t utc_ns, double dut1_s, const Site& site,
                       Observed* out) {
    ApparentPlace ap;
    const TimeStatus s = ap.update(utc_ns, dut1_s, site);
    if (s == TimeStatus::BadDate) return s;
    ap.observe(star, utc_ns, out);
    return s;
}

}  // namespace kin
