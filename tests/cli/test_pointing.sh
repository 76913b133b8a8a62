#!/usr/bin/env bash
# The pointing workflow end to end (docs/pointing.md): the verification loop (simulated run -> hextool
# pointing fit -> the set loaded into the simulated ACU -> a second run) with the issue's targets, the
# OT fit without u-joint errors, and bad input. Run from the repository root (make test does).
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

# The verification loop (host-sim/pointing/pointing_loop.sh): run 1 -> fit -> set -> run 2 with the set on.
if bash host-sim/pointing/pointing_loop.sh --build "$build" --out "$tmp/loop" --report >"$tmp/loop.txt" 2>&1; then ok; else bad "pointing_loop: $(cat "$tmp/loop.txt")"; fi
grep '^run1 ' "$tmp/loop.txt" | cut -d' ' -f2- >"$tmp/fit1.txt"
grep '^run2 ' "$tmp/loop.txt" | cut -d' ' -f2- >"$tmp/fit2.txt"
within residual_rms_arcmin "$tmp/fit1.txt" 0.6 1.4
within it_cv_rms_arcmin "$tmp/fit1.txt" 0 0.1
within raw_rms_arcmin "$tmp/fit1.txt" 8 11
# The joint OT fit against what a run can recover: the 9' OT tilt plus the fixed axis tilt of the u-joint
# errors (docs/pointing.md, "What the OT fit recovers"), within 3 of its printed sigmas.
within injected_ot_amplitude_arcmin "$tmp/fit1.txt" 9 9
sa=$(val ot_amplitude_sigma_arcmin "$tmp/fit1.txt"); sp=$(val ot_phase_sigma_deg "$tmp/fit1.txt")
within ot_amplitude_error_arcmin "$tmp/fit1.txt" "-$(awk -v s="$sa" 'BEGIN { print 3 * s }')" "$(awk -v s="$sa" 'BEGIN { print 3 * s }')"
within ot_phase_error_deg "$tmp/fit1.txt" "-$(awk -v s="$sp" 'BEGIN { print 3 * s }')" "$(awk -v s="$sp" 'BEGIN { print 3 * s }')"
within ot_vector_error_arcmin "$tmp/fit1.txt" 0 0.6
for p in polar hexpol vectors; do [ -s "$tmp/loop/report1/pointing_$p.png" ] && ok || bad "no pointing_$p.png"; done
grep -q "^begin it" "$tmp/loop/set.txt" && ok || bad "the set has no IT"
within raw_rms_arcmin "$tmp/fit2.txt" 0 0.1
grep -q '^ot_amplitude_error' "$tmp/fit2.txt" && bad "run 2 (OT corrected) compared with the injected OT" || ok
# The three cross-validated figures, the noise estimate, and cv_rms_arcmin = the best of the three
# (what the set carries, named by `written`); run 2 with that set reproduces it.
for k in it_cv_rms_arcmin model_cv_rms_arcmin combined_cv_rms_arcmin cv_rms_arcmin noise_estimate_arcmin \
         ot_amplitude_sigma_arcmin ot_phase_sigma_deg c_az_sigma_arcmin c_el_sigma_arcmin c_az_error_arcmin written; do
  [ -n "$(val $k "$tmp/fit1.txt")" ] && ok || bad "fit 1 prints no $k"
done
best=$(awk '$1 ~ /^(it|model|combined)_cv_rms_arcmin$/ { if (m == "" || $2 < m) m = $2 } END { print m }' "$tmp/fit1.txt")
within cv_rms_arcmin "$tmp/fit1.txt" "$best" "$best"
case "$(val written "$tmp/fit1.txt")" in
  it) k=it_cv_rms_arcmin ;; model) k=model_cv_rms_arcmin ;; combined) k=combined_cv_rms_arcmin ;; *) k=none ;;
esac
[ "$(val $k "$tmp/fit1.txt")" = "$(val cv_rms_arcmin "$tmp/fit1.txt")" ] && ok || bad "written does not name the best figure"
cv=$(val cv_rms_arcmin "$tmp/fit1.txt")
within raw_rms_arcmin "$tmp/fit2.txt" 0 "$(awk -v c="$cv" 'BEGIN { print 1.3 * c + 0.005 }')"
grep -q "^ca_arcsec " "$tmp/loop/set.txt" && ok || bad "the set has no ca_arcsec"
echo "run 1: $(grep -E '^(raw_rms|residual_rms|it_cv_rms|model_cv_rms|combined_cv_rms|cv_rms|noise_estimate|ot_amplitude|ot_phase)_' "$tmp/fit1.txt" | tr '\n' ' ')"
echo "run 2 (set loaded): $(grep -E '^(raw_rms|residual_rms)_' "$tmp/fit2.txt" | tr '\n' ' ')"

# Without u-joint errors the fit recovers the 9' OT tilt itself (60 stars keep this fast).
printf 'ujoint_sigma_mm 0\n' >"$tmp/nouj.errors"
if "$sim" pointing-run --stars 60 --errors "$tmp/nouj.errors" --out "$tmp/nouj.csv" >"$tmp/sim3.txt" 2>&1; then ok; else bad "no-u-joint run: $(cat "$tmp/sim3.txt")"; fi
"$tool" pointing fit "$tmp/nouj.csv" >"$tmp/fit3.txt" 2>&1 || bad "fit 3: $(cat "$tmp/fit3.txt")"
within injected_axis_tilt_arcmin "$tmp/fit3.txt" 0 0
within ot_amplitude_arcmin "$tmp/fit3.txt" 8.7 9.3
within ot_phase_deg "$tmp/fit3.txt" -147 -143
echo "no u-joint errors: $(grep -E '^ot_(amplitude|phase)_(arcmin|deg) ' "$tmp/fit3.txt" | tr '\n' ' ')"

# Bad input: exit 2, one line naming the problem.
printf '# gamma_deg=0\nutc,star,ra_h,dec_deg,az_deg,el_deg,hexpol_deg,dx_arcsec,dy_arcsec\nt,S,1,2,3,x,0,1,1\n' >"$tmp/bad.csv"
expect_bad_input "bad row" "bad.csv:3: el_deg is not a finite number: 'x'" "$tool" pointing fit "$tmp/bad.csv"
"$tool" pointing fit "$tmp/bad.csv" 2>&1 | grep -q "bad.csv:3: el_deg is not a finite number" && ok || bad "row error not named"
expect_bad_input "missing file" "none.csv: cannot open" "$tool" pointing fit "$tmp/none.csv"
expect_bad_input "bad grid" "--it-grid AZSTEP must divide 360 deg" "$tool" pointing fit "$tmp/loop/run1.csv" --it-grid 7,30,90,5
expect_bad_input "unknown option" "unknown option '--bogus'" "$tool" pointing fit "$tmp/loop/run1.csv" --bogus 1
expect_bad_input "bad pre-model term" "unknown model term 'bogus'" "$tool" pointing fit "$tmp/loop/run1.csv" --pre-model hp_eta,bogus
expect_exit 2 "loop: bad run option" bash host-sim/pointing/pointing_loop.sh --build "$build" --out "$tmp/bad" --stars 5
expect_bad_input "no --out" "--out RUN.csv is required" "$sim" pointing-run --stars 20
expect_bad_input "bad stars" "--stars must be a whole number 10..2000, got '5'" "$sim" pointing-run --stars 5 --out "$tmp/x.csv"
expect_bad_input "bad hexpol" "--hexpol wants a comma list of deg within +-30, got '45'" "$sim" pointing-run --hexpol 0,45 --out "$tmp/x.csv"
printf 'ot_tilt_arcmin 9\nbogus 1\n' >"$tmp/bad.errors"
expect_bad_input "bad errors file" "bad.errors:2: unknown key 'bogus'" "$sim" pointing-run --errors "$tmp/bad.errors" --out "$tmp/x.csv"
expect_exit 0 "default errors file" "$sim" pointing-run --stars 10 --errors host-sim/errors/default.errors --out "$tmp/y.csv"
finish test_pointing
