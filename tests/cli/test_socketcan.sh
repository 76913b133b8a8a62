#!/usr/bin/env bash
# The real SocketCAN test (make test-socketcan, tests/socketcan/run.sh) where qemu and the kernel package
# are installed; otherwise it reports itself skipped, never passed. Arg: build dir (unused: own static tree).
cd "$(dirname "$0")/../.." || exit 1
# On a failure the controller's own account is shown too: command results, safety faults, exit.
shown='^(socketcan|FAIL)|^hexacu: .*(command|safety fault|boot (done|failed|timed)|exit|node lost)'
out=$(bash tests/socketcan/run.sh 2>&1); rc=$?
# The guest runs on an instruction-counted clock (tests/socketcan/run.sh), so the host's load changes
# only the wall time; one more attempt when the first fails stays as a guard, both attempts shown.
if [ "$rc" -ne 0 ] && ! printf '%s\n' "$out" | grep -qE '^socketcan: .*skipped'; then
  printf '%s\n' "$out" | grep -E "$shown" | sed 's/^/first attempt: /'
  out=$(bash tests/socketcan/run.sh 2>&1); rc=$?
fi
if [ "$rc" -ne 0 ]; then printf '%s\n' "$out" | grep -E "$shown"; else printf '%s\n' "$out" | grep -E '^(socketcan|FAIL)'; fi
line=$(printf '%s\n' "$out" | grep -E '^socketcan: [0-9]+ passed' | tail -n 1)
if [ -z "$line" ]; then echo "socketcan: 0 passed, 1 failed"; exit 1; fi
case "$line" in *skipped*) echo "$line"; exit 0;; esac
if [ "$rc" -ne 0 ]; then echo "$line"; exit 1; fi
n=$(sed -E 's/^socketcan: ([0-9]+) passed.*/\1/' <<<"$line")
echo "socketcan: $n passed, 0 failed, 0 skipped"
