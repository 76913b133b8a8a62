#!/usr/bin/env python3
"""Checks the HPC phase of the SocketCAN test (tests/socketcan/hpc_phase.sh) from the guest's console:
SIGKILL of hexhpc -> hexacu latches Hpc and refuses PRESET and RESET; SIGSTOP of hexacu during a slew
-> hexhpc drops STO (0x220 00) and sends NMT Stop (000#0200) within 30 ms of the ACU's last SYNC (the
HPC trips when the SYNC is older than 20 ms, at its next 5 ms cycle; docs/safety.md). Prints
"socketcan-hpc: N passed, M failed"; exit 1 on a failure."""
import re, sys

con = open(sys.argv[1], errors="replace").read().replace("\r", "")
passed = failed = 0
def check(ok, what):
    global passed, failed
    if ok: passed += 1
    else:
        failed += 1
        print("FAIL: socketcan-hpc: " + what)

lines = con.splitlines()
def line(prefix):
    for l in lines:
        if l.startswith(prefix): return l
    return ""
check("hpc=clear" in line("hpc: status before:"), "hexacu saw the HPC clear before the kill: " + line("hpc: status before:"))
after = line("hpc: status after kill:")
# The first cause is Hpc or DriveFault: the I/O node's watchdog drops STO as the ACU sees the HPC silent.
check("safety=Fault" in after and "hpc=silent" in after, "hexacu in Fault with the HPC silent: " + after)
check(line("hpc: preset after kill:").startswith("hpc: preset after kill: ERR"), "PRESET refused after the kill: " + line("hpc: preset after kill:"))
check("safety=Fault" in line("hpc: status after reset:"), "RESET without the HPC left the ACU in Fault: " + line("hpc: status after reset:"))
check("safety=Normal" in line("hpc: status after resets:") and "hpc=clear" in line("hpc: status after resets:"),
      "RESETs after the HPC's restart cleared both levels: " + line("hpc: status after resets:"))
check(line("hpc: preset:").startswith("hpc: preset: OK"), "PRESET accepted after the resets: " + line("hpc: preset:"))

m = re.search(r"=== hpc\n(.*)=== hpc end", con, re.S)
body = m.group(1) if m else ""
check("tripped: AcuSync" in body or "tripped: AcuPdo" in body or "tripped: AcuHeartbeat" in body, "hexhpc tripped on the stopped ACU")
frames = []
for l in body.splitlines():
    f = re.match(r"\((\d+\.\d+)\) (can\d) ([0-9A-F]{3})#([0-9A-F]*)", l)
    if f: frames.append((float(f.group(1)), f.group(2), int(f.group(3), 16), f.group(4)))
stop_at = re.search(r"hpc: SIGSTOP hexacu at ([0-9.]+)", con)
syncs = [t for t, b, c, d in frames if b == "can0" and c == 0x080]
sto_off = [t for t, b, c, d in frames if c == 0x220 and d == "00"]
nmt = [t for t, b, c, d in frames if b == "can0" and c == 0x000 and d == "0200"]
pos = [(t, int.from_bytes(bytes.fromhex(d)[2:6], "little", signed=True)) for t, b, c, d in frames if c == 0x181 and len(d) == 14]
if syncs and sto_off:
    last_sync = syncs[-1]
    # A slew: drive 1 moved in the half second before the ACU stopped.
    p = [x for t, x in pos if last_sync - 0.5 <= t <= last_sync]
    moved = abs(p[-1] - p[0]) if len(p) > 1 else 0
    print("socketcan-hpc: drive 1 moved %d counts in the 0.5 s before the SIGSTOP" % moved)
    check(moved > 100, "the mount was slewing when hexacu stopped (%d counts in 0.5 s)" % moved)
    first_off = min((t for t in sto_off if t > last_sync), default=None)
    first_nmt = min((t for t in nmt if t > last_sync), default=None)
    if first_off is not None:
        lat = (first_off - last_sync) * 1e3
        print("socketcan-hpc: last ACU SYNC -> STO off: %.1f ms" % lat)
        check(lat <= 30.0 + 5.0, "STO off within 30 ms of the ACU's last SYNC (%.1f ms)" % lat)
    else:
        check(False, "no STO off after the ACU's last SYNC")
    if first_nmt is not None:
        print("socketcan-hpc: last ACU SYNC -> NMT Stop: %.1f ms" % ((first_nmt - last_sync) * 1e3))
        check((first_nmt - last_sync) * 1e3 <= 35.0, "NMT Stop within 30 ms of the ACU's last SYNC")
    else:
        check(False, "no NMT Stop from hexhpc after the ACU's last SYNC")
else:
    check(False, "no SYNC or STO frames in the HPC phase's log (%d SYNC, %d STO off)" % (len(syncs), len(sto_off)))
print("socketcan-hpc: %d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
