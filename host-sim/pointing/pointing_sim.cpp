// Simulated pointing run (docs/pointing.md).
#include "host-sim/pointing/pointing_sim.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <erfa.h>

#include "host-sim/pointing/pointing_fit.hpp"
#include "host-sim/sim/sim_board.hpp"
#include "kinematics/mount.hpp"

namespace sim {
namespace {
using kin::kDeg;
using kin::kPi;
constexpr double kLatDeg = 19.536, kLonDeg = -155.576;  // Mauna Loa, the default site (docs/sky.md)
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

namespace {
constexpr double kArcminS = kDeg / 60.0;

bool validOptions(const PointingRunOptions& opt, double& jd1, double& jd2, std::string& err) {
    if (opt.stars < 10 || opt.stars > 2000) { err = "--stars must be 10..2000"; return false; }
    if (opt.hexpol_deg.empty()) { err = "no hexpol values"; return false; }
    for (double h : opt.hexpol_deg)
        if (!(std::fabs(h) <= 30.0)) { err = "hexpol values must be within +-30 deg"; return false; }
    int y, mo, d, hh, mi;
    double sec;
    if (std::sscanf(opt.utc0.c_str(), "%d-%d-%dT%d:%d:%lf", &y, &mo, &d, &hh, &mi, &sec) != 6 ||
        eraDtf2d("UTC", y, mo, d, hh, mi, sec, &jd1, &jd2) < 0) {
        err = "bad start UTC '" + opt.utc0 + "'";
        return false;
    }
    return true;
}

// The run's header: what was simulated, and the truth the fit should recover (docs/pointing.md): the OT
// tilt plus the fixed axis tilt of the u-joint errors over every pose of the run, and the constants.
bool runHeader(const PointingRunOptions& opt, const PlantErrors& plant, const corr::CorrectionSet& probe,
               const std::vector<std::pair<double, double>>& stars, PointingRun& run, std::string& err) {
    char buf[160];
    run.gamma_deg = opt.errors.gamma_deg;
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
    auto put = [&](const char* k, double v) {
        std::snprintf(buf, sizeof buf, "%.6f", v);
        run.header.emplace_back(k, buf);
    };
    put("injected_ot_amplitude_arcmin", ec.otAmplitude() / kArcminS);
    put("injected_ot_phase_deg", ec.otPhase() / kDeg);
    put("injected_axis_tilt_arcmin", ec.axisAmplitude() / kArcminS);
    put("injected_axis_spread_arcmin", ec.axis_spread / kArcminS);
    put("injected_effective_amplitude_arcmin", ec.amplitude() / kArcminS);
    put("injected_effective_phase_deg", ec.phase() / kDeg);
    put("injected_c_az_arcmin", ec.cAz(opt.errors) / kArcminS);
    put("injected_c_el_arcmin", ec.cEl(opt.errors) / kArcminS);
    put("injected_axis_c_az_arcmin", -ec.sky_xi / kArcminS);
    put("injected_axis_c_el_arcmin", -ec.sky_eta / kArcminS);
    return true;
}

// One Preset: submitted, the path run to its end, the jacks waited for (the path can end before they
// do: they catch up at their speed limit), then settle_s more.
void presetAndSettle(SimBoard& board, const fw::Command& c, double settle_s) {
    const double max_preset_s = 600.0;
    board.controller().submit(c);
    // Let the comms task take the command, then wait for the path to end and settle.
    for (int i = 0; i < 200 && !board.controller().modes().moving(); ++i) board.step();
    const double t0 = board.timeS();
    while (board.controller().modes().moving() && board.timeS() - t0 < max_preset_s) board.step();
    auto still = [&] {
        const fw::ServoState& s = board.controller().servo().state();
        for (int i = 0; i < 6; ++i)
            if (std::fabs(board.truth().speed[i]) > 1e-6 || std::fabs(s.following[i]) > 1e-6) return false;
        return true;
    };
    while (!still() && board.timeS() - t0 < max_preset_s) board.step();
    const int settle = static_cast<int>(settle_s / 0.005);
    for (int i = 0; i < settle; ++i) board.step();
}

// The image: the star's gnomonic offset from the OT's true line of sight on the CCD axes, plus noise.
PointingRow imageRow(const PointingRunOptions& opt, SimBoard& board, const fw::Command& c, size_t star, double jd1,
                     double jd2, std::mt19937& rng, std::normal_distribution<double>& noise) {
    const fw::ServoState& st = board.controller().servo().state();
    kin::Vec3 los, cx, cy;
    otLineOfSight(opt.errors, board.trueGeometry(), board.truth().pose, st.actual.az, st.actual.el, st.actual.hexpol,
                  los, cx, cy);
    const kin::Vec3 dir = kin::directionFromAzEl(c.az, c.el);
    const kin::Vec3 g = dir / dir.dot(los) - los;  // gnomonic offset on the CCD
    PointingRow r;
    char buf[64];
    const double jd = jd2 + board.timeS() / 86400.0;
    int y, mo, d, ymdf[4];
    eraD2dtf("UTC", 0, jd1, jd, &y, &mo, &d, ymdf);
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d", y, mo, d, ymdf[0], ymdf[1], ymdf[2]);
    r.utc = buf;
    std::snprintf(buf, sizeof buf, "S%03zu", star + 1);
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
    return r;
}
}  // namespace

bool simulatePointingRun(const PointingRunOptions& opt, PointingRun& out, PointingRunStats& stats, std::string& err) {
    double jd1, jd2;
    if (!validOptions(opt, jd1, jd2, err)) return false;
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
    const auto stars = spiralStars(opt.stars);
    PointingRun run;
    if (!runHeader(opt, plant, probe, stars, run, err)) return false;
    std::mt19937 rng(opt.seed);
    std::normal_distribution<double> noise(0.0, opt.errors.noise_arcsec);
    const auto wall0 = std::chrono::steady_clock::now();
    for (size_t si = 0; si < stars.size(); ++si) {
        for (double hp_deg : opt.hexpol_deg) {
            fw::Command c;
            c.kind = fw::Command::Kind::Preset;
            c.az = stars[si].first;
            c.el = stars[si].second;
            c.hexpol = hp_deg * kDeg;
            presetAndSettle(board, c, opt.settle_s);
            ++stats.presets;
            // A latched fault stops the mount where it is: every later image would be garbage.
            if (board.controller().safetyFaults() != 0) {
                char buf[160];
                std::snprintf(buf, sizeof buf, "the simulated controller latched faults 0x%x at star %zu (hexpol %g deg)",
                              static_cast<unsigned>(board.controller().safetyFaults()), si + 1, hp_deg);
                err = buf;
                return false;
            }
            if (board.controller().lastResult() != fw::CommandResult::Ok) {
                ++stats.rejected;
                continue;
            }
            run.rows.push_back(imageRow(opt, board, c, si, jd1, jd2, rng, noise));
        }
    }
    stats.sim_time_s = board.timeS();
    stats.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (run.rows.empty()) { err = "every Preset was rejected"; return false; }
    out = std::move(run);
    return true;
}

}  // namespace sim
