#include "host-sim/sim/wind.hpp"

#include <cmath>
#include "host-sim/sim/splitmix64.hpp"

namespace sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
double uniform01(sim::SplitMix64& r) { return (r.next() >> 11) * (1.0 / 9007199254740992.0); }
}  // namespace

double vonKarmanSu(double f_hz, double mean_mps, double sigma_mps, double length_m) {
    if (mean_mps <= 0.0) return 0.0;
    const double x = f_hz * length_m / mean_mps;
    return 4.0 * sigma_mps * sigma_mps * (length_m / mean_mps) / std::pow(1.0 + 70.8 * x * x, 5.0 / 6.0);
}

// Spectral representation (Shinozuka): log-spaced bands, one sinusoid per band at a random
// frequency inside it, amplitude sqrt(2 S(f) df), random phase. The platform's extent averages the
// short gusts: the aerodynamic admittance 1 / (1 + (2 f sqrt(A) / U)^(4/3)) (Vickery) scales S.
WindField::WindField(const WindParams& p, std::uint64_t seed) : m_p(p) {
    m_n = p.components < 0 ? 0 : (p.components > kMaxComponents ? kMaxComponents : p.components);
    const double sigma = p.turbulence_intensity * p.speed_mps;
    if (!(p.speed_mps > 0.0) || !(sigma > 0.0) || m_n == 0 || !(p.f_max_hz > p.f_min_hz) || !(p.f_min_hz > 0.0)) {
        m_n = 0;
        return;
    }
    sim::SplitMix64 rng(seed ^ 0x57494E44ull);  // "WIND"
    const double lr = std::log(p.f_max_hz / p.f_min_hz) / m_n;
    const double size = std::sqrt(p.drag_area_face_m2 > 0 ? p.drag_area_face_m2 : 1.0);
    double var = 0.0;
    for (int k = 0; k < m_n; ++k) {
        const double f0 = p.f_min_hz * std::exp(lr * k), f1 = p.f_min_hz * std::exp(lr * (k + 1));
        const double f = f0 + (f1 - f0) * uniform01(rng);
        const double adm = 1.0 / (1.0 + std::pow(2.0 * f * size / p.speed_mps, 4.0 / 3.0));
        const double s = vonKarmanSu(f, p.speed_mps, sigma, p.length_scale_m) * adm;
        m_amp[k] = std::sqrt(2.0 * s * (f1 - f0));
        m_omega[k] = 2.0 * kPi * f;
        m_phase[k] = 2.0 * kPi * uniform01(rng);
        var += 0.5 * m_amp[k] * m_amp[k];
    }
    m_sigma = std::sqrt(var);
}

double WindField::speed(double t_s) const {
    double u = m_p.speed_mps;
    for (int k = 0; k < m_n; ++k) u += m_amp[k] * std::cos(m_omega[k] * t_s + m_phase[k]);
    return u > 0.0 ? u : 0.0;
}

kin::Wrench windWrench(const WindParams& p, double u_mps, const kin::Pose& pose, const kin::LegSet& legs) {
    kin::DragModel d;
    d.air_density_kgpm3 = p.air_density_kgpm3;
    d.drag_area_face_m2 = p.drag_area_face_m2;
    d.drag_area_edge_m2 = p.drag_area_edge_m2;
    d.pressure_centre_m = p.pressure_centre_m;
    return kin::dragWrench(d, u_mps, p.from_deg * kPi / 180.0, pose, legs);
}

}  // namespace sim
