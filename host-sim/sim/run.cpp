#include "host-sim/sim/run.hpp"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <chrono>
#include <cmath>
#include <thread>
#include "textio/number.hpp"

namespace sim {

namespace {
std::chrono::steady_clock::time_point wall0Clock() {
    static const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    return t0;
}
double skyError(const kin::MountAngles& a, const kin::MountAngles& b) {
    return kin::directionFromAzEl(a.az, a.el).cross(kin::directionFromAzEl(b.az, b.el)).norm();
}
// One CSV line built in a buffer and written with one fwrite. std::to_chars with a precision gives
// the same characters as printf's %.Nf (C++17: "as if by printf in the C locale"), several times
// faster than a fprintf per field; the default scenario's CSV is byte-identical to the fprintf one.
class CsvLine {
public:
    explicit CsvLine(std::FILE* f) : m_f(f) {}
    ~CsvLine() { flush(); }
    void num(double v, int precision, bool comma = true) {
        room();
        if (comma) *m_p++ = ',';
        m_p = std::to_chars(m_p, m_end, v, std::chars_format::fixed, precision).ptr;
    }
    void text(const char* s) {
        while (*s) {
            room();
            *m_p++ = *s++;
        }
    }
    void flush() {
        std::fwrite(m_buf, 1, static_cast<std::size_t>(m_p - m_buf), m_f);
        m_p = m_buf;
    }

private:
    // A fixed-format double is at most 309 digits + sign, point and precision: keep 400 bytes free.
    void room() {
        if (m_end - m_p < 400) flush();
    }
    std::FILE* m_f;
    char m_buf[4096];
    char* m_p = m_buf;
    char* const m_end = m_buf + sizeof m_buf;
};

void writeRecord(std::FILE* f, const fw::TelemetryRecord& r, bool timings) {
    const double d = 1.0 / kin::kDeg;
    CsvLine l(f);
    char small[64];
    l.num(r.time_ns * 1e-9, 3, false);
    l.text(",");
    l.text(fw::modeName(r.mode));
    for (double v : {r.cmd_az, r.cmd_el, r.cmd_hexpol, r.act_az, r.act_el, r.act_hexpol}) l.num(v * d, 9);
    for (double v : r.len_target) l.num(v, 9);
    for (double v : r.len_main) l.num(v, 9);
    for (double v : r.len_aux) l.num(v, 9);
    for (double v : r.speed_cmd) l.num(v * 1e3, 6);
    for (double v : r.following) l.num(v * 1e6, 3);
    std::snprintf(small, sizeof small, ",%" PRIu32, r.faults);
    l.text(small);
    l.num(r.time_scale, 6);
    l.num(r.saturation, 6);
    l.num(r.cmd_skypol * d, 9);
    l.num(r.act_skypol * d, 9);
    l.num(r.tracking_error / kin::kArcsec, 4);
    l.num(r.time_to_limit_s, 2);
    const corr::Values& c = r.corrections;
    const double as = 1.0 / kin::kArcsec;
    std::snprintf(small, sizeof small, ",0x%02x,%s", r.corrections_enabled, r.optical ? "optical" : "radio");
    l.text(small);
    for (double v : {c.del_refraction, c.daz_ot, c.del_ot, c.daz_it, c.del_it, c.daz_model, c.del_model, c.daz_tot,
                     c.del_tot})
        l.num(v * as, 4);
    for (const auto* v : {&c.dl_pitch, &c.dl_thermal, &c.dl_rotation, &c.dl_tot})
        for (double x : *v) l.num(x * 1e6, 4);
    if (timings) {
        textio::format(small, sizeof small, ",%lld,%lld", static_cast<long long>(r.servo_last_ns),
                      static_cast<long long>(r.servo_max_ns));
        l.text(small);
    }
    l.text("\n");
}
}  // namespace

void writeCsvHeader(std::FILE* f, bool timings) {
    std::fprintf(f, "t_s,mode,cmd_az_deg,cmd_el_deg,cmd_hexpol_deg,act_az_deg,act_el_deg,act_hexpol_deg");
    const char* groups[] = {"len_target_m", "len_main_m", "len_aux_m", "speed_cmd_mmps", "following_um"};
    for (const char* g : groups)
        for (int i = 1; i <= 6; ++i) std::fprintf(f, ",%s_%d", g, i);
    std::fprintf(f, ",faults,time_scale,saturation,cmd_skypol_deg,act_skypol_deg,tracking_error_as,time_to_limit_s");
    std::fprintf(f, ",corr_enabled,corr_mode,dEl_refraction_as,dAz_ot_as,dEl_ot_as,dAz_it_as,dEl_it_as,dAz_model_as,"
                    "dEl_model_as,dAz_tot_as,dEl_tot_as");
    for (const char* g : {"dL_pitch_um", "dL_thermal_um", "dL_rotation_um", "dL_tot_um"})
        for (int i = 1; i <= 6; ++i) std::fprintf(f, ",%s_%d", g, i);
    if (timings) std::fprintf(f, ",servo_last_ns,servo_max_ns");
    std::fprintf(f, "\n");
}

namespace {
double paOf(const kin::MountAngles& m) { return fw::parallacticAngleAzEl(m.az, m.el, kin::kMaunaLoa.lat_rad); }
double skypolOf(const kin::MountAngles& m) { return kin::skypol(kin::obsPol(m.az, m.hexpol), paOf(m)); }

// The raster of a `protrack raster` step: boustrophedon rows on the sky, times from t0 (UTC ns).
std::vector<fw::Command> rasterPoints(const ScenarioStep& st, std::int64_t t0) {
    std::vector<fw::Command> out;
    const int per_row = st.points / st.rows;
    int k = 0;
    for (int r = 0; r < st.rows; ++r) {
        const int n = r == st.rows - 1 ? st.points - per_row * (st.rows - 1) : per_row;
        const double el = st.el_deg + (st.rows > 1 ? st.height_deg * (r / double(st.rows - 1) - 0.5) : 0.0);
        for (int j = 0; j < n; ++j, ++k) {
            double x = st.width_deg * (n > 1 ? j / double(n - 1) - 0.5 : 0.0);
            if (r % 2) x = -x;
            fw::Command c;
            c.kind = fw::Command::Kind::ProtrackAppend;
            c.az = (st.az_deg + x / std::cos(el * kin::kDeg)) * kin::kDeg;
            c.el = el * kin::kDeg;
            c.hexpol = 0;
            c.utc_ns = t0 + static_cast<std::int64_t>(std::llround((st.lead_s + k * st.dt_s) * 1e9));
            out.push_back(c);
        }
    }
    return out;
}

fw::Command commandOf(const ScenarioStep& st, fw::Source src, std::int64_t utc_now) {
    fw::Command c;
    c.source = src;
    const double d = kin::kDeg;
    switch (st.kind) {
        case ScenarioStep::Kind::Preset:
            c.kind = fw::Command::Kind::Preset;
            c.az = st.az_deg * d;
            c.el = st.el_deg * d;
            c.hexpol = st.hexpol_deg * d;
            break;
        case ScenarioStep::Kind::Stow: c.kind = fw::Command::Kind::Stow; break;
        case ScenarioStep::Kind::Neutral: c.kind = fw::Command::Kind::Neutral; break;
        case ScenarioStep::Kind::Local: c.kind = fw::Command::Kind::SetLocal; c.source = fw::Source::Local; break;
        case ScenarioStep::Kind::Remote: c.kind = fw::Command::Kind::SetRemote; c.source = fw::Source::Local; break;
        case ScenarioStep::Kind::Track:
            c.pol = st.skypol ? fw::PolMode::SkypolConst : fw::PolMode::HexpolConst;
            c.pol_value = st.pol_deg * d;
            if (st.target == ScenarioStep::Target::RaDec) {
                c.kind = fw::Command::Kind::TrackRaDec;
                c.ra = st.a_deg * d;
                c.dec = st.b_deg * d;
                c.pmra_masyr = st.pmra_masyr;
                c.pmdec_masyr = st.pmdec_masyr;
            } else if (st.target == ScenarioStep::Target::HaDec) {
                c.kind = fw::Command::Kind::TrackHaDec;
                c.ha = st.a_deg * d;
                c.dec = st.b_deg * d;
            } else {
                c.kind = fw::Command::Kind::TrackAzEl;
                c.az = st.a_deg * d;
                c.el = st.b_deg * d;
            }
            break;
        case ScenarioStep::Kind::Offset:
            c.kind = fw::Command::Kind::Offsets;
            c.az = st.daz_as * kin::kArcsec;
            c.el = st.del_as * kin::kArcsec;
            c.hexpol = st.hexpol_deg * d;
            break;
        case ScenarioStep::Kind::ProtrackClear: c.kind = fw::Command::Kind::ProtrackClear; break;
        case ScenarioStep::Kind::ProtrackStart: c.kind = fw::Command::Kind::ProtrackStart; break;
        case ScenarioStep::Kind::ProtrackPoint:
            c.kind = fw::Command::Kind::ProtrackAppend;
            c.utc_ns = utc_now + static_cast<std::int64_t>(std::llround(st.t_s * 1e9));
            c.az = st.az_deg * d;
            c.el = st.el_deg * d;
            c.hexpol = st.hexpol_deg * d;
            break;
        default: c.kind = fw::Command::Kind::Stop; break;
    }
    return c;
}
}  // namespace

RunResult runScenario(SimBoard& board, const Scenario& sc, const RunOptions& opt) {
    RunResult res;
    fw::Controller& ctrl = board.controller();
    PhaseStats cur;
    cur.name = "start";
    size_t next = 0;
    double motion_end_s = 0;  // when the last motion ended (for 'after')
    bool was_moving = false;
    bool done = false;
    fw::Source source = fw::Source::Local;
    const std::int64_t utc0 = board.clock().utcNs() - static_cast<std::int64_t>(board.tick()) * fw::kTickNs;
    // Protrack streaming: points waiting, and how many of the current chunk are still to go.
    std::vector<fw::Command> pending;
    size_t pending_next = 0;
    int chunk = 0, chunk_left = 0;
    std::uint32_t id = 0, taken_before = 0, rejected_before = 0;
    std::uint32_t step_id = 0;      // id of the last scenario command (its result goes in the phase)
    const ScenarioStep* step = nullptr;  // that command
    double tracking_since = -1;     // s: when the current tracking (after the join) began
    fw::ModeEvent last_event = fw::ModeEvent::None;
    std::int64_t last_event_utc = 0;
    auto closePhase = [&](double now) {
        cur.duration_s = now - cur.start_s;
        cur.rms_following_m = cur.n_f ? std::sqrt(cur.sum_f2 / cur.n_f) : 0;
        cur.rms_sky_rad = cur.n_s ? std::sqrt(cur.sum_s2 / cur.n_s) : 0;
        cur.trk_rms_rad = cur.n_t ? std::sqrt(cur.sum_t2 / cur.n_t) : 0;
        cur.skypol_rms_rad = cur.n_t ? std::sqrt(cur.sum_p2 / cur.n_t) : 0;
        cur.trk_s = cur.n_t * fw::kTickS;
        if (cur.n_m) {
            const double n = static_cast<double>(cur.n_m);
            cur.mt_ferr_rms_m = std::sqrt(cur.sum_mf2 / (6 * n));
            cur.mt_seen_rms_rad = std::sqrt(cur.sum_ms2 / n);
            cur.mt_unseen_rms_rad = std::sqrt(cur.sum_mu2 / n);
            cur.mt_unseen_len_rms_m = std::sqrt(cur.sum_ml2 / (6 * n));
            for (int i = 0; i < 6; ++i) cur.mt_unseen_len_mean_m[i] = cur.sum_ml[i] / n;
        }
        if (cur.n_s && cur.mech) cur.wind_mean_mps = cur.sum_wind / cur.n_s;
        res.phases.push_back(cur);
    };
    while (!done) {
        const double now = board.timeS();
        if (now > opt.max_time_s) { res.timed_out = true; break; }
        // Issue the scenario's commands that are due now.
        while (next < sc.steps.size()) {
            const ScenarioStep& st = sc.steps[next];
            bool due = st.timing == ScenarioStep::Timing::At ? now + 1e-9 >= st.time_s
                                                             : (!ctrl.modes().moving() && !ctrl.commandPending() && now + 1e-9 >= motion_end_s + st.time_s);
            if (!due) break;
            closePhase(now);
            cur = PhaseStats();
            cur.name = st.text;
            cur.start_s = now;
            ++next;
            if (st.kind == ScenarioStep::Kind::End) { done = true; break; }
            if (st.kind == ScenarioStep::Kind::Wind) {  // the simulated weather, not a controller command
                board.setWind(st.wind_mps, st.wind_from_deg);
                cur.result = "ok";
                continue;
            }
            if (st.kind == ScenarioStep::Kind::ClockStep) {  // CLOCK_REALTIME steps (NTP, PTP), not a command
                board.clock().setUtc(board.clock().utcNs() + std::llround(st.clock_step_s * 1e9));
                cur.result = "ok";
                continue;
            }
            if (st.kind == ScenarioStep::Kind::ProtrackRaster) {
                std::vector<fw::Command> pts = rasterPoints(st, board.clock().utcNs());
                for (auto& c : pts) c.source = source;
                pending.insert(pending.end(), pts.begin(), pts.end());
                chunk = st.chunk;
                cur.result = "streaming " + std::to_string(pts.size()) + " points in chunks of " + std::to_string(chunk);
                continue;
            }
            fw::Command c = commandOf(st, source, board.clock().utcNs());
            if (st.kind == ScenarioStep::Kind::Local) source = fw::Source::Local;
            if (st.kind == ScenarioStep::Kind::Remote) source = fw::Source::Remote;
            c.id = step_id = ++id;
            step = &st;
            ctrl.submit(c);
            was_moving = true;  // motion_end is re-armed once the command has been taken
            motion_end_s = 1e300;
        }
        if (done) break;
        // Stream protrack points as a TCS would: a new chunk when fewer than two chunks are ahead.
        if (chunk_left == 0 && pending_next < pending.size() &&
            ctrl.modes().protrack().size() + chunk <= std::min(3 * chunk, fw::ProtrackStack::kCapacity))
            chunk_left = chunk;
        while (chunk_left > 0 && pending_next < pending.size()) {
            fw::Command c = pending[pending_next];
            c.id = ++id;
            if (!ctrl.submit(c)) break;  // queue full: the rest next tick
            ++pending_next;
            --chunk_left;
            ++res.points_sent;
        }
        taken_before = ctrl.commandsTaken();
        rejected_before = ctrl.commandsRejected();
        board.step();
        if (opt.realtime) std::this_thread::sleep_until(wall0Clock() + std::chrono::microseconds(5000ull * board.tick()));
        if (ctrl.commandsTaken() != taken_before) {
            const std::uint32_t rej = ctrl.commandsRejected() - rejected_before;
            if (ctrl.lastResultId() == step_id && cur.result.empty()) {
                cur.result = fw::commandResultText(ctrl.lastResult());
                if (ctrl.lastResult() != fw::CommandResult::Ok && step)
                    res.refusals.push_back(RunRefusal{step->line, step->text, cur.result});
            }
            if (ctrl.lastResultId() != step_id) res.points_rejected += rej;
        }
        const fw::ServoState& s = ctrl.servo().state();
        // Motion end: the mode manager has no path left.
        if (was_moving && !ctrl.modes().moving() && !ctrl.commandPending()) { motion_end_s = board.timeS(); was_moving = false; }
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
        const fw::Mode m = ctrl.modes().mode();
        const bool tracking = (m == fw::Mode::Track || m == fw::Mode::Protrack) && !ctrl.modes().joining();
        if (!tracking) tracking_since = -1;
        else if (tracking_since < 0) tracking_since = board.timeS();
        if (tracking && board.timeS() - tracking_since >= 1.0) {
            cur.trk_max_rad = std::fmax(cur.trk_max_rad, e);
            cur.sum_t2 += e * e;
            const double p = std::fabs(kin::wrapPi(skypolOf(s.commanded) - skypolOf(t.angles)));
            cur.skypol_max_rad = std::fmax(cur.skypol_max_rad, p);
            cur.sum_p2 += p * p;
            ++cur.n_t;
        }
        if (ctrl.modes().lastEvent() != last_event || ctrl.modes().lastEventUtc() != last_event_utc) {
            last_event = ctrl.modes().lastEvent();
            last_event_utc = ctrl.modes().lastEventUtc();
            RunEvent ev;
            ev.t_s = (last_event_utc - utc0) * 1e-9;
            ev.text = fw::modeEventText(last_event);
            if (last_event == fw::ModeEvent::ElevationLimit || last_event == fw::ModeEvent::HexpolLimit) {
                const double ttl = ctrl.modes().predictedTimeToLimit();
                ev.predicted_limit_s = ttl >= 0 ? (ctrl.modes().trackStartUtc() - utc0) * 1e-9 + ttl : -1;
                ev.actual_limit_s = (ctrl.modes().limitCrossingUtc() - utc0) * 1e-9;
            }
            res.events.push_back(ev);
        }
        if (t.mech) {
            cur.mech = true;
            bool sat = false;
            for (int i = 0; i < 6; ++i) {
                cur.torque_max_nm = std::fmax(cur.torque_max_nm, t.torque_nm[i]);
                sat = sat || t.torque_nm[i] >= 0.999 * board.plants()[i].torqueLimitNm();
            }
            cur.torque_limit_nm = board.plants()[0].torqueLimitNm();
            if (sat) ++cur.saturated_ticks;
            cur.wind_max_mps = std::fmax(cur.wind_max_mps, t.wind_mps);
            cur.sum_wind += t.wind_mps;
            if (tracking && board.timeS() - tracking_since >= 1.0) {
                const double es = skyError(s.commanded, t.believed), eu = skyError(t.believed, t.angles);
                cur.mt_seen_max_rad = std::fmax(cur.mt_seen_max_rad, es);
                cur.mt_unseen_max_rad = std::fmax(cur.mt_unseen_max_rad, eu);
                cur.sum_ms2 += es * es;
                cur.sum_mu2 += eu * eu;
                for (int i = 0; i < 6; ++i) {
                    const double fe = std::fabs(s.following[i]), ul = t.unseen_m[i];
                    cur.mt_ferr_max_m = std::fmax(cur.mt_ferr_max_m, fe);
                    cur.sum_mf2 += fe * fe;
                    cur.mt_unseen_len_max_m = std::fmax(cur.mt_unseen_len_max_m, std::fabs(ul));
                    cur.mt_torque_max_nm = std::fmax(cur.mt_torque_max_nm, t.torque_nm[i]);
                    cur.sum_ml2 += ul * ul;
                    cur.sum_ml[i] += ul;
                }
                ++cur.n_m;
            }
        }
        if (t.limit_tripped) ++cur.limit_ticks;
        cur.faults |= s.faults | ctrl.safetyFaults();
        fw::TelemetryRecord rec;
        while (ctrl.telemetry().pop(rec)) {
            ++res.telemetry_records;
            if (opt.telemetry_csv) writeRecord(opt.telemetry_csv, rec, opt.csv_timings);
        }
        if (opt.progress && board.tick() % 2000 == 0)
            textio::print(stderr, "\r  t = %7.1f s  %-28s", board.timeS(), cur.name.c_str());
    }
    if (opt.progress) std::fprintf(stderr, "\r%60s\r", "");
    res.sim_time_s = board.timeS();
    if (!done) closePhase(board.timeS());
    return res;
}

void printSummary(std::FILE* f, const RunResult& r) {
    std::fprintf(f, "%-30s %9s %9s %10s %10s %10s %10s %7s %8s %9s %9s %9s  %s\n", "phase", "dur_s", "vmax_mmps",
                 "ferr_max_um", "ferr_rms_um", "sky_max_as", "sky_rms_as", "limits", "faults", "trk_rms_as",
                 "trk_max_as", "skyp_rms_as", "result");
    for (const auto& p : r.phases) {
        if (p.name == "start" && p.duration_s == 0) continue;
        char trk[3][16] = {"-", "-", "-"};
        if (p.n_t) {
            textio::format(trk[0], sizeof trk[0], "%.4f", p.trk_rms_rad / kin::kArcsec);
            textio::format(trk[1], sizeof trk[1], "%.4f", p.trk_max_rad / kin::kArcsec);
            textio::format(trk[2], sizeof trk[2], "%.4f", p.skypol_rms_rad / kin::kArcsec);
        }
        textio::print(f, "%-30s %9.2f %9.3f %10.3f %10.3f %10.3f %10.3f %7" PRIu32 " %8" PRIx32 " %9s %9s %9s  %s\n", p.name.c_str(),
                     p.duration_s, p.max_speed_mps * 1e3, p.max_following_m * 1e6, p.rms_following_m * 1e6,
                     p.max_sky_rad / kin::kArcsec, p.rms_sky_rad / kin::kArcsec, p.limit_ticks, p.faults, trk[0], trk[1],
                     trk[2], p.result.empty() ? "-" : p.result.c_str());
    }
    for (const auto& e : r.events) {
        textio::print(f, "event at %.3f s: %s", e.t_s, e.text.c_str());
        if (e.actual_limit_s >= 0)
            textio::print(f, " (limit crossing of the track at %.3f s; predicted at the start: %.3f s)", e.actual_limit_s,
                         e.predicted_limit_s);
        std::fprintf(f, "\n");
    }
    if (r.points_sent) std::fprintf(f, "protrack: %" PRIu32 " points streamed, %" PRIu32 " rejected\n", r.points_sent, r.points_rejected);
}

void printPlantSummary(std::FILE* f, const RunResult& r) {
    bool any = false;
    for (const auto& p : r.phases) any = any || p.mech;
    if (!any) return;
    std::fprintf(f, "\nplant (tracking window as trk_*: following error; sky error seen by the encoders / unseen; unseen jack length)\n");
    std::fprintf(f, "%-30s %9s %9s %9s %9s %9s %9s %9s %9s %9s %9s %8s %8s %9s %9s\n", "phase", "wind_mean", "wind_max",
                 "ferr_rms", "ferr_max", "seen_rms", "seen_max", "unsn_rms", "unsn_max", "uLen_rms", "uLen_max",
                 "tq_trk", "tq_max", "tq_limit", "sat_ticks");
    std::fprintf(f, "%-30s %9s %9s %9s %9s %9s %9s %9s %9s %9s %9s %8s %8s %9s %9s\n", "", "m/s", "m/s", "um", "um", "as",
                 "as", "as", "as", "um", "um", "Nm", "Nm", "Nm", "");
    for (const auto& p : r.phases) {
        if (!p.mech) continue;
        char c[9][16];
        const double v[9] = {p.mt_ferr_rms_m * 1e6, p.mt_ferr_max_m * 1e6, p.mt_seen_rms_rad / kin::kArcsec,
                             p.mt_seen_max_rad / kin::kArcsec, p.mt_unseen_rms_rad / kin::kArcsec,
                             p.mt_unseen_max_rad / kin::kArcsec, p.mt_unseen_len_rms_m * 1e6, p.mt_unseen_len_max_m * 1e6, p.mt_torque_max_nm};
        for (int k = 0; k < 9; ++k) {
            if (p.n_m) textio::format(c[k], sizeof c[k], "%.3f", v[k]);
            else std::snprintf(c[k], sizeof c[k], "-");
        }
        textio::print(f, "%-30s %9.2f %9.2f %9s %9s %9s %9s %9s %9s %9s %9s %8s %8.2f %9.2f %9" PRIu32 "\n", p.name.c_str(),
                     p.wind_mean_mps, p.wind_max_mps, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], p.torque_max_nm,
                     p.torque_limit_nm, p.saturated_ticks);
    }
}

}  // namespace sim
