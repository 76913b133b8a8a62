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

// The astrometry of tracking: the apparent place (update() at 1 Hz, eraApco13) and the per-tick
// evaluation of a target (observe(): eraAper13 + eraAtciq + eraAtioq, under a microsecond).
class Tracker {
public:
    explicit Tracker(const kin::Site& site = kin::kMaunaLoa, double dut1_s = 0.0) : m_site(site), m_dut1(dut1_s) {}
    void setSite(const kin::Site& site, double dut1_s) { m_site = site; m_dut1 = dut1_s; m_ap = kin::ApparentPlace(); }
    const kin::Site& site() const { return m_site; }

    // 1 Hz: refresh the apparent place (about 75 us).
    kin::TimeStatus update(std::int64_t utc_ns) { return m_ap.update(utc_ns, m_dut1, m_site); }
    bool ready() const { return m_ap.valid(); }
    std::int64_t updateUtcNs() const { return m_ap.updateUtcNs(); }

    // The target at utc_ns; false when the apparent place is not ready (RaDec only).
    bool place(const TrackTarget& t, std::int64_t utc_ns, TargetPlace& out) const;

    // Seconds from utc_ns until the target (with hexpol offset dhexpol) reaches El < el_min or, in
    // skypol mode, |hexpol| > hexpol_max, searched up to horizon_s; -1 when none within it, 0 when
    // already there. Adaptive steps bounded by the Earth's rotation rate, then bisection to 10 ms.
    double timeToLimit(const TrackTarget& t, std::int64_t utc_ns, double el_min, double hexpol_max,
                       double dhexpol, double horizon_s) const;

private:
    kin::Site m_site;
    double m_dut1;
    kin::ApparentPlace m_ap;
};

}  // namespace fw
