// hextool sky: observed (Az, El, HA, Dec, PA) of an ICRS J2000.0 star, without refraction, through the
// same kin::observeStar the firmware's apparent place uses. One line of degrees; bad input exits 2.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "host-sim/sim/cli.hpp"
#include "kinematics/sky.hpp"

namespace sim::hextool {
namespace {

int fail(const std::string& msg) {
    std::fprintf(stderr, "hextool sky: %s\n", msg.c_str());
    return 2;
}

// A finite number using the whole string.
bool parseNumber(const char* s, double* v) {
    if (!s || !*s) return false;
    errno = 0;
    char* end = nullptr;
    const double x = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(x)) return false;
    *v = x;
    return true;
}

// Exactly n decimal digits at s.
bool digits(const char* s, int n, int* v) {
    int x = 0;
    for (int i = 0; i < n; ++i) {
        if (s[i] < '0' || s[i] > '9') return false;
        x = x * 10 + (s[i] - '0');
    }
    *v = x;
    return true;
}

// YYYY-MM-DDTHH:MM:SS[.f{1,9}][Z] -> status of kin::utcNsFromCalendar; false if not that syntax.
bool parseIso8601(const char* s, std::int64_t* ns, kin::TimeStatus* status) {
    int y, mo, d, h, mi, se;
    if (std::strlen(s) < 19) return false;
    if (!digits(s, 4, &y) || s[4] != '-' || !digits(s + 5, 2, &mo) || s[7] != '-' ||
        !digits(s + 8, 2, &d) || (s[10] != 'T' && s[10] != 't') || !digits(s + 11, 2, &h) ||
        s[13] != ':' || !digits(s + 14, 2, &mi) || s[16] != ':' || !digits(s + 17, 2, &se))
        return false;
    const char* p = s + 19;
    std::int64_t frac_ns = 0;
    if (*p == '.') {
        ++p;
        int n = 0;
        std::int64_t scale = kin::kNsPerSecond;
        while (*p >= '0' && *p <= '9') {
            if (++n > 9) return false;  // finer than 1 ns
            scale /= 10;
            frac_ns += (*p - '0') * scale;
            ++p;
        }
        if (n == 0) return false;
    }
    if (*p == 'Z' || *p == 'z') ++p;
    if (*p != '\0') return false;
    *status = kin::utcNsFromCalendar(y, mo, d, h, mi, se, frac_ns, ns);
    return true;
}

struct Option {
    const char* name;
    double* value;  // nullptr: the --utc string
    bool given;
};

}  // namespace

int cmdSky(int argc, char** argv) {
    std::string utc;
    double ra_h = 0, dec_deg = 0, pmra = 0, pmdec = 0, plx = 0, rv = 0, dut1 = 0;
    double lat_deg = kin::kMaunaLoa.lat_rad / kin::kDeg;
    double lon_deg = kin::kMaunaLoa.lon_rad / kin::kDeg;
    double height_m = kin::kMaunaLoa.height_m;
    Option opts[] = {{"--utc", nullptr, false},        {"--ra", &ra_h, false},
                     {"--dec", &dec_deg, false},       {"--pmra", &pmra, false},
                     {"--pmdec", &pmdec, false},       {"--parallax", &plx, false},
                     {"--rv", &rv, false},             {"--dut1", &dut1, false},
                     {"--lat", &lat_deg, false},       {"--lon", &lon_deg, false},
                     {"--height", &height_m, false}};
    for (int i = 0; i < argc; ++i) {
        std::string arg = argv[i];
        std::string val;
        bool has_val = false;
        const auto eq = arg.find('=');
        if (arg.rfind("--", 0) == 0 && eq != std::string::npos) {
            val = arg.substr(eq + 1);
            arg = arg.substr(0, eq);
            has_val = true;
        }
        Option* o = nullptr;
        for (auto& c : opts)
            if (arg == c.name) o = &c;
        if (!o) return fail("unknown argument '" + arg + "' (see hextool help)");
        if (o->given) return fail("option " + arg + " given twice");
        if (!has_val) {
            if (i + 1 >= argc) return fail("option " + arg + " needs a value");
            val = argv[++i];
        }
        o->given = true;
        if (!o->value) {
            utc = val;
        } else if (!parseNumber(val.c_str(), o->value)) {
            return fail("option " + arg + ": '" + val + "' is not a finite number");
        }
    }
    if (!opts[0].given) return fail("missing --utc ISO8601 (e.g. 2026-12-14T20:00:00Z)");
    if (!opts[1].given) return fail("missing --ra HOURS");
    if (!opts[2].given) return fail("missing --dec DEG");
    if (!(ra_h >= 0.0 && ra_h < 24.0)) return fail("--ra must be within [0, 24) h");
    if (!(dec_deg >= -90.0 && dec_deg <= 90.0)) return fail("--dec must be within [-90, 90] deg");
    if (!(lat_deg >= -90.0 && lat_deg <= 90.0)) return fail("--lat must be within [-90, 90] deg");
    if (!(lon_deg >= -360.0 && lon_deg <= 360.0)) return fail("--lon must be within [-360, 360] deg");
    if (!(height_m >= -1000.0 && height_m <= 20000.0)) return fail("--height must be within [-1000, 20000] m");
    if (!(std::fabs(dut1) <= 1.0)) return fail("--dut1 must be within [-1, 1] s");
    if (!(plx >= 0.0)) return fail("--parallax must be >= 0 mas");

    std::int64_t utc_ns = 0;
    kin::TimeStatus ts = kin::TimeStatus::Ok;
    if (!parseIso8601(utc.c_str(), &utc_ns, &ts))
        return fail(std::string("--utc '") + utc + "' is not YYYY-MM-DDTHH:MM:SS[.fffffffff][Z]");
    if (ts == kin::TimeStatus::BadDate) {
        if (utc.compare(17, 2, "60") == 0)
            return fail("--utc '" + utc + "': second 60 (a leap second) has no Unix time");
        return fail("--utc '" + utc + "' is not a valid UTC date/time (or outside 1677..2262)");
    }

    kin::Star star{ra_h * 15.0 * kin::kDeg, dec_deg * kin::kDeg, pmra, pmdec, plx, rv};
    const kin::Site site{lat_deg * kin::kDeg, lon_deg * kin::kDeg, height_m};
    kin::Observed o{};
    if (kin::observeStar(star, utc_ns, dut1, site, &o) == kin::TimeStatus::BadDate)
        return fail(std::string("ERFA rejected the date '") + utc + "'");
    const double r2d = 1.0 / kin::kDeg;
    std::printf("%.9f %.9f %.9f %.9f %.9f\n", o.az_rad * r2d, o.el_rad * r2d, o.ha_rad * r2d,
                o.dec_rad * r2d, o.pa_rad * r2d);
    return 0;
}

}  // namespace sim::hextool

namespace {
const sim::CliRegistrar kRegSky(sim::hextoolCommands(), {"sky", sim::hextool::cmdSky, "sky --utc ISO8601 --ra HOURS --dec DEG [...]: observed AZ EL HA DEC PA (deg)"});
}  // namespace
