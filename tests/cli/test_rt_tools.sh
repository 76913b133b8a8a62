#!/usr/bin/env bash
# The real-time measurement tools on fakes (no timing, under 2 s):
# - scripts/perf_rt_compare.sh (make rt-compare) with a fake hexsim and a fake cyclictest that write
#   known histograms: each pair's two halves swap the CPUs (odd pairs start with the loop on the last
#   CPU), the pair's quantiles come from both halves' histograms summed (not from one half), the
#   maxima and missed deadlines of both halves are kept, RT_CYCLIC_OFFSET_US reaches cyclictest as
#   --secaligned, RT_CONTROL=1 puts a second cyclictest in the loop's place, bad values exit 2;
# - host-sim/plot_rt_runs.py draws those runs' summaries side by side and names a summary without pairs;
# - scripts/perf_rt_trace.py (make rt-trace) on a synthetic `perf script` trace: the wake-ups whose
#   deadline meets the kernel's tick on their CPU are told from the others, with the phases.
# Arg: build dir (unused: the tools are scripts).
set -u
source "$(dirname "$0")/lib.bash"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/build" "$tmp/bin"
# --- the fakes ---------------------------------------------------------------------------------------
# hexsim rt-check S --rt-priority P --rt-cpu C --histogram F: on CPU 1, 980 wake-ups at 30 us and 20 at
# 90 us (p99 alone 91 us); on CPU 0, 1000 at 30 us; max 90 / 31 us, missed 2 / 1.
cat >"$tmp/build/hexsim" <<'EOF'
#!/usr/bin/env bash
cpu=""; hist=""
while [ $# -gt 0 ]; do case $1 in --rt-cpu) cpu=$2; shift ;; --histogram) hist=$2; shift ;; esac; shift; done
echo "hexsim $cpu" >>"$FAKE_LOG"
if [ "$cpu" = 1 ]; then printf '30 980\n90 20\noverflow 0\n' >"$hist"; max=90.0; missed=2
else printf '30 1000\noverflow 0\n' >"$hist"; max=31.0; missed=1; fi
echo "rt-check: 5.0 s, 1000 cycles of 5000 us: wake-up latency (us) p50 30.0 p99 31.0 p99.9 91.0 max $max mean 30.1; missed deadlines $missed (late wake-ups 0, cycles ending after the next deadline 0); max cycle 10.0 us"
EOF
# cyclictest ... -a C ... [--secaligned=N]: 1000 wake-ups at 40 us on either CPU (p99 41 us), its -h format.
cat >"$tmp/bin/cyclictest" <<'EOF'
#!/usr/bin/env bash
echo "cyclictest $* > $(basename "$(readlink /proc/$$/fd/1)")" >>"$FAKE_LOG"
printf '# Histogram\n000040 001000\n# Total: 000001000\n# Min Latencies: 00040\n# Avg Latencies: 00040\n# Max Latencies: 00052\n# Histogram Overflows: 00000\n'
EOF
chmod +x "$tmp/build/hexsim" "$tmp/bin/cyclictest"
compare() { env PATH="$tmp/bin:$PATH" FAKE_LOG="$tmp/log" RT_OUT="$tmp/out" "$@"; }
: >"$tmp/log"
compare bash scripts/perf_rt_compare.sh "$tmp/build" 4 2 >"$tmp/cmp.txt" 2>&1; rc=$?
[ "$rc" -eq 0 ] && ok || bad "rt-compare on the fakes exit $rc: $(tail -3 "$tmp/cmp.txt")"
ncpu=$(nproc)
if [ "$ncpu" -ge 2 ]; then
  last=$((ncpu - 1))
  # pair 1: loop on the last CPU then CPU 0, cyclictest the other way round; pair 2 the opposite
  loop=$(awk '$1 == "hexsim" { printf "%s ", $2 }' "$tmp/log")
  cyc=$(awk '$1 == "cyclictest" { for (i = 2; i <= NF; i++) if ($i == "-a") printf "%s ", $(i + 1) }' "$tmp/log")
  [ "$loop" = "$last 0 0 $last " ] && [ "$cyc" = "0 $last $last 0 " ] && ok ||
    bad "CPUs of the four halves: loop '$loop' (wanted '$last 0 0 $last '), cyclictest '$cyc' (wanted '0 $last $last 0 ')"
  line=$(grep -E '^1 ' "$tmp/cmp.txt")
  # the halves summed: 1980 at 30 us and 20 at 90 us -> p99 31; cyclictest 2000 at 40 -> 41; ratio 0.76
  read -r _ _ cpus h50 h99 _ hmax c50 c99 _ cmax ratio missed < <(tr '|' ' ' <<<"$line")
  echo "rt-compare on the fakes, pair 1: $line"
  [ "$cpus" = "$last/0,swap" ] && ok || bad "pair 1's CPUs '$cpus', wanted '$last/0,swap'"
  [ "$h50" = 31 ] && [ "$h99" = 31 ] && [ "$c50" = 41 ] && [ "$c99" = 41 ] && ok ||
    bad "pair 1's quantiles not from both halves: loop p50 $h50 p99 $h99 (wanted 31 31), cyclictest $c50 $c99 (41 41)"
  [ "$ratio" = 0.76 ] && ok || bad "pair 1's ratio $ratio, wanted 0.76"
  [ "$hmax" = 90.0 ] && [ "$cmax" = 52 ] && [ "$missed" = 3 ] && ok ||
    bad "pair 1's maxima $hmax / $cmax (wanted 90.0 / 52) or missed $missed (wanted 2 + 1)"
  grep -qE '^2 +[0-9.,]+ +0/'"$last"',swap ' "$tmp/cmp.txt" && ok || bad "pair 2 does not start with the loop on CPU 0: $(grep -E '^2 ' "$tmp/cmp.txt")"
  grep -q '^median ratio at p99: 0.76 ' "$tmp/cmp.txt" && ok || bad "median line: $(grep median "$tmp/cmp.txt")"
  [ -s "$tmp/out/half1a_hexacu.hist" ] && [ -s "$tmp/out/half1b_cyclic.hist" ] && [ -s "$tmp/out/pair2_hexacu.hist" ] && ok ||
    bad "the halves' and pairs' histograms are not all kept in RT_OUT: $(ls "$tmp/out" | tr '\n' ' ')"
else
  echo "note: one CPU: the halves cannot swap CPUs; only the run and the options are checked"
fi
grep -q -- '--secaligned' "$tmp/log" && bad "cyclictest got --secaligned without RT_CYCLIC_OFFSET_US" || ok
: >"$tmp/log"
compare env RT_CYCLIC_OFFSET_US=1500 bash scripts/perf_rt_compare.sh "$tmp/build" 2 1 >/dev/null 2>&1
[ "$(grep -c -- '--secaligned=1500' "$tmp/log")" -eq 2 ] && ok || bad "RT_CYCLIC_OFFSET_US=1500 did not reach both halves' cyclictest: $(grep cyclictest "$tmp/log")"
# RT_CONTROL=1: a second cyclictest on the loop's CPUs, hexsim not run (not even built), ratio 41 / 41
: >"$tmp/log"
mkdir -p "$tmp/nobuild"
compare env RT_CONTROL=1 bash scripts/perf_rt_compare.sh "$tmp/nobuild" 2 1 >"$tmp/ctl.txt" 2>&1; rc=$?
[ "$rc" -eq 0 ] && ok || bad "rt-compare RT_CONTROL=1 exit $rc: $(tail -3 "$tmp/ctl.txt")"
[ "$(grep -c '^cyclictest' "$tmp/log")" -eq 4 ] && ! grep -q '^hexsim' "$tmp/log" && ok ||
  bad "RT_CONTROL=1 did not run two cyclictests a half and no hexsim: $(tr '\n' ';' <"$tmp/log")"
if [ "$ncpu" -ge 2 ]; then  # A where the loop would be: the last CPU, then CPU 0 (B the other way round)
  cpus=$(awk '$1 == "cyclictest" { for (i = 2; i <= NF; i++) if ($i == "-a") printf "%s:%s ", $NF, $(i + 1) }' "$tmp/log" | tr ' ' '\n' | sort | tr '\n' ' ')
  [ "$cpus" = "half1a_cyclic.hist:0 half1a_hexacu.hist:$last half1b_cyclic.hist:$last half1b_hexacu.hist:0 " ] && ok ||
    bad "RT_CONTROL=1: the two cyclictests' CPUs: $cpus"
fi
grep -qE '^1 .*\| +41 +41 .*52 +\| +41 +41 .*\| 1.00 +0$' "$tmp/ctl.txt" && grep -q 'control run' "$tmp/ctl.txt" && ok ||
  bad "RT_CONTROL=1 pair line or header: $(grep -E '^(1 |rt-compare:)' "$tmp/ctl.txt")"
cp "$tmp/out/summary.txt" "$tmp/summary_1300.txt"  # the control run's
# host-sim/plot_rt_runs.py: the loop's run and the control run side by side; a file without pairs named
compare bash scripts/perf_rt_compare.sh "$tmp/build" 2 1 >/dev/null 2>&1
cp "$tmp/out/summary.txt" "$tmp/summary_1301.txt"
/usr/bin/python3 host-sim/plot_rt_runs.py "$tmp/runs.png" "$tmp/summary_1300.txt" "$tmp/summary_1301.txt" 2>"$tmp/plot.err" &&
  [ "$(head -c 4 "$tmp/runs.png" | od -An -c | tr -d ' ')" = "211PNG" ] && ok || bad "plot_rt_runs.py on two summaries: $(cat "$tmp/plot.err")"
head -1 "$tmp/summary_1301.txt" >"$tmp/empty.txt"
/usr/bin/python3 host-sim/plot_rt_runs.py "$tmp/no.png" "$tmp/empty.txt" 2>"$tmp/plot.err"
[ $? -ne 0 ] && grep -q "empty.txt: no pair lines" "$tmp/plot.err" && [ ! -e "$tmp/no.png" ] && ok ||
  bad "plot_rt_runs.py on a summary without pairs: $(cat "$tmp/plot.err")"
expect_bad_input "rt-compare RT_CONTROL=2" "'2'" compare env RT_CONTROL=2 bash scripts/perf_rt_compare.sh "$tmp/build" 2 1
expect_bad_input "rt-compare RT_CYCLIC_OFFSET_US=5000" "'5000'" compare env RT_CYCLIC_OFFSET_US=5000 bash scripts/perf_rt_compare.sh "$tmp/build" 2 1
expect_bad_input "rt-compare SECONDS 1" "'1'" compare bash scripts/perf_rt_compare.sh "$tmp/build" 1 1

# --- perf_rt_trace.py on a synthetic trace -----------------------------------------------------------
# hexsim (tid 100, CPU 1): 20 deadlines at k x 5 ms + 0.5 ms, 20 us late; cyclictest (tid 200, CPU 0):
# 20 deadlines at k x 5 ms, 40 us late when on a tick (every 20 ms), 20 us otherwise (+1 us to the
# wake-up, +5 us to the switch: 46 and 26 us in all); ticks on both
# CPUs at every 4 ms, 20 us late.
/usr/bin/python3 - >"$tmp/trace.txt" <<'EOF'
ev = []
def add(ts_ns, comm, tid, cpu, kind, rest):
    ev.append((ts_ns, "%16s %6d [%03d] %.6f: %s: %s" % (comm, tid, cpu, ts_ns / 1e9, kind, rest)))
base = 1_000_000_000
for cpu in (0, 1):
    for t in range(base, base + 110_000_000, 4_000_000):
        add(t + 20_000, "swapper/%d" % cpu, 0, cpu, "timer:hrtimer_expire_entry", "hrtimer=0xt%d function=tick_nohz_handler now=%d" % (cpu, t + 20_000))
for comm, tid, cpu, phase in (("hexsim", 100, 1, 500_000), ("cyclictest", 200, 0, 0)):
    for k in range(1, 21):
        d = base + k * 5_000_000 + phase
        late = 40_000 if phase == 0 and (d - base) % 4_000_000 == 0 and (d - base) % 20_000_000 == 0 else 20_000
        addr = "0x%x%02d" % (tid, k)
        add(d - 5_000_000 + 30_000, comm, tid, cpu, "timer:hrtimer_start", "hrtimer=%s function=hrtimer_wakeup expires=%d softexpires=%d mode=ABS" % (addr, d, d))
        add(d + late, "swapper/%d" % cpu, 0, cpu, "timer:hrtimer_expire_entry", "hrtimer=%s function=hrtimer_wakeup now=%d" % (addr, d + late))
        add(d + late + 1_000, "swapper/%d" % cpu, 0, cpu, "sched:sched_wakeup", "comm=%s pid=%d prio=19 target_cpu=%03d" % (comm, tid, cpu))
        add(d + late + 6_000, "swapper/%d" % cpu, 0, cpu, "sched:sched_switch", "prev_comm=swapper/%d prev_pid=0 prev_prio=120 prev_state=R ==> next_comm=%s next_pid=%d next_prio=19" % (cpu, comm, tid))
for _, line in sorted(ev):
    print(line)
EOF
/usr/bin/python3 scripts/perf_rt_trace.py hexsim cyclictest <"$tmp/trace.txt" >"$tmp/tr.out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && ok || bad "perf_rt_trace.py exit $rc: $(tail -3 "$tmp/tr.out")"
grep -E "deadline|millisecond" "$tmp/tr.out"
# hexsim: none of its 20 deadlines near a tick; cyclictest: 5 of 20 (20, 40, ..., 100 ms), 46 us each
awk '/^hexsim/ { s = "h" } /^cyclictest/ { s = "c" } /within 50 us of a tick/ { n[s] = $8 } /clear of the tick/ { m[s] = $6 }
  END { exit !(n["h"] == 0 && m["h"] == 20 && n["c"] == 5 && m["c"] == 15) }' "$tmp/tr.out" && ok ||
  bad "the deadlines near a tick are not told apart (wanted hexsim 0 + 20, cyclictest 5 + 15): $(grep deadline "$tmp/tr.out")"
grep -A1000 '^cyclictest' "$tmp/tr.out" | grep -q 'within 50 us of a tick     5 wake-ups, sum p50   46.0' && ok ||
  bad "cyclictest's wake-ups on a tick are not the late ones (wanted sum p50 46.0): $(grep -A1000 '^cyclictest' "$tmp/tr.out" | grep 'of a tick')"
grep -q 'deadlines at 500 us 20; the tick.s expiries at 20 us' "$tmp/tr.out" && grep -q 'deadlines at 0 us 20;' "$tmp/tr.out" && ok ||
  bad "the phases within the millisecond: $(grep millisecond "$tmp/tr.out")"
finish rt_tools
