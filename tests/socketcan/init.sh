#!/bin/sh
# PID 1 of the SocketCAN test's initramfs (copied to /init by tests/socketcan/run.sh).
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
t0=$(cat /proc/uptime | cut -d' ' -f1 2>/dev/null || cat /proc/uptime)
for m in can can-raw can-dev vcan; do insmod /mod/$m.ko || echo "insmod $m failed"; done
ip link set lo up  # hexacu serves its TCS on 127.0.0.1:7700
for i in 0 1; do ip link add dev vcan$i type vcan; ip link set vcan$i up; done
candump -L vcan0 vcan1 > /tmp/log &
dump=$!
hexsim nodes --bus socketcan:vcan0,vcan1 > /tmp/nodes.out 2>&1 &
nodes=$!
# hexacu starts once the nodes are on the bus (bounded: 60 s of guest time).
n=0; while ! grep -q "hexsim nodes: up" /tmp/nodes.out && kill -0 $nodes 2>/dev/null && [ $n -lt 600 ]; do sleep 0.1; n=$((n+1)); done
hexacu --bus vcan0,vcan1 --sequence preset:30:88:0,stow > /tmp/acu.out 2>&1 &
acu=$!
# Wait for the stow to start, let it run 2 s, then kill the nodes.
n=0; while ! grep -q "command 1 submitted" /tmp/acu.out && kill -0 $acu 2>/dev/null && [ $n -lt 600 ]; do sleep 0.1; n=$((n+1)); done
sleep 2
echo "killing nodes at $(cat /proc/uptime)" >> /tmp/acu.out
kill -9 $nodes
n=0; while kill -0 $acu 2>/dev/null && [ $n -lt 50 ]; do sleep 0.1; n=$((n+1)); done
kill $acu 2>/dev/null
wait $acu; echo "hexacu exit $?" >> /tmp/acu.out
sleep 0.2; kill $dump
echo "=== acu"; cat /tmp/acu.out; echo "=== nodes"; cat /tmp/nodes.out; echo "=== uptime $(cat /proc/uptime)"; echo "=== end"
# The HPC phase: its own processes, log and checks (tests/socketcan/hpc_phase.sh, check_hpc.py).
sh /hpc_phase.sh
gzip -1 /tmp/log
stty -F /dev/ttyS1 raw -echo 2>/dev/null
base64 /tmp/log.gz > /dev/ttyS1
sleep 0.5
poweroff -f
