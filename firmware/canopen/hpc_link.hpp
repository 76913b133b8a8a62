// fw::canopen::HpcLink: the ACU's view of the independent safety level (the HPC, docs/safety.md "Two
// levels"): its heartbeat (0x730) and state PDO (0x1B0) on can1, read from the frames no node of the
// master claims, and the reset request (0x230) the operator's RESET forwards to it.
#pragma once
#include <cstdint>
#include "firmware/canopen/master.hpp"
#include "hal/can.hpp"
#include "hal/node_health.hpp"
#include "safety/hpc.hpp"

namespace fw {
namespace canopen {

class HpcLink final : public ForeignFrameListener {
public:
    static constexpr std::int64_t kHeartbeatTimeoutNs = 125'000'000;  // 2.5 x its 50 ms

    bool onForeignFrame(const hal::CanRxFrame& f, std::int64_t now_ns) override;
    // The HPC's part of the node-health snapshot at now_ns (the last poll).
    void fill(hal::NodeHealthSnapshot& out, std::int64_t now_ns) const;
    // Operational (heartbeat within 125 ms, a state PDO heard) and its state says the envelope is clear.
    bool clear(std::int64_t now_ns) const;
    void requestReset(bool limit_override) {
        m_reset_pending = true;
        m_reset_override = limit_override;
    }
    // Sends a pending reset request on can1 (once).
    void transmit(hal::CanBus& can1);
    const safety::HpcStatePdo& last() const { return m_last; }
    bool heard() const { return m_state_t >= 0; }
    std::int64_t stateTimeNs() const { return m_state_t; }

private:
    safety::HpcStatePdo m_last;
    std::int64_t m_state_t = -1, m_hb_t = -1;
    bool m_reset_pending = false, m_reset_override = false;
};

}  // namespace canopen
}  // namespace fw
