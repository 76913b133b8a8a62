#!/usr/bin/python3
"""Plots the mount workspace and the joint layout (docs/geometry.md).

    /usr/bin/python3 host-sim/plot_workspace.py [HEXTOOL] [--step DEG] [--geometry FILE] [--out DIR]

HEXTOOL (default build/hextool) is run as `HEXTOOL workspace [--geometry FILE] --step DEG` and
`HEXTOOL geometry [--file FILE]`. Writes, in DIR (default docs/img):
  workspace.png        polar sky plots (Az around, North up, East right; zenith distance radial,
                       El 30 deg at the edge) of the minimum leg length, the maximum leg length and the
                       largest u-joint angle over hexpol -30..30 deg, with colour bars in m and deg; the
                       colour range ends at the limits (2.8 m, 6.2 m, 52 deg), the dashed lines on the
                       colour bars mark the 50 mm leg margins and the measured extremes.
  geometry_layout.png  top and side views of the lower joints, the upper joints at neutral and at
                       stow, the rotation point C and the legs.
"""
import argparse
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MARGIN_M = 0.050


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("%s failed (%d): %s" % (" ".join(cmd), r.returncode, r.stderr.strip()))
    return r.stdout


def read_geometry(text):
    g = {"base": np.zeros((6, 3)), "platform": np.zeros((6, 3))}
    for line in text.splitlines():
        w = line.split("#")[0].split()
        if not w:
            continue
        if w[0] in ("base", "platform"):
            g[w[0]][int(w[1]) - 1] = [float(x) for x in w[2:5]]
        elif w[0] == "rotation_point":
            g["c"] = np.array([float(x) for x in w[1:4]])
        elif w[0] == "leg_range":
            g["leg_min"], g["leg_max"] = float(w[1]), float(w[2])
        elif w[0] == "ujoint_limit_deg":
            g["uj_max"] = float(w[1])
        elif w[0] == "stow":
            g["stow"] = float(w[1])
    return g


def read_workspace(text):
    rows, summary = [], None
    for line in text.splitlines():
        w = line.split()
        if w and w[0] == "summary":
            summary = [float(x) for x in w[1:4]]
        elif len(w) == 5:
            rows.append([float(x) for x in w])
    a = np.array(rows)
    az, el = np.unique(a[:, 0]), np.unique(a[:, 1])
    grid = {}
    for k, name in ((2, "lmin"), (3, "lmax"), (4, "uj")):
        z = np.full((len(el), len(az)), np.nan)
        z[np.searchsorted(el, a[:, 1]), np.searchsorted(az, a[:, 0])] = a[:, k]
        grid[name] = z
    return az, el, grid, summary


def stow_dz(g):
    d = g["platform"] - g["base"]
    h2 = d[:, 0] ** 2 + d[:, 1] ** 2
    return np.max(np.sqrt(g["stow"] ** 2 - h2) - d[:, 2])


def plot_workspace(az, el, grid, summary, g, path):
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.8), subplot_kw={"projection": "polar"})
    th, r = np.meshgrid(np.radians(az), 90.0 - el)
    lmax_lo = np.floor(np.nanmin(grid["lmax"]) * 20) / 20  # the max-length map spans ~0.2 m: own scale
    specs = [
        ("lmin", "minimum leg length", "m", g["leg_min"], g["leg_min"] + 2.0, "viridis",
         [(g["leg_min"], "red", "-", "limit %.2f m" % g["leg_min"]),
          (g["leg_min"] + MARGIN_M, "red", "--", "limit + 50 mm"),
          (summary[0], "black", "--", "min %.3f m" % summary[0])]),
        ("lmax", "maximum leg length", "m", lmax_lo, g["leg_max"], "viridis",
         [(g["leg_max"], "red", "-", "limit %.2f m" % g["leg_max"]),
          (g["leg_max"] - MARGIN_M, "red", "--", "limit - 50 mm"),
          (summary[1], "black", "--", "max %.3f m" % summary[1])]),
        ("uj", "largest u-joint angle", "deg", 0.0, g["uj_max"], "magma",
         [(g["uj_max"], "red", "-", "limit %.0f deg" % g["uj_max"]),
          (summary[2], "black", "--", "max %.1f deg" % summary[2])]),
    ]
    for ax, (key, title, unit, lo, hi, cmap, marks) in zip(axes, specs):
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)  # Az from North through East
        ax.grid(False)
        m = ax.pcolormesh(th, r, grid[key], shading="gouraud", cmap=cmap, vmin=lo, vmax=hi)
        cs = ax.contour(th, r, grid[key], levels=6, colors="white", linewidths=0.6)
        ax.clabel(cs, fmt="%.2f" if unit == "m" else "%.0f", fontsize=7)
        for v, col, ls, label in marks:  # a limit reached on the sky shows as a red contour
            if "limit" in label and np.nanmin(grid[key]) <= v <= np.nanmax(grid[key]):
                ax.contour(th, r, grid[key], levels=[v], colors=col, linestyles=ls, linewidths=1.5)
        ax.grid(True, alpha=0.4)
        ax.set_rlim(0, 60)
        ax.set_rticks([15, 30, 45, 60])
        ax.set_yticklabels(["El 75", "60", "45", "30"], fontsize=7)
        ax.set_title("%s over hexpol (%s)" % (title, unit), pad=14, fontsize=10)
        cb = fig.colorbar(m, ax=ax, orientation="horizontal", pad=0.08, fraction=0.05)
        for v, col, ls, label in marks:
            cb.ax.axvline(v, color=col, ls=ls, lw=1.5)
        cb.set_label(unit + ":  " + ",  ".join(lab for _, _, _, lab in marks), fontsize=8)
    fig.suptitle("Workspace: Az 0..360 deg, El 30..90 deg (edge El 30), hexpol -30..30 deg; "
                 "summary legs %.3f..%.3f m, u-joints <= %.1f deg" % tuple(summary), fontsize=11)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def plot_layout(g, path):
    base, plat, c = g["base"], g["platform"], g["c"]
    dz = stow_dz(g)
    stow = plat + np.array([0.0, 0.0, dz])
    fig, (top, side) = plt.subplots(1, 2, figsize=(15, 6.5))
    for ax, (i, j), title in ((top, (0, 1), "top view (x East, y North)"),
                              (side, (0, 2), "side view from the South (x East, z Up)")):
        for k in range(6):
            ax.plot([base[k, i], plat[k, i]], [base[k, j], plat[k, j]], "-", color="tab:blue", lw=1.2,
                    label="legs at neutral" if k == 0 else None)
            ax.plot([base[k, i], stow[k, i]], [base[k, j], stow[k, j]], ":", color="tab:orange", lw=1.2,
                    label="legs at stow" if k == 0 else None)
        ax.plot(base[:, i], base[:, j], "s", color="black", label="lower u-joints (z 0)")
        ax.plot(plat[:, i], plat[:, j], "o", color="tab:blue", label="upper joints, neutral (z %.2f m)" % plat[0, 2])
        if j == 2:
            ax.plot(stow[:, i], stow[:, j], "o", mfc="none", color="tab:orange",
                    label="upper joints, stow (z %.3f m)" % stow[0, 2])
            ax.plot([c[i]], [c[j]], "r+", ms=14, mew=2, label="rotation point C (z %.2f m)" % c[2])
        else:
            ax.plot([c[i]], [c[j]], "r+", ms=14, mew=2, label="C (on the axis)")
            t = np.linspace(0, 2 * np.pi, 200)
            for pts, col in ((base, "black"), (plat, "tab:blue")):
                rad = np.hypot(pts[0, 0], pts[0, 1])
                ax.plot(rad * np.cos(t), rad * np.sin(t), "-", color=col, lw=0.5, alpha=0.4)
        for k in range(6):
            ax.annotate("b%d" % (k + 1), base[k, [i, j]], textcoords="offset points", xytext=(4, -12),
                        fontsize=8)
            ax.annotate("p%d" % (k + 1), plat[k, [i, j]], textcoords="offset points", xytext=(4, 4),
                        fontsize=8, color="tab:blue")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x East (m)")
        ax.set_ylabel("y North (m)" if j == 1 else "z Up (m)")
        ax.set_title(title)
    top.text(0.02, 0.02, "stow legs coincide with the neutral legs in this view\n(stow is a pure z translation)",
             transform=top.transAxes, fontsize=8)
    side.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    L0 = np.linalg.norm(plat - base, axis=1)
    fig.suptitle("Joint layout: neutral legs %.3f m, stow legs %.3f m (platform lowered %.3f m)"
                 % (L0.max(), g["stow"], -dz))
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("hextool", nargs="?", default="build/hextool")
    ap.add_argument("--step", default="2.5", help="scan step in deg (default 2.5)")
    ap.add_argument("--geometry", help="geometry text file (default: the built-in geometry)")
    ap.add_argument("--out", default="docs/img")
    a = ap.parse_args()
    gopt = ["--geometry", a.geometry] if a.geometry else []
    g = read_geometry(run([a.hextool, "geometry"] + (["--file", a.geometry] if a.geometry else [])))
    az, el, grid, summary = read_workspace(run([a.hextool, "workspace"] + gopt + ["--step", a.step]))
    os.makedirs(a.out, exist_ok=True)
    plot_workspace(az, el, grid, summary, g, os.path.join(a.out, "workspace.png"))
    plot_layout(g, os.path.join(a.out, "geometry_layout.png"))
    print("summary legs %.6f..%.6f m, u-joint max %.4f deg; wrote %s/workspace.png, %s/geometry_layout.png"
          % (summary[0], summary[1], summary[2], a.out, a.out))


if __name__ == "__main__":
    main()
