#!/usr/bin/env bash
# End to end through indiserver (tests/cli/indi_e2e.bash), run once: every wait is on a state the ACU
# reports (indi_eval -w with a bound), never on a fixed delay that a loaded host could outrun.
cd "$(dirname "$0")/../.." || exit 1
bash tests/cli/indi_e2e.bash "$@" 2>&1 | grep -vE 'Connection reset by peer'
exit "${PIPESTATUS[0]}"
