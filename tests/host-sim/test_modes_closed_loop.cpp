// The operating modes in closed loop against the simulated mount: the scenarios track30, limits and
// protrack (each run once, over the CANopen path: one tick of bus delay each way, as on the mount), a
// 60 deg Preset, and Protrack refusals while a raster runs.
#include <fstream>
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/run.hpp"

using namespace sim;

namespace {
Scenario load(const char* path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    Scenario sc;
    std::string err;
    CHECK_TEXT(parseScenario(ss.str(), path, sc, err), (std::string(path) + ": " + err).c_str());
    return sc;
}
RunResult runFile(const char* path) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    SimBoard b(cfg);
    CHECK(b.init());
    return runScenario(b, load(path), RunOptions());
}
const PhaseStats* phaseStarting(const RunResult& r, const char* prefix) {
    for (const auto& p : r.phases)
        if (p.name.rfind(prefix, 0) == 0) return &p;
    return nullptr;
}
}  // namespace

TEST_GROUP(SimModesClosedLoop) {};

// track30: 30 minutes of a star at skypol const: <= 0.1" rms, 0.5" max on the sky, skypol <= 1" rms.
TEST(SimModesClosedLoop, Track30TracksToATenthOfAnArcsecond) {
    RunResult r = runFile("host-sim/scenarios/track30.scn");
    const PhaseStats* p = phaseStarting(r, "track");
    CHECK(p != nullptr);
    CHECK_EQUAL(std::string("ok"), p->result);
    CHECK(p->trk_s >= 1700);  // really tracked for about 30 minutes
    CHECK(p->trk_rms_rad <= 0.1 * kin::kArcsec);
    CHECK(p->trk_max_rad <= 0.5 * kin::kArcsec);
    CHECK(p->skypol_rms_rad <= 1.0 * kin::kArcsec);
    for (const auto& q : r.phases) {
        CHECK_EQUAL(0u, q.faults);
        CHECK_EQUAL(0u, q.limit_ticks);
        CHECK(q.max_speed_mps <= 0.020);
    }
}

// limits: the track stops before El 30 with the reason; the crossing was predicted within 1 s.
TEST(SimModesClosedLoop, LimitsStopsBeforeElevation30AsPredicted) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    SimBoard b(cfg);
    CHECK(b.init());
    Scenario sc = load("host-sim/scenarios/limits.scn");
    // Run the track part by hand to watch the true elevation.
    RunResult r = runScenario(b, sc, RunOptions());
    const RunEvent* lim = nullptr;
    for (const auto& e : r.events)
        if (e.text.find("elevation limit") != std::string::npos) lim = &e;
    CHECK(lim != nullptr);
    CHECK(lim->predicted_limit_s > 100);
    DOUBLES_EQUAL(lim->predicted_limit_s, lim->actual_limit_s, 1.0);
    CHECK(lim->t_s <= lim->actual_limit_s);  // stopped before the crossing
    const PhaseStats* p = phaseStarting(r, "track");
    CHECK(p != nullptr);
    CHECK_EQUAL(0u, p->limit_ticks);
    CHECK_EQUAL(0u, p->faults);
}

// protrack: a 2000-point raster streamed in chunks, followed to 0.5" rms, every point accepted.
TEST(SimModesClosedLoop, ProtrackRasterFollowsItsPoints) {
    RunResult r = runFile("host-sim/scenarios/protrack.scn");
    CHECK_EQUAL(2000u, r.points_sent);
    CHECK_EQUAL(0u, r.points_rejected);
    const PhaseStats* p = phaseStarting(r, "protrack start");
    CHECK(p != nullptr);
    CHECK_EQUAL(std::string("ok"), p->result);
    CHECK(p->trk_s > 900);
    CHECK(p->trk_rms_rad <= 0.5 * kin::kArcsec);
    // Also at the row turn-arounds (the rate reverses in 0.5 s): the feed-forward leads the drives'
    // 20 ms lag (without it the turn-arounds reached 3.8").
    CHECK(p->trk_max_rad <= 0.5 * kin::kArcsec);
    bool ended = false;
    for (const auto& e : r.events) ended |= e.text.find("protrack ended") != std::string::npos;
    CHECK(ended);
}

namespace {
SimConfig neutralStart() {
    SimConfig c;
    c.start_stowed = false;
    c.real_cpu_timer = false;
    return c;
}
fw::Command remote(fw::Command::Kind k) {
    fw::Command c;
    c.kind = k;
    c.source = fw::Source::Remote;
    return c;
}
}  // namespace

// A 60 deg Preset at 0.67 deg/s: no jack above 20 mm/s, within 1" two seconds after arrival.
TEST(SimModesClosedLoop, SixtyDegreePresetArrivesAndSettles) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = 40 * kin::kDeg;
    c.el = 30 * kin::kDeg;  // 60 deg from the zenith
    CHECK(b.controller().submit(c));
    b.step();
    double vmax = 0, skymax = 0;
    kin::Vec3 prev = kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
    for (int k = 0; k < 200 * 400 && (b.controller().modes().moving() || b.controller().commandPending()); ++k) {
        b.step();
        for (double v : b.truth().speed) vmax = std::fmax(vmax, std::fabs(v));
        const kin::Vec3 p = kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
        skymax = std::fmax(skymax, std::asin(std::fmin(1.0, p.cross(prev).norm())) / 0.005);
        prev = p;
    }
    CHECK_FALSE(b.controller().modes().moving());
    for (int k = 0; k < 400; ++k) b.step();
    const kin::Vec3 p = kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
    const double err = std::asin(std::fmin(1.0, p.cross(kin::directionFromAzEl(c.az, c.el)).norm()));
    CHECK(err <= 1.0 * kin::kArcsec);
    CHECK(vmax <= 0.020);
    CHECK(skymax <= 0.67 * kin::kDeg * 1.02);
    CHECK(skymax >= 0.5 * kin::kDeg);
}

// While a Protrack runs, bad points are refused with their reasons and the motion goes on.
TEST(SimModesClosedLoop, RejectedProtrackPointsLeaveTheMotionUnharmed) {
    SimBoard b(neutralStart());
    CHECK(b.init());
    fw::Controller& ctl = b.controller();
    fw::Command give;
    give.kind = fw::Command::Kind::SetRemote;
    CHECK(ctl.execute(give) == fw::CommandResult::Ok);
    b.step();
    const std::int64_t t0 = b.clock().utcNs();
    for (int k = 0; k < 400; ++k) {
        fw::Command c = remote(fw::Command::Kind::ProtrackAppend);
        c.utc_ns = t0 + static_cast<std::int64_t>((120 + k * 0.5) * 1e9);
        c.az = (100 + 0.02 * k) * kin::kDeg;
        c.el = 60 * kin::kDeg;
        CHECK(ctl.execute(c) == fw::CommandResult::Ok);
    }
    fw::Command local_start;
    local_start.kind = fw::Command::Kind::ProtrackStart;
    CHECK(ctl.execute(local_start) == fw::CommandResult::RemoteOnly);
    CHECK(ctl.execute(remote(fw::Command::Kind::ProtrackStart)) == fw::CommandResult::Ok);
    for (int k = 0; k < 200 * 150; ++k) b.step();  // into the raster
    CHECK(ctl.modes().mode() == fw::Mode::Protrack);
    const int before = ctl.modes().protrack().size();
    const fw::ProtrackPoint last = ctl.modes().protrack().back();
    auto bad = [&](double dt_s, double az_deg, double el_deg) {
        fw::Command c = remote(fw::Command::Kind::ProtrackAppend);
        c.utc_ns = last.utc_ns + static_cast<std::int64_t>(dt_s * 1e9);
        c.az = az_deg * kin::kDeg;
        c.el = el_deg * kin::kDeg;
        return ctl.execute(c);
    };
    const double az = kin::wrap2pi(last.az) / kin::kDeg;
    CHECK(bad(-1, az, 60) == fw::CommandResult::TimeNotIncreasing);
    CHECK(bad(0.5, az, 29) == fw::CommandResult::BelowElevationLimit);
    CHECK(bad(0.5, az + 5, 60) == fw::CommandResult::TooFastOnSky);
    CHECK_EQUAL(before, ctl.modes().protrack().size());
    double worst = 0;
    for (int k = 0; k < 200 * 20; ++k) {
        b.step();
        const fw::ServoState& s = ctl.servo().state();
        const kin::Vec3 a = kin::directionFromAzEl(s.commanded.az, s.commanded.el);
        const kin::Vec3 t = kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
        worst = std::fmax(worst, a.cross(t).norm());
    }
    CHECK(ctl.modes().mode() == fw::Mode::Protrack);
    CHECK(worst < 1.0 * kin::kArcsec);
    CHECK_EQUAL(0u, ctl.servo().state().faults | ctl.safetyFaults());
}
