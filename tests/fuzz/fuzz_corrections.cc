// libFuzzer target for the correction-set parser (not part of the unit-test build: .cc).
// make test runs it for a few seconds (scripts/fuzz.sh --group fuzz_corrections), make fuzz for
// FUZZ_RUNS inputs; seed corpus tests/fuzz/corpus/fuzz_corrections/.
// Invariants checked: no crash or sanitizer report; a rejected text leaves the destination
// untouched and names a line within the text (+1); an accepted set passes its own range checks and
// survives format -> parse with every field the same: integers, switches and the label exactly,
// doubles to 1e-15 relative (the file holds degrees and arcsec, the set radians: v * kDeg / kDeg
// may differ from v in the last bit), the IT's float nodes exactly.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>
#include "corrections/correction_set.hpp"

namespace {
corr::CorrectionSet g_out, g_copy, g_again;
std::vector<char> g_buf(2u << 20);

void check(bool ok) {
    if (!ok) std::abort();
}
void near(double a, double b) {
    check(std::isfinite(a) && std::isfinite(b) && std::fabs(a - b) <= 1e-15 * std::fmax(std::fabs(a), std::fabs(b)));
}
template <std::size_t N>
void near(const std::array<double, N>& a, const std::array<double, N>& b, int n = static_cast<int>(N)) {
    for (int k = 0; k < n; ++k) near(a[static_cast<std::size_t>(k)], b[static_cast<std::size_t>(k)]);
}
// Every field of two sets (the second parsed from the first one's text).
void sameSet(const corr::CorrectionSet& a, const corr::CorrectionSet& b) {
    check(a.version == b.version && std::memcmp(a.label, b.label, sizeof a.label) == 0);
    check(a.defaults.mode == b.defaults.mode && a.defaults.enabled == b.defaults.enabled);
    for (std::size_t i = 0; i < 6; ++i) {
        near(a.jack.pitch[i].centre_m, b.jack.pitch[i].centre_m);
        near(a.jack.pitch[i].half_range_m, b.jack.pitch[i].half_range_m);
        near(a.jack.pitch[i].a, b.jack.pitch[i].a);
        near(a.jack.sensor_pos_m[i], b.jack.sensor_pos_m[i]);
    }
    near(a.jack.alpha_per_k, b.jack.alpha_per_k);
    near(a.jack.reference_c, b.jack.reference_c);
    near(a.jack.beta_ref, b.jack.beta_ref);
    near(a.jack.screw_pitch_m, b.jack.screw_pitch_m);
    near(a.jack.cone_alpha_per_k, b.jack.cone_alpha_per_k);
    near(a.jack.cone_reference_c, b.jack.cone_reference_c);
    const corr::RefractionParams &ra = a.telescope.refraction, &rb = b.telescope.refraction;
    near(ra.weather.pressure_hpa, rb.weather.pressure_hpa);
    near(ra.weather.temp_c, rb.weather.temp_c);
    near(ra.weather.humidity_pct, rb.weather.humidity_pct);
    near(ra.k_dry, rb.k_dry);
    near(ra.k_wet, rb.k_wet);
    near(ra.sat_c0, rb.sat_c0);
    near(ra.sat_c1, rb.sat_c1);
    near(ra.sat_c2, rb.sat_c2);
    near(ra.optical_factor, rb.optical_factor);
    near(a.telescope.ot.hx, b.telescope.ot.hx);
    near(a.telescope.ot.hy, b.telescope.ot.hy);
    const corr::ModelCoefficients &ma = a.telescope.model, &mb = b.telescope.model;
    const double va[] = {ma.ca, ma.ie, ma.ia, ma.an, ma.aw, ma.ca_x, ma.ca_y, ma.npae, ma.gc, ma.gs, ma.tc, ma.ts, ma.hp_xi,
                         ma.hp_eta, ma.wa, ma.we, ma.windup_rate, ma.ea, ma.ee, ma.kx, ma.ke};
    const double vb[] = {mb.ca, mb.ie, mb.ia, mb.an, mb.aw, mb.ca_x, mb.ca_y, mb.npae, mb.gc, mb.gs, mb.tc, mb.ts, mb.hp_xi,
                         mb.hp_eta, mb.wa, mb.we, mb.windup_rate, mb.ea, mb.ee, mb.kx, mb.ke};
    static_assert(sizeof(corr::ModelCoefficients) == sizeof va, "a model coefficient is missing here");
    for (std::size_t k = 0; k < sizeof va / sizeof va[0]; ++k) near(va[k], vb[k]);
    const corr::InterpolationTable &ta = a.telescope.it, &tb = b.telescope.it;
    check(ta.n_az == tb.n_az && ta.n_el == tb.n_el && ta.n_pol == tb.n_pol);
    near(ta.az, tb.az, ta.n_az);
    near(ta.el, tb.el, ta.n_el);
    near(ta.pol, tb.pol, ta.n_pol);
    for (int ip = 0; ip < ta.n_pol; ++ip)
        for (int ie = 0; ie < ta.n_el; ++ie)
            for (int ia = 0; ia < ta.n_az; ++ia) {
                const auto i = static_cast<std::size_t>(corr::InterpolationTable::index(ia, ie, ip));
                check(ta.daz[i] == tb.daz[i] && ta.del[i] == tb.del[i]);
            }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const char* text = reinterpret_cast<const char*>(data);
    std::memset(static_cast<void*>(&g_out), 0x33, sizeof g_out);
    std::memcpy(static_cast<void*>(&g_copy), &g_out, sizeof g_out);
    corr::ParseError err;
    if (!corr::parseCorrectionSet(text, size, g_out, err)) {
        if (std::memcmp(&g_out, &g_copy, sizeof g_out) != 0) std::abort();
        std::size_t lines = 1;
        for (std::size_t i = 0; i < size; ++i) lines += text[i] == '\n';
        if (err.line < 1 || static_cast<std::size_t>(err.line) > lines + 1) std::abort();
        if (std::strlen(err.reason) == 0) std::abort();
        return 0;
    }
    const corr::InterpolationTable& t = g_out.telescope.it;
    if (t.n_az < 1 || t.n_az > corr::kItMaxAz || t.n_el < 1 || t.n_el > corr::kItMaxEl || t.n_pol < 1 ||
        t.n_pol > corr::kItMaxPol)
        std::abort();
    for (int k = 1; k < t.n_el; ++k)
        if (!(t.el[k] > t.el[k - 1])) std::abort();
    const std::size_t n = corr::formatCorrectionSet(g_out, g_buf.data(), g_buf.size());
    if (n == 0 || !corr::parseCorrectionSet(g_buf.data(), n, g_again, err)) std::abort();
    sameSet(g_out, g_again);
    // Exercise the per-tick paths on the accepted set.
    corr::Switches sw = g_out.defaults;
    corr::Inputs in;
    corr::Values v;
    double az, el;
    corr::telescopeInverse(g_out.telescope, sw, in, 1.0, 0.8, az, el, v);
    if (!std::isfinite(az) || !std::isfinite(el)) std::abort();
    return 0;
}
