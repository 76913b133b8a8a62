#include "CppUTest/TestHarness.h"
#include "host-sim/scenario.hpp"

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
    reject("at 0 preset 1 95 0\nat 2 end\n", "EL must be within");
    reject("at 0 stow now\nat 1 end\n", "stow takes no arguments");
    reject("soon stow\n", "expected 'at SECONDS'");
    reject("at 0 stow\n", "missing 'end'");
    reject("at 0 end\nat 1 stow\n", "f.scn:2: command after 'end'");
    reject("at -1 stow\nat 1 end\n", "must not be negative");
    reject("# nothing\n", "no commands");
}
