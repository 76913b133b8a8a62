// Simulated pointing run (docs/pointing.md).
#include "host-sim/pointing/pointing_sim.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <erfa.h>

#include "host-sim/pointing/pointing_fit.hpp"
#include "host-sim/sim_board.hpp"
#include "kinematics/mount.hpp"

namespace sim {
namespace {
using kin::kDeg;
using kin::kPi;
constexpr double kLatDeg = 19.536, kLonDeg = -155.576;  // Mauna Loa (DESIGN.md)
}  // namespace

std::vector<std::pair<double, double>> spiralStars(int n, double el_min_deg) {
    std::vector<std::pair<double, double>> out;
    const double s0 = std::sin(el_min_deg * kDeg);
    const double m = 2.0 * n / (1.0 - s0);  // points the same density would put on the whole sphere
    double phi = 0;
    for (int i = 0; i < n; ++i) {
        const double h = 1.0 - (1.0 - s0) * (i + 0.5) / n;  // sin El, equal-area steps
        if (i > 0) phi += 3.6 / std::sqrt(m) / std::sqrt(1.0 - h * h);
        out.emplace_back(kin::wrap2pi(phi), std::asin(h));
    }
    return out;
}

bool simulatePointingRun(const PointingRunOptions& opt, PointingRun& out, PointingRunStats& stats, std::string& err) {
    if (opt.stars < 10 || opt.stars > 2000) { err = "--stars must be 10..2000"; return false; }
    if (opt.hexpol_deg.empty()) { err = "no hexpol values"; return false; }
    for (double h : opt.hexpol_deg)
        if (!(std::fabs(h) <= 30.0)) { err = "hexpol values must be within +-30 deg"; return false; }
    int y, mo, d, hh, mi;
    double sec;
    double jd1, jd2;
    if (std::sscanf(opt.utc0.c_str(), "%d-%d-%dT%d:%d:%lf", &y, &mo, &d, &hh, &mi, &sec) != 6 ||
        eraDtf2d("UTC", y, mo, d, hh, mi, sec, &jd1, &jd2) < 0) {
        err = "bad start UTC '" + opt.utc0 + "'";
        return false;
    }
    const PlantErrors plant = makePlantErrors(opt.errors, opt.plant_seed);
    SimConfig cfg;
    cfg.true_geometry = plant.true_geometry;
    cfg.plant_jack_errors = &plant.jack;
    cfg.plant_temperature_k = plant.temperature_k;
    cfg.real_cpu_timer = false;
    SimBoard board(cfg);
    std::string set_text = opt.set_text;
    if (set_text.empty()) set_text = formatSet(*pointingBaseSet());
    corr::ParseError pe;
    if (!board.corrections().load(set_text.data(), set_text.size(), pe)) {
        err = "correction set line " + std::to_string(pe.line) + ": " + pe.reason;
        return false;
    }
    if (!board.init()) { err = "the simulated controller could not establish its position"; return false; }
    corr::CorrectionSet probe;
    corr::parseCorrectionSet(set_text.data(), set_text.size(), probe, pe);
    board.controller().servo().setSwitches(probe.defaults);

    PointingRun run;
    run.gamma_deg = opt.errors.gamma_deg;
    char buf[160];
    run.header.emplace_back("generator", "hexsim pointing-run");
    run.header.emplace_back("seed", std::to_string(opt.seed));
    run.header.emplace_back("plant_seed", std::to_string(opt.plant_seed));
    run.header.emplace_back("stars", std::to_string(opt.stars));
    std::snprintf(buf, sizeof buf, "%.6f,%.6f", kLatDeg, kLonDeg);
    run.header.emplace_back("site_lat_lon_deg", buf);
    run.header.emplace_back("acu_set", probe.label);
    // Whether the ACU already corrects the OT collimation (a verification run): then the injected
    // collimation is not what the run's fit should recover.
    run.header.emplace_back("acu_corrects_ot",
                            probe.defaults.mode == corr::Mode::Optical && probe.defaults.on(corr::kOt) ? "1" : "0");
    // What the OT fit should recover (docs/pointing.md): the OT tilt plus the fixed axis tilt of the
    // u-joint errors, over every pose of the run (the joint fit uses them all; eq. (2) only hexpol 0).
    const auto stars = spiralStars(opt.stars);
    {
        std::vector<kin::MountAngles> poses;
        for (const auto& st : stars)
            for (double hp_deg : opt.hexpol_deg) {
                kin::MountAngles m;
                m.az = st.first;
                m.el = st.second;
                m.hexpol = hp_deg * kDeg;
                poses.push_back(m);
            }
        EffectiveCollimation ec;
        if (!effectiveCollimation(opt.errors, plant.true_geometry, poses, ec, err)) return false;
        const double am = kDeg / 60.0;
        auto put = [&](const char* k, double v) {
            std::snprintf(buf, sizeof buf, "%.6f", v);
            run.header.emplace_back(k, buf);
        };
        put("injected_ot_amplitude_arcmin", ec.otAmplitude() / am);
        put("injected_ot_phase_deg", ec.otPhase() / kDeg);
        put("injected_axis_tilt_arcmin", ec.axisAmplitude() / am);
        put("injected_axis_spread_arcmin", ec.axis_spread / am);
        put("injected_effective_amplitude_arcmin", ec.amplitude() / am);
        put("injected_effective_phase_deg", ec.phase() / kDeg);
        put("injected_c_az_arcmin", ec.cAz(opt.errors) / am);
        put("injected_c_el_arcmin", ec.cEl(opt.errors) / am);
        put("injected_axis_c_az_arcmin", -ec.sky_xi / am);
        put("injected_axis_c_el_arcmin", -ec.sky_eta / am);
    }
    std::mt19937 rng(opt.seed);
    std::normal_distribution<double> noise(0.0, opt.errors.noise_arcsec);
    const auto wall0 = std::chrono::steady_clock::now();
    const double max_preset_s = 600.0;
    for (size_t si = 0; si < stars.size(); ++si) {
        for (double hp_deg : opt.hexpol_deg) {
            fw::Command c;
            c.kind = fw::Command::Kind::Preset;
            c.az = stars[si].first;
            c.el = stars[si].second;
            c.hexpol = hp_deg * kDeg;
            board.controller().submit(c);
            ++stats.presets;
            // Let the comms task take the command, then wait for the path to end and settle.
            for (int i = 0; i < 200 && !board.controller().modes().moving(); ++i) board.step();
            const double t0 = board.timeS();
            while (board.controller().modes().moving() && board.timeS() - t0 < max_preset_s) board.step();
            // The path can end before the jacks do (they catch up at their speed limit): wait for them.
            auto still = [&] {
                const fw::ServoState& s = board.controller().servo().state();
                for (int i = 0; i < 6; ++i)
                    if (std::fabs(board.truth().speed[i]) > 1e-6 || std::fabs(s.following[i]) > 1e-6) return false;
                return true;
            };
            while (!still() && board.timeS() - t0 < max_preset_s) board.step();
            const int settle = static_cast<int>(opt.settle_s / 0.005);
            for (int i = 0; i < settle; ++i) board.step();
            // A latched fault stops the mount where it is: every later image would be garbage.
            if (board.controller().safetyFaults() != 0) {
                std::snprintf(buf, sizeof buf, "the simulated controller latched faults 0x%x at star %zu (hexpol %g deg)",
                              static_cast<unsigned>(board.controller().safetyFaults()), si + 1, hp_deg);
                err = buf;
                return false;
            }
            if (board.controller().lastResult() != fw::CommandResult::Ok) {
                ++stats.rejected;
                continue;
            }
            const fw::ServoState& st = board.controller().servo().state();
            const Truth& tr = board.truth();
            kin::Vec3 los, cx, cy;
            otLineOfSight(opt.errors, board.trueGeometry(), tr.pose, st.actual.az, st.actual.el, st.actual.hexpol, los,
                          cx, cy);
            const kin::Vec3 star = kin::directionFromAzEl(c.az, c.el);
            const kin::Vec3 g = star / star.dot(los) - los;  // gnomonic offset on the CCD
            PointingRow r;
            const double jd = jd2 + board.timeS() / 86400.0;
            int ymdf[4];
            eraD2dtf("UTC", 0, jd1, jd, &y, &mo, &d, ymdf);
            std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d", y, mo, d, ymdf[0], ymdf[1], ymdf[2]);
            r.utc = buf;
            std::snprintf(buf, sizeof buf, "S%03zu", si + 1);
            r.star = buf;
            double ha, dec;
            eraAe2hd(c.az, c.el, kLatDeg * kDeg, &ha, &dec);
            const double lst = eraGmst06(jd1, jd, jd1, jd) + kLonDeg * kDeg;  // UTC for UT1 and TT: informational
            r.ra_h = eraAnp(lst - ha) / kDeg / 15.0;
            r.dec_deg = dec / kDeg;
            r.az_deg = kin::wrap2pi(st.actual.az) / kDeg;
            if (r.az_deg >= 360.0) r.az_deg = 0.0;
            r.el_deg = st.actual.el / kDeg;
            r.hexpol_deg = st.actual.hexpol / kDeg;
            r.dx_arcsec = g.dot(cx) / kin::kArcsec + noise(rng);
            r.dy_arcsec = g.dot(cy) / kin::kArcsec + noise(rng);
            run.rows.push_back(r);
        }
    }
    stats.sim_time_s = board.timeS();
    stats.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (run.rows.empty()) { err = "every Preset was rejected"; return false; }
    out = std::move(run);
    return true;
}

}  // namespace sim
