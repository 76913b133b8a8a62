// sim::WindField: mean wind with along-wind gusts from the von Karman spectrum (docs/plant.md), as a
// sum of sinusoids fixed at construction from a seed; sim::windWrench: its drag force on the
// platform and receivers. Deterministic for a seed; no allocation after construction.
#pragma once
#include <array>
#include <cstdint>
#include "kinematics/statics.hpp"

namespace sim {

struct WindParams {
    double speed_mps = 0.0;             // mean speed at the platform
    double from_deg = 0.0;              // direction it blows from, North through East
    double air_density_kgpm3 = 0.86;    // ISA at 3400 m
    double drag_area_face_m2 = 34.0;    // Cd * A with the wind along the platform normal
    double drag_area_edge_m2 = 8.0;     // Cd * A with the wind across it (edge, receivers, cables)
    kin::Vec3 pressure_centre_m = kin::Vec3(0.0, 0.0, 0.6);  // platform frame, from the joint centroid
    double turbulence_intensity = 0.15; // sigma_u / mean speed
    double length_scale_m = 50.0;       // von Karman integral length scale of u
    int components = 200;               // sinusoids (<= kMaxComponents)
    double f_min_hz = 0.001, f_max_hz = 5.0;
};

class WindField {
public:
    static constexpr int kMaxComponents = 400;
    WindField() = default;
    WindField(const WindParams& p, std::uint64_t seed);
    // Along-wind speed at time t (s): mean plus gust (never negative).
    double speed(double t_s) const;
    double sigma() const { return m_sigma; }  // rms of the synthesised gust (m/s)
    const WindParams& params() const { return m_p; }

private:
    WindParams m_p;
    int m_n = 0;
    double m_sigma = 0.0;
    std::array<double, kMaxComponents> m_amp{}, m_omega{}, m_phase{};
};

// von Karman along-wind spectrum, one-sided (m^2/s^2 per Hz).
double vonKarmanSu(double f_hz, double mean_mps, double sigma_mps, double length_m);

// Drag force of speed u along the wind on the platform at the pose, at its centre of pressure.
kin::Wrench windWrench(const WindParams& p, double u_mps, const kin::Pose& pose, const kin::LegSet& legs);

}  // namespace sim
