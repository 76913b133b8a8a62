// fw::Tracker's pipelined 1 Hz apparent place: the slow part (eraEpv00, eraPnm06a + eraS06) computed
// ahead for epochs 60 s apart, one part per advance(), assembled each second: against the full 1 Hz
// eraApco13 update, the switch between epochs, a clock jump, and a half-built epoch never used.
#include "CppUTest/TestHarness.h"
#include "firmware/track.hpp"
#include "tests/support/alloc_counter.hpp"

using namespace fw;

namespace {
constexpr double kUas = kin::kArcsec * 1e-6;
constexpr std::int64_t kTick = 5000000;  // ns
std::int64_t calNs(int y, int mo, int d, int h, int mi, int s) {
    std::int64_t t = 0;
    CHECK(kin::utcNsFromCalendar(y, mo, d, h, mi, s, 0, &t) != kin::TimeStatus::BadDate);
    return t;
}
TrackTarget crab() {
    TrackTarget t;
    t.kind = TargetKind::RaDec;
    t.star = kin::Star{83.633 * kin::kDeg, 22.0145 * kin::kDeg, -11.5, 2.0, 0.5, 0.0};
    return t;
}
}  // namespace

TEST_GROUP(FwTrackerPipeline){};

// As the controller runs it: update at phase 7, advance at 57 and 157 of each second, over an hour
// (60 epoch switches); every tick's place against the full eraApco13 update at the same phase.
TEST(FwTrackerPipeline, PipelinedUpdateMatchesTheFullUpdateForAnHour) {
    const kin::Site site = kin::kMaunaLoa;
    const double dut1 = 0.0871;
    Tracker tr(site, dut1);
    kin::ApparentPlace full;
    const kin::Star star = crab().star;
    const std::int64_t t0 = calNs(2026, 12, 14, 8, 0, 0);
    double worst_start = 0, worst = 0;
    int advances = 0;
    for (int k = 0; k < 3600 * 200; ++k) {
        const std::int64_t t = t0 + k * kTick;
        const int phase = k % 200;
        if (phase == 7) {
            CHECK(tr.update(t) != kin::TimeStatus::BadDate);
            CHECK(full.update(t, dut1, site) != kin::TimeStatus::BadDate);
        }
        if (phase == 57 || phase == 157) advances += tr.advance() ? 1 : 0;
        if (k < 7 || k % 7) continue;
        TargetPlace p;
        CHECK(tr.place(crab(), t, p));
        kin::Observed r{};
        CHECK(full.observe(star, t, &r));
        double& w = k < 2 * 200 ? worst_start : worst;
        w = std::max(w, eraSeps(p.angles.az, p.angles.el, r.az_rad, r.el_rad));
    }
    // Two slow parts per epoch: the fresh start's second epoch, then one epoch a minute.
    CHECK_EQUAL(2 + 2 * 60, advances);
    CHECK(worst < 0.01 * kUas);        // interpolated: 1e-8 arcsec
    CHECK(worst_start < 10 * kUas);    // the first second, one epoch held: 1e-5 arcsec
}

TEST(FwTrackerPipeline, AdvanceBeforeAnyUpdateDoesNothing) {
    Tracker tr;
    CHECK_FALSE(tr.advance());
    CHECK_FALSE(tr.ready());
    CHECK(tr.update(calNs(2026, 6, 1, 0, 0, 0)) != kin::TimeStatus::BadDate);
    CHECK(tr.ready());
    CHECK(tr.advance());  // part 1 of the second epoch
    CHECK(tr.advance());  // part 2
    CHECK_FALSE(tr.advance() && tr.advance() && tr.advance());  // the third epoch's two parts, then nothing
}

// A jump of the UTC out of the epochs' window starts afresh at the new instant: the same bits as a
// full update there.
TEST(FwTrackerPipeline, ClockJumpStartsAfreshAtTheNewInstant) {
    const kin::Site site = kin::kMaunaLoa;
    Tracker tr(site, 0.1);
    const std::int64_t t0 = calNs(2026, 6, 1, 0, 0, 0);
    CHECK(tr.update(t0) != kin::TimeStatus::BadDate);
    tr.advance();
    tr.advance();
    for (std::int64_t jump : {std::int64_t{86400} * kin::kNsPerSecond, -kin::kNsPerSecond, 121 * kin::kNsPerSecond}) {
        const std::int64_t t = t0 + jump;
        CHECK(tr.update(t) != kin::TimeStatus::BadDate);
        kin::ApparentPlace full;
        CHECK(full.update(t, 0.1, site) != kin::TimeStatus::BadDate);
        kin::Observed b{};
        TargetPlace p;
        CHECK(tr.place(crab(), t + 3 * kTick, p));
        CHECK(full.observe(crab().star, t + 3 * kTick, &b));
        DOUBLES_EQUAL(b.az_rad, p.angles.az, 0.0);
        DOUBLES_EQUAL(b.el_rad, p.angles.el, 0.0);
    }
}

// The next epoch is used only once both of its parts are done: with one part done, an update past
// the later epoch extrapolates from the complete pair, exactly as if the next epoch were not begun.
TEST(FwTrackerPipeline, AHalfBuiltEpochIsNeverUsed) {
    const std::int64_t t0 = calNs(2026, 3, 20, 12, 0, 0);
    Tracker half, none;
    for (Tracker* tr : {&half, &none}) {
        CHECK(tr->update(t0) != kin::TimeStatus::BadDate);
        CHECK(tr->advance());
        CHECK(tr->advance());  // window [t0, t0 + 60 s] complete
    }
    CHECK(half.advance());  // the next epoch's first part only
    const std::int64_t t = t0 + Tracker::kSlowPeriodNs + 30 * kin::kNsPerSecond;
    CHECK(half.update(t) != kin::TimeStatus::BadDate);
    CHECK(none.update(t) != kin::TimeStatus::BadDate);
    TargetPlace a, b;
    CHECK(half.place(crab(), t, a));
    CHECK(none.place(crab(), t, b));
    DOUBLES_EQUAL(b.angles.az, a.angles.az, 0.0);
    DOUBLES_EQUAL(b.angles.el, a.angles.el, 0.0);
    // Once complete it is switched in: the result moves (slightly: interpolation instead of extrapolation).
    CHECK(half.advance());
    CHECK(half.update(t + kTick) != kin::TimeStatus::BadDate);
    CHECK(none.update(t + kTick) != kin::TimeStatus::BadDate);
    CHECK(half.place(crab(), t + kTick, a));
    CHECK(none.place(crab(), t + kTick, b));
    CHECK(a.angles.az != b.angles.az || a.angles.el != b.angles.el);
}

TEST(FwTrackerPipeline, UpdateAndAdvanceDoNotAllocate) {
    Tracker tr;
    const std::int64_t t0 = calNs(2026, 7, 1, 0, 0, 0);
    testsupport::AllocationScope scope;
    for (int s = 0; s < 300; ++s) {
        tr.update(t0 + s * kin::kNsPerSecond);
        tr.advance();
        tr.advance();
    }
    CHECK_EQUAL(static_cast<std::uint64_t>(0), scope.count());
}

// The slow parts as a background job (post at 57 and 157 after collecting, runBackground outside the
// tick, the fresh start deferred at phase 7): every tick's place from the fresh start's collect on is
// bit for bit the one of update() + advance() in the tick, with the background run and without it
// (collect computes the job itself); posts happen once per epoch, the fresh start one.
TEST(FwTrackerPipeline, BackgroundJobGivesTheSameStateAsAdvanceInTheTick) {
    const std::int64_t t0 = calNs(2026, 12, 14, 8, 0, 0);
    for (bool background : {true, false}) {
        Tracker ref, bg;
        int posts = 0;
        for (int k = 0; k < 600 * 200; ++k) {
            const std::int64_t t = t0 + k * kTick;
            const int phase = k % 200;
            if (phase == 7) {
                CHECK(ref.update(t) != kin::TimeStatus::BadDate);
                CHECK(bg.update(t, true) != kin::TimeStatus::BadDate);
            }
            if (phase == 57 || phase == 157) {
                (void)ref.advance();
                bg.collect(t);
                posts += bg.post() ? 1 : 0;
            }
            if (background) bg.runBackground();
            if (k < 57) {  // the fresh start is posted, not yet collected
                CHECK(!bg.ready());
                continue;
            }
            if (k % 13) continue;
            TargetPlace a, b;
            CHECK(ref.place(crab(), t, a));
            CHECK(bg.place(crab(), t, b));
            if (k >= 207) {  // from the second update on, both assemble at the same instants
                DOUBLES_EQUAL(a.angles.az, b.angles.az, 0.0);
                DOUBLES_EQUAL(a.angles.el, b.angles.el, 0.0);
            } else {
                DOUBLES_EQUAL(a.angles.el, b.angles.el, 1000 * kUas);  // assembled 250 ms later: within 1 mas
            }
        }
        CHECK_EQUAL(1 + 10, posts);  // the fresh start's second epoch, then one epoch a minute
        CHECK(!bg.jobPending());
    }
}

// A fresh start in the tick (a Star-track command's update) drops a job posted for the old state.
TEST(FwTrackerPipeline, AFreshStartDropsAPendingJob) {
    const std::int64_t t0 = calNs(2026, 3, 20, 12, 0, 0);
    Tracker tr;
    CHECK(tr.update(t0) != kin::TimeStatus::BadDate);
    CHECK(tr.post());
    CHECK(tr.jobPending());
    CHECK(tr.update(t0 + 3600 * kin::kNsPerSecond) != kin::TimeStatus::BadDate);  // a clock jump
    CHECK(!tr.jobPending());
}

// The controller's pattern over a sky time given per tick (sky(k), ns): update(.., true) at phase 7,
// collect and post at 57 and 157 and in the tick after a restart was posted, the background after
// every tick. Keeps the largest sky error against a full eraApco13 update at the same instant
// (every 7th tick from `from` on) and counts the restarts posted.
struct Pattern {
    Tracker tr{kin::kMaunaLoa, 0.0};
    int restarts = 0;          // restarts posted (restartPending() after a phase-7 update)
    int computed_in_tick = 0;  // fresh starts an update() made itself
    double worst = 0;          // rad
    template <class Sky>
    void run(int ticks, Sky sky, int from) {
        for (int k = 0; k < ticks; ++k) {
            const std::int64_t t = sky(k);
            const int phase = k % 200;
            const bool restart = tr.restartPending();
            if (phase == 7) {
                const std::uint32_t before = tr.freshStarts();
                CHECK(tr.update(t, true) != kin::TimeStatus::BadDate);
                computed_in_tick += static_cast<int>(tr.freshStarts() - before);
                restarts += tr.restartPending() ? 1 : 0;
            }
            if (phase == 57 || phase == 157 || restart) {
                tr.collect(t);
                (void)tr.post();
            }
            tr.runBackground();
            if (k < from || k % 7) continue;
            TargetPlace p;
            CHECK(tr.place(crab(), t, p));
            kin::ApparentPlace full;
            CHECK(full.update(t, 0.0, kin::kMaunaLoa) != kin::TimeStatus::BadDate);
            kin::Observed r{};
            CHECK(full.observe(crab().star, t, &r));
            worst = std::max(worst, eraSeps(p.angles.az, p.angles.el, r.az_rad, r.el_rad));
        }
    }
};

// A jump of the UTC out of the epochs' window (a clock step with nothing tracked): the phase-7 update
// posts the fresh start instead of computing it, assembles meanwhile from the epochs held
// (extrapolated: within 0.1 arcsec an hour away), and the next tick's collect gives exactly the state
// of the fresh start computed in the tick (the same place, bit for bit, from then on).
TEST(FwTrackerPipeline, RestartAfterAClockJumpIsABackgroundJobCollectedInTheNextTick) {
    const std::int64_t t0 = calNs(2026, 12, 14, 8, 0, 0), jump = 3600 * kin::kNsPerSecond;
    Tracker ref(kin::kMaunaLoa, 0.0), bg(kin::kMaunaLoa, 0.0);
    for (int k = 0; k < 30 * 200; ++k) {
        const std::int64_t t = t0 + k * kTick + (k >= 20 * 200 + 100 ? jump : 0);
        const int phase = k % 200;
        const bool restart = bg.restartPending();
        if (phase == 7) {
            const std::uint32_t fresh = bg.freshStarts();
            CHECK(ref.update(t) != kin::TimeStatus::BadDate);
            CHECK(bg.update(t, true) != kin::TimeStatus::BadDate);
            if (k == 20 * 200 + 7 + 200) {  // the first update after the jump
                CHECK(bg.restartPending());
                CHECK_FALSE(bg.current());
                CHECK_EQUAL(fresh, bg.freshStarts());  // not computed in the tick
                CHECK(bg.ready());
                TargetPlace a, b;
                CHECK(ref.place(crab(), t, a));
                CHECK(bg.place(crab(), t, b));
                CHECK(eraSeps(a.angles.az, a.angles.el, b.angles.az, b.angles.el) < 0.1 * kin::kArcsec);
            } else {
                CHECK_FALSE(bg.restartPending());
            }
        }
        if (phase == 57 || phase == 157) (void)ref.advance();
        if (phase == 57 || phase == 157 || restart) {
            bg.collect(t);
            (void)bg.post();
        }
        if (k == 20 * 200 + 7 + 200) (void)ref.update(t0 + (k + 1) * kTick + jump);  // where bg's collect assembles
        bg.runBackground();
        if (k > 20 * 200 + 7 + 200) {
            CHECK(bg.current());
            TargetPlace a, b;
            CHECK(ref.place(crab(), t, a));
            CHECK(bg.place(crab(), t, b));
            DOUBLES_EQUAL(a.angles.az, b.angles.az, 0.0);
            DOUBLES_EQUAL(a.angles.el, b.angles.el, 0.0);
        }
    }
    CHECK_EQUAL(2u, bg.freshStarts());  // the first start and the restart
}

// A clock step being caught up (fw::SkyTime, docs/time.md): the sky time runs 80 s a second forward,
// then backward. Forward the window keeps up (it moves on at the collects too: no restart); backward
// it restarts at most once a second, every restart a background job. The place stays within 5 mas
// of a full update (measured 1.2 and 1.5 mas: the 1 Hz apparent place carried over 80 s of sky time).
TEST(FwTrackerPipeline, SkyTimeRunningFastKeepsTheWindowOrRestartsInTheBackground) {
    const std::int64_t t0 = calNs(2026, 12, 14, 8, 0, 0);
    Pattern fwd;
    fwd.run(
        60 * 200, [t0](int k) { return t0 + (k < 10 * 200 ? k * kTick : 10 * 200 * kTick + (k - 10 * 200) * 80 * kTick); },
        60);
    CHECK_EQUAL(0, fwd.restarts);
    CHECK_EQUAL(0, fwd.computed_in_tick);
    CHECK_EQUAL(1u, fwd.tr.freshStarts());  // the first start only
    CHECK(fwd.worst < 5000 * kUas);
    Pattern back;
    back.run(
        60 * 200, [t0](int k) { return t0 + (k < 10 * 200 ? k * kTick : 10 * 200 * kTick - (k - 10 * 200) * 79 * kTick); },
        60);
    CHECK(back.restarts > 0);
    CHECK(back.tr.freshStarts() <= 1 + 50);  // 50 s backward: at most one restart a second
    CHECK_EQUAL(0, back.computed_in_tick);
    CHECK(back.worst < 5000 * kUas);
}

TEST(FwTrackerPipeline, BackgroundJobDoesNotAllocate) {
    Tracker tr;
    const std::int64_t t0 = calNs(2026, 7, 1, 0, 0, 0);
    testsupport::AllocationScope scope;
    for (int s = 0; s < 300; ++s) {
        (void)tr.update(t0 + s * kin::kNsPerSecond, true);
        tr.collect(t0 + s * kin::kNsPerSecond);
        (void)tr.post();
        tr.runBackground();
    }
    CHECK_EQUAL(static_cast<std::uint64_t>(0), scope.count());
}

TEST_GROUP(FwLimitSearch){};

// The search spread over calls of a few steps gives the same answer as at once, bit for bit.
TEST(FwLimitSearch, SpreadOverCallsGivesTheSameResultAsAtOnce) {
    Tracker tr;
    const std::int64_t t0 = 946728000000000000;  // 2000-01-01T12:00:00 UTC (track30's start)
    CHECK(tr.update(t0) != kin::TimeStatus::BadDate);
    for (PolMode pol : {PolMode::HexpolConst, PolMode::SkypolConst}) {
        TrackTarget t;
        t.kind = TargetKind::RaDec;
        t.star = kin::Star{165 * kin::kDeg, 0};
        t.pol = pol;
        t.pol_value = 173.3 * kin::kDeg;
        const double once = tr.timeToLimit(t, t0, 30 * kin::kDeg, 30 * kin::kDeg, 0.0, 12 * 3600.0);
        CHECK(once > 600);
        LimitSearch s;
        s.start(t, t0, 30 * kin::kDeg, 30 * kin::kDeg, 0.0, 12 * 3600.0);
        int calls = 0;
        while (!s.run(tr, 4)) ++calls;
        DOUBLES_EQUAL(once, s.result(), 0.0);
        CHECK(calls >= 5);
        CHECK(s.evaluations() <= 4 * (calls + 1));
        CHECK_FALSE(s.busy());
    }
    // A fixed target never reaches a limit: done at start, no evaluation.
    LimitSearch f;
    TrackTarget azel;
    azel.kind = TargetKind::AzEl;
    f.start(azel, t0, 0.5, 0.5, 0.0, 100.0);
    CHECK(f.run(tr, 1));
    DOUBLES_EQUAL(-1.0, f.result(), 0.0);
    CHECK_EQUAL(0, f.evaluations());
}
