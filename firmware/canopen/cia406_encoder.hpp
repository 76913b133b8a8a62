// fw::canopen::Cia406Encoder: hal::AbsoluteEncoder on a CiA 406 encoder's TPDO1 (position value 0x6004,
// synchronous): the auxiliary encoders of the safety path on can1. Stale, lost or out-of-range -> invalid.
#pragma once
#include <cstdint>
#include "firmware/canopen/master.hpp"
#include "hal/encoder.hpp"

namespace fw {
namespace canopen {

struct EncoderParams {
    std::uint8_t node = 0x11;
    hal::EncoderScale scale = hal::auxEncoderScale();
    std::uint32_t stale_cycles_invalid = 4;  // SYNCs without a TPDO before the reading is invalid
};

class Cia406Encoder final : public hal::AbsoluteEncoder, public NodeListener {
public:
    explicit Cia406Encoder(const EncoderParams& p = EncoderParams()) : m_p(p) {}
    hal::EncoderReading read() override;

    bool onPdo(const hal::CanRxFrame& f, std::int64_t now_ns) override;
    void onCycle(std::int64_t now_ns) override;
    void onNodeLost(NodeLoss why) override;
    void onBootStart() override;

    std::uint32_t badFrames() const { return m_bad; }
    std::uint32_t staleCycles() const { return m_stale; }
    std::uint32_t duplicates() const { return m_dup; }
    bool lost() const { return m_lost; }

private:
    EncoderParams m_p;
    std::int64_t m_counts = 0;
    std::int64_t m_ts = 0;
    bool m_have = false;
    bool m_lost = false;
    std::uint32_t m_this_cycle = 0, m_missed = 0, m_bad = 0, m_stale = 0, m_dup = 0;
};

}  // namespace canopen
}  // namespace fw
