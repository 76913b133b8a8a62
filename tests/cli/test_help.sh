#!/usr/bin/env bash
# Command-line help, the same on every program and subcommand: -h and --help print a usage on stdout
# and exit 0 without running anything; an unknown option exits 2 with one line on stderr. The
# subcommands are the ones each program's `help` lists, so a new one is checked without an edit here.
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
# help_ok WHAT CMD...: exit 0 within 10 s, stdout starts "usage:", stderr empty
help_ok() {
  local what=$1; shift
  local out err rc
  out=$(timeout 10 "$@" 2>/tmp/help.$$); rc=$?; err=$(cat /tmp/help.$$); rm -f /tmp/help.$$
  if [ "$rc" -eq 0 ] && [[ "$out" == usage:* ]] && [ -z "$err" ]; then ok; else bad "$what: exit $rc, stdout '${out:0:60}', stderr '$err'"; fi
}
for p in hexsim hextool hexacu; do
  [ -x "$build/$p" ] || { bad "$build/$p not built"; continue; }
  help_ok "$p -h" "$build/$p" -h
  help_ok "$p --help" "$build/$p" --help
done
for p in hexsim hextool; do
  [ -x "$build/$p" ] || continue
  help_ok "$p help" "$build/$p" help
  cmds=$("$build/$p" help | awk 'NR > 1 { print $1 }')
  [ -n "$cmds" ] && ok || bad "$p help lists no command"
  for c in $cmds; do
    help_ok "$p $c -h" "$build/$p" "$c" -h
    help_ok "$p $c --help" "$build/$p" "$c" --help
    expect_bad_input "$p $c --no-such-option" "$p" timeout 10 "$build/$p" "$c" --no-such-option
  done
  expect_bad_input "$p no-such-command" "unknown command 'no-such-command'" "$build/$p" no-such-command
done
[ -x "$build/hexacu" ] && expect_bad_input "hexacu --no-such-option" "unknown option '--no-such-option'" "$build/hexacu" --no-such-option
finish help
