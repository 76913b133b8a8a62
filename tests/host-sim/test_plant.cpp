// The realistic plant (docs/plant.md): each mechanical effect alone against its closed form, the
// statics, the wind synthesis, the plant file and servo-gains parsers, and the closed loop on it
// (summary checks, determinism, no heap in the loop).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "CppUTest/TestHarness.h"
#include "host-sim/sim/plant_file.hpp"
#include "host-sim/sim/run.hpp"
#include "tests/support/alloc_counter.hpp"

using namespace sim;

namespace {
constexpr double kPitch = 0.020, kWorm = 10.67, kBevel = 4.0;
// One effect at a time: everything else off.
JackMechParams bare() {
    JackMechParams p;
    p.enabled = true;
    p.coulomb_nm = 0.0;
    p.viscous_nms = 0.0;
    p.load_friction = 0.0;
    p.backlash_m = 0.0;
    p.spindle_friction_n = 0.0;
    p.stiffness_npm = 1e12;
    p.cyclic_error_m = p.cyclic_error2_m = 0.0;
    return p;
}
}  // namespace

TEST_GROUP(PlantMechanics) {};

// Coulomb friction: below the breakaway force nothing moves; just above it the worm side
// accelerates at (F - Fc) / M. Fc = coulomb torque x motor rad per metre, plus load_friction x |load|.
TEST(PlantMechanics, FrictionBreakawayAtTheCoulombForce) {
    JackMechParams p = bare();
    p.coulomb_nm = 0.6;
    p.load_friction = 0.4;
    const JackMechanics m(p, kPitch, kWorm, kBevel);
    const double n = 2 * M_PI * kWorm * kBevel / kPitch;
    DOUBLES_EQUAL(n, m.axis().rad_per_m, 1e-9);
    const double load = 10000.0;                  // 10 kN compression
    const double fc = 0.6 * n + 0.4 * load;       // breakaway friction (N)
    JackMechState s;
    m.setLoad(s, load);
    // Upward: needs the load plus the friction.
    for (int k = 0; k < 200; ++k) m.stepForce(s, load + 0.999 * fc);
    DOUBLES_EQUAL(0.0, s.worm_m, 0.0);
    CHECK(s.stuck);
    const double df = 0.01 * fc;
    const int steps = 100;
    for (int k = 0; k < steps; ++k) m.stepForce(s, load + fc + df);
    const double t = steps * p.substep_s, a = df / m.axis().mass_kg;
    DOUBLES_EQUAL(a * t, s.v_mps, 1e-9 * a * t);
    DOUBLES_EQUAL(0.5 * a * t * t, s.worm_m, 1e-6 * 0.5 * a * t * t);
    // Downward (back-driven by the load): only once the motor holds less than load - friction.
    JackMechState d;
    m.setLoad(d, load);
    for (int k = 0; k < 200; ++k) m.stepForce(d, load - 0.999 * fc);
    DOUBLES_EQUAL(0.0, d.worm_m, 0.0);
    for (int k = 0; k < steps; ++k) m.stepForce(d, load - fc - df);
    DOUBLES_EQUAL(-a * t, d.v_mps, 1e-9 * a * t);
}

// Backlash: with a load below the spindle's own friction, reversing the worm moves the true length
// only after the worm has crossed the whole play b; then one for one.
TEST(PlantMechanics, BacklashDeadZoneOnReversal) {
    JackMechParams p = bare();
    p.backlash_m = 20e-6;
    p.spindle_friction_n = 300.0;
    const JackMechanics m(p, kPitch, kWorm, kBevel);
    JackMechState s;
    m.setLoad(s, 100.0);  // below 300 N: the spindle stays where it is in the play
    // Drive up first: the worm carries the spindle on its lower flank (gap -b/2).
    const double f = 0.02 * m.axis().mass_kg;  // 20 mm/s^2
    for (int k = 0; k < 400; ++k) m.stepForce(s, f);
    DOUBLES_EQUAL(-10e-6, s.gap_m, 1e-15);
    // Brake to a stop, then reverse: record the true length against the worm's travel.
    while (s.v_mps > 0) m.stepForce(s, -f);
    const double w0 = s.worm_m, l0 = m.trueLength(s);
    bool checked_inside = false, checked_beyond = false;
    for (int k = 0; k < 4000 && s.worm_m > w0 - 60e-6; ++k) {
        m.stepForce(s, -f);
        const double d = w0 - s.worm_m;  // reverse travel of the worm
        const double expect = d <= 20e-6 ? l0 : l0 - (d - 20e-6);
        DOUBLES_EQUAL(expect, m.trueLength(s), 1e-12);
        checked_inside = checked_inside || (d > 5e-6 && d < 15e-6);
        checked_beyond = checked_beyond || d > 40e-6;
    }
    CHECK(checked_inside);
    CHECK(checked_beyond);
    // A load above the spindle friction puts the spindle on its flank at once.
    m.setLoad(s, 5000.0);
    DOUBLES_EQUAL(-10e-6, s.gap_m, 1e-15);
    m.setLoad(s, -5000.0);
    DOUBLES_EQUAL(10e-6, s.gap_m, 1e-15);
}

// Static compression: the true length is the worm's minus load / stiffness; the encoder does not see it.
TEST(PlantMechanics, StaticCompressionIsLoadOverStiffnessAndUnseen) {
    JackMechParams p = bare();
    p.stiffness_npm = 1.5e8;
    JackPlantParams jp;
    jp.mech = p;
    JackPlant j(jp, 4.8);
    const std::int64_t c0 = j.mainCounts();
    j.setLoad(30000.0);
    DOUBLES_EQUAL(4.8 - 30000.0 / 1.5e8, j.lengthM(), 1e-12);  // 200 um shorter
    DOUBLES_EQUAL(4.8, j.wormLengthM(), 0.0);
    CHECK_EQUAL(c0, j.mainCounts());
    j.setLoad(-15000.0);  // tension stretches it
    DOUBLES_EQUAL(4.8 + 15000.0 / 1.5e8, j.lengthM(), 1e-12);
}

// The main encoder reads the worm with its cyclic error (two harmonics per worm turn); the aux does not.
TEST(PlantMechanics, EncoderCyclicErrorPerWormTurn) {
    JackMechParams p = bare();
    p.cyclic_error_m = 0.07e-6;
    p.cyclic_error2_m = 0.03e-6;
    const JackMechanics m(p, kPitch, kWorm, kBevel);
    JackMechState s;
    const double turn = kPitch / kWorm;
    for (double x : {0.0, 0.25 * turn, 0.5 * turn, 1.3 * turn}) {
        s.worm_m = 4.0 + x;
        const double ph = 2 * M_PI * s.worm_m / turn;
        DOUBLES_EQUAL(0.07e-6 * std::sin(ph) + 0.03e-6 * std::sin(2 * ph + 0.7), m.encoderLength(s) - s.worm_m, 1e-15);
    }
}

// The drive's PI velocity loop settles on its reference with no steady error against a constant
// load, and never commands more than its torque limit (anti-windup: it recovers without overshoot
// beyond the limit's reach).
TEST(PlantMechanics, VelocityLoopHoldsItsReferenceUnderLoadAndRespectsTheTorqueLimit) {
    JackMechParams p = bare();
    p.coulomb_nm = 0.6;
    p.load_friction = 0.4;
    p.torque_limit_nm = 20.0;
    const JackMechanics m(p, kPitch, kWorm, kBevel);
    JackMechState s;
    m.setLoad(s, 40000.0);
    const double flim = 20.0 * m.axis().rad_per_m;
    double fmax = 0;
    for (int k = 0; k < 4000; ++k) {  // 2 s at 10 mm/s
        m.stepVelocity(s, 0.010, false);
        fmax = std::fmax(fmax, std::fabs(s.force_n));
    }
    DOUBLES_EQUAL(0.010, s.v_mps, 1e-9);
    CHECK(fmax <= flim);
    // Load + friction beyond the limit: it saturates exactly at the limit and cannot lift it.
    m.setLoad(s, 1.2 * flim);
    for (int k = 0; k < 2000; ++k) m.stepVelocity(s, 0.010, false);
    DOUBLES_EQUAL(flim, s.force_n, 1e-6);
    CHECK(s.v_mps <= 0.0);
}

TEST_GROUP(PlantLoads) {};

// At the neutral pose the legs hold the weight: sum of the vertical leg forces = m g, the moments
// balance, and the plant's jacks compress by their load over the stiffness.
TEST(PlantLoads, GravityStaticsBalanceTheWeight) {
    kin::Geometry g;
    CHECK(kin::buildGeometry(kin::kDefaultGeometry, g) == kin::GeometryError::Ok);
    kin::MountAngles m{0.7, 50 * kin::kDeg, 0.1};
    const kin::Pose pose = kin::poseFromMount(g, m, 0.0);
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::MassModel mm;
    mm.mass_kg = 3500;
    mm.com_m = kin::Vec3(0.1, -0.2, 0.25);
    mm.joint_mass_kg = 1267;
    kin::Lengths f{};
    CHECK(kin::legForces(legs, kin::gravityWrench(mm, pose, legs), f));
    kin::Vec3 sum = kin::Vec3::Zero(), mom = kin::Vec3::Zero();
    const kin::Vec3 centre = legs.upper[0] - legs.arm[0];
    for (int i = 0; i < 6; ++i) {
        sum += f[i] * legs.unit[i];
        mom += (legs.upper[i] - centre).cross(f[i] * legs.unit[i]);
    }
    const double w = (3500 + 6 * 1267) * mm.gravity_mps2;
    DOUBLES_EQUAL(w, sum.z(), 1e-6 * w);
    DOUBLES_EQUAL(0.0, sum.x(), 1e-6 * w);
    DOUBLES_EQUAL(0.0, sum.y(), 1e-6 * w);
    const kin::Vec3 com = kin::platformCentroid(legs) + pose.R * mm.com_m;
    kin::Vec3 tg = (com - centre).cross(kin::Vec3(0, 0, -3500 * mm.gravity_mps2));
    for (int i = 0; i < 6; ++i) tg += legs.arm[i].cross(kin::Vec3(0, 0, -1267 * mm.gravity_mps2));
    CHECK((mom + tg).norm() < 1e-6 * w);
}

TEST(PlantLoads, WindIsDeterministicForASeedAndHasTheSynthesisedVariance) {
    WindParams p;
    p.speed_mps = 10.0;
    const WindField a(p, 7), b(p, 7), c(p, 8);
    bool differs = false;
    double s1 = 0, s2 = 0;
    const int n = 200 * 3600;  // one hour at 5 ms
    for (int k = 0; k < n; ++k) {
        const double t = k * 0.005, u = a.speed(t);
        CHECK(u == b.speed(t));
        differs = differs || u != c.speed(t);
        s1 += u - 10.0;
        s2 += (u - 10.0) * (u - 10.0);
    }
    CHECK(differs);
    const double mean = s1 / n, sd = std::sqrt(s2 / n - mean * mean);
    DOUBLES_EQUAL(a.sigma(), sd, 0.25 * a.sigma());  // one hour holds a few dozen of the longest gusts
    CHECK(a.sigma() > 0.5 * 0.15 * 10.0 && a.sigma() < 0.15 * 10.0);  // admittance and band cut a little
    // The spectrum integrates to sigma^2 (von Karman's normalisation).
    double var = 0;
    for (double f = 1e-5; f < 100.0; f *= 1.001) var += vonKarmanSu(f, 10.0, 1.5, 50.0) * f * (1.001 - 1.0);
    DOUBLES_EQUAL(1.5 * 1.5, var, 0.01 * 2.25);
}

TEST_GROUP(PlantFile) {};

TEST(PlantFile, ShippedPlantParsesWithItsServoSection) {
    PlantFile p;
    std::string err;
    CHECK_TEXT(loadPlant("host-sim/plants/amiba.plant", p, err), err.c_str());
    CHECK(p.mech.enabled);
    CHECK(p.has_servo);
    DOUBLES_EQUAL(1.5e8, p.mech.stiffness_npm, 0);
    DOUBLES_EQUAL(3500, p.mass.mass_kg, 0);
    DOUBLES_EQUAL(3500, p.gains.law.load.mass_kg, 0);
    DOUBLES_EQUAL(0.25, p.mass.com_m.z(), 0);
}

TEST(PlantFile, BadLinesAreRefusedWithFileLineAndReason) {
    struct Case { const char* text; const char* msg; };
    const Case cases[] = {
        {"[jack]\ninertia_kgm2 x\n", "p:2: 'inertia_kgm2' needs one number"},
        {"[jack]\nfoo 1\n", "p:2: unknown key 'foo' in [jack]"},
        {"mass_kg 1\n", "p:1: 'mass_kg' before any section"},
        {"[rotor]\n", "p:1: unknown section [rotor]"},
        {"[platform]\ncom_m 0 0\n", "p:2: 'com_m' needs three numbers"},
        {"[jack]\nstiffness_npm -5\n", "p:2: 'stiffness_npm' = -5 outside"},
        {"[jack]\nbacklash_m 1e-6\nbacklash_m 2e-6\n", "p:3: 'backlash_m' given twice"},
        {"[servo]\nki_per_s2 nan\n", "p:2: [servo] expected one number after: ki_per_s2"},
        {"[servo]\nkp 8\n", "p:2: [servo] unknown key: kp"},
    };
    for (const Case& c : cases) {
        PlantFile p;
        p.mass.mass_kg = 42;
        std::string err;
        CHECK_FALSE(parsePlant(c.text, "p", p, err));
        CHECK_TEXT(err.find(c.msg) == 0, (err + " | expected " + c.msg).c_str());
        DOUBLES_EQUAL(42, p.mass.mass_kg, 0);  // untouched
        CHECK_FALSE(p.mech.enabled);
    }
    std::string err;
    PlantFile p;
    CHECK_FALSE(loadPlant("host-sim/plants", p, err));
    STRCMP_EQUAL("plant file 'host-sim/plants' is not a regular file", err.c_str());
}

TEST_GROUP(ServoLaw) {};

// Integral action: integrates the error, clamps at its limit, and while saturated only unwinds.
TEST(ServoLaw, IntegralClampsAndHoldsWhileSaturated) {
    fw::ServoLawParams p;
    p.ki_per_s2 = 2.0;
    p.integral_limit_mps = 1e-4;
    fw::ServoLaw law;
    law.configure(p);
    double v = 0;
    for (int k = 0; k < 10; ++k) v = law.integral(0, 1e-6, 0.005, true, false);
    DOUBLES_EQUAL(10 * 2.0 * 1e-6 * 0.005, v, 1e-18);
    const double held = v;
    DOUBLES_EQUAL(held, law.integral(0, 1e-6, 0.005, true, true), 0);  // saturated: no wind-up
    CHECK(law.integral(0, -1e-6, 0.005, true, true) < held);           // ...but it unwinds
    for (int k = 0; k < 100000; ++k) v = law.integral(0, 1e-3, 0.005, true, false);
    DOUBLES_EQUAL(1e-4, v, 0);  // clamped
    DOUBLES_EQUAL(0.0, law.integral(0, 1e-3, 0.005, false, false), 0);  // drives off: reset
    fw::ServoLaw off;
    CHECK(std::signbit(off.integral(0, 1e-3, 0.005, true, false)));  // off: -0.0, adds nothing
}

// Load compensation: the unseen length is -(load / stiffness) - b/2 for the statics of gravity plus
// the drag of the (filtered) station wind; the filter converges to the reading.
TEST(ServoLaw, UnseenLengthFromGravityAndWindStatics) {
    kin::Geometry g;
    CHECK(kin::buildGeometry(kin::kDefaultGeometry, g) == kin::GeometryError::Ok);
    const kin::Pose pose = kin::poseFromMount(g, kin::MountAngles{1.0, 55 * kin::kDeg, 0.0}, 0.0);
    fw::ServoLawParams p;
    p.load.mass_kg = 3500;
    p.load.joint_mass_kg = 1267;
    p.stiffness_npm = 1.5e8;
    p.backlash_m = 5e-6;
    p.wind.drag_area_face_m2 = 36;
    p.wind.drag_area_edge_m2 = 8;
    p.wind_smoothing_s = 1.0;
    fw::ServoLaw law;
    law.configure(p);
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::Wrench w = kin::gravityWrench(p.load, pose, legs);
    const kin::Wrench d = kin::dragWrench(p.wind, 20.0, 0.5, pose, legs);
    w.force += d.force;
    w.torque += d.torque;
    kin::Lengths f{};
    CHECK(kin::legForces(legs, w, f));
    auto side = [](double load) { return std::fabs(load) > 300.0 ? (load > 0 ? -2.5e-6 : 2.5e-6) : 0.0; };
    law.updateUnseen(g, pose, 20.0, 0.5, 0.005);  // first reading taken as it is
    for (int i = 0; i < 6; ++i) DOUBLES_EQUAL(-f[i] / 1.5e8 + side(f[i]), law.unseen()[i], 1e-12);
    // A step of the reading to 0: after 5 filter time constants 0.7 % of the drag is left.
    for (int k = 0; k < 1000; ++k) law.updateUnseen(g, pose, 0.0, 0.5, 0.005);
    kin::Lengths f0{};
    CHECK(kin::legForces(legs, kin::gravityWrench(p.load, pose, legs), f0));
    for (int i = 0; i < 6; ++i) {
        const double drag_part = (f[i] - f0[i]) / 1.5e8;
        DOUBLES_EQUAL(-f0[i] / 1.5e8 + side(f0[i]), law.unseen()[i], 0.01 * std::fabs(drag_part) + 1e-12);
    }
}

// Gains from a [servo] section; other sections skipped; keys missing keep their values.
TEST(ServoLaw, GainsParserReadsOnlyItsSection) {
    const char* t = "[jack]\nkp_per_s 99\n[servo]\nkp_per_s 6 # comment\nload_com_m 0 0 0.3\n"
                    "wind_pressure_centre_m 0 0 0.4\nwind_drag_area_face_m2 30\n[wind]\nspeed_mps 3\n";
    fw::ServoGains g;
    g.lag_s = 0.033;
    fw::GainsError e;
    bool found = false;
    CHECK(fw::parseServoGains(t, std::strlen(t), g, e, &found));
    CHECK(found);
    DOUBLES_EQUAL(6.0, g.kp_per_s, 0);
    DOUBLES_EQUAL(0.033, g.lag_s, 0);
    DOUBLES_EQUAL(0.3, g.law.load.com_m.z(), 0);
    DOUBLES_EQUAL(0.4, g.law.wind.pressure_centre_m.z(), 0);
    DOUBLES_EQUAL(30, g.law.wind.drag_area_face_m2, 0);
    const char* bad = "[servo]\nkp_per_s 6\nlag_s 5\n";
    CHECK_FALSE(fw::parseServoGains(bad, std::strlen(bad), g, e));
    CHECK_EQUAL(3, e.line);
    STRCMP_EQUAL("value out of range for: lag_s", e.reason);
    DOUBLES_EQUAL(6.0, g.kp_per_s, 0);
}

namespace {
SimConfig plantConfig(double wind_mps) {
    PlantFile p;
    std::string err;
    if (!loadPlant("host-sim/plants/amiba.plant", p, err)) FAIL(err.c_str());
    SimConfig cfg;
    cfg.real_cpu_timer = false;
    cfg.plant.mech = p.mech;
    cfg.plant_mass = p.mass;
    cfg.wind = p.wind;
    cfg.wind.speed_mps = wind_mps;
    cfg.wind.from_deg = 60;
    fw::applyGains(p.gains, cfg.servo);
    return cfg;
}
std::uint64_t fnv(const char* p, std::size_t n) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(p[i])) * 1099511628211ull;
    return h;
}
RunResult runPlant(const SimConfig& cfg, const char* scenario, std::uint64_t* hash, std::size_t* bytes) {
    SimBoard b(cfg);
    CHECK(b.init());
    Scenario sc;
    std::string err;
    CHECK_TEXT(parseScenario(scenario, "t", sc, err), err.c_str());
    char* buf = nullptr;
    std::size_t len = 0;
    std::FILE* f = open_memstream(&buf, &len);
    writeCsvHeader(f, false);
    RunOptions opt;
    opt.telemetry_csv = f;
    RunResult r = runScenario(b, sc, opt);
    std::fclose(f);
    if (hash) *hash = fnv(buf, len);
    if (bytes) *bytes = len;
    std::free(buf);
    return r;
}
}  // namespace

TEST_GROUP(PlantClosedLoop) {};

// The default scenario on the realistic plant over CANopen still passes the summary's checks:
// every command ok, no fault, no limit, arrivals within 30 um of following error, sky error < 5".
TEST(PlantClosedLoop, DefaultScenarioPassesItsSummaryChecks) {
    SimConfig cfg = plantConfig(0.0);
    cfg.canopen = true;
    const RunResult r = runPlant(cfg, kDefaultScenario, nullptr, nullptr);
    CHECK_EQUAL(4u, r.phases.size());
    for (const PhaseStats& p : r.phases) {
        if (p.name == "start") continue;
        STRCMP_EQUAL("ok", p.result.c_str());
        CHECK_EQUAL(0u, p.faults);
        CHECK_EQUAL(0u, p.limit_ticks);
        CHECK(p.mech);
        CHECK(p.max_sky_rad < 5.0 * kin::kArcsec);
        CHECK(p.rms_following_m < 5e-6);
        CHECK(p.torque_max_nm > 1.0 && p.torque_max_nm < p.torque_limit_nm);
        CHECK_EQUAL(0u, p.saturated_ticks);
    }
    CHECK_EQUAL(3u, r.events.size());
}

// Same seed: byte-identical telemetry; another seed: different gusts, different telemetry.
TEST(PlantClosedLoop, SameSeedGivesIdenticalTelemetryWithWind) {
    const char* sc = "at 0 preset 120 45 0\nafter 20 end\n";
    SimConfig cfg = plantConfig(15.0);
    std::uint64_t h1 = 0, h2 = 0, h3 = 0;
    std::size_t n1 = 0, n2 = 0, n3 = 0;
    runPlant(cfg, sc, &h1, &n1);
    runPlant(cfg, sc, &h2, &n2);
    cfg.wind_seed = 2;
    runPlant(cfg, sc, &h3, &n3);
    CHECK(n1 > 100000);
    CHECK_EQUAL(n1, n2);
    CHECK(h1 == h2);
    CHECK(h1 != h3);
}

// No heap in the loop with the realistic plant and wind: 60 s of a slew and a hold, every step counted.
TEST(PlantClosedLoop, NoHeapInTheLoopWithThePlantAndWind) {
    SimConfig cfg = plantConfig(20.0);
    cfg.canopen = true;
    SimBoard b(cfg);
    CHECK(b.init());
    fw::Command c;
    c.kind = fw::Command::Kind::Preset;
    c.az = 2.0;
    c.el = 0.9;
    CHECK(b.controller().submit(c));
    b.step();
    b.step();
    testsupport::AllocationScope scope;
    for (int k = 0; k < 200 * 60; ++k) b.step();
    CHECK_EQUAL(0u, scope.count());
    CHECK(b.controller().modes().moving() || b.truth().angles.el > 0.5);  // it really slewed
    CHECK(b.truth().wind_mps > 0.0);
}
