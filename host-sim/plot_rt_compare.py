#!/usr/bin/python3
"""Wake-up latency of the 5 ms loop against cyclictest, from scripts/perf_rt_compare.sh's histograms.

usage: /usr/bin/python3 host-sim/plot_rt_compare.py DIR OUT.png [LABEL]
LABEL names the pairK_hexacu.hist side (rt-compare's RT_CONTROL=1 puts a second cyclictest there).
Reads DIR/pairK_hexacu.hist (hexsim rt-check --histogram) and DIR/pairK_cyclic.hist (cyclictest -h),
both "US COUNT" lines in 1 us bins, and DIR/summary.txt (the pairs' table), and plots for every pair
the fraction of wake-ups later than a latency (log-log: the tail is what matters), the loop in one
colour and cyclictest in another, with the pooled histograms beside it.
"""
import glob
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_hist(path):
    """(latencies us, counts, overflow count) of one histogram file."""
    lat, cnt, over = [], [], 0
    with open(path) as f:
        for line in f:
            m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
            if m:
                c = int(m.group(2))
                if c:
                    lat.append(int(m.group(1)))
                    cnt.append(c)
                continue
            m = re.match(r"^(?:overflow|# Histogram Overflows:)\s+(\d+)", line)
            if m:
                over += int(m.group(1))
    return lat, cnt, over


def survival(lat, cnt, over):
    """x: upper bin edges (us), y: fraction of samples above x."""
    n = sum(cnt) + over
    xs, ys, above = [], [], n
    for v, c in zip(lat, cnt):
        above -= c
        xs.append(v + 1)
        ys.append(max(above, 0.5) / n)
    return xs, ys


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    d, out = sys.argv[1], sys.argv[2]
    a = sys.argv[3] if len(sys.argv) == 4 else "hexsim rt-check (the loop)"
    pairs = sorted(glob.glob(os.path.join(d, "pair*_hexacu.hist")),
                   key=lambda p: int(re.search(r"pair(\d+)_", p).group(1)))
    if not pairs:
        sys.exit("plot_rt_compare: no pair*_hexacu.hist in %s" % d)
    title = ""
    summary = os.path.join(d, "summary.txt")
    if os.path.exists(summary):
        with open(summary) as f:
            lines = f.read().splitlines()
        title = lines[0].replace("rt-compare: ", "") if lines else ""
        med = [ln for ln in lines if ln.startswith("median ratio")]
        if med:
            title += "\n" + med[0].split(" (")[0]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    pooled = {a: {}, "cyclictest": {}}
    for p in pairs:
        k = re.search(r"pair(\d+)_", p).group(1)
        for label, path, colour in ((a, p, "tab:red"),
                                    ("cyclictest", p.replace("_hexacu.hist", "_cyclic.hist"), "tab:blue")):
            if not os.path.exists(path):
                continue
            lat, cnt, over = read_hist(path)
            if not lat:
                continue
            xs, ys = survival(lat, cnt, over)
            ax1.step(xs, ys, where="post", color=colour, alpha=0.7, lw=1,
                     label=label if k == "1" else None)
            for v, c in zip(lat, cnt):
                pooled[label][v] = pooled[label].get(v, 0) + c
    for label, colour in ((a, "tab:red"), ("cyclictest", "tab:blue")):
        h = pooled[label]
        if h:
            vs = sorted(h)
            ax2.step([v + 1 for v in vs], [h[v] for v in vs], where="post", color=colour, label=label, lw=1)
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wake-up latency (us)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    ax1.axhline(0.01, color="grey", lw=0.8, ls="--")
    ax1.axhline(0.001, color="grey", lw=0.8, ls=":")
    ax1.set_ylabel("fraction of wake-ups later (each pair; -- p99, : p99.9)")
    ax2.set_ylabel("wake-ups per 1 us bin (all pairs)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
