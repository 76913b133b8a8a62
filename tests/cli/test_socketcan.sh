#!/usr/bin/env bash
# The real SocketCAN test (make test-socketcan, tests/socketcan/run.sh): Debian's kernel under qemu, one
# run. A missing package fails it (make deps installs them). Arg: build dir (unused: own static tree).
cd "$(dirname "$0")/../.." || exit 1
# On a failure the controller's own account is shown too: command results, safety faults, exit.
shown='^(socketcan|FAIL)|^hexacu: .*(command|safety fault|boot (done|failed|timed)|exit|node lost)'
out=$(bash tests/socketcan/run.sh 2>&1); rc=$?
if [ "$rc" -ne 0 ]; then printf '%s\n' "$out" | grep -E "$shown"; else printf '%s\n' "$out" | grep -E '^(socketcan|FAIL)'; fi
line=$(printf '%s\n' "$out" | grep -E '^socketcan: [0-9]+ passed' | tail -n 1)
if [ -z "$line" ]; then echo "socketcan: 0 passed, 1 failed"; exit 1; fi
if [ "$rc" -ne 0 ]; then
  case "$line" in *" 0 failed"*) echo "socketcan: exit $rc"; echo "socketcan: 0 passed, 1 failed"; exit 1;; esac
  echo "$line"; exit 1
fi
echo "$line"
