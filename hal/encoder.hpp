// hal encoders: EncoderReading, the AbsoluteEncoder interface, and EncoderScale, the one place where
// encoder counts and metres of jack length are converted (rounding to nearest, saturation at the range).
#pragma once
#include <cstdint>

namespace hal {

struct EncoderReading {
    std::int64_t counts = 0;        // raw absolute position, within the device's [min_count, max_count]
    bool valid = false;             // false: no fresh reading (bus timeout, device error, not yet read)
    std::int64_t timestamp_ns = 0;  // monotonic time of the sample (hal::Clock::monotonicNs)
};

// A main encoder (drive PDO) or an auxiliary encoder (CiA 406 on the safety bus).
class AbsoluteEncoder {
protected:
    ~AbsoluteEncoder() = default;  // not deleted through a AbsoluteEncoder*: no deleting destructor, no operator delete
public:
    // Latest sample; never blocks. valid=false when there is none.
    virtual EncoderReading read() = 0;
};

// Linear map length = offset_m + counts * metres_per_count over [min_count, max_count].
struct EncoderScale {
    double metres_per_count;
    double offset_m;  // jack length at count 0 (per-jack calibration)
    std::int64_t min_count;
    std::int64_t max_count;

    // Counts outside the range are clamped first (a reading cannot be outside it).
    constexpr double toMetres(std::int64_t counts) const {
        const std::int64_t c = counts < min_count ? min_count : (counts > max_count ? max_count : counts);
        return offset_m + static_cast<double>(c) * metres_per_count;
    }
    // Nearest count (ties round up, toward +inf), saturated at the range; NaN gives min_count.
    constexpr std::int64_t toCounts(double metres) const {
        const double x = (metres - offset_m) / metres_per_count;
        if (!(x >= static_cast<double>(min_count))) return min_count;  // also NaN
        if (x >= static_cast<double>(max_count)) return max_count;
        const double y = x + 0.5;
        std::int64_t t = static_cast<std::int64_t>(y);  // truncation; y > 0 here when min_count >= 0
        if (static_cast<double>(t) > y) --t;            // floor for negative ranges
        return t > max_count ? max_count : t;
    }
    // True when toCounts(metres) saturates or metres is NaN (the target is outside the encoder range).
    constexpr bool saturates(double metres) const {
        const double x = (metres - offset_m) / metres_per_count;
        return !(x >= static_cast<double>(min_count) - 0.5) || !(x < static_cast<double>(max_count) + 0.5);
    }
    constexpr double minMetres() const { return toMetres(min_count); }
    constexpr double maxMetres() const { return toMetres(max_count); }

    // An encoder on the worm shaft: jack length per worm turn = pitch / worm ratio.
    static constexpr EncoderScale fromGear(double pitch_m, double worm_ratio, std::int64_t counts_per_turn,
                                           std::int64_t turns, double offset_m) {
        return EncoderScale{pitch_m / worm_ratio / static_cast<double>(counts_per_turn), offset_m, 0,
                            counts_per_turn * turns - 1};
    }
};

// Mechanics (seed, appendix A): ball screw 20 mm per spindle turn, worm gear 10.67:1, bevel gear 4:1.
constexpr double kSpindlePitch_m = 0.020;
constexpr double kWormRatio = 10.67;
constexpr double kBevelRatio = 4.0;
constexpr double kJackLengthPerWormTurn_m = kSpindlePitch_m / kWormRatio;

// Main encoder: 13 bit x 4096 turns on the worm shaft, 2^25 counts, 0.2288 um of jack length per count.
constexpr std::int64_t kMainCountsPerTurn = 8192;
constexpr std::int64_t kMainTurns = 4096;
// Auxiliary encoder (safety): coarser, 12 bit x 4096 turns on the worm shaft, 2^24 counts, 0.4576 um/count.
constexpr std::int64_t kAuxCountsPerTurn = 4096;
constexpr std::int64_t kAuxTurns = 4096;
// Nominal zero offsets (count 0 a little below the 2.8 m stow stop, so counts grow with length over
// the whole 2.8-6.2 m travel); the real values come from per-jack calibration.
constexpr double kMainNominalOffset_m = 2.7;
constexpr double kAuxNominalOffset_m = 2.65;

constexpr EncoderScale mainEncoderScale(double offset_m = kMainNominalOffset_m) {
    return EncoderScale::fromGear(kSpindlePitch_m, kWormRatio, kMainCountsPerTurn, kMainTurns, offset_m);
}
constexpr EncoderScale auxEncoderScale(double offset_m = kAuxNominalOffset_m) {
    return EncoderScale::fromGear(kSpindlePitch_m, kWormRatio, kAuxCountsPerTurn, kAuxTurns, offset_m);
}

}  // namespace hal
