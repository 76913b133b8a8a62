#!/usr/bin/python3
"""The p99 ratios of several `make rt-compare` runs side by side: the loop's runs and the control runs
(RT_CONTROL=1, cyclictest against cyclictest), one column of points per run, in the order given.

usage: /usr/bin/python3 host-sim/plot_rt_runs.py OUT.png SUMMARY.txt [SUMMARY.txt ...]
Each SUMMARY is a run's build/perf/rt_compare/summary.txt: its first line (a control run says
"control run"), its pair lines ("K LOAD CPUS | ... | ... | RATIO MISSED") and the time taken from the
file's name when it ends in _HHMM.txt (e.g. summary_1252.txt: 12:52), else the run's number. The goal's lines
(every pair <= 1.2, median <= 1.0) are drawn; a run's median is a bar; a run with a missed deadline is
marked.
"""
import os
import re
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PAIR = re.compile(r"^\d+\s.*\|\s*([0-9.]+|inf)\s+(\d+)\s*$")


def read_run(path):
    """(is a control run, [ratios], missed deadlines) of one summary; exits naming the file if it has no pair."""
    control, ratios, missed = False, [], 0
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if n == 1:
                if not line.startswith("rt-compare:"):
                    sys.exit("plot_rt_runs: %s:1: not an rt-compare summary" % path)
                control = "control run" in line
            m = PAIR.match(line)
            if m:
                ratios.append(float(m.group(1)))
                missed += int(m.group(2))
    if not ratios:
        sys.exit("plot_rt_runs: %s: no pair lines" % path)
    return control, ratios, missed


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, paths = sys.argv[1], sys.argv[2:]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    names, seen = [], set()
    for i, p in enumerate(paths):
        control, ratios, missed = read_run(p)
        m = re.search(r"_(\d\d)(\d\d)\.txt$", os.path.basename(p))
        names.append("%s:%s" % m.groups() if m else str(i + 1))
        colour = "tab:blue" if control else "tab:red"
        label = "cyclictest against cyclictest (RT_CONTROL=1)" if control else "the loop against cyclictest"
        ax.scatter([i] * len(ratios), ratios, color=colour, s=18, alpha=0.8, label=None if label in seen else label)
        seen.add(label)
        ax.hlines(statistics.median(ratios), i - 0.3, i + 0.3, color=colour, lw=2)
        if missed:
            ax.annotate("%d missed" % missed, (i, max(ratios)), textcoords="offset points", xytext=(0, 6),
                        ha="center", fontsize=7)
    ax.axhline(1.2, color="grey", ls="--", lw=0.8)
    ax.axhline(1.0, color="grey", ls=":", lw=0.8)
    ax.set_xticks(range(len(paths)))
    ax.set_xticklabels(names, fontsize=8)
    ax.set_xlabel("run (bar: the run's median; -- every pair's bound 1.2, : the median's bound 1.0)")
    ax.set_ylabel("p99 ratio of a pair (A over cyclictest)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
