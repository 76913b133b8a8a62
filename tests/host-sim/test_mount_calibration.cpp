// The calibration proof on the example mount (docs/examples/hexacu.conf): a measured geometry (lower
// joints moved by up to 3.6 mm) and per-jack encoder offsets (-1.25..+1.10 mm) from the configuration,
// given to the simulated mount and to the controller alike, keep a star on the sky within 1 arcsec
// while tracking; the same simulated mount with the controller on the built-in geometry and the
// nominal encoder offsets misses by the error the calibration removes. Over the CANopen path (the
// drivers convert with the configured scales), without a correction set (the plant has no errors
// the set would correct). Both start at neutral.
#include <cstdio>

#include "CppUTest/TestHarness.h"
#include "host-sim/sim/mount_file.hpp"
#include "host-sim/sim/run.hpp"
#include "host-sim/sim/text_file.hpp"

using namespace sim;

namespace {
const char* const kTrack =
    "at 0 track radec 11 0 pm 100 -50 skypol 173.3\n"
    "at 600 stop\n"
    "after 1 end\n";

// Runs the track on the example mount; the track phase's statistics.
PhaseStats trackOnExample(bool uncalibrated, MountFile& m) {
    std::string err;
    CHECK_TEXT(loadMountFile("docs/examples/hexacu.conf", m, err), err.c_str());
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    // From neutral: at the stow an uncalibrated aux encoder reads its jack up to 1.25 mm short of the
    // 2.800 m stop, which the supervisor rightly latches (LegLength) before anything moves.
    cfg.start_stowed = false;
    applyMount(m, cfg, uncalibrated);
    SimBoard b(cfg);
    b.controller().modes().tracker().setSite(m.setup.site, 0.0);
    CHECK(b.init());
    Scenario sc;
    CHECK_TEXT(parseScenario(kTrack, "track", sc, err), err.c_str());
    RunResult r = runScenario(b, sc, RunOptions());
    CHECK_EQUAL(0u, b.controller().servo().state().faults | b.controller().safetyFaults());
    for (const PhaseStats& p : r.phases)
        if (p.name.rfind("track", 0) == 0) return p;
    FAIL("no track phase");
    return PhaseStats();
}
}  // namespace

TEST_GROUP(MountCalibration) {};

TEST(MountCalibration, TheConfiguredGeometryAndEncodersTrackWithinOneArcsec) {
    MountFile m;
    const PhaseStats p = trackOnExample(false, m);
    std::printf("\ncalibrated: track max %.4f arcsec, rms %.4f arcsec over %.0f s\n", p.trk_max_rad / kin::kArcsec,
                p.trk_rms_rad / kin::kArcsec, p.trk_s);
    CHECK(p.trk_s >= 300);  // really tracked for minutes
    CHECK(p.trk_max_rad <= 1.0 * kin::kArcsec);
    // The mount really is not the built-in one: the configuration moved its joints and offsets.
    CHECK(std::fabs(m.geometry.base[0][0] - kin::kDefaultGeometry.base[0][0]) > 1e-3);
    CHECK(std::fabs(m.setup.servo.main_scale[1].offset_m - hal::mainEncoderScale().offset_m) > 1e-3);
}

TEST(MountCalibration, TheBuiltInGeometryOnTheSameMountMissesByArcminutes) {
    MountFile m;
    const PhaseStats p = trackOnExample(true, m);
    std::printf("\nbuilt-in geometry and nominal encoders: track max %.2f arcsec, rms %.2f arcsec over %.0f s\n",
                p.trk_max_rad / kin::kArcsec, p.trk_rms_rad / kin::kArcsec, p.trk_s);
    CHECK(p.trk_s >= 300);
    CHECK(p.trk_max_rad >= 60.0 * kin::kArcsec);
}

// The configuration's default weather stands in for a weather station that gives no reading (else
// the set's annual means): refraction follows its pressure.
TEST(MountCalibration, TheConfiguredWeatherStandsInForAMissingStation) {
    static corr::CorrectionSet set;
    std::string text, err;
    CHECK_TEXT(readTextFile("docs/examples/sets/example.corr", kCorrectionFileLimits, text, err), err.c_str());
    double refraction[2] = {};
    for (int k = 0; k < 2; ++k) {
        SimConfig cfg;
        cfg.real_cpu_timer = false;
        cfg.start_stowed = false;
        cfg.servo.has_default_weather = k == 1;
        cfg.servo.default_weather.pressure_hpa = 1020.0;  // the set's annual mean: 680 hPa
        SimBoard b(cfg);
        b.weather().setOffline(true);
        corr::ParseError pe;
        CHECK(b.corrections().load(text.data(), text.size(), pe));
        CHECK(b.init());
        for (int n = 0; n < 400; ++n) b.step();  // 2 s: the 1 Hz slow inputs taken twice
        refraction[k] = b.controller().servo().state().corrections.del_refraction;
    }
    CHECK(refraction[0] != 0.0);
    DOUBLES_EQUAL(1020.0 / 680.0, refraction[1] / refraction[0], 0.05);
}
