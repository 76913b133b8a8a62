#!/usr/bin/python3
"""Sky error and jack torque against mean wind speed, from scripts/plant_sweep.sh's summaries.

usage: /usr/bin/python3 host-sim/plot_wind.py DIR OUT.png SPEED...
Reads DIR/wind_SPEED.txt (hexsim run summaries of track30 on the realistic plant) and plots, per mean
wind: the sky error while tracking (true pose against the target, rms and max), the part the main
encoders cannot see (rms), and the peak motor torque against the drive's limit.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def track_rows(path):
    """The track phase's row of the summary and of the plant table (lists of fields)."""
    main, plant, in_plant = None, None, False
    with open(path) as f:
        for line in f:
            if line.startswith("plant ("):
                in_plant = True
            if line.startswith("track "):
                # the phase name has spaces: the numbers are the fields after 'skypol DEG'
                fields = line.split()
                k = fields.index("skypol") + 2
                if in_plant:
                    plant = fields[k:]
                else:
                    main = fields[k:]
    return main, plant


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    src, out, speeds = sys.argv[1], sys.argv[2], [float(s) for s in sys.argv[3:]]
    trk_rms, trk_max, unseen, torque, torque_trk, limit, stowed = [], [], [], [], [], [], []
    for s in sys.argv[3:]:
        m, p = track_rows(f"{src}/wind_{s}.txt")
        # summary: dur vmax ferr_max ferr_rms sky_max sky_rms limits faults trk_rms trk_max skyp result
        trk_rms.append(float(m[8]) if m[8] != "-" else float("nan"))
        trk_max.append(float(m[9]) if m[9] != "-" else float("nan"))
        stowed.append("stow" in " ".join(m[11:]) or "refused" in " ".join(m[11:]))
        # plant: wind_mean wind_max ferr_rms ferr_max seen_rms seen_max unsn_rms unsn_max uLen_rms uLen_max
        #        tq_trk tq_max tq_limit sat
        unseen.append(float(p[6]) if p[6] != "-" else float("nan"))
        torque_trk.append(float(p[10]) if p[10] != "-" else float("nan"))
        torque.append(float(p[11]))
        limit.append(float(p[12]))
    # Steady wind (scripts/plant_sweep.sh: turbulence intensity 0, the station never reads > 30 m/s).
    st_v, st_rms, st_tq = [], [], []
    for v in ("20", "30"):
        try:
            m, p = track_rows(f"{src}/steady_{v}.txt")
        except OSError:
            continue
        st_v.append(float(v))
        st_rms.append(float(m[8]))
        st_tq.append(float(p[10]))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    a1.plot(speeds, trk_rms, "o-", label="sky error rms (true pose vs target)")
    a1.plot(speeds, trk_max, "s--", label="sky error max")
    a1.plot(speeds, unseen, "^-", label="unseen by the encoders, rms")
    if st_v:
        a1.plot(st_v, st_rms, "D", mfc="none", color="k", label="sky error rms, steady wind (no gusts)")
    for v, r in zip(speeds, trk_rms):
        if r != r:  # no tracking: the supervisor stowed on a gust above 30 m/s
            a1.annotate("wind stow,\nno tracking", (v, 1.0), ha="center", fontsize=8)
    a1.axhline(1.0, color="grey", lw=0.8, ls=":")
    a1.set_yscale("log")
    a1.set_ylabel("arcsec")
    a1.set_title("track30 on host-sim/plants/amiba.plant")
    a1.legend(fontsize=8)
    a1.grid(True, which="both", alpha=0.3)
    a2.plot(speeds, torque_trk, "^-", label="peak motor torque while tracking (any jack)")
    a2.plot(speeds, torque, "o-", label="peak motor torque, whole phase (slew from stow)")
    if st_v:
        a2.plot(st_v, st_tq, "D", mfc="none", color="k", label="peak torque while tracking, steady wind")
    a2.plot(speeds, limit, "k--", label="drive torque limit")
    a2.set_xlabel("mean wind speed (m/s), gusts von Karman, I = 0.15")
    a2.set_ylabel("Nm")
    a2.legend(fontsize=8)
    a2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
