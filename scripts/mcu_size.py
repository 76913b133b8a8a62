#!/usr/bin/env python3
"""Flash and static RAM of the Cortex-M7 image by part, from the linker map (docs/mcu.md).

Usage: scripts/mcu_size.py build/mcu/mcu.map
Parts: the loop libraries (kinematics, corrections, safety, hal, firmware), ERFA, the simulation
(host-sim/sim), the board and PIL program (mcu/), newlib and libstdc++/libgcc (the toolchain).
Flash: every input section but .data/.bss (alignment fill not counted), plus .data's load image;
RAM: .data and .bss (the heap and
the stack are regions of their own, reported by the image at run time).
"""
import re
import sys


def part(path):
    p = path.replace("\\\\", "/")
    for lib in ("kinematics", "corrections", "safety", "hal", "firmware"):
        if f"/obj/{lib}/" in p:
            return "loop libraries"
    if "liberfa.a" in p:
        return "ERFA"
    if "/obj/host-sim/" in p:
        return "simulation (PIL)"
    if "/obj/mcu/" in p:
        return "board and PIL program"
    return "newlib, libstdc++, libgcc"


def main(argv):
    if len(argv) != 1:
        print("usage: mcu_size.py IMAGE.map", file=sys.stderr)
        return 2
    try:
        lines = open(argv[0]).read().splitlines()
    except OSError as e:
        print(f"mcu_size: cannot read {argv[0]}: {e.strerror}", file=sys.stderr)
        return 2
    try:
        start = lines.index("Linker script and memory map")
    except ValueError:
        print(f"mcu_size: {argv[0]}: not a GNU ld map (no 'Linker script and memory map')", file=sys.stderr)
        return 2
    flash, ram = {}, {}
    pending = None
    rx = re.compile(r"^ (\.[A-Za-z_.][^ ]*)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+\.(o|a\([^)]*\)))$")
    for l in lines[start:]:
        if l.startswith("/DISCARD/"):
            break
        m = rx.match(l)
        if not m:
            n = re.match(r"^ (\.[^ ]+)$", l)
            pending = n.group(1) if n else pending if l.startswith("  ") else None
            continue
        name = m.group(1) or pending or ""
        size = int(m.group(3), 16)
        if int(m.group(2), 16) == 0 or size == 0:
            continue
        where = part(m.group(4))
        if name.startswith((".data", ".bss", "COMMON")):
            ram[where] = ram.get(where, 0) + size
            if name.startswith(".data"):
                flash[where] = flash.get(where, 0) + size
        elif not name.startswith((".debug", ".comment", ".ARM.attributes", ".stack", ".heap", ".note")):
            flash[where] = flash.get(where, 0) + size
        pending = None
    print(f"{'part':28s} {'flash_kB':>9s} {'ram_kB':>7s}")
    for k in sorted(set(flash) | set(ram), key=lambda k: -flash.get(k, 0)):
        print(f"{k:28s} {flash.get(k, 0) / 1024:9.1f} {ram.get(k, 0) / 1024:7.1f}")
    print(f"{'total':28s} {sum(flash.values()) / 1024:9.1f} {sum(ram.values()) / 1024:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
