// Pointing-run CSV reader and writer (docs/pointing.md).
#include "host-sim/pointing/pointing_run.hpp"

#include "host-sim/sim/text_file.hpp"
#include "textio/text_check.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace sim {
namespace {

std::string trim(const std::string& s) {
    size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

bool number(const std::string& s, double& v) {
    if (s.empty()) return false;
    char* end = nullptr;
    errno = 0;
    v = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size() && errno == 0 && std::isfinite(v);
}

struct Column {
    const char* name;
    double lo, hi;  // accepted range, inclusive
};
constexpr Column kNumeric[] = {
    {"ra_h", 0.0, 24.0},           {"dec_deg", -90.0, 90.0},     {"az_deg", 0.0, 360.0},
    {"el_deg", 0.0, 90.0},         {"hexpol_deg", -90.0, 90.0},  {"dx_arcsec", -3600.0, 3600.0},
    {"dy_arcsec", -3600.0, 3600.0},
};

}  // namespace

bool parsePointingRun(const std::string& text, const std::string& name, PointingRun& out, std::string& err) {
    PointingRun run;
    bool have_gamma = false, have_columns = false;
    std::istringstream in(text);
    std::string line;
    int ln = 0;
    auto fail = [&](const std::string& why) {
        err = name + ":" + std::to_string(ln) + ": " + why;
        return false;
    };
    {
        textio::TextError te;
        if (!textio::checkText(text.data(), text.size(), kMaxPointingRunBytes, kMaxPointingLineBytes, te)) {
            ln = te.line;
            return fail(te.reason);
        }
    }
    const int last_line = textio::wholeFileLine(text.data(), text.size());
    while (std::getline(in, line)) {
        ++ln;
        std::string t = trim(line);
        if (t.empty()) continue;
        // Control characters (NUL included) would not survive the writer or a terminal: reject them.
        for (const char c : t) {
            const unsigned char u = static_cast<unsigned char>(c);
            if ((u < 0x20 && c != '\t') || u == 0x7f) {
                char buf[64];
                std::snprintf(buf, sizeof buf, "control character 0x%02x in the line", u);
                return fail(buf);
            }
        }
        if (t[0] == '#') {
            if (have_columns) return fail("header line after the column row");
            std::string kv = trim(t.substr(1));
            size_t eq = kv.find('=');
            if (eq == std::string::npos) continue;  // a plain comment
            std::string k = trim(kv.substr(0, eq)), v = trim(kv.substr(eq + 1));
            if (k.empty() || k.find(' ') != std::string::npos) continue;  // prose containing '='
            if (k == "gamma_deg") {
                if (have_gamma) return fail("gamma_deg given twice");
                if (!number(v, run.gamma_deg) || std::fabs(run.gamma_deg) > 360.0)
                    return fail("gamma_deg is not a number within +-360: '" + v + "'");
                have_gamma = true;
            } else {
                for (const auto& kv2 : run.header)
                    if (kv2.first == k) return fail("header key '" + k + "' given twice");
                run.header.emplace_back(k, v);
            }
            continue;
        }
        if (!have_columns) {
            if (t != kPointingColumns) return fail(std::string("expected the column row '") + kPointingColumns + "'");
            if (!have_gamma) return fail("the header has no '# gamma_deg=G' line");
            have_columns = true;
            continue;
        }
        std::vector<std::string> f;
        std::stringstream ss(t);
        std::string cell;
        while (std::getline(ss, cell, ',')) f.push_back(trim(cell));
        if (!t.empty() && t.back() == ',') f.push_back("");
        if (f.size() != 9) return fail("expected 9 fields, got " + std::to_string(f.size()));
        PointingRow r;
        r.utc = f[0];
        r.star = f[1];
        if (r.utc.empty()) return fail("utc is empty");
        if (r.star.empty()) return fail("star is empty");
        double* dst[7] = {&r.ra_h, &r.dec_deg, &r.az_deg, &r.el_deg, &r.hexpol_deg, &r.dx_arcsec, &r.dy_arcsec};
        for (int i = 0; i < 7; ++i) {
            const Column& c = kNumeric[i];
            if (!number(f[2 + i], *dst[i])) return fail(std::string(c.name) + " is not a finite number: '" + f[2 + i] + "'");
            if (*dst[i] < c.lo || *dst[i] > c.hi) {
                char buf[160];
                std::snprintf(buf, sizeof buf, "%s %g outside %g..%g", c.name, *dst[i], c.lo, c.hi);
                return fail(buf);
            }
        }
        run.rows.push_back(r);
    }
    ln = last_line;  // whole-file errors name the last line
    if (!have_columns) return fail(have_gamma ? "no column row" : "the header has no '# gamma_deg=G' line");
    if (run.rows.empty()) return fail("no rows");
    out = std::move(run);
    return true;
}

bool readPointingRun(const std::string& path, PointingRun& out, std::string& err) {
    std::string text;
    if (!readTextFile(path, TextLimits{kMaxPointingRunBytes, kMaxPointingLineBytes}, text, err)) return false;
    return parsePointingRun(text, path, out, err);
}

std::string formatPointingRun(const PointingRun& run) {
    std::string s = "# hexapod pointing run (docs/pointing.md)\n";
    char buf[512];
    std::snprintf(buf, sizeof buf, "# gamma_deg=%.12g\n", run.gamma_deg);
    s += buf;
    for (const auto& kv : run.header) s += "# " + kv.first + "=" + kv.second + "\n";
    s += kPointingColumns;
    s += '\n';
    for (const PointingRow& r : run.rows) {
        std::snprintf(buf, sizeof buf, "%s,%s,%.10f,%.9f,%.9f,%.9f,%.9f,%.4f,%.4f\n", r.utc.c_str(), r.star.c_str(),
                      r.ra_h, r.dec_deg, r.az_deg, r.el_deg, r.hexpol_deg, r.dx_arcsec, r.dy_arcsec);
        s += buf;
    }
    return s;
}

}  // namespace sim
