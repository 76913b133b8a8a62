// Steps of CLOCK_REALTIME while tracking (docs/time.md): the simulated clock's UTC jumps by +-1 s and
// +-1 h during the track30 star (over the CANopen path, as on the mount). No jack may exceed its speed
// or acceleration limit, the sky error against the star at the clock's new UTC must come back under
// 1 arcsec within the settling time measured here, and the step is counted as one event.
#include <cmath>
#include "CppUTest/TestHarness.h"
#include "host-sim/sim/run.hpp"

using namespace sim;

namespace {

struct StepFigures {
    double settle_s = -1;       // s from the step until the sky error stays under 1 arcsec
    double catchup_s = -1;      // s until the sky time is back on UTC
    double max_speed_mps = 0;   // true jack speed, largest over the window
    double max_accel_mps2 = 0;  // true jack acceleration (speed difference over one tick), largest
    double max_err_as = 0;      // sky error, largest after the step
    double before_err_as = 0;   // sky error, largest in the 10 s before the step
    double before_accel_mps2 = 0;  // jack acceleration, largest in the 10 s before the step
    std::uint32_t steps = 0;    // clock steps the controller counted
    std::uint32_t faults = 0;
};

// track30's star: RA 11 h, Dec 0, proper motion 100, -50 mas/yr, skypol 173.3 deg.
const kin::Star kStar{165.0 * kin::kDeg, 0.0, 100.0, -50.0};

double skyErrorAs(const kin::MountAngles& a, double az, double el) {
    return kin::directionFromAzEl(a.az, a.el).cross(kin::directionFromAzEl(az, el)).norm() / kin::kArcsec;
}

// Joins the track (from stow), tracks 30 s more, steps UTC by step_s, watches for window_s more.
StepFigures runStep(double step_s, double window_s) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.canopen = true;
    SimBoard b(cfg);
    CHECK(b.init());
    fw::Command c;
    c.kind = fw::Command::Kind::TrackRaDec;
    c.ra = kStar.ra_rad;
    c.dec = kStar.dec_rad;
    c.pmra_masyr = kStar.pmra_masyr;
    c.pmdec_masyr = kStar.pmdec_masyr;
    c.pol = fw::PolMode::SkypolConst;
    c.pol_value = 173.3 * kin::kDeg;
    CHECK(b.controller().submit(c));
    StepFigures f;
    const double vmax = cfg.servo.vmax_mps, amax = cfg.servo.amax_mps2;
    kin::Lengths prev = b.truth().speed;
    int joined = 0;
    b.step();  // the command is taken
    for (; joined < 600 * 200 && (b.controller().modes().mode() != fw::Mode::Track || b.controller().modes().joining()); ++joined)
        b.step();
    CHECK(joined < 600 * 200);
    const int pre = 30 * 200, total = pre + static_cast<int>(window_s * 200);
    double last_bad = 0;
    for (int n = 0; n < total; ++n) {
        if (n == pre) b.clock().setUtc(b.clock().utcNs() + static_cast<std::int64_t>(std::llround(step_s * 1e9)));
        b.step();
        const Truth& t = b.truth();
        const bool watched = n >= pre - 10 * 200;
        if (watched) {
            for (int i = 0; i < 6; ++i) {
                f.max_speed_mps = std::fmax(f.max_speed_mps, std::fabs(t.speed[i]));
                const double acc = std::fabs(t.speed[i] - prev[i]) / fw::kTickS;
                f.max_accel_mps2 = std::fmax(f.max_accel_mps2, acc);
                if (n < pre) f.before_accel_mps2 = std::fmax(f.before_accel_mps2, acc);
            }
        }
        prev = t.speed;
        if (watched && n % 10 == 0) {  // every 50 ms: the star at the clock's UTC, without refraction
            kin::Observed o;
            CHECK(kin::observeStar(kStar, b.clock().utcNs(), 0.0, kin::kMaunaLoa, &o) != kin::TimeStatus::BadDate);
            const double e = skyErrorAs(t.angles, o.az_rad, o.el_rad);
            const double since = (n - pre) * fw::kTickS;
            if (n < pre) f.before_err_as = std::fmax(f.before_err_as, e);
            else {
                f.max_err_as = std::fmax(f.max_err_as, e);
                if (e >= 1.0) last_bad = since;
            }
        }
        if (n >= pre && f.catchup_s < 0 && !b.controller().skyTime().catchingUp())
            f.catchup_s = (n - pre) * fw::kTickS;
        f.faults |= b.controller().safetyFaults();
    }
    f.settle_s = last_bad;
    f.steps = b.controller().skyTime().steps();
    CHECK(f.max_speed_mps <= vmax);
    CHECK(f.max_accel_mps2 <= amax);
    return f;
}

void report(const char* name, const StepFigures& f) {
    UT_PRINT(StringFromFormat("%s: settle %.2f s, catch-up %.2f s, max sky error %.1f arcsec (before %.2f), "
                              "max jack speed %.2f mm/s, max jack accel %.2f mm/s^2 (before %.2f)",
                              name, f.settle_s, f.catchup_s, f.max_err_as, f.before_err_as, f.max_speed_mps * 1e3,
                              f.max_accel_mps2 * 1e3, f.before_accel_mps2 * 1e3).asCharString());
}

}  // namespace

TEST_GROUP(SimClockStep) {};

TEST(SimClockStep, PlusOneSecondSettlesWithinTheLimits) {
    const StepFigures f = runStep(1.0, 60);
    report("+1 s", f);
    CHECK_EQUAL(1u, f.steps);
    CHECK_EQUAL(0u, f.faults);
    CHECK(f.before_err_as < 1.0);
    CHECK(f.max_err_as > 10.0);  // the star really moved on by 15 arcsec of hour angle
    CHECK(f.catchup_s > 0.1);    // followed along a profile, not in one tick
    CHECK(f.settle_s <= 3.0);
}

TEST(SimClockStep, MinusOneSecondSettlesWithinTheLimits) {
    const StepFigures f = runStep(-1.0, 60);
    report("-1 s", f);
    CHECK_EQUAL(1u, f.steps);
    CHECK_EQUAL(0u, f.faults);
    CHECK(f.catchup_s > 0.1);
    CHECK(f.settle_s <= 3.0);
}

TEST(SimClockStep, PlusOneHourSettlesWithinTheLimits) {
    const StepFigures f = runStep(3600.0, 180);
    report("+1 h", f);
    CHECK_EQUAL(1u, f.steps);
    CHECK_EQUAL(0u, f.faults);
    CHECK(f.max_err_as > 3600.0);  // 15 deg of hour angle away at the step
    CHECK(f.settle_s <= 90.0);
}

TEST(SimClockStep, MinusOneHourSettlesWithinTheLimits) {
    const StepFigures f = runStep(-3600.0, 180);
    report("-1 h", f);
    CHECK_EQUAL(1u, f.steps);
    CHECK_EQUAL(0u, f.faults);
    CHECK(f.settle_s <= 90.0);
}
