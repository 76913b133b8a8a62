// Closed loop with jack-level errors in the plant (pitch, thermal state, spindle rotation) and
// u-joint offsets in its geometry: with the matching correction set and geometry the controller
// points to better than 1 arcsec; with corrections off the error is what the injected errors predict.
#include "CppUTest/TestHarness.h"
#include "host-sim/pointing/pointing_errors.hpp"
#include "host-sim/sim/sim_board.hpp"

using namespace sim;

namespace {
corr::JackParams plantErrors() {
    corr::JackParams p;
    for (int i = 0; i < 6; ++i) {
        p.pitch[i].a[0] = 40e-6 * (i + 1);   // m: a different calibration per jack
        p.pitch[i].a[1] = -25e-6;
        p.pitch[i].a[2] = 15e-6 * (i % 2 ? 1 : -1);
        p.beta_ref[i] = 0.02 * (i - 2.5);    // rad
    }
    return p;
}
kin::GeometryParams offsetGeometry() {
    kin::GeometryParams g = kin::kDefaultGeometry;
    g.base[0][0] += 0.002;      // 2 mm: lower joint 1 east
    g.platform[3][2] -= 0.0015; // 1.5 mm: upper joint 4 lower
    return g;
}
const corr::JackParams& errors() {
    static corr::JackParams e = plantErrors();
    return e;
}
SimConfig erroneousPlant() {
    SimConfig c;
    c.start_stowed = false;
    c.real_cpu_timer = false;
    c.true_geometry = offsetGeometry();
    c.plant_jack_errors = &errors();
    c.plant_temperature_k = 273.15 + 27.0;  // 10 K above the 17 C reference
    return c;
}
// Presets to (200, 50, 10), settles 2 s, returns the true pointing direction.
kin::Vec3 presetAndSettle(SimBoard& b, int max_s = 200) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = 200 * kin::kDeg;
    c.el = 50 * kin::kDeg;
    c.hexpol = 10 * kin::kDeg;
    b.controller().submit(c);
    b.step();
    for (int n = 0; (b.controller().modes().moving() || b.controller().commandPending()) && n < 200 * max_s; ++n) b.step();
    for (int n = 0; n < 400; ++n) b.step();
    return kin::directionFromAzEl(b.truth().angles.az, b.truth().angles.el);
}
double angle(const kin::Vec3& a, const kin::Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }
}  // namespace

TEST_GROUP(SimCorrectionsClosedLoop) {};

TEST(SimCorrectionsClosedLoop, MatchingCorrectionSetPointsBetterThanOneArcsec) {
    SimConfig cfg = erroneousPlant();
    cfg.controller_geometry = offsetGeometry();  // the measured geometry
    SimBoard b(cfg);
    corr::CorrectionSet* set = b.corrections().beginLoad();
    CHECK(set != nullptr);
    *set = corr::CorrectionSet();
    set->jack = errors();
    set->defaults.enabled = corr::kPitch | corr::kThermal | corr::kRotation;
    b.corrections().publish();
    CHECK(b.init());
    kin::Vec3 p = presetAndSettle(b);
    CHECK(b.controller().servo().state().corrections_generation >= 1);
    const double err = angle(p, kin::directionFromAzEl(200 * kin::kDeg, 50 * kin::kDeg));
    std::printf("\n  corrections on: pointing error %.3f arcsec\n", err / kin::kArcsec);
    CHECK(err < 1.0 * kin::kArcsec);
    DOUBLES_EQUAL(10 * kin::kDeg, b.truth().angles.hexpol, 1.0 * kin::kArcsec);
    // The thermal term is really in force: +10 K on a 4-5 m jack is about 0.5 mm.
    CHECK(std::fabs(b.controller().servo().state().corrections.dl_thermal[0]) > 4e-4);
}

TEST(SimCorrectionsClosedLoop, WithCorrectionsOffTheErrorIsWhatTheInjectedErrorsPredict) {
    SimBoard b(erroneousPlant());  // nominal geometry, no correction set
    CHECK(b.init());
    kin::Vec3 p = presetAndSettle(b);
    // Prediction: the controller drives the encoders to the nominal IK of the target; the plant's true
    // lengths are those plus its jack errors; its true pose is FK of them in the true geometry.
    kin::Geometry nominal, truth;
    kin::buildGeometry(kin::kDefaultGeometry, nominal);
    kin::buildGeometry(offsetGeometry(), truth);
    kin::Pose target = kin::poseFromMount(nominal, kin::MountAngles{200 * kin::kDeg, 50 * kin::kDeg, 10 * kin::kDeg});
    kin::LegSet legs;
    kin::inverseKinematics(nominal, target, legs);
    corr::Inputs in;
    for (auto& j : in.jack_temp_c) j.fill(27.0);
    // The spindle twist (B3) depends on the pose the plant ends in: iterate to the fixed point.
    kin::ForwardKinematics fk(truth);
    kin::Pose predicted = target;
    for (int k = 0; k < 4; ++k) {
        kin::LegSet tl;
        kin::inverseKinematics(truth, predicted, tl);
        kin::legTwist(truth, predicted, tl, in.beta);
        corr::Values v;
        kin::Lengths Ltrue;
        corr::jackForward(errors(), corr::Switches{}, in, legs.length, Ltrue, v);
        kin::Pose next;
        CHECK(fk.solve(Ltrue, predicted, next).status == kin::FkStatus::Ok);
        predicted = next;
    }
    const kin::Vec3 pp = kin::pointingVector(truth, predicted);
    const double err = angle(p, kin::directionFromAzEl(200 * kin::kDeg, 50 * kin::kDeg));
    const double pred = angle(pp, kin::directionFromAzEl(200 * kin::kDeg, 50 * kin::kDeg));
    std::printf("\n  corrections off: pointing error %.2f arcsec, predicted %.2f arcsec\n", err / kin::kArcsec,
                pred / kin::kArcsec);
    CHECK(err > 20 * kin::kArcsec);                     // the errors matter
    CHECK(angle(p, pp) < 0.5 * kin::kArcsec);           // and are what they predict
}

// A mount with no errors, only the spindle twist (B3) every jack has, stowed at the end of the travel;
// the set with B3 arrives after the start. Before the set the controller took the encoder lengths for
// the physical ones: its hold lay up to 0.3 mm below the travel, and with the set the first Preset
// latched kFaultTarget and the mount never moved. Now the hold follows the set (or switch) while
// holding, with the twist refined from the corrected pose.
TEST(SimCorrectionsClosedLoop, ASetArrivingAtTheStowMovesTheHoldNotTheMount) {
    static const corr::JackParams twist_only = pointingBaseSet()->jack;  // beta_ref: the twist at neutral
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.plant_jack_errors = &twist_only;
    cfg.plant_temperature_k = 273.15 + 17.0;
    SimBoard b(cfg);
    CHECK(b.init());
    CHECK(b.controller().modes().current().lift_m < 0);  // holding on the stow path
    b.step();
    corr::CorrectionSet* set = b.corrections().beginLoad();
    CHECK(set != nullptr);
    *set = corr::CorrectionSet();
    set->jack = twist_only;
    set->defaults.enabled = corr::kRotation;
    b.corrections().publish();
    b.step();
    b.step();
    // The corrected pose is the true one, and the hold with it.
    const kin::Pose& seen = b.controller().servo().state().actual_pose;
    CHECK((seen.t - b.truth().pose.t).norm() < 1e-6);  // m: the main encoders' quantisation
    DOUBLES_EQUAL(b.truth().pose.t.z(), b.controller().modes().current().lift_m, 1e-6);
    CHECK_EQUAL(0u, b.controller().servo().state().faults);
    for (int k = 0; k < 200; ++k) b.step();
    for (int i = 0; i < 6; ++i) CHECK(std::fabs(b.truth().speed[i]) < 1e-6);  // the mount stayed put
    kin::Vec3 p = presetAndSettle(b, 600);  // from the stow: lift and slew
    CHECK_FALSE(b.controller().modes().moving());
    CHECK_EQUAL(0u, b.controller().servo().state().faults | b.controller().safetyFaults());
    CHECK(angle(p, kin::directionFromAzEl(200 * kin::kDeg, 50 * kin::kDeg)) < 1.0 * kin::kArcsec);
}

// At init with a set in force the corrections take the sensors' temperatures (not the 17 C reference)
// and the twist refined from the pose: the first position is the true one (it was 0.65 mm off).
TEST(SimCorrectionsClosedLoop, InitWithTheTwistCorrectionFindsTheTruePose) {
    SimConfig cfg = erroneousPlant();
    cfg.controller_geometry = offsetGeometry();
    SimBoard b(cfg);
    corr::CorrectionSet* set = b.corrections().beginLoad();
    *set = corr::CorrectionSet();
    set->jack = errors();
    set->defaults.enabled = corr::kPitch | corr::kThermal | corr::kRotation;
    b.corrections().publish();
    b.corrections().swapIfPending();  // in force before the first tick
    b.controller().servo().setCorrections(&b.corrections());
    CHECK(b.init());
    const kin::Pose& seen = b.controller().servo().state().actual_pose;
    CHECK((seen.t - b.truth().pose.t).norm() < 1e-6);  // m: the main encoders' quantisation
}

// A stowed mount whose true joints are off by mm reads, in the nominal geometry, as tilted by minutes of
// arc and lowered: it is held on the stow path where it is. (It was held at its FK angles at neutral
// height, 2.6 m above the stow, and rose there at 20 mm/s without a command.)
TEST(SimCorrectionsClosedLoop, AStowReadAsTiltedIsHeldOnTheStowPath) {
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.true_geometry = offsetGeometry();
    SimBoard b(cfg);
    CHECK(b.init());
    const fw::Setpoint hold = b.controller().modes().current();
    CHECK(hold.angles.el < kin::kPi / 2 + 1e-12 && hold.angles.el > kin::kPi / 2 - 1e-12);
    DOUBLES_EQUAL(0.0, hold.angles.hexpol, 1e-12);
    DOUBLES_EQUAL(b.truth().pose.t.z(), hold.lift_m, 1e-3);  // m
    const kin::Lengths start = b.truth().length;
    for (int k = 0; k < 400; ++k) b.step();
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(start[i], b.truth().length[i], 1e-3);  // m: it stays stowed
    CHECK_EQUAL(0u, b.controller().servo().state().faults | b.controller().safetyFaults());
}
