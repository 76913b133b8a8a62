// hal::LimitSwitches: snapshot of the hardwired switches (12 u-joint end switches, 6 x 2 jack end of
// travel, e-stop) as bitmasks. A set bit means tripped (or wire broken: the switches are normally closed).
#pragma once
#include <cstdint>
#include "hal/status.hpp"
#include "kinematics/types.hpp"

namespace hal {

constexpr int kJackCount = kin::kJacks;
constexpr int kUJointCount = 2 * kJackCount;  // 0-5 lower (cone) joints of jacks 0-5, 6-11 upper (platform) joints

// The switch index layout: a bit of ujoint_mask, and the index of a LimitSwitch fault in the
// supervisor's log (docs/safety.md): u-joints 0-11 as above, then 12-17 jack low ends, 18-23 high ends.
constexpr int lowerUJointSwitch(int jack) { return jack; }
constexpr int upperUJointSwitch(int jack) { return kJackCount + jack; }
constexpr int jackLowSwitch(int jack) { return kUJointCount + jack; }
constexpr int jackHighSwitch(int jack) { return kUJointCount + kJackCount + jack; }
constexpr int kSwitchCount = kUJointCount + 2 * kJackCount;

struct LimitSnapshot {
    std::uint16_t ujoint_mask = 0;    // bit j: u-joint j at an end switch (any axis, any direction)
    std::uint8_t jack_low_mask = 0;   // bit i: jack i at the retracted end of travel (2.8 m)
    std::uint8_t jack_high_mask = 0;  // bit i: jack i at the extended end of travel (6.2 m)
    bool estop = false;               // emergency stop pressed (or its loop open)
    bool valid = false;               // false: I/O node not answering; treat as everything tripped
    std::int64_t timestamp_ns = 0;    // monotonic time of the sample

    constexpr bool ujoint(int j) const { return j >= 0 && j < kUJointCount && ((ujoint_mask >> j) & 1u); }
    constexpr bool jackLow(int i) const { return i >= 0 && i < kJackCount && ((jack_low_mask >> i) & 1u); }
    constexpr bool jackHigh(int i) const { return i >= 0 && i < kJackCount && ((jack_high_mask >> i) & 1u); }
    // Anything that must stop the servo (invalid snapshot counts as tripped: fail safe).
    constexpr bool anyTripped() const {
        return !valid || estop || ujoint_mask != 0 || jack_low_mask != 0 || jack_high_mask != 0;
    }
};

constexpr std::uint16_t kUJointAllMask = (1u << kUJointCount) - 1u;
constexpr std::uint8_t kJackAllMask = (1u << kJackCount) - 1u;

class LimitSwitches {
protected:
    ~LimitSwitches() = default;  // not deleted through a LimitSwitches*: no deleting destructor, no operator delete
public:
    // Latest snapshot into out (always written; out.valid says whether it is fresh).
    // Ok, or Timeout when the I/O node is lost (out.valid = false).
    virtual Status read(LimitSnapshot& out) = 0;
};

}  // namespace hal
