#!/usr/bin/env bash
# build/hexhpc, the independent safety level's program (docs/safety.md, "Two levels"): it links no
# simulation and none of the ACU's controller, supervisor or CANopen code (nm), its bad input is one line,
# and its core runs a moving mount with the allocation trap armed, clear throughout (--bench). It reads
# the mount configuration (docs/configuration.md) that hexacu reads: --check-config shows what it takes,
# a bad line is FILE:LINE with exit 2, and the configured node ids, geometry and aux calibration are
# what the core decodes (--bench on the built-in mount under different configurations).
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
hpc="$build/hexhpc"

[ -x "$hpc" ] && ok || bad "no $hpc"
n=$(nm -C "$build/hexacu" | grep -cE ' (sim|hostsim)::')
[ "$n" -eq 0 ] && ok || bad "hexacu links $n simulation symbols"
n=$(nm -C "$hpc" | grep -cE ' (sim|hostsim)::')
[ "$n" -eq 0 ] && ok || bad "hexhpc links $n simulation symbols"
acu=$(nm -C "$hpc" | grep -E ' fw::(Controller|Servo|Acu|ModeManager|MountSetup|canopen::|tcs::)| safety::(Supervisor|SafetyMonitor)' | head -3)
[ -z "$acu" ] && ok || bad "hexhpc links ACU code: $acu"
n=$(nm -C "$hpc" | grep -c ' safety::Hpc::cycle')
[ "$n" -ge 1 ] && ok || bad "hexhpc has no safety::Hpc::cycle"

out=$("$hpc" --help 2>&1); rc=$?
[ "$rc" -eq 0 ] && grep -q "^usage: hexhpc --bus" <<<"$out" && ok || bad "--help: exit $rc: $out"
expect_bad_input "unknown option" "unknown option '--bogus'" "$hpc" --bogus 1
expect_bad_input "no --bus" "--bus CAN0,CAN1 is required" "$hpc"
expect_bad_input "one interface" "--bus needs two interfaces" "$hpc" --bus vcan0
expect_bad_input "bench count" "--bench needs a cycle count 1..200000, got 'x'" "$hpc" --bench x
expect_bad_input "duration" "--duration is not a positive number: '-1'" "$hpc" --bus a,b --duration -1
# An interface that does not exist (yet): exit 5, not a usage error (the service comes back for it);
# a kernel without CAN (this host may be one): exit 2, naming the socket call. tests/socketcan has CAN.
if /usr/bin/python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null; then
  expect_refusal 5 "no such interface" "no such CAN interface nosuchcan0: No such device (exit 5)" "$hpc" --bus nosuchcan0,nosuchcan1
else
  expect_bad_input "no CAN in the kernel" "socket(PF_CAN) for nosuchcan0" "$hpc" --bus nosuchcan0,nosuchcan1
fi

# The core on a mount slewing 40..80 deg at 0.5 deg/s: clear every cycle, no heap (the trap aborts).
out=$("$hpc" --bench 4000 2>&1); rc=$?
[ "$rc" -eq 0 ] && grep -q "^hexhpc bench: 4000 cycles, 4000 clear; cycle ns: median [0-9]*" <<<"$out" && ok \
  || bad "bench: exit $rc: $out"

# --help lists every option.
out=$("$hpc" --help 2>&1)
missing=""
for o in --config --check-config --bus --duration --rt-priority --rt-cpu --bench "-h, --help"; do
  grep -q -- "^ *$o\b" <<<"$out" || missing="$missing $o"
done
[ -z "$missing" ] && ok || bad "--help does not describe:$missing"

# --check-config of the example: exit 0 and what the HPC takes, each with its unit and FILE:LINE.
ex=docs/examples/hexacu.conf
out=$("$hpc" --check-config "$ex" 2>&1); rc=$?
want=(
  "^  can1 +can1 +$ex:17 "
  "^  encoder_nodes +0x11 0x12 0x13 0x14 0x15 0x16 .*$ex:19\$"
  "^  io_node +0x20 \(can1: inputs TPDO 0x1a0, STO output 0x220\) $ex:20\$"
  "^  geometry_file +docs/examples/mount.geometry $ex:24 +\(checked: parsed and built\)"
  "^  aux_encoder  3  ref 2.800000 m at count 326646, direction \+1, 457.6207 nm/count; count 0 = 2.650520 m  $ex:40\$"
  "^  main_encoder 6  ref 2.800000 m at count 438354, .* $ex:37\$"
  "^  leg_range_m +2.8000..6.2000 +m +$ex:48 "
  "^  el_min_deg +30 +deg +$ex:46 "
  "^  ujoint_max_deg +52 +deg +$ex:51 "
  "^  rt_cpu +1 +$ex:71"
  "^not used by the HPC \(the ACU's\): site_lat_deg "
  "^hexhpc: $ex is valid for the HPC\$"
)
miss=""
for w in "${want[@]}"; do grep -qE -- "$w" <<<"$out" || miss="$miss | $w"; done
[ "$rc" -eq 0 ] && [ -z "$miss" ] && ok || bad "--check-config $ex: exit $rc, missing:$miss; output: $out"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r docs/examples/. "$tmp/"
# One bad line: the shared parser's message with FILE:LINE, exit 2, for a key of the HPC's, a key of
# the ACU's alone (read, not used: still checked) and a limit the geometry does not allow.
sed 's/^el_min_deg 30$/el_min_deg abc/' "$ex" >"$tmp/bad.conf"
expect_bad_input "bad el_min_deg" "$tmp/bad.conf:46: el_min_deg: 'abc' is not a number" "$hpc" --check-config "$tmp/bad.conf"
expect_bad_input "bad el_min_deg (--config)" "$tmp/bad.conf:46: el_min_deg: 'abc' is not a number" "$hpc" --config "$tmp/bad.conf" --bench 10
sed 's/^aux_encoder 4 2.800000 329050 1 457.620665$/aux_encoder 4 2.800000 329050 0 457.620665/' "$ex" >"$tmp/bad.conf"
expect_bad_input "aux direction 0" "$tmp/bad.conf:41: aux_encoder: direction is +1 or -1, not 0" "$hpc" --check-config "$tmp/bad.conf"
sed 's/^log_max_bytes 100000000$/log_max_bytes 12x/' "$ex" >"$tmp/bad.conf"
expect_bad_input "bad ACU key" "$tmp/bad.conf:67: log_max_bytes: '12x' is not a whole number" "$hpc" --check-config "$tmp/bad.conf"
sed 's/^leg_range_m 2.8 6.2 /leg_range_m 2.7 6.2 /' "$ex" >"$tmp/bad.conf"
expect_bad_input "leg range outside the geometry" "$tmp/bad.conf:48: leg_range_m 2.7000..6.2000 m is outside the geometry's travel" \
  "$hpc" --check-config "$tmp/bad.conf"
sed 's/^io_node 0x20$/io_node 0x30/' "$ex" >"$tmp/bad.conf"
expect_bad_input "the HPC's own node id" "$tmp/bad.conf:20: io_node: node id 0x30 is the HPC's own" "$hpc" --check-config "$tmp/bad.conf"
sed 's/^drive_nodes 0x01 /drive_nodes 0x7f /' "$ex" >"$tmp/bad.conf"
expect_bad_input "the ACU's node id" "$tmp/bad.conf:18: drive_nodes: node id 0x7f is the ACU's" "$hpc" --check-config "$tmp/bad.conf"
expect_bad_input "no such file" "$tmp/none.conf" "$hpc" --check-config "$tmp/none.conf"

# What the core computes follows the configuration. --bench feeds the built-in mount's frames (built-in
# geometry, nominal encoders) at the configured node ids: a configuration of that mount on other node
# ids (nominal calibration: aux count 0 = 2.65 m, main count 0 = 2.70 m) is clear throughout with the
# mount's El; the example's calibration and geometry give another El; jack 3's aux encoder
# calibrated 2.5 mm off keeps STO low from the first cycle (main/aux beyond 2 mm: present in Waiting,
# which latches only position causes).
"$build/hextool" geometry >"$tmp/builtin.geometry"
sed -E -e 's/^geometry_file .*/geometry_file builtin.geometry/' \
  -e 's/^drive_nodes .*/drive_nodes 0x0a 0x0b 0x0c 0x0d 0x0e 0x0f/' \
  -e 's/^encoder_nodes .*/encoder_nodes 0x41 0x42 0x43 0x44 0x45 0x46/' -e 's/^io_node .*/io_node 0x50/' \
  -e 's/^main_encoder ([1-6]) .*/main_encoder \1 2.70 0 1 228.810333/' \
  -e 's/^aux_encoder ([1-6]) .*/aux_encoder \1 2.65 0 1 457.620665/' "$ex" >"$tmp/nominal.conf"
bench_el() { sed -nE 's/^hexhpc bench: the HPC.s El at the end ([0-9.]+) deg.*/\1/p' <<<"$1"; }
out=$("$hpc" --config "$tmp/nominal.conf" --bench 2000 2>&1); rc=$?
el_nom=$(bench_el "$out")
[ "$rc" -eq 0 ] && grep -q "^hexhpc bench: 2000 cycles, 2000 clear;" <<<"$out" && [ -n "$el_nom" ] &&
  awk -v e="$el_nom" 'BEGIN { exit !(e > 44.9999 && e < 45.0001) }' && ok \
  || bad "bench, the built-in mount on its own configuration: exit $rc: $out"
out=$("$hpc" --config "$ex" --bench 2000 2>&1); rc=$?
el_ex=$(bench_el "$out")
[ -n "$el_ex" ] && awk -v a="$el_ex" -v b="$el_nom" 'BEGIN { d = a - b; exit !(d > 0.01 || d < -0.01) }' && ok \
  || bad "bench under the example's calibration: El $el_ex deg, the same as the nominal $el_nom deg: $out"
sed -E 's/^geometry_file .*/geometry_file mount.geometry/' "$tmp/nominal.conf" >"$tmp/geom.conf"
out=$("$hpc" --config "$tmp/geom.conf" --bench 2000 2>&1); rc=$?
el_geom=$(bench_el "$out")
[ -n "$el_geom" ] && awk -v a="$el_geom" -v b="$el_nom" 'BEGIN { d = a - b; exit !(d > 0.01 || d < -0.01) }' && ok \
  || bad "bench under the example's measured geometry: El $el_geom deg, the same as the built-in's $el_nom deg: $out"
# The configured elevation limit is the HPC's: the bench slews 40..80 deg, el_min_deg 50 trips it.
sed -E 's/^el_min_deg .*/el_min_deg 50/' "$tmp/nominal.conf" >"$tmp/el50.conf"
out=$("$hpc" --config "$tmp/el50.conf" --bench 2000 2>&1); rc=$?
[ "$rc" -eq 1 ] && grep -q "state tripped$" <<<"$out" && grep -q "^hexhpc bench: first cause Elevation index -1 value 0.698[0-9]* limit 0.872665" <<<"$out" && ok \
  || bad "bench with el_min_deg 50: exit $rc: $out"
sed -E 's/^aux_encoder 3 .*/aux_encoder 3 2.6525 0 1 457.620665/' "$tmp/nominal.conf" >"$tmp/aux3.conf"
out=$("$hpc" --config "$tmp/aux3.conf" --bench 2000 2>&1); rc=$?
[ "$rc" -eq 1 ] && grep -q "^hexhpc bench: 2000 cycles, 0 clear;.* state waiting" <<<"$out" &&
  grep -q "^hexhpc bench: present at the end: MainAux$" <<<"$out" && ok \
  || bad "bench with jack 3's aux encoder 2.5 mm off: exit $rc: $out"
finish hexhpc
