#!/usr/bin/env bash
# The MCU check (docs/mcu.md): the Cortex-M7 image built (make mcu-image), run processor-in-the-loop
# under qemu-system-arm (mps2-an500) with a time bound, its telemetry compared with x86-64's hexsim run
# of the same scenario at every record (scripts/mcu_compare.py: one encoder count, 0.1 arcsec); ERFA's
# own validation on the M7; the STM32H7-class link and its small-RAM build.
# make test runs a bounded part (the default scenario to 240 s: the first Preset's planning, the slew and
# the arrival; track30 to 60 s: the star's join and tracking with the 1 Hz astrometry); --full (make
# mcu-full) runs both scenarios whole. Packages: mk/mcu.deps.
set -u
build=${1:-build}
full=${2:-}
source "$(dirname "$0")/lib.bash"
elf=build/mcu/mcu.elf
out=build/mcu/test
export MCU_TIMEOUT=${MCU_TIMEOUT:-900}  # s of wall time for one image run (bounded)
mkdir -p "$out"

# Build (the loop libraries, ERFA, the simulation's closed loop and the board, -Werror).
if make -j2 --no-print-directory mcu-image >"$out/build.log" 2>&1; then ok; else bad "make mcu-image: $(grep -m3 -E 'error|undefined' "$out/build.log")"; fi
[ -f "$elf" ] || { bad "no $elf"; finish test_mcu; exit 1; }
arm-none-eabi-size "$elf" | tail -n 1 | awk '{ printf "test_mcu: text %d data %d bss %d bytes\n", $1, $2, $3 }'
# operator delete is the board's trap (mcu/board/heap_trap.cpp), not libstdc++'s plain one.
def=$(grep -E '^ \.text\._Zd[la]Pv' build/mcu/mcu.map | awk '{ print $NF }' | sort -u | tr '\n' ' ')
[ "$def" = "build/mcu/obj/mcu/board/heap_trap.o " ] && ok || bad "operator delete comes from '$def', not the board's trap"
# Number text that never allocates (docs/mcu.md, "Number text"): none of newlib's allocating number
# routines is linked (strtod, the scanf family, dtoa and its Bigint _Balloc, nano's float printf), and the
# sources compiled into the image (the linked objects and the headers their .d files list) pass
# scripts/check_number_text.py --nano.
num=$(arm-none-eabi-nm "$elf" | awk '$3 ~ /^(_Balloc|_dtoa_r|_strtod_r|_strtod_l|strtod|strtof|strtold|atof|sscanf|_sscanf_r|__ssvfscanf_r|_svfscanf_r|_printf_float|__cvt)$/ { print $3 }' | tr '\n' ' ')
[ -z "$num" ] && ok || bad "the image links allocating number routines: $num"
objs=$(grep -oE 'build/mcu/obj/[^ ()]+\.o' build/mcu/mcu.map | sort -u)
srcs=$( { sed 's|^build/mcu/obj/||; s|\.o$|.cpp|' <<<"$objs"; sed 's|\.o$|.d|' <<<"$objs" | xargs cat 2>/dev/null | tr ' \\' '\n\n' | grep -E '\.(hpp|h)$'; } | sort -u | while read -r f; do [ -f "$f" ] && echo "$f"; done)
[ "$(wc -l <<<"$srcs")" -gt 100 ] && ok || bad "the image's source list is short: $(wc -l <<<"$srcs") files"
msg=$(python3 scripts/check_number_text.py --nano $srcs 2>&1) && ok || bad "number text in the image's sources: $msg"
# The loop's objects (and the board's) reference no operator delete: their interfaces have protected
# non-virtual destructors. The simulation and the harness (host-sim, mcu/pil) still free what their
# std::vector and std::string took at init: that operator delete is the board's trap (checked above).
dl=$(for o in $(grep -E '^build/mcu/obj/(kinematics|corrections|safety|hal|firmware|mcu/board)/' <<<"$objs"); do
  arm-none-eabi-nm -u "$o" | grep -qE ' _Zd[la]Pv' && echo "$o"; done | tr '\n' ' ')
[ -z "$dl" ] && ok || bad "loop objects reference operator delete: $dl"
# The image's section sizes against the mps2-an500 map: code under 4 MB.
text=$(arm-none-eabi-size "$elf" | awk 'NR == 2 { print $1 }')
[ "$text" -lt 4194304 ] && ok || bad "text $text bytes does not fit mps2-an500's 4 MB code RAM"

# ERFA's own validation (t_erfa_c, every function against its reference values) built with the M7 flags.
if make -j2 --no-print-directory mcu-erfa-check >>"$out/build.log" 2>&1; then
  eout=$(bash scripts/mcu_run.sh build/mcu/erfa_check.elf 2>&1); rc=$?
  [ "$rc" -eq 0 ] && grep -qx 't_erfa_c validation successful' <<<"$eout" && ok || bad "ERFA's validation on the M7: exit $rc: $(tail -3 <<<"$eout")"
else bad "make mcu-erfa-check: $(grep -m3 -E 'error|undefined' "$out/build.log")"; fi

# Bad input: one line naming it, exit 2.
err=$(bash scripts/mcu_run.sh "$elf" --bogus 2>&1 >/dev/null); rc=$?
[ "$rc" -eq 2 ] && grep -qF "unknown argument '--bogus'" <<<"$err" && ok || bad "image --bogus: exit $rc, stderr: $err"

# x86-64's telemetry of the same scenarios (whole runs; the MCU's bounded run is a prefix of them).
"$build/hexsim" run --telemetry "$out/x86_default.csv" >/dev/null 2>&1 && ok || bad "hexsim run (default) failed"
"$build/hexsim" run --scenario host-sim/scenarios/track30.scn --telemetry "$out/x86_track30.csv" >/dev/null 2>&1 && ok || bad "hexsim run track30 failed"

run_mcu() {  # NAME END_S ("" = whole): run the image on one scenario, check its report, compare
  local name=$1 end=$2 args=() log="$out/mcu_$1.txt"
  [ -n "$end" ] && args=(--end "$end")
  local t0 t1; t0=$(date +%s)
  bash scripts/mcu_run.sh "$elf" --out "$out" "${args[@]}" "$name" >"$log" 2>&1; local rc=$?
  t1=$(date +%s)
  echo "test_mcu: $name${end:+ to $end s}: exit $rc in $((t1 - t0)) s wall"
  grep -E '^(heap calls|controller tick|stack|simulated)' "$log" | sed 's/^/test_mcu:   /'
  [ "$rc" -eq 0 ] && ok || bad "$name: image exit $rc (124: the $MCU_TIMEOUT s bound): $(tail -3 "$log")"
  grep -qE '^heap calls: [0-9]+ up to init \(total\), 0 in the loop' "$log" && ok || bad "$name: heap calls in the loop: $(grep '^heap' "$log")"
  grep -qE '^stack: [0-9]+ of [0-9]+ bytes used' "$log" && ok || bad "$name: no stack high-water mark"
  grep -qE '^controller tick .* n [1-9][0-9]* ' "$log" && ok || bad "$name: no tick distribution"
  # Every tick within 60 000 instructions on the M7 too, the commands' ticks included (docs/modes.md,
  # "Planning over ticks"; the bounded runs hold every command of their scenario).
  local tmax; tmax=$(sed -n 's/^controller tick .* max \([0-9]*\) .*/\1/p' "$log")
  [ -n "$tmax" ] && [ "$tmax" -le 60000 ] && ok || bad "$name: a controller tick ran ${tmax:-?} instructions on the M7, above 60 000: $(grep '^controller tick' "$log")"
  grep -qE '^phase +dur_s' "$log" && ok || bad "$name: no summary table"
  if [ -n "$end" ]; then
    grep -qE "^simulated ${end}\.0 s" "$log" && ok || bad "$name: the run did not reach --end $end: $(grep '^simulated' "$log")"
  fi
  python3 scripts/mcu_compare.py "$out/x86_$name.csv" "$out/telemetry_$name.csv" ${end:+--prefix} | sed 's/^/test_mcu:   /'
  [ "${PIPESTATUS[0]}" -eq 0 ] && ok || bad "$name: the MCU's telemetry is outside the bounds of x86-64's"
}
if [ "$full" = --full ]; then
  run_mcu default ""
  run_mcu track30 ""
else
  run_mcu default 240
  run_mcu track30 60
fi

# The STM32H7-class build (HEX_SMALL_RAM): links into mcu/ld/stm32h7.ld (the link fails on a bank
# overflow), and the same objects on mps2-an500 run the default scenario to 240 s with a heap (AXI SRAM
# there) of at most 512 kB and a stack (DTCM) of at most 32 kB, compared with x86-64 as above.
if make -j2 --no-print-directory mcu-image MCU_MAP=stm32h7 >"$out/build_h7.log" 2>&1 &&
   make -j2 --no-print-directory mcu-image MCU_SMALL_RAM=1 >>"$out/build_h7.log" 2>&1; then ok
else bad "make mcu-image MCU_MAP=stm32h7: $(grep -m3 -E 'error|overflow|undefined' "$out/build_h7.log")"; fi
arm-none-eabi-size build/mcu/small/stm32h7/mcu.elf 2>/dev/null | tail -n 1 | awk '{ printf "test_mcu: stm32h7: text %d data %d bss %d bytes\n", $1, $2, $3 }'
log="$out/mcu_small.txt"
bash scripts/mcu_run.sh build/mcu/small/mcu.elf --out "$out/small" --end 240 default >"$log" 2>&1; rc=$?
grep -E '^(heap calls|stack)' "$log" | sed 's/^/test_mcu:   small RAM: /'
[ "$rc" -eq 0 ] && ok || bad "small-RAM image: exit $rc: $(tail -3 "$log")"
heap=$(sed -nE 's/.*heap: ([0-9]+) bytes at most taken from sbrk.*/\1/p' "$log"); stack=$(sed -nE 's/^stack: ([0-9]+) of.*/\1/p' "$log")
[ -n "$heap" ] && [ "$heap" -le 524288 ] && ok || bad "small-RAM image: heap '$heap' bytes does not fit the STM32H7's 512 kB AXI SRAM"
[ -n "$stack" ] && [ "$stack" -le 32768 ] && ok || bad "small-RAM image: stack '$stack' bytes does not fit its 32 kB in DTCM"
python3 scripts/mcu_compare.py "$out/x86_default.csv" "$out/small/telemetry_default.csv" --prefix | sed 's/^/test_mcu:   small RAM: /'
[ "${PIPESTATUS[0]}" -eq 0 ] && ok || bad "small-RAM image: telemetry outside the bounds of x86-64's"

# The comparison fails on a record two main encoder counts off (a copy of the MCU file, one length moved).
if [ -f "$out/telemetry_track30.csv" ]; then
  python3 - "$out/telemetry_track30.csv" "$out/broken.csv" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
c = rows[0].index("len_main_m_3"); r = rows[len(rows) // 2]
r[c] = f"{float(r[c]) + 2 * 0.020 / 10.67 / 8192:.9f}"
csv.writer(open(sys.argv[2], "w", newline=""), lineterminator="\n").writerows(rows)
PY
  python3 scripts/mcu_compare.py "$out/x86_track30.csv" "$out/broken.csv" --prefix >/dev/null; rc=$?
  [ "$rc" -eq 1 ] && ok || bad "mcu_compare accepted a length two counts off (exit $rc)"
fi
finish test_mcu
