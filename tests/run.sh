#!/usr/bin/env bash
# Runs every test group (the CppUTest runner, then the command-line tests in tests/cli/*.sh) and ends
# with the plain line "N passed, M failed" that CI reads. Exit status non-zero on any failure.
set -u
build=${1:-build}
pass=0; fail=0; skip=0
run_group() {  # name, command...: the group's last "X: N passed, M failed[, K skipped]" line is summed
  local name=$1; shift
  local out; out=$(mktemp)
  "$@" 2>&1 | tee "$out"
  local rc=${PIPESTATUS[0]}
  local line; line=$(grep -E '^[A-Za-z0-9_-]+: [0-9]+ passed, [0-9]+ failed' "$out" | tail -n 1)
  rm -f "$out"
  if [ -z "$line" ]; then echo "$name: no summary line (exit $rc), counted as one failure"; fail=$((fail+1)); return; fi
  local p f s
  p=$(sed -E 's/^[^:]+: ([0-9]+) passed.*/\1/' <<<"$line")
  f=$(sed -E 's/^[^:]+: [0-9]+ passed, ([0-9]+) failed.*/\1/' <<<"$line")
  s=$(grep -oE '[0-9]+ skipped' <<<"$line" | grep -oE '[0-9]+' || true)
  pass=$((pass+p)); fail=$((fail+f)); skip=$((skip+${s:-0}))
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then echo "$name: exit $rc with no failed test, counted as one failure"; fail=$((fail+1)); fi
}
# TEST_RUNNER (e.g. qemu-aarch64-static for a cross build) runs the unit tests; the command-line
# tests need native programs, so a cross build runs the unit tests only.
run_group unit ${TEST_RUNNER:-} "$build/tests/unit_tests"
[ -n "${TEST_RUNNER:-}" ] && set -- && cli_skip=1
for t in tests/cli/test_*.sh; do
  [ -n "${cli_skip:-}" ] && break
  [ -f "$t" ] && run_group "$(basename "$t" .sh)" bash "$t" "$build"
done
echo
if [ "$skip" -gt 0 ]; then echo "$pass passed, $fail failed, $skip skipped"; else echo "$pass passed, $fail failed"; fi
[ "$fail" -eq 0 ]
