#!/usr/bin/env bash
# Runs every test group (the CppUTest runner, then the command-line tests in tests/cli/*.sh) and ends
# with the plain line "N passed, M failed, K skipped" that CI reads. Exit status non-zero on any failure.
# K counts what did not run: the skips a group reports itself, and one per command-line group that a
# cross build does not run. Each skip is also named on a line "skipped: GROUP (N)" and in
# BUILD/skipped.txt ("GROUP N" a line). A skip that tests/expected-skips does not declare for this
# machine (TEST_MACHINE: uname -m, or e.g. aarch64-on-x86_64 for a cross build) counts as one failure.
# Each group's wall time goes to a line "time: GROUP S s" after it, to the table "group wall times"
# before the closing line (longest first) and to BUILD/group-times.txt ("GROUP S" a line).
set -u
build=${1:-build}
pass=0; fail=0; skip=0
skipped=()  # "GROUP N" for every group with skips
times=()    # "S GROUP" for every group run
now_ds() { local t=${EPOCHREALTIME/[.,]/}; echo $(( t / 100000 )); }  # tenths of a second, any locale
fmt_ds() { echo "$(( $1 / 10 )).$(( $1 % 10 ))"; }
t_all=$(now_ds)
mkdir -p "$build"; : >"$build/skipped.txt"; : >"$build/group-times.txt"
run_group() {  # name, command...: the group's last "X: N passed, M failed[, K skipped]" line is summed
  local name=$1; shift
  # The group's output beside the build, not in /tmp: a long group (the unit tests under qemu) outlives
  # whatever cleans /tmp meanwhile.
  local out="$build/group-$name.out"
  local t0; t0=$(now_ds)
  "$@" 2>&1 | tee "$out"
  local rc=${PIPESTATUS[0]}
  local dt; dt=$(fmt_ds $(( $(now_ds) - t0 )))
  echo "time: $name $dt s"; times+=("$dt $name"); echo "$name $dt" >>"$build/group-times.txt"
  local line; line=$(grep -E '^[A-Za-z0-9_-]+: [0-9]+ passed, [0-9]+ failed' "$out" | tail -n 1)
  rm -f "$out"
  if [ -z "$line" ]; then echo "$name: no summary line (exit $rc), counted as one failure"; fail=$((fail+1)); return; fi
  local p f s
  p=$(sed -E 's/^[^:]+: ([0-9]+) passed.*/\1/' <<<"$line")
  f=$(sed -E 's/^[^:]+: [0-9]+ passed, ([0-9]+) failed.*/\1/' <<<"$line")
  s=$(grep -oE '[0-9]+ skipped' <<<"$line" | grep -oE '[0-9]+' || true)
  pass=$((pass+p)); fail=$((fail+f)); skip=$((skip+${s:-0}))
  [ "${s:-0}" -gt 0 ] && skipped+=("$name ${s}")
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then echo "$name: exit $rc with no failed test, counted as one failure"; fail=$((fail+1)); fi
}
# TEST_RUNNER (e.g. qemu-aarch64-static for a cross build) runs the unit tests; the command-line
# tests need native programs, so a cross build runs the unit tests only and counts each command-line
# group (and each fuzz group) as one skipped, but a group marked '# cross build: runs' (sources only).
run_group unit ${TEST_RUNNER:-} "$build/tests/unit_tests"
for t in tests/cli/test_*.sh; do
  [ -f "$t" ] || continue
  if [ -n "${TEST_RUNNER:-}" ] && ! grep -qx '# cross build: runs' "$t"; then skip=$((skip+1)); skipped+=("$(basename "$t" .sh) 1"); continue; fi
  run_group "$(basename "$t" .sh)" bash "$t" "$build"
done
# The fuzz targets (tests/fuzz/*.cc, scripts/fuzz.sh): a short bounded pass each, one group line each.
if [ -n "${TEST_RUNNER:-}" ]; then
  for t in tests/fuzz/*.cc; do [ -f "$t" ] && { skip=$((skip+1)); skipped+=("$(basename "$t" .cc) 1"); }; done
else
  for t in tests/fuzz/*.cc; do
    [ -f "$t" ] && run_group "$(basename "$t" .cc)" bash scripts/fuzz.sh --group "$(basename "$t" .cc)"
  done
fi
echo
echo "group wall times (s), longest first; all groups $(fmt_ds $(( $(now_ds) - t_all ))) s:"
printf '%s\n' "${times[@]}" | sort -rn | awk '{ printf "  %-24s %8.1f\n", $2, $1 }'
machine=${TEST_MACHINE:-$(uname -m)}
for g in "${skipped[@]}"; do
  echo "skipped: ${g% *} (${g##* })"; echo "$g" >>"$build/skipped.txt"
  if ! grep -qE "^$machine[[:space:]]+${g% *}([[:space:]]|$)" tests/expected-skips 2>/dev/null; then
    echo "FAIL: ${g% *} skipped, and tests/expected-skips does not expect that on $machine: counted as one failure"
    fail=$((fail+1))
  fi
done
echo "$pass passed, $fail failed, $skip skipped"
[ "$fail" -eq 0 ]
