// sim::SplitMix64: deterministic pseudo-random numbers (splitmix64) for simulation and fault injection
// (noise in host-sim's devices, frame loss on sim::SimCanNetwork): same seed, same sequence everywhere.
#pragma once
#include <cstdint>

namespace sim {

class SplitMix64 {
public:
    explicit SplitMix64(std::uint64_t seed = 0x9E3779B97F4A7C15ull) : m_state(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (m_state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    // Uniform integer in [-amplitude, amplitude] (amplitude >= 0).
    std::int64_t symmetric(std::int64_t amplitude) {
        if (amplitude <= 0) return 0;
        const std::uint64_t span = static_cast<std::uint64_t>(amplitude) * 2u + 1u;
        return static_cast<std::int64_t>(next() % span) - amplitude;  // modulo bias is negligible here
    }

private:
    std::uint64_t m_state;
};

}  // namespace sim
