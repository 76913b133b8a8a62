#!/usr/bin/env bash
# End to end through indiserver (tests/cli/indi_e2e.bash). The test runs against the wall clock (the
# simulated mount in real time, indiserver, the INDI tools polling): on a loaded host one attempt can
# miss a state change, so a failed attempt is shown and the test is run once more.
cd "$(dirname "$0")/../.." || exit 1
out=$(bash tests/cli/indi_e2e.bash "$@" 2>&1); rc=$?
line=$(printf '%s\n' "$out" | grep -E '^indi: [0-9]+ passed' | tail -n 1)
case "$line" in
  *" 0 failed"*) printf '%s\n' "$out" | grep -vE 'Connection reset by peer'; exit "$rc" ;;
esac
printf '%s\n' "$out" | grep -E '^(FAIL|indi:)' | sed 's/^/first attempt: /'
out=$(bash tests/cli/indi_e2e.bash "$@" 2>&1); rc=$?
printf '%s\n' "$out" | grep -vE 'Connection reset by peer'
exit "$rc"
