# Helpers for the command-line tests: each check counts as one test; finish prints the summary line.
cli_pass=0; cli_fail=0
ok()   { cli_pass=$((cli_pass+1)); }
bad()  { cli_fail=$((cli_fail+1)); echo "FAIL: $*"; }
# expect_exit CODE DESCRIPTION CMD...: the command exits with CODE
expect_exit() { local want=$1 what=$2; shift 2; "$@" >/dev/null 2>&1; local rc=$?; [ "$rc" -eq "$want" ] && ok || bad "$what (exit $rc, wanted $want)"; }
# expect_bad_input DESCRIPTION MESSAGE CMD...: exit 2 and exactly one non-empty line on stderr, which
# contains MESSAGE (a fixed string: what the error must name)
expect_bad_input() { expect_refusal 2 "$@"; }
# expect_refusal CODE WHAT WANT CMD...: exit CODE and one stderr line containing WANT.
expect_refusal() {
  local code=$1 what=$2 want=$3; shift 3
  local err; err=$("$@" 2>&1 >/dev/null); local rc=$?
  local n; n=$(printf '%s' "$err" | grep -c .)
  if [ "$rc" -eq "$code" ] && [ "$n" -eq 1 ] && grep -qF -- "$want" <<<"$err"; then ok
  else bad "$what (exit $rc, wanted $code and one stderr line naming '$want'; stderr: $err)"; fi
}
finish() { echo "$1: $cli_pass passed, $cli_fail failed"; [ "$cli_fail" -eq 0 ]; }

# For the end-to-end groups (INDI, Ekos) that run the ACU and their clients in a network namespace.
# acu LINE...: each line to the ACU's TCS on 127.0.0.1:7700, one connection; prints the replies, one a
# line (TLM records skipped); exit 2 if it cannot connect or a reply does not come within 3 s.
acu() { /usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/../../scripts/icd_client.py" --no-tlm --timeout 3 "$@" || [ $? -eq 1 ]; }
# field LINE KEY: the value of KEY=... in a STATUS or INFO reply
field() { sed -nE "s/.* $2=([^ ]*).*/\1/p" <<<"$1"; }
# netns_rerun GROUP VAR SECONDS SCRIPT BUILD: runs SCRIPT BUILD again with VAR=1 in a new loopback-only
# network namespace, at most SECONDS; prints its output but its summary line, then that line (none: a
# failure named). Status: the run's. Needs skip and summary defined by the group.
# Also in a PID namespace of its own (the script is its process 1; all it started ends with it): Ekos,
# starting in local mode, looks for a running indiserver by name (ps -C) and shuts it down with pkill
# (KStars 3.6), which would reach the indiserver of another INDI or Ekos run on the same host.
netns_rerun() {
  local group=$1 var=$2 secs=$3 script=$4 build=$5 ns="hexapod_$1_$$" out rc line
  if ! ip netns add "$ns" 2>/dev/null; then skip "cannot create a network namespace (not root?)"; summary; return; fi
  ip netns exec "$ns" ip link set lo up
  out=$(env "$var=1" timeout -k 5 "$secs" ip netns exec "$ns" unshare --pid --kill-child --mount-proc bash "$script" "$build" 2>&1); rc=$?
  ip netns del "$ns"
  printf '%s\n' "$out" | grep -v -E "^$group: [0-9]+ passed"
  line=$(printf '%s\n' "$out" | grep -E "^$group: [0-9]+ passed" | tail -n 1)
  if [ -z "$line" ]; then bad "the namespace run ended without a summary (exit $rc; timeout is 124)"; summary; return; fi
  echo "$line"
  [ "$rc" -eq 0 ]
}
