#include "CppUTest/TestHarness.h"
#include "host-sim/pointing/pointing_run.hpp"

using namespace sim;

namespace {
const char* kGood =
    "# a run\n# gamma_deg=1.5\n# site=Mauna Loa\n"
    "utc,star,ra_h,dec_deg,az_deg,el_deg,hexpol_deg,dx_arcsec,dy_arcsec\n"
    "2024-06-01T10:00:00Z,S001,12.5,20,10,60,0,12.25,-3.5\n"
    "\n"
    "2024-06-01T10:01:00Z,S002,13,-10,350,35,-20,-1,2\n";
std::string withRow(const std::string& row) {
    return std::string("# gamma_deg=0\n") + kPointingColumns + "\n2024-06-01T10:00:00Z,S1,1,2,3,40,0,1,1\n" + row + "\n";
}
}  // namespace

TEST_GROUP(PointingRun) {
    PointingRun run;
    std::string err;
    void reject(const std::string& text, const char* expect) {
        PointingRun keep;
        keep.gamma_deg = 7;
        keep.rows.resize(3);
        CHECK_FALSE(parsePointingRun(text, "r.csv", keep, err));
        CHECK_TEXT(err.find(expect) != std::string::npos, err.c_str());
        CHECK_EQUAL(3u, keep.rows.size());  // untouched
        DOUBLES_EQUAL(7, keep.gamma_deg, 0);
    }
};

TEST(PointingRun, ParsesHeaderAndRows) {
    CHECK_TEXT(parsePointingRun(kGood, "r.csv", run, err), err.c_str());
    DOUBLES_EQUAL(1.5, run.gamma_deg, 0);
    CHECK_EQUAL(1u, run.header.size());
    STRCMP_EQUAL("site", run.header[0].first.c_str());
    STRCMP_EQUAL("Mauna Loa", run.header[0].second.c_str());
    CHECK_EQUAL(2u, run.rows.size());
    STRCMP_EQUAL("S002", run.rows[1].star.c_str());
    DOUBLES_EQUAL(350, run.rows[1].az_deg, 0);
    DOUBLES_EQUAL(-20, run.rows[1].hexpol_deg, 0);
    DOUBLES_EQUAL(12.25, run.rows[0].dx_arcsec, 0);
    DOUBLES_EQUAL(-3.5, run.rows[0].dy_arcsec, 0);
}

TEST(PointingRun, FormatReadsBack) {
    CHECK(parsePointingRun(kGood, "r.csv", run, err));
    run.rows[0].dx_arcsec = 1.0 / 3.0;
    run.rows[0].el_deg = 45.123456789;
    PointingRun back;
    CHECK_TEXT(parsePointingRun(formatPointingRun(run), "w.csv", back, err), err.c_str());
    DOUBLES_EQUAL(run.gamma_deg, back.gamma_deg, 0);
    CHECK_EQUAL(run.rows.size(), back.rows.size());
    DOUBLES_EQUAL(run.rows[0].dx_arcsec, back.rows[0].dx_arcsec, 1e-4);
    DOUBLES_EQUAL(run.rows[0].el_deg, back.rows[0].el_deg, 1e-9);
    STRCMP_EQUAL(run.rows[1].utc.c_str(), back.rows[1].utc.c_str());
    STRCMP_EQUAL("Mauna Loa", back.header[0].second.c_str());
}

TEST(PointingRun, BadRowsNameLineAndReason) {
    reject(withRow("2024,S2,1,2,3,40,0,1"), "r.csv:4: expected 9 fields, got 8");
    reject(withRow("2024,S2,1,2,3,40,0,1,1,9"), "r.csv:4: expected 9 fields, got 10");
    reject(withRow("2024,S2,1,2,3,forty,0,1,1"), "r.csv:4: el_deg is not a finite number: 'forty'");
    reject(withRow("2024,S2,1,2,3,nan,0,1,1"), "r.csv:4: el_deg is not a finite number");
    reject(withRow("2024,S2,1,2,3,95,0,1,1"), "r.csv:4: el_deg 95 outside 0..90");
    reject(withRow("2024,S2,1,2,361,40,0,1,1"), "r.csv:4: az_deg 361 outside 0..360");
    reject(withRow("2024,S2,25,2,3,40,0,1,1"), "r.csv:4: ra_h 25 outside");
    reject(withRow("2024,S2,1,2,3,40,0,1,"), "r.csv:4: dy_arcsec is not a finite number: ''");
    reject(withRow("2024,,1,2,3,40,0,1,1"), "r.csv:4: star is empty");
    reject(withRow("2024,S2,1,2,3,40,0,4000,1"), "dx_arcsec 4000 outside");
    reject(withRow("# gamma_deg=3"), "r.csv:4: header line after the column row");
    // Found by tests/fuzz/fuzz_pointing_run.cc: a NUL inside a field was accepted and lost by the writer.
    reject(withRow(std::string("2024,S") + '\0' + "2,1,2,3,40,0,1,1"), "r.csv:4: NUL byte at column 7");
    reject(withRow("2024,S2,1,2,3,40,0,1\x01,1"), "r.csv:4: control character 0x01 in the line");
    reject(withRow("2024,S2\r,1,2,3,40,0,1,1"), "r.csv:4: control character 0x0d");
}

TEST(PointingRun, BadHeaders) {
    reject(std::string(kPointingColumns) + "\nx,S,1,2,3,40,0,1,1\n", "r.csv:1: the header has no '# gamma_deg=G' line");
    reject("# gamma_deg=abc\n", "r.csv:1: gamma_deg is not a number");
    reject("# gamma_deg=1\n# gamma_deg=2\n", "r.csv:2: gamma_deg given twice");
    reject("# gamma_deg=1\nutc,star,ra\n", "r.csv:2: expected the column row");
    reject(std::string("# gamma_deg=1\n") + kPointingColumns + "\n", "r.csv:2: no rows");  // the last line
    reject("# gamma_deg=1\n", "r.csv:1: no column row");
    reject("# gamma_deg=1\n# site=a\n# site=b\n", "r.csv:3: header key 'site' given twice");
}

TEST(PointingRun, UnreadableFileNamed) {
    CHECK_FALSE(readPointingRun("/nonexistent/run.csv", run, err));
    CHECK_TEXT(err.find("/nonexistent/run.csv: cannot open: No such file or directory") != std::string::npos, err.c_str());
}
