#include "host-sim/sim/scenario.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace sim {

const char* const kDefaultScenario =
    "# Default scenario (make sim): from stow to the sky and back.\n"
    "at 0 preset 120 45 0\n"
    "after 60 preset 300 75 20\n"
    "after 60 stow\n"
    "after 5 end\n";

namespace {
bool number(const std::string& s, double& v) {
    char* end = nullptr;
    errno = 0;
    v = std::strtod(s.c_str(), &end);
    return !s.empty() && *end == '\0' && errno == 0 && std::isfinite(v);
}
}  // namespace

bool parseScenario(const std::string& text, const std::string& filename, Scenario& out, std::string& error) {
    Scenario sc;
    std::istringstream in(text);
    std::string raw;
    int lineno = 0;
    double last_at = 0;
    bool ended = false;
    auto fail = [&](const std::string& why) {
        error = filename + ":" + std::to_string(lineno) + ": " + why;
        return false;
    };
    while (std::getline(in, raw)) {
        ++lineno;
        std::string line = raw.substr(0, raw.find('#'));
        std::istringstream ws(line);
        std::vector<std::string> w;
        for (std::string x; ws >> x;) w.push_back(x);
        if (w.empty()) continue;
        if (ended) return fail("command after 'end'");
        ScenarioStep st;
        st.line = lineno;
        if (w[0] == "at") st.timing = ScenarioStep::Timing::At;
        else if (w[0] == "after") st.timing = ScenarioStep::Timing::After;
        else return fail("expected 'at SECONDS' or 'after SECONDS', got '" + w[0] + "'");
        if (w.size() < 3) return fail("missing time or command");
        if (!number(w[1], st.time_s)) return fail("time is not a finite number: '" + w[1] + "'");
        if (st.time_s < 0) return fail("time must not be negative: '" + w[1] + "'");
        if (st.timing == ScenarioStep::Timing::At) {
            if (st.time_s < last_at) return fail("'at' times must not go backwards");
            last_at = st.time_s;
        }
        const std::string& cmd = w[2];
        const size_t nargs = w.size() - 3;
        if (cmd == "preset") {
            st.kind = ScenarioStep::Kind::Preset;
            if (nargs != 3) return fail("preset needs AZ EL HEXPOL in degrees");
            double v[3];
            const char* names[3] = {"AZ", "EL", "HEXPOL"};
            for (int k = 0; k < 3; ++k)
                if (!number(w[3 + k], v[k])) return fail(std::string(names[k]) + " is not a finite number: '" + w[3 + k] + "'");
            if (v[1] < -90 || v[1] > 90) return fail("EL must be within -90..90 deg");
            st.az_deg = v[0];
            st.el_deg = v[1];
            st.hexpol_deg = v[2];
        } else if (cmd == "stow" || cmd == "stop" || cmd == "end" || cmd == "neutral" || cmd == "local" || cmd == "remote") {
            if (nargs != 0) return fail(cmd + " takes no arguments");
            st.kind = cmd == "stow"      ? ScenarioStep::Kind::Stow
                      : cmd == "stop"    ? ScenarioStep::Kind::Stop
                      : cmd == "neutral" ? ScenarioStep::Kind::Neutral
                      : cmd == "local"   ? ScenarioStep::Kind::Local
                      : cmd == "remote"  ? ScenarioStep::Kind::Remote
                                         : ScenarioStep::Kind::End;
            ended = st.kind == ScenarioStep::Kind::End;
        } else if (cmd == "track") {
            // track radec RA DEC [pm PMRA PMDEC] (hexpol|skypol) DEG | track hadec HA DEC ... | track azel AZ EL ...
            st.kind = ScenarioStep::Kind::Track;
            if (nargs < 5) return fail("track needs radec|hadec|azel A B (hexpol|skypol) DEG");
            const std::string& tk = w[3];
            if (tk == "radec") st.target = ScenarioStep::Target::RaDec;
            else if (tk == "hadec") st.target = ScenarioStep::Target::HaDec;
            else if (tk == "azel") st.target = ScenarioStep::Target::AzEl;
            else return fail("track target must be radec, hadec or azel, got '" + tk + "'");
            if (!number(w[4], st.a_deg)) return fail("track: first coordinate is not a finite number: '" + w[4] + "'");
            if (!number(w[5], st.b_deg)) return fail("track: second coordinate is not a finite number: '" + w[5] + "'");
            if (st.b_deg < -90 || st.b_deg > 90) return fail("track: Dec/El must be within -90..90 deg");
            size_t k = 6;
            if (k < w.size() && w[k] == "pm") {
                if (st.target != ScenarioStep::Target::RaDec) return fail("track: pm only with radec");
                if (k + 2 >= w.size() || !number(w[k + 1], st.pmra_masyr) || !number(w[k + 2], st.pmdec_masyr))
                    return fail("track: pm needs PMRA PMDEC in mas/yr");
                k += 3;
            }
            if (k + 2 != w.size()) return fail("track: expected (hexpol|skypol) DEG at the end");
            if (w[k] == "skypol") st.skypol = true;
            else if (w[k] != "hexpol") return fail("track: polarisation must be hexpol or skypol, got '" + w[k] + "'");
            if (!number(w[k + 1], st.pol_deg)) return fail("track: polarisation angle is not a finite number");
        } else if (cmd == "offset") {
            st.kind = ScenarioStep::Kind::Offset;
            if (nargs != 2 && nargs != 3) return fail("offset needs DAZ_ARCSEC DEL_ARCSEC [DHEXPOL_DEG]");
            if (!number(w[3], st.daz_as) || !number(w[4], st.del_as) || (nargs == 3 && !number(w[5], st.hexpol_deg)))
                return fail("offset: not a finite number");
        } else if (cmd == "protrack") {
            if (nargs < 1) return fail("protrack needs clear, start, point or raster");
            const std::string& sub = w[3];
            if (sub == "clear" || sub == "start") {
                if (nargs != 1) return fail("protrack " + sub + " takes no arguments");
                st.kind = sub == "clear" ? ScenarioStep::Kind::ProtrackClear : ScenarioStep::Kind::ProtrackStart;
            } else if (sub == "point") {
                st.kind = ScenarioStep::Kind::ProtrackPoint;
                if (nargs != 5) return fail("protrack point needs T AZ EL HEXPOL (s after the command, deg)");
                double v[4];
                for (int q = 0; q < 4; ++q)
                    if (!number(w[4 + q], v[q])) return fail("protrack point: not a finite number: '" + w[4 + q] + "'");
                st.t_s = v[0];
                st.az_deg = v[1];
                st.el_deg = v[2];
                st.hexpol_deg = v[3];
            } else if (sub == "raster") {
                // raster AZ EL WIDTH HEIGHT ROWS POINTS DT CHUNK LEAD
                st.kind = ScenarioStep::Kind::ProtrackRaster;
                if (nargs != 10) return fail("protrack raster needs AZ EL WIDTH HEIGHT ROWS POINTS DT CHUNK LEAD");
                double v[9];
                for (int q = 0; q < 9; ++q)
                    if (!number(w[4 + q], v[q])) return fail("protrack raster: not a finite number: '" + w[4 + q] + "'");
                st.az_deg = v[0];
                st.el_deg = v[1];
                st.width_deg = v[2];
                st.height_deg = v[3];
                st.rows = static_cast<int>(v[4]);
                st.points = static_cast<int>(v[5]);
                st.dt_s = v[6];
                st.chunk = static_cast<int>(v[7]);
                st.lead_s = v[8];
                if (st.rows < 1 || st.points < 2 || st.points < st.rows || st.points > 100000)
                    return fail("protrack raster: need 1 <= ROWS <= POINTS, 2 <= POINTS <= 100000");
                if (!(st.dt_s > 0) || st.chunk < 1 || st.lead_s < 0) return fail("protrack raster: DT > 0, CHUNK >= 1, LEAD >= 0");
            } else {
                return fail("protrack: unknown sub-command '" + sub + "'");
            }
        } else {
            return fail("unknown command '" + cmd + "'");
        }
        std::string t;
        for (size_t k = 2; k < w.size(); ++k) t += (k > 2 ? " " : "") + w[k];
        st.text = t;
        sc.steps.push_back(st);
    }
    if (sc.steps.empty()) { lineno = 0; return fail("no commands"); }
    if (!ended) { lineno = lineno ? lineno : 0; return fail("missing 'end' (the run needs a defined end)"); }
    out = sc;
    return true;
}

bool loadScenario(const std::string& file, Scenario& out, std::string& error) {
    if (file.empty()) return parseScenario(kDefaultScenario, "default", out, error);
    std::ifstream in(file);
    if (!in) {
        error = "cannot read scenario '" + file + "'";
        return false;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    return parseScenario(ss.str(), file, out, error);
}

}  // namespace sim
