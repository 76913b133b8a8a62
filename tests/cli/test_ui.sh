#!/usr/bin/env bash
# The live view (docs/liveview.md): the gateway on its own (tests/ui/test_gateway.py: slow browsers,
# read-only, command filter) and the page in Debian's headless chromium against hexsim serve
# (tests/ui/ui_test.mjs). One summary line "ui: N passed, M failed" for both.
cd "$(dirname "$0")/../.." || exit 1
build=${1:-build}
[ -x "$build/hexsim" ] && [ -x "$build/hextool" ] || { echo "ui: $build/hexsim or $build/hextool missing (make)"; echo "ui: 0 passed, 1 failed"; exit 1; }
[ -f build/npm/node_modules/puppeteer-core/package.json ] || { echo "ui: build/npm/node_modules missing (make deps)"; echo "ui: 0 passed, 1 failed"; exit 1; }
start=$(date +%s)
# Both at once (own ports, own processes): the browser test's wall time is mostly chromium's.
gout=$(mktemp)
/usr/bin/python3 tests/ui/test_gateway.py "$build" >"$gout" 2>&1 & gpid=$!
u=$(node tests/ui/ui_test.mjs "$build" 2>&1); urc=$?
wait "$gpid"; grc=$?
g=$(cat "$gout"); rm -f "$gout"
printf '%s\n' "$g" | grep -v '^gateway: '
printf '%s\n' "$u" | grep -v '^ui: [0-9]* passed'
sum() { printf '%s\n' "$1" | grep -E "^$2: [0-9]+ passed, [0-9]+ failed" | tail -n 1; }
gl=$(sum "$g" gateway); ul=$(sum "$u" ui)
p=0; f=0
for l in "$gl" "$ul"; do
  if [ -z "$l" ]; then f=$((f+1)); continue; fi
  p=$((p+$(sed -E 's/^[a-z]+: ([0-9]+) passed.*/\1/' <<<"$l"))); f=$((f+$(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"$l")))
done
[ -z "$gl" ] && echo "FAIL: tests/ui/test_gateway.py printed no summary (exit $grc)"
[ -z "$ul" ] && echo "FAIL: tests/ui/ui_test.mjs printed no summary (exit $urc)"
echo "ui: wall $(( $(date +%s) - start )) s (gateway $gl; browser $ul)"
echo "ui: $p passed, $f failed"
[ "$f" -eq 0 ] && [ "$grc" -eq 0 ] && [ "$urc" -eq 0 ]
