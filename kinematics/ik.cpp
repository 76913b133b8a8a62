#include "kinematics/ik.hpp"

namespace kin {
namespace {
// M^T v and M v for a 3x3 frame, written out (the Eigen expressions cost twice the instructions here).
inline void mulT(const Mat3& M, const double* v, double* o) {
    for (int c = 0; c < 3; ++c) o[c] = M(0, c) * v[0] + M(1, c) * v[1] + M(2, c) * v[2];
}
inline void mul(const Mat3& M, const double* v, double* o) {
    for (int r = 0; r < 3; ++r) o[r] = M(r, 0) * v[0] + M(r, 1) * v[1] + M(r, 2) * v[2];
}
}  // namespace

void inverseKinematics(const Geometry& g, const Pose& pose, LegSet& out) {
    const Vec3 centre = g.c + pose.t;
    for (int i = 0; i < kJacks; ++i) {
        out.arm[i] = pose.R * g.arm0[i];
        out.upper[i] = centre + out.arm[i];
        Vec3 d = out.upper[i] - g.base[i];
        const double L = d.norm();
        out.length[i] = L;
        out.unit[i] = d * (1.0 / L);
    }
}

namespace {
UJointAngles decompose(const Mat3& frame, const Vec3& u) {
    Vec3 l = frame.transpose() * u;  // leg direction in the joint frame
    UJointAngles a;
    a.a2 = std::asin(std::fmax(-1.0, std::fmin(1.0, l.x())));
    a.a1 = std::atan2(-l.y(), l.z());
    return a;
}
}  // namespace

void ujointAngles(const Geometry& g, const Pose& pose, const LegSet& legs, UJointSet& out) {
    double m = 0.0;
    for (int i = 0; i < kJacks; ++i) {
        out.lower[i] = decompose(g.lower_frame[i], legs.unit[i]);
        // Upper joint frame moves with the platform: R * frame.
        out.upper[i] = decompose(pose.R * g.upper_frame[i], legs.unit[i]);
        m = std::fmax(m, std::fmax(std::fmax(std::fabs(out.lower[i].a1), std::fabs(out.lower[i].a2)),
                                   std::fmax(std::fabs(out.upper[i].a1), std::fabs(out.upper[i].a2))));
    }
    out.max_abs = m;
}

double ujointMaxAngle(const Geometry& g, const Pose& pose, const LegSet& legs) {
    double mx = 0.0, mr = 0.0, beyond = 0.0;  // max |l_x|, max |l_y| / l_z (l_z > 0), |a1| where l_z <= 0
    // b > a ? b : a is std::fmax for the never-NaN a here (a NaN b is passed over), without its libm call.
    auto up = [](double& a, double b) { a = b > a ? b : a; };
    auto visit = [&](const double* l) {
        up(mx, std::fabs(l[0]));
        if (l[2] > 0.0) up(mr, std::fabs(l[1]) / l[2]);
        else up(beyond, std::fabs(std::atan2(-l[1], l[2])));
    };
    for (int i = 0; i < kJacks; ++i) {
        double l[3], up[3];
        mulT(g.lower_frame[i], legs.unit[i].data(), l);
        visit(l);
        mulT(pose.R, legs.unit[i].data(), up);  // (R U)^T u = U^T (R^T u)
        mulT(g.upper_frame[i], up, l);
        visit(l);
    }
    return std::fmax(std::fmax(std::asin(std::fmin(1.0, mx)), std::atan(mr)), beyond);
}

void jacobian(const LegSet& legs, Mat6& J) {
    for (int i = 0; i < kJacks; ++i) {
        J.block<1, 3>(i, 0) = legs.unit[i].transpose();
        J.block<1, 3>(i, 3) = legs.arm[i].cross(legs.unit[i]).transpose();
    }
}

void legRates(const LegSet& legs, const Twist& tw, Lengths& rates) {
    for (int i = 0; i < kJacks; ++i) rates[i] = legs.unit[i].dot(tw.v + tw.w.cross(legs.arm[i]));
}

void legAccelerations(const LegSet& legs, const Twist& tw, const Twist& dtw, Lengths& acc) {
    for (int i = 0; i < kJacks; ++i) {
        const Vec3& r = legs.arm[i];
        Vec3 vel = tw.v + tw.w.cross(r);
        Vec3 a = dtw.v + dtw.w.cross(r) + tw.w.cross(tw.w.cross(r));
        double rate = legs.unit[i].dot(vel);
        acc[i] = legs.unit[i].dot(a) + (vel.squaredNorm() - rate * rate) / legs.length[i];
    }
}

}  // namespace kin

namespace kin {
namespace {
// The x axis of the frame a u-joint carries along the leg (ujointAngles: frame Rx(a1) Ry(a2) e_x
// with a2 = asin(dx), a1 = atan2(-dy, dz)) from the leg direction d in the joint's frame is
// (r, -dx dy / r, -dx dz / r), r = sqrt(dy^2 + dz^2) = cos a2. Only its direction matters (beta is
// the atan2 of two products, each linear in both axes), so it is taken times r: (r^2, -dx dy, -dx dz),
// no root and no division; (0, 0, -dx) where r = 0.
inline void carriedX(const double* d, double* x) {
    const double r2 = d[1] * d[1] + d[2] * d[2];
    if (r2 > 0) {
        x[0] = r2;
        x[1] = -d[0] * d[1];
        x[2] = -d[0] * d[2];
    } else {
        x[0] = 0.0;
        x[1] = 0.0;
        x[2] = -d[0];
    }
}
}  // namespace

void legTwist(const Geometry& g, const Pose& pose, const LegSet& legs, Lengths& beta) {
    const Mat3& R = pose.R;
    for (int i = 0; i < kJacks; ++i) {
        const double u[3] = {legs.unit[i].x(), legs.unit[i].y(), legs.unit[i].z()};
        double d[3], c[3], xl[3], up[3], xp[3], xu[3];
        mulT(g.lower_frame[i], u, d);  // leg in the lower joint's frame
        carriedX(d, c);
        mul(g.lower_frame[i], c, xl);
        mulT(R, u, up);                // leg in the platform frame; the upper joint's frame is R fu
        mulT(g.upper_frame[i], up, d);
        carriedX(d, c);
        mul(g.upper_frame[i], c, xp);
        mul(R, xp, xu);
        const double sn = (xl[1] * xu[2] - xl[2] * xu[1]) * u[0] + (xl[2] * xu[0] - xl[0] * xu[2]) * u[1] +
                          (xl[0] * xu[1] - xl[1] * xu[0]) * u[2];  // (xl x xu) . u
        const double cs = xl[0] * xu[0] + xl[1] * xu[1] + xl[2] * xu[2];
        beta[i] = std::atan2(sn, cs);
    }
}
}  // namespace kin
