#!/usr/bin/python3
"""Pointing-fit report plots (docs/pointing.md): reads DIR/pointing_samples.csv and DIR/pointing_fit.txt
written by `hextool pointing fit --report DIR`, writes DIR/pointing_polar.png (total raw error with the
OT circle, before and after the IT, as the seed's Fig. 8), DIR/pointing_hexpol.png (residuals against
hexpol, Fig. 11) and DIR/pointing_vectors.png (residual vector map over the sky)."""
import sys, os
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

d = sys.argv[1]
a = np.genfromtxt(os.path.join(d, "pointing_samples.csv"), delimiter=",", names=True)
fit = dict(l.split() for l in open(os.path.join(d, "pointing_fit.txt")) if l.strip())
A = float(fit["ot_amplitude_arcmin"]); phi = np.radians(float(fit["ot_phase_deg"]))
caz = float(fit["c_az_arcmin"]); cel = float(fit["c_el_arcmin"])
az = np.radians(a["az_deg"]); obspol = np.radians(a["az_deg"] + a["hexpol_deg"])
raw = np.hypot(a["raw_xi_arcmin"], a["raw_eta_arcmin"])
# "After the IT": the raw error the IT leaves, each image predicted without itself (cross-validated):
# the OT signature plus the cross-validation error.
sx = A * np.cos(obspol + phi); se = A * np.cos(obspol + phi + np.pi / 2)
after = np.hypot(sx + a["cv_xi_arcmin"], se + a["cv_eta_arcmin"])
t = np.linspace(0, 2 * np.pi, 361)
fig, ax = plt.subplots(1, 2, subplot_kw={"projection": "polar"}, figsize=(11, 5.5))
for axis, r, title in ((ax[0], raw, "without IT"), (ax[1], after, "with IT (cross-validated)")):
    axis.set_theta_zero_location("N"); axis.set_theta_direction(-1)
    axis.plot(t, np.full_like(t, A), "k-", lw=1, label="OT signature %.2f'" % A)
    axis.scatter(obspol, r, s=9, c="C3")
    # Around the OT circle when there is one; from 0 when the errors are small (a verification run).
    hi = max(r.max(), A)
    axis.set_rlim(max(0.0, min(r.min(), A) - 1.5), hi + max(0.5 if A > 1 else 0.0, 0.15 * hi))
    axis.set_title("total raw error (arcmin), %s\nangle = Az + hexpol" % title, fontsize=10)
    axis.legend(loc="lower right", fontsize=8)
fig.tight_layout(); fig.savefig(os.path.join(d, "pointing_polar.png"), dpi=110); plt.close(fig)

fig, ax = plt.subplots(1, 2, figsize=(10, 4))
hp = a["hexpol_deg"]
ax[0].scatter(hp, a["res_eta_arcmin"], s=8); ax[0].set_xlabel("hexpol (deg)"); ax[0].set_ylabel("dEl residual (arcmin)")
ax[1].scatter(hp, a["res_xi_arcmin"], s=8, c="C1"); ax[1].set_xlabel("hexpol (deg)"); ax[1].set_ylabel("dAz cos El residual (arcmin)")
for x in ax: x.grid(alpha=0.3)
fig.suptitle("eq. (3) residuals against hexpol (seed Fig. 11)"); fig.tight_layout()
fig.savefig(os.path.join(d, "pointing_hexpol.png"), dpi=110); plt.close(fig)

fig, ax = plt.subplots(figsize=(6.5, 6.5))
zen = 90 - a["el_deg"]; x = zen * np.sin(az); y = zen * np.cos(az)
m = np.abs(hp) < 0.01
# Residual vectors in the local (East, North) frame of each image: xi along Az, eta along El (toward zenith).
ex = a["res_xi_arcmin"] * np.cos(az) - a["res_eta_arcmin"] * np.sin(az)
ny = -a["res_xi_arcmin"] * np.sin(az) - a["res_eta_arcmin"] * np.cos(az)
q = ax.quiver(x[m], y[m], ex[m], ny[m], angles="xy", scale_units="xy", scale=0.5, width=0.004)
ax.quiverkey(q, 0.85, 1.02, 1.0, "1 arcmin", labelpos="E")
for r in (30, 60): ax.add_patch(plt.Circle((0, 0), r, fill=False, ls=":", color="grey"))
ax.set_aspect("equal"); ax.set_xlim(-65, 65); ax.set_ylim(-65, 65)
ax.set_xlabel("E  (zenith distance, deg)"); ax.set_ylabel("N  (zenith distance, deg)")
ax.set_title("eq. (3) residuals at hexpol 0 (arrow: 1 arcmin = 2 deg)")
fig.tight_layout(); fig.savefig(os.path.join(d, "pointing_vectors.png"), dpi=110); plt.close(fig)
print("wrote", ", ".join(os.path.join(d, f) for f in ("pointing_polar.png", "pointing_hexpol.png", "pointing_vectors.png")))
