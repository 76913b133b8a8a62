#include "host-sim/run.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace sim {

namespace {
double skyError(const kin::MountAngles& a, const kin::MountAngles& b) {
    return kin::directionFromAzEl(a.az, a.el).cross(kin::directionFromAzEl(b.az, b.el)).norm();
}
void writeRecord(std::FILE* f, const fw::TelemetryRecord& r, bool timings) {
    const double d = 1.0 / kin::kDeg;
    std::fprintf(f, "%.3f,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f", r.time_ns * 1e-9, fw::modeName(r.mode), r.cmd_az * d,
                 r.cmd_el * d, r.cmd_hexpol * d, r.act_az * d, r.act_el * d, r.act_hexpol * d);
    for (double v : r.len_target) std::fprintf(f, ",%.9f", v);
    for (double v : r.len_main) std::fprintf(f, ",%.9f", v);
    for (double v : r.len_aux) std::fprintf(f, ",%.9f", v);
    for (double v : r.speed_cmd) std::fprintf(f, ",%.6f", v * 1e3);
    for (double v : r.following) std::fprintf(f, ",%.3f", v * 1e6);
    std::fprintf(f, ",%u,%.6f,%.6f", r.faults, r.time_scale, r.saturation);
    if (timings) std::fprintf(f, ",%lld,%lld", static_cast<long long>(r.servo_last_ns), static_cast<long long>(r.servo_max_ns));
    std::fprintf(f, "\n");
}
}  // namespace

void writeCsvHeader(std::FILE* f, bool timings) {
    std::fprintf(f, "t_s,mode,cmd_az_deg,cmd_el_deg,cmd_hexpol_deg,act_az_deg,act_el_deg,act_hexpol_deg");
    const char* groups[] = {"len_target_m", "len_main_m", "len_aux_m", "speed_cmd_mmps", "following_um"};
    for (const char* g : groups)
        for (int i = 1; i <= 6; ++i) std::fprintf(f, ",%s_%d", g, i);
    std::fprintf(f, ",faults,time_scale,saturation");
    if (timings) std::fprintf(f, ",servo_last_ns,servo_max_ns");
    std::fprintf(f, "\n");
}

RunResult runScenario(SimBoard& board, const Scenario& sc, const RunOptions& opt) {
    RunResult res;
    fw::Controller& ctrl = board.controller();
    PhaseStats cur;
    cur.name = "start";
    size_t next = 0;
    double motion_end_s = 0;  // when the last motion ended (for 'after')
    bool was_moving = false;
    bool done = false;
    const double dt = 0.005;
    const auto wall0 = std::chrono::steady_clock::now();
    auto closePhase = [&](double now) {
        cur.duration_s = now - cur.start_s;
        cur.rms_following_m = cur.n_f ? std::sqrt(cur.sum_f2 / cur.n_f) : 0;
        cur.rms_sky_rad = cur.n_s ? std::sqrt(cur.sum_s2 / cur.n_s) : 0;
        res.phases.push_back(cur);
    };
    while (!done) {
        const double now = board.timeS();
        if (now > opt.max_time_s) { res.timed_out = true; break; }
        // Issue the scenario's commands that are due now.
        while (next < sc.steps.size()) {
            const ScenarioStep& st = sc.steps[next];
            bool due = st.timing == ScenarioStep::Timing::At ? now + 1e-9 >= st.time_s
                                                             : (!ctrl.modes().moving() && now + 1e-9 >= motion_end_s + st.time_s);
            if (!due) break;
            closePhase(now);
            cur = PhaseStats();
            cur.name = st.text;
            cur.start_s = now;
            ++next;
            if (st.kind == ScenarioStep::Kind::End) { done = true; break; }
            fw::Command c;
            if (st.kind == ScenarioStep::Kind::Preset) {
                c.kind = fw::Command::Kind::Preset;
                c.az = st.az_deg * kin::kDeg;
                c.el = st.el_deg * kin::kDeg;
                c.hexpol = st.hexpol_deg * kin::kDeg;
            } else if (st.kind == ScenarioStep::Kind::Stow) {
                c.kind = fw::Command::Kind::Stow;
            } else {
                c.kind = fw::Command::Kind::Stop;
            }
            ctrl.submit(c);
            was_moving = true;  // motion_end is re-armed once the command has been taken
            motion_end_s = 1e300;
        }
        if (done) break;
        board.step();
        if (opt.realtime) std::this_thread::sleep_until(wall0 + std::chrono::microseconds(5000ull * board.tick()));
        const fw::ServoState& s = ctrl.servo().state();
        if (cur.result.empty() && next > 0) cur.result = fw::commandResultText(ctrl.lastResult());
        // Motion end: the mode manager has no path left.
        if (was_moving && !ctrl.modes().moving()) { motion_end_s = board.timeS(); was_moving = false; }
        const Truth& t = board.truth();
        for (int i = 0; i < 6; ++i) {
            cur.max_speed_mps = std::fmax(cur.max_speed_mps, std::fabs(t.speed[i]));
            const double f = std::fabs(s.following[i]);
            cur.max_following_m = std::fmax(cur.max_following_m, f);
            cur.sum_f2 += f * f;
            ++cur.n_f;
        }
        const double e = skyError(s.commanded, t.angles);
        cur.max_sky_rad = std::fmax(cur.max_sky_rad, e);
        cur.sum_s2 += e * e;
        ++cur.n_s;
        if (t.limit_tripped) ++cur.limit_ticks;
        cur.faults |= s.faults | ctrl.safetyFaults();
        fw::TelemetryRecord rec;
        while (ctrl.telemetry().pop(rec)) {
            ++res.telemetry_records;
            if (opt.telemetry_csv) writeRecord(opt.telemetry_csv, rec, opt.csv_timings);
        }
        if (opt.progress && board.tick() % 2000 == 0)
            std::fprintf(stderr, "\r  t = %7.1f s  %-28s", board.timeS(), cur.name.c_str());
    }
    if (opt.progress) std::fprintf(stderr, "\r%60s\r", "");
    res.sim_time_s = board.timeS();
    if (!done) closePhase(board.timeS());
    (void)dt;
    return res;
}

void printSummary(std::FILE* f, const RunResult& r) {
    std::fprintf(f, "%-24s %9s %9s %10s %10s %10s %10s %7s %8s  %s\n", "phase", "dur_s", "vmax_mmps", "ferr_max_um",
                 "ferr_rms_um", "sky_max_as", "sky_rms_as", "limits", "faults", "result");
    for (const auto& p : r.phases) {
        if (p.name == "start" && p.duration_s == 0) continue;
        std::fprintf(f, "%-24s %9.2f %9.3f %10.3f %10.3f %10.3f %10.3f %7u %8x  %s\n", p.name.c_str(), p.duration_s,
                     p.max_speed_mps * 1e3, p.max_following_m * 1e6, p.rms_following_m * 1e6, p.max_sky_rad / kin::kArcsec,
                     p.rms_sky_rad / kin::kArcsec, p.limit_ticks, p.faults, p.result.empty() ? "-" : p.result.c_str());
    }
}

}  // namespace sim
