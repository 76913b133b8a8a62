// Shared fixtures of the corrections tests: a non-trivial correction set (pitch polynomials,
// sensors, reference angles, OT tilts, model coefficients, an irregular IT) and matching inputs.
// Declared where used (namespace corrtest) so that no extra header is needed.
#include "CppUTest/TestHarness.h"
#include "corrections/correction_set.hpp"

namespace corrtest {

using kin::kArcsec;
using kin::kDeg;

static void fill(corr::CorrectionSet& s) {
    s = corr::CorrectionSet();
    std::snprintf(s.label, sizeof s.label, "test set 2024-01");
    for (int i = 0; i < 6; ++i) {
        corr::PitchPolynomial& p = s.jack.pitch[i];
        p.centre_m = 4.5 + 0.01 * i;
        p.half_range_m = 1.75;
        for (int k = 0; k < corr::kPitchOrder; ++k) p.a[k] = ((k % 2) ? -1.0 : 1.0) * (30e-6 - 2e-6 * i) / (k + 1);
        s.jack.sensor_pos_m[i] = {0.4 + 0.02 * i, 2.2, 4.1 - 0.03 * i};
        s.jack.beta_ref[i] = (10.0 * i - 25.0) * kDeg;
    }
    corr::TelescopeParams& t = s.telescope;
    t.ot.hx = 300 * kArcsec;  // |H| = 516" = 8.6', the OT's tilt of about 9'
    t.ot.hy = -420 * kArcsec;
    corr::ModelCoefficients& m = t.model;
    m.ia = 60 * kArcsec;
    m.an = 12 * kArcsec;
    m.aw = -8 * kArcsec;
    m.ca_x = 20 * kArcsec;
    m.ca_y = -15 * kArcsec;
    m.npae = 10 * kArcsec;
    m.gc = 25 * kArcsec;
    m.gs = -6 * kArcsec;
    m.tc = 4 * kArcsec;
    m.ts = -3 * kArcsec;
    m.hp_xi = 0.5 * kArcsec / kDeg;
    m.hp_eta = -0.3 * kArcsec / kDeg;
    m.wa = -0.54 * kArcsec;
    m.we = -0.99 * kArcsec;
    m.ea = 1.4 * kArcsec;
    m.ee = 0.8 * kArcsec;
    m.kx = 0.02 * kArcsec;
    m.ke = -0.01 * kArcsec;
    corr::InterpolationTable& it = t.it;
    const double az[] = {0, 20, 45, 90, 130, 180, 200, 250, 300, 330};
    const double el[] = {30, 40, 55, 70, 80, 85, 90};
    const double pol[] = {-30, -10, 0, 15, 30};
    it.n_az = 10;
    it.n_el = 7;
    it.n_pol = 5;
    for (int k = 0; k < it.n_az; ++k) it.az[k] = az[k] * kDeg;
    for (int k = 0; k < it.n_el; ++k) it.el[k] = el[k] * kDeg;
    for (int k = 0; k < it.n_pol; ++k) it.pol[k] = pol[k] * kDeg;
    for (int ip = 0; ip < it.n_pol; ++ip)
        for (int ie = 0; ie < it.n_el; ++ie)
            for (int ia = 0; ia < it.n_az; ++ia) {
                const int idx = corr::InterpolationTable::index(ia, ie, ip);
                // Smooth part plus a deterministic jitter, up to ~50" near the zenith as in the seed.
                const double jitter = std::sin(1.7 * ia + 2.3 * ie + 0.7 * ip);
                it.daz[idx] = (20 * std::cos(az[ia] * kDeg) + 6 * jitter + 0.2 * pol[ip] + (el[ie] > 80 ? 40 : 0)) * kArcsec;
                it.del[idx] = (-15 * std::sin(az[ia] * kDeg) + 5 * jitter - 0.1 * el[ie]) * kArcsec;
            }
}

const corr::CorrectionSet& richSet() {
    static corr::CorrectionSet s;
    static bool done = false;
    if (!done) { fill(s); done = true; }
    return s;
}

corr::Inputs richInputs() {
    corr::Inputs in;
    for (int i = 0; i < 6; ++i) in.jack_temp_c[i] = {8.0 + i, 5.5 - 0.5 * i, 3.0 + 0.2 * i};
    in.weather = corr::Weather{680.0, 5.0, 40.0};
    for (int i = 0; i < 6; ++i) in.beta[i] = (12.0 * i - 20.0) * kDeg;
    in.hexpol = 10 * kDeg;
    in.az_rate = 0.05 * kDeg;
    in.el_rate = -0.02 * kDeg;
    in.wind_speed_mps = 8.0;
    in.wind_from = 75 * kDeg;
    return in;
}

std::string formatted(const corr::CorrectionSet& s) {
    std::vector<char> buf(4u << 20);
    std::size_t n = corr::formatCorrectionSet(s, buf.data(), buf.size());
    return std::string(buf.data(), n);
}

}  // namespace corrtest
