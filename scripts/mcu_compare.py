#!/usr/bin/env python3
"""The MCU run's telemetry against x86-64's (hexsim run of the same scenario), record by record.

Usage: scripts/mcu_compare.py X86.csv MCU.csv [--counts N] [--arcsec A] [--prefix]

Every MCU record must have the x86-64 record of the same time and mode (the MCU file may be a prefix
of the x86-64 one with --prefix: a run bounded by the image's --end). Bounds, at every record:
  main encoder lengths (len_main_m_*) within N counts of the main encoder (default 1; 1 count =
  0.020 m / 10.67 / 8192, hal/encoder.hpp), the auxiliary ones (len_aux_m_*) within N aux counts,
  the actual and the commanded sky position (act_/cmd_ az, el) within A arcsec on the sky (default 0.1).
Prints the largest differences (and how many records are identical byte for byte); exit 1 on any
record outside a bound (each named with its time), 2 on bad input.
"""
import argparse
import csv
import math
import sys

MAIN_COUNT_M = 0.020 / 10.67 / 8192
AUX_COUNT_M = 0.020 / 10.67 / 4096


def fail_input(msg):
    print(f"mcu_compare: {msg}", file=sys.stderr)
    sys.exit(2)


def read(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        fail_input(f"cannot read {path}: {e.strerror}")
    if len(rows) < 2:
        fail_input(f"{path}:1: no records")
    return rows[0], rows[1:]


def sky_as(az1, el1, az2, el2):
    """Angle between two (az, el) directions in degrees, in arcsec (haversine: exact for tiny angles)."""
    a1, e1, a2, e2 = map(math.radians, (az1, el1, az2, el2))
    h = math.sin((e2 - e1) / 2) ** 2 + math.cos(e1) * math.cos(e2) * math.sin((a2 - a1) / 2) ** 2
    return math.degrees(2 * math.asin(min(1.0, math.sqrt(h)))) * 3600


def main(argv):
    ap = argparse.ArgumentParser(prog="mcu_compare.py", description="MCU telemetry against x86-64's, record by record")
    ap.add_argument("x86")
    ap.add_argument("mcu")
    ap.add_argument("--counts", type=float, default=1.0, help="encoder counts allowed (default 1)")
    ap.add_argument("--arcsec", type=float, default=0.1, help="arcsec on the sky allowed (default 0.1)")
    ap.add_argument("--prefix", action="store_true", help="the MCU file may be a prefix (a run bounded by --end)")
    o = ap.parse_args(argv)
    counts, arcsec, prefix = o.counts, o.arcsec, o.prefix
    args = [o.x86, o.mcu]
    hx, rx = read(args[0])
    hm, rm = read(args[1])
    if hx != hm:
        fail_input(f"{args[1]}:1: the header differs from {args[0]}'s")
    col = {n: i for i, n in enumerate(hx)}
    main_c = [col[f"len_main_m_{i}"] for i in range(1, 7)]
    aux_c = [col[f"len_aux_m_{i}"] for i in range(1, 7)]
    if len(rm) > len(rx) or (not prefix and len(rm) != len(rx)):
        print(f"mcu_compare: {len(rm)} MCU records against {len(rx)} x86-64 records"
              f"{' (the MCU run must be a prefix: --prefix)' if not prefix else ''}")
        return 1
    worst = {"main_counts": (0.0, ""), "aux_counts": (0.0, ""), "act_sky_as": (0.0, ""), "cmd_sky_as": (0.0, "")}
    bad, identical = [], 0
    for k, (x, m) in enumerate(zip(rx, rm)):
        line = k + 2
        if len(m) != len(hx) or len(x) != len(hx):
            fail_input(f"{args[1] if len(m) != len(hx) else args[0]}:{line}: {len(m)} fields, the header has {len(hx)}")
        if x == m:
            identical += 1
            continue
        t = x[0]
        if x[0] != m[0] or x[1] != m[1]:
            bad.append(f"line {line}: time/mode {m[0]} {m[1]} against x86-64's {x[0]} {x[1]}")
            continue
        try:
            dm = max(abs(float(x[c]) - float(m[c])) for c in main_c) / MAIN_COUNT_M
            da = max(abs(float(x[c]) - float(m[c])) for c in aux_c) / AUX_COUNT_M
            s_act = sky_as(float(x[col["act_az_deg"]]), float(x[col["act_el_deg"]]),
                           float(m[col["act_az_deg"]]), float(m[col["act_el_deg"]]))
            s_cmd = sky_as(float(x[col["cmd_az_deg"]]), float(x[col["cmd_el_deg"]]),
                           float(m[col["cmd_az_deg"]]), float(m[col["cmd_el_deg"]]))
        except ValueError as e:
            fail_input(f"{args[1]}:{line}: {e}")
        for key, v in (("main_counts", dm), ("aux_counts", da), ("act_sky_as", s_act), ("cmd_sky_as", s_cmd)):
            if v > worst[key][0]:
                worst[key] = (v, t)
        # Half a count of printing slack: the CSV rounds lengths to 1 nm.
        if dm > counts + 0.01 or da > counts + 0.01:
            bad.append(f"t {t} s: encoder lengths differ by {dm:.2f} main / {da:.2f} aux counts (bound {counts:g})")
        if s_act > arcsec or s_cmd > arcsec:
            bad.append(f"t {t} s: sky position differs by {s_act:.4f} (actual) / {s_cmd:.4f} (commanded) arcsec (bound {arcsec:g})")
    print(f"mcu_compare: {len(rm)} records ({identical} identical byte for byte); largest differences: "
          f"main encoders {worst['main_counts'][0]:.2f} counts (t {worst['main_counts'][1] or '-'} s), "
          f"aux encoders {worst['aux_counts'][0]:.2f} counts, "
          f"actual sky {worst['act_sky_as'][0]:.4f} arcsec (t {worst['act_sky_as'][1] or '-'} s), "
          f"commanded sky {worst['cmd_sky_as'][0]:.4f} arcsec")
    for b in bad[:20]:
        print(f"mcu_compare: {b}")
    if len(bad) > 20:
        print(f"mcu_compare: ... {len(bad) - 20} more")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
