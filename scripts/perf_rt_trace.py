#!/usr/bin/python3
"""Where a late wake-up comes from: the kernel's own trace of each 5 ms wake-up, split in three parts.

usage: perf script -i perf.data | /usr/bin/python3 scripts/perf_rt_trace.py COMM [COMM...]
The trace (scripts/perf_rt_trace.sh) holds timer:hrtimer_start, timer:hrtimer_expire_entry,
sched:sched_wakeup and sched:sched_switch of every CPU. For each COMM the thread that armed the most
hrtimer_wakeup timers (its absolute-deadline sleeps: the loop thread of hexsim rt-check, cyclictest's
measuring thread) is followed through each sleep:
  timer   the timer interrupt's "now" minus the deadline (CLOCK_MONOTONIC): the interrupt came late;
          nothing in the guest ran instead when the vCPU itself was not running (a virtual machine's
          host), or interrupts were off
  wakeup  from the timer's expiry to sched_wakeup of the thread (the hrtimer handler)
  run     from sched_wakeup to sched_switch onto the thread: another task of the guest ran first
          (a higher or equal SCHED_FIFO priority, or no preemption point yet); named in 'ran before'
Prints the quantiles of each part and the 10 latest wake-ups with what ran on the CPU before them,
then the wake-ups whose deadline fell within 50 us of the kernel's periodic tick on the same CPU (the
tick's hrtimer: tick_nohz_handler or tick_sched_timer) against the others, with the phases of the
deadlines and of the ticks within the millisecond (Linux's tick falls on whole multiples of 1/HZ).
"""
import bisect
import re
import sys
from collections import Counter, defaultdict

TICK_FUNCTIONS = ("function=tick_nohz_handler", "function=tick_sched_timer")  # the kernel's periodic tick
NEAR_TICK_NS = 50_000  # a deadline this close to a tick's expiry on its CPU counts as meeting the tick

LINE = re.compile(r"^\s*(?P<comm>.+?)\s+(?P<tid>\d+)\s+\[(?P<cpu>\d+)\]\s+(?P<ts>[\d.]+):\s+(?P<ev>[\w:]+):\s*(?P<rest>.*)$")


def quant(xs, q):
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def main():
    comms = sys.argv[1:]
    if not comms:
        sys.exit(__doc__)
    events = []
    starts = defaultdict(Counter)  # comm -> tid -> hrtimer_wakeup starts
    ticks = defaultdict(list)      # cpu -> the tick's expiries (monotonic ns, in order)
    for line in sys.stdin:
        m = LINE.match(line)
        if not m:
            continue
        ev = m.group("ev")
        rest = m.group("rest")
        e = (float(m.group("ts")), int(m.group("cpu")), m.group("comm").strip(), int(m.group("tid")), ev, rest)
        events.append(e)
        if ev == "timer:hrtimer_start" and "function=hrtimer_wakeup" in rest:
            starts[e[2]][e[3]] += 1
        if ev == "timer:hrtimer_expire_entry" and any(f in rest for f in TICK_FUNCTIONS):
            t = re.search(r"now=(\d+)", rest)
            if t:
                ticks[e[1]].append(int(t.group(1)))
    for comm in comms:
        if not starts[comm]:
            print("%s: no hrtimer_wakeup timer armed by a thread of that name" % comm)
            continue
        tid = starts[comm].most_common(1)[0][0]
        follow(comm, tid, events, ticks)


def follow(comm, tid, events, ticks):
    pending = {}   # hrtimer address -> deadline (monotonic ns)
    cur = None     # the current sleep: dict
    rows = []
    last_on_cpu = {}  # cpu -> comm of the task switched out last
    for ts, cpu, c, t, ev, rest in events:
        if ev == "sched:sched_switch":
            m = re.search(r"prev_comm=(.*?) prev_pid=(\d+).*next_comm=(.*?) next_pid=(\d+)", rest)
            if not m:
                continue
            if cur and int(m.group(4)) == tid and "wake_ts" in cur:
                cur["run_us"] = (ts - cur["wake_ts"]) * 1e6
                cur["before"] = m.group(1)
                rows.append(cur)
                cur = None
            last_on_cpu[cpu] = m.group(1)
        elif ev == "timer:hrtimer_start" and t == tid and "function=hrtimer_wakeup" in rest:
            m = re.search(r"hrtimer=(\S+).*softexpires=(\d+)", rest)
            if m:
                pending[m.group(1)] = int(m.group(2))
        elif ev == "timer:hrtimer_expire_entry" and "function=hrtimer_wakeup" in rest:
            m = re.search(r"hrtimer=(\S+).*now=(\d+)", rest)
            if m and m.group(1) in pending:
                deadline = pending.pop(m.group(1))
                cur = {"timer_us": (int(m.group(2)) - deadline) / 1e3, "irq_ts": ts, "cpu": cpu,
                       "interrupted": c, "deadline": deadline}
        elif ev == "sched:sched_wakeup" and cur and "irq_ts" in cur and "wake_ts" not in cur:
            m = re.search(r"pid=(\d+)", rest)
            if m and int(m.group(1)) == tid:
                cur["wake_ts"] = ts
                cur["wakeup_us"] = (ts - cur["irq_ts"]) * 1e6
    if not rows:
        print("%s[%d]: no complete wake-up in the trace" % (comm, tid))
        return
    print("%s[%d]: %d wake-ups (us)          p50     p99   p99.9     max" % (comm, tid, len(rows)))
    for k in ("timer_us", "wakeup_us", "run_us"):
        xs = [r[k] for r in rows]
        print("  %-28s %7.1f %7.1f %7.1f %7.1f" % (k[:-3], quant(xs, 0.5), quant(xs, 0.99), quant(xs, 0.999), max(xs)))
    tot = [r["timer_us"] + r["wakeup_us"] + r["run_us"] for r in rows]
    print("  %-28s %7.1f %7.1f %7.1f %7.1f" % ("sum", quant(tot, 0.5), quant(tot, 0.99), quant(tot, 0.999), max(tot)))
    late = sorted(rows, key=lambda r: -(r["timer_us"] + r["wakeup_us"] + r["run_us"]))[:10]
    print("  the 10 latest: timer + wakeup + run (us), CPU, interrupted task, ran before it")
    for r in late:
        print("    %8.1f + %6.1f + %8.1f  CPU %d  %-16s %s" % (r["timer_us"], r["wakeup_us"], r["run_us"], r["cpu"],
                                                          r["interrupted"], r["before"]))
    over = [r for r in rows if r["run_us"] > 20]
    who = Counter(r["before"] for r in over)
    print("  wake-ups that waited > 20 us to run: %d; what ran before them: %s" %
          (len(over), ", ".join("%s %d" % kv for kv in who.most_common(6)) or "-"))
    near_tick(rows, ticks)


def near_tick(rows, ticks):
    """The wake-ups whose deadline met the kernel's tick on their CPU, against the others."""
    near, clear = [], []
    for r in rows:
        tk = ticks.get(r["cpu"], [])
        i = bisect.bisect_left(tk, r["deadline"])
        d = min((abs(tk[j] - r["deadline"]) for j in (i - 1, i) if 0 <= j < len(tk)), default=None)
        (near if d is not None and d < NEAR_TICK_NS else clear).append(r["timer_us"] + r["wakeup_us"] + r["run_us"])
    for label, xs in (("within 50 us of a tick", near), ("clear of the tick", clear)):
        if xs:
            print("  deadline %-22s %5d wake-ups, sum p50 %6.1f p99 %6.1f us" % (label, len(xs), quant(xs, 0.5), quant(xs, 0.99)))
        else:
            print("  deadline %-22s %5d wake-ups" % (label, 0))
    phases = Counter((r["deadline"] % 1_000_000) // 10_000 * 10 for r in rows)
    tick_ph = Counter((t % 1_000_000) // 10_000 * 10 for c in {r["cpu"] for r in rows} for t in ticks.get(c, []))
    fmt = lambda ph: ", ".join("%d us %d" % kv for kv in ph.most_common(3)) or "-"
    print("  within the millisecond (10 us bins): deadlines at %s; the tick's expiries at %s" % (fmt(phases), fmt(tick_ph)))


if __name__ == "__main__":
    main()
