#include "firmware/track.hpp"

#include <cmath>

namespace fw {

double parallacticAngleAzEl(double az, double el, double lat) {
    double ha = 0, dec = 0;
    kin::ae2hd(az, el, lat, &ha, &dec);
    return kin::parallacticAngle(ha, dec, lat);
}

// Past the later epoch with the next one complete: move the window on.
void Tracker::moveWindow(std::int64_t utc_ns) {
    if (m_epochs == 2 && m_next_parts == 2 && utc_ns >= m_epoch_utc[1]) {
        m_epoch[0] = m_epoch[1];
        m_epoch_utc[0] = m_epoch_utc[1];
        m_epoch[1] = m_next;
        m_epoch_utc[1] = m_next_utc;
        m_next_utc += kSlowPeriodNs;
        m_next_parts = 0;
    }
}

kin::TimeStatus Tracker::update(std::int64_t utc_ns, bool defer_fresh) {
    moveWindow(utc_ns);
    kin::TwoPartJd ut1{}, tt{};
    if (kin::ut1AndTt(utc_ns, m_dut1, &ut1, &tt) == kin::TimeStatus::BadDate) return kin::TimeStatus::BadDate;
    // Interpolate within [epoch 0, epoch 1] and extrapolate at most one period beyond either end; one
    // epoch alone is held for at most one period either side (advance() normally completes the second
    // within a second or two; a sky time running backwards, a negative clock step being caught up,
    // docs/time.md, moves away from the epochs ahead); outside, start afresh.
    const std::int64_t lo = m_epoch_utc[0] - kSlowPeriodNs;
    const std::int64_t hi = m_epoch_utc[m_epochs == 2 ? 1 : 0] + kSlowPeriodNs;
    if (m_epochs == 0 || utc_ns < lo || utc_ns > hi) {
        if (defer_fresh) {  // the background job computes it; collect() takes it whole
            // It replaces a pending job (for the state this replaces). After a clock jump, until the
            // collect (restartPending()), the apparent place is assembled from the epochs held,
            // extrapolated to the new UTC: a slow part off by about 0.02 arcsec an hour.
            if (m_job != Job::Fresh) {
                m_job = Job::Fresh;
                m_job_done = false;
                m_job_utc = utc_ns;
                m_job_tt = tt;
            }
            if (m_epochs == 0) return kin::TimeStatus::Ok;  // nothing to assemble from: not ready()
        } else {
            m_job = Job::None;  // a pending job was for the state this replaces
            kin::earthMotion(tt, &m_epoch[0]);
            kin::cipAndCio(tt, &m_epoch[0]);
            m_epoch_utc[0] = utc_ns;
            m_epochs = 1;
            m_next_utc = utc_ns + kSlowPeriodNs;
            m_next_parts = 0;
            ++m_fresh_starts;
        }
    } else if (m_job == Job::Fresh) {
        m_job = Job::None;  // back inside the window: a restart pending is void
    }
    // With one epoch (the first second or two after a start) it is used as it is.
    const kin::EarthOrientation slow = m_epochs == 2 ? kin::interpolate(m_epoch[0], m_epoch[1], tt) : m_epoch[0];
    return m_ap.assemble(utc_ns, m_dut1, m_site, slow, m_xp, m_yp);
}

bool Tracker::advance() {
    if (m_epochs == 0 || m_next_parts == 2) return false;
    kin::TwoPartJd ut1{}, tt{};
    if (kin::ut1AndTt(m_next_utc, m_dut1, &ut1, &tt) == kin::TimeStatus::BadDate) return false;
    if (m_next_parts == 0) {
        kin::earthMotion(tt, &m_next);
        m_next_parts = 1;
        return true;
    }
    kin::cipAndCio(tt, &m_next);
    installNext(m_next);
    return true;
}

// The next epoch complete (both parts in e): what advance()'s second part leaves.
void Tracker::installNext(const kin::EarthOrientation& e) {
    m_next = e;
    m_next_parts = 2;
    if (m_epochs == 1) {  // the second epoch of a fresh start: the window is complete
        m_epoch[1] = m_next;
        m_epoch_utc[1] = m_next_utc;
        m_epochs = 2;
        m_next_utc += kSlowPeriodNs;
        m_next_parts = 0;
    }
}

bool Tracker::post() {
    if (m_job != Job::None || m_epochs == 0 || m_next_parts == 2) return false;
    kin::TwoPartJd ut1{}, tt{};
    if (kin::ut1AndTt(m_next_utc, m_dut1, &ut1, &tt) == kin::TimeStatus::BadDate) return false;
    m_job = Job::Next;
    m_job_done = false;
    m_job_utc = m_next_utc;
    m_job_tt = tt;
    m_job_out = m_next;  // a part already done (m_next_parts 1) is kept
    return true;
}

void Tracker::runBackground() {
    if (m_job == Job::None || m_job_done) return;
    if (m_job == Job::Fresh || m_next_parts == 0) kin::earthMotion(m_job_tt, &m_job_out);
    kin::cipAndCio(m_job_tt, &m_job_out);
    m_job_done = true;
}

void Tracker::collect(std::int64_t utc_ns) {
    if (m_job == Job::None) return;
    runBackground();  // no background context ran it: the tick does (same result)
    const Job job = m_job;
    m_job = Job::None;
    if (job == Job::Next) {
        if (m_job_utc == m_next_utc && m_next_parts < 2) installNext(m_job_out);
        // A sky time running fast (a clock step being caught up, docs/time.md) may be past the later
        // epoch already: the window moves on here too, so that the next post() is for the epoch after
        // (two epochs a second, 120 s of sky time, instead of one). At the normal rate it never is.
        moveWindow(utc_ns);
        return;
    }
    m_epoch[0] = m_job_out;
    m_epoch_utc[0] = m_job_utc;
    m_epochs = 1;
    m_next_utc = m_job_utc + kSlowPeriodNs;
    m_next_parts = 0;
    ++m_fresh_starts;
    // Within one period of the new epoch: assembles from it (about 2 us). Beyond (the sky time ran on
    // more than a period since the post) too, and a new fresh start is posted, never computed here.
    (void)update(utc_ns, true);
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
    LimitSearch s;
    s.start(t, utc_ns, el_min, hexpol_max, dhexpol, horizon_s);
    while (!s.run(*this, 1 << 30)) {
    }
    return s.result();
}

void LimitSearch::start(const TrackTarget& t, std::int64_t utc_ns, double el_min, double hexpol_max,
                        double dhexpol, double horizon_s) {
    m_t = t;
    m_utc = utc_ns;
    m_el_min = el_min;
    m_hexpol_max = hexpol_max;
    m_dhexpol = dhexpol;
    m_horizon = horizon_s;
    m_evals = 0;
    m_result = -1;
    m_stage = Stage::First;
    if (t.kind != TargetKind::RaDec && t.pol == PolMode::HexpolConst) finish(-1);  // fixed: never changes
}

// Margin to the nearest limit (rad, negative beyond) at ts seconds after the start, and its rate bound.
bool LimitSearch::margin(const Tracker& tr, double ts, double& m, double& rate) const {
    TargetPlace p;
    if (!tr.place(m_t, m_utc + static_cast<std::int64_t>(ts * 1e9), p)) return false;
    m = p.angles.el - m_el_min;
    rate = kEarthRate;
    if (m_t.pol == PolMode::SkypolConst) {
        TargetPlace q;
        if (!tr.place(m_t, m_utc + static_cast<std::int64_t>((ts + 1.0) * 1e9), q)) return false;
        const double mh = m_hexpol_max - std::fabs(p.angles.hexpol + m_dhexpol);
        const double rh = 2 * std::fabs(kin::wrapPi(q.angles.hexpol - p.angles.hexpol)) + kEarthRate;
        if (mh / rh < m / rate) {
            m = mh;
            rate = rh;
        }
    }
    return true;
}

bool LimitSearch::run(const Tracker& tr, int max_evals) {
    for (int n = 0; n < max_evals && busy(); ++n) {
        ++m_evals;
        switch (m_stage) {
            case Stage::First:
                if (!margin(tr, 0, m_m, m_rate)) finish(-1);
                else if (m_m < 0) finish(0);
                else {
                    m_ts = 0;
                    m_k = 0;
                    m_stage = Stage::Step;
                }
                break;
            case Stage::Step: {  // bounded: steps >= 1 s within the horizon
                if (!(m_k < 2000 && m_ts < m_horizon)) {
                    finish(-1);
                    break;
                }
                double step = m_m / m_rate;
                if (step < 1) step = 1;
                if (step > 600) step = 600;
                double t1 = m_ts + step;
                if (t1 > m_horizon) t1 = m_horizon;
                double m1 = 0, r1 = 1;
                if (!margin(tr, t1, m1, r1)) finish(-1);
                else if (m1 < 0) {
                    m_lo = m_ts;
                    m_hi = t1;
                    m_b = 0;
                    m_stage = Stage::Bisect;
                } else {
                    m_ts = t1;
                    m_m = m1;
                    m_rate = r1;
                    ++m_k;
                }
                break;
            }
            case Stage::Bisect: {
                if (!(m_b < 40 && m_hi - m_lo > 0.01)) {
                    finish(m_hi);
                    break;
                }
                const double mid = 0.5 * (m_lo + m_hi);
                double mm = 0, rr = 1;
                if (!margin(tr, mid, mm, rr)) finish(-1);
                else {
                    if (mm < 0) m_hi = mid;
                    else m_lo = mid;
                    ++m_b;
                }
                break;
            }
            case Stage::Idle:
            case Stage::Done: break;
        }
    }
    return m_stage == Stage::Done;
}

}  // namespace fw
