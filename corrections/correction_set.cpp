#include "corrections/correction_set.hpp"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "textio/text_check.hpp"
#include "textio/number.hpp"

namespace corr {

namespace {

using kin::kArcsec;
using kin::kDeg;

constexpr int kMaxLine = static_cast<int>(kMaxLineBytes);
constexpr int kMaxWords = 80;

enum Section { kNone = -1, kOptions, kPitchS, kThermalS, kRotationS, kConeS, kRefractionS, kOtS, kModelS, kItS, kSections };
const char* const kSectionNames[kSections] = {"options", "pitch", "thermal", "rotation", "cone",
                                              "refraction", "ot", "model", "it"};
const bool kRequired[kSections] = {false, true, true, true, false, false, false, false, true};

// Everything but the IT values, which pass 2 writes straight into the destination.
struct Draft {
    int version = kFormatVersion;
    char label[64] = {};
    Switches defaults;
    JackParams jack;
    RefractionParams refraction;
    OtTilt ot;
    ModelCoefficients model;
    int n_az = 0, n_el = 0, n_pol = 0;
    std::array<double, kItMaxAz> az{};
    std::array<double, kItMaxEl> el{};
    std::array<double, kItMaxPol> pol{};
};

struct Key {
    const char* name;
    double* dst;
    double scale;  // file unit -> SI
    double lo, hi; // accepted range, file units
};

class Parser {
public:
    Parser(const char* text, std::size_t size, Draft& d, ItValue* daz, ItValue* del, ParseError& err)
        : m_text(text), m_size(size), m_d(d), m_daz(daz), m_del(del), m_err(err) {}
    bool run();

private:
    bool fail(const char* fmt, const char* a = "", const char* b = "") {
        m_err.line = m_line;
        textio::format(m_err.reason, sizeof m_err.reason, fmt, a, b);
        return false;
    }
    bool number(const char* w, double lo, double hi, double& v);
    bool index(const char* w, int n, int& i);
    bool want(int count);
    bool line();
    bool beginSection(const char* name);
    bool endSection();
    bool sectionLine();
    bool optionsLine();
    bool optionsMode();
    bool optionsEnable();
    bool pitchLine();
    bool thermalLine();
    bool thermalSensors();
    bool rotationLine();
    bool rotationBetaRef();
    bool coneLine();
    bool refractionLine();
    bool otLine();
    bool modelLine();
    bool itLine();
    bool itNode();
    bool keyLine(Key* keys, int n, bool* seen);
    bool itAxis(double* axis, int& n, int max, double lo, double hi, bool wraps);

    const char* m_text;
    std::size_t m_size;
    Draft& m_d;
    ItValue* m_daz;
    ItValue* m_del;
    ParseError& m_err;

    int m_line = 0;
    char m_buf[kMaxLine + 1];
    char* m_w[kMaxWords];
    int m_nw = 0;

    bool m_header = false, m_footer = false;
    int m_section = kNone;
    bool m_seen_section[kSections] = {};
    bool m_seen_jack[kin::kJackCount] = {};
    bool m_seen_key[32] = {};
    bool m_seen_mode = false, m_seen_enable = false, m_seen_label = false;
    std::uint8_t m_node_seen[kItMaxNodes / 8 + 1] = {};
    int m_nodes = 0;
};

bool Parser::number(const char* w, double lo, double hi, double& v) {
    if (!textio::parseDouble(w, v)) return fail("not a finite number: '%.40s'", w);
    if (v < lo || v > hi) {
        char range[64];
        textio::format(range, sizeof range, "[%g, %g]", lo, hi);
        return fail("value '%.40s' out of range %s", w, range);
    }
    return true;
}

bool Parser::index(const char* w, int n, int& i) {
    int v = 0, digits = 0;
    for (const char* s = w; *s; ++s) {
        if (*s < '0' || *s > '9' || digits > 4) return fail("index must be an integer 1..N: '%.40s'", w);
        v = v * 10 + (*s - '0');
        ++digits;
    }
    if (digits == 0 || v < 1 || v > n) {
        char lim[32];
        std::snprintf(lim, sizeof lim, "%d", n);
        return fail("index '%.40s' out of range 1..%s", w, lim);
    }
    i = v - 1;
    return true;
}

bool Parser::want(int count) {
    if (m_nw - 1 == count) return true;
    char msg[48];
    std::snprintf(msg, sizeof msg, "%d", count);
    return fail("'%.40s' takes %s values", m_w[0], msg);
}

bool Parser::keyLine(Key* keys, int n, bool* seen) {
    for (int k = 0; k < n; ++k) {
        if (std::strcmp(m_w[0], keys[k].name) != 0) continue;
        if (seen[k]) return fail("duplicate key '%.40s'", m_w[0]);
        if (!want(1)) return false;
        double v;
        if (!number(m_w[1], keys[k].lo, keys[k].hi, v)) return false;
        *keys[k].dst = v * keys[k].scale;
        seen[k] = true;
        return true;
    }
    return fail("unknown key '%.40s' in section '%.20s'", m_w[0], kSectionNames[m_section]);
}

bool Parser::itAxis(double* axis, int& n, int max, double lo, double hi, bool wraps) {
    if (n != 0) return fail("duplicate axis '%.40s'", m_w[0]);
    if (m_nodes != 0) return fail("axis '%.40s' after the first node", m_w[0]);
    const int count = m_nw - 1;
    if (count < 1 || count > max) {
        char lim[32];
        std::snprintf(lim, sizeof lim, "%d", max);
        return fail("axis '%.40s' needs 1..%s values", m_w[0], lim);
    }
    for (int k = 0; k < count; ++k) {
        double v;
        if (!number(m_w[1 + k], lo, hi, v)) return false;
        axis[k] = v * kDeg;
        if (k > 0 && !(axis[k] > axis[k - 1])) return fail("axis '%.40s' not strictly increasing at '%.40s'", m_w[0], m_w[1 + k]);
    }
    if (wraps && count > 1 && !(axis[count - 1] - axis[0] < 2 * kin::kPi))
        return fail("azimuth axis spans 360 deg or more");
    n = count;
    return true;
}

bool Parser::beginSection(const char* name) {
    for (int s = 0; s < kSections; ++s) {
        if (std::strcmp(name, kSectionNames[s]) != 0) continue;
        if (m_seen_section[s]) return fail("duplicate section '%.40s'", name);
        m_seen_section[s] = true;
        m_section = s;
        for (bool& b : m_seen_jack) b = false;
        for (bool& b : m_seen_key) b = false;
        return true;
    }
    return fail("unknown section '%.40s'", name);
}

bool Parser::endSection() {
    const char* name = kSectionNames[m_section];
    switch (m_section) {
        case kPitchS: case kThermalS: case kRotationS:
            for (int i = 0; i < kin::kJacks; ++i)
                if (!m_seen_jack[i]) {
                    char j[8];
                    std::snprintf(j, sizeof j, "%d", i + 1);
                    return fail("section '%.20s' lacks jack %s", name, j);
                }
            break;
        case kItS: {
            if (m_d.n_az == 0 || m_d.n_el == 0 || m_d.n_pol == 0) return fail("section 'it' needs az_deg, el_deg and hexpol_deg");
            const int need = m_d.n_az * m_d.n_el * m_d.n_pol;
            if (m_nodes != need) {
                char msg[48];
                std::snprintf(msg, sizeof msg, "%d of %d", m_nodes, need);
                return fail("section 'it' has %s nodes", msg);
            }
            break;
        }
        default: break;
    }
    m_section = kNone;
    return true;
}

// One handler per section kind: each knows its own keys and bounds; sectionLine only routes.
bool Parser::sectionLine() {
    switch (m_section) {
        case kOptions: return optionsLine();
        case kPitchS: return pitchLine();
        case kThermalS: return thermalLine();
        case kRotationS: return rotationLine();
        case kConeS: return coneLine();
        case kRefractionS: return refractionLine();
        case kOtS: return otLine();
        case kModelS: return modelLine();
        case kItS: return itLine();
        default: return fail("internal: no section");
    }
}

bool Parser::optionsLine() {
    const char* key = m_w[0];
    if (!std::strcmp(key, "mode")) return optionsMode();
    if (!std::strcmp(key, "enable")) return optionsEnable();
    return fail("unknown key '%.40s' in section '%.20s'", key, "options");
}

bool Parser::optionsMode() {
    if (m_seen_mode) return fail("duplicate key 'mode'");
    if (!want(1)) return false;
    if (!std::strcmp(m_w[1], "radio")) m_d.defaults.mode = Mode::Radio;
    else if (!std::strcmp(m_w[1], "optical")) m_d.defaults.mode = Mode::Optical;
    else return fail("mode must be radio or optical, not '%.40s'", m_w[1]);
    m_seen_mode = true;
    return true;
}

bool Parser::optionsEnable() {
    if (m_seen_enable) return fail("duplicate key 'enable'");
    static const char* const names[8] = {"pitch", "thermal", "rotation", "cone", "refraction", "ot", "it", "model"};
    unsigned mask = 0;
    for (int k = 1; k < m_nw; ++k) {
        if (!std::strcmp(m_w[k], "all")) { mask = kAllCorrections; continue; }
        if (!std::strcmp(m_w[k], "none")) continue;
        int b = 0;
        while (b < 8 && std::strcmp(m_w[k], names[b]) != 0) ++b;
        if (b == 8) return fail("unknown correction '%.40s' in enable", m_w[k]);
        mask |= 1u << b;
    }
    m_d.defaults.enabled = mask;
    m_seen_enable = true;
    return true;
}

bool Parser::pitchLine() {
    const char* key = m_w[0];
    if (std::strcmp(key, "jack")) return fail("unknown key '%.40s' in section '%.20s'", key, "pitch");
    if (!want(2 + 1 + kPitchOrder)) return false;
    int i;
    if (!index(m_w[1], 6, i)) return false;
    if (m_seen_jack[i]) return fail("duplicate jack %.40s in section 'pitch'", m_w[1]);
    PitchPolynomial p;
    if (!number(m_w[2], 0.0, 10.0, p.centre_m) || !number(m_w[3], 0.01, 10.0, p.half_range_m)) return false;
    double bound = 0.0;
    for (int k = 0; k < kPitchOrder; ++k) {
        if (!number(m_w[4 + k], -0.01, 0.01, p.a[k])) return false;
        bound += (k + 1) * std::fabs(p.a[k]);
    }
    // |dL/dL| <= sum k |a_k| / half_range: keeps the command-path fixed point contracting.
    if (bound / p.half_range_m > 0.01) return fail("jack %.40s pitch polynomial slope bound exceeds 0.01", m_w[1]);
    m_d.jack.pitch[i] = p;
    m_seen_jack[i] = true;
    return true;
}

bool Parser::thermalLine() {
    Draft& d = m_d;
    if (!std::strcmp(m_w[0], "sensors")) return thermalSensors();
    Key keys[] = {{"alpha_per_k", &d.jack.alpha_per_k, 1.0, 0.0, 1e-4},
                  {"reference_c", &d.jack.reference_c, 1.0, -50.0, 50.0}};
    return keyLine(keys, 2, m_seen_key);
}

bool Parser::thermalSensors() {
    if (!want(4)) return false;
    int i;
    if (!index(m_w[1], 6, i)) return false;
    if (m_seen_jack[i]) return fail("duplicate jack %.40s in section 'thermal'", m_w[1]);
    std::array<double, 3> p;
    for (int k = 0; k < 3; ++k)
        if (!number(m_w[2 + k], 0.0, 10.0, p[k])) return false;
    if (!(p[0] < p[1] && p[1] < p[2])) return fail("sensor positions of jack %.40s must increase (P1 < P2 < P3)", m_w[1]);
    m_d.jack.sensor_pos_m[i] = p;
    m_seen_jack[i] = true;
    return true;
}

bool Parser::rotationLine() {
    Draft& d = m_d;
    if (!std::strcmp(m_w[0], "beta_ref_deg")) return rotationBetaRef();
    Key keys[] = {{"screw_pitch_m", &d.jack.screw_pitch_m, 1.0, 1e-4, 0.1}};
    return keyLine(keys, 1, m_seen_key);
}

bool Parser::rotationBetaRef() {
    if (!want(2)) return false;
    int i;
    if (!index(m_w[1], 6, i)) return false;
    if (m_seen_jack[i]) return fail("duplicate jack %.40s in section 'rotation'", m_w[1]);
    double v;
    if (!number(m_w[2], -180.0, 180.0, v)) return false;
    m_d.jack.beta_ref[i] = v * kDeg;
    m_seen_jack[i] = true;
    return true;
}

bool Parser::coneLine() {
    Draft& d = m_d;
    Key keys[] = {{"alpha_per_k", &d.jack.cone_alpha_per_k, 1.0, 0.0, 1e-4},
                  {"reference_c", &d.jack.cone_reference_c, 1.0, -50.0, 50.0}};
    return keyLine(keys, 2, m_seen_key);
}

bool Parser::refractionLine() {
    RefractionParams& r = m_d.refraction;
    Key keys[] = {{"pressure_hpa", &r.weather.pressure_hpa, 1.0, 300.0, 1100.0},
                  {"temperature_c", &r.weather.temp_c, 1.0, -50.0, 50.0},
                  {"humidity_pct", &r.weather.humidity_pct, 1.0, 0.0, 100.0},
                  {"k_dry", &r.k_dry, 1.0, 1e-6, 1e-3},
                  {"k_wet", &r.k_wet, 1.0, 0.0, 10.0},
                  {"sat_c0", &r.sat_c0, 1.0, 0.1, 100.0},
                  {"sat_c1", &r.sat_c1, 1.0, 0.1, 20.0},
                  {"sat_c2", &r.sat_c2, 1.0, 100.0, 400.0},
                  {"optical_factor", &r.optical_factor, 1.0, 0.5, 2.0}};
    return keyLine(keys, 9, m_seen_key);
}

bool Parser::otLine() {
    Draft& d = m_d;
    Key keys[] = {{"hx_arcsec", &d.ot.hx, kArcsec, -3600.0, 3600.0},
                  {"hy_arcsec", &d.ot.hy, kArcsec, -3600.0, 3600.0}};
    return keyLine(keys, 2, m_seen_key);
}

bool Parser::modelLine() {
    ModelCoefficients& m = m_d.model;
    const double perdeg = kArcsec / kDeg;
    const double perv2 = kArcsec;  // arcsec/(m/s)^2 -> rad/(m/s)^2
    Key keys[] = {{"ca_arcsec", &m.ca, kArcsec, -3600, 3600},     {"ie_arcsec", &m.ie, kArcsec, -3600, 3600},
                  {"ia_arcsec", &m.ia, kArcsec, -3600, 3600},     {"an_arcsec", &m.an, kArcsec, -3600, 3600},
                  {"aw_arcsec", &m.aw, kArcsec, -3600, 3600},     {"ca_x_arcsec", &m.ca_x, kArcsec, -3600, 3600},
                  {"ca_y_arcsec", &m.ca_y, kArcsec, -3600, 3600}, {"npae_arcsec", &m.npae, kArcsec, -3600, 3600},
                  {"gc_arcsec", &m.gc, kArcsec, -3600, 3600},     {"gs_arcsec", &m.gs, kArcsec, -3600, 3600},
                  {"tc_arcsec", &m.tc, kArcsec, -3600, 3600},     {"ts_arcsec", &m.ts, kArcsec, -3600, 3600},
                  {"hp_xi_arcsec_per_deg", &m.hp_xi, perdeg, -100, 100},
                  {"hp_eta_arcsec_per_deg", &m.hp_eta, perdeg, -100, 100},
                  {"wa_arcsec", &m.wa, kArcsec, -600, 600},       {"we_arcsec", &m.we, kArcsec, -600, 600},
                  {"windup_rate_deg_s", &m.windup_rate, kDeg, 1e-5, 10},
                  {"ea_arcsec", &m.ea, kArcsec, -600, 600},       {"ee_arcsec", &m.ee, kArcsec, -600, 600},
                  {"kx_arcsec_per_mps2", &m.kx, perv2, -10, 10},  {"ke_arcsec_per_mps2", &m.ke, perv2, -10, 10}};
    return keyLine(keys, 21, m_seen_key);
}

bool Parser::itLine() {
    const char* key = m_w[0];
    Draft& d = m_d;
    if (!std::strcmp(key, "az_deg")) return itAxis(d.az.data(), d.n_az, kItMaxAz, 0.0, 360.0 - 1e-9, true);
    if (!std::strcmp(key, "el_deg")) return itAxis(d.el.data(), d.n_el, kItMaxEl, 0.0, 90.0, false);
    if (!std::strcmp(key, "hexpol_deg")) return itAxis(d.pol.data(), d.n_pol, kItMaxPol, -90.0, 90.0, false);
    if (!std::strcmp(key, "node")) return itNode();
    return fail("unknown key '%.40s' in section '%.20s'", key, "it");
}

bool Parser::itNode() {
    const Draft& d = m_d;
    if (d.n_az == 0 || d.n_el == 0 || d.n_pol == 0) return fail("node before the three axes");
    if (!want(5)) return false;
    int ia, ie, ip;
    if (!index(m_w[1], d.n_az, ia) || !index(m_w[2], d.n_el, ie) || !index(m_w[3], d.n_pol, ip)) return false;
    double vz, ve;
    if (!number(m_w[4], -3600.0, 3600.0, vz) || !number(m_w[5], -3600.0, 3600.0, ve)) return false;
    const int idx = InterpolationTable::index(ia, ie, ip);
    if (m_node_seen[idx / 8] & (1u << (idx % 8))) return fail("duplicate node %.40s", m_w[1]);
    m_node_seen[idx / 8] |= static_cast<std::uint8_t>(1u << (idx % 8));
    ++m_nodes;
    if (m_daz) { m_daz[idx] = static_cast<ItValue>(vz * kArcsec); m_del[idx] = static_cast<ItValue>(ve * kArcsec); }
    return true;
}

bool Parser::line() {
    const char* key = m_w[0];
    if (m_footer) return fail("text after 'end corrections'");
    if (!m_header) {
        if (std::strcmp(key, "begin") || m_nw < 2 || std::strcmp(m_w[1], "corrections"))
            return fail("the file must start with 'begin corrections VERSION'");
        if (m_nw != 3) return fail("'begin corrections' takes a version number");
        int v;
        if (!index(m_w[2], 1000, v) || v + 1 != kFormatVersion) return fail("unsupported format version '%.40s'", m_w[2]);
        m_d.version = v + 1;
        m_header = true;
        return true;
    }
    if (!std::strcmp(key, "begin")) {
        if (m_section != kNone) return fail("'begin' inside section '%.20s' (missing 'end')", kSectionNames[m_section]);
        if (m_nw != 2) return fail("'begin' takes one section name");
        return beginSection(m_w[1]);
    }
    if (!std::strcmp(key, "end")) {
        if (m_nw != 2) return fail("'end' takes one name");
        if (m_section != kNone) {
            if (std::strcmp(m_w[1], kSectionNames[m_section]))
                return fail("'end %.40s' closes section '%.20s'", m_w[1], kSectionNames[m_section]);
            return endSection();
        }
        if (std::strcmp(m_w[1], "corrections")) return fail("'end %.40s' outside a section", m_w[1]);
        for (int s = 0; s < kSections; ++s)
            if (kRequired[s] && !m_seen_section[s]) return fail("missing section '%.20s'", kSectionNames[s]);
        m_footer = true;
        return true;
    }
    if (m_section == kNone) {
        if (!std::strcmp(key, "label")) {
            if (m_seen_label) return fail("duplicate key 'label'");
            // The rest of the line after the key, words joined by single spaces.
            std::size_t used = 0;
            for (int k = 1; k < m_nw; ++k) {
                std::size_t n = std::strlen(m_w[k]);
                if (used + n + 2 > sizeof m_d.label) return fail("label longer than 62 characters");
                if (used) m_d.label[used++] = ' ';
                std::memcpy(m_d.label + used, m_w[k], n);
                used += n;
            }
            m_d.label[used] = '\0';
            m_seen_label = true;
            return true;
        }
        return fail("unknown key '%.40s' outside a section", key);
    }
    return sectionLine();
}

bool Parser::run() {
    std::size_t pos = 0;
    while (pos < m_size) {
        ++m_line;
        std::size_t n = 0;
        while (pos + n < m_size && m_text[pos + n] != '\n') ++n;
        if (n > static_cast<std::size_t>(kMaxLine)) return fail("line longer than 4096 characters");
        for (std::size_t k = 0; k < n; ++k) {
            const unsigned char c = static_cast<unsigned char>(m_text[pos + k]);
            if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f) return fail("control character in line");
            m_buf[k] = static_cast<char>(c);
        }
        m_buf[n] = '\0';
        pos += n + 1;
        if (char* hash = std::strchr(m_buf, '#')) *hash = '\0';
        m_nw = 0;
        for (char* s = m_buf; *s;) {
            while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
            if (!*s) break;
            if (m_nw == kMaxWords) return fail("more than 80 fields");
            m_w[m_nw++] = s;
            while (*s && *s != ' ' && *s != '\t' && *s != '\r') ++s;
            if (*s) *s++ = '\0';
        }
        if (m_nw == 0) continue;
        if (!line()) return false;
    }
    if (m_line == 0) m_line = 1;  // errors below name the last line (an empty file: line 1)
    if (!m_header) return fail("empty file: no 'begin corrections'");
    if (m_section != kNone) return fail("truncated at the end of the file: section '%.20s' has no 'end'", kSectionNames[m_section]);
    if (!m_footer) return fail("truncated at the end of the file: no 'end corrections'");
    return true;
}

}  // namespace

bool parseCorrectionSet(const char* text, std::size_t size, CorrectionSet& out, ParseError& err) {
    if (!text) size = 0;
    {
        textio::TextError te;
        if (!textio::checkText(text, size, kMaxFileBytes, kMaxLineBytes, te)) {
            err.line = te.line;
            std::snprintf(err.reason, sizeof err.reason, "%s", te.reason);
            return false;
        }
    }
    // Pass 1 checks everything without touching `out`; pass 2 (same text, cannot fail) writes the
    // IT values into it; then the small parts are copied.
    static_assert(sizeof(Draft) < 4096, "the draft lives on the stack");
    {
        Draft d;
        ParseError e;
        Parser p1(text ? text : "", size, d, nullptr, nullptr, e);
        if (!p1.run()) {
            err = e;
            return false;
        }
    }
    Draft d;
    ParseError e;
    InterpolationTable& it = out.telescope.it;
    it.daz.fill(0.0f);
    it.del.fill(0.0f);
    Parser p2(text, size, d, it.daz.data(), it.del.data(), e);
    if (!p2.run()) {  // not reachable: pass 1 accepted the same text
        err = e;
        return false;
    }
    out.version = d.version;
    std::memcpy(out.label, d.label, sizeof out.label);
    out.defaults = d.defaults;
    out.jack = d.jack;
    out.telescope.refraction = d.refraction;
    out.telescope.ot = d.ot;
    out.telescope.model = d.model;
    it.n_az = d.n_az;
    it.n_el = d.n_el;
    it.n_pol = d.n_pol;
    it.az = d.az;
    it.el = d.el;
    it.pol = d.pol;
    return true;
}

CorrectionSet* CorrectionBuffer::beginLoad() {
    if (m_pending.load(std::memory_order_acquire)) return nullptr;
    return &m_sets[1 - m_active.load(std::memory_order_acquire)];
}

void CorrectionBuffer::publish() { m_pending.store(true, std::memory_order_release); }

bool CorrectionBuffer::swapIfPending() {
    if (!m_pending.load(std::memory_order_acquire)) return false;
    m_active.store(1 - m_active.load(std::memory_order_relaxed), std::memory_order_release);
    m_generation.fetch_add(1, std::memory_order_acq_rel);
    m_pending.store(false, std::memory_order_release);
    return true;
}

bool CorrectionBuffer::load(const char* text, std::size_t size, ParseError& err) {
    CorrectionSet* dst = beginLoad();
    if (!dst) {
        err.line = 0;
        std::snprintf(err.reason, sizeof err.reason, "a published set still waits for its swap");
        return false;
    }
    if (!parseCorrectionSet(text, size, *dst, err)) return false;
    publish();
    return true;
}

}  // namespace corr

namespace corr {

std::size_t formatCorrectionSet(const CorrectionSet& s, char* buf, std::size_t size) {
    std::size_t used = 0;
    bool full = size == 0;
    auto put = [&](const char* fmt, auto... args) {
        if (full) return;
        int n = textio::format(buf + used, size - used, fmt, args...);
        if (n < 0 || static_cast<std::size_t>(n) >= size - used) { full = true; return; }
        used += static_cast<std::size_t>(n);
    };
    auto text = [&](const char* literal) { put("%s", literal); };
    using kin::kArcsec;
    using kin::kDeg;
    put("begin corrections %d\n", kFormatVersion);
    if (s.label[0]) put("label %.63s\n", s.label);
    put("begin options\nmode %s\nenable", s.defaults.mode == Mode::Optical ? "optical" : "radio");
    static const char* const names[8] = {"pitch", "thermal", "rotation", "cone", "refraction", "ot", "it", "model"};
    bool any = false;
    for (int b = 0; b < 8; ++b)
        if (s.defaults.enabled & (1u << b)) { put(" %s", names[b]); any = true; }
    if (!any) text(" none");
    text("\nend options\n");
    text("begin pitch\n# jack centre_m half_range_m a1..a10 (m), u = (L - centre)/half_range\n");
    for (int i = 0; i < kin::kJacks; ++i) {
        const PitchPolynomial& p = s.jack.pitch[i];
        put("jack %d %.17g %.17g", i + 1, p.centre_m, p.half_range_m);
        for (double a : p.a) put(" %.17g", a);
        text("\n");
    }
    put("end pitch\nbegin thermal\nalpha_per_k %.17g\nreference_c %.17g\n", s.jack.alpha_per_k, s.jack.reference_c);
    for (int i = 0; i < kin::kJacks; ++i)
        put("sensors %d %.17g %.17g %.17g\n", i + 1, s.jack.sensor_pos_m[i][0], s.jack.sensor_pos_m[i][1],
            s.jack.sensor_pos_m[i][2]);
    put("end thermal\nbegin rotation\nscrew_pitch_m %.17g\n", s.jack.screw_pitch_m);
    for (int i = 0; i < kin::kJacks; ++i) put("beta_ref_deg %d %.17g\n", i + 1, s.jack.beta_ref[i] / kDeg);
    put("end rotation\nbegin cone\nalpha_per_k %.17g\nreference_c %.17g\nend cone\n", s.jack.cone_alpha_per_k,
        s.jack.cone_reference_c);
    const RefractionParams& r = s.telescope.refraction;
    put("begin refraction\npressure_hpa %.17g\ntemperature_c %.17g\nhumidity_pct %.17g\n", r.weather.pressure_hpa,
        r.weather.temp_c, r.weather.humidity_pct);
    put("k_dry %.17g\nk_wet %.17g\nsat_c0 %.17g\nsat_c1 %.17g\nsat_c2 %.17g\noptical_factor %.17g\nend refraction\n",
        r.k_dry, r.k_wet, r.sat_c0, r.sat_c1, r.sat_c2, r.optical_factor);
    put("begin ot\nhx_arcsec %.17g\nhy_arcsec %.17g\nend ot\n", s.telescope.ot.hx / kArcsec, s.telescope.ot.hy / kArcsec);
    const ModelCoefficients& m = s.telescope.model;
    text("begin model\n");
    put("ca_arcsec %.17g\nie_arcsec %.17g\n", m.ca / kArcsec, m.ie / kArcsec);
    put("ia_arcsec %.17g\nan_arcsec %.17g\naw_arcsec %.17g\n", m.ia / kArcsec, m.an / kArcsec, m.aw / kArcsec);
    put("ca_x_arcsec %.17g\nca_y_arcsec %.17g\nnpae_arcsec %.17g\n", m.ca_x / kArcsec, m.ca_y / kArcsec, m.npae / kArcsec);
    put("gc_arcsec %.17g\ngs_arcsec %.17g\ntc_arcsec %.17g\nts_arcsec %.17g\n", m.gc / kArcsec, m.gs / kArcsec,
        m.tc / kArcsec, m.ts / kArcsec);
    put("hp_xi_arcsec_per_deg %.17g\nhp_eta_arcsec_per_deg %.17g\n", m.hp_xi * kDeg / kArcsec, m.hp_eta * kDeg / kArcsec);
    put("wa_arcsec %.17g\nwe_arcsec %.17g\nwindup_rate_deg_s %.17g\n", m.wa / kArcsec, m.we / kArcsec,
        m.windup_rate / kDeg);
    put("ea_arcsec %.17g\nee_arcsec %.17g\n", m.ea / kArcsec, m.ee / kArcsec);
    put("kx_arcsec_per_mps2 %.17g\nke_arcsec_per_mps2 %.17g\nend model\n", m.kx / kArcsec, m.ke / kArcsec);
    const InterpolationTable& t = s.telescope.it;
    text("begin it\naz_deg");
    for (int k = 0; k < t.n_az; ++k) put(" %.17g", t.az[k] / kDeg);
    text("\nel_deg");
    for (int k = 0; k < t.n_el; ++k) put(" %.17g", t.el[k] / kDeg);
    text("\nhexpol_deg");
    for (int k = 0; k < t.n_pol; ++k) put(" %.17g", t.pol[k] / kDeg);
    text("\n# node iaz iel ipol daz_arcsec del_arcsec\n");
    for (int ip = 0; ip < t.n_pol; ++ip)
        for (int ie = 0; ie < t.n_el; ++ie)
            for (int ia = 0; ia < t.n_az; ++ia) {
                const int idx = InterpolationTable::index(ia, ie, ip);
                put("node %d %d %d %.17g %.17g\n", ia + 1, ie + 1, ip + 1, t.daz[idx] / kArcsec, t.del[idx] / kArcsec);
            }
    text("end it\nend corrections\n");
    return full ? 0 : used;
}

}  // namespace corr
