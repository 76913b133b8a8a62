// The Protrack stack: at most 2000 (UTC, Az, El, hexpol) points in fixed storage, appendable while
// running (consumed points are dropped), interpolated by a cubic Hermite spline with three-point
// slopes (continuous position and velocity). The first and the last point have zero slope, so the
// motion starts from rest and comes to rest at the last point; a slope is frozen once its interval is
// entered, so points appended later never change the path already being followed.
#pragma once
#include <array>
#include <cstdint>
#include "kinematics/types.hpp"

namespace fw {

struct ProtrackPoint {
    std::int64_t utc_ns = 0;
    double az = 0, el = 0, hexpol = 0;  // rad; az is stored unwrapped (continuous from the previous point)
};

class ProtrackStack {
public:
    // 2000 points (56 B each, 112 kB); HEX_SMALL_RAM (the STM32H7-class build, docs/mcu.md) holds 500.
#if defined(HEX_SMALL_RAM) && HEX_SMALL_RAM
    static constexpr int kCapacity = 500;
#else
    static constexpr int kCapacity = 2000;
#endif

    void clear();
    int size() const { return m_size; }
    bool full() const { return m_size == kCapacity; }
    const ProtrackPoint& point(int k) const { return m_p[idx(k)]; }  // k = 0 oldest .. size-1
    const ProtrackPoint& back() const { return point(m_size - 1); }
    // Appends (the caller has validated it); az is unwrapped against the last point. False when full.
    bool push(const ProtrackPoint& p);

    enum class Where : std::uint8_t { Empty, Before, Inside, After };
    // The spline at utc_ns: angles and rates (rad/s). Before the first point: the first point; after
    // the last: the last (rates 0).
    Where eval(std::int64_t utc_ns, kin::MountAngles& out, double rates[3]) const;
    // The path time has reached utc_ns: freezes the slopes of the interval(s) up to it and drops the
    // points no longer needed (those before the interval containing utc_ns).
    void consume(std::int64_t utc_ns);
    std::int64_t firstUtc() const { return m_size ? point(0).utc_ns : 0; }
    std::int64_t lastUtc() const { return m_size ? back().utc_ns : 0; }

private:
    int idx(int k) const { return (m_head + k) % kCapacity; }
    // Slope of point k (rad/s per axis): frozen, or from its neighbours now.
    void slope(int k, double m[3]) const;
    void rawSlope(int k, double m[3]) const;

    std::array<ProtrackPoint, kCapacity> m_p{};
    std::array<std::array<double, 3>, kCapacity> m_slope{};
    int m_head = 0, m_size = 0;
    int m_frozen = 0;  // points [0, m_frozen) have frozen slopes
};

}  // namespace fw
