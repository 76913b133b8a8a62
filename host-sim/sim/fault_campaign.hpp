// The fault-injection campaign (`hexsim faults`) and the random soak (`hexsim soak`) of issue 8:
// every fault class injected into a sim::SimBoard at several moments, scored against docs/safety.md.
#pragma once
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace sim {

// One row of the campaign table.
struct FaultRow {
    std::string fault, moment;
    bool injectable = true;
    std::string reason;            // NOT INJECTABLE: why
    double detected_ms = -1;       // after injection; -1 = not detected
    double limit_ms = 0;           // documented detection time
    std::string cause;             // the supervisor's first cause (or the warning seen)
    std::string reaction;          // what the supervisor / controller did
    double excursion_mm = 0;       // worst true leg beyond 2.8..6.2 m
    double excursion_arcsec = 0;   // worst true El below 30 deg, |hexpol| above 30, u-joint above 52
    std::uint64_t telemetry_lost = 0;
    std::string end;               // still / stowed / moving
    bool pass = false;
    std::string why;               // failure reasons
};

// Runs every fault class at every moment. Deterministic for a seed.
// only: run only the fault classes whose name contains this text (empty: all).
std::vector<FaultRow> runFaultCampaign(std::uint64_t seed, bool progress = false, const std::string& only = "");
// The table; returns the number of rows that did not pass (NOT INJECTABLE rows count as not passed).
int printFaultTable(std::FILE* f, const std::vector<FaultRow>& rows);

struct SoakResult {
    double sim_hours = 0, wall_s = 0;
    std::uint64_t ticks = 0, commands = 0, commands_invalid = 0, commands_refused = 0;
    std::uint64_t faults_injected = 0, resets = 0, latches = 0;
    std::uint64_t resets_accepted = 0;   // latched -> clear transitions (a reset was accepted)
    std::uint64_t fault_ticks = 0;       // ticks in Fault or EStop
    std::uint64_t heap_calls_in_ticks = 0;  // fw::alloc_trap::calls() delta across SimBoard::step()
    std::uint64_t violations = 0;
    std::vector<std::string> violation_text;  // the first few
    std::map<std::string, std::uint64_t> refusals;      // command result text -> count
    std::map<std::string, std::uint64_t> first_causes;  // first cause of each latch -> count
    std::map<std::string, std::uint64_t> faults;        // injected fault class -> count
    double worst_excursion_mm = 0, worst_excursion_arcsec = 0;
    // Recovery after each injected fault that latched: the operator's reset clears the latch within
    // 10 s (the operator repeats it each second), then the jacks move again (> 1 mm) within 20 min
    // (the operator presets every 5 s until they do; a wind stow holds unstow for 10 min of calm).
    // Each one that does not is a violation.
    std::uint64_t recoveries = 0;   // latched faults after which the mount moved again
    std::uint64_t unrecovered = 0;  // latched faults after which it did not (counted in violations too)
};
// ignore_resets: the soak's Reset commands are answered Ok without reaching the controller, as a
// controller that ignores resets would (the negative control of the recovery check).
SoakResult runSoak(double hours, std::uint64_t seed, bool progress = false, bool ignore_resets = false);
void printSoak(std::FILE* f, const SoakResult& r);

}  // namespace sim
