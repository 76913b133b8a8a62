#!/usr/bin/env bash
# Logs and time on the target's loop (docs/time.md): `hexsim rt-check` (fw::AcuProgram, the lifecycle
# and log thread of hexacu) against the simulated nodes with --log-dir, small files (--log-max-bytes
# 16384 --log-files 3) and the IERS excerpt of 2017 (stale today): a TCS command and the mode change
# it causes are in events.log with client, UTC and reply within a second, and still there after
# `kill -9` (written by the log thread as they happen, fault and mode lines fdatasync'ed, not at exit);
# telemetry.log holds TLM records and rotates within 3 files of 16384 bytes; STATUS reports
# eop=stale, log_drop=0 and clock_steps=0; without --iers eop=none. Bad log and IERS options exit 2
# naming what was wrong (hexacu and rt-check). Every wait is bounded; no wall-clock figure is asserted.
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim=$build/hexsim
bin=$build/hexacu
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
[ -x "$sim" ] && [ -x "$bin" ] || { bad "$sim or $bin not built"; finish logs; exit; }
iers=tests/data/iers/finals2000A_2017-10_2018-01.txt

# --- bad options ---------------------------------------------------------------------------------
printf '171014 58040.00 I  0.207169 0.000026  0.281580 0.000031  X 0.3032953 0.0000054\n' >"$tmp/bad.iers"
expect_bad_input "hexacu: bad IERS line"        "$tmp/bad.iers:1: flags in columns 17 and 58" "$bin" --bus vcan0,vcan1 --iers "$tmp/bad.iers"
expect_bad_input "hexacu: IERS not a file"      "/dev/zero: a character device, not a regular file"              "$bin" --bus vcan0,vcan1 --iers /dev/zero
expect_bad_input "hexacu: no log directory"     "$tmp/none"                                   "$bin" --bus vcan0,vcan1 --log-dir "$tmp/none"
expect_bad_input "hexacu: log size out of range" "log size 100 bytes"                         "$bin" --bus vcan0,vcan1 --log-dir "$tmp" --log-max-bytes 100
expect_bad_input "hexacu: log files not a number" "--log-files is not a whole positive number" "$bin" --bus vcan0,vcan1 --log-dir "$tmp" --log-files x
expect_bad_input "hexacu: log size without dir" "give --log-dir DIR too"                      "$bin" --bus vcan0,vcan1 --log-max-bytes 16384
expect_bad_input "rt-check: bad IERS line"      "$tmp/bad.iers:1:"                            "$sim" rt-check 1 --iers "$tmp/bad.iers"
expect_bad_input "rt-check: no log directory"   "$tmp/none"                                   "$sim" rt-check 1 --log-dir "$tmp/none"

# port_of LOG PID: the TCS port the program printed (bounded wait), empty when it did not.
port_of() {
  local k port
  for k in $(seq 1 200); do
    port=$(sed -nE 's/^hexacu: TCS interface on 127\.0\.0\.1:([0-9]+) .*/\1/p' "$1" 2>/dev/null | head -n 1)
    [ -n "$port" ] && { echo "$port"; return; }
    kill -0 "$2" 2>/dev/null || return
    sleep 0.1
  done
}
# ask PORT LINE...: sends each line and prints one reply line for each (10 s at most each).
ask() {
  local port=$1 l r; shift
  exec 3<>"/dev/tcp/127.0.0.1/$port" || return 1
  for l in "$@"; do
    printf '%s\r\n' "$l" >&3
    IFS= read -r -t 10 r <&3 || { exec 3<&-; return 1; }
    printf '%s\n' "${r%$'\r'}"
  done
  exec 3<&-
}
# wait_for FILE PATTERN: the extended regex appears in FILE within 10 s.
wait_for() {
  local k
  for k in $(seq 1 100); do grep -qE -- "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  return 1
}

# --- the run: a command, kill -9, the log on disk ------------------------------------------------
logs=$tmp/logs
mkdir -p "$logs"
"$sim" rt-check 120 --start neutral --listen 127.0.0.1:0 --log-dir "$logs" --log-max-bytes 16384 --log-files 3 \
  --iers "$iers" >"$tmp/acu.log" 2>"$tmp/acu.err" &
acu=$!; pids+=("$acu")
port=$(port_of "$tmp/acu.log" "$acu")
if [ -z "$port" ]; then
  bad "rt-check did not print its TCS port: $(cat "$tmp/acu.log" "$tmp/acu.err")"
else
  ok
  wait_for "$logs/events.log" 'control to the TCS: ok' && ok || bad "no hand-over line in events.log: $(cat "$logs/events.log")"
  out=$(ask "$port" "PRESET 120 60 5" "STATUS")
  grep -q '^OK PRESET 120.0000000 60.0000000 5.0000000$' <<<"$out" && ok || bad "PRESET not accepted: $out"
  st=$(grep '^OK STATUS' <<<"$out")
  grep -q ' eop=stale log_drop=0 clock_steps=0 sky_behind_s=0.000 can=ok,ok$' <<<"$st" && ok || bad "STATUS time fields: $st"
  # The reply and the mode change are on disk within a second, long before any exit.
  stamp='^20[0-9]{2}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{6}Z '
  wait_for "$logs/events.log" "${stamp}tcs 127\.0\.0\.1 'PRESET 120 60 5' -> OK PRESET 120\.0000000 60\.0000000 5\.0000000$" && ok \
    || bad "the command and its reply are not in events.log: $(tail -n 5 "$logs/events.log")"
  wait_for "$logs/events.log" "${stamp}mode idle -> preset$" && ok || bad "no mode change in events.log"
  grep -qE "${stamp}warning: earth orientation stale: DUT1 0\.2172658 s" "$logs/events.log" && ok \
    || bad "no stale IERS warning in events.log: $(grep -i earth "$logs/events.log")"
  ! grep -q 'STATUS' "$logs/events.log" && ok || bad "STATUS polls logged as commands"
  # Rotation: about 8 kB/s of records into 16 KiB files (about 20 each); wait for the second rotation.
  wait_for "$logs/telemetry.log.2" '^TLM ' && ok || bad "telemetry.log did not rotate twice: $(ls -l "$logs")"
  kill -9 "$acu"; wait "$acu" 2>/dev/null
  cp -r "$logs" "$tmp/after"  # what the killed process left
  grep -qE "'PRESET 120 60 5' -> OK PRESET" "$tmp/after/events.log" && grep -q 'mode idle -> preset' "$tmp/after/events.log" && ok \
    || bad "after kill -9 the command or the mode change is gone"
  ! grep -q 'exit ' "$tmp/acu.log" && ok || bad "rt-check was not killed before its end"
  [ ! -e "$tmp/after/telemetry.log.3" ] && ok || bad "more than 3 telemetry files: $(ls "$tmp/after")"
  big=$(find "$tmp/after" -name 'telemetry.log*' -size +16384c | wc -l)
  [ "$big" -eq 0 ] && ok || bad "$big telemetry files over 16384 bytes"
  n=$(cat "$tmp/after"/telemetry.log* | grep -c '^TLM utc=[0-9]*\.[0-9]\{6\} .* eop=stale log_drop=0 ')
  [ "$n" -ge 30 ] && ok || bad "only $n TLM records in the telemetry files"
fi

# --- without an IERS file: DUT1 0 and the warning in STATUS --------------------------------------
"$sim" rt-check 60 --start neutral --listen 127.0.0.1:0 >"$tmp/acu2.log" 2>"$tmp/acu2.err" &
acu2=$!; pids+=("$acu2")
port2=$(port_of "$tmp/acu2.log" "$acu2")
if [ -n "$port2" ]; then
  ok
  st=""
  for k in $(seq 1 50); do
    st=$(ask "$port2" STATUS)
    grep -q ' tick=[1-9]' <<<"$st" && break
    sleep 0.1
  done
  grep -q ' eop=none log_drop=0 ' <<<"$st" && ok || bad "STATUS without IERS: $st"
  wait_for "$tmp/acu2.err" '^hexacu: warning: earth orientation none: DUT1 0\.0000000 s' && ok \
    || bad "no warning without an IERS file: $(cat "$tmp/acu2.err")"
  kill -9 "$acu2"; wait "$acu2" 2>/dev/null
else
  bad "second rt-check did not print its TCS port: $(cat "$tmp/acu2.log" "$tmp/acu2.err")"
fi
finish logs
