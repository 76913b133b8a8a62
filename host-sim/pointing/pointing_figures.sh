#!/usr/bin/env bash
# The figures of docs/pointing.md, "Model, IT and what is written": run A (host-sim/errors/run_a.errors)
# at 30, 60, 100 and 150 stars, each fitted; the CV rms figures against the number of stars and the
# residual vectors before (eq. (3), the OT signature off) and after (the cross-validated error of the
# written set) at 100 stars, as PNGs.
# usage: host-sim/pointing/pointing_figures.sh [--build DIR] [--out DIR (default docs/img)]
set -euo pipefail
build=build; out=docs/img
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=${2:?}; shift 2 ;;
    --out) out=${2:?}; shift 2 ;;
    *) echo "pointing_figures: unknown option $1" >&2; exit 2 ;;
  esac
done
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
echo "stars,it_cv_rms_arcmin,model_cv_rms_arcmin,combined_cv_rms_arcmin,cv_rms_arcmin,noise_estimate_arcmin" >"$tmp/cv.csv"
for n in 30 60 100 150; do
  "$build/hexsim" pointing-run --stars $n --seed 11 --plant-seed 3 --errors host-sim/errors/run_a.errors --out "$tmp/run$n.csv" >/dev/null
  rep=(); [ $n = 100 ] && rep=(--report "$tmp/report")
  "$build/hextool" pointing fit "$tmp/run$n.csv" "${rep[@]}" >"$tmp/fit$n.txt"
  awk -v n=$n '{ v[$1] = $2 } END { print n "," v["it_cv_rms_arcmin"] "," v["model_cv_rms_arcmin"] "," v["combined_cv_rms_arcmin"] "," v["cv_rms_arcmin"] "," v["noise_estimate_arcmin"] }' "$tmp/fit$n.txt" >>"$tmp/cv.csv"
done
cat "$tmp/cv.csv"
/usr/bin/python3 host-sim/pointing/plot_pointing_figures.py "$tmp/cv.csv" "$tmp/report" "$out"
