// The mode manager's planning over ticks (docs/modes.md, "Planning over ticks"): the plan made in
// bounded steps is the one made at once (bit for bit), each step stays within its work units, and
// refusals are the same with the same reasons.
#include "CppUTest/TestHarness.h"
#include "firmware/modes.hpp"

#include <memory>

using namespace fw;

namespace {
constexpr double kDt = 0.005;
constexpr std::int64_t kUtc0 = 946728000000000000;  // 2000-01-01T12:00:00 UTC
kin::MountAngles deg(double az, double el, double hp) { return kin::MountAngles{az * kin::kDeg, el * kin::kDeg, hp * kin::kDeg}; }

struct Manager {
    kin::Geometry g;
    std::unique_ptr<ModeManager> mm;
    std::int64_t utc = kUtc0;
    explicit Manager(const Setpoint& start = Setpoint()) {
        kin::buildGeometry(kin::kDefaultGeometry, g);
        mm.reset(new ModeManager(g));
        mm->initFrom(start);
        mm->setUtc(utc);
    }
    void step() {
        utc += static_cast<std::int64_t>(kDt * 1e9);
        mm->advance(kDt);
        mm->setUtc(utc);
    }
};

// The same setpoints along the whole path (bit for bit), sampled every 50 ms.
bool samePath(const ModeManager& a, const ModeManager& b) {
    if (a.mode() != b.mode() || a.remaining() != b.remaining()) return false;
    for (double t = 0; t <= a.remaining() + 0.1; t += 0.05) {
        const Setpoint p = a.peek(t), q = b.peek(t);
        if (p.angles.az != q.angles.az || p.angles.el != q.angles.el || p.angles.hexpol != q.angles.hexpol ||
            p.lift_m != q.lift_m)
            return false;
    }
    return true;
}

// A mount frame whose El is 60 deg lower between Az 80 and 100 deg: a slew across it is refused
// on the path (its ends are fine).
struct Dip final : MountFrame {
    bool toMount(const kin::MountAngles& sky, kin::MountAngles& mount) const override {
        mount = sky;
        const double az = kin::wrap2pi(sky.az) / kin::kDeg;
        if (az > 80 && az < 100) mount.el -= 60 * kin::kDeg;
        return true;
    }
};

// Steps a plan with `units` a call until it is done; the calls it took, and the largest work one did.
struct Stepped {
    CommandResult result = CommandResult::Ok;
    int calls = 0;
    std::uint64_t max_work = 0;
};
Stepped stepUntilDone(ModeManager& mm, CommandResult first, std::uint64_t before, int units) {
    Stepped s;
    s.result = first;
    s.calls = 1;
    s.max_work = mm.planUnitsDone() - before;
    while (mm.planning() && s.calls < 100000) {
        const std::uint64_t u0 = mm.planUnitsDone();
        int u = units;
        (void)mm.stepPlan(u, s.result);
        ++s.calls;
        const std::uint64_t w = mm.planUnitsDone() - u0;
        if (w > s.max_work) s.max_work = w;
    }
    return s;
}
}  // namespace

TEST_GROUP(FwModesPlanner) {};

// The resumable job gives the same segments whatever the budget: from rest, from below neutral (a
// lift first), and a long slew whose jack limits slow the profile down (more than one pass).
TEST(FwModesPlanner, ResumablePlanIsTheOneShotPlanForEveryBudget) {
    Manager m;
    Setpoint low;
    low.lift_m = -0.2;
    const struct {
        Setpoint from;
        kin::MountAngles to;
    } cases[] = {{Setpoint(), deg(120, 45, 0)}, {low, deg(300, 75, 20)}, {Setpoint(), deg(30, 30, -25)}};
    int passes_seen = 0;
    for (const auto& c : cases) {
        PlanWork ref;
        m.mm->planBegin(c.from, c.to, ref);
        int unbounded = ModeManager::kUnbounded;
        CHECK(m.mm->planStep(ref, unbounded));
        CHECK(ref.result == CommandResult::Ok);
        passes_seen = ref.pass > passes_seen ? ref.pass : passes_seen;
        for (int budget : {1, 2, 3, 7, 50}) {
            PlanWork w;
            m.mm->planBegin(c.from, c.to, w);
            int steps = 0;
            for (bool done = false; !done && steps < 10000; ++steps) {
                int u = budget;
                done = m.mm->planStep(w, u);
                CHECK(u > -PlanCost::kExtremesSample);  // at most one sample beyond the budget
            }
            CHECK(w.result == ref.result);
            LONGS_EQUAL(ref.n, w.n);
            CHECK(steps > 1);
            for (int k = 0; k < ref.n; ++k) {
                CHECK(ref.seg[k].duration() == w.seg[k].duration());
                for (double f = 0; f <= 1.0; f += 0.125) {
                    const Setpoint p = ref.seg[k].at(f * ref.seg[k].duration()), q = w.seg[k].at(f * w.seg[k].duration());
                    CHECK(p.angles.az == q.angles.az && p.angles.el == q.angles.el && p.angles.hexpol == q.angles.hexpol &&
                          p.lift_m == q.lift_m);
                }
            }
        }
    }
    CHECK(passes_seen >= 1);  // one of the cases was slowed down by its jacks
}

// A Preset planned over ticks (the mount at rest meanwhile) installs the path the one-shot Preset
// installs; every step's work is within its units plus one sample, and it took many steps.
TEST(FwModesPlanner, PresetOverTicksInstallsTheOneShotPath) {
    for (const kin::MountAngles& to : {deg(120, 45, 0), deg(300, 75, 20), deg(10, 31, 0)}) {
        Manager a, b;
        CHECK(a.mm->preset(to) == CommandResult::Ok);
        int units = 12;
        const std::uint64_t u0 = b.mm->planUnitsDone();
        const CommandResult first = b.mm->startPreset(to, units);
        CHECK(first == CommandResult::Ok);
        CHECK(b.mm->planning());
        CHECK(b.mm->mode() == Mode::Idle);  // nothing installed yet
        const Stepped s = stepUntilDone(*b.mm, first, u0, 12);
        CHECK(s.result == CommandResult::Ok);
        CHECK(s.calls > 10);
        CHECK(s.max_work <= static_cast<std::uint64_t>(12 + PlanCost::kExtremesSample - 1));
        CHECK(b.mm->planUnitsDone() - u0 <= static_cast<std::uint64_t>(PlanCost::pathMax(ModeLimits().path_samples) + PlanCost::kStart));
        CHECK(samePath(*a.mm, *b.mm));
    }
    Manager a, b;  // Neutral from a tilted hold
    Setpoint tilted;
    tilted.angles = deg(40, 50, 10);
    a.mm->initFrom(tilted);
    b.mm->initFrom(tilted);
    CHECK(a.mm->neutral() == CommandResult::Ok);
    int units = 5;
    const std::uint64_t u0 = b.mm->planUnitsDone();
    const Stepped s = stepUntilDone(*b.mm, b.mm->startNeutral(units), u0, 5);
    CHECK(s.result == CommandResult::Ok);
    CHECK(s.calls > 10);
    CHECK(samePath(*a.mm, *b.mm));
}

// Refusals: at the target at once (nothing begun), on the path after the steps, with the same
// CommandResult as the one-shot call, and nothing installed.
TEST(FwModesPlanner, RefusalsAreTheOneShotOnesWithTheSameReason) {
    int refused_on_path = 0, compared = 0;
    const Dip dip;
    for (double az = 0; az < 360; az += 45)
        for (double el : {29.0, 31.0, 60.0, 89.0})
            for (double hp : {-29.0, 0.0, 29.0, 31.0}) {
                Manager a, b;
                Setpoint start;
                start.angles = deg(10, 35, 0);
                a.mm->initFrom(start);
                b.mm->initFrom(start);
                a.mm->setMountFrame(&dip);
                b.mm->setMountFrame(&dip);
                const CommandResult ra = a.mm->preset(deg(az, el, hp));
                int units = 9;
                const std::uint64_t u0 = b.mm->planUnitsDone();
                const CommandResult first = b.mm->startPreset(deg(az, el, hp), units);
                const bool began = b.mm->planning();
                const Stepped s = stepUntilDone(*b.mm, first, u0, 9);
                CHECK_TEXT(ra == s.result, commandResultText(s.result));
                if (began && s.result != CommandResult::Ok) {
                    ++refused_on_path;
                    CHECK(b.mm->mode() == Mode::Idle);
                    CHECK_FALSE(b.mm->moving());
                }
                if (s.result == CommandResult::Ok) CHECK(samePath(*a.mm, *b.mm));
                ++compared;
            }
    CHECK(compared == 128);
    CHECK(refused_on_path > 0);  // some were refused only by the path's check
}

// While a moving mount's new plan is made, it blends to a stop at the point the plan starts from:
// the setpoint stays continuous (no step above the sky rate) into the new path, which ends on target.
TEST(FwModesPlanner, AMovingMountBlendsIntoThePlanMadeOverTicks) {
    Manager m;
    CHECK(m.mm->preset(deg(120, 45, 0)) == CommandResult::Ok);
    for (int k = 0; k < 200 * 20; ++k) m.step();  // mid-slew
    CHECK(m.mm->moving());
    int units = 12;
    CHECK(m.mm->startPreset(deg(300, 60, 10), units) == CommandResult::Ok);
    CHECK(m.mm->planning());
    Setpoint prev = m.mm->current();
    double worst = 0;
    int planning_ticks = 0;
    for (int k = 0; k < 200 * 400 && (m.mm->planning() || m.mm->moving()); ++k) {
        m.step();
        if (m.mm->planning()) {
            ++planning_ticks;
            int u = 12;
            CommandResult r;
            if (m.mm->stepPlan(u, r)) CHECK(r == CommandResult::Ok);
        }
        const Setpoint now = m.mm->current();
        const kin::Vec3 p = pointingOf(prev.angles), q = pointingOf(now.angles);
        worst = std::fmax(worst, std::atan2(p.cross(q).norm(), p.dot(q)) / kDt);
        prev = now;
    }
    CHECK(planning_ticks > 10);
    CHECK(worst <= 0.67 * kin::kDeg * 1.01);
    CHECK(m.mm->mode() == Mode::Hold);
    const kin::Vec3 p = pointingOf(m.mm->current().angles), q = pointingOf(deg(300, 60, 10));
    CHECK(std::atan2(p.cross(q).norm(), p.dot(q)) < 1e-9);
}

// A Star-track planned over ticks (no time passing between the steps) installs the one-shot plan,
// its time-to-limit search included (LimitTooSoon the same).
TEST(FwModesPlanner, StarTrackOverTicksIsTheOneShotTrack) {
    Manager a, b;
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star.ra_rad = 130 * kin::kDeg;  // near the meridian at the start time
    t.star.dec_rad = 20 * kin::kDeg;
    for (int k = 0; k < 3; ++k) {  // an apparent place in both (the deferred start is the controller's)
        CHECK(a.mm->tracker().update(a.utc) == kin::TimeStatus::Ok);
        CHECK(b.mm->tracker().update(b.utc) == kin::TimeStatus::Ok);
    }
    const CommandResult ra = a.mm->track(t);
    int units = 12;
    const std::uint64_t u0 = b.mm->planUnitsDone();
    const Stepped s = stepUntilDone(*b.mm, b.mm->startTrack(t, units), u0, 12);
    CHECK_TEXT(ra == s.result, commandResultText(ra));
    CHECK_TEXT(ra == CommandResult::Ok, commandResultText(ra));
    CHECK(s.calls > 30);
    CHECK(s.max_work <= static_cast<std::uint64_t>(12 + PlanCost::kLimitEval - 1));
    CHECK(a.mm->predictedTimeToLimit() == b.mm->predictedTimeToLimit());
    CHECK(a.mm->predictedTimeToLimit() > 60);
    CHECK(samePath(*a.mm, *b.mm));
}

// A Star-track right after a clock jump out of the epochs' window: the 1 Hz update has posted the
// apparent place's restart (a background job); the plan waits for its collect without doing any work,
// then is the one-shot track made with the fresh start computed at once (bit for bit).
TEST(FwModesPlanner, SyncBeforeTheFirstPlaceOrRightAfterAClockJumpIsRefusedUntilTheBackgroundsIsCollected) {
    Manager m;
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star.ra_rad = 145 * kin::kDeg;
    t.star.dec_rad = 20 * kin::kDeg;
    // No apparent place yet: refused, the first one posted as the background's job (not computed here).
    CHECK_FALSE(m.mm->tracker().ready());
    const CommandResult rf = m.mm->sync(t);
    CHECK_TEXT(rf == CommandResult::NotReady, commandResultText(rf));
    CHECK(m.mm->tracker().jobPending());
    CHECK_FALSE(m.mm->tracker().ready());
    CHECK(m.mm->tracker().update(m.utc) == kin::TimeStatus::Ok);
    m.utc += 3600 * kin::kNsPerSecond;
    m.mm->setUtc(m.utc);
    m.mm->updateAstrometry(true);
    CHECK(m.mm->astrometryRestartPending());
    const CommandResult r0 = m.mm->sync(t);
    CHECK_TEXT(r0 == CommandResult::NotReady, commandResultText(r0));
    CHECK(m.mm->astrometryRestartPending());  // not computed in the command's tick
    m.mm->runBackground();
    m.mm->pumpAstrometry(false);  // the next tick's collect
    CHECK_FALSE(m.mm->astrometryRestartPending());
    const CommandResult r1 = m.mm->sync(t);  // past the astrometry now (this far off: the offset cap)
    CHECK_TEXT(r1 == CommandResult::Ok || r1 == CommandResult::BadArgument, commandResultText(r1));
}

TEST(FwModesPlanner, StarTrackAfterAClockJumpWaitsForTheRestartAndIsTheOneShotTrack) {
    Manager a, b;
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star.ra_rad = 145 * kin::kDeg;  // near the meridian an hour after the start time
    t.star.dec_rad = 20 * kin::kDeg;
    for (Manager* m : {&a, &b}) {
        CHECK(m->mm->tracker().update(m->utc) == kin::TimeStatus::Ok);
        m->utc += 3600 * kin::kNsPerSecond;  // CLOCK_REALTIME stepped, nothing tracked: taken at once
        m->mm->setUtc(m->utc);
    }
    b.mm->updateAstrometry(true);
    CHECK(b.mm->astrometryRestartPending());
    CHECK(b.mm->tracker().ready());  // assembled from the epoch held meanwhile
    const CommandResult ra = a.mm->track(t);  // at once: the fresh start computed here
    int units = 12;
    const std::uint64_t u0 = b.mm->planUnitsDone();
    CHECK(b.mm->startTrack(t, units) == CommandResult::Ok);
    CHECK(b.mm->planning());
    for (int k = 0; k < 3; ++k) {
        int u = 12;
        CommandResult r = CommandResult::Ok;
        CHECK_FALSE(b.mm->stepPlan(u, r));
    }
    CHECK_EQUAL(u0, b.mm->planUnitsDone());  // no work while the restart is pending
    b.mm->runBackground();
    b.mm->pumpAstrometry(false);  // the next tick's collect
    CHECK_FALSE(b.mm->astrometryRestartPending());
    const Stepped s = stepUntilDone(*b.mm, CommandResult::Ok, u0, 12);
    CHECK_TEXT(ra == CommandResult::Ok, commandResultText(ra));
    CHECK_TEXT(s.result == CommandResult::Ok, commandResultText(s.result));
    CHECK(a.mm->predictedTimeToLimit() == b.mm->predictedTimeToLimit());
    CHECK(samePath(*a.mm, *b.mm));
}
