// The ICD backend on fw::Controller: maps requests onto fw::Command (one in the controller's queue at
// a time; its CommandResult, once the controller has planned it, becomes the reply), settings
// (corrections, DUT1, site) and the status.
#pragma once
#include <cstdint>
#include "firmware/controller.hpp"
#include "firmware/tcs/tcs_server.hpp"
#include "kinematics/sky.hpp"

namespace fw {
namespace tcs {

// Built without RTTI: host code composes it rather than deriving from it.
class ControllerBackend final : public Backend {
public:
    explicit ControllerBackend(Controller& c) : m_ctrl(c) {}

    // Preset, Stow, Stop, Neutral -> the controller's queue (Pending); CORR switches and mode, DUT1,
    // SITE -> applied here (Done); everything else: ERR 40 not available yet.
    Exec execute(const Request& r, char* reply, std::size_t cap) override;
    bool completed(char* reply, std::size_t cap) override;
    // The newest record; track = controller in Track / Protrack, onsource within 1 arcsec once joined.
    void status(StatusSnapshot& out) override;

    // Call after every controller tick: takes the result of the command in flight once the controller
    // has done it (Controller::resultFor: a motion command's plan takes ticks, docs/icd.md) and keeps
    // the newest telemetry record (drains the controller's ring).
    void afterTick();
    // A command from the ACU itself (hexsim serve's emulated tracking): false while another is in flight.
    bool submitInternal(const Command& c);
    bool idle() const { return m_inflight == Inflight::None; }
    // Result of the last internal command once taken (Ok until then).
    CommandResult internalResult() const { return m_internal_result; }
    void clearInternalResult() { m_internal_result = CommandResult::Ok; }

    double dut1() const { return m_dut1_s; }
    const kin::Site& site() const { return m_site; }
    // The configured site, before the loop (SITE over the TCS may change it later).
    void configureSite(const kin::Site& s) {
        m_site = s;
        m_ctrl.modes().tracker().setSite(m_site, m_dut1_s);
    }
    std::int64_t utcNs() const { return m_utc_ns; }
    void setUtcNs(std::int64_t utc_ns) { m_utc_ns = utc_ns; }  // the board's UTC, each tick (0: none)
    // The IERS state (fw::eopStateName, a string literal) and the log records dropped, for the status.
    void setTimeHealth(const char* eop, std::uint32_t log_dropped) {
        m_eop = eop;
        m_log_dropped = log_dropped;
    }
    const TelemetryRecord& latest() const { return m_latest; }

private:
    Controller& m_ctrl;
    enum class Inflight : std::uint8_t { None, Client, Internal };
    bool submit(const Command& c, Inflight who);
    // Ids of the backend's commands without one: the top bit set (the ACU's own are small numbers).
    static constexpr std::uint32_t kIdBase = 0x80000000u;
    std::uint32_t nextId();
    Exec applySetting(const Request& r, char* reply, std::size_t cap);
    Exec info(char* reply, std::size_t cap);

    Inflight m_inflight = Inflight::None;
    bool m_taken = false;
    std::uint32_t m_id = 0;     // of the command in flight
    std::uint32_t m_seq = 0;
    Request m_req;              // the client's command in flight (for the reply)
    CommandResult m_result = CommandResult::Ok;
    CommandResult m_internal_result = CommandResult::Ok;
    TelemetryRecord m_latest;
    double m_dut1_s = 0.0;
    kin::Site m_site = kin::kMaunaLoa;
    std::int64_t m_utc_ns = 0;
    std::int64_t m_latest_utc_ns = 0;  // UTC of the tick that wrote m_latest
    const char* m_eop = "none";
    std::uint32_t m_log_dropped = 0;
};

}  // namespace tcs
}  // namespace fw
