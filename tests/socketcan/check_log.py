#!/usr/bin/python3
"""Checks the candump logs and the console of the SocketCAN test (tests/socketcan/run.sh, init.sh): the
controllers (SJA1000s, QEMU kvaser_pci, 1 Mbit/s, restart-ms 100), frames crossing the emulated
buses, then per phase (each has its own candump, after a line "=== log NAME"): sequence (hexacu --bus)
NMT/SDO boot sequence, SYNC period and jitter, PDO contents (commanded velocities vs reported
positions), the stop after the nodes die and hexacu running on; ridethrough (hexacu --config of the
example configuration) the correction set and CORR LOAD in STATUS, can1 taken off the bus: the fault
latched, the mount stopped, RESET refused, then back, RESET: the lost nodes booted again (NMT, SDOs,
start), the latch cleared, a Preset completed. Prints figures and the summary line
"socketcan: N passed, M failed"."""
import re, statistics, sys

log, console = sys.argv[1], sys.argv[2]
passed = failed = 0
def check(ok, what):
    global passed, failed
    if ok: passed += 1
    else: failed += 1; print("FAIL:", what)

all_frames = []  # (t, iface, id, bytes)
seg = {}  # phase -> its frames
name = None
for line in open(log, errors="replace"):
    if line.startswith("=== log "):
        name = line.split()[2]; seg[name] = []; continue
    m = re.match(r"\((\d+\.\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$", line.strip())
    if m:
        f = (float(m.group(1)), m.group(2), int(m.group(3), 16), bytes.fromhex(m.group(4)))
        all_frames.append(f)
        if name: seg[name].append(f)
all_frames.sort(key=lambda f: f[0])
for v in seg.values(): v.sort(key=lambda f: f[0])
check(len(all_frames) > 1000, "log has frames (%d)" % len(all_frames))
con = open(console, errors="replace").read().replace("\r", "")
# The console's phases: "=== NAME at UPTIME" up to the next "===" line.
phase = {}
for m in re.finditer(r"=== (\w+) at [0-9.]+\n(.*?)(?=^===)", con, re.S | re.M):  # the first may follow kernel text
    phase[m.group(1)] = m.group(2)
for name in ("controllers", "sequence", "ridethrough"):
    check(name in phase, "phase %s ran (its output on the console)" % name)
for name in ("sequence", "ridethrough"):
    check(len(seg.get(name, [])) > 1000, "phase %s has its candump (%d frames)" % (name, len(seg.get(name, []))))
if not all_frames or len(phase) < 3 or len(seg) < 2:
    print("socketcan: %d passed, %d failed" % (passed, failed + 1)); sys.exit(1)

# 0. The controllers: slot order gives can0..can3, each an SJA1000 behind kvaser_pci, brought up at
# 1 Mbit/s with restart-ms 100; frames sent by hexacu's controllers reach the nodes' ones (the
# candump of can2/can3 keeps SYNC and NMT only).
ctl = phase["controllers"]
for i in range(4):
    check(re.search(r"^can%d at 0000:00:1%d\.0 driver kvaser_pci$" % (i, i), ctl, re.M), "can%d is the kvaser_pci in slot 0x1%d" % (i, i))
    check(re.search(r"^can%d: bitrate 1000000 restart-ms 100 state ERROR-ACTIVE$" % i, ctl, re.M), "can%d up at 1 Mbit/s, restart-ms 100, error active" % i)
check("bring-up failed" not in ctl and "insmod" not in ctl, "modules loaded and controllers up")
for prog in ("hexacu", "hexhpc"):
    check(re.search(r"^%s: no such CAN interface nosuch0: No such device \(exit 5\)$" % prog, ctl, re.M) and
          re.search(r"^%s without its interface: exit 5$" % prog, ctl, re.M),
          "%s without its CAN interface: one line naming it, exit 5 (the service retries)" % prog)
for a, b in (("can0", "can2"), ("can1", "can3")):
    na = sum(1 for f in all_frames if f[1] == a and f[2] == 0x80)
    nb = sum(1 for f in all_frames if f[1] == b and f[2] == 0x80)
    print("socketcan: SYNC sent on %s %d, received on %s %d" % (a, na, b, nb))
    check(na > 1000 and na == nb, "every SYNC of %s crossed the emulated bus to %s (%d, %d)" % (a, b, na, nb))

# Phase sequence.
frames = seg["sequence"]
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

# 4. After the nodes die: hexacu reports the loss, stops every lost node (NMT stop) within three
# heartbeat periods (150 ms), and keeps running with the fault latched (ride-through).
last_node = max(f[0] for f in frames if 0x181 <= f[2] <= 0x1A0 or 0x701 <= f[2] <= 0x720)
stop = [f[0] for f in can0 if f[2] == 0 and len(f[3]) == 2 and f[3][0] == 0x02 and f[0] > last_node]
qs = [f[0] for f in can0 if f[2] == 0x201 and f[0] > last_node and int.from_bytes(f[3][0:2], "little") == 0x0002]
check("heartbeat lost" in con, "hexacu reported the heartbeat loss")
check("hexacu running 1 s after the nodes died" in con and "hexacu: exit" not in con, "hexacu kept running after the nodes died")
check(re.search(r"^status: .* safety=Fault cause=[A-Za-z]+ .*can=lost,lost", con, re.M), "STATUS: the fault latched, both buses' nodes lost")
check("hexacu: TCS interface on 127.0.0.1:7700" in con, "hexacu served its TCS on 127.0.0.1:7700 by default")
syncs_after = [f[0] for f in can0 if f[2] == 0x80 and f[0] > last_node + 0.5]
check(len(syncs_after) > 100, "hexacu kept cycling on can0 after the loss (%d SYNCs)" % len(syncs_after))
if stop:
    lat = (stop[0] - last_node) * 1e3
    print("socketcan: last node frame -> first NMT stop: %.1f ms (quick stop RPDO at %.1f ms)" % (lat, ((qs[0] - last_node) * 1e3) if qs else -1))
    check(lat <= 150 + 25, "lost nodes stopped within three heartbeat periods (%.1f ms)" % lat)
else:
    check(False, "NMT stop after the nodes died")
m = re.search(r"boot done in ([0-9.]+) s", con)
if m: print("socketcan: CANopen boot (reset to all operational) %s s" % m.group(1))

# Phase ridethrough: hexacu from the example configuration (a copy: loop CPU 0, logs in /tmp), its set
# loaded at boot, CORR LOAD of a second set; then can1 off the bus during a slew and the ride-through.
frames = seg["ridethrough"]
con = phase["ridethrough"]
def field(line, key):
    m = re.search(r"^%s: .*? %s=(\S+)" % (line, key), con, re.M)
    return m.group(1) if m else None
check(re.search(r"^hexacu: correction set /tmp/cfg/sets/example.corr \(generation \d+\)$", con, re.M),
      "hexacu loaded the configuration's correction set at boot")
corr = field("status configured", "corr")
check(corr not in (None, "0x00"), "STATUS: the set's corrections switched on (corr=%s)" % corr)
check(re.search(r"^corr load: OK CORR LOAD /tmp/cfg/sets/shifted.corr", con, re.M), "CORR LOAD over the TCS accepted")
ca, cb = field("status configured", "corr_arcsec"), field("status loaded", "corr_arcsec")
if ca and cb:
    a = [float(x) for x in ca.split(",")]; b = [float(x) for x in cb.split(",")]
    print("socketcan: corr_arcsec (refraction dEl, OT dAz, OT dEl, IT dAz, IT dEl, model dAz, model dEl) before CORR LOAD %s, after %s" % (ca, cb))
    check(abs(b[6] - a[6]) > 20, "CORR LOAD changed the model dEl in STATUS (the second set's IE 30 arcsec larger: %.2f -> %.2f)" % (a[6], b[6]))
else:
    check(False, "corr_arcsec in STATUS before and after CORR LOAD")
check(re.search(r"^restart of a running controller: RTNETLINK answers: (Invalid argument|Device or resource busy)$", con, re.M),
      "ip link set can1 type can restart refused (the kernel restarts by hand only a bus-off controller without restart-ms)")
check(re.search(r"^preset 1: OK PRESET", con, re.M), "PRESET accepted before the fault")
can0 = [f for f in frames if f[1] == "can0"]
can1 = [f for f in frames if f[1] == "can1"]
# can1 off the bus: the longest silence of hexacu's can1 (it sends a SYNC every 5 ms while up).
t1 = [f[0] for f in can1]
gaps = sorted(((b - a, a, b) for a, b in zip(t1, t1[1:])), reverse=True)
gap, t_down, t_up = gaps[0] if gaps else (0, 0, 0)
print("socketcan: can1 off the bus for %.1f ms" % (gap * 1e3))
check(gap > 0.5, "can1 silent while off the bus (%.1f ms)" % (gap * 1e3))
check(re.search(r"^hexacu: .* can1 node 17 bus off$", con, re.M) and re.search(r"^hexacu: .* can1 node 33 bus off$", con, re.M),
      "hexacu reported every can1 node lost by the bus going down")
check(re.search(r"^status off: .* safety=Fault .*can=[a-z]+,off", con, re.M), "STATUS with can1 down: the fault latched, can1 off")
check(re.search(r"^reset off: ERR \d+ RESET refused by the controller: fault reset refused: a CAN bus with lost nodes is off or down: can1 bus off", con, re.M),
      "RESET refused while can1 is down, naming the bus")
# Its one exit is the SIGTERM's at the end (below), not the fault's.
check("hexacu running with can1 down" in con and "hexacu running at the end" in con and
      re.findall(r"^hexacu: (SIGTERM: drives stopped|exit \d+)", con, re.M) == ["SIGTERM: drives stopped", "exit 0"],
      "hexacu kept running through the fault and the recovery")
# The mount stopped: every drive's reported position (TPDO 0x181-0x186) constant from some time on.
def last_move(t_from, t_to):
    last = t_from
    for n in range(1, 7):
        p = [(f[0], f[3][2:6]) for f in can0 if f[2] == 0x180 + n and t_from <= f[0] <= t_to and len(f[3]) == 7]
        for (ta, a), (tb, b) in zip(p, p[1:]):
            if a != b: last = max(last, tb)
    return last
moving_before = any(f[2] == 0x201 and f[0] < t_down and int.from_bytes(f[3][2:6], "little", signed=True) != 0 for f in can0)
check(moving_before, "drive 1 commanded a velocity before the fault (the mount slewing)")
t_still = last_move(t_down, t_up)
print("socketcan: can1 off the bus -> the mount stopped (last drive position change on can0): %.1f ms" % ((t_still - t_down) * 1e3))
check(t_up > t_still and t_still - t_down < 1.0, "the mount stopped within 1 s of can1 leaving the bus (%.1f ms)" % ((t_still - t_down) * 1e3))
check(re.search(r"^status back: .*can=[a-z]+,lost", con, re.M), "STATUS with can1 back: its nodes still lost")
check(re.search(r"^reset back: OK RESET", con, re.M), "RESET accepted once can1 is back")
after = [f for f in can1 if f[0] > t_up]
rst = [f[0] for f in after if f[2] == 0 and f[3] == b"\x82\x00"]
check(len(rst) == 1, "the RESET's NMT reset communication to all on can1 (%d)" % len(rst))
t_rst = rst[0] if rst else t_up
for n in list(range(0x11, 0x17)) + [0x20, 0x21]:
    check(any(f[2] == 0x600 + n for f in after if f[0] > t_rst), "boot SDOs to node 0x%02X on can1 after the RESET" % n)
    check(any(f[2] == 0 and f[3] == bytes([1, n]) for f in after if f[0] > t_rst), "NMT start node 0x%02X on can1 after the RESET" % n)
starts = [f[0] for f in after if f[2] == 0 and len(f[3]) == 2 and f[3][0] == 1 and f[0] > t_rst]
en = [f[0] for f in can0 if f[2] == 0x201 and f[0] > t_rst and int.from_bytes(f[3][0:2], "little") & 0x0F == 0x0F]
if starts:
    print("socketcan: RESET (NMT reset communication on can1) -> every can1 node started: %.1f ms; -> drive 1 enabled again: %s" %
          ((max(starts) - t_rst) * 1e3, ("%.1f ms" % ((en[0] - t_rst) * 1e3)) if en else "never"))
check(re.search(r"^status reset: .* safety=Normal .*can=ok,ok", con, re.M),
      "STATUS after the one RESET: latch cleared (the drives out of Fault), both buses ok")
check(re.search(r"^preset 2: OK PRESET", con, re.M), "PRESET accepted after the recovery")
act = field("status preset 2", "act")
el = float(act.split(",")[1]) if act else 0
check(re.search(r"^status preset 2: mode=hold ", con, re.M) and abs(el - 85) < 0.01, "the Preset completed (mode hold, El %.4f deg)" % el)
check(en and any(f[2] == 0x201 and f[0] > en[0] and int.from_bytes(f[3][2:6], "little", signed=True) != 0 for f in can0),
      "drive 1 commanded a velocity again after the recovery")
# systemctl stop (SIGTERM): exit 0 after the drives' quick stop and the NMT stop of every node on both
# buses (hexacu's: can0 and can1 in one cycle; the simulated HPC's own NMT stop of the drives, when it
# then misses the ACU, comes on can0 alone).
check(re.search(r"^hexacu after SIGTERM: exit 0$", con, re.M) and re.search(r"^hexacu: SIGTERM: drives stopped$", con, re.M),
      "SIGTERM: hexacu stopped the drives and exited 0")
qs_end = [f[0] for f in can0 if f[2] == 0x201 and int.from_bytes(f[3][0:2], "little") == 0x0002]
stop0 = [f[0] for f in can0 if f[2] == 0 and f[3] == b"\x02\x00" and qs_end and f[0] > qs_end[-1]]
stop1 = [f[0] for f in can1 if f[2] == 0 and f[3] == b"\x02\x00" and qs_end and f[0] > qs_end[-1]]
check(any(abs(a - b) < 0.002 for a in stop0 for b in stop1),
      "SIGTERM: a quick stop to drive 1, then the NMT stop of every node on can0 and can1")
print("socketcan: %d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
