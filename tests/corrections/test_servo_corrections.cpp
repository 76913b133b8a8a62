// The servo's corrections cache (Servo::prepareCorrections: thermal profiles, prepared pitch
// polynomials, refraction constant, wind terms and IT axes computed at 1 Hz and on a set swap
// instead of every tick) follows a new set on the tick it is swapped in (the weather is taken at
// every slow update, Servo::slowUpdate).
#include "CppUTest/TestHarness.h"
#include <cmath>
#include "host-sim/sim/sim_board.hpp"

namespace {
// A Preset to (az, 60 deg), then `settle_ticks` more ticks (by then the slow task has read the sensors).
void presetToEl60(sim::SimBoard& b, double az_deg, int settle_ticks) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = az_deg * kin::kDeg;
    c.el = 60 * kin::kDeg;
    b.controller().submit(c);
    b.step();
    for (int n = 0; (b.controller().modes().moving() || b.controller().commandPending()) && n < 200 * 200; ++n) b.step();
    for (int k = 0; k < settle_ticks; ++k) b.step();
}
}  // namespace

TEST_GROUP(CorrServoCache) {};

TEST(CorrServoCache, SwappedSetTakesEffectOnTheNextTick) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    cfg.plant_temperature_k = 273.15 + 27.0;  // 10 K above the reference: a thermal term to see
    sim::SimBoard b(cfg);
    corr::CorrectionSet* s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = corr::CorrectionSet();
    s->defaults.enabled = corr::kThermal | corr::kRefraction;
    b.corrections().publish();
    CHECK(b.init());
    presetToEl60(b, 30, 400);  // El 60 deg, where refraction is about 40"; 2 s to settle
    const fw::Servo& servo = b.controller().servo();
    const corr::Values v0 = servo.state().corrections;
    CHECK(v0.dl_thermal[0] > 4e-4);  // +10 K on a 4-5 m jack
    CHECK(v0.del_refraction < -10 * kin::kArcsec);
    // A set with twice the steel expansion and a 10 % larger dry refraction constant.
    s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = b.corrections().active();
    s->jack.alpha_per_k *= 2;
    s->telescope.refraction.k_dry *= 1.1;
    b.corrections().publish();
    b.step();
    const corr::Values v1 = servo.state().corrections;
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(2 * v0.dl_thermal[i], v1.dl_thermal[i], 1e-6 * v0.dl_thermal[i]);
    // ref0 ~ (N - 1) is dominated by the dry term: about 10 % more refraction.
    DOUBLES_EQUAL(1.1, v1.del_refraction / v0.del_refraction, 0.02);
    CHECK(v1.del_refraction < 1.05 * v0.del_refraction);
}

// The prepared B1 coefficients (JackSlow) and IT axes (TelescopeSlow) belong to the set: a swap to
// a set with other pitch polynomials and an IT on other (irregular) axes is in force, prepared, on
// the very next tick: its values are those of the new set at that tick's encoders and mount angles.
TEST(CorrServoCache, SwappedPitchAndItAxesTakeEffectOnTheNextTick) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard b(cfg);
    auto fillIt = [](corr::InterpolationTable& it, const double* az, int naz, const double* el, int nel, double scale) {
        it.n_az = naz;
        it.n_el = nel;
        it.n_pol = 1;
        for (int k = 0; k < naz; ++k) it.az[k] = az[k] * kin::kDeg;
        for (int k = 0; k < nel; ++k) it.el[k] = el[k] * kin::kDeg;
        for (int ie = 0; ie < nel; ++ie)
            for (int ia = 0; ia < naz; ++ia) {
                const int idx = corr::InterpolationTable::index(ia, ie, 0);
                it.daz[idx] = static_cast<corr::ItValue>(scale * std::sin(1.0 + ia + 2.0 * ie) * kin::kArcsec);
                it.del[idx] = static_cast<corr::ItValue>(scale * std::cos(2.0 + ia + ie) * kin::kArcsec);
            }
    };
    corr::CorrectionSet* s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = corr::CorrectionSet();
    s->defaults.enabled = corr::kPitch | corr::kIt;
    for (int i = 0; i < 6; ++i) s->jack.pitch[i].a[0] = 20e-6;
    const double az1[] = {0, 120, 240}, el1[] = {0, 90};
    fillIt(s->telescope.it, az1, 3, el1, 2, 10);
    b.corrections().publish();
    CHECK(b.init());
    presetToEl60(b, 30, 400);
    const fw::Servo& servo = b.controller().servo();
    auto check = [&](const corr::CorrectionSet& set) {
        const fw::ServoState& st = servo.state();
        for (int i = 0; i < 6; ++i)
            DOUBLES_EQUAL(corr::pitchCorrection(set.jack.pitch[i], st.measured[i]), st.corrections.dl_pitch[i], 1e-18);
        const corr::ItSample e = corr::interpolate(set.telescope.it, st.mount.az, st.mount.el, st.mount.hexpol);
        DOUBLES_EQUAL(e.daz, st.corrections.daz_it, 1e-15);
        DOUBLES_EQUAL(e.del, st.corrections.del_it, 1e-15);
    };
    check(b.corrections().active());
    const double daz0 = servo.state().corrections.daz_it;
    // Other pitch polynomials; an IT on 7 x 4 irregular nodes (narrow cells around the position).
    s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = b.corrections().active();
    for (int i = 0; i < 6; ++i) {
        s->jack.pitch[i].a[0] = -15e-6;
        s->jack.pitch[i].a[3] = 4e-6 * (i + 1);
        s->jack.pitch[i].half_range_m = 1.3;
    }
    const double az2[] = {10, 25, 29, 33, 40, 180, 300}, el2[] = {20, 55, 62, 80};
    fillIt(s->telescope.it, az2, 7, el2, 4, 25);
    b.corrections().publish();
    b.step();
    check(b.corrections().active());
    CHECK(std::fabs(servo.state().corrections.daz_it - daz0) > 1 * kin::kArcsec);  // a different table
}

// The windup model term (docs/pointing-model.md: xi = WA cos El tanh(dAz/dt / w0)) needs the mount
// rates: the servo gives it the commanded ones. During an Az slew the term is WA cos El (tanh
// saturated); at rest it is zero.
TEST(CorrServoCache, WindupTermFollowsTheCommandedRates) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard b(cfg);
    corr::CorrectionSet* s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = corr::CorrectionSet();
    s->defaults.enabled = corr::kModel;
    s->telescope.model.wa = 20 * kin::kArcsec;
    b.corrections().publish();
    CHECK(b.init());
    presetToEl60(b, 0, 100);
    const fw::Servo& servo = b.controller().servo();
    DOUBLES_EQUAL(0.0, servo.state().corrections.daz_model, 1e-6 * kin::kArcsec);
    fw::Command c;  // an Az slew at El 60 deg
    c.kind = fw::Command::Kind::Preset;
    c.az = 40 * kin::kDeg;
    c.el = 60 * kin::kDeg;
    b.controller().submit(c);
    for (int k = 0; k < 6 * 200; ++k) b.step();  // 6 s: well into the cruise
    CHECK(b.controller().modes().moving());
    // daz_model = xi sec El with xi = WA cos El: WA on the sky's Az axis.
    DOUBLES_EQUAL(20.0, servo.state().corrections.daz_model / kin::kArcsec, 0.1);
    for (int n = 0; (b.controller().modes().moving() || b.controller().commandPending()) && n < 200 * 200; ++n) b.step();
    for (int k = 0; k < 100; ++k) b.step();
    DOUBLES_EQUAL(0.0, servo.state().corrections.daz_model / kin::kArcsec, 1e-6);
}

// Without a weather reading (no station, or none yet) refraction uses the set's annual means, not
// built-in values: a set with 20 % less pressure refracts about 20 % less.
TEST(CorrServoCache, WithoutAStationRefractionUsesTheSetsAnnualMeans) {
    sim::SimConfig cfg;
    cfg.start_stowed = false;
    cfg.real_cpu_timer = false;
    sim::SimBoard b(cfg);
    b.controller().servo().attachSensors(&b.temperatures(), nullptr);  // no weather station
    corr::CorrectionSet* s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = corr::CorrectionSet();
    s->defaults.enabled = corr::kRefraction;
    b.corrections().publish();
    CHECK(b.init());
    presetToEl60(b, 30, 400);
    const double r0 = b.controller().servo().state().corrections.del_refraction;
    CHECK(r0 < -10 * kin::kArcsec);
    s = b.corrections().beginLoad();
    CHECK(s != nullptr);
    *s = b.corrections().active();
    s->telescope.refraction.weather.pressure_hpa *= 0.8;
    b.corrections().publish();
    for (int k = 0; k < 400; ++k) b.step();  // the swap and two slow updates
    DOUBLES_EQUAL(0.8, b.controller().servo().state().corrections.del_refraction / r0, 0.03);
}
