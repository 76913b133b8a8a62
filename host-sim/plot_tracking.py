#!/usr/bin/python3
"""Tracking error over time from a hexsim telemetry CSV (10 Hz records).

usage: /usr/bin/python3 host-sim/plot_tracking.py TELEMETRY.csv OUT.png [TITLE]
Plots the on-sky tracking error (arcsec, commanded for the tick against the actual position from the
main encoders), the skypol error (arcsec) in the tracking modes, and the time to limit (s).
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    src, out = sys.argv[1], sys.argv[2]
    title = sys.argv[3] if len(sys.argv) > 3 else src
    t, err, skyp, ttl, mode = [], [], [], [], []
    with open(src) as f:
        for row in csv.DictReader(f):
            t.append(float(row["t_s"]))
            mode.append(row["mode"])
            err.append(float(row["tracking_error_as"]))
            d = float(row["cmd_skypol_deg"]) - float(row["act_skypol_deg"])
            d = (d + 180.0) % 360.0 - 180.0
            skyp.append(abs(d) * 3600.0 if row["mode"] in ("track", "protrack") else float("nan"))
            ttl.append(float(row["time_to_limit_s"]))
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    trk = [e if m in ("track", "protrack") else float("nan") for e, m in zip(err, mode)]
    ax[0].plot(t, err, lw=0.5, color="0.7", label="all modes")
    ax[0].plot(t, trk, lw=0.7, color="C0", label="track / protrack")
    ax[0].set_yscale("log")
    ax[0].set_ylabel("sky error (arcsec)")
    ax[0].axhline(0.1, color="C3", ls="--", lw=0.8, label="0.1 arcsec")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, skyp, lw=0.7, color="C1")
    ax[1].set_ylabel("|skypol error| (arcsec)")
    ax[2].plot(t, [v if v >= 0 else float("nan") for v in ttl], color="C2")
    ax[2].set_ylabel("time to limit (s)")
    ax[2].set_xlabel("simulated time (s)")
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
