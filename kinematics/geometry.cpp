#include "kinematics/geometry.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <Eigen/Eigenvalues>

#include "textio/text_check.hpp"
#include "textio/number.hpp"

namespace kin {

const GeometryParams kDefaultGeometry = {
    {0.0, 0.0, 2.35},
    {{-0.225742630967, 1.280250078916, 0.0},
     {0.225742630967, 1.280250078916, 0.0},
     {-0.995857776055, -0.835623892593, 0.0},
     {-1.221600407022, -0.444626186323, 0.0},
     {1.221600407022, -0.444626186323, 0.0},
     {0.995857776055, -0.835623892593, 0.0}},
    {{1.575692404820, 0.277837084267, 4.5},
     {-1.575692404820, 0.277837084267, 4.5},
     {-1.028460175498, 1.225671108990, 4.5},
     {0.547232229321, -1.503508193257, 4.5},
     {-0.547232229321, -1.503508193257, 4.5},
     {1.028460175498, 1.225671108990, 4.5}},
    {{0.340327115002, -0.228074440884, 0.912227769918},
     {-0.340327115002, -0.228074440884, 0.912227769918},
     {0.027354702259, 0.408769147630, 0.912227769918},
     {0.367681817261, -0.180694706746, 0.912227769918},
     {-0.367681817261, -0.180694706746, 0.912227769918},
     {-0.027354702259, 0.408769147630, 0.912227769918}},
    {{0.374018262986, -0.166969055584, 0.912267325640},
     {-0.374018262986, -0.166969055584, 0.912267325640},
     {-0.042409687712, 0.407393845017, 0.912267325640},
     {0.331608575274, -0.240424789434, 0.912267325640},
     {-0.331608575274, -0.240424789434, 0.912267325640},
     {0.042409687712, 0.407393845017, 0.912267325640}},
    2.8,
    2.8, 6.2,
    52.0,
};

namespace {

Vec3 vec(const double v[3]) { return Vec3(v[0], v[1], v[2]); }

// u-joint frame: z along the mounting axis, x the tangential direction (e_z x position) made
// orthogonal to it, so the two u-joint angles are the tangential and radial rotations.
bool jointFrame(const Vec3& axis, const Vec3& position, Mat3& frame) {
    double n = axis.norm();
    if (!(n > 1e-9)) return false;
    Vec3 z = axis / n;
    Vec3 t = Vec3::UnitZ().cross(position);
    if (t.norm() < 1e-9) t = Vec3::UnitX();  // joint on the axis: any tangential direction
    Vec3 x = t - z * z.dot(t);
    if (x.norm() < 1e-9) return false;
    x.normalize();
    frame.col(0) = x;
    frame.col(1) = z.cross(x);
    frame.col(2) = z;
    return true;
}

}  // namespace

GeometryError buildGeometry(const GeometryParams& p, Geometry& g) {
    Geometry out;
    out.c = vec(p.rotation_point);
    for (int i = 0; i < kJacks; ++i) {
        out.base[i] = vec(p.base[i]);
        out.platform[i] = vec(p.platform[i]);
        out.arm0[i] = out.platform[i] - out.c;
        if (!jointFrame(vec(p.base_axis[i]), out.base[i], out.lower_frame[i])) return GeometryError::BadAxis;
        if (!jointFrame(vec(p.platform_axis[i]), out.platform[i], out.upper_frame[i])) return GeometryError::BadAxis;
    }
    if (!(p.leg_min_m > 0 && p.leg_min_m < p.leg_max_m)) return GeometryError::BadLimits;
    if (!(p.ujoint_max_deg > 0 && p.ujoint_max_deg < 90)) return GeometryError::BadLimits;
    out.leg_min = p.leg_min_m;
    out.leg_max = p.leg_max_m;
    out.ujoint_max = p.ujoint_max_deg * kDeg;

    // Best-fit plane of the upper joints: normal = eigenvector of the smallest eigenvalue.
    Vec3 mean = Vec3::Zero();
    for (const auto& q : out.platform) mean += q;
    mean /= 6.0;
    Mat3 cov = Mat3::Zero();
    for (const auto& q : out.platform) cov += (q - mean) * (q - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
    if (es.eigenvalues()(1) < 1e-6) return GeometryError::Degenerate;  // collinear joints
    Vec3 n = es.eigenvectors().col(0);
    if (n.z() < 0) n = -n;
    out.normal0 = n;
    // Minimal rotation taking e_z to n0 (identity for a level platform).
    Vec3 axis = Vec3::UnitZ().cross(n);
    double s = axis.norm(), c = n.z();
    if (s > 1e-15) {
        axis /= s;
        out.align = Eigen::AngleAxisd(std::atan2(s, c), axis).toRotationMatrix();
    }

    for (int i = 0; i < kJacks; ++i) out.neutral_length[i] = (out.platform[i] - out.base[i]).norm();

    // Stow: zenith, hexpol 0, lowered along z until the longest leg reaches the stow length.
    // For the symmetric default all six are equal; for a measured geometry the spread is reported
    // by the geometry tests.
    out.stow_length = p.stow_length_m;
    double dz = 0.0;
    bool found = false;
    for (int i = 0; i < kJacks; ++i) {
        Vec3 d = out.platform[i] - out.base[i];
        double h2 = d.x() * d.x() + d.y() * d.y();
        double L2 = p.stow_length_m * p.stow_length_m;
        if (h2 >= L2) return GeometryError::StowUnreachable;
        double zi = std::sqrt(L2 - h2) - d.z();  // shift making leg i exactly stow length
        if (!found || zi > dz) dz = zi;           // the least lowering keeps all legs >= stow
        found = true;
    }
    out.stow_dz = dz;
    g = out;
    return GeometryError::Ok;
}

const char* geometryErrorText(GeometryError e) {
    switch (e) {
        case GeometryError::Ok: return "ok";
        case GeometryError::BadAxis: return "a u-joint mounting axis is zero or parallel to its tangential direction";
        case GeometryError::Degenerate: return "upper joints are collinear: no platform plane";
        case GeometryError::BadLimits: return "leg range or u-joint limit out of range";
        case GeometryError::StowUnreachable: return "stow length shorter than a leg's horizontal extent";
    }
    return "unknown";
}

namespace {

void setErr(ParseError& e, int line, const char* msg, const char* word = nullptr) {
    e.line = line;
    if (word)
        std::snprintf(e.reason, sizeof e.reason, "%.100s '%.40s'", msg, word);
    else
        std::snprintf(e.reason, sizeof e.reason, "%.150s", msg);
}

// Splits a line into whitespace-separated words in place; returns the count (max `cap`).
int splitWords(char* line, char** words, int cap) {
    int n = 0;
    char* s = line;
    while (*s) {
        while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
        if (!*s) break;
        if (n == cap) return cap + 1;
        words[n++] = s;
        while (*s && *s != ' ' && *s != '\t' && *s != '\r') ++s;
        if (*s) *s++ = '\0';
    }
    return n;
}

bool toNumber(const char* w, double& v) {
    return textio::parseDouble(w, v);
}

}  // namespace

bool parseGeometry(const char* text, GeometryParams& result, ParseError& err) {
    return parseGeometry(text, text ? std::strlen(text) : 0, result, err);
}

bool parseGeometry(const char* text, std::size_t size, GeometryParams& result, ParseError& err) {
    if (!text) size = 0;
    {
        textio::TextError te;
        if (!textio::checkText(text, size, kMaxGeometryFileBytes, kMaxGeometryLineBytes, te)) {
            setErr(err, te.line, te.reason);
            return false;
        }
    }
    const int last_line = textio::wholeFileLine(text, size);
    GeometryParams p = {};
    // Which records were seen: rotation point, 6 base, 6 platform, 6+6 axes, range, limit, stow.
    bool seen_c = false, seen_range = false, seen_limit = false, seen_stow = false;
    bool seen_b[kin::kJackCount] = {}, seen_p[kin::kJackCount] = {}, seen_ba[kin::kJackCount] = {}, seen_pa[kin::kJackCount] = {};
    double neutral = -1.0;
    int neutral_line = 0;
    int range_line = 0, limit_line = 0, stow_line = 0;  // where each scalar key was given (0: not yet)
    char line[kMaxGeometryLineBytes + 1];
    textio::LineCursor cur(text, size);
    const char* ltext = nullptr;
    std::size_t n = 0;
    int lineno = 0;
    while (cur.next(ltext, n)) {
        lineno = cur.line();
        std::memcpy(line, ltext, n);
        line[n] = '\0';
        if (char* hash = std::strchr(line, '#')) *hash = '\0';
        char* w[8];
        int nw = splitWords(line, w, 7);
        if (nw == 0) continue;
        if (nw > 7) { setErr(err, lineno, "too many fields"); return false; }
        double v[kin::kJackCount];
        for (int k = 1; k < nw; ++k)
            if (!toNumber(w[k], v[k - 1])) { setErr(err, lineno, "not a finite number:", w[k]); return false; }
        const char* key = w[0];
        auto want = [&](int count) {
            if (nw - 1 != count) {
                char msg[80];
                std::snprintf(msg, sizeof msg, "expected %d numbers after", count);
                setErr(err, lineno, msg, key);
                return false;
            }
            return true;
        };
        auto indexed = [&](double (*dst)[3], bool* seen) {
            if (!want(4)) return false;
            double idx = v[0];
            if (idx != std::floor(idx) || idx < 1 || idx > 6) { setErr(err, lineno, "joint index must be 1..6 in", key); return false; }
            int i = static_cast<int>(idx) - 1;
            if (seen[i]) { setErr(err, lineno, "duplicate joint in", key); return false; }
            seen[i] = true;
            for (int k = 0; k < 3; ++k) dst[i][k] = v[1 + k];
            return true;
        };
        auto once = [&](int& seen_line) {
            if (seen_line) {
                char msg[80];
                std::snprintf(msg, sizeof msg, "duplicate key (first on line %d):", seen_line);
                setErr(err, lineno, msg, key);
                return false;
            }
            seen_line = lineno;
            return true;
        };
        if (!std::strcmp(key, "rotation_point")) {
            if (!want(3)) return false;
            if (seen_c) { setErr(err, lineno, "duplicate", key); return false; }
            seen_c = true;
            for (int k = 0; k < 3; ++k) p.rotation_point[k] = v[k];
        } else if (!std::strcmp(key, "base")) {
            if (!indexed(p.base, seen_b)) return false;
        } else if (!std::strcmp(key, "platform")) {
            if (!indexed(p.platform, seen_p)) return false;
        } else if (!std::strcmp(key, "base_axis")) {
            if (!indexed(p.base_axis, seen_ba)) return false;
        } else if (!std::strcmp(key, "platform_axis")) {
            if (!indexed(p.platform_axis, seen_pa)) return false;
        } else if (!std::strcmp(key, "leg_range")) {
            if (!want(2) || !once(range_line)) return false;
            p.leg_min_m = v[0];
            p.leg_max_m = v[1];
            seen_range = true;
        } else if (!std::strcmp(key, "ujoint_limit_deg")) {
            if (!want(1) || !once(limit_line)) return false;
            p.ujoint_max_deg = v[0];
            seen_limit = true;
        } else if (!std::strcmp(key, "stow")) {
            if (!want(1) || !once(stow_line)) return false;
            p.stow_length_m = v[0];
            seen_stow = true;
        } else if (!std::strcmp(key, "neutral")) {
            if (!want(1) || !once(neutral_line)) return false;
            neutral = v[0];
            neutral_line = lineno;
        } else {
            setErr(err, lineno, "unknown key", key);
            return false;
        }
    }
    if (!seen_c) { setErr(err, last_line, "missing rotation_point"); return false; }
    for (int i = 0; i < kin::kJacks; ++i) {
        if (!seen_b[i] || !seen_p[i]) { setErr(err, last_line, "missing a base or platform joint (need 1..6 each)"); return false; }
        // Axes default to the neutral leg direction when not given.
        if (!seen_ba[i] || !seen_pa[i]) {
            for (int k = 0; k < 3; ++k) {
                double d = p.platform[i][k] - p.base[i][k];
                if (!seen_ba[i]) p.base_axis[i][k] = d;
                if (!seen_pa[i]) p.platform_axis[i][k] = d;
            }
        }
    }
    if (!seen_range) { p.leg_min_m = kDefaultGeometry.leg_min_m; p.leg_max_m = kDefaultGeometry.leg_max_m; }
    if (!seen_limit) p.ujoint_max_deg = kDefaultGeometry.ujoint_max_deg;
    if (!seen_stow) p.stow_length_m = p.leg_min_m;
    Geometry g;
    GeometryError ge = buildGeometry(p, g);
    if (ge != GeometryError::Ok) { setErr(err, last_line, geometryErrorText(ge)); return false; }
    if (neutral >= 0) {
        for (double L : g.neutral_length)
            if (std::fabs(L - neutral) > 1e-3) { setErr(err, neutral_line, "neutral length does not match the joints (1 mm)"); return false; }
    }
    result = p;
    return true;
}

std::size_t formatGeometry(const GeometryParams& p, const Geometry& g, char* buf, std::size_t size) {
    std::size_t used = 0;
    auto put = [&](const char* fmt, auto... args) {
        if (used >= size) return;
        int n = textio::format(buf + used, size - used, fmt, args...);
        used = (n < 0) ? size : used + static_cast<std::size_t>(n);
    };
    put("rotation_point %.9f %.9f %.9f\n", p.rotation_point[0], p.rotation_point[1], p.rotation_point[2]);
    for (int i = 0; i < kin::kJacks; ++i) put("base %d %.9f %.9f %.9f\n", i + 1, p.base[i][0], p.base[i][1], p.base[i][2]);
    for (int i = 0; i < kin::kJacks; ++i)
        put("platform %d %.9f %.9f %.9f\n", i + 1, p.platform[i][0], p.platform[i][1], p.platform[i][2]);
    for (int i = 0; i < kin::kJacks; ++i)
        put("base_axis %d %.12f %.12f %.12f\n", i + 1, p.base_axis[i][0], p.base_axis[i][1], p.base_axis[i][2]);
    for (int i = 0; i < kin::kJacks; ++i)
        put("platform_axis %d %.12f %.12f %.12f\n", i + 1, p.platform_axis[i][0], p.platform_axis[i][1],
            p.platform_axis[i][2]);
    put("leg_range %.6f %.6f\n", p.leg_min_m, p.leg_max_m);
    put("ujoint_limit_deg %.6f\n", p.ujoint_max_deg);
    put("stow %.9f\n", p.stow_length_m);
    put("neutral %.9f\n", g.neutral_length[0]);
    if (used >= size) return 0;
    return used;
}

}  // namespace kin
