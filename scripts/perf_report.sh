#!/usr/bin/env bash
# The one table of issue 10 (the end of `make bench`, or `make perf-report`): the Google Benchmark
# medians of the pieces (from BENCH_JSON, written by the benchmark run before), the full tick over HOURS
# simulated hours of the default scenario and track30 (scripts/perf_ticks.sh: one run's wall time,
# each tick's minimum over TICKS_REPEAT (default 3) identical runs, instructions per tick under
# callgrind) and hexsim's speed-up over real time (RUNS runs each of the CANopen and the direct path).
# Usage: scripts/perf_report.sh BUILD_DIR HOURS BENCH_JSON
set -euo pipefail
build=${1:-build}
hours=${2:-1}
json=${3:-build/perf/bench.json}
runs=${RUNS:-3}
repeat=${TICKS_REPEAT:-3}  # perf_ticks.sh replays each scenario as many times
cd "$(dirname "$0")/.."
mkdir -p build/perf
ticks_out=build/perf/ticks-report.txt
bash scripts/perf_ticks.sh "$build" "$hours" > "$ticks_out"

row() { printf '| %s | %s | %s |\n' "$1" "$2" "$3"; }
echo
echo "perf-report: $(date -u +%FT%TZ), $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| measure | value | command |"
echo "| --- | --- | --- |"
if [ -s "$json" ]; then
  # Google Benchmark's JSON: the median aggregate where there is one, else the single run.
  /usr/bin/python3 - "$json" <<'PY'
import json, sys
rows, seen = [], {}
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    name = b.get("run_name", b["name"]).replace("/manual_time", "")
    if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
        continue
    if name not in seen:
        rows.append(name)
    if name not in seen or b.get("aggregate_name") == "median":
        seen[name] = "%.3g %s" % (b["real_time"], b["time_unit"])
for n in rows:
    print("| %s (Google Benchmark) | %s | build/bench/benchmarks --benchmark_filter='^%s$' |" % (n, seen[n], n))
PY
else
  row "Google Benchmark" "no results in $json" "make bench"
fi
scenario=""
while IFS= read -r line; do
  case "$line" in
    "ticks: scenario "*) scenario=$(echo "$line" | awk '{ print $3 }' | sed 's|.*/||; s|[.]scn,*$||; s|,$||') ;;
    "full tick execution time (us):"*)
      row "full tick, $scenario, one run ($hours h simulated)" \
        "$(echo "$line" | awk '{ printf "p50 %s p99 %s p99.9 %s max %s us", $7, $9, $11, $13 }')" \
        "hexsim ticks --hours $hours" ;;
    "  per-tick minimum over the runs"*)
      row "full tick, $scenario, each tick's minimum over $repeat identical runs" \
        "$(echo "$line" | awk '{ printf "p50 %s p99 %s p99.9 %s max %s us", $8, $10, $12, $14 }')" \
        "hexsim ticks --hours $hours --repeat $repeat" ;;
    "callgrind: "*)
      row "instructions per tick, $scenario" "$(echo "$line" | awk '{ print $(NF-2) }')" \
        "valgrind --tool=callgrind --toggle-collect='fw::Controller::runTick*' hexsim ticks" ;;
  esac
done < "$ticks_out"
for path in "" --direct; do
  speeds=$(for _ in $(seq "$runs"); do
             "$build/hexsim" run $path --telemetry build/perf/telemetry.csv 2>/dev/null | grep -o '[0-9]*x real' | cut -dx -f1
           done | sort -n | tr '\n' ' ')
  row "hexsim run ${path:-(CANopen, make sim)}: speed-up over real time, $runs runs" "${speeds% }x" "build/hexsim run${path:+ $path}"
done
echo
echo "(ticks-report details in $ticks_out)"
