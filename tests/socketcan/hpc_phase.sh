#!/bin/sh
# The HPC phase of the SocketCAN test (run by tests/socketcan/init.sh in the guest after the main phase):
# hexsim nodes --no-hpc on can2,can3, hexhpc on its own controllers can4,can5 and hexacu on can0,can1:
# three processes, each on its own controllers of the two emulated buses (tests/socketcan/init.sh).
#  a) SIGKILL of hexhpc: hexacu latches Hpc and refuses PRESET and RESET while the HPC is gone.
#  b) hexhpc restarted, two RESETs, a PRESET (a slew); SIGSTOP of hexacu during it: hexhpc stops the drives
#     (STO frame 0x220 00, NMT Stop 000#0200) on its own.
# Prints "=== hpc" and the lines tests/socketcan/check_hpc.py reads from the console.
# STATUS is answered at once (QUIT then closes); a command's reply comes from the controller a tick
# later, so it waits for its first line (2 s at most).
tcs() { printf '%s\nQUIT\n' "$1" | timeout 3 nc 127.0.0.1 7701 | head -n 1; }
cmd() { echo "$1" | timeout 2 nc 127.0.0.1 7701 | head -n 1; }
up() { n=0; while ! grep -q "$2" "$1" && [ $n -lt 600 ]; do sleep 0.1; n=$((n+1)); done; }
candump -L can0 can1 > /tmp/hlog &
hdump=$!
hexsim nodes --bus socketcan:can2,can3 --no-hpc --stowed > /tmp/hnodes.out 2>&1 &
hnodes=$!
up /tmp/hnodes.out "hexsim nodes: up"
hexhpc --bus can4,can5 > /tmp/hpc.out 2>&1 &
hpc=$!
up /tmp/hpc.out "hexhpc: up"
hexacu --bus can0,can1 --listen 127.0.0.1:7701 > /tmp/hacu.out 2>&1 &
hacu=$!
up /tmp/hacu.out "boot done"
sleep 0.5
echo "hpc: status before: $(tcs STATUS | grep -o 'safety=[A-Za-z]* cause=[A-Za-z]* hpc=[a-z]* hpc_cause=[A-Za-z]*')"
kill -9 $hpc
sleep 0.3
echo "hpc: status after kill: $(tcs STATUS | grep -o 'safety=[A-Za-z]* cause=[A-Za-z]* hpc=[a-z]* hpc_cause=[A-Za-z]*')"
echo "hpc: preset after kill: $(cmd 'PRESET 0 60 0')"
echo "hpc: reset after kill: $(cmd RESET)"
sleep 0.2
echo "hpc: status after reset: $(tcs STATUS | grep -o 'safety=[A-Za-z]* cause=[A-Za-z]* hpc=[a-z]* hpc_cause=[A-Za-z]*')"
hexhpc --bus can4,can5 > /tmp/hpc2.out 2>&1 &
hpc=$!
up /tmp/hpc2.out "waiting -> clear"
echo "hpc: restarted: $(grep -c 'clear' /tmp/hpc2.out) clear line(s)"
for i in 1 2 3; do echo "hpc: reset $i: $(cmd RESET)"; sleep 0.2; done
echo "hpc: status after resets: $(tcs STATUS | grep -o 'safety=[A-Za-z]* cause=[A-Za-z]* hpc=[a-z]* hpc_cause=[A-Za-z]*')"
echo "hpc: preset: $(cmd 'PRESET 0 60 0')"
sleep 2
echo "hpc: SIGSTOP hexacu at $(cut -d' ' -f1 /proc/uptime)"
kill -STOP $hacu
sleep 1
kill -9 $hacu
sleep 0.3
kill $hpc; kill -9 $hnodes
sleep 0.2; kill $hdump
echo "=== hpc"
cat /tmp/hpc.out /tmp/hpc2.out
grep -E "HPC|Hpc" /tmp/hacu.out | head -20
# The frames the check needs: SYNC of can0, STO outputs, NMT, the drives' TPDO 0x181.
grep -E " can0 (080|000|181)#| can1 220#" /tmp/hlog | tail -n 1500
echo "=== hpc end"
