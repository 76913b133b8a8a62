#include "kinematics/ik.hpp"

namespace kin {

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
    auto visit = [&](const Vec3& l) {
        mx = std::fmax(mx, std::fabs(l.x()));
        if (l.z() > 0.0) mr = std::fmax(mr, std::fabs(l.y()) / l.z());
        else beyond = std::fmax(beyond, std::fabs(std::atan2(-l.y(), l.z())));
    };
    for (int i = 0; i < kJacks; ++i) {
        visit(g.lower_frame[i].transpose() * legs.unit[i]);
        visit((pose.R * g.upper_frame[i]).transpose() * legs.unit[i]);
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
void legTwist(const Geometry& g, const Pose& pose, const LegSet& legs, Lengths& beta) {
    // x axis of the frame a u-joint carries along the leg (ujointAngles: frame Rx(a1) Ry(a2) e_x with
    // a2 = asin(dx), a1 = atan2(-dy, dz)), in closed form from the leg direction d in the joint's frame.
    auto carriedX = [](const Vec3& d) {
        const double dx = d.x() > 1.0 ? 1.0 : d.x() < -1.0 ? -1.0 : d.x();
        const double r = std::sqrt(d.y() * d.y() + d.z() * d.z());
        const double c2 = std::sqrt(1.0 - dx * dx);  // cos a2
        return r > 0 ? Vec3(c2, -d.y() * dx / r, -d.z() * dx / r) : Vec3(c2, 0.0, -dx);
    };
    for (int i = 0; i < kJacks; ++i) {
        const Vec3& u = legs.unit[i];
        const Mat3& fl = g.lower_frame[i];
        const Mat3& fu = g.upper_frame[i];  // moves with the platform: R fu
        const Vec3 xl = fl * carriedX(fl.transpose() * u);
        const Vec3 xu = pose.R * (fu * carriedX(fu.transpose() * (pose.R.transpose() * u)));
        beta[i] = std::atan2(xl.cross(xu).dot(u), xl.dot(xu));
    }
}
}  // namespace kin
