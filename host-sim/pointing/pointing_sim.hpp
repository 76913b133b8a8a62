// The simulated pointing run: stars on a spiral from high to low elevation, evenly in solid angle
// over El 30-90 deg; the simulated mount (SimBoard) preset to each at each hexpol; the CCD offset of
// the star from the OT's true line of sight (pointing_errors.hpp) plus noise (docs/pointing.md).
#pragma once
#include <string>
#include <utility>
#include <vector>
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/pointing/pointing_run.hpp"

namespace sim {

// N directions (az, el rad) evenly in solid angle over El el_min..90 deg on a Saff-Kuijlaars spiral,
// from the zenith down.
std::vector<std::pair<double, double>> spiralStars(int n, double el_min_deg = 30.0);

struct PointingRunOptions {
    int stars = 100;
    std::vector<double> hexpol_deg = {0.0};
    unsigned seed = 1;                // measurement noise
    unsigned plant_seed = 1;          // the mount's random errors (u-joints, pitch): the same mount for every run
    PointingErrors errors;
    std::string set_text;             // correction set loaded into the ACU; empty: pointingBaseSet()
    double settle_s = 1.0;            // wait after each Preset before the exposure
    std::string utc0 = "2024-06-01T08:00:00";
};
struct PointingRunStats {
    int presets = 0, rejected = 0;
    double sim_time_s = 0, wall_s = 0;
};
bool simulatePointingRun(const PointingRunOptions& opt, PointingRun& out, PointingRunStats& stats, std::string& err);

}  // namespace sim
