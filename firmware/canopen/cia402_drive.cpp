#include "firmware/canopen/cia402_drive.hpp"

#include <cmath>

namespace fw {
namespace canopen {

std::int32_t VelocityScale::toWire(double v) const {
    const double x = v / metres_per_count;
    if (!(x == x)) return 0;  // NaN
    if (x >= 2147483647.0) return 2147483647;
    if (x <= -2147483648.0) return -2147483647 - 1;
    return static_cast<std::int32_t>(std::lround(x));  // half away from zero: symmetric for +-v
}

Cia402Drive::Cia402Drive(const DriveParams& p) : m_p(p), m_vscale{p.scale.metres_per_count} {}

hal::DriveState Cia402Drive::state() const {
    if (m_lost || m_local_fault) return hal::DriveState::Fault;
    if (!m_have_status) return hal::DriveState::NotReady;
    return m_state;
}

std::uint16_t Cia402Drive::faultCode() const {
    if (m_lost) return hal::drive_fault::kCommunication;
    if (m_local_fault) return m_local_fault;
    if (m_have_status && m_state == hal::DriveState::Fault)
        return m_emcy_code ? m_emcy_code : drive_local_fault::kFaultNoEmcy;
    return hal::drive_fault::kNone;
}

hal::Status Cia402Drive::enable() {
    if (m_lost) return hal::Status::Timeout;
    const hal::DriveState s = state();
    if (s == hal::DriveState::Fault) return hal::Status::Fault;
    if (s == hal::DriveState::QuickStopActive || m_request == Request::QuickStop) return hal::Status::NotReady;
    if (m_request != Request::Enabled) {
        m_request = Request::Enabled;
        m_watched_state = s;
        m_watch_since_ns = m_now_ns;
    }
    return hal::Status::Ok;
}

hal::Status Cia402Drive::disable() {
    if (m_lost) return hal::Status::Timeout;
    m_request = Request::Disabled;
    m_target = 0;
    return hal::Status::Ok;
}

hal::Status Cia402Drive::quickStop() {
    if (m_lost) return hal::Status::Timeout;
    m_request = Request::QuickStop;
    m_target = 0;
    return hal::Status::Ok;
}

hal::Status Cia402Drive::faultReset() {
    if (m_lost) return hal::Status::Timeout;
    if (m_local_fault) {  // driver-side faults clear here; the drive itself may still need its edge
        m_local_fault = 0;
        m_missed_cycles = 0;
        m_bad_in_row = 0;
    }
    if (m_have_status && m_state == hal::DriveState::Fault) {
        m_reset_pending = true;
        m_reset_edge_sent = false;
    }
    m_request = Request::Disabled;
    m_target = 0;
    return hal::Status::Ok;
}

hal::Status Cia402Drive::setVelocity(double v) {
    if (!std::isfinite(v)) return hal::Status::Invalid;
    if (m_lost) return hal::Status::Timeout;
    if (state() != hal::DriveState::OperationEnabled || m_request != Request::Enabled) {
        m_target = 0;
        return hal::Status::NotReady;
    }
    m_target = m_vscale.toWire(v);
    return hal::Status::Ok;
}

hal::EncoderReading Cia402Drive::read() {
    hal::EncoderReading r;
    r.counts = m_position;
    r.timestamp_ns = m_position_ns;
    r.valid = m_position_ok && !m_lost && m_missed_cycles < m_p.stale_cycles_invalid;
    return r;
}

bool Cia402Drive::onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) {
    DriveTpdo t;
    if (!decodeDriveTpdo(f.frame, t) || nodeOf(f.frame.cobId()) != m_p.node) {
        ++m_counters.bad;
        if (++m_bad_in_row >= m_p.bad_pdo_fault && !m_local_fault) m_local_fault = drive_local_fault::kBadPdo;
        return false;
    }
    const DecodedStatus d = decodeStatusword(t.statusword);
    const bool in_range = t.position >= m_p.scale.min_count && t.position <= m_p.scale.max_count;
    if (!d.valid || !in_range) {
        ++m_counters.bad;
        if (!in_range) ++m_counters.out_of_range;
        if (++m_bad_in_row >= m_p.bad_pdo_fault && !m_local_fault) m_local_fault = drive_local_fault::kBadPdo;
        return false;
    }
    m_bad_in_row = 0;
    if (m_pdo_this_cycle > 0) ++m_counters.duplicate;  // a second TPDO for one SYNC: the later one wins
    ++m_pdo_this_cycle;
    ++m_counters.tpdo;
    m_status = t.statusword;
    m_have_status = true;
    if (d.state != hal::DriveState::Fault) m_emcy_code = 0;
    m_state = d.state;
    m_mode_display = t.mode_display;
    m_position = t.position;
    m_position_ok = true;
    m_position_ns = now_ns;
    m_missed_cycles = 0;
    return true;
}

void Cia402Drive::onCycle(std::int64_t now_ns) {
    m_now_ns = now_ns;
    if (m_have_status) {
        if (m_pdo_this_cycle == 0) {
            ++m_counters.stale;
            if (++m_missed_cycles >= m_p.stale_cycles_fault && !m_local_fault && !m_lost)
                m_local_fault = drive_local_fault::kPdoStale;
        }
    }
    m_pdo_this_cycle = 0;
    // Enable sequence watchdog: each transition must happen within transition_timeout_ns.
    if (m_request == Request::Enabled && !m_local_fault && !m_lost) {
        const hal::DriveState s = state();
        if (s == hal::DriveState::OperationEnabled || s != m_watched_state) {
            m_watched_state = s;
            m_watch_since_ns = now_ns;
        } else if (now_ns - m_watch_since_ns > m_p.transition_timeout_ns) {
            m_local_fault = s == hal::DriveState::SwitchedOn && m_mode_display != kModeCsv
                                ? drive_local_fault::kModeNotAccepted
                                : drive_local_fault::kEnableTimeout;
            m_request = Request::Disabled;
            m_target = 0;
        }
    }
}

void Cia402Drive::onEmcy(const Emcy& e, std::int64_t) {
    ++m_counters.emcy;
    if (e.code != 0) m_emcy_code = e.code;
}

void Cia402Drive::onNodeLost(NodeLoss) {
    m_lost = true;
    m_request = Request::Disabled;
    m_target = 0;
}

// As at power-up: no status (NotReady) until the first TPDO, disabled, no fault of this driver's own.
void Cia402Drive::onBootStart() {
    m_lost = false;
    m_request = Request::Disabled;
    m_reset_pending = false;
    m_reset_edge_sent = false;
    m_have_status = false;
    m_state = hal::DriveState::NotReady;
    m_target = 0;
    m_position_ok = false;
    m_pdo_this_cycle = 0;
    m_missed_cycles = 0;
    m_bad_in_row = 0;
    m_local_fault = 0;
    m_emcy_code = 0;
    m_mode_cmd = kModeCsv;
}

// The controlword for the next SYNC from the request and the last reported state.
std::uint16_t Cia402Drive::nextControlword(std::int32_t& target, std::int8_t& mode) {
    target = 0;
    mode = m_mode_cmd;
    const hal::DriveState s = m_have_status ? m_state : hal::DriveState::NotReady;
    if (s == hal::DriveState::Fault) {
        if (m_reset_pending) {
            if (!m_reset_edge_sent && m_last_cw & cw::kFaultReset) return cw::kDisableVoltage;  // low first
            if (!m_reset_edge_sent) {
                m_reset_edge_sent = true;
                return cw::kFaultReset;  // the rising edge
            }
            m_reset_pending = false;
        }
        return cw::kDisableVoltage;
    }
    m_reset_pending = false;
    const std::uint16_t halt = m_halt ? cw::kHalt : 0;
    if (m_local_fault) return cw::kDisableVoltage;
    switch (m_request) {
        case Request::Disabled: return cw::kDisableVoltage;
        case Request::QuickStop:
            if (s == hal::DriveState::OperationEnabled || s == hal::DriveState::QuickStopActive) return cw::kQuickStop;
            if (s == hal::DriveState::SwitchOnDisabled) m_request = Request::Disabled;
            return cw::kDisableVoltage;
        case Request::Enabled:
            switch (s) {
                case hal::DriveState::NotReady: return cw::kDisableVoltage;
                case hal::DriveState::SwitchOnDisabled: return cw::kShutdown;
                case hal::DriveState::ReadyToSwitchOn: return cw::kSwitchOn;
                case hal::DriveState::SwitchedOn:
                    // Mode change only here, with the target zeroed; enable once the drive shows CSV.
                    m_mode_cmd = kModeCsv;
                    mode = kModeCsv;
                    return m_mode_display == kModeCsv ? static_cast<std::uint16_t>(cw::kEnableOperation | halt)
                                                      : cw::kSwitchOn;
                case hal::DriveState::OperationEnabled:
                    target = m_halt ? 0 : m_target;
                    return static_cast<std::uint16_t>(cw::kEnableOperation | halt);
                case hal::DriveState::QuickStopActive: return cw::kQuickStop;
                case hal::DriveState::Fault: return cw::kDisableVoltage;
            }
    }
    return cw::kDisableVoltage;
}

bool Cia402Drive::buildRpdo(hal::CanFrame& out) {
    DriveRpdo p;
    p.controlword = nextControlword(p.target_velocity, p.mode);
    m_last_cw = p.controlword;
    m_last_target = p.target_velocity;
    out = encodeDriveRpdo(m_p.node, p);
    return true;
}

}  // namespace canopen
}  // namespace fw
