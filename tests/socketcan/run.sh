#!/usr/bin/env bash
# make test-socketcan: boots Debian's kernel under qemu-system-x86_64 (no KVM) with a busybox initramfs,
# six emulated SJA1000 CAN controllers (QEMU kvaser_pci) on two emulated CAN buses (QEMU can-bus), the
# can/can-raw/can-dev/sja1000/kvaser_pci modules, iproute2's ip, static hexacu, hexhpc, hexsim, candump;
# runs the phases of tests/socketcan/init.sh (hexsim nodes on can2/can3 and hexacu on can0/can1 through
# boot, a Preset, a Stow and the nodes' death, hexacu running on; then both from the example
# configuration, CORR LOAD, can1 off the bus during a slew and back, the RESETs, a Preset) and
# checks the candump log and the console (tests/socketcan/check_log.py); then the HPC phase (hexhpc on
# can4/can5 as a third process, tests/socketcan/hpc_phase.sh, checked by check_hpc.py). Ends with "socketcan: N passed,
# M failed". make deps installs every part (mk/can.deps); a missing one fails the test, naming it,
# rather than skipping it.
set -u
cd "$(dirname "$0")/../.."
out=build/socketcan
skip() { echo "FAIL: socketcan: $* (make deps installs it: mk/can.deps)"; echo "socketcan: 0 passed, 1 failed"; exit 1; }
K=$(ls /lib/modules 2>/dev/null | sort -V | tail -n 1)
[ -n "$K" ] && [ -f "/boot/vmlinuz-$K" ] || skip "no linux-image-amd64 kernel in /boot"
command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 not installed"
[ -x /bin/busybox ] || [ -x /usr/bin/busybox ] || skip "busybox-static not installed"
command -v candump >/dev/null || skip "can-utils not installed"
command -v cpio >/dev/null || skip "cpio not installed"
BB=$(command -v busybox)
file -L "$BB" 2>/dev/null | grep -q "dynamically" && skip "busybox is not the static build (busybox-static)"

mkdir -p "$out"
# Static builds of the two programs in their own tree (the default build stays dynamic).
make --no-print-directory -s build/static/hexacu build/static/hexsim build/static/hexhpc >"$out/build.log" 2>&1 \
  || { cat "$out/build.log"; echo "socketcan: 0 passed, 1 failed"; exit 1; }

root=$out/root
rm -rf "$root"; mkdir -p "$root"/{bin,lib,lib64,proc,sys,dev,tmp,mod}
cp "$BB" "$root/bin/busybox"
for a in sh mount insmod sleep cat grep kill gzip base64 stty poweroff date wc head tail seq echo ps cut basename readlink nc timeout printf tr sed mkdir cp; do ln -s busybox "$root/bin/$a"; done
cp build/static/hexacu build/static/hexsim build/static/hexhpc "$root/bin/" || { echo "FAIL: socketcan: the static programs are missing"; echo "socketcan: 0 passed, 1 failed"; exit 1; }
strip "$root/bin/hexacu" "$root/bin/hexsim" "$root/bin/hexhpc"
# candump, and iproute2's ip (busybox's cannot set a CAN bitrate), with their shared libraries.
IP=$(command -v ip || echo /usr/sbin/ip)
[ -x "$IP" ] && "$IP" link help 2>&1 | grep -q "can" || skip "iproute2's ip not installed"
# ip goes to /sbin/ip, called by that path: busybox's shell runs its own applet for a bare "ip".
mkdir -p "$root/sbin"; cp "$(command -v candump)" "$root/bin/"; cp "$IP" "$root/sbin/ip"
for l in $(ldd "$(command -v candump)" "$IP" | grep -v ':$' | grep -oE '/[^ ]+' | sort -u); do mkdir -p "$root$(dirname "$l")"; cp -L "$l" "$root$l"; done
M=/lib/modules/$K/kernel
for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/sja1000/sja1000.ko \
         drivers/net/can/sja1000/kvaser_pci.ko; do
  f=$M/$m; [ -f "$f" ] || f=$(ls "$f".* 2>/dev/null | head -n 1)
  [ -f "$f" ] || skip "module $m missing"
  case "$f" in *.xz) xz -dc "$f" > "$root/mod/$(basename "$m")";; *.zst) zstd -dcq "$f" > "$root/mod/$(basename "$m")";; *) cp "$f" "$root/mod/";; esac
done
cp tests/socketcan/init.sh "$root/init"; chmod +x "$root/init"
cp tests/socketcan/hpc_phase.sh "$root/hpc_phase.sh"
cp -r docs/examples "$root/examples"  # the example configuration and the files it names
(cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1) > "$out/initramfs.gz"

rm -f "$out/console.txt" "$out/log.b64"
start=$(date +%s.%N)
# The guest clock counts instructions, so host load stretches only the wall time: a generous bound.
# Two emulated CAN buses, two SJA1000 controllers on each (PCI slots 0x10-0x13: can0..can3 in the
# guest, in slot order): can0 (hexacu) and can2 (nodes) on canbus0, can1 and can3 on canbus1.
can=(-object can-bus,id=canbus0 -object can-bus,id=canbus1)
for i in 0 1 2 3 4 5; do can+=(-device "kvaser_pci,canbus=canbus$((i % 2)),addr=0x1$i"); done
timeout 1200 qemu-system-x86_64 -machine q35 -smp 1 -icount shift=1,sleep=off -m 512 -nographic -no-reboot -kernel "/boot/vmlinuz-$K" \
  -initrd "$out/initramfs.gz" -append "console=ttyS0 quiet panic=-1" "${can[@]}" \
  -serial "file:$out/console.txt" -serial "file:$out/log.b64" -monitor none >/dev/null 2>&1
rc=$?
end=$(date +%s.%N)
echo "socketcan: qemu exit $rc, wall time $(echo "$end - $start" | bc) s"
tr -d "\r" < "$out/console.txt" | sed -n "s/.*=== controllers/=== controllers/; /^=== controllers/,/^=== end/p"
base64 -di "$out/log.b64" 2>/dev/null | gunzip -c > "$out/candump.log" 2>/dev/null
o1=$(/usr/bin/python3 tests/socketcan/check_log.py "$out/candump.log" "$out/console.txt"); rc1=$?
printf '%s\n' "$o1" | grep -v '^socketcan: [0-9]* passed'
# The HPC phase (tests/socketcan/hpc_phase.sh, docs/safety.md "Two levels"), read from the console.
o2=$(/usr/bin/python3 tests/socketcan/check_hpc.py "$out/console.txt"); rc2=$?
printf '%s\n' "$o2"
count() { printf '%s\n' "$1" | sed -n "s/^$2: \([0-9]*\) passed, \([0-9]*\) failed$/\1 \2/p" | tail -n 1; }
read -r p1 f1 <<<"$(count "$o1" socketcan)"; read -r p2 f2 <<<"$(count "$o2" socketcan-hpc)"
echo "socketcan: $(( ${p1:-0} + ${p2:-0} )) passed, $(( ${f1:-1} + ${f2:-1} )) failed"
[ "$rc1" -eq 0 ] && [ "$rc2" -eq 0 ]
