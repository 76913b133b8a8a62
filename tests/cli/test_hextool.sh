#!/usr/bin/env bash
# hextool geometry / ik / fk / workspace: output format, the geometry file round trip, the IK -> FK round
# trip to 1e-6 deg, the workspace summary against the mount limits, the leg-range and u-joint refusals
# (tightened limits in a geometry file), and bad input (exit 2, one stderr line naming what was wrong).
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
tool="$build/hextool"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

num='[-+]?[0-9]+\.[0-9]+'

# --- geometry ---------------------------------------------------------------------------------------
"$tool" geometry >"$tmp/geom.txt" 2>"$tmp/err"; rc=$?
[ "$rc" -eq 0 ] && [ ! -s "$tmp/err" ] && ok || bad "geometry: exit $rc, stderr: $(cat "$tmp/err")"
g="$tmp/geom.txt"
[ "$(grep -cE "^rotation_point $num $num $num\$" "$g")" -eq 1 ] && ok || bad "geometry: one rotation_point X Y Z line"
for kind in base platform; do
  idx=$(grep -E "^$kind [1-6] $num $num $num\$" "$g" | awk '{print $2}' | sort | tr '\n' ' ')
  [ "$idx" = "1 2 3 4 5 6 " ] && ok || bad "geometry: $kind lines for joints 1..6 once each (got: $idx)"
done
[ "$(grep -cE "^stow $num\$" "$g")" -eq 1 ] && ok || bad "geometry: one stow L line"
[ "$(grep -cE "^neutral $num\$" "$g")" -eq 1 ] && ok || bad "geometry: one neutral L line"
stow=$(awk '$1 == "stow" {print $2}' "$g")
awk -v s="$stow" 'BEGIN { exit !(s >= 2.8 && s <= 2.81) }' && ok || bad "geometry: stow $stow m not within 10 mm of 2.8 m"

# The neutral line is the leg length at zenith, hexpol 0: compare with ik 0 90 0 (9 decimals).
neutral=$(awk '$1 == "neutral" {print $2}' "$g")
ik0=$("$tool" ik 0 90 0 | head -n 1)
awk -v n="$neutral" -v l="$ik0" 'BEGIN { k = split(l, a, " "); if (k != 6) exit 1;
  for (i = 1; i <= 6; ++i) if ((a[i] - n)^2 > 1e-16) exit 1 }' && ok \
  || bad "geometry: neutral $neutral m differs from ik 0 90 0: $ik0"

# --- geometry --file: round trip, the file is really used, bad files --------------------------------
"$tool" geometry --file "$g" >"$tmp/geom2.txt" 2>&1 && cmp -s "$g" "$tmp/geom2.txt" && ok \
  || bad "geometry --file of its own output does not round-trip: $(diff "$g" "$tmp/geom2.txt" | head -n 3)"
a=$("$tool" ik 30 60 10 2>&1); b=$("$tool" ik --file "$g" 30 60 10 2>&1)
# The file holds 9 decimals (1 nm), so the results agree to a few nm and 1e-5 deg, not bit for bit.
paste -d' ' <(tr ' ' '\n' <<<"$a") <(tr ' ' '\n' <<<"$b") | awk 'NF != 2 { bad = 1; exit }
  $1 ~ /^[a-z]/ { if ($1 != $2) { bad = 1; exit } next }
  { d = $1 - $2; if (d < 0) d = -d; if (d > 1e-5) { bad = 1; exit } n++ } END { exit bad || n != 30 }' && ok \
  || bad "ik --file with the default geometry differs from the built-in default: $b"
# Moving the rotation point 0.1 m up must change the IK result (the file is read, not ignored).
sed -E 's/^rotation_point .*/rotation_point 0 0 2.45/' "$g" | grep -v '^neutral ' >"$tmp/moved.txt"
c=$("$tool" ik --file "$tmp/moved.txt" 30 60 10 2>&1); rc=$?
[ "$rc" -eq 0 ] && [ "$c" != "$a" ] && ok || bad "ik --file with C moved: exit $rc, same output as default: $c"

# bad_file DESCRIPTION FILE LINE MESSAGE: exit 2, one stderr line naming FILE:LINE: and MESSAGE.
bad_file() {
  local what=$1 file=$2 line=$3 msg=$4
  expect_bad_input "geometry --file: $what" "$file:$line: $msg" "$tool" geometry --file "$file"
}
stow_line=$(grep -n '^stow ' "$g" | cut -d: -f1)
sed 's/^stow /stowe /' "$g" >"$tmp/unknown_key.txt"
bad_file "unknown key" "$tmp/unknown_key.txt" "$stow_line" "unknown key 'stowe'"
base3_line=$(grep -n '^base 3 ' "$g" | cut -d: -f1)
sed -E 's/^base 3 .*/base 3 -0.995857776 -0.83562x893 0/' "$g" >"$tmp/bad_number.txt"
bad_file "bad number" "$tmp/bad_number.txt" "$base3_line" "not a finite number: '-0.83562x893'"
sed -E 's/^base 3 .*/base 3 -0.995857776 nan 0/' "$g" >"$tmp/nan_number.txt"
bad_file "NaN coordinate" "$tmp/nan_number.txt" "$base3_line" "not a finite number: 'nan'"
sed -E 's/^base 3 .*/base 3 -0.995857776 -0.835623893/' "$g" >"$tmp/short_line.txt"
bad_file "too few numbers" "$tmp/short_line.txt" "$base3_line" "expected 4 numbers after 'base'"
expect_bad_input "geometry --file missing file" "does-not-exist.txt: cannot open" "$tool" geometry --file "$tmp/does-not-exist.txt"
expect_bad_input "geometry stray argument" "geometry takes no arguments besides --file FILE (got 'extra')" "$tool" geometry extra

# --- ik: format ---------------------------------------------------------------------------------------
out=$("$tool" ik 30 60 10); rc=$?
[ "$rc" -eq 0 ] && ok || bad "ik 30 60 10: exit $rc"
[ "$(sed -n 1p <<<"$out" | grep -cE "^([0-9]+\.[0-9]{9} ){5}[0-9]+\.[0-9]{9}\$")" -eq 1 ] && ok \
  || bad "ik: first line is not six lengths with 9 decimals: $(sed -n 1p <<<"$out")"
[ "$(sed -n 2p <<<"$out" | grep -cE "^ujoint_lower( $num){12}\$")" -eq 1 ] && ok || bad "ik: second line is not ujoint_lower with 12 angles"
[ "$(sed -n 3p <<<"$out" | grep -cE "^ujoint_upper( $num){12}\$")" -eq 1 ] && ok || bad "ik: third line is not ujoint_upper with 12 angles"
[ "$(wc -l <<<"$out")" -eq 3 ] && ok || bad "ik: expected 3 lines, got $(wc -l <<<"$out")"

# --- ik -> fk round trip ------------------------------------------------------------------------------
# roundtrip AZ EL HEXPOL: fk of the printed lengths gives the angles back within 1e-6 deg (Az modulo
# 360 deg), then `iterations N`.
roundtrip() {
  local az=$1 el=$2 hp=$3
  local L; L=$("$tool" ik "$az" "$el" "$hp" 2>&1 | head -n 1)
  # shellcheck disable=SC2086
  local out; out=$("$tool" fk $L 2>&1); local rc=$?
  if [ "$rc" -ne 0 ]; then bad "fk of ik $az $el $hp: exit $rc: $out"; return; fi
  local msg
  msg=$(awk -v az="$az" -v el="$el" -v hp="$hp" '
    NR == 1 { if (NF != 3) { print "first line not AZ EL HEXPOL: " $0; bad = 1; exit }
              d = ($1 - az) % 360; if (d > 180) d -= 360; if (d < -180) d += 360
              e = $2 - el; h = $3 - hp
              if (d * d > 1e-12 || e * e > 1e-12 || h * h > 1e-12) { print "got " $0; bad = 1 } }
    NR == 2 { if ($0 !~ /^iterations [0-9]+$/ || $2 < 1) { print "second line: " $0; bad = 1 } else it = 1 }
    END { if (!bad && !it) print "no iterations line"; exit (bad || !it) }' <<<"$out")
  [ $? -eq 0 ] && ok || bad "fk(ik $az $el $hp) not within 1e-6 deg: $msg"
}
roundtrip 30 60 10
roundtrip 147.5 30 -30
roundtrip 355 50 30
roundtrip 212.5 30 25
roundtrip 87.5 30 0
roundtrip 270 75 -15
roundtrip 359.99 85 -5
roundtrip 0 90 20   # zenith: Az undefined, the kept Az is 0, hexpol is the rotation about z

# At the zenith fk says Az is undefined; elsewhere it does not.
"$tool" fk $("$tool" ik 0 90 20 | head -n 1) | grep -qx 'azimuth_undefined 1' && ok || bad "fk at the zenith: no azimuth_undefined line"
"$tool" fk $("$tool" ik 30 60 10 | head -n 1) | grep -q 'azimuth_undefined' && bad "fk at El 60 deg says azimuth_undefined" || ok

# --- workspace summary within the mount limits ----------------------------------------------------------
"$tool" workspace --step 5 >"$tmp/ws.txt" 2>"$tmp/err"; rc=$?
[ "$rc" -eq 0 ] && ok || bad "workspace: exit $rc: $(cat "$tmp/err")"
msg=$(awk '
  $1 == "summary" { s = 1; lmin = $2; lmax = $3; uj = $4; next }
  NF == 5 { n++; if (!m || $3 < a) a = $3; if (!m || $4 > b) b = $4; if (!m || $5 > c) c = $5; m = 1 }
  END {
    if (!s) { print "no summary line"; exit 1 }
    if (n != 73 * 13) { print "expected 949 (Az, El) lines, got " n; exit 1 }
    if (lmin < 2.85 || lmax > 6.15 || uj > 52) { print "summary " lmin " " lmax " " uj " outside 2.85..6.15 m / 52 deg"; exit 1 }
    if (a != lmin || b != lmax || c != uj) { print "summary " lmin " " lmax " " uj " differs from the lines " a " " b " " c; exit 1 }
  }' "$tmp/ws.txt")
[ $? -eq 0 ] && ok || bad "workspace: $msg"

# --- bad input: exit 2 and exactly one line on stderr, naming what was wrong --------------------------------
expect_bad_input "no command" "missing command" "$tool"
expect_bad_input "unknown command" "unknown command 'frobnicate'" "$tool" frobnicate
expect_bad_input "ik no arguments" "ik needs AZ EL HEXPOL" "$tool" ik
expect_bad_input "ik two numbers" "(got 2 numbers)" "$tool" ik 30 60
expect_bad_input "ik four numbers" "(got 4 numbers)" "$tool" ik 30 60 10 0
expect_bad_input "ik not a number" "AZ is not a finite number: 'north'" "$tool" ik north 60 10
expect_bad_input "ik trailing junk" "EL is not a finite number: '60deg'" "$tool" ik 30 60deg 10
expect_bad_input "ik NaN" "EL is not a finite number: 'nan'" "$tool" ik 30 nan 10
expect_bad_input "ik inf" "HEXPOL is not a finite number: 'inf'" "$tool" ik 30 60 inf
expect_bad_input "ik El below 30 deg" "EL '10' deg is outside the 30..90 deg workspace" "$tool" ik 0 10 0
expect_bad_input "ik hexpol 80 deg" "HEXPOL '80' deg is outside +-30 deg" "$tool" ik 0 45 80
# The leg-range and u-joint refusals, reached with tightened limits in a geometry file (the default
# workspace keeps both inside at every El >= 30, |hexpol| <= 30): at (0, 30, 0) leg 4 is 5.281 m and a
# u-joint 32.75 deg (hextool ik 0 30 0); at (0, 80, 0) both are inside the tightened limits.
sed -E 's/^leg_range .*/leg_range 2.8 5.2/' "$g" >"$tmp/short_legs.txt"
sed -E 's/^ujoint_limit_deg .*/ujoint_limit_deg 30/' "$g" >"$tmp/stiff_ujoints.txt"
expect_bad_input "ik legs out of range (leg_range 2.8 5.2)" "unreachable pose: leg 4 would be 5.2812 m, outside 2.80..5.20 m" \
  "$tool" ik --geometry "$tmp/short_legs.txt" 0 30 0
expect_exit 0 "ik inside the tightened leg range"  "$tool" ik --geometry "$tmp/short_legs.txt" 0 80 0
expect_bad_input "ik u-joint out of range (ujoint_limit_deg 30)" "unreachable pose: a u-joint would be at 32.75 deg, beyond 30.0 deg" \
  "$tool" ik --geometry "$tmp/stiff_ujoints.txt" 0 30 0
expect_exit 0 "ik inside the tightened u-joint limit" "$tool" ik --geometry "$tmp/stiff_ujoints.txt" 0 80 0
expect_bad_input "ik El above 90 deg" "EL '91' deg is outside the 30..90 deg workspace" "$tool" ik 0 91 0
expect_bad_input "fk no arguments" "fk needs six lengths" "$tool" fk
expect_bad_input "fk five lengths" "(got 5)" "$tool" fk 4 4 4 4 4
expect_bad_input "fk seven lengths" "(got 7)" "$tool" fk 4 4 4 4 4 4 4
expect_bad_input "fk not a number" "length 4 is not a finite number: 'four'" "$tool" fk 4 4 4 four 4 4
expect_bad_input "fk NaN" "length 6 is not a finite number: 'nan'" "$tool" fk 4 4 4 4 4 nan
expect_bad_input "fk inf" "length 1 is not a finite number: 'inf'" "$tool" fk inf 4 4 4 4 4
expect_bad_input "fk length below 2.8 m" "length 1 = 2.79 m is outside the physical range 2.80..6.20 m" "$tool" fk 2.79 4 4 4 4 4
expect_bad_input "fk length above 6.2 m" "length 6 = 6.21 m is outside the physical range 2.80..6.20 m" "$tool" fk 5 5 5 5 5 6.21
expect_bad_input "fk no assembly" "no pose for these lengths" "$tool" fk 2.8 2.8 2.8 2.8 2.8 6.2
expect_bad_input "workspace step 0" "--step must be within 0.1..30 deg: '0'" "$tool" workspace --step 0
expect_bad_input "workspace step not a number" "--step is not a finite number: 'fine'" "$tool" workspace --step fine
expect_bad_input "workspace step NaN" "--step is not a finite number: 'nan'" "$tool" workspace --step nan
expect_bad_input "workspace stray argument" "unknown argument" "$tool" workspace extra
expect_exit 0 "help exits 0"                "$tool" help

finish hextool
