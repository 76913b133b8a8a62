// One hexsim run: a scenario driven through the SimBoard, per-phase statistics, telemetry CSV.
// Used by `hexsim run` and by the closed-loop tests.
#pragma once
#include <cstdio>
#include <string>
#include <vector>
#include "host-sim/sim/scenario.hpp"
#include "host-sim/sim/sim_board.hpp"

namespace sim {

struct PhaseStats {
    std::string name;
    double start_s = 0, duration_s = 0;
    double max_speed_mps = 0;
    double max_following_m = 0, rms_following_m = 0;
    double max_sky_rad = 0, rms_sky_rad = 0;  // commanded vs true pointing
    std::uint32_t limit_ticks = 0;
    std::uint32_t faults = 0;
    std::string result;                       // command result (ok or the refusal)
    // Tracking (Star-track / Protrack after the join and 1 s of settling): commanded vs true.
    double trk_max_rad = 0, trk_rms_rad = 0, skypol_max_rad = 0, skypol_rms_rad = 0;
    double trk_s = 0;                         // s of tracking scored
    // Realistic plant (Truth::mech): while tracking (as trk_*), the servo's following error, the sky
    // error split into what the encoders see (their pose vs commanded) and what they cannot (true vs
    // their pose), and the unseen jack length; over the whole phase the peak motor torque.
    bool mech = false;
    double mt_ferr_max_m = 0, mt_ferr_rms_m = 0;
    double mt_seen_max_rad = 0, mt_seen_rms_rad = 0, mt_unseen_max_rad = 0, mt_unseen_rms_rad = 0;
    double mt_unseen_len_max_m = 0, mt_unseen_len_rms_m = 0, mt_unseen_len_mean_m[6] = {};
    double mt_torque_max_nm = 0;  // peak motor torque while tracking
    double torque_max_nm = 0, torque_limit_nm = 0, wind_max_mps = 0, wind_mean_mps = 0;
    std::uint32_t saturated_ticks = 0;
    // accumulators
    double sum_f2 = 0, sum_s2 = 0, sum_t2 = 0, sum_p2 = 0;
    std::uint64_t n_f = 0, n_s = 0, n_t = 0;
    double sum_mf2 = 0, sum_ms2 = 0, sum_mu2 = 0, sum_ml2 = 0, sum_wind = 0, sum_ml[6] = {};
    std::uint64_t n_m = 0;
};

struct RunOptions {
    std::FILE* telemetry_csv = nullptr;  // 10 Hz records when set
    bool csv_timings = false;            // include task timings (not deterministic)
    double max_time_s = 7200;            // guard against a scenario that never ends
    bool progress = false;               // a progress line on stderr
    bool realtime = false;               // pace each 5 ms tick to the wall clock
};

// A mode event seen during the run (arrival, stop, limit stop, protrack end) with what was predicted.
struct RunEvent {
    double t_s = 0;
    std::string text;
    double predicted_limit_s = -1;  // limit stops: UTC of the predicted crossing - run start (s)
    double actual_limit_s = -1;     // limit stops: UTC at which the track crossed the limit - run start (s)
};

// A scenario command the controller refused (its CommandResult).
struct RunRefusal {
    int line = 0;         // in the scenario file
    std::string command;  // as written
    std::string reason;
};

struct RunResult {
    std::vector<PhaseStats> phases;
    std::vector<RunEvent> events;
    std::uint32_t points_sent = 0, points_rejected = 0;  // protrack streaming
    double sim_time_s = 0;
    std::uint64_t telemetry_records = 0;
    bool timed_out = false;
    std::vector<RunRefusal> refusals;
};

RunResult runScenario(SimBoard& board, const Scenario& sc, const RunOptions& opt);
void writeCsvHeader(std::FILE* f, bool timings);
void printSummary(std::FILE* f, const RunResult& r);
// The realistic plant's table (nothing when no phase has plant figures).
void printPlantSummary(std::FILE* f, const RunResult& r);

}  // namespace sim
