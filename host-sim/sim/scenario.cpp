#include "host-sim/sim/scenario.hpp"

#include <cmath>
#include <cstdio>
#include <algorithm>

#include "firmware/tcs/icd.hpp"
#include "host-sim/sim/text_file.hpp"
#include "textio/text_check.hpp"
#include "textio/number.hpp"

namespace sim {

const char* const kDefaultScenario =
    "# Default scenario (make sim): from stow to the sky and back.\n"
    "at 0 preset 120 45 0\n"
    "after 60 preset 300 75 20\n"
    "after 60 stow\n"
    "after 5 end\n";

namespace {
// The ICD's number grammar (docs/icd.md): ".5" and "120." are refused here as on the TCS link.
bool number(const std::string& s, double& v) { return fw::tcs::parseDecimal(s.c_str(), v); }

// The words of a line, split at C-locale white space as `istream >> string` splits them (no iostream:
// the MCU image links none, docs/mcu.md).
std::vector<std::string> words(const std::string& line) {
    std::vector<std::string> w;
    auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; };
    for (std::size_t i = 0; i < line.size();) {
        while (i < line.size() && space(line[i])) ++i;
        std::size_t j = i;
        while (j < line.size() && !space(line[j])) ++j;
        if (j > i) w.emplace_back(line, i, j - i);
        i = j;
    }
    return w;
}

// The ICD checker on a command written as a TCS would send it: the same ranges and units as
// `hexsim serve` and `hexacu` apply. Empty on success, else the ICD's reason.
std::string icdCheck(const std::string& line) {
    fw::tcs::Request r;
    fw::tcs::ParseError e;
    if (fw::tcs::parseLine(line.data(), line.size(), r, e)) return std::string();
    return e.reason;
}
std::string joined(const std::string& verb, const std::vector<std::string>& w, size_t from) {
    std::string t = verb;
    for (size_t k = from; k < w.size(); ++k) t += " " + w[k];
    return t;
}
std::string icdNumber(double v) {
    char b[40];
    textio::format(b, sizeof b, "%.9f", v);
    return b;
}

// The ICD line for a scenario motion command (checked before the scenario's own rules), or none.
std::vector<std::string> icdLinesOf(const std::vector<std::string>& w) {
    const std::string& cmd = w[2];
    if (cmd == "preset") return {joined("PRESET", w, 3)};
    if (cmd == "track") return {joined("TRACK", w, 3)};
    if (cmd == "offset") return {joined("OFFSET", w, 3)};
    if (cmd == "protrack" && w.size() == 8 && w[3] == "point")
        return {"PROTRACK APPEND 0 " + w[5] + " " + w[6] + " " + w[7]};
    if (cmd == "protrack" && w.size() == 13 && w[3] == "raster") {
        // The centre as written, then the raster's lowest and highest elevation.
        double el = 0, h = 0;
        std::vector<std::string> v = {"PROTRACK APPEND 0 " + w[4] + " " + w[5] + " 0"};
        if (number(w[5], el) && number(w[7], h)) {
            v.push_back("PROTRACK APPEND 0 " + w[4] + " " + icdNumber(el - h / 2) + " 0");
            v.push_back("PROTRACK APPEND 0 " + w[4] + " " + icdNumber(el + h / 2) + " 0");
        }
        return v;
    }
    return {};
}
}  // namespace

bool parseScenario(const std::string& text, const std::string& filename, Scenario& out, std::string& error) {
    Scenario sc;
    textio::LineCursor in(text.data(), text.size());
    const char* raw = nullptr;
    std::size_t raw_len = 0;
    int lineno = 0;
    double last_at = 0;
    bool ended = false;
    auto fail = [&](const std::string& why) {
        error = filename + ":" + std::to_string(lineno) + ": " + why;
        return false;
    };
    {
        textio::TextError te;
        if (!textio::checkText(text.data(), text.size(), kMaxScenarioBytes, kMaxScenarioLineBytes, te)) {
            lineno = te.line;
            return fail(te.reason);
        }
    }
    const int last_line = textio::wholeFileLine(text.data(), text.size());
    while (in.next(raw, raw_len)) {
        ++lineno;
        std::string line(raw, raw_len);
        line.resize(std::min(line.size(), line.find('#')));
        const std::vector<std::string> w = words(line);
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
            if (st.target != ScenarioStep::Target::AzEl) st.a_deg *= 15.0;  // RA, HA in hours (as the ICD)
            if (!number(w[5], st.b_deg)) return fail("track: second coordinate is not a finite number: '" + w[5] + "'");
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
        } else if (cmd == "clock") {
            // clock STEP_S: CLOCK_REALTIME of the simulated clock steps by STEP_S (docs/time.md)
            st.kind = ScenarioStep::Kind::ClockStep;
            if (nargs != 1) return fail("clock needs STEP_S (the step of UTC, s)");
            if (!number(w[3], st.clock_step_s)) return fail("clock: not a finite number");
            if (std::fabs(st.clock_step_s) > 86400 || st.clock_step_s == 0) return fail("clock: STEP_S must be within -86400..86400, not 0");
        } else if (cmd == "wind") {
            // wind SPEED_MPS [FROM_DEG]: the mean wind from now on (docs/plant.md)
            st.kind = ScenarioStep::Kind::Wind;
            if (nargs != 1 && nargs != 2) return fail("wind needs SPEED_MPS [FROM_DEG]");
            if (!number(w[3], st.wind_mps) || (nargs == 2 && !number(w[4], st.wind_from_deg)))
                return fail("wind: not a finite number");
            if (st.wind_mps < 0 || st.wind_mps > 100) return fail("wind: SPEED_MPS must be within 0..100");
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
        // The ICD's ranges and units, after the scenario's own syntax.
        for (const std::string& l : icdLinesOf(w)) {
            const std::string why = icdCheck(l);
            if (!why.empty()) return fail(why + " (checked as the ICD's '" + l + "')");
        }
        std::string t;
        for (size_t k = 2; k < w.size(); ++k) t += (k > 2 ? " " : "") + w[k];
        st.text = t;
        sc.steps.push_back(st);
    }
    lineno = last_line;  // whole-file errors name the last line
    if (sc.steps.empty()) return fail("no commands");
    if (!ended) return fail("missing 'end' (the run needs a defined end)");
    out = sc;
    return true;
}

bool loadScenario(const std::string& file, Scenario& out, std::string& error) {
    if (file.empty()) return parseScenario(kDefaultScenario, "default", out, error);
    std::string text;
    if (!readTextFile(file, TextLimits{kMaxScenarioBytes, kMaxScenarioLineBytes}, text, error)) {
        error = "cannot read scenario: " + error;
        return false;
    }
    return parseScenario(text, file, out, error);
}

}  // namespace sim
