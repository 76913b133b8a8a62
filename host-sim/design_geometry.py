#!/usr/bin/python3
"""Reproduces the default mount geometry (kin::kDefaultGeometry in kinematics/geometry.cpp).

From the design parameters below it computes the lower and upper u-joint centres and the u-joint
mounting axes, and prints them in the `hextool geometry` text format (kin::formatGeometry), so that
the constants in kinematics/geometry.cpp can be regenerated:

    /usr/bin/python3 host-sim/design_geometry.py > /tmp/geometry.txt
    /usr/bin/python3 host-sim/design_geometry.py --check build/hextool   # compare, 1e-9

How the parameters were found (not rerun here): a random search followed by a local search over the
circle radii, the pair half-angle, the leg twist, the platform height and the height of C, keeping
designs whose legs stay within 2.8..6.2 m with >= 50 mm margin over the workspace scan
(Az 0..360 deg, El 30..90 deg, hexpol -30..30 deg), whose u-joints stay <= 52 deg, whose stow is
reachable by a pure z translation (horizontal leg extent < 2.8 m at neutral), whose neutral legs are
4..5 m long, and whose 6x6 Jacobian stays well conditioned over the scan; the survivor with the best
conditioning and u-joint margin was rounded to the values below.

Conventions (docs/geometry.md): base frame x East, y North, z Up (m); the pose
for (Az, El, hexpol) is R = Rz(-Az) Rx(-(90 deg - El)) Rz(Az) Rz(hexpol), p_j = C + R (p_j0 - C).
Each mounting axis minimises the largest cone angle between it and the leg direction over the scan
plus the stow pose: the lower axis in the base frame, the upper axis in the platform frame. That
minimax is the smallest spherical cap containing the leg directions; its axis is the direction of
the minimum-norm point of their convex hull, computed exactly here with Wolfe's algorithm.
"""
import subprocess
import sys

import numpy as np

# --- design parameters (m, deg) -------------------------------------------------------------------
BASE_RADIUS = 1.30          # lower u-joint circle, z = 0
PAIR_CENTRES = (90.0, 210.0, 330.0)  # three pairs at 90 + 120 k deg
PAIR_HALF = 10.0            # +-10 deg about each pair centre
PLATFORM_RADIUS = 1.60      # upper u-joint circle at neutral
PLATFORM_Z = 4.50
TWIST = 90.0                # leg i: platform angle = base angle - 90 (first of a pair), + 90 (second)
C = np.array([0.0, 0.0, 2.35])  # rotation point, 2.15 m below the platform
LEG_MIN, LEG_MAX = 2.8, 6.2
UJOINT_LIMIT = 52.0
STOW_LENGTH = 2.8

# Workspace scan used for the axes (deg).
AZ_STEP, EL_STEP, HEXPOL_STEP = 2.5, 2.5, 2.5
EL_MIN, HEXPOL_MAX = 30.0, 30.0


def joints():
    """Lower joints b_i and upper joints at neutral p_i0 (6x3 arrays, m)."""
    base_deg, plat_deg = [], []
    for centre in PAIR_CENTRES:
        for sign in (+1.0, -1.0):  # leg 1 at 100 deg, leg 2 at 80 deg, ...
            a = centre + sign * PAIR_HALF
            base_deg.append(a)
            plat_deg.append(a - sign * TWIST)
    bd, pd = np.radians(base_deg), np.radians(plat_deg)
    base = np.stack([BASE_RADIUS * np.cos(bd), BASE_RADIUS * np.sin(bd), np.zeros(6)], axis=1)
    plat = np.stack([PLATFORM_RADIUS * np.cos(pd), PLATFORM_RADIUS * np.sin(pd), np.full(6, PLATFORM_Z)], axis=1)
    return base, plat


def rz(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rx(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def mount_rotation(az_deg, el_deg, hexpol_deg):
    """R = Rz(-Az) Rx(-(90 - El)) Rz(Az + hexpol), vectorised over equal-shaped arrays."""
    az, el, hp = (np.radians(np.asarray(v, dtype=float)) for v in (az_deg, el_deg, hexpol_deg))
    return rz(-az) @ rx(-(np.pi / 2 - el)) @ rz(az + hp)


def scan_grid(az_step=AZ_STEP, el_step=EL_STEP, hexpol_step=HEXPOL_STEP):
    az = np.arange(0.0, 360.0, az_step)
    el = np.arange(EL_MIN, 90.0 + 1e-9, el_step)
    hp = np.arange(-HEXPOL_MAX, HEXPOL_MAX + 1e-9, hexpol_step)
    A, E, H = np.meshgrid(az, el, hp, indexing="ij")
    return A.ravel(), E.ravel(), H.ravel()


def stow_dz(base, plat):
    """Pure z translation (m, negative) that makes the longest leg the stow length (geometry.cpp)."""
    d = plat - base
    h2 = d[:, 0] ** 2 + d[:, 1] ** 2
    assert np.all(h2 < STOW_LENGTH ** 2), "stow unreachable by a z translation"
    return np.max(np.sqrt(STOW_LENGTH ** 2 - h2) - d[:, 2])


def leg_directions(base, plat, R, t):
    """Unit leg vectors for rotations R (Nx3x3) and translations t (Nx3): base frame and platform frame."""
    upper = C + np.einsum("nij,kj->nki", R, plat - C) + t[:, None, :]   # N x 6 x 3
    d = upper - base[None, :, :]
    L = np.linalg.norm(d, axis=2)
    u = d / L[..., None]
    u_plat = np.einsum("nji,nkj->nki", R, u)                            # R^T u
    return L, u, u_plat


def min_norm_point(P, tol=1e-15):
    """Wolfe's algorithm: minimum-norm point of conv(P) (rows); returns the point and its support."""
    P = np.asarray(P, dtype=float)
    scale = np.max(np.sum(P * P, axis=1))
    S = [int(np.argmin(np.sum(P * P, axis=1)))]
    w = np.array([1.0])

    def affine_min(idx):
        Q = P[idx]
        k = len(idx)
        M = np.zeros((k + 1, k + 1))
        M[:k, :k] = Q @ Q.T
        M[:k, k] = 1.0
        M[k, :k] = 1.0
        rhs = np.zeros(k + 1)
        rhs[k] = 1.0
        return np.linalg.lstsq(M, rhs, rcond=None)[0][:k]

    for _ in range(1000):
        x = w @ P[S]
        j = int(np.argmin(P @ x))
        if x @ x - P[j] @ x <= tol * scale or j in S:
            break
        S.append(j)
        w = np.append(w, 0.0)
        while True:
            v = affine_min(S)
            if np.all(v > tol):
                w = v
                break
            mask = v <= tol
            theta = np.min(w[mask] / (w[mask] - v[mask]))
            w = w + theta * (v - w)
            keep = w > tol
            S = [s for s, k in zip(S, keep) if k]
            w = w[keep]
    w = affine_min(S)  # polish on the final support
    return w @ P[S], S


def cone_axis(dirs):
    """Axis minimising the largest angle to the unit vectors `dirs` (N x 3), and that angle (deg)."""
    x, _ = min_norm_point(dirs)
    a = x / np.linalg.norm(x)
    return a, np.degrees(np.arccos(np.clip(np.min(dirs @ a), -1, 1)))


def design():
    base, plat = joints()
    A, E, H = scan_grid()
    R = mount_rotation(A, E, H)
    t = np.zeros((len(A), 3))
    dz = stow_dz(base, plat)
    R = np.concatenate([R, np.eye(3)[None]])            # + stow: zenith, hexpol 0, lowered by dz
    t = np.concatenate([t, [[0.0, 0.0, dz]]])
    L, u, u_plat = leg_directions(base, plat, R, t)
    base_axis = np.zeros((6, 3))
    plat_axis = np.zeros((6, 3))
    for i in range(6):
        base_axis[i], _ = cone_axis(u[:, i, :])
        plat_axis[i], _ = cone_axis(u_plat[:, i, :])
    return dict(base=base, platform=plat, base_axis=base_axis, platform_axis=plat_axis, stow_dz=dz,
                neutral=np.linalg.norm(plat[0] - base[0]))


def format_geometry(d):
    """The text kin::formatGeometry writes (same keys and precision)."""
    out = ["rotation_point %.9f %.9f %.9f" % tuple(C)]
    for key, fmt in (("base", "%.9f"), ("platform", "%.9f"), ("base_axis", "%.12f"), ("platform_axis", "%.12f")):
        for i, v in enumerate(d[key]):
            out.append("%s %d %s" % (key, i + 1, " ".join(fmt % x for x in v)))
    out.append("leg_range %.6f %.6f" % (LEG_MIN, LEG_MAX))
    out.append("ujoint_limit_deg %.6f" % UJOINT_LIMIT)
    out.append("stow %.9f" % STOW_LENGTH)
    out.append("neutral %.9f" % d["neutral"])
    return "\n".join(out) + "\n"


def parse_geometry(text):
    rec = {}
    for line in text.splitlines():
        w = line.split("#")[0].split()
        if w:
            rec[tuple(w[:2]) if w[0] in ("base", "platform", "base_axis", "platform_axis") else (w[0],)] = \
                [float(x) for x in w[2 if w[0] in ("base", "platform", "base_axis", "platform_axis") else 1:]]
    return rec


def main(argv):
    d = design()
    text = format_geometry(d)
    if len(argv) >= 2 and argv[0] == "--check":
        ref = subprocess.run([argv[1], "geometry"], check=True, capture_output=True, text=True).stdout
        ours, theirs = parse_geometry(text), parse_geometry(ref)
        if ours.keys() != theirs.keys():
            print("key sets differ: %s" % sorted(set(ours) ^ set(theirs)), file=sys.stderr)
            return 1
        worst = 0.0
        for k in sorted(ours):
            diff = np.max(np.abs(np.subtract(ours[k], theirs[k])))
            worst = max(worst, diff)
            if diff > 1e-9:
                extra = ""
                if k[0].endswith("_axis"):
                    a, b = np.array(ours[k]), np.array(theirs[k])
                    cosang = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
                    extra = " (%.4f deg apart)" % np.degrees(np.arccos(min(1.0, cosang)))
                print("differs: %s by %.3e%s" % (" ".join(k), diff, extra))
        print("max |difference| %.3e (printed precision 1e-9 m, 1e-12 for the axes): %s"
              % (worst, "match" if worst <= 1e-9 else "MISMATCH"))
        return 0 if worst <= 1e-9 else 1
    if argv:
        print("usage: design_geometry.py [--check HEXTOOL]", file=sys.stderr)
        return 2
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
