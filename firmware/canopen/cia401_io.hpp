// fw::canopen::Cia401Io: hal::LimitSwitches on the CiA 401 I/O node's TPDO1 (digital inputs 0x6000:1-4,
// normally closed loops, layout in firmware/canopen/pdo.hpp). Stale or lost -> invalid (fail safe).
#pragma once
#include <cstdint>
#include "firmware/canopen/master.hpp"
#include "hal/limit_switches.hpp"

namespace fw {
namespace canopen {

class Cia401Io final : public hal::LimitSwitches, public NodeListener {
public:
    explicit Cia401Io(std::uint8_t node = 0x20, std::uint32_t stale_cycles_invalid = 4)
        : m_node(node), m_stale_limit(stale_cycles_invalid) {}
    hal::Status read(hal::LimitSnapshot& out) override;

    bool onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) override;
    void onCycle(std::int64_t now_ns) override;
    void onNodeLost(NodeLoss why) override;
    void onBootStart() override;
    std::uint32_t badFrames() const { return m_bad; }

private:
    std::uint8_t m_node;
    std::uint32_t m_stale_limit;
    hal::LimitSnapshot m_snap{};
    bool m_have = false, m_lost = false;
    std::uint32_t m_this_cycle = 0, m_missed = 0, m_bad = 0;
};

}  // namespace canopen
}  // namespace fw
