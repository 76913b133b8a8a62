#!/usr/bin/env bash
# The layering check (scripts/check_includes.sh, docs/architecture.md): the repository passes it, and a
# copy of a loop library with one forbidden include added fails it, naming FILE:LINE, for each rule.
# Arg: build dir (unused: the check reads sources).
# cross build: runs
set -u
source "$(dirname "$0")/lib.bash"
check=scripts/check_includes.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

out=$(bash "$check" . 2>&1); rc=$?
[ "$rc" -eq 0 ] && [ -z "$out" ] && ok || bad "the repository breaks the layering (exit $rc): $out"

# forbidden WHAT DIR INCLUDE: a tree with DIR/probe.cpp including INCLUDE fails, naming DIR/probe.cpp:2.
forbidden() {
  local what=$1 dir=$2 inc=$3 t
  t=$(mktemp -d -p "$tmp")
  mkdir -p "$t/$dir"
  printf '#include <cstdint>\n#include "%s"\n' "$inc" >"$t/$dir/probe.cpp"
  out=$(bash "$check" "$t" 2>&1); rc=$?
  if [ "$rc" -eq 1 ] && grep -qF "$dir/probe.cpp:2: " <<<"$out"; then ok; else bad "$what: exit $rc, output: $out"; fi
}
forbidden "firmware into host-sim"      firmware    "host-sim/sim/sim_board.hpp"
forbidden "hal into host-sim"           hal         "host-sim/sim/sim_can_bus.hpp"
forbidden "safety into host-sim"        safety      "host-sim/sim/jack_plant.hpp"
forbidden "kinematics into corrections" kinematics  "corrections/model.hpp"
forbidden "kinematics into hal"         kinematics  "hal/clock.hpp"
forbidden "corrections into firmware"   corrections "firmware/servo.hpp"
forbidden "corrections into hal"        corrections "hal/status.hpp"

# The HPC's own files: no ACU code (a supervisor, the CANopen master) even where the layer allows it.
forbidden_file() {
  local what=$1 file=$2 inc=$3 t
  t=$(mktemp -d -p "$tmp")
  mkdir -p "$t/$(dirname "$file")"
  printf '#include <cstdint>\n#include "%s"\n' "$inc" >"$t/$file"
  out=$(bash "$check" "$t" 2>&1); rc=$?
  if [ "$rc" -eq 1 ] && grep -qF "$file:2: " <<<"$out"; then ok; else bad "$what: exit $rc, output: $out"; fi
}
forbidden_file "hpc core into the supervisor" safety/hpc.cpp "safety/supervisor.hpp"
forbidden_file "hpc core into the HAL's devices" safety/hpc.hpp "hal/jack_drive.hpp"
forbidden_file "hexhpc into the CANopen master" firmware/main_hexhpc.cpp "firmware/canopen/master.hpp"
forbidden_file "hexhpc into the ACU's configuration" firmware/main_hexhpc.cpp "firmware/mount_config.hpp"
forbidden_file "the shared parser into the ACU" firmware/mount_config.cpp "firmware/acu.hpp"
forbidden_file "the shared parser into the TCS" firmware/mount_keys.hpp "firmware/tcs/tcs_server.hpp"
t=$(mktemp -d -p "$tmp"); mkdir -p "$t/safety" "$t/firmware"
printf '#include "hal/can.hpp"\n#include "kinematics/fk.hpp"\n' >"$t/safety/hpc.cpp"
printf '#include "hal/socketcan.hpp"\n#include "safety/hpc.hpp"\n#include "firmware/alloc_trap.hpp"\n#include "firmware/mount_keys.hpp"\n' >"$t/firmware/main_hexhpc.cpp"
printf '#include "firmware/mount_keys.hpp"\n#include "hal/text_file.hpp"\n#include "textio/text_check.hpp"\n' >"$t/firmware/mount_config.cpp"
out=$(bash "$check" "$t" 2>&1); rc=$?
[ "$rc" -eq 0 ] && ok || bad "the HPC's allowed includes refused (exit $rc): $out"

# Allowed includes stay allowed (the check does not fail everything).
t=$(mktemp -d -p "$tmp"); mkdir -p "$t/corrections" "$t/firmware"
printf '#include "kinematics/types.hpp"\n' >"$t/corrections/a.cpp"
printf '#include "hal/clock.hpp"\n#include "safety/monitor.hpp"\n' >"$t/firmware/b.cpp"
out=$(bash "$check" "$t" 2>&1); rc=$?
[ "$rc" -eq 0 ] && ok || bad "allowed includes refused (exit $rc): $out"

# Number text (scripts/check_number_text.py, docs/mcu.md): the loop libraries pass; each planted call
# fails, naming FILE:LINE; --nano (the MCU image's sources) also refuses lengths newlib-nano lacks.
out=$(python3 scripts/check_number_text.py kinematics corrections safety hal firmware textio 2>&1); rc=$?
[ "$rc" -eq 0 ] && [ -z "$out" ] && ok || bad "the loop's number text (exit $rc): $out"
planted() {  # WHAT LINE [--nano]: a file with LINE as its line 3 fails, naming probe.cpp:3
  local what=$1 line=$2 t
  t=$(mktemp -d -p "$tmp")
  printf '#include <cstdio>\n// strtod(s, nullptr) and "%%f" in a comment are not calls\n%s\n' "$line" >"$t/probe.cpp"
  out=$(python3 scripts/check_number_text.py ${3:-} "$t" 2>&1); rc=$?
  if [ "$rc" -eq 1 ] && grep -qF "$t/probe.cpp:3: " <<<"$out"; then ok; else bad "$what: exit $rc, output: $out"; fi
}
planted "strtod"               'double v = std::strtod(s, &end);'
planted "sscanf"               'int n = sscanf(s, "%d", &i);'
planted "float snprintf"       'std::snprintf(b, sizeof b, "x=%-+8.3f", x);'
planted "float printf"         'printf("%s %g\n", name, x);'
planted "%e on the next line"  'std::fprintf(stderr,'$'\n''  "t=%.3e s", t);'
planted "vsnprintf"            '(void)std::vsnprintf(l.text, sizeof l.text, fmt, ap);'
planted "a format not seen"    'std::snprintf(b, n, fmt, a);'
planted "%llu with --nano"     'std::printf("%llu ticks", n);' --nano
planted "PRIu64 with --nano"   'std::snprintf(b, n, "%" PRIu64, v);' --nano
t=$(mktemp -d -p "$tmp")
printf '%s\n' 'textio::format(b, n, "%.3f %llu", x, k);' 'std::snprintf(b, n, "%d %s %5.2s %%f", i, s, s);' 'std::printf("%llu", n);' >"$t/ok.cpp"
out=$(python3 scripts/check_number_text.py "$t" 2>&1); rc=$?
[ "$rc" -eq 0 ] && ok || bad "number text: allowed calls refused (exit $rc): $out"

finish includes
