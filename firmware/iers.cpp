#include "firmware/iers.hpp"

#include <erfa.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "kinematics/types.hpp"
#include "textio/text_check.hpp"
#include "textio/number.hpp"

namespace fw {

namespace {

constexpr std::int32_t kUnixEpochMjd = 40587;
constexpr std::int64_t kNsPerDay = 86'400'000'000'000;

// TAI-UTC (s) at MJD mjd + frac from ERFA's leap-second table; 0 for dates ERFA refuses.
double taiMinusUtc(std::int32_t mjd, double frac) {
    int y = 0, m = 0, d = 0;
    double f = 0;
    if (eraJd2cal(2400000.5, static_cast<double>(mjd), &y, &m, &d, &f) != 0) return 0;
    double dat = 0;
    if (eraDat(y, m, d, frac, &dat) < 0) return 0;  // 1: a date past ERFA's table, still its best value
    return dat;
}

// The fixed-column field [c0, c1] (1-based, inclusive) of a line of n bytes, blanks trimmed.
struct Field {
    const char* p = nullptr;
    std::size_t n = 0;
};
Field field(const char* line, std::size_t n, std::size_t c0, std::size_t c1) {
    Field f;
    if (n < c0) return f;
    std::size_t a = c0 - 1, b = c1 < n ? c1 : n;  // [a, b)
    while (a < b && line[a] == ' ') ++a;
    while (b > a && line[b - 1] == ' ') --b;
    f.p = line + a;
    f.n = b - a;
    return f;
}

// A Fortran F field: [sign] digits [. digits], at least one digit; false otherwise.
bool number(const Field& f, double& v) {
    if (f.n == 0 || f.n > 31) return false;
    char buf[32];
    std::memcpy(buf, f.p, f.n);
    buf[f.n] = '\0';
    std::size_t i = (buf[0] == '-' || buf[0] == '+') ? 1 : 0;
    int digits = 0, dots = 0;
    for (std::size_t k = i; k < f.n; ++k) {
        if (buf[k] >= '0' && buf[k] <= '9') ++digits;
        else if (buf[k] == '.' && dots == 0) ++dots;
        else return false;
    }
    if (digits == 0) return false;
    return textio::parseDouble(buf, f.n, v);
}

bool integer(const Field& f, int& v) {
    double d = 0;
    if (!number(f, d) || d != std::floor(d) || std::fabs(d) > 1e6) return false;
    v = static_cast<int>(d);
    return true;
}

bool blankAfter(const char* line, std::size_t n, std::size_t col) {
    for (std::size_t k = col; k < n; ++k)
        if (line[k] != ' ' && line[k] != '\t' && line[k] != '\r') return false;
    return true;
}

}  // namespace

const char* eopStateName(EopState s) {
    switch (s) {
        case EopState::None: return "none";
        case EopState::Observed: return "observed";
        case EopState::Predicted: return "predicted";
        case EopState::Stale: return "stale";
        case EopState::Before: return "before";
    }
    return "none";
}

EopValues eopAt(const EopRow* rows, std::size_t n, std::int64_t utc_ns) {
    EopValues v;
    if (n == 0) return v;
    std::int64_t days = utc_ns / kNsPerDay, rem = utc_ns % kNsPerDay;
    if (rem < 0) {
        rem += kNsPerDay;
        --days;
    }
    const std::int32_t mjd = static_cast<std::int32_t>(days) + kUnixEpochMjd;
    const double frac = static_cast<double>(rem) / static_cast<double>(kNsPerDay);
    const double dat = taiMinusUtc(mjd, frac);
    const EopRow* a = nullptr;
    const EopRow* b = nullptr;
    double w = 0;
    if (mjd < rows[0].mjd) {
        a = b = &rows[0];
        v.state = EopState::Before;
    } else if (mjd >= rows[n - 1].mjd) {
        a = b = &rows[n - 1];
        // The last day itself is covered until its end only with a following row: past it, stale.
        v.state = (mjd == rows[n - 1].mjd && frac == 0) ? (a->predicted ? EopState::Predicted : EopState::Observed)
                                                         : EopState::Stale;
    } else {
        const std::size_t k = static_cast<std::size_t>(mjd - rows[0].mjd);
        a = &rows[k];
        b = &rows[k + 1];
        w = frac;
        v.state = (a->predicted || (w > 0 && b->predicted)) ? EopState::Predicted : EopState::Observed;
    }
    v.dut1_s = a->ut1_tai_s + w * (b->ut1_tai_s - a->ut1_tai_s) + dat;
    v.xp_rad = a->xp_rad + w * (b->xp_rad - a->xp_rad);
    v.yp_rad = a->yp_rad + w * (b->yp_rad - a->yp_rad);
    return v;
}

void EopTable::begin() {
    m_n = m_start = m_total = 0;
    m_last_observed = m_prev_mjd = 0;
    m_skipped_after = false;
}

bool EopTable::fail(int lineno, const char* file, const char* why, char* err) {
    std::snprintf(err, kErrorBytes, "%s:%d: %s", file, lineno, why);
    begin();
    return false;
}

bool EopTable::line(const char* line, std::size_t n, int lineno, const char* file, char* err) {
    while (n > 0 && (line[n - 1] == '\r' || line[n - 1] == ' ')) --n;
    if (n == 0) return true;
    char why[200];
    int yy = 0, mm = 0, dd = 0;
    double mjd_f = 0;
    if (n < 15 || !integer(field(line, n, 1, 2), yy) || !integer(field(line, n, 3, 4), mm) ||
        !integer(field(line, n, 5, 6), dd) || !number(field(line, n, 8, 15), mjd_f))
        return fail(lineno, file, "not a finals2000A line (columns 1-6 year month day, 8-15 MJD)", err);
    if (mjd_f != std::floor(mjd_f) || mjd_f < 41000 || mjd_f > 100000)
        return fail(lineno, file, "MJD in columns 8-15 is not a whole day between 41000 and 100000", err);
    const std::int32_t mjd = static_cast<std::int32_t>(mjd_f);
    const int year = yy + (mjd <= 51543 ? 1900 : 2000);
    double j0 = 0, jm = 0;
    if (eraCal2jd(year, mm, dd, &j0, &jm) != 0 || static_cast<std::int32_t>(jm) != mjd) {
        std::snprintf(why, sizeof why, "date %02d-%02d-%02d is not MJD %ld", yy, mm, dd, static_cast<long>(mjd));
        return fail(lineno, file, why, err);
    }
    if (blankAfter(line, n, 15)) {  // a day the file has no values for yet
        m_skipped_after = m_skipped_after || m_total > 0;
        return true;
    }
    double xp = 0, yp = 0, dut1 = 0;
    const Field fpm = field(line, n, 17, 17), fut = field(line, n, 58, 58);
    if (n < 68 || fpm.n != 1 || (fpm.p[0] != 'I' && fpm.p[0] != 'P') || fut.n != 1 || (fut.p[0] != 'I' && fut.p[0] != 'P'))
        return fail(lineno, file, "flags in columns 17 and 58 must be I or P, with values up to column 68", err);
    if (!number(field(line, n, 19, 27), xp) || !number(field(line, n, 38, 46), yp))
        return fail(lineno, file, "polar motion x (columns 19-27) or y (38-46) is not a number", err);
    if (!number(field(line, n, 59, 68), dut1)) return fail(lineno, file, "UT1-UTC (columns 59-68) is not a number", err);
    if (std::fabs(xp) > 2 || std::fabs(yp) > 2) return fail(lineno, file, "polar motion beyond 2 arcsec", err);
    if (std::fabs(dut1) > 0.9) return fail(lineno, file, "|UT1-UTC| over 0.9 s", err);
    if (m_total > 0 && mjd != m_prev_mjd + 1) {
        std::snprintf(why, sizeof why, "MJD %ld does not follow %ld (one line a day)%s", static_cast<long>(mjd), static_cast<long>(m_prev_mjd),
                      m_skipped_after ? ", after lines without values" : "");
        return fail(lineno, file, why, err);
    }
    // The ring keeps the newest kMaxRows days.
    EopRow* rp = nullptr;
    if (m_n < kMaxRows) {
        rp = &m_rows[m_n++];  // filling: m_start is 0
    } else {
        rp = &m_rows[m_start];  // full: the oldest goes
        m_start = (m_start + 1) % kMaxRows;
    }
    EopRow& r = *rp;
    r.mjd = mjd;
    r.ut1_tai_s = dut1 - taiMinusUtc(mjd, 0.0);
    r.xp_rad = xp * kin::kArcsec;
    r.yp_rad = yp * kin::kArcsec;
    r.predicted = fut.p[0] == 'P';
    if (!r.predicted) m_last_observed = mjd;
    m_prev_mjd = mjd;
    ++m_total;
    return true;
}

bool EopTable::finish(int last_line, const char* file, char* err) {
    if (m_total == 0) return fail(last_line > 0 ? last_line : 1, file, "no day with values", err);
    if (m_start != 0) {  // the ring in day order
        std::rotate(m_rows, m_rows + m_start, m_rows + kMaxRows);
        m_start = 0;
    }
    return true;
}

bool EopTable::parse(const char* text, std::size_t size, const char* file, char* err) {
    begin();
    textio::TextError te;
    if (!textio::checkText(text, size, kMaxBytes, kMaxLine, te)) return fail(te.line, file, te.reason, err);
    textio::LineCursor cur(text, size);
    const char* l = nullptr;
    std::size_t n = 0;
    while (cur.next(l, n))
        if (!line(l, n, cur.line(), file, err)) return false;
    return finish(cur.line(), file, err);
}

EopWindow eopWindow(const EopTable& t, std::int64_t utc_ns) {
    EopWindow w;
    w.first_mjd = t.firstMjd();
    w.last_mjd = t.lastMjd();
    w.last_observed_mjd = t.lastObservedMjd();
    if (t.size() == 0) return w;
    std::int64_t days = utc_ns / kNsPerDay;
    if (utc_ns % kNsPerDay < 0) --days;
    const std::int64_t mjd = days + kUnixEpochMjd;
    std::int64_t k0 = mjd - 1 - t.firstMjd();
    const std::int64_t last = static_cast<std::int64_t>(t.size()) - 1;
    if (k0 > last) k0 = last;
    if (k0 < 0) k0 = 0;
    for (std::int64_t k = k0; k <= last && w.n < EopWindow::kRows; ++k) w.rows[w.n++] = t.rows()[k];
    return w;
}

void EopFeed::publish(const EopWindow& w) {
    const std::uint32_t s = m_seq.load(std::memory_order_relaxed);
    m_seq.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    m_w = w;
    m_seq.store(s + 2, std::memory_order_release);
}

bool EopFeed::read(EopWindow& out) {
    for (int attempt = 0; attempt < 4; ++attempt) {
        const std::uint32_t s0 = m_seq.load(std::memory_order_acquire);
        if (s0 == m_read_seq) return false;  // nothing new
        if (s0 & 1u) continue;               // being written
        out = m_w;
        std::atomic_thread_fence(std::memory_order_acquire);
        if (m_seq.load(std::memory_order_relaxed) == s0) {
            m_read_seq = s0;
            return true;
        }
    }
    return false;
}

}  // namespace fw
