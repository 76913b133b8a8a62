#!/usr/bin/env bash
# The real-time structure of the target's loop (fw::AcuProgram, fw::enterLoopThread; docs/performance.md)
# on `hexsim rt-check`, checked by counts, never by timing:
# - the loop thread runs at the SCHED_FIFO priority and on the CPU it is given (--rt-priority 71
#   --rt-cpu C), read back from /proc/PID/task/TID/stat and status while it runs; the helpers (the
#   log drain hexacu-log, the TCS server hexacu-tcs, the correction loader's worker hexacu-corr) run at
#   SCHED_OTHER and, with two or more CPUs, not on the loop's CPU;
# - inside every cycle after warm-up (wake-up to the next sleep, getrusage RUSAGE_THREAD, --counters):
#   zero page faults, zero voluntary context switches, zero heap calls (the allocation trap); and
#   /dev/cpu_dma_latency held at 0 us where this user may write it;
# - the loop thread's system calls between its first and last absolute-deadline sleep (strace -f):
#   nothing but clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) (the simulated bus is in-process, so
#   no bus I/O), and the same with the TCS interface on and a client commanding (the server's
#   accept4 / recvfrom / sendto are seen on its own thread, hexacu-tcs: the counter counts);
# - without the privilege for SCHED_FIFO and mlockall (setpriv drops CAP_SYS_NICE and CAP_IPC_LOCK,
#   or the test already runs unprivileged) it falls back to SCHED_OTHER and says so on stdout and
#   stderr, and the counts above still hold;
# - the phases: the loop's deadlines at k x 5 ms + 0.5 ms of CLOCK_MONOTONIC, the helpers' wake-ups on
#   whole milliseconds (strace's absolute times), and rt-check --phase-us N moving the loop's;
# - bad --rt-priority / --rt-cpu / --phase-us values exit 2 naming the value (hexsim rt-check and hexacu).
# About 18 s wall (five 1-5 s runs, three under strace). Packages: strace, util-linux (setpriv), mk/perf.deps.
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim=$build/hexsim
acu=$build/hexacu
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -x "$sim" ] && [ -x "$acu" ] || { bad "$sim or $acu not built"; finish rt; exit; }
ncpu=$(nproc)
loop_cpu=0   # not the default (the last CPU): shows that the option is applied
prio=71      # not the default 80, for the same reason

# --- bad values: exit 2, one stderr line naming the value --------------------------------------------
expect_bad_input "rt-check --rt-priority 0"    "'0'"    "$sim" rt-check 1 --rt-priority 0
expect_bad_input "rt-check --rt-priority 99"   "'99'"   "$sim" rt-check 1 --rt-priority 99
expect_bad_input "rt-check --rt-priority x"    "'x'"    "$sim" rt-check 1 --rt-priority x
expect_bad_input "rt-check --rt-cpu abc"       "'abc'"  "$sim" rt-check 1 --rt-cpu abc
expect_bad_input "rt-check --rt-cpu beyond"    "CPU $ncpu is not one" "$sim" rt-check 1 --rt-cpu "$ncpu"
expect_bad_input "rt-check --phase-us 5000"    "'5000'" "$sim" rt-check 1 --phase-us 5000
expect_bad_input "rt-check --phase-us -1"      "'-1'"   "$sim" rt-check 1 --phase-us -1
expect_bad_input "hexacu --rt-priority 99"     "'99'"   "$acu" --bus vcan0,vcan1 --rt-priority 99
expect_bad_input "hexacu --rt-cpu beyond"      "CPU $ncpu is not one" "$acu" --bus vcan0,vcan1 --rt-cpu "$ncpu"

# --- one run: placement read from /proc while it runs, counts at its end -------------------------------
# thread_field PID TID: "POLICY RTPRIO CPUS_ALLOWED" of one thread (stat fields 41, 40; status list).
thread_field() {
  local st; st=$(sed -E 's/^.*\) //' "/proc/$1/task/$2/stat" 2>/dev/null) || return 1
  # after the ") " the fields start at stat field 3: rt_priority is field 40, policy 41
  local rtprio policy
  rtprio=$(awk '{ print $38 }' <<<"$st"); policy=$(awk '{ print $39 }' <<<"$st")
  echo "$policy $rtprio $(awk '/^Cpus_allowed_list:/ { print $2 }' "/proc/$1/task/$2/status")"
}
# check_run LABEL EXPECT_FIFO(1|0) [PREFIX...]: runs rt-check 3 --counters under PREFIX, checks it all.
check_run() {
  local label=$1 fifo=$2; shift 2
  "$@" "$sim" rt-check 3 --counters --rt-priority $prio --rt-cpu $loop_cpu --listen 127.0.0.1:0 >"$tmp/out" 2>"$tmp/err" & local pid=$!
  local main="" helper="" tcs="" corr="" i
  for i in $(seq 1 100); do  # the log thread exists once the program prints its placement line
    grep -q "loop thread" "$tmp/out" 2>/dev/null && break; sleep 0.05
  done
  sleep 0.5
  for t in /proc/$pid/task/*; do
    local tid=${t##*/} comm; comm=$(cat "$t/comm" 2>/dev/null)
    if [ "$tid" = "$pid" ]; then main=$(thread_field "$pid" "$tid"); elif [ "$comm" = hexacu-log ]; then helper=$(thread_field "$pid" "$tid")
    elif [ "$comm" = hexacu-tcs ]; then tcs=$(thread_field "$pid" "$tid")
    elif [ "$comm" = hexacu-corr ]; then corr=$(thread_field "$pid" "$tid"); fi
  done
  wait "$pid"; local rc=$?
  [ "$rc" -eq 0 ] && ok || bad "$label: rt-check exit $rc: $(tail -3 "$tmp/err")"
  local want_main want_helper="0 0"
  if [ "$fifo" = 1 ]; then want_main="1 $prio $loop_cpu"; else want_main="0 0 $loop_cpu"; fi
  [ "$main" = "$want_main" ] && ok || bad "$label: loop thread policy/rtprio/CPUs '$main', wanted '$want_main'"
  local name fields
  for name in log tcs corr; do
    case $name in log) fields=$helper ;; tcs) fields=$tcs ;; corr) fields=$corr ;; esac
    if [ -n "$fields" ] && [ "${fields% *}" = "$want_helper" ]; then ok; else bad "$label: $name thread policy/rtprio '$fields', wanted SCHED_OTHER '$want_helper'"; fi
    if [ "$ncpu" -ge 2 ]; then
      # its CPU list must not contain the loop's CPU
      local cpus=${fields##* } on=0 part
      IFS=, read -ra parts <<<"$cpus"
      for part in "${parts[@]}"; do
        local lo=${part%-*} hi=${part#*-}
        [ "$loop_cpu" -ge "$lo" ] && [ "$loop_cpu" -le "$hi" ] && on=1
      done
      [ -n "$cpus" ] && [ "$on" = 0 ] && ok || bad "$label: $name thread on CPUs '$cpus', which include the loop's CPU $loop_cpu"
    fi
  done
  local line; line=$(grep '^rt-check: loop thread inside the cycle' "$tmp/out")
  echo "$label: $(grep 'hexacu: loop thread' "$tmp/out")"
  echo "$label: $line"
  local n; n=$(sed -E 's/.* ([0-9]+) cycles after .*/\1/' <<<"$line")
  [[ "$n" =~ ^[0-9]+$ ]] && [ "$n" -ge 100 ] && ok || bad "$label: fewer than 100 counted cycles: '$line'"
  grep -qE 'page faults 0 \(' <<<"$line" && ok || bad "$label: page faults inside the cycle: $line"
  grep -qE 'voluntary context switches 0 \(' <<<"$line" && ok || bad "$label: voluntary context switches inside the cycle: $line"
  grep -qE 'heap calls while armed 0;' <<<"$line" && ok || bad "$label: heap calls: $line"
  grep -qE 'getrusage errors 0$' <<<"$line" && ok || bad "$label: getrusage failed: $line"
  # the PM QoS request (as cyclictest's): held wherever this user may write the device, stated either way
  if [ -w /dev/cpu_dma_latency ]; then
    grep -q "cpu_dma_latency 0 us" "$tmp/out" && ok || bad "$label: /dev/cpu_dma_latency is writable, but not held at 0"
  else
    grep -q "cpu_dma_latency NOT held" "$tmp/out" && ok || bad "$label: the idle-state request's failure is not stated"
  fi
  if [ "$fifo" = 1 ]; then
    grep -q "loop thread SCHED_FIFO $prio on CPU $loop_cpu" "$tmp/out" && ok || bad "$label: no SCHED_FIFO placement line"
  else
    grep -q "loop thread SCHED_OTHER (SCHED_FIFO $prio not permitted: fallback) on CPU $loop_cpu" "$tmp/out" && ok ||
      bad "$label: the fallback is not stated on stdout"
    grep -q "warning: SCHED_FIFO $prio not permitted" "$tmp/err" && ok || bad "$label: no warning on stderr"
  fi
}
if chrt -f 1 true 2>/dev/null; then
  check_run "privileged" 1
  if command -v setpriv >/dev/null; then
    check_run "unprivileged (setpriv without CAP_SYS_NICE, CAP_IPC_LOCK)" 0 setpriv --bounding-set -sys_nice,-ipc_lock --
  else
    bad "setpriv (util-linux) not found: the fallback is not checked"
  fi
else
  echo "note: SCHED_FIFO is not permitted to this user: the run below checks the fallback (SCHED_OTHER)"
  check_run "unprivileged" 0
fi

# --- system calls of the loop thread inside its cycles (strace -f) -------------------------------------
# loop_syscalls TRACE: "SLEEPS OTHER NAMES" of the loop thread (the traced process's main thread, the
# first PID in the trace) between its first and last absolute-deadline sleep.
loop_syscalls() {
  local p; p=$(awk 'NR == 1 { print $1 }' "$1")
  awk -v p="$p" '$1 == p && $2 !~ /^<\.\.\./ { sub(/^[0-9]+ +/, ""); print }' "$1" >"$tmp/main.txt"
  awk '/^clock_nanosleep\(CLOCK_MONOTONIC, TIMER_ABSTIME/ { s[++n] = NR } { l[NR] = $0 }
    END { other = 0; names = ""
      for (i = s[1] + 1; i < s[n]; i++) if (l[i] !~ /^clock_nanosleep\(CLOCK_MONOTONIC, TIMER_ABSTIME/) {
        other++; split(l[i], f, "("); if (index(names, f[1]) == 0) names = names " " f[1] }
      printf "%d %d%s\n", n, other, names }' "$tmp/main.txt"
}
if ! command -v strace >/dev/null; then
  bad "strace not found (mk/perf.deps: make deps): the system calls are not counted"
else
  strace -f -qq -o "$tmp/trace" "$sim" rt-check 2 >"$tmp/s.out" 2>&1; rc=$?
  [ "$rc" -eq 0 ] && ok || bad "strace rt-check exit $rc: $(tail -3 "$tmp/s.out")"
  read -r sleeps other names < <(loop_syscalls "$tmp/trace")
  echo "strace: loop thread, $sleeps absolute-deadline sleeps, $other other system calls between them${names:+:$names}"
  [ "${sleeps:-0}" -ge 100 ] && ok || bad "strace saw ${sleeps:-0} absolute-deadline sleeps of the loop thread (wanted >= 100)"
  [ "${other:-1}" -eq 0 ] && ok || bad "the loop thread made $other system calls inside its cycles:$names"
  # With the TCS interface on and a client connected and commanding: the server runs on its own thread
  # (hexacu-tcs), so its accept4 / recvfrom / sendto are in the trace, but none in the loop thread's
  # cycles; the loop pumps the bridge (fw::tcs::LoopBridge) without a system call.
  strace -f -qq -o "$tmp/trace2" "$sim" rt-check 5 --listen 127.0.0.1:0 >"$tmp/s2.out" 2>&1 & spid=$!
  port=""
  for i in $(seq 1 200); do
    port=$(sed -nE 's/^hexacu: TCS interface on 127\.0\.0\.1:([0-9]+) .*/\1/p' "$tmp/s2.out" 2>/dev/null)
    [ -n "$port" ] && break; sleep 0.05
  done
  if [ -z "$port" ]; then bad "rt-check --listen under strace printed no TCS port: $(tail -3 "$tmp/s2.out")"; kill "$spid" 2>/dev/null
  else
    /usr/bin/python3 scripts/icd_client.py --port "$port" --timeout 4 'SUBSCRIBE 10' PING STATUS INFO 'PRESET 120 45 0' \
      'DUT1 0.05' INFO STATUS 'CORR MODE OPTICAL' STOP >"$tmp/client.out" 2>&1
    crc=$?
  fi
  wait "$spid"; rc=$?
  [ "$rc" -eq 0 ] && ok || bad "strace rt-check --listen exit $rc: $(tail -3 "$tmp/s2.out")"
  # every command answered (ERR allowed: e.g. CORR without a set), through the bridge
  nrep=$(grep -cE '^(OK|ERR) ' "$tmp/client.out")
  [ "${crc:-2}" -le 1 ] && [ "$nrep" -eq 10 ] && ok || bad "the client got $nrep of 10 replies (exit ${crc:-none}): $(tail -3 "$tmp/client.out")"
  grep -q '^OK PRESET 120' "$tmp/client.out" && grep -q '^OK DUT1 0.05' "$tmp/client.out" && ok ||
    bad "PRESET and DUT1 not answered OK: $(cat "$tmp/client.out")"
  read -r sleeps other names < <(loop_syscalls "$tmp/trace2")
  tcs_calls=$(grep -cE '^[0-9]+ +(accept4|recvfrom|read|sendto|write)\(' "$tmp/trace2")
  echo "strace: with --listen and a client commanding, loop thread $sleeps sleeps, $other other system calls between them${names:+:$names}; the TCS thread's socket calls: $tcs_calls"
  [ "${sleeps:-0}" -ge 300 ] && ok || bad "strace saw ${sleeps:-0} absolute-deadline sleeps of the loop thread with --listen (wanted >= 300)"
  [ "${other:-1}" -eq 0 ] && ok || bad "with the TCS on, the loop thread made $other system calls inside its cycles:$names"
  # positive control: the server's socket calls are in the trace (on its own thread)
  accepts=$(awk -v p="$(awk 'NR == 1 { print $1 }' "$tmp/trace2")" '$1 != p && $2 ~ /^accept4\(/' "$tmp/trace2" | wc -l)
  [ "$accepts" -gt 100 ] && ok || bad "strace saw $accepts accept4 calls off the loop thread (the TCS thread polls every 1 ms)"
  # The phases (fw::loopPhaseAtOrAfter): every absolute-deadline sleep of the loop thread ends at
  # k x 5 ms + 0.5 ms of CLOCK_MONOTONIC (clear of the kernel's tick, which falls on whole ms); the
  # helpers' (log drain every 20 ms, TCS every 1 ms) on whole milliseconds, the drain's at k x 5 ms + 3 ms.
  read -r lp lbad hn hbad dn < <(awk -v p="$(awk 'NR == 1 { print $1 }' "$tmp/trace2")" '
    /clock_nanosleep\(CLOCK_MONOTONIC, TIMER_ABSTIME, \{tv_sec=[0-9]+, tv_nsec=[0-9]+\}/ {
      match($0, /tv_nsec=[0-9]+/); ns = substr($0, RSTART + 8, RLENGTH - 8) + 0
      if ($1 == p) { lp++; if (ns % 5000000 != 500000) lbad++ }
      else { hn++; if (ns % 1000000 != 0) hbad++; all[$1]++; if (ns % 5000000 == 3000000) on[$1]++ } }
    END { d = 0; for (t in all) if (on[t] == all[t] && all[t] > d) d = all[t]; printf "%d %d %d %d %d\n", lp, lbad, hn, hbad, d }' "$tmp/trace2")
  echo "strace: phases: loop thread $lp sleeps ($lbad off k x 5 ms + 0.5 ms), helpers $hn sleeps ($hbad off whole ms), a thread with all on k x 5 ms + 3 ms (the drain): $dn sleeps"
  [ "${lp:-0}" -ge 300 ] && [ "${lbad:-1}" -eq 0 ] && ok || bad "the loop thread's deadlines are not all on k x 5 ms + 0.5 ms: $lbad of $lp"
  [ "${hn:-0}" -ge 300 ] && [ "${hbad:-1}" -eq 0 ] && [ "${dn:-0}" -ge 50 ] && ok ||
    bad "the helpers' wake-ups are not all on whole milliseconds (the drain's on k x 5 ms + 3 ms): $hbad of $hn off, drain $dn"
  # rt-check --phase-us moves the loop's deadlines (the measurement of the tick's effect, make rt-trace)
  strace -qq -e trace=clock_nanosleep -o "$tmp/trace3" "$sim" rt-check 1 --phase-us 1234 >"$tmp/s3.out" 2>&1
  read -r pn pbad < <(awk '/TIMER_ABSTIME, \{tv_sec=[0-9]+, tv_nsec=[0-9]+\}/ { match($0, /tv_nsec=[0-9]+/)
      n++; if ((substr($0, RSTART + 8, RLENGTH - 8) + 0) % 5000000 != 1234000) b++ } END { printf "%d %d\n", n, b }' "$tmp/trace3")
  [ "${pn:-0}" -ge 100 ] && [ "${pbad:-1}" -eq 0 ] && ok || bad "rt-check --phase-us 1234: $pbad of $pn sleeps off k x 5 ms + 1234 us"
fi
finish rt
