// Scenario files for hexsim: timed commands (`at T CMD`, `after D CMD`), parsed and checked before
// the run starts; bad lines are rejected with file, line number and reason. Motion commands are checked
// by the ICD's own parser (firmware/tcs/icd.hpp: the same ranges, units and number grammar as the TCS
// link; RA and HA in hours). Format: docs/sim.md.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace sim {

struct ScenarioStep {
    enum class Timing { At, After } timing = Timing::At;
    double time_s = 0;         // At: absolute simulated time; After: delay after the previous motion ends
    enum class Kind {
        Preset, Stow, Stop, End, Neutral, Track, Offset, Local, Remote,
        ProtrackClear, ProtrackStart, ProtrackPoint, ProtrackRaster, Wind, ClockStep
    } kind = Kind::End;
    double clock_step_s = 0;                 // ClockStep: the simulated UTC jumps by this (s)
    double wind_mps = 0, wind_from_deg = 0;  // Wind: mean speed and the direction it blows from
    double az_deg = 0, el_deg = 0, hexpol_deg = 0;  // Preset, Track azel, ProtrackPoint
    // Track: the target and the polarisation rule.
    enum class Target { RaDec, HaDec, AzEl } target = Target::RaDec;
    double a_deg = 0, b_deg = 0;            // RA or HA or Az, Dec or El (deg; RA and HA are written in hours)
    double pmra_masyr = 0, pmdec_masyr = 0; // proper motion (radec), mu_alpha* and mu_delta
    bool skypol = false;                    // false: hexpol const
    double pol_deg = 0;
    // Offset: dAz on the sky and dEl (arcsec), d hexpol (deg) -> az_deg/el_deg hold arcsec here.
    double daz_as = 0, del_as = 0;
    // Protrack point: t_s after the command; raster: centre az/el, size, rows, points, step, chunk, lead.
    double t_s = 0;
    double width_deg = 0, height_deg = 0, dt_s = 0, lead_s = 0;
    int rows = 0, points = 0, chunk = 0;
    int line = 0;
    std::string text;          // the command as written, for the summary
};

struct Scenario {
    std::vector<ScenarioStep> steps;
};

// The bounded reader's limits for a scenario file (host-sim/text_file.hpp).
constexpr std::size_t kMaxScenarioBytes = 16000000;
constexpr std::size_t kMaxScenarioLineBytes = 4096;

// Parses `text`; on error returns false and sets `error` to "FILE:LINE: reason" (a whole-file error
// names the last line).
bool parseScenario(const std::string& text, const std::string& filename, Scenario& out, std::string& error);

// Reads and parses a scenario file (the built-in default when `file` is empty); on error false with
// "cannot read scenario: FILE: reason" (not a regular file, too big) or "FILE:LINE: reason" in `error`.
bool loadScenario(const std::string& file, Scenario& out, std::string& error);

// The default scenario of `make sim`: stowed -> Preset (120, 45, 0) -> hold 60 s -> Preset (300, 75, 20)
// -> hold 60 s -> Stow.
extern const char* const kDefaultScenario;

}  // namespace sim
