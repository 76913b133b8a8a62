#include <fstream>
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/scenario.hpp"

using namespace sim;

TEST_GROUP(SimScenario) {
    Scenario sc;
    std::string err;
    void reject(const char* text, const char* expect) {
        Scenario keep;
        keep.steps.resize(1);
        CHECK_FALSE(parseScenario(text, "f.scn", keep, err));
        CHECK_TEXT(err.find(expect) != std::string::npos, err.c_str());
        CHECK_EQUAL(1u, keep.steps.size());  // untouched
    }
};

TEST(SimScenario, DefaultParses) {
    CHECK(parseScenario(kDefaultScenario, "default", sc, err));
    CHECK_EQUAL(4u, sc.steps.size());
    CHECK(sc.steps[0].kind == ScenarioStep::Kind::Preset);
    DOUBLES_EQUAL(120, sc.steps[0].az_deg, 0);
    CHECK(sc.steps[1].timing == ScenarioStep::Timing::After);
    DOUBLES_EQUAL(60, sc.steps[1].time_s, 0);
    CHECK(sc.steps[3].kind == ScenarioStep::Kind::End);
}

TEST(SimScenario, BadLinesNameFileLineAndReason) {
    reject("at 0 preset 1 2\nat 5 end\n", "f.scn:1: preset needs AZ EL HEXPOL");
    reject("at 0 stow\nat x end\n", "f.scn:2: time is not a finite number");
    reject("at 0 stow\n\n# c\nat 1 fly\nat 2 end\n", "f.scn:4: unknown command 'fly'");
    reject("at 5 stow\nat 1 end\n", "f.scn:2: 'at' times must not go backwards");
    reject("at 0 preset 1 nan 0\nat 2 end\n", "EL is not a finite number");
    reject("at 0 preset 1 95 0\nat 2 end\n", "f.scn:1: PRESET el 95 deg is outside 30..90 deg");
    reject("at 0 stow now\nat 1 end\n", "stow takes no arguments");
    reject("soon stow\n", "expected 'at SECONDS'");
    reject("at 0 stow\n", "missing 'end'");
    reject("at 0 end\nat 1 stow\n", "f.scn:2: command after 'end'");
    reject("at -1 stow\nat 1 end\n", "must not be negative");
    reject("# nothing\n", "f.scn:1: no commands");
    reject("at 0 stow\n\n# the end is missing\n", "f.scn:3: missing 'end'");  // the last line, not 0
}

TEST(SimScenario, DefaultFileIsTheBuiltInDefault) {
    std::ifstream in("host-sim/scenarios/default.scn");
    std::stringstream ss;
    ss << in.rdbuf();
    CHECK_EQUAL(std::string(kDefaultScenario), ss.str());
}

TEST(SimScenario, ModeCommandsParse) {
    const char* text =
        "at 0 remote\n"
        "at 0 track radec 11 0 pm 100 -50 skypol 173.3\n"
        "at 5 offset 10 -20 0.5\n"
        "at 6 track hadec -2 10 hexpol 5\n"
        "at 7 track azel 100 45 hexpol 0\n"
        "at 8 protrack raster 200 60 2 1 20 2000 0.5 200 300\n"
        "at 9 protrack point 10 100 50 0\n"
        "at 9 protrack start\n"
        "at 10 protrack clear\n"
        "at 11 neutral\n"
        "at 12 local\n"
        "at 13 end\n";
    CHECK_TEXT(parseScenario(text, "m.scn", sc, err), err.c_str());
    CHECK_EQUAL(12u, sc.steps.size());
    const ScenarioStep& t = sc.steps[1];
    CHECK(t.kind == ScenarioStep::Kind::Track);
    CHECK(t.target == ScenarioStep::Target::RaDec);
    DOUBLES_EQUAL(165, t.a_deg, 0);  // 11 h
    DOUBLES_EQUAL(-30, sc.steps[3].a_deg, 0);  // -2 h
    DOUBLES_EQUAL(-50, t.pmdec_masyr, 0);
    CHECK(t.skypol);
    DOUBLES_EQUAL(173.3, t.pol_deg, 0);
    DOUBLES_EQUAL(-20, sc.steps[2].del_as, 0);
    CHECK(sc.steps[3].target == ScenarioStep::Target::HaDec);
    CHECK_FALSE(sc.steps[3].skypol);
    CHECK_EQUAL(2000, sc.steps[5].points);
    CHECK_EQUAL(200, sc.steps[5].chunk);
    CHECK(sc.steps[6].kind == ScenarioStep::Kind::ProtrackPoint);
    CHECK(sc.steps[9].kind == ScenarioStep::Kind::Neutral);
}

TEST(SimScenario, BadModeCommandsNameTheReason) {
    reject("at 0 track radec 1 2 hexpol\nat 1 end\n", "track needs");
    reject("at 0 track moon 1 2 hexpol 0\nat 1 end\n", "radec, hadec or azel");
    reject("at 0 track radec 1 95 hexpol 0\nat 1 end\n", "TRACK RADEC dec 95 deg is outside -90..90 deg");
    reject("at 0 track azel 1 45 pm 1 2 hexpol 0\nat 1 end\n", "pm only with radec");
    reject("at 0 track radec 1 2 spin 0\nat 1 end\n", "hexpol or skypol");
    reject("at 0 offset 1\nat 1 end\n", "offset needs");
    reject("at 0 protrack fly\nat 1 end\n", "unknown sub-command");
    reject("at 0 protrack raster 1 2 3 4 5 1 0.5 10 0\nat 1 end\n", "ROWS <= POINTS");
    reject("at 0 protrack point 1 2 3\nat 1 end\n", "protrack point needs");
    reject("at 0 neutral now\nat 1 end\n", "neutral takes no arguments");
    reject("at 0 clock\nat 1 end\n", "f.scn:1: clock needs STEP_S");
    reject("at 0 clock 1h\nat 1 end\n", "f.scn:1: clock: not a finite number");
    reject("at 0 clock 0\nat 1 end\n", "f.scn:1: clock: STEP_S must be within -86400..86400, not 0");
}

// `clock STEP_S`: a step of the simulated CLOCK_REALTIME (docs/time.md), parsed with its value.
TEST(SimScenario, ClockStepParses) {
    Scenario sc;
    std::string err;
    CHECK_TEXT(parseScenario("at 0 clock -3600\nat 1 end\n", "f.scn", sc, err), err.c_str());
    CHECK(sc.steps[0].kind == ScenarioStep::Kind::ClockStep);
    DOUBLES_EQUAL(-3600.0, sc.steps[0].clock_step_s, 0);
}

// The ICD's ranges, units and number grammar, one checker for both (firmware/tcs/icd.hpp).
TEST(SimScenario, MotionCommandsAreCheckedLikeTheIcd) {
    reject("at 0 preset 10 20 0\nat 1 end\n", "f.scn:1: PRESET el 20 deg is outside 30..90 deg");
    reject("at 0 preset 10 45 45\nat 1 end\n", "PRESET hexpol 45 deg is outside -30..30 deg");
    reject("at 0 offset 100000 0\nat 1 end\n", "OFFSET daz 100000 arcsec is outside -7200..7200 arcsec");
    reject("at 0 track radec 165 0 hexpol 0\nat 1 end\n", "TRACK RADEC ra 165 h is outside 0..24 h");  // RA in hours
    reject("at 0 track hadec -30 10 hexpol 0\nat 1 end\n", "TRACK HADEC ha -30 h is outside -12..12 h");
    reject("at 0 track azel 10 45 hexpol 31\nat 1 end\n", "TRACK hexpol 31 deg is outside -30..30 deg");
    reject("at 0 protrack point 1 10 29 0\nat 1 end\n", "PROTRACK APPEND el 29 deg is outside 30..90 deg");
    reject("at 0 protrack raster 200 31 2 4 2 20 0.5 10 0\nat 1 end\n", "PROTRACK APPEND el 29.000000000 deg is outside");
    reject("at 0 preset .5 45 0\nat 1 end\n", "f.scn:1: AZ is not a finite number: '.5'");
    reject("at 0 preset 120. 45 0\nat 1 end\n", "f.scn:1: AZ is not a finite number: '120.'");
    reject("at .5 stow\nat 1 end\n", "f.scn:1: time is not a finite number: '.5'");
}

// A NUL byte or an overlong line: named with its line, nothing parsed.
TEST(SimScenario, BoundedText) {
    std::string t = "at 0 stow\nat 1 st";
    t += '\0';
    t += "p\nat 2 end\n";
    Scenario keep;
    keep.steps.resize(1);
    CHECK_FALSE(parseScenario(t, "f.scn", keep, err));
    STRCMP_EQUAL("f.scn:2: NUL byte at column 8", err.c_str());
    CHECK_FALSE(parseScenario("at 0 stow\n# " + std::string(5000, 'x') + "\nat 1 end\n", "f.scn", keep, err));
    STRCMP_EQUAL("f.scn:2: line of 5002 bytes is longer than 4096", err.c_str());
    CHECK_EQUAL(1u, keep.steps.size());
}

// Every scenario shipped in host-sim/scenarios parses.
TEST(SimScenario, ShippedScenariosParse) {
    for (const char* f : {"host-sim/scenarios/track30.scn", "host-sim/scenarios/protrack.scn",
                          "host-sim/scenarios/limits.scn", "host-sim/scenarios/default.scn"}) {
        std::ifstream in(f);
        CHECK_TEXT(in.good(), f);
        std::stringstream ss;
        ss << in.rdbuf();
        CHECK_TEXT(parseScenario(ss.str(), f, sc, err), err.c_str());
    }
}
