# Helpers for the command-line tests: each check counts as one test; finish prints the summary line.
cli_pass=0; cli_fail=0
ok()   { cli_pass=$((cli_pass+1)); }
bad()  { cli_fail=$((cli_fail+1)); echo "FAIL: $*"; }
# expect_exit CODE DESCRIPTION CMD...: the command exits with CODE
expect_exit() { local want=$1 what=$2; shift 2; "$@" >/dev/null 2>&1; local rc=$?; [ "$rc" -eq "$want" ] && ok || bad "$what (exit $rc, wanted $want)"; }
# expect_bad_input DESCRIPTION MESSAGE CMD...: exit 2 and exactly one non-empty line on stderr, which
# contains MESSAGE (a fixed string: what the error must name)
expect_bad_input() {
  local what=$1 want=$2; shift 2
  local err; err=$("$@" 2>&1 >/dev/null); local rc=$?
  local n; n=$(printf '%s' "$err" | grep -c .)
  if [ "$rc" -eq 2 ] && [ "$n" -eq 1 ] && grep -qF -- "$want" <<<"$err"; then ok
  else bad "$what (exit $rc, wanted one stderr line naming '$want'; stderr: $err)"; fi
}
finish() { echo "$1: $cli_pass passed, $cli_fail failed"; [ "$cli_fail" -eq 0 ]; }
