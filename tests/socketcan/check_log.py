#!/usr/bin/python3
"""Checks the candump log and the console of the SocketCAN test (tests/socketcan/run.sh, init.sh): the
controllers (SJA1000s, QEMU kvaser_pci, 1 Mbit/s, restart-ms 100), frames crossing the emulated
buses, then per hexacu run: run 1 (phase sequence) NMT/SDO boot sequence, SYNC period and jitter, PDO
contents (commanded velocities vs reported positions), the stop after the nodes die; run 2 (phase
busoff) can1 taken off the bus: hexacu reports it and stops, the restarted controller carries frames;
run 3 (phase restart) hexacu boots again and serves the TCS. Prints figures and the summary line
"socketcan: N passed, M failed"."""
import re, statistics, sys

log, console = sys.argv[1], sys.argv[2]
passed = failed = 0
def check(ok, what):
    global passed, failed
    if ok: passed += 1
    else: failed += 1; print("FAIL:", what)

all_frames = []  # (t, iface, id, bytes)
for line in open(log, errors="replace"):
    m = re.match(r"\((\d+\.\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$", line.strip())
    if m: all_frames.append((float(m.group(1)), m.group(2), int(m.group(3), 16), bytes.fromhex(m.group(4))))
all_frames.sort(key=lambda f: f[0])
check(len(all_frames) > 1000, "log has frames (%d)" % len(all_frames))
con = open(console, errors="replace").read().replace("\r", "")
# The console's phases: "=== NAME at UPTIME" up to the next "===" line.
phase = {}
for m in re.finditer(r"=== (\w+) at [0-9.]+\n(.*?)(?=^===)", con, re.S | re.M):  # the first may follow kernel text
    phase[m.group(1)] = m.group(2)
for name in ("controllers", "sequence", "busoff", "restart"):
    check(name in phase, "phase %s ran (its output on the console)" % name)
if not all_frames or len(phase) < 4:
    print("socketcan: %d passed, %d failed" % (passed, failed + 1)); sys.exit(1)

# 0. The controllers: slot order gives can0..can3, each an SJA1000 behind kvaser_pci, brought up at
# 1 Mbit/s with restart-ms 100; frames sent by hexacu's controllers reach the nodes' ones (the
# candump of can2/can3 keeps SYNC and NMT only).
ctl = phase["controllers"]
for i in range(4):
    check(re.search(r"^can%d at 0000:00:1%d\.0 driver kvaser_pci$" % (i, i), ctl, re.M), "can%d is the kvaser_pci in slot 0x1%d" % (i, i))
    check(re.search(r"^can%d: bitrate 1000000 restart-ms 100 state ERROR-ACTIVE$" % i, ctl, re.M), "can%d up at 1 Mbit/s, restart-ms 100, error active" % i)
check("bring-up failed" not in ctl and "insmod" not in ctl, "modules loaded and controllers up")
for a, b in (("can0", "can2"), ("can1", "can3")):
    na = sum(1 for f in all_frames if f[1] == a and f[2] == 0x80)
    nb = sum(1 for f in all_frames if f[1] == b and f[2] == 0x80)
    print("socketcan: SYNC sent on %s %d, received on %s %d" % (a, na, b, nb))
    check(na > 1000 and na == nb, "every SYNC of %s crossed the emulated bus to %s (%d, %d)" % (a, b, na, nb))

# The hexacu runs: each starts with its NMT reset communication on can0.
starts = [f[0] - 0.001 for f in all_frames if f[1] == "can0" and f[2] == 0 and f[3] == b"\x82\x00"]
check(len(starts) == 3, "three hexacu runs on the bus (%d NMT resets)" % len(starts))
if len(starts) != 3:
    print("socketcan: %d passed, %d failed" % (passed, failed)); sys.exit(1)
# Run 1 ends with its NMT stop all (the nodes are dead; what follows is run 2's nodes starting), run 2
# runs until run 3's reset (its controller's restart comes after hexacu's exit).
stop1 = [f[0] for f in all_frames if f[1] == "can0" and f[2] == 0 and f[3] == b"\x02\x00" and starts[0] < f[0] < starts[1]]
bounds = [all_frames[0][0], (stop1[0] if stop1 else starts[1]) + 0.001, starts[2], all_frames[-1][0] + 1]
runs = [[f for f in all_frames if bounds[k] <= f[0] < bounds[k + 1]] for k in range(3)]

# Run 1 (phase sequence).
frames = runs[0]
con = phase["sequence"]
t0 = frames[0][0]
can0 = [f for f in frames if f[1] == "can0"]
can1 = [f for f in frames if f[1] == "can1"]

# 1. Boot: reset communication, mode CSV written to each drive, every node started.
check(any(f[2] == 0 and f[3] == b"\x82\x00" for f in can0), "NMT reset communication on can0")
for n in range(1, 7):
    check(any(f[2] == 0x600 + n and f[3][:5] == bytes([0x2F, 0x60, 0x60, 0x00, 0x09]) for f in can0), "0x6060 = 9 to drive %d" % n)
    check(any(f[2] == 0x580 + n and f[3][:4] == bytes([0x60, 0x60, 0x60, 0x00]) for f in can0), "drive %d acknowledged 0x6060" % n)
    check(any(f[2] == 0 and f[3] == bytes([1, n]) for f in can0), "NMT start drive %d" % n)
for n in list(range(0x11, 0x17)) + [0x20, 0x21]:
    check(any(f[2] == 0 and f[3] == bytes([1, n]) for f in can1), "NMT start node 0x%02X on can1" % n)
sdo = sum(1 for f in frames if 0x601 <= f[2] <= 0x67F)
print("socketcan: boot: %d SDO requests, first SYNC at %.3f s" % (sdo, next(f[0] for f in can0 if f[2] == 0x80) - t0))

# 2. SYNC period on can0 while the nodes were alive.
last_hb = max(f[0] for f in can0 if 0x701 <= f[2] <= 0x706)
syncs = [f[0] for f in can0 if f[2] == 0x80 and f[0] <= last_hb]
d = [(b - a) * 1e3 for a, b in zip(syncs, syncs[1:])]
mean = statistics.mean(d); sd = statistics.pstdev(d)
p99 = sorted(abs(x - 5.0) for x in d)[int(0.99 * len(d))]
print("socketcan: SYNC period mean %.4f ms, jitter sd %.3f ms, p99 |dev| %.3f ms, max %.3f ms (%d periods)" % (mean, sd, p99, max(d), len(d)))
check(abs(mean - 5.0) < 0.5, "SYNC mean period 5 ms within 10 %% (%.4f; missed ticks under emulation raise it)" % mean)
per_cycle = len([f for f in frames if f[1] in ("can0", "can1") and syncs[0] <= f[0] <= syncs[-1]]) / max(1, len(syncs))
print("socketcan: frames per 5 ms cycle (both buses): %.1f" % per_cycle)

# 3. PDOs: drive 1's commanded velocity (RPDO 0x201) integrates to its reported position (TPDO 0x181).
mpc = 0.020 / 10.67 / 8192
rp = [(f[0], int.from_bytes(f[3][0:2], "little"), int.from_bytes(f[3][2:6], "little", signed=True)) for f in can0 if f[2] == 0x201 and len(f[3]) == 7]
tp = [(f[0], int.from_bytes(f[3][0:2], "little"), int.from_bytes(f[3][2:6], "little", signed=True)) for f in can0 if f[2] == 0x181 and len(f[3]) == 7]
moving = [r for r in rp if r[1] & 0x0F == 0x0F and r[2] != 0]
check(len(moving) > 100, "RPDOs with Enable operation and a velocity (%d)" % len(moving))
check(any(t[1] & 0x6F == 0x27 for t in tp), "TPDO statusword Operation enabled")
if moving:
    a, b = moving[0][0], moving[-1][0]
    cmd = sum(r[2] for r in rp if a <= r[0] <= b) * 0.005
    p = [t for t in tp if a <= t[0] <= b + 0.01]
    moved = p[-1][2] - p[0][2]
    print("socketcan: drive 1: commanded %.0f counts, reported %.0f counts (%.1f mm)" % (cmd, moved, moved * mpc * 1e3))
    check(abs(moved) > 1000 and abs(moved - cmd) < 0.05 * abs(cmd) + 500, "reported positions follow the commanded velocities")
    check(max(abs(r[2]) for r in rp) * mpc <= 0.0201, "velocities within 20 mm/s")

# 4. After the nodes die: hexacu reports the loss and stops within three heartbeat periods (150 ms).
last_node = max(f[0] for f in frames if 0x181 <= f[2] <= 0x1A0 or 0x701 <= f[2] <= 0x720)
stop = [f[0] for f in can0 if f[2] == 0 and f[3] == b"\x02\x00" and f[0] > last_node]
qs = [f[0] for f in can0 if f[2] == 0x201 and f[0] > last_node and int.from_bytes(f[3][0:2], "little") == 0x0002]
check("heartbeat lost" in con and "hexacu exit 3" in con, "hexacu reported the heartbeat loss and exited 3")
check("hexacu: TCS interface on 127.0.0.1:7700" in con, "hexacu served its TCS on 127.0.0.1:7700 by default")
if stop:
    lat = (stop[0] - last_node) * 1e3
    print("socketcan: last node frame -> NMT stop all: %.1f ms (quick stop RPDO at %.1f ms)" % (lat, ((qs[0] - last_node) * 1e3) if qs else -1))
    check(lat <= 150 + 25, "stopped within three heartbeat periods (%.1f ms)" % lat)
else:
    check(False, "NMT stop after the nodes died")
m = re.search(r"boot done in ([0-9.]+) s", con)
if m: print("socketcan: CANopen boot (reset to all operational) %s s" % m.group(1))

# Run 2 (phase busoff): hexacu's can1 controller taken off the bus (ip link set can1 down) while hexacu
# runs under TCS control. QEMU's SJA1000 cannot go bus-off (docs/can.md, "Bus-off under QEMU"): this is
# the nearest state the emulation gives, a controller that neither sends nor receives.
frames = runs[1]
con = phase["busoff"]
# hexacu's NMT stop all on can0 marks its reaction; can1's last frame before it is the moment can1
# left the bus, its first frame after it the restarted controller's.
stop = [f[0] for f in frames if f[1] == "can0" and f[2] == 0 and f[3] == b"\x02\x00"]
check(len(stop) > 0, "hexacu sent NMT stop all on can0 after can1 left the bus")
t_stop = stop[0] if stop else frames[-1][0]
before = [f[0] for f in frames if f[1] == "can1" and f[0] < t_stop]
after = [f for f in frames if f[1] == "can1" and f[0] > t_stop]
t_down = before[-1] if before else t_stop
if stop:
    lat = (t_stop - t_down) * 1e3
    print("socketcan: can1 off the bus -> NMT stop all on can0: %.1f ms" % lat)
    check(lat <= 60, "NMT stop on can0 within 60 ms of can1 leaving the bus (%.1f ms)" % lat)
check(re.search(r"^hexacu: .* can1 node 17 bus off$", con, re.M) and re.search(r"^hexacu: .* can1 node 33 bus off$", con, re.M),
      "hexacu reported every can1 node lost by bus-off")
check("hexacu exit 3" in con, "hexacu stopped with exit 3 (node lost)")
check(re.search(r"^tcs before: OK STATUS ", con, re.M), "hexacu answered STATUS over the TCS before can1 left the bus")
gap = (after[0][0] - t_down) if after else 0
print("socketcan: can1 off the bus for %.1f ms" % (gap * 1e3))
check(gap > 0.05, "can1 silent while off the bus (%.1f ms)" % (gap * 1e3))
check(any(0x711 <= f[2] <= 0x721 for f in after), "the restarted can1 receives the nodes' frames again")
check(re.search(r"^can3 alone on bus 1: state ERROR-ACTIVE \(berr-counter tx 0 rx 0\) restarts 0 bus-errors 0 bus-off 0$", con, re.M),
      "can3, alone on its bus and unacknowledged, stays error active with zero error counters (no emulated ACK)")
check(re.search(r"^can1 restarted: state ERROR-ACTIVE .* bus-off 0$", con, re.M), "can1 after the restart: error active, no bus-off counted")

# Run 3 (phase restart): hexacu started again, as the service's Restart=on-failure does.
frames = runs[2]
con = phase["restart"]
for n in list(range(0x11, 0x17)) + [0x20, 0x21]:
    check(any(f[1] == "can1" and f[2] == 0 and f[3] == bytes([1, n]) for f in frames), "run 3: NMT start node 0x%02X on the restarted can1" % n)
check(any(f[1] == "can1" and f[2] == 0x711 for f in frames), "run 3: heartbeats of node 0x11 on can1")
check("control to the TCS: ok" in con, "run 3: control to the TCS")
check(re.search(r"^tcs PING: OK PONG", con, re.M), "run 3: PING over the TCS")
check(re.search(r"^tcs RESET 2: OK RESET", con, re.M), "run 3: RESET over the TCS (the second: the first clears the HPC tripped by run 2)")
check(re.search(r"^tcs STATUS: safety=Normal cause=None hpc=clear$", con, re.M), "run 3: after the RESETs both levels are clear")
check("hexacu exit 0" in con, "run 3: hexacu exit 0 at the end of --duration")
print("socketcan: %d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
