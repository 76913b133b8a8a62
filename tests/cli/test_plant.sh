#!/usr/bin/env bash
# hexsim run --plant / --wind and the scenario command `wind` (docs/plant.md): bad input refused with
# FILE:LINE, the plant table printed, the same seed byte-identical, another seed different.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
hexsim="$build/hexsim"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

printf '[jack]\nstiffness_npm 1.5e8\ninertia 3\n' > "$tmp/bad.plant"
expect_bad_input "bad plant key" "bad.plant:3: unknown key 'inertia'" "$hexsim" run --plant "$tmp/bad.plant" --telemetry "$tmp/t.csv"
err=$("$hexsim" run --plant "$tmp/bad.plant" --telemetry "$tmp/t.csv" 2>&1 >/dev/null)
[ "$err" = "hexsim: $tmp/bad.plant:3: unknown key 'inertia' in [jack]" ] && ok || bad "plant error text: $err"
expect_bad_input "plant file is a directory" "is not a regular file" "$hexsim" run --plant "$tmp" --telemetry "$tmp/t.csv"
expect_exit 2 "--wind not a number" "$hexsim" run --wind fast --telemetry "$tmp/t.csv"
err=$("$hexsim" run --wind 12,east --telemetry "$tmp/t.csv" 2>&1 >/dev/null | head -n 1)
case "$err" in *"--wind: FROM_DEG is not a number in '12,east'"*) ok ;; *) bad "--wind error text: $err" ;; esac
printf 'at 0 preset 120 45 0\nat 1 wind 200\nat 30 end\n' > "$tmp/badwind.scn"
err=$("$hexsim" run --scenario "$tmp/badwind.scn" --telemetry "$tmp/t.csv" 2>&1 >/dev/null)
[ "$err" = "hexsim: $tmp/badwind.scn:2: wind: SPEED_MPS must be within 0..100" ] && ok || bad "wind command error: $err"

printf 'at 0 preset 120 45 0\nat 1 wind 12 90\nat 40 end\n' > "$tmp/w.scn"
run() { "$hexsim" run --plant host-sim/plants/amiba.plant --scenario "$tmp/w.scn" --telemetry "$tmp/$1.csv" "${@:2}"; }
out=$(run a --seed 3 2>&1)
grep -q '^plant (tracking window' <<<"$out" && ok || bad "no plant table: $out"
grep -qE '^wind 12 90 +1[0-9]\.[0-9]{2} ' <<<"$out" && ok || bad "wind phase row (mean wind about 12 m/s) missing: $out"
run b --seed 3 >/dev/null 2>&1
run c --seed 4 >/dev/null 2>&1
cmp -s "$tmp/a.csv" "$tmp/b.csv" && ok || bad "same seed, different telemetry"
cmp -s "$tmp/a.csv" "$tmp/c.csv" && bad "another seed, same telemetry" || ok
run d --seed 3 --direct >/dev/null 2>&1 && ok || bad "--direct with the plant failed"
finish test_plant
