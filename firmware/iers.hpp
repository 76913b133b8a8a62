// Earth orientation from the IERS (docs/time.md): fw::EopTable parses the IERS Rapid Service's
// finals2000A format (fixed columns, one line per day: polar motion x, y and UT1-UTC of Bulletin A,
// each flagged observed (I) or predicted (P)) over a caller's checked text, with FILE:LINE errors;
// eopAt() interpolates DUT1 (through UT1-TAI, so a leap second in between is no jump) and xp, yp
// linearly for an instant. fw::EopFeed hands a few rows around today from the thread that reads the
// file to the loop, whole (a sequence lock, bounded retries). Leap seconds come from ERFA (eraDat).
// No heap. A table keeps the file's last kMaxRows days (every line is checked).
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace fw {

// One day of the file, at 0 h UTC.
struct EopRow {
    std::int32_t mjd = 0;
    double ut1_tai_s = 0;  // UT1-UTC minus TAI-UTC of that day (continuous across leap seconds)
    double xp_rad = 0, yp_rad = 0;
    bool predicted = false;  // UT1-UTC flag P
};

// What the values for an instant rest on. Warnings: Stale (past the file's last value, the last one
// held), Before (before its first), None (no file: DUT1 0, no polar motion).
enum class EopState : std::uint8_t { None, Observed, Predicted, Stale, Before };
const char* eopStateName(EopState s);  // "none", "observed", "predicted", "stale", "before"
inline bool eopWarning(EopState s) { return s == EopState::None || s == EopState::Stale || s == EopState::Before; }

struct EopValues {
    double dut1_s = 0;  // UT1-UTC
    double xp_rad = 0, yp_rad = 0;
    EopState state = EopState::None;
};

// DUT1, xp, yp at utc_ns from consecutive daily rows (n >= 1; rows[k].mjd = rows[0].mjd + k):
// linear between the two days around it; before the first or after the last row, that row held
// (state Before / Stale). n == 0: None.
EopValues eopAt(const EopRow* rows, std::size_t n, std::int64_t utc_ns);

class EopTable {
public:
    static constexpr std::size_t kMaxRows = 1100;              // days kept: the file's last 3 years
    static constexpr std::size_t kMaxBytes = 6u * 1024 * 1024;  // finals2000A.all: 188 bytes a day, 3.7 MB in 2026
    static constexpr std::size_t kMaxLine = 255;               // its lines are 187 bytes
    static constexpr std::size_t kErrorBytes = 320;

    // Parses text (the whole file; file names it in errors). False with "FILE:LINE: reason" in err
    // (kErrorBytes) on the first bad line; the table is then empty. Lines without values (the
    // file's future days) are skipped; the values must be consecutive days.
    bool parse(const char* text, std::size_t size, const char* file, char* err);
    // The same a line at a time (lines already through the bounded check, without their '\n'):
    // begin(), line() for each, finish() with the number of the last line.
    void begin();
    bool line(const char* text, std::size_t n, int lineno, const char* file, char* err);
    bool finish(int last_line, const char* file, char* err);

    std::size_t size() const { return m_n; }
    const EopRow* rows() const { return m_rows; }
    std::int32_t firstMjd() const { return m_n ? m_rows[0].mjd : 0; }
    std::int32_t lastMjd() const { return m_n ? m_rows[m_n - 1].mjd : 0; }
    std::int32_t lastObservedMjd() const { return m_last_observed; }  // 0: none
    std::size_t daysRead() const { return m_total; }                  // with values, kept or not
    EopValues at(std::int64_t utc_ns) const { return eopAt(m_rows, m_n, utc_ns); }

private:
    bool fail(int lineno, const char* file, const char* why, char* err);
    EopRow m_rows[kMaxRows];
    std::size_t m_n = 0, m_start = 0, m_total = 0;  // while parsing m_rows is a ring from m_start
    std::int32_t m_last_observed = 0, m_prev_mjd = 0;
    bool m_skipped_after = false;  // a line without values after the last row
};

// The rows around one day, enough for eopAt() over that day and the next.
struct EopWindow {
    static constexpr std::size_t kRows = 4;
    EopRow rows[kRows];
    std::size_t n = 0;  // 0: no file
    // Of the whole file, for the status.
    std::int32_t first_mjd = 0, last_mjd = 0, last_observed_mjd = 0;
    EopValues at(std::int64_t utc_ns) const { return eopAt(rows, n, utc_ns); }
};
// The window of a table for the day of utc_ns (the day before it, that day and two after, clipped).
EopWindow eopWindow(const EopTable& t, std::int64_t utc_ns);

// One writer (the thread that reads the file), one reader (the loop). read() copies the newest
// complete window, retrying at most 4 times when a publish races it; false: nothing new (or raced).
class EopFeed {
public:
    void publish(const EopWindow& w);
    bool read(EopWindow& out);
    std::uint32_t publishes() const { return m_seq.load(std::memory_order_acquire) / 2; }

private:
    EopWindow m_w;
    std::atomic<std::uint32_t> m_seq{0};  // odd while the writer writes
    std::uint32_t m_read_seq = 0;         // reader's: the last sequence taken
};

}  // namespace fw
