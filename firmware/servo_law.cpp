#include "firmware/servo_law.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include "firmware/servo.hpp"
#include "textio/number.hpp"

namespace fw {

ServoGains gainsOf(const ServoConfig& cfg) {
    ServoGains g;
    g.kp_per_s = cfg.kp_per_s;
    g.lag_s = cfg.lag_s;
    g.law = cfg.law;
    return g;
}

void applyGains(const ServoGains& g, ServoConfig& cfg) {
    cfg.kp_per_s = g.kp_per_s;
    cfg.lag_s = g.lag_s;
    cfg.law = g.law;
}

double ServoLaw::integral(int i, double following_m, double dt_s, bool active, bool saturated) {
    double& x = m_integ[static_cast<std::size_t>(i)];
    if (!(m_p.ki_per_s2 > 0.0) || !active) {
        x = 0.0;
        return -0.0;  // x + -0.0 is x for every x (also -0.0): the servo's output stays bit-identical
    }
    const double dx = m_p.ki_per_s2 * following_m * dt_s;
    // Conditional integration: while the command is saturated only a change toward zero is taken.
    if (!saturated || dx * x < 0.0) x += dx;
    const double lim = m_p.integral_limit_mps;
    x = x > lim ? lim : (x < -lim ? -lim : x);
    return x;
}

void ServoLaw::resetIntegral() { m_integ.fill(0.0); }

void ServoLaw::updateUnseen(const kin::Geometry& g, const kin::Pose& pose, double wind_mps, double wind_from_rad,
                            double dt_s) {
    if (!loadModelOn()) return;
    kin::LegSet legs;
    kin::inverseKinematics(g, pose, legs);
    kin::Wrench w = kin::gravityWrench(m_p.load, pose, legs);
    if ((m_p.wind.drag_area_face_m2 > 0.0 || m_p.wind.drag_area_edge_m2 > 0.0) && std::isfinite(wind_mps) &&
        wind_mps >= 0.0 && std::isfinite(wind_from_rad)) {
        const double tau = m_p.wind_smoothing_s;
        if (m_wind_mps < 0.0 || !(tau > 0.0)) m_wind_mps = wind_mps;
        else m_wind_mps += (wind_mps - m_wind_mps) * (dt_s / (tau + dt_s));
        const kin::Wrench d = kin::dragWrench(m_p.wind, m_wind_mps, wind_from_rad, pose, legs);
        w.force += d.force;
        w.torque += d.torque;
    }
    if (!kin::legForces(legs, w, m_load)) {
        m_unseen.fill(0.0);
        return;
    }
    for (int i = 0; i < 6; ++i) {
        const double f = m_load[static_cast<std::size_t>(i)];
        double u = m_p.stiffness_npm > 0.0 ? -f / m_p.stiffness_npm : 0.0;
        if (std::fabs(f) > m_p.backlash_min_load_n) u += f > 0.0 ? -0.5 * m_p.backlash_m : 0.5 * m_p.backlash_m;
        m_unseen[static_cast<std::size_t>(i)] = u;
    }
}

namespace {
// Numbers of one line: up to n finite doubles after the key; false if count or syntax differ.
bool numbers(const char* s, double* v, int n) {
    const char* const last = s + std::strlen(s);
    for (int k = 0; k < n; ++k) {
        while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n' || *s == '\v' || *s == '\f') ++s;  // as strtod skips
        const char* end = textio::parseDoublePrefix(s, last, v[k]);
        if (!end) return false;
        s = end;
    }
    while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
    return *s == '\0';
}
}  // namespace

bool parseServoGains(const char* text, std::size_t size, ServoGains& out, GainsError& err, bool* found) {
    ServoGains g = out;
    bool in_servo = false, seen = false;
    int line_no = 0;
    std::size_t pos = 0;
    auto fail = [&](const char* why, const char* key) {
        err.line = line_no;
        std::snprintf(err.reason, sizeof err.reason, "%s%s%s", why, key ? ": " : "", key ? key : "");
        return false;
    };
    while (pos < size) {
        ++line_no;
        char line[256];
        std::size_t n = 0;
        while (pos < size && text[pos] != '\n') {
            if (n + 1 >= sizeof line) return fail("line longer than 255 characters", nullptr);
            line[n++] = text[pos++];
        }
        ++pos;
        line[n] = '\0';
        if (char* h = std::strchr(line, '#')) *h = '\0';
        char* s = line;
        while (*s == ' ' || *s == '\t') ++s;
        std::size_t len = std::strlen(s);
        while (len && (s[len - 1] == ' ' || s[len - 1] == '\t' || s[len - 1] == '\r')) s[--len] = '\0';
        if (!*s) continue;
        if (*s == '[') {
            in_servo = std::strcmp(s, "[servo]") == 0;
            seen = seen || in_servo;
            continue;
        }
        if (!in_servo) continue;
        char key[48];
        std::size_t k = 0;
        while (s[k] && s[k] != ' ' && s[k] != '\t' && k + 1 < sizeof key) { key[k] = s[k]; ++k; }
        key[k] = '\0';
        const char* rest = s + k;
        double v[3];
        struct Scalar { const char* name; double* dst; double lo, hi; };
        const Scalar scalars[] = {
            {"kp_per_s", &g.kp_per_s, 0.0, 100.0},
            {"lag_s", &g.lag_s, 0.0, 1.0},
            {"ki_per_s2", &g.law.ki_per_s2, 0.0, 1000.0},
            {"integral_limit_mps", &g.law.integral_limit_mps, 0.0, 0.02},
            {"load_mass_kg", &g.law.load.mass_kg, 0.0, 1e5},
            {"load_joint_mass_kg", &g.law.load.joint_mass_kg, 0.0, 1e4},
            {"gravity_mps2", &g.law.load.gravity_mps2, 9.7, 9.9},
            {"stiffness_npm", &g.law.stiffness_npm, 0.0, 1e12},
            {"backlash_m", &g.law.backlash_m, 0.0, 1e-3},
            {"backlash_min_load_n", &g.law.backlash_min_load_n, 0.0, 1e5},
            {"wind_air_density_kgpm3", &g.law.wind.air_density_kgpm3, 0.1, 2.0},
            {"wind_drag_area_face_m2", &g.law.wind.drag_area_face_m2, 0.0, 1e3},
            {"wind_drag_area_edge_m2", &g.law.wind.drag_area_edge_m2, 0.0, 1e3},
            {"wind_smoothing_s", &g.law.wind_smoothing_s, 0.0, 60.0},
        };
        bool done = false;
        for (const Scalar& sc : scalars) {
            if (std::strcmp(key, sc.name) != 0) continue;
            if (!numbers(rest, v, 1)) return fail("expected one number after", key);
            if (!(v[0] >= sc.lo && v[0] <= sc.hi)) return fail("value out of range for", key);
            *sc.dst = v[0];
            done = true;
        }
        kin::Vec3* vec = std::strcmp(key, "load_com_m") == 0              ? &g.law.load.com_m
                         : std::strcmp(key, "wind_pressure_centre_m") == 0 ? &g.law.wind.pressure_centre_m
                                                                           : nullptr;
        if (!done && vec) {
            if (!numbers(rest, v, 3)) return fail("expected three numbers (m) after", key);
            for (double x : v)
                if (std::fabs(x) > 10.0) return fail("value out of range for", key);
            *vec = kin::Vec3(v[0], v[1], v[2]);
            done = true;
        }
        if (!done) return fail("unknown key", key);
    }
    if (found) *found = seen;
    out = g;
    return true;
}

}  // namespace fw
