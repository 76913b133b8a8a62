#!/usr/bin/python3
"""docs/pointing.md figures (host-sim/pointing/pointing_figures.sh): CV.csv (stars and the CV figures of
`hextool pointing fit`), REPORT (a `--report` directory) -> OUT/pointing_cv_vs_stars.png and
OUT/pointing_residuals_before_after.png."""
import sys, os
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

cv_csv, rep, out = sys.argv[1:4]
c = np.genfromtxt(cv_csv, delimiter=",", names=True)
fig, ax = plt.subplots(figsize=(6.5, 4.2))
for k, lab, st in (("it_cv_rms_arcmin", "IT alone (seed: OT fit + Renka IT)", "s-"),
                   ("model_cv_rms_arcmin", "model alone", "^-"),
                   ("combined_cv_rms_arcmin", "model + IT", "o-"),
                   ("noise_estimate_arcmin", "noise estimate", "k--")):
    ax.plot(c["stars"], c[k], st, label=lab)
ax.axhline(np.sqrt(2) * 3 / 60, color="grey", ls=":", label='injected noise (3" per axis)')
ax.set_xlabel("stars (hexpol 0)"); ax.set_ylabel("cross-validated rms on the sky (arcmin)")
ax.set_ylim(0, None); ax.grid(alpha=0.3); ax.legend(fontsize=8)
ax.set_title("run A: CV rms against the number of stars")
fig.tight_layout(); fig.savefig(os.path.join(out, "pointing_cv_vs_stars.png"), dpi=110); plt.close(fig)

a = np.genfromtxt(os.path.join(rep, "pointing_samples.csv"), delimiter=",", names=True)
az = np.radians(a["az_deg"]); zen = 90 - a["el_deg"]
x = zen * np.sin(az); y = zen * np.cos(az)
fig, axs = plt.subplots(1, 2, figsize=(11, 5.5))
for axis, kx, ke, title in ((axs[0], "res_xi_arcmin", "res_eta_arcmin", "before: raw minus the OT signature (eq. 3)"),
                            (axs[1], "cv_xi_arcmin", "cv_eta_arcmin", "after: the written set, cross-validated")):
    ex = a[kx] * np.cos(az) - a[ke] * np.sin(az)
    ny = -a[kx] * np.sin(az) - a[ke] * np.cos(az)
    q = axis.quiver(x, y, ex, ny, angles="xy", scale_units="xy", scale=0.05, width=0.004)
    axis.quiverkey(q, 0.8, 1.02, 0.5, "0.5 arcmin", labelpos="E")
    for r in (30, 60): axis.add_patch(plt.Circle((0, 0), r, fill=False, ls=":", color="grey"))
    rms = np.sqrt(np.mean(a[kx] ** 2 + a[ke] ** 2))
    axis.set_aspect("equal"); axis.set_xlim(-65, 65); axis.set_ylim(-65, 65)
    axis.set_xlabel("E (zenith distance, deg)"); axis.set_ylabel("N (zenith distance, deg)")
    axis.set_title("%s\nrms %.3f' (arrow: 0.5' = 10 deg)" % (title, rms), fontsize=10)
fig.tight_layout(); fig.savefig(os.path.join(out, "pointing_residuals_before_after.png"), dpi=110); plt.close(fig)
print("wrote", os.path.join(out, "pointing_cv_vs_stars.png"), os.path.join(out, "pointing_residuals_before_after.png"))
