#!/usr/bin/env bash
# The pointing workflow end to end (docs/pointing.md): simulated run -> hextool pointing fit -> the
# set loaded into the simulated ACU -> a second run, with the issue's targets; plus bad input.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim="$build/hexsim"; tool="$build/hextool"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
val() { awk -v k="$1" '$1 == k { print $2 }' "$2"; }
# within NAME FILE LO HI
within() {
  local v; v=$(val "$1" "$2")
  if [ -n "$v" ] && awk -v v="$v" -v lo="$3" -v hi="$4" 'BEGIN { exit !(v >= lo && v <= hi) }'; then ok; else bad "$1 = '$v' not in [$3, $4] ($2)"; fi
}

if "$sim" pointing-run --stars 100 --seed 1 --out "$tmp/run1.csv" >"$tmp/sim1.txt" 2>&1; then ok; else bad "pointing-run: $(cat "$tmp/sim1.txt")"; fi
if "$tool" pointing fit "$tmp/run1.csv" --out-set "$tmp/set.txt" --report "$tmp/rep" >"$tmp/fit1.txt" 2>&1; then ok; else bad "fit: $(cat "$tmp/fit1.txt")"; fi
within residual_rms_arcmin "$tmp/fit1.txt" 0.6 1.4
within it_cv_rms_arcmin "$tmp/fit1.txt" 0 0.1
within ot_amplitude_arcmin "$tmp/fit1.txt" 8.7 9.35    # injected 9' (u-joint errors add collimation)
within ot_phase_deg "$tmp/fit1.txt" -147 -143          # injected: direction 35 deg -> phase -145 deg
within raw_rms_arcmin "$tmp/fit1.txt" 8 11
for p in polar hexpol vectors; do [ -s "$tmp/rep/pointing_$p.png" ] && ok || bad "no pointing_$p.png"; done
grep -q "^begin it" "$tmp/set.txt" && ok || bad "the set has no IT"
# Verification: the set loaded into the ACU (optical mode, OT and IT on), a second run.
if "$sim" pointing-run --stars 100 --seed 2 --set "$tmp/set.txt" --out "$tmp/run2.csv" >"$tmp/sim2.txt" 2>&1; then ok; else bad "second run: $(cat "$tmp/sim2.txt")"; fi
if "$tool" pointing fit "$tmp/run2.csv" >"$tmp/fit2.txt" 2>&1; then ok; else bad "fit 2: $(cat "$tmp/fit2.txt")"; fi
within raw_rms_arcmin "$tmp/fit2.txt" 0 0.1
echo "run 1: $(grep -E '^(raw_rms|residual_rms|it_cv_rms|ot_amplitude|ot_phase)_' "$tmp/fit1.txt" | tr '\n' ' ')"
echo "run 2 (IT loaded): $(grep -E '^(raw_rms|residual_rms)_' "$tmp/fit2.txt" | tr '\n' ' ')"

# Bad input: exit 2, one line naming the problem.
printf '# gamma_deg=0\nutc,star,ra_h,dec_deg,az_deg,el_deg,hexpol_deg,dx_arcsec,dy_arcsec\nt,S,1,2,3,x,0,1,1\n' >"$tmp/bad.csv"
expect_bad_input "bad row" "$tool" pointing fit "$tmp/bad.csv"
"$tool" pointing fit "$tmp/bad.csv" 2>&1 | grep -q "bad.csv:3: el_deg is not a finite number" && ok || bad "row error not named"
expect_bad_input "missing file" "$tool" pointing fit "$tmp/none.csv"
expect_bad_input "bad grid" "$tool" pointing fit "$tmp/run1.csv" --it-grid 7,30,90,5
expect_bad_input "unknown option" "$tool" pointing fit "$tmp/run1.csv" --bogus 1
expect_bad_input "no --out" "$sim" pointing-run --stars 20
expect_bad_input "bad stars" "$sim" pointing-run --stars 5 --out "$tmp/x.csv"
expect_bad_input "bad hexpol" "$sim" pointing-run --hexpol 0,45 --out "$tmp/x.csv"
printf 'ot_tilt_arcmin 9\nbogus 1\n' >"$tmp/bad.errors"
expect_bad_input "bad errors file" "$sim" pointing-run --errors "$tmp/bad.errors" --out "$tmp/x.csv"
expect_exit 0 "default errors file" "$sim" pointing-run --stars 10 --errors host-sim/errors/default.errors --out "$tmp/y.csv"
finish test_pointing
