#!/bin/sh
# PID 1 of the SocketCAN test's initramfs (copied to /init by tests/socketcan/run.sh). Six SJA1000
# controllers (QEMU kvaser_pci) on two emulated CAN buses: can0, can2, can4 on bus 0 (the drives),
# can1, can3, can5 on bus 1 (encoders, I/O, sensors); hexacu on can0,can1, `hexsim nodes` on can2,can3
# and, in the HPC phase, hexhpc on can4,can5, so every frame crosses QEMU's emulated wire. The test is a list of phases (PHASES, at the end): each is one
# shell function phase_NAME; its output goes to /tmp/NAME.out and is printed between "=== NAME" and the
# next "===" line. A new phase is one function and one word in PHASES.
export PATH=/bin
IP=/sbin/ip  # iproute2's (busybox's ip cannot set a CAN bitrate)
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
up() { cut -d' ' -f1 /proc/uptime; }
# wait_for FILE TEXT PID [TENTHS]: until FILE contains TEXT, PID has exited, or TENTHS x 0.1 s of guest
# time (default 600: 60 s) have passed.
wait_for() {
  n=0; while ! grep -q "$2" "$1" 2>/dev/null && kill -0 "$3" 2>/dev/null && [ $n -lt "${4:-600}" ]; do sleep 0.1; n=$((n+1)); done
}
# wait_exit PID TENTHS: until PID has exited (SIGKILL after TENTHS x 0.1 s); its status in $rc.
wait_exit() {
  n=0; while kill -0 "$1" 2>/dev/null && [ $n -lt "$2" ]; do sleep 0.1; n=$((n+1)); done
  kill -9 "$1" 2>/dev/null; wait "$1"; rc=$?
}
# tcs COMMAND: one TCS command to hexacu on 127.0.0.1:7700, its reply line (QUIT 0.5 s later: a
# controller command is answered when the controller took it, a tick or more after it arrived).
tcs() { { printf '%s\n' "$1"; sleep 0.5; printf 'QUIT\n'; } | timeout 5 nc 127.0.0.1 7700 | head -n 1; }
# can_setup IFACE: "IFACE: bitrate B restart-ms R state S" (ip -details).
can_setup() {
  $IP -details link show "$1" | awk -v n="$1" '/can state/ { st = $3; for (i = 1; i <= NF; i++) if ($i == "restart-ms") r = $(i + 1) }
    /bitrate/ { for (i = 1; i <= NF; i++) if ($i == "bitrate") b = $(i + 1) } END { print n ": bitrate " b " restart-ms " r " state " st }'
}
# can_state IFACE: "state S (berr-counter tx N rx M) restarts R bus-errors E bus-off B" (ip -details -statistics).
can_state() {
  $IP -details -statistics link show "$1" | awk '/can state/ { s = $0; sub(/.*can state /, "", s); sub(/ restart-ms.*/, "", s) }
    /re-started/ { getline; r = $1; e = $2; b = $6 } END { print "state " s " restarts " r " bus-errors " e " bus-off " b }'
}
start_nodes() {
  hexsim nodes --bus socketcan:can2,can3 > /tmp/nodes.out 2>&1 &
  nodes=$!
  wait_for /tmp/nodes.out "hexsim nodes: up" $nodes
}

# The controllers, brought up as on the mount: 1 Mbit/s, restart 100 ms after a bus-off.
phase_controllers() {
  for m in can can-raw can-dev sja1000 kvaser_pci; do insmod /mod/$m.ko || echo "insmod $m failed"; done
  $IP link set lo up  # hexacu serves its TCS on 127.0.0.1:7700
  for i in 0 1 2 3 4 5; do
    echo "can$i at $(basename "$(readlink /sys/class/net/can$i/device)") driver $(basename "$(readlink /sys/class/net/can$i/device/driver)")"
    $IP link set can$i type can bitrate 1000000 restart-ms 100 && $IP link set can$i up || echo "can$i: bring-up failed"
    can_setup can$i
  done
  # An interface that does not exist (a USB adapter not yet enumerated): exit 5, on which the units
  # start the service again (Restart=), not a usage error's 2.
  hexacu --bus nosuch0,nosuch1 --listen off; echo "hexacu without its interface: exit $?"
  hexhpc --bus nosuch0,nosuch1; echo "hexhpc without its interface: exit $?"
}

# hexsim nodes, then hexacu through boot, enable, a Preset and a Stow; 2 s into the Stow the nodes
# are killed: hexacu must report the heartbeat loss, stop the mount and keep running (ride-through),
# its STATUS showing the fault and the buses.
phase_sequence() {
  start_nodes
  hexacu --bus can0,can1 --sequence preset:30:88:0,stow > /tmp/acu.out 2>&1 &
  acu=$!
  wait_for /tmp/acu.out "command 1 submitted" $acu
  sleep 2
  echo "killing nodes at $(up)" >> /tmp/acu.out
  kill -9 $nodes; wait $nodes 2>/dev/null
  sleep 1
  kill -0 $acu 2>/dev/null && echo "hexacu running 1 s after the nodes died"
  echo "status: $(status)"
  wait_exit $acu 0; echo "hexacu stopped"
  cat /tmp/acu.out
}

# status: the STATUS fields of the fault, the buses and the corrections.
status() {
  tcs STATUS | grep -o ' mode=[a-z]*\| act=[^ ]*\| corr=[^ ]*\| corr_arcsec=[^ ]*\| safety=[A-Za-z]*\| cause=[A-Za-z]*\| hpc=[a-z]*\| can=[a-z,]*' | tr -d '\n' | sed 's/^ //'
}
# wait_status TEXT TENTHS: until STATUS contains TEXT (TENTHS x 0.1 s of guest time at most).
wait_status() {
  n=0; while ! status | grep -q -- "$1" && [ $n -lt "$2" ]; do sleep 0.1; n=$((n+1)); done
}

# hexacu from the example configuration (docs/examples/hexacu.conf in a copy whose loop CPU and log
# directory fit this one-CPU guest) against hexsim nodes simulating the same mount; its correction set
# loaded and switched on, then CORR LOAD of a second set over the TCS. Then the ride-through: a Preset,
# and in its slew hexacu's can1 controller taken off the bus (ip link set can1 down: QEMU's SJA1000
# cannot go bus-off, docs/can.md "Bus-off under QEMU"): the fault latched, hexacu running, RESET refused
# while can1 is down; can1 up (the driver's start, as a restart-ms restart), RESET over the TCS boots the
# lost nodes again, the latch clears once they are operational, and a Preset completes.
phase_ridethrough() {
  mkdir -p /tmp/cfg /tmp/hexacu-log && cp -r /examples/* /tmp/cfg/
  sed -e 's/^rt_cpu .*/rt_cpu 0/' -e 's#^log_dir .*#log_dir /tmp/hexacu-log#' /examples/hexacu.conf > /tmp/cfg/hexacu.conf
  sed 's/^ie_arcsec .*/ie_arcsec -34.7/' /examples/sets/example.corr > /tmp/cfg/sets/shifted.corr
  hexsim nodes --bus socketcan:can2,can3 --config /tmp/cfg/hexacu.conf > /tmp/nodes.out 2>&1 &
  nodes=$!
  wait_for /tmp/nodes.out "hexsim nodes: up" $nodes
  hexacu --config /tmp/cfg/hexacu.conf > /tmp/acu2.out 2>&1 &
  acu=$!
  wait_for /tmp/acu2.out "control to the TCS" $acu
  echo "status configured: $(status)"
  echo "corr load: $(tcs 'CORR LOAD /tmp/cfg/sets/shifted.corr')"
  sleep 0.3
  echo "status loaded: $(status)"
  echo "restart of a running controller: $($IP link set can1 type can restart 2>&1)"
  echo "preset 1: $(tcs 'PRESET 0 85 0')"
  sleep 1
  echo "can1 down at $(up)"
  $IP link set can1 down
  sleep 0.5
  echo "status off: $(status)"
  echo "reset off: $(tcs RESET)"
  kill -0 $acu 2>/dev/null && echo "hexacu running with can1 down"
  echo "can3 alone on bus 1: $(can_state can3)"
  echo "can1 up at $(up)"
  $IP link set can1 up
  sleep 0.5
  echo "status back: $(status)"
  echo "reset back: $(tcs RESET)"
  wait_status "safety=Normal" 50
  echo "status reset: $(status)"
  # One RESET: the drives the HPC's STO left in Fault are judged once their fault reset is acknowledged.
  echo "can1 restarted: $(can_state can1)"
  echo "preset 2: $(tcs 'PRESET 0 85 0')"
  sleep 0.5
  wait_status "mode=hold" 200
  echo "status preset 2: $(status)"
  kill -0 $acu 2>/dev/null && echo "hexacu running at the end"
  # systemctl stop: SIGTERM, the drives quick-stopped, every node stopped, exit 0 (5 s bound).
  kill -TERM $acu; wait_exit $acu 50; echo "hexacu after SIGTERM: exit $rc"
  kill -9 $nodes; wait $nodes 2>/dev/null
  echo "hexacu:"; cat /tmp/acu2.out
  echo "nodes:"; cat /tmp/nodes.out
}

# The candump of one phase: hexacu's can0 and can1 and the SYNC/NMT frames of the nodes' can2, can3.
dump_start() { candump -D -L can0 can1 can2,080:7FF,000:7FF can3,080:7FF,000:7FF > /tmp/$1.log & dump=$!; }
dump_stop() { sleep 0.2; kill $dump; wait $dump 2>/dev/null; }

PHASES="controllers sequence ridethrough"
for p in $PHASES; do
  echo "=== $p at $(up)" > /tmp/$p.out
  [ $p = controllers ] || dump_start $p
  phase_$p >> /tmp/$p.out 2>&1
  [ $p = controllers ] || dump_stop
done
for p in $PHASES; do cat /tmp/$p.out; [ $p = controllers ] || { echo "=== log $p"; cat /tmp/$p.log; } >> /tmp/log; done
# The HPC phase after the main log is closed (it has a log of its own): tests/socketcan/hpc_phase.sh.
sh /hpc_phase.sh
echo "=== uptime $(up)"; echo "=== end"
gzip -1 /tmp/log
stty -F /dev/ttyS1 raw -echo 2>/dev/null
base64 /tmp/log.gz > /dev/ttyS1
sleep 0.5
poweroff -f
