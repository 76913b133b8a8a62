// fw::EopTable (the finals2000A reader) on the real IERS excerpts of tests/data/iers: fixed columns,
// interpolation through a leap second, observed / predicted / stale, bad lines named FILE:LINE, the
// hand-over to the loop (fw::EopFeed), and polar motion in the tracker's apparent place.
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include "CppUTest/TestHarness.h"
#include <unistd.h>
#include <cstdio>
#include "firmware/iers.hpp"
#include "firmware/iers_file.hpp"
#include "firmware/track.hpp"
#include "kinematics/mount.hpp"

using namespace fw;

namespace {
const char* const kLeap = "tests/data/iers/finals2000A_2016-11_2017-02.txt";
const char* const kTail = "tests/data/iers/finals2000A_2017-10_2018-01.txt";

std::string slurp(const char* path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    CHECK_TEXT(!ss.str().empty(), path);
    return ss.str();
}
std::int64_t mjdNs(double mjd) { return static_cast<std::int64_t>(std::llround((mjd - 40587.0) * 86400e9)); }

// The table is large: one per test, on the heap (the firmware keeps it static).
std::unique_ptr<EopTable> table() { return std::unique_ptr<EopTable>(new EopTable); }

std::string parseError(const std::string& text, const char* name = "f.txt") {
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK_FALSE(t->parse(text.data(), text.size(), name, err));
    CHECK_EQUAL(0u, t->size());
    return err;
}
// Line k (1-based) of text with columns [c0, c1] (1-based) replaced by repl.
std::string withColumns(std::string text, int k, std::size_t c0, const std::string& repl) {
    std::size_t pos = 0;
    for (int i = 1; i < k; ++i) pos = text.find('\n', pos) + 1;
    text.replace(pos + c0 - 1, repl.size(), repl);
    return text;
}
std::string lines(const std::string& text, int from, int to) {  // 1-based, inclusive
    std::istringstream in(text);
    std::string l, out;
    for (int i = 1; std::getline(in, l); ++i)
        if (i >= from && i <= to) out += l + "\n";
    return out;
}
}  // namespace

TEST_GROUP(FwIers){};

TEST(FwIers, ReadsTheColumnsOfARealExcerpt) {
    const std::string s = slurp(kLeap);
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK_TEXT(t->parse(s.data(), s.size(), kLeap, err), err);
    CHECK_EQUAL(85u, t->size());
    CHECK_EQUAL(57709, t->firstMjd());
    CHECK_EQUAL(57793, t->lastMjd());
    CHECK_EQUAL(57793, t->lastObservedMjd());
    // 17 1 1 57754.00: x 0.080508", y 0.263167", UT1-UTC 0.5912757 s, at 0 h exactly.
    const EopValues v = t->at(mjdNs(57754.0));
    DOUBLES_EQUAL(0.5912757, v.dut1_s, 1e-9);
    DOUBLES_EQUAL(0.080508 * kin::kArcsec, v.xp_rad, 1e-15);
    DOUBLES_EQUAL(0.263167 * kin::kArcsec, v.yp_rad, 1e-15);
    CHECK(v.state == EopState::Observed);
}

// Linear between the days; UT1-UTC through UT1-TAI, so the leap second of 2016-12-31 is no jump.
TEST(FwIers, InterpolatesBetweenDaysAndThroughTheLeapSecond) {
    const std::string s = slurp(kLeap);
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK(t->parse(s.data(), s.size(), kLeap, err));
    // 2016-11-17 18:00: x from 0.156721 to 0.154998, 3/4 of the way.
    const EopValues a = t->at(mjdNs(57709.75));
    DOUBLES_EQUAL((0.156721 + 0.75 * (0.154998 - 0.156721)) * kin::kArcsec, a.xp_rad, 1e-15);
    DOUBLES_EQUAL(-0.3500798 + 0.75 * (-0.3513658 + 0.3500798), a.dut1_s, 1e-9);
    // 2016-12-31 12:00 (TAI-UTC 36 s): UT1-TAI from -36.4077686 to 0.5912757 - 37 = -36.4087243.
    const EopValues b = t->at(mjdNs(57753.5));
    DOUBLES_EQUAL(-36.4077686 + 0.5 * (-36.4087243 + 36.4077686) + 36.0, b.dut1_s, 1e-9);
    // Just before and at the leap: UT1-UTC jumps by 1 s with TAI-UTC, UT1-TAI does not.
    const EopValues c = t->at(mjdNs(57754.0) - 1000), d = t->at(mjdNs(57754.0));
    DOUBLES_EQUAL(1.0, d.dut1_s - c.dut1_s, 1e-6);
}

TEST(FwIers, PredictedStaleAndBefore) {
    const std::string s = slurp(kTail);
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK_TEXT(t->parse(s.data(), s.size(), kTail, err), err);
    CHECK_EQUAL(58073, t->lastObservedMjd());  // 171116: the last I in column 58
    CHECK_EQUAL(58124, t->lastMjd());
    CHECK(t->at(mjdNs(58072.5)).state == EopState::Observed);
    CHECK(t->at(mjdNs(58073.5)).state == EopState::Predicted);  // towards the first prediction
    CHECK(t->at(mjdNs(58100.0)).state == EopState::Predicted);
    const EopValues past = t->at(mjdNs(58130.0));
    CHECK(past.state == EopState::Stale);
    CHECK(eopWarning(past.state));
    DOUBLES_EQUAL(0.2172658, past.dut1_s, 1e-9);  // the last value held
    CHECK(t->at(mjdNs(58039.0)).state == EopState::Before);
    CHECK(eopAt(nullptr, 0, mjdNs(58100.0)).state == EopState::None);
    STRCMP_EQUAL("stale", eopStateName(EopState::Stale));
}

// Days of the file without values (its future) are skipped; values after them are not days in a row.
TEST(FwIers, LinesWithoutValuesEndTheData) {
    const std::string s = lines(slurp(kTail), 1, 10) + "171024 58050.00\n171025 58051.00\n";
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK_TEXT(t->parse(s.data(), s.size(), "f.txt", err), err);
    CHECK_EQUAL(10u, t->size());
    const std::string gap = lines(slurp(kTail), 1, 10) + "171024 58050.00\n" + lines(slurp(kTail), 12, 12);
    STRCMP_CONTAINS("f.txt:12: MJD 58051 does not follow 58049", parseError(gap).c_str());
}

TEST(FwIers, BadLinesAreNamedFileColonLine) {
    const std::string s = slurp(kLeap);
    STRCMP_CONTAINS("f.txt:3: flags in columns 17 and 58", parseError(withColumns(s, 3, 58, "X")).c_str());
    STRCMP_CONTAINS("f.txt:4: flags in columns 17 and 58", parseError(withColumns(s, 4, 17, "Q")).c_str());
    STRCMP_CONTAINS("f.txt:5: polar motion x", parseError(withColumns(s, 5, 19, " 0.1x8298")).c_str());
    STRCMP_CONTAINS("f.txt:6: UT1-UTC (columns 59-68)", parseError(withColumns(s, 6, 59, "-0.35a8144")).c_str());
    STRCMP_CONTAINS("f.txt:7: |UT1-UTC| over 0.9 s", parseError(withColumns(s, 7, 59, "-0.9583401")).c_str());
    STRCMP_CONTAINS("f.txt:8: date 16-11-24 is not MJD 57717", parseError(withColumns(s, 8, 8, "57717.00")).c_str());
    STRCMP_CONTAINS("f.txt:9: MJD in columns 8-15", parseError(withColumns(s, 9, 8, "57717.50")).c_str());
    STRCMP_CONTAINS("f.txt:2: not a finals2000A line", parseError(lines(s, 1, 1) + "hello world\n").c_str());
    STRCMP_CONTAINS("f.txt:2: MJD 57711 does not follow 57709", parseError(lines(s, 1, 1) + lines(s, 3, 3)).c_str());
    STRCMP_CONTAINS("f.txt:1: no day with values", parseError("\n").c_str());
    std::string nul = s;
    nul[200] = '\0';
    STRCMP_CONTAINS("f.txt:2:", parseError(nul).c_str());
    STRCMP_CONTAINS("f.txt:1:", parseError(std::string(300, '7') + "\n").c_str());  // over the line cap
}

// The loop's side: a window of a few rows gives the same values over its day and the next; read()
// takes each publish once.
TEST(FwIers, TheWindowHandedToTheLoopAgreesWithTheTable) {
    const std::string s = slurp(kLeap);
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK(t->parse(s.data(), s.size(), kLeap, err));
    const std::int64_t now = mjdNs(57753.2);
    const EopWindow w = eopWindow(*t, now);
    CHECK_EQUAL(4u, w.n);
    CHECK_EQUAL(57752, w.rows[0].mjd);
    for (double d = 0; d < 1.9; d += 0.1) {
        const EopValues a = t->at(now + static_cast<std::int64_t>(d * 86400e9)), b = w.at(now + static_cast<std::int64_t>(d * 86400e9));
        DOUBLES_EQUAL(a.dut1_s, b.dut1_s, 0);
        DOUBLES_EQUAL(a.xp_rad, b.xp_rad, 0);
    }
    EopFeed feed;
    EopWindow got;
    CHECK_FALSE(feed.read(got));
    feed.publish(w);
    CHECK(feed.read(got));
    CHECK_EQUAL(57752, got.rows[0].mjd);
    CHECK_FALSE(feed.read(got));  // nothing new
    CHECK(eopWindow(*t, mjdNs(60000)).n >= 1);  // past the end: the last row
}

// Polar motion reaches the apparent place: the tracker with xp, yp agrees with ERFA's eraApco13 given
// the same, and differs from the place without it by about the polar motion.
TEST(FwIers, TrackerUsesThePolarMotion) {
    std::int64_t utc = 0;
    CHECK(kin::utcNsFromCalendar(2017, 1, 1, 6, 0, 0, 0, &utc) != kin::TimeStatus::BadDate);
    TrackTarget tg;
    tg.kind = TargetKind::RaDec;
    tg.star = kin::Star{83.633 * kin::kDeg, 22.0145 * kin::kDeg};
    const double xp = 0.080508 * kin::kArcsec, yp = 0.263167 * kin::kArcsec, dut1 = 0.5912757;
    Tracker with(kin::kMaunaLoa), without(kin::kMaunaLoa);
    with.setEarthOrientation(dut1, xp, yp);
    without.setEarthOrientation(dut1, 0, 0);
    CHECK(with.update(utc) != kin::TimeStatus::BadDate);
    CHECK(without.update(utc) != kin::TimeStatus::BadDate);
    TargetPlace pw, p0;
    CHECK(with.place(tg, utc, pw));
    CHECK(without.place(tg, utc, p0));
    kin::ApparentPlace ap;
    CHECK(ap.update(utc, dut1, kin::kMaunaLoa, xp, yp) != kin::TimeStatus::BadDate);
    kin::Observed o;
    CHECK(ap.observe(tg.star, utc, &o));
    DOUBLES_EQUAL(o.el_rad, pw.angles.el, 1e-6 * kin::kArcsec);  // the tracker's interpolated slow part
    DOUBLES_EQUAL(o.az_rad, pw.angles.az, 1e-5 * kin::kArcsec);
    const double d = kin::directionFromAzEl(pw.angles.az, pw.angles.el)
                         .cross(kin::directionFromAzEl(p0.angles.az, p0.angles.el))
                         .norm();
    CHECK(d > 0.05 * kin::kArcsec);
    CHECK(d < 0.5 * kin::kArcsec);
    DOUBLES_EQUAL(xp, with.xp(), 0);
    with.setSite(kin::kMaunaLoa, 0.1);  // a new DUT1 over the TCS keeps the polar motion
    DOUBLES_EQUAL(yp, with.yp(), 0);
}

namespace {
// A finals2000A line for MJD m with made-up but valid values (the columns of the format).
std::string syntheticLine(int m) {
    int y = 0, mo = 0, d = 0;
    double f = 0;
    CHECK(eraJd2cal(2400000.5, m, &y, &mo, &d, &f) == 0);
    char buf[128];
    std::snprintf(buf, sizeof buf, "%02d%2d%2d %8.2f I %9.6f%9.6f %9.6f%9.6f  I%10.7f%10.7f", y % 100, mo, d,
                  static_cast<double>(m), 0.1 + 1e-5 * (m % 1000), 0.0, 0.3, 0.0, -0.2 + 1e-5 * (m % 1000), 0.0);
    return std::string(buf) + "\n";
}
}  // namespace

// A long file: every line checked, the newest kMaxRows days kept in order.
TEST(FwIers, KeepsTheNewestDaysOfALongFile) {
    std::string text;
    for (int m = 57000; m < 57000 + 1500; ++m) text += syntheticLine(m);
    auto t = table();
    char err[EopTable::kErrorBytes] = {};
    CHECK_TEXT(t->parse(text.data(), text.size(), "long.txt", err), err);
    CHECK_EQUAL(EopTable::kMaxRows, t->size());
    CHECK_EQUAL(1500u, t->daysRead());
    CHECK_EQUAL(57000 + 1500 - static_cast<int>(EopTable::kMaxRows), t->firstMjd());
    CHECK_EQUAL(57000 + 1499, t->lastMjd());
    for (std::size_t k = 1; k < t->size(); ++k) CHECK_EQUAL(t->rows()[k - 1].mjd + 1, t->rows()[k].mjd);
    DOUBLES_EQUAL((0.1 + 1e-5 * (58200 % 1000)) * kin::kArcsec, t->at(mjdNs(58200)).xp_rad, 1e-12 * kin::kArcsec);
    CHECK(t->at(mjdNs(57100)).state == EopState::Before);  // read, but older than the days kept
    // A bad line late in the file is still found and named.
    std::string bad = text;
    const std::size_t at = bad.find(syntheticLine(58400));
    bad[at + 57] = 'Z';  // the UT1-UTC flag of line 1401
    STRCMP_CONTAINS("f.txt:1401: flags in columns 17 and 58", parseError(bad).c_str());
}

// The file read in 64 KiB pieces: lines across the pieces' borders, line numbers counted across them,
// an overlong line and a NUL byte named, a last line without its '\n'.
TEST(FwIers, TheFileIsReadInPiecesWithLineNumbersAcrossThem) {
    std::string text;
    for (int m = 57000; m < 57000 + 1500; ++m) text += syntheticLine(m);  // 1500 x 80 bytes: two pieces
    CHECK(text.size() > IersFile::kChunk);
    char path[] = "/tmp/hexacu_iers_XXXXXX";
    const int fd = mkstemp(path);
    CHECK(fd >= 0);
    close(fd);
    auto write = [&](const std::string& s) {
        std::ofstream o(path, std::ios::trunc);
        o << s;
    };
    std::unique_ptr<IersFile> f(new IersFile);
    f->setPath(path);
    char msg[EopTable::kErrorBytes];
    write(text.substr(0, text.size() - 1));  // no '\n' at the end
    CHECK_TEXT(f->poll(msg) == IersFile::Poll::Loaded, msg);
    CHECK_EQUAL(1500u, f->table().daysRead());
    CHECK_EQUAL(58499, f->table().lastMjd());
    std::string bad = text;
    bad[text.find(syntheticLine(58300)) + 16] = 'X';  // the PM flag of line 1301, in the second piece
    write(bad);
    CHECK(f->poll(msg) == IersFile::Poll::Failed);
    STRCMP_CONTAINS(":1301: flags in columns 17 and 58", msg);
    CHECK_EQUAL(58499, f->table().lastMjd());  // the table in use stays
    bad = text;
    bad.insert(text.find(syntheticLine(57900)), std::string(300, '1'));  // line 901 overlong
    write(bad);
    CHECK(f->poll(msg) == IersFile::Poll::Failed);
    STRCMP_CONTAINS(":901: line", msg);
    bad = text;
    bad[text.find(syntheticLine(57950)) + 3] = '\0';  // line 951
    write(bad);
    CHECK(f->poll(msg) == IersFile::Poll::Failed);
    STRCMP_CONTAINS(":951: NUL byte", msg);
    (void)std::remove(path);
}
