// Closed loop with jack-level errors in the plant (pitch, thermal state, spindle rotation) and
// u-joint offsets in its geometry: with the matching correction set and geometry the controller
// points to better than 1 arcsec; with corrections off the error is what the injected errors predict.
#include "CppUTest/TestHarness.h"
#include "host-sim/sim_board.hpp"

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
kin::Vec3 presetAndSettle(SimBoard& b) {
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = 200 * kin::kDeg;
    c.el = 50 * kin::kDeg;
    c.hexpol = 10 * kin::kDeg;
    b.controller().submit(c);
    b.step();
    for (int n = 0; b.controller().modes().moving() && n < 200 * 200; ++n) b.step();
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
