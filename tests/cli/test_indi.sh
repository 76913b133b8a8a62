#!/usr/bin/env bash
# End to end through indiserver (tests/cli/indi_e2e.bash), one run: the summary line and the exit status
# are the run's own (no second attempt).
cd "$(dirname "$0")/../.." || exit 1
out=$(bash tests/cli/indi_e2e.bash "$@" 2>&1); rc=$?
printf '%s\n' "$out" | grep -vE 'Connection reset by peer'
exit "$rc"
