#!/usr/bin/env bash
# The pointing verification loop (docs/pointing.md, seed section 4.2): a simulated pointing run ->
# hextool pointing fit -> the correction set loaded into the simulated ACU -> a second run on the same
# mount with the set on -> its fit. Prints both runs' figures as `run1 NAME VALUE UNIT` and
# `run2 NAME VALUE UNIT` lines.
#
# usage: host-sim/pointing/pointing_loop.sh [--build DIR] [--out DIR] [--report] [--fit-opts "OPTS"] [pointing-run OPTIONS...]
#   --build DIR      where hexsim and hextool are (default build)
#   --out DIR        where run1.csv, set.txt, run2.csv, fit1.txt, fit2.txt go (default: a fresh temp dir, kept)
#   --report         also write report1/ and report2/ PNGs (`hextool pointing fit --report`)
#   --fit-opts OPTS  extra options for the first fit (e.g. "--pre-model none")
#   other options go to both `hexsim pointing-run`s (--stars N, --hexpol LIST, --errors FILE, --plant-seed P);
#   the noise seeds are 1 and 2 (a --seed among the options replaces both).
# Exit status: 0, or that of the first step that failed (its output is shown).
set -euo pipefail
build=build
out=""
report=0
fit_opts=""
run_opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=${2:?--build needs a directory}; shift 2 ;;
    --out) out=${2:?--out needs a directory}; shift 2 ;;
    --report) report=1; shift ;;
    --fit-opts) fit_opts=${2?--fit-opts needs a value}; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) run_opts+=("$1"); shift ;;
  esac
done
sim="$build/hexsim"; tool="$build/hextool"
for p in "$sim" "$tool"; do [ -x "$p" ] || { echo "pointing_loop: $p is not built (make $p)" >&2; exit 2; }; done
[ -n "$out" ] || out=$(mktemp -d /tmp/pointing_loop.XXXXXX)
mkdir -p "$out"

step() {  # step NAME LOGFILE COMMAND...: run, keep the output, show it and stop on failure
  local name=$1 log=$2 rc=0; shift 2
  "$@" >"$log" 2>&1 || rc=$?
  if [ $rc != 0 ]; then
    echo "pointing_loop: $name failed (exit $rc): $*" >&2
    cat "$log" >&2
    exit $rc
  fi
}
rep1=(); rep2=()
if [ $report = 1 ]; then rep1=(--report "$out/report1"); rep2=(--report "$out/report2"); fi
# shellcheck disable=SC2086  # fit_opts is a word list on purpose
step "run 1" "$out/sim1.txt" "$sim" pointing-run --seed 1 "${run_opts[@]}" --out "$out/run1.csv"
step "fit 1" "$out/fit1.txt" "$tool" pointing fit "$out/run1.csv" --out-set "$out/set.txt" "${rep1[@]}" $fit_opts
step "run 2" "$out/sim2.txt" "$sim" pointing-run --seed 2 "${run_opts[@]}" --set "$out/set.txt" --out "$out/run2.csv"
step "fit 2" "$out/fit2.txt" "$tool" pointing fit "$out/run2.csv" "${rep2[@]}"
echo "out $out dir"
sed 's/^/run1 /' "$out/sim1.txt" | grep -E '^run1 (rejected|sim_time|wall_time) '
grep -vE '^(wrote|model_term_)' "$out/fit1.txt" | sed 's/^/run1 /'
sed 's/^/run2 /' "$out/sim2.txt" | grep -E '^run2 (rejected|sim_time|wall_time) '
grep -E '^(images|raw_rms_arcmin|ot_amplitude_arcmin|ot_phase_deg|c_az_arcmin|c_el_arcmin|residual_rms_arcmin) ' "$out/fit2.txt" | sed 's/^/run2 /'
