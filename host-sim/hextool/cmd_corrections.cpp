// hextool corrections: `check FILE` validates a correction set and prints each section's summary;
// `apply` runs the command path for one position and prints every contribution (name value unit).
#include "host-sim/sim/cli.hpp"
#include "host-sim/sim/text_file.hpp"
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "corrections/correction_set.hpp"
#include "kinematics/ik.hpp"
#include "kinematics/mount.hpp"

namespace sim::hextool {

int cmdCorrections(int argc, char** argv);

namespace {

using kin::kArcsec;
using kin::kDeg;

int fail(const char* fmt, const char* a = "", const char* b = "") {
    std::fprintf(stderr, "hextool: corrections: ");
    std::fprintf(stderr, fmt, a, b);
    std::fprintf(stderr, "\n");
    return 2;
}

bool number(const char* s, double& v) { return sim::parseNumber(s, v); }

// The bounded reader (host-sim/text_file.hpp); prints the one-line error on failure.
bool readFile(const char* path, std::string& text) {
    std::string err;
    if (sim::readTextFile(path, sim::kCorrectionFileLimits, text, err)) return true;
    std::fprintf(stderr, "hextool: corrections: %s\n", err.c_str());
    return false;
}

corr::CorrectionSet& theSet() {
    static corr::CorrectionSet s;  // 0.5 MB: not on the stack
    return s;
}

// Loads and parses; prints the one-line error and returns 2 on failure.
int loadSet(const char* path, corr::CorrectionSet& set) {
    std::string text;
    if (!readFile(path, text)) return 2;
    corr::ParseError err;
    if (!corr::parseCorrectionSet(text.data(), text.size(), set, err)) {
        std::fprintf(stderr, "hextool: corrections: %s:%d: %s\n", path, err.line, err.reason);
        return 2;
    }
    return 0;
}

const char* const kNames[8] = {"pitch", "thermal", "rotation", "cone", "refraction", "ot", "it", "model"};

void printSummary(const corr::CorrectionSet& s) {
    std::printf("format %d\n", s.version);
    std::printf("label %s\n", s.label[0] ? s.label : "-");
    std::printf("options mode %s enable", s.defaults.mode == corr::Mode::Optical ? "optical" : "radio");
    for (int b = 0; b < 8; ++b)
        if (s.defaults.enabled & (1u << b)) std::printf(" %s", kNames[b]);
    std::printf("\n");
    for (int i = 0; i < 6; ++i) {
        const corr::PitchPolynomial& p = s.jack.pitch[i];
        double lo = 1e9, hi = -1e9;
        for (int k = 0; k <= 200; ++k) {
            const double L = p.centre_m + p.half_range_m * (k / 100.0 - 1.0);
            const double d = corr::pitchCorrection(p, L);
            lo = std::fmin(lo, d);
            hi = std::fmax(hi, d);
        }
        std::printf("pitch jack %d range %.4f..%.4f m dL %.3f..%.3f um\n", i + 1, p.centre_m - p.half_range_m,
                    p.centre_m + p.half_range_m, lo * 1e6, hi * 1e6);
    }
    std::printf("thermal alpha %.4g /K reference %.2f C\n", s.jack.alpha_per_k, s.jack.reference_c);
    for (int i = 0; i < 6; ++i)
        std::printf("thermal jack %d sensors %.3f %.3f %.3f m\n", i + 1, s.jack.sensor_pos_m[i][0],
                    s.jack.sensor_pos_m[i][1], s.jack.sensor_pos_m[i][2]);
    std::printf("rotation screw_pitch %.4f m beta_ref", s.jack.screw_pitch_m);
    for (int i = 0; i < 6; ++i) std::printf(" %.3f", s.jack.beta_ref[i] / kDeg);
    std::printf(" deg\n");
    std::printf("cone alpha %.4g /K reference %.2f C\n", s.jack.cone_alpha_per_k, s.jack.cone_reference_c);
    const corr::RefractionParams& r = s.telescope.refraction;
    const double ref0 = corr::radioRef0(r, r.weather);
    std::printf("refraction weather %.1f hPa %.1f C %.0f %% radio_45deg %.3f arcsec optical_45deg %.3f arcsec\n",
                r.weather.pressure_hpa, r.weather.temp_c, r.weather.humidity_pct,
                corr::radioRefraction(ref0, 45 * kDeg) / kArcsec,
                corr::opticalRefraction(corr::opticalScale(r, r.weather), 45 * kDeg) / kArcsec);
    std::printf("ot hx %.3f arcsec hy %.3f arcsec tilt %.3f arcmin\n", s.telescope.ot.hx / kArcsec,
                s.telescope.ot.hy / kArcsec, std::hypot(s.telescope.ot.hx, s.telescope.ot.hy) / kArcsec / 60);
    const corr::ModelCoefficients& m = s.telescope.model;
    const double* c = &m.ia;
    const char* mn[] = {"ia", "an", "aw", "ca_x", "ca_y", "npae", "gc", "gs", "tc", "ts"};
    std::printf("model");
    int shown = 0;
    for (int k = 0; k < 10; ++k)
        if (c[k] != 0) { std::printf(" %s %.3f", mn[k], c[k] / kArcsec); ++shown; }
    std::printf("%s arcsec; hp %.3f %.3f arcsec/deg; windup %.3f %.3f arcsec at %.4f deg/s; enc %.3f %.3f arcsec;"
                " wind %.4f %.4f arcsec/(m/s)^2\n",
                shown ? "" : " (no geometric terms)", m.hp_xi * kDeg / kArcsec, m.hp_eta * kDeg / kArcsec,
                m.wa / kArcsec, m.we / kArcsec, m.windup_rate / kDeg, m.ea / kArcsec, m.ee / kArcsec, m.kx / kArcsec,
                m.ke / kArcsec);
    const corr::InterpolationTable& t = s.telescope.it;
    double maz = 0, mel = 0;
    for (int ip = 0; ip < t.n_pol; ++ip)
        for (int ie = 0; ie < t.n_el; ++ie)
            for (int ia = 0; ia < t.n_az; ++ia) {
                const int k = corr::InterpolationTable::index(ia, ie, ip);
                maz = std::fmax(maz, std::fabs(t.daz[k]));
                mel = std::fmax(mel, std::fabs(t.del[k]));
            }
    std::printf("it grid %d x %d x %d az %.2f..%.2f el %.2f..%.2f hexpol %.2f..%.2f deg max |dAz| %.3f |dEl| %.3f arcsec\n",
                t.n_az, t.n_el, t.n_pol, t.az[0] / kDeg, t.az[t.n_az - 1] / kDeg, t.el[0] / kDeg,
                t.el[t.n_el - 1] / kDeg, t.pol[0] / kDeg, t.pol[t.n_pol - 1] / kDeg, maz / kArcsec, mel / kArcsec);
}

// Jack temperature file: lines `jack I T1 T2 T3` (C) and optionally `cone T` (C); '#' comments.
int loadTemps(const char* path, corr::Inputs& in, double& cone_c) {
    std::string text;
    if (!readFile(path, text)) return 2;
    std::istringstream ss(text);
    std::string line;
    int lineno = 0;
    bool seen[6] = {};
    while (std::getline(ss, line)) {
        ++lineno;
        const std::size_t h = line.find('#');
        if (h != std::string::npos) line.resize(h);
        std::istringstream ls(line);
        std::string key;
        if (!(ls >> key)) continue;
        std::string w[4];
        int n = 0;
        std::string extra;
        while (n < 4 && ls >> w[n]) ++n;
        const std::string where = std::string(path) + ":" + std::to_string(lineno);
        if (ls >> extra) return fail("%s: too many fields", where.c_str());
        double v[4];
        for (int k = 0; k < n; ++k)
            if (!number(w[k].c_str(), v[k])) return fail("%s: not a number '%s'", where.c_str(), w[k].c_str());
        if (key == "jack" && n == 4) {
            const int i = static_cast<int>(v[0]);
            if (v[0] != i || i < 1 || i > 6) return fail("%s: jack index must be 1..6", where.c_str());
            for (int k = 0; k < 3; ++k) {
                if (v[1 + k] < -50 || v[1 + k] > 60) return fail("%s: temperature out of -50..60 C", where.c_str());
                in.jack_temp_c[i - 1][k] = v[1 + k];
            }
            seen[i - 1] = true;
        } else if (key == "cone" && n == 1) {
            if (v[0] < -50 || v[0] > 60) return fail("%s: temperature out of -50..60 C", where.c_str());
            cone_c = v[0];
        } else {
            return fail("%s: expected 'jack I T1 T2 T3' or 'cone T'", where.c_str());
        }
    }
    for (bool b : seen)
        if (!b) return fail("%s: needs a 'jack' line for each of the six jacks", path);
    return 0;
}

int apply(int argc, char** argv) {
    corr::CorrectionSet& set = theSet();
    set = corr::CorrectionSet();
    corr::Inputs in;
    in.weather = set.telescope.refraction.weather;
    double az = NAN, el = NAN, hp = NAN, cone_c = corr::kReferenceTempC;
    const char* mode = nullptr;
    const char* temps = nullptr;
    bool have_set = false;
    double p = NAN, t = NAN, h = NAN;
    for (int k = 0; k < argc; ++k) {
        const char* a = argv[k];
        if (k + 1 >= argc) return fail("option '%s' needs a value", a);
        const char* val = argv[++k];
        double x = 0;
        auto num = [&](double& dst) {
            if (!number(val, x)) return false;
            dst = x;
            return true;
        };
        if (!std::strcmp(a, "--set")) {
            if (int rc = loadSet(val, set)) return rc;
            have_set = true;
        } else if (!std::strcmp(a, "--az")) { if (!num(az)) return fail("--az: not a number '%s'", val); }
        else if (!std::strcmp(a, "--el")) { if (!num(el)) return fail("--el: not a number '%s'", val); }
        else if (!std::strcmp(a, "--hexpol")) { if (!num(hp)) return fail("--hexpol: not a number '%s'", val); }
        else if (!std::strcmp(a, "--pressure")) { if (!num(p)) return fail("--pressure: not a number '%s'", val); }
        else if (!std::strcmp(a, "--temp")) { if (!num(t)) return fail("--temp: not a number '%s'", val); }
        else if (!std::strcmp(a, "--humidity")) { if (!num(h)) return fail("--humidity: not a number '%s'", val); }
        else if (!std::strcmp(a, "--mode")) mode = val;
        else if (!std::strcmp(a, "--jack-temps")) temps = val;
        else return fail("unknown option '%s'", a);
    }
    if (std::isnan(az) || std::isnan(el) || std::isnan(hp)) return fail("apply needs --az, --el and --hexpol (deg)");
    if (el < 30 || el > 90) return fail("--el must be within 30..90 deg");
    if (hp < -30 || hp > 30) return fail("--hexpol must be within -30..30 deg");
    corr::Switches sw = have_set ? set.defaults : corr::Switches();
    if (mode) {
        if (!std::strcmp(mode, "radio")) sw.mode = corr::Mode::Radio;
        else if (!std::strcmp(mode, "optical")) sw.mode = corr::Mode::Optical;
        else return fail("--mode must be radio or optical, not '%s'", mode);
    }
    in.weather = set.telescope.refraction.weather;
    if (!std::isnan(p)) {
        if (p < 300 || p > 1100) return fail("--pressure must be within 300..1100 hPa");
        in.weather.pressure_hpa = p;
    }
    if (!std::isnan(t)) {
        if (t < -50 || t > 50) return fail("--temp must be within -50..50 C");
        in.weather.temp_c = t;
    }
    if (!std::isnan(h)) {
        if (h < 0 || h > 100) return fail("--humidity must be within 0..100 %%");
        in.weather.humidity_pct = h;
    }
    if (temps)
        if (int rc = loadTemps(temps, in, cone_c)) return rc;
    in.hexpol = hp * kDeg;
    if (!have_set) {
        // No file: reference angles are the leg twists at neutral (zenith, hexpol 0), so that the
        // rotation term is the twist relative to neutral rather than to an arbitrary zero.
        kin::Geometry g0;
        kin::buildGeometry(kin::kDefaultGeometry, g0);
        const kin::Pose p0 = kin::poseFromMount(g0, kin::MountAngles{0, kin::kPi / 2, 0});
        kin::LegSet l0;
        kin::inverseKinematics(g0, p0, l0);
        corr::Lengths b0;
        kin::legTwist(g0, p0, l0, b0);
        for (int i = 0; i < 6; ++i) set.jack.beta_ref[i] = b0[i];
    }

    // Command path: telescope inverse -> pose (cone-expanded geometry) -> IK -> twist -> jack inverse.
    corr::Values v;
    double maz, mel;
    const corr::Status ts = corr::telescopeInverse(set.telescope, sw, in, az * kDeg, el * kDeg, maz, mel, v);
    if (ts != corr::Status::Ok) return fail("telescope inverse: %s", corr::statusText(ts));
    kin::Geometry g;
    const kin::GeometryError ge = sw.on(corr::kCone)
                                      ? corr::coneGeometry(kin::kDefaultGeometry, set.jack, cone_c, g)
                                      : kin::buildGeometry(kin::kDefaultGeometry, g);
    if (ge != kin::GeometryError::Ok) return fail("geometry: %s", kin::geometryErrorText(ge));
    const kin::Pose pose = kin::poseFromMount(g, kin::MountAngles{maz, mel, in.hexpol});
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::legTwist(g, pose, legs, in.beta);
    corr::Lengths enc;
    const int tel_iter = v.telescope_iterations;
    const corr::Status js = corr::jackInverse(set.jack, sw, in, legs.length, enc, v);
    if (js != corr::Status::Ok) return fail("jack inverse: %s", corr::statusText(js));

    std::printf("mode %s -\n", sw.mode == corr::Mode::Optical ? "optical" : "radio");
    std::printf("dEl_refraction %.6f arcsec\n", v.del_refraction / kArcsec);
    std::printf("dAz_ot %.6f arcsec\n", v.daz_ot / kArcsec);
    std::printf("dEl_ot %.6f arcsec\n", v.del_ot / kArcsec);
    std::printf("dAz_it %.6f arcsec\n", v.daz_it / kArcsec);
    std::printf("dEl_it %.6f arcsec\n", v.del_it / kArcsec);
    std::printf("dAz_model %.6f arcsec\n", v.daz_model / kArcsec);
    std::printf("dEl_model %.6f arcsec\n", v.del_model / kArcsec);
    std::printf("dAz_tot %.6f arcsec\n", v.daz_tot / kArcsec);
    std::printf("dEl_tot %.6f arcsec\n", v.del_tot / kArcsec);
    std::printf("mount_az %.9f deg\n", maz / kDeg);
    std::printf("mount_el %.9f deg\n", mel / kDeg);
    std::printf("telescope_iterations %d -\n", tel_iter);
    for (int i = 0; i < 6; ++i) {
        std::printf("dL_pitch_%d %.4f um\n", i + 1, v.dl_pitch[i] * 1e6);
        std::printf("dL_thermal_%d %.4f um\n", i + 1, v.dl_thermal[i] * 1e6);
        std::printf("dL_rotation_%d %.4f um\n", i + 1, v.dl_rotation[i] * 1e6);
        std::printf("dL_tot_%d %.4f um\n", i + 1, v.dl_tot[i] * 1e6);
    }
    for (int i = 0; i < 6; ++i) std::printf("L_act_%d %.9f m\n", i + 1, legs.length[i]);
    for (int i = 0; i < 6; ++i) std::printf("L_enc_%d %.9f m\n", i + 1, enc[i]);
    return 0;
}

}  // namespace

int cmdCorrections(int argc, char** argv) {
    if (argc < 1) return fail("usage: corrections check FILE | corrections apply [--set FILE] --az DEG --el DEG --hexpol DEG ...");
    if (!std::strcmp(argv[0], "check")) {
        if (argc != 2) return fail("usage: corrections check FILE");
        if (int rc = loadSet(argv[1], theSet())) return rc;
        printSummary(theSet());
        return 0;
    }
    if (!std::strcmp(argv[0], "apply")) return apply(argc - 1, argv + 1);
    return fail("unknown subcommand '%s' (check, apply)", argv[0]);
}

}  // namespace sim::hextool

namespace {
const sim::CliRegistrar kRegCorrections(sim::hextoolCommands(), {"corrections", sim::hextool::cmdCorrections, "corrections check FILE | apply [--set FILE] --az DEG --el DEG --hexpol DEG [...]: correction sets"});
}  // namespace
