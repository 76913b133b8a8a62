#include "firmware/track.hpp"

#include <cmath>

namespace fw {

double parallacticAngleAzEl(double az, double el, double lat) {
    double ha = 0, dec = 0;
    kin::ae2hd(az, el, lat, &ha, &dec);
    return kin::parallacticAngle(ha, dec, lat);
}

bool Tracker::place(const TrackTarget& t, std::int64_t utc_ns, TargetPlace& out) const {
    double az = 0, el = 0, pa = 0;
    switch (t.kind) {
        case TargetKind::RaDec: {
            kin::Observed o;
            if (!m_ap.observe(t.star, utc_ns, &o)) return false;
            az = o.az_rad;
            el = o.el_rad;
            pa = o.pa_rad;
            break;
        }
        case TargetKind::HaDec:
            kin::hd2ae(t.ha, t.dec, m_site.lat_rad, &az, &el);
            pa = kin::parallacticAngle(t.ha, t.dec, m_site.lat_rad);
            break;
        case TargetKind::AzEl:
            az = t.az;
            el = t.el;
            pa = parallacticAngleAzEl(az, el, m_site.lat_rad);
            break;
    }
    out.angles.az = az;
    out.angles.el = el;
    out.pa = pa;
    if (t.pol == PolMode::SkypolConst) {
        out.angles.hexpol = kin::hexpolForSkypol(t.pol_value, az, pa);
        out.skypol = t.pol_value;
    } else {
        out.angles.hexpol = t.pol_value;
        out.skypol = kin::skypol(kin::obsPol(az, t.pol_value), pa);
    }
    return true;
}

namespace {
constexpr double kEarthRate = 7.2921150e-5;  // rad/s: no sidereal motion on the sky is faster in El
}

double Tracker::timeToLimit(const TrackTarget& t, std::int64_t utc_ns, double el_min, double hexpol_max,
                            double dhexpol, double horizon_s) const {
    if (t.kind != TargetKind::RaDec && t.pol == PolMode::HexpolConst) return -1;  // fixed: never changes
    const bool hp = t.pol == PolMode::SkypolConst;
    // Margin to the nearest limit (rad, negative beyond) and its rate bound.
    auto margin = [&](double ts, double& m, double& rate) -> bool {
        TargetPlace p;
        if (!place(t, utc_ns + static_cast<std::int64_t>(ts * 1e9), p)) return false;
        m = p.angles.el - el_min;
        rate = kEarthRate;
        if (hp) {
            TargetPlace q;
            if (!place(t, utc_ns + static_cast<std::int64_t>((ts + 1.0) * 1e9), q)) return false;
            const double mh = hexpol_max - std::fabs(p.angles.hexpol + dhexpol);
            const double rh = 2 * std::fabs(kin::wrapPi(q.angles.hexpol - p.angles.hexpol)) + kEarthRate;
            if (mh / rh < m / rate) {
                m = mh;
                rate = rh;
            }
        }
        return true;
    };
    double m = 0, rate = 1;
    if (!margin(0, m, rate)) return -1;
    if (m < 0) return 0;
    double ts = 0;
    for (int k = 0; k < 2000 && ts < horizon_s; ++k) {  // bounded: steps >= 1 s within the horizon
        double step = m / rate;
        if (step < 1) step = 1;
        if (step > 600) step = 600;
        double t1 = ts + step;
        if (t1 > horizon_s) t1 = horizon_s;
        double m1 = 0, r1 = 1;
        if (!margin(t1, m1, r1)) return -1;
        if (m1 < 0) {
            double lo = ts, hi = t1;  // margin(lo) >= 0 > margin(hi)
            for (int b = 0; b < 40 && hi - lo > 0.01; ++b) {
                const double mid = 0.5 * (lo + hi);
                double mm = 0, rr = 1;
                if (!margin(mid, mm, rr)) return -1;
                if (mm < 0) hi = mid;
                else lo = mid;
            }
            return hi;
        }
        ts = t1;
        m = m1;
        rate = r1;
    }
    return -1;
}

}  // namespace fw
