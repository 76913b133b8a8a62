#include "firmware/tcs/controller_backend.hpp"

#include <cmath>
#include <cstdio>
#include "textio/number.hpp"

namespace fw {
namespace tcs {

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kOnSourceRad = 1.0 / 3600.0 / kRadToDeg;  // onsource=1 within 1 arcsec of the target

std::size_t put(char* buf, std::size_t cap, const char* text) {
    int n = std::snprintf(buf, cap, "%s", text);
    return n < 0 ? 0 : static_cast<std::size_t>(n);
}
}  // namespace

std::uint32_t ControllerBackend::nextId() {
    m_seq = (m_seq + 1) & 0x7FFFFFFFu;
    return kIdBase | m_seq;
}

bool ControllerBackend::submit(const Command& c, Inflight who) {
    if (m_inflight != Inflight::None) return false;
    Command cmd = c;
    if (cmd.id == 0) cmd.id = nextId();  // the ACU's own commands keep theirs (its log reports by id)
    if (!m_ctrl.submit(cmd)) return false;
    m_id = cmd.id;
    m_inflight = who;
    m_taken = false;
    return true;
}

bool ControllerBackend::submitInternal(const Command& c) { return submit(c, Inflight::Internal); }

namespace {
// TRACK: the target in its frame and the polarisation mode.
Command trackCommand(const Request& r) {
    Command c;
    c.kind = r.frame == TrackFrame::RaDec   ? Command::Kind::TrackRaDec
             : r.frame == TrackFrame::HaDec ? Command::Kind::TrackHaDec
                                            : Command::Kind::TrackAzEl;
    c.ra = r.ra;
    c.ha = r.ha;
    c.dec = r.dec;
    c.az = r.az;
    c.el = r.el;
    c.pmra_masyr = r.pmra_masyr;
    c.pmdec_masyr = r.pmdec_masyr;
    c.pol = r.pol == PolMode::Skypol ? fw::PolMode::SkypolConst : fw::PolMode::HexpolConst;
    c.pol_value = r.pol_value;
    return c;
}
}  // namespace

// CORR switches and mode, DUT1, SITE: applied here at once (nothing moves), replied Done.
Exec ControllerBackend::applySetting(const Request& r, char* reply, std::size_t cap) {
    corr::Switches sw = m_ctrl.servo().state().switches;
    if ((r.op == Op::CorrSwitch || r.op == Op::CorrMode) && !m_ctrl.servo().hasSet()) {
        // Switches of corrections that have no parameters would read as applied while nothing is.
        formatError(reply, cap, ErrCode::Rejected, "CORR refused: no correction set is loaded (CORR LOAD PATH first)");
        return Exec::Done;
    }
    switch (r.op) {
        case Op::CorrSwitch:
            sw.enabled = r.on ? (sw.enabled | r.corr_bits) : (sw.enabled & ~r.corr_bits);
            m_ctrl.servo().setSwitches(sw);
            std::snprintf(reply, cap, "OK CORR 0x%02x\r\n", sw.enabled & 0xFFu);
            break;
        case Op::CorrMode:
            sw.mode = r.optical ? corr::Mode::Optical : corr::Mode::Radio;
            m_ctrl.servo().setSwitches(sw);
            put(reply, cap, r.optical ? "OK CORR MODE OPTICAL\r\n" : "OK CORR MODE RADIO\r\n");
            break;
        case Op::Dut1:
            m_dut1_s = r.dut1_s;
            m_ctrl.modes().tracker().setSite(m_site, m_dut1_s);
            textio::format(reply, cap, "OK DUT1 %.6f\r\n", m_dut1_s);
            break;
        default:  // Op::Site
            // The site comes from the mount's configuration: changing it under a moving mount would
            // move the target under it (a track would jump, or leave the travel).
            if (m_ctrl.modes().moving()) {
                formatError(reply, cap, ErrCode::Rejected,
                            "SITE refused: the mount is moving (STOP it first; the site belongs to the mount configuration)");
                return Exec::Done;
            }
            m_site = kin::Site{r.lat, r.lon, r.height_m};
            m_ctrl.modes().tracker().setSite(m_site, m_dut1_s);
            textio::format(reply, cap, "OK SITE %.6f %.6f %.1f\r\n", r.lat * kRadToDeg, r.lon * kRadToDeg, r.height_m);
            break;
    }
    return Exec::Done;
}

// INFO: site, DUT1, sync offset, offsets, stowed, lift and tick (a query: it changes nothing).
Exec ControllerBackend::info(char* reply, std::size_t cap) {
    double saz = 0, sel = 0, oaz = 0, oel = 0;
    m_ctrl.modes().syncOffset(saz, sel);
    m_ctrl.modes().offsetTarget(oaz, oel);
    const double as = kRadToDeg * 3600.0;
    // Stowed: at rest on the stow pose (the lift at the geometry's stow height, to 1 mm).
    const Setpoint sp = m_ctrl.modes().current();
    const bool stowed = m_ctrl.modes().initialised() && !m_ctrl.modes().moving() &&
                        std::fabs(sp.lift_m - m_ctrl.servo().geometry().stow_dz) < 1e-3;
    textio::format(reply, cap,
                  "OK INFO site=%.7f,%.7f,%.1f dut1=%.6f sync_arcsec=%.3f,%.3f offset_arcsec=%.3f,%.3f stowed=%d "
                  "lift_m=%.4f tick=%u\r\n",
                  m_site.lat_rad * kRadToDeg, m_site.lon_rad * kRadToDeg, m_site.height_m, m_dut1_s, saz * as, sel * as,
                  oaz * as, oel * as, stowed ? 1 : 0, sp.lift_m, static_cast<unsigned>(m_ctrl.tick()));
    return Exec::Done;
}

Exec ControllerBackend::execute(const Request& r, char* reply, std::size_t cap) {
    Command c;
    switch (r.op) {
        case Op::Preset:
            c.kind = Command::Kind::Preset;
            c.az = r.az;
            c.el = r.el;
            c.hexpol = r.hexpol;
            break;
        case Op::Stow: c.kind = Command::Kind::Stow; break;
        case Op::Stop: c.kind = Command::Kind::Stop; break;
        case Op::Neutral: c.kind = Command::Kind::Neutral; break;
        case Op::Track: c = trackCommand(r); break;
        case Op::Offset:
            c.kind = Command::Kind::Offsets;
            c.az = r.daz;
            c.el = r.del;
            c.hexpol = r.hexpol;
            break;
        case Op::ProtrackClear: c.kind = Command::Kind::ProtrackClear; break;
        case Op::ProtrackLoad: {  // LOAD = CLEAR, then the point: both queued, the point's result replied
            Command clear;
            clear.kind = Command::Kind::ProtrackClear;
            clear.source = Source::Remote;
            clear.id = nextId();
            if (m_inflight != Inflight::None || !m_ctrl.submit(clear)) return Exec::Busy;
        }
            [[fallthrough]];
        case Op::ProtrackAppend:
            c.kind = Command::Kind::ProtrackAppend;
            c.utc_ns = static_cast<std::int64_t>(r.utc_s * 1e9);
            c.az = r.az;
            c.el = r.el;
            c.hexpol = r.hexpol;
            break;
        case Op::ProtrackStart: c.kind = Command::Kind::ProtrackStart; break;
        case Op::Reset: c.kind = Command::Kind::Reset; break;
        case Op::CorrSwitch:
        case Op::CorrMode:
        case Op::Dut1:
        case Op::Site: return applySetting(r, reply, cap);
        case Op::Info: return info(reply, cap);
        case Op::Sync:
            c.kind = Command::Kind::Sync;
            c.sync_clear = r.sync_clear;
            c.ra = r.ra;
            c.dec = r.dec;
            break;
        case Op::Guide:
            c.kind = Command::Kind::OffsetsAdd;
            c.az = r.daz;
            c.el = r.del;
            break;
        default: {
            char why[kMaxReason];
            std::snprintf(why, sizeof why, "%s not available yet (the controller has no such mode)", opName(r.op));
            formatError(reply, cap, ErrCode::NotAvailable, why);
            return Exec::Done;
        }
    }
    c.source = Source::Remote;  // everything from the TCS is remote
    if (!submit(c, Inflight::Client)) return Exec::Busy;
    m_req = r;
    return Exec::Pending;
}

void ControllerBackend::afterTick() {
    CommandResult r = CommandResult::Ok;
    if (m_inflight != Inflight::None && !m_taken && m_ctrl.resultFor(m_id, r)) {
        // Done: its plan installed or refused (a motion command may take several ticks).
        if (m_inflight == Inflight::Internal) {
            m_internal_result = r;
            m_inflight = Inflight::None;
        } else {
            m_result = r;
            m_taken = true;
        }
    }
    TelemetryRecord rec;
    for (std::size_t k = 0; k < TelemetryRing::capacity() && m_ctrl.telemetry().pop(rec); ++k) {
        m_latest = rec;
        m_latest_utc_ns = m_utc_ns;
    }
}

bool ControllerBackend::completed(char* reply, std::size_t cap) {
    if (m_inflight != Inflight::Client || !m_taken) return false;
    m_inflight = Inflight::None;
    m_taken = false;
    const char* name = opName(m_req.op);
    if (m_result == CommandResult::Ok) {
        const double as = kRadToDeg * 3600.0;
        double daz = 0, del = 0;
        if (m_req.op == Op::Preset)
            textio::format(reply, cap, "OK PRESET %.7f %.7f %.7f\r\n", m_req.az * kRadToDeg, m_req.el * kRadToDeg,
                          m_req.hexpol * kRadToDeg);
        else if (m_req.op == Op::Sync) {
            m_ctrl.modes().syncOffset(daz, del);
            textio::format(reply, cap, "OK SYNC sync_arcsec=%.3f,%.3f\r\n", daz * as, del * as);
        } else if (m_req.op == Op::Guide) {
            m_ctrl.modes().offsetTarget(daz, del);
            textio::format(reply, cap, "OK GUIDE offset_arcsec=%.3f,%.3f\r\n", daz * as, del * as);
        }
        else
            std::snprintf(reply, cap, "OK %s\r\n", name);
        return true;
    }
    char why[kMaxReason];
    std::snprintf(why, sizeof why, "%s refused by the controller: %s", name, commandResultText(m_result));
    formatError(reply, cap, m_result == CommandResult::NotReady ? ErrCode::NotReady : ErrCode::Rejected, why);
    return true;
}

void ControllerBackend::status(StatusSnapshot& out) {
    out = StatusSnapshot();
    out.rec = m_latest;
    out.utc_ns = m_latest_utc_ns;
    // From the record's mode, so that one status line agrees with itself; joining() is the controller's now.
    const Mode m = out.rec.mode;
    const bool tracking = (m == Mode::Track || m == Mode::Protrack) && m == m_ctrl.modes().mode();
    out.track = tracking ? "controller" : "none";
    out.on_source = tracking && !m_ctrl.modes().joining() && out.rec.tracking_error < kOnSourceRad;
    out.corr_enabled = m_ctrl.servo().state().switches.enabled;
    out.optical = m_ctrl.servo().state().switches.mode == corr::Mode::Optical;
    out.safety = safety::stateName(m_ctrl.safetyOutput().state);
    out.cause = safety::causeName(m_ctrl.safetyOutput().first_cause);
    m_ctrl.hpcStatus(out.hpc, out.hpc_cause);
    out.eop = m_eop;
    out.log_dropped = m_log_dropped;
    out.clock_steps = m_ctrl.skyTime().steps();
    out.sky_behind_s = static_cast<double>(m_ctrl.skyTime().behindNs()) * 1e-9;
}

}  // namespace tcs
}  // namespace fw
