// Scenario files for hexsim: timed commands (`at T CMD`, `after D CMD`), parsed and checked before
// the run starts; bad lines are rejected with file, line number and reason. Format: docs/scenario.md.
#pragma once
#include <string>
#include <vector>

namespace sim {

struct ScenarioStep {
    enum class Timing { At, After } timing = Timing::At;
    double time_s = 0;         // At: absolute simulated time; After: delay after the previous motion ends
    enum class Kind { Preset, Stow, Stop, End } kind = Kind::End;
    double az_deg = 0, el_deg = 0, hexpol_deg = 0;
    int line = 0;
    std::string text;          // the command as written, for the summary
};

struct Scenario {
    std::vector<ScenarioStep> steps;
};

// Parses `text`; on error returns false and sets `error` to "FILE:LINE: reason".
bool parseScenario(const std::string& text, const std::string& filename, Scenario& out, std::string& error);

// The default scenario of `make sim`: stowed -> Preset (120, 45, 0) -> hold 60 s -> Preset (300, 75, 20)
// -> hold 60 s -> Stow.
extern const char* const kDefaultScenario;

}  // namespace sim
