#include "host-sim/scenario.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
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
        } else if (cmd == "stow" || cmd == "stop" || cmd == "end") {
            if (nargs != 0) return fail(cmd + " takes no arguments");
            st.kind = cmd == "stow" ? ScenarioStep::Kind::Stow : cmd == "stop" ? ScenarioStep::Kind::Stop : ScenarioStep::Kind::End;
            ended = st.kind == ScenarioStep::Kind::End;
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

}  // namespace sim
