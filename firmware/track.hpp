// Star-track targets and their astrometry: an ICRS star (with proper motion), a fixed apparent HA/Dec,
// or a fixed Az/El, with hexpol const or skypol const (hexpol = PA - Az + skypol, seed Appendix C);
// evaluation per tick from the 1 Hz apparent place, and the time left before a limit (het-sst's
// available tracking time). No heap.
#pragma once
#include <cstdint>
#include "kinematics/sky.hpp"
#include "kinematics/types.hpp"

namespace fw {

enum class TargetKind : std::uint8_t { RaDec, HaDec, AzEl };
enum class PolMode : std::uint8_t { HexpolConst, SkypolConst };

struct TrackTarget {
    TargetKind kind = TargetKind::AzEl;
    kin::Star star{0, 0};              // RaDec: ICRS J2000, proper motion in mas/yr
    double ha = 0, dec = 0;            // HaDec: apparent, rad (HA +West)
    double az = 0, el = kin::kPi / 2;  // AzEl: rad
    PolMode pol = PolMode::HexpolConst;
    double pol_value = 0;              // rad: the constant hexpol or skypol
};

// Where a target is at one instant: mount angles (hexpol from the polarisation rule), PA and skypol.
struct TargetPlace {
    kin::MountAngles angles;
    double pa = 0;      // parallactic angle, rad
    double skypol = 0;  // ObsPol - PA, rad
};

// Parallactic angle of a direction (Az, El) at latitude lat (rad).
double parallacticAngleAzEl(double az, double el, double lat);

// The astrometry of tracking: the apparent place (update() at 1 Hz) and the per-tick evaluation of a
// target (observe(): eraAper13 + eraAtciq + eraAtioq, under a microsecond). The 1 Hz update is split
// so that no tick runs more than one slow ERFA part (docs/sky.md, "The pipelined update"): the slow,
// site-independent part (kin::EarthOrientation: eraEpv00, then eraPnm06a + eraS06, about 35 us each)
// is computed ahead of time for epochs kSlowPeriodNs apart, one part per advance(); update() assembles
// the apparent place for now from the slow parts interpolated between the two epochs around it (about
// 2 us). The first update(), or one after the UTC left the epochs' window (a clock jump, advance() not
// called), computes the slow part at that instant at once (about 70 us, as one eraApco13), or, with
// defer_fresh, posts it as a background job (post/collect below).
class Tracker {
public:
    static constexpr std::int64_t kSlowPeriodNs = 60 * kin::kNsPerSecond;

    explicit Tracker(const kin::Site& site = kin::kMaunaLoa, double dut1_s = 0.0) : m_site(site), m_dut1(dut1_s) {}
    // A new site or DUT1 starts the astrometry afresh (the polar motion in force is kept).
    void setSite(const kin::Site& site, double dut1_s) {
        const double xp = m_xp, yp = m_yp;
        *this = Tracker(site, dut1_s);
        m_xp = xp;
        m_yp = yp;
    }
    // Earth orientation from the IERS (rad, s): used from the next update() on, without starting afresh
    // (the slow parts do not depend on it).
    void setEarthOrientation(double dut1_s, double xp_rad, double yp_rad) {
        m_dut1 = dut1_s;
        m_xp = xp_rad;
        m_yp = yp_rad;
    }
    double dut1() const { return m_dut1; }
    double xp() const { return m_xp; }
    double yp() const { return m_yp; }
    const kin::Site& site() const { return m_site; }

    // 1 Hz: refresh the apparent place for utc_ns (about 2 us; 70 us when it must start afresh).
    // With defer_fresh, a start afresh is not computed here: it is posted as a background job (below)
    // and collect() takes its result and assembles the apparent place. The first start is ready()
    // from that collect on; a restart after a clock jump assembles the apparent place from the
    // epochs held, extrapolated (about 0.02 arcsec off an hour away), and is restartPending() until
    // the collect. The epochs' window: one period before the first epoch to one after the last.
    kin::TimeStatus update(std::int64_t utc_ns, bool defer_fresh = false);
    // One slow part for the next epoch, when one is due (about 35 us); false when nothing was due.
    bool advance();

    // The slow parts as a background job (docs/scheduler.md, "Background work"): post() (in a tick,
    // cheap) snapshots what is due, either the next epoch's two parts (what two advance() calls
    // compute) or the fresh start update(.., true) deferred; runBackground() (the idle part of the
    // cycle, outside the tick: about 725 000 instructions) computes it into the job's own buffer and
    // touches nothing else; collect(utc_ns) (in a later tick, cheap) takes the result whole, exactly
    // as advance()/update() would have left the state, and for a fresh start assembles the apparent
    // place for utc_ns. A job nobody ran is computed by collect() itself (same result, in the tick);
    // a fresh start by update() drops a pending job. post() returns false when nothing is due.
    bool post();
    void runBackground();
    void collect(std::int64_t utc_ns);
    bool jobPending() const { return m_job != Job::None; }
    bool ready() const { return m_ap.valid(); }
    // A fresh start posted while an apparent place is in use (a clock jump out of the window): the
    // controller collects it in the next tick; a new Star-track waits for it (current()).
    bool restartPending() const { return m_job == Job::Fresh && m_ap.valid(); }
    bool current() const { return m_ap.valid() && m_job != Job::Fresh; }
    // Fresh starts of the slow part so far (in update() or taken by collect()).
    std::uint32_t freshStarts() const { return m_fresh_starts; }
    std::int64_t updateUtcNs() const { return m_ap.updateUtcNs(); }

    // The target at utc_ns; false when the apparent place is not ready (RaDec only).
    bool place(const TrackTarget& t, std::int64_t utc_ns, TargetPlace& out) const;

    // Seconds from utc_ns until the target (with hexpol offset dhexpol) reaches El < el_min or, in
    // skypol mode, |hexpol| > hexpol_max, searched up to horizon_s; -1 when none within it, 0 when
    // already there. Adaptive steps bounded by the Earth's rotation rate, then bisection to 10 ms
    // (LimitSearch, run to the end at once).
    double timeToLimit(const TrackTarget& t, std::int64_t utc_ns, double el_min, double hexpol_max,
                       double dhexpol, double horizon_s) const;

private:
    kin::Site m_site;
    double m_dut1;
    double m_xp = 0, m_yp = 0;  // polar motion (rad)
    kin::ApparentPlace m_ap;
    // Slow parts at epochs m_epoch_utc[0] and [1] (= [0] + kSlowPeriodNs; m_epochs of them valid) and
    // the one being built for m_next_utc (m_next_parts of 2 done). A slot is read only when complete.
    kin::EarthOrientation m_epoch[2];
    std::int64_t m_epoch_utc[2] = {0, 0};
    int m_epochs = 0;
    kin::EarthOrientation m_next;
    std::int64_t m_next_utc = 0;
    int m_next_parts = 0;
    // The background job: what it computes, for which UTC/TT, its result, and whether it ran.
    enum class Job : std::uint8_t { None, Next, Fresh };
    Job m_job = Job::None;
    bool m_job_done = false;
    std::int64_t m_job_utc = 0;
    kin::TwoPartJd m_job_tt{0.0, 0.0};
    kin::EarthOrientation m_job_out;
    std::uint32_t m_fresh_starts = 0;
    void installNext(const kin::EarthOrientation& e);
    void moveWindow(std::int64_t utc_ns);
};

// Tracker::timeToLimit as a search that can be spread over ticks: start(), then run() with at most
// max_evals margin evaluations per call (one or two Tracker::place each, about 0.6 us per place) until
// it returns true; result() is then the time to limit as of utc() (s; -1 none, 0 already there).
// A search of the 12 h horizon takes about 40 to 60 evaluations.
class LimitSearch {
public:
    void start(const TrackTarget& t, std::int64_t utc_ns, double el_min, double hexpol_max, double dhexpol,
               double horizon_s);
    bool run(const Tracker& tr, int max_evals);
    bool busy() const { return m_stage != Stage::Idle && m_stage != Stage::Done; }
    double result() const { return m_result; }
    std::int64_t utc() const { return m_utc; }
    int evaluations() const { return m_evals; }  // of the last search, so far

private:
    enum class Stage : std::uint8_t { Idle, First, Step, Bisect, Done };
    bool margin(const Tracker& tr, double ts, double& m, double& rate) const;
    void finish(double r) {
        m_result = r;
        m_stage = Stage::Done;
    }
    TrackTarget m_t;
    std::int64_t m_utc = 0;
    double m_el_min = 0, m_hexpol_max = 0, m_dhexpol = 0, m_horizon = 0;
    Stage m_stage = Stage::Idle;
    double m_ts = 0, m_m = 0, m_rate = 1;  // stepping: time reached, its margin and rate bound
    double m_lo = 0, m_hi = 0;             // bisection: margin(lo) >= 0 > margin(hi)
    int m_k = 0, m_b = 0, m_evals = 0;
    double m_result = -1;
};

}  // namespace fw
