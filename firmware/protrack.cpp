#include "firmware/protrack.hpp"

#include <cmath>

namespace fw {

void ProtrackStack::clear() {
    m_head = 0;
    m_size = 0;
    m_frozen = 0;
}

bool ProtrackStack::push(const ProtrackPoint& p) {
    if (m_size == kCapacity) return false;
    ProtrackPoint q = p;
    if (m_size > 0) q.az = back().az + kin::wrapPi(p.az - back().az);
    m_p[idx(m_size)] = q;
    ++m_size;
    return true;
}

void ProtrackStack::rawSlope(int k, double m[3]) const {
    m[0] = m[1] = m[2] = 0;
    if (k <= 0 || k >= m_size - 1) return;  // first and last: at rest
    const ProtrackPoint& a = point(k - 1);
    const ProtrackPoint& b = point(k);
    const ProtrackPoint& c = point(k + 1);
    const double h0 = (b.utc_ns - a.utc_ns) * 1e-9, h1 = (c.utc_ns - b.utc_ns) * 1e-9;
    const double pa[3] = {a.az, a.el, a.hexpol}, pb[3] = {b.az, b.el, b.hexpol}, pc[3] = {c.az, c.el, c.hexpol};
    for (int i = 0; i < 3; ++i) {
        const double d0 = (pb[i] - pa[i]) / h0, d1 = (pc[i] - pb[i]) / h1;
        m[i] = (d0 * h1 + d1 * h0) / (h0 + h1);  // three-point derivative: exact for a parabola
    }
}

void ProtrackStack::slope(int k, double m[3]) const {
    if (k < m_frozen) {
        const auto& s = m_slope[idx(k)];
        m[0] = s[0];
        m[1] = s[1];
        m[2] = s[2];
        return;
    }
    rawSlope(k, m);
}

ProtrackStack::Where ProtrackStack::eval(std::int64_t utc_ns, kin::MountAngles& out, double rates[3]) const {
    rates[0] = rates[1] = rates[2] = 0;
    if (m_size == 0) return Where::Empty;
    if (utc_ns <= point(0).utc_ns || m_size == 1) {
        const ProtrackPoint& p = point(0);
        out = kin::MountAngles{kin::wrap2pi(p.az), p.el, p.hexpol};
        return utc_ns <= p.utc_ns ? Where::Before : Where::After;
    }
    if (utc_ns >= back().utc_ns) {
        const ProtrackPoint& p = back();
        out = kin::MountAngles{kin::wrap2pi(p.az), p.el, p.hexpol};
        return Where::After;
    }
    int k = 0;
    while (k < m_size - 2 && point(k + 1).utc_ns <= utc_ns) ++k;  // bounded by the size
    const ProtrackPoint& a = point(k);
    const ProtrackPoint& b = point(k + 1);
    const double h = (b.utc_ns - a.utc_ns) * 1e-9;
    const double u = (utc_ns - a.utc_ns) * 1e-9 / h;
    double m0[3], m1[3];
    slope(k, m0);
    slope(k + 1, m1);
    const double u2 = u * u, u3 = u2 * u;
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
    const double p0[3] = {a.az, a.el, a.hexpol}, p1[3] = {b.az, b.el, b.hexpol};
    double r[3];
    for (int i = 0; i < 3; ++i) {
        r[i] = h00 * p0[i] + h10 * h * m0[i] + h01 * p1[i] + h11 * h * m1[i];
        rates[i] = (d00 * p0[i] + d10 * h * m0[i] + d01 * p1[i] + d11 * h * m1[i]) / h;
    }
    out = kin::MountAngles{kin::wrap2pi(r[0]), r[1], r[2]};
    return Where::Inside;
}

void ProtrackStack::consume(std::int64_t utc_ns) {
    if (m_size == 0) return;
    // Interval k holding utc_ns (k = -1 before the first point).
    int k = -1;
    while (k < m_size - 1 && point(k + 1).utc_ns <= utc_ns) ++k;
    // Freeze the slopes of the interval in use and, when its end is near (50 ms), of the next one.
    int upto = k + 2;  // points [0, upto) frozen
    if (k + 1 < m_size && point(k + 1).utc_ns - utc_ns <= 50000000) upto = k + 3;
    if (upto > m_size) upto = m_size;
    for (int j = m_frozen; j < upto; ++j) {
        double m[3];
        rawSlope(j, m);
        m_slope[idx(j)] = {m[0], m[1], m[2]};
    }
    if (upto > m_frozen) m_frozen = upto;
    // Drop points before the interval in use (its start and slope stay).
    while (k > 0 && m_size > 2) {
        m_head = (m_head + 1) % kCapacity;
        --m_size;
        --k;
        if (m_frozen > 0) --m_frozen;
    }
}

}  // namespace fw
