#!/usr/bin/python3
"""Compares two telemetry CSVs field by field: same header, same rows, same text fields, numbers within
REL relative (scale max(|a|, |b|); both zero counts as equal). Az columns (NAME ending in az_deg) are
compared as sky angles: the difference taken modulo 360 deg and times cos El (the column with az
replaced by el), relative to at least 1 deg, since Az at the zenith is undefined and 0 and 360 deg are
one angle. Prints the worst
field and exits 1 when any number is outside. Usage: perf_csv_compare.py A.csv B.csv [REL]"""
import csv
import math
import sys


def az_on_sky(head, j, a, b, x, y):
    """Sky-angle difference of two Az values (deg) in column j, or None when j is not an Az column."""
    name = head[j]
    if not name.endswith("az_deg"):
        return None
    el_name = name[: -len("az_deg")] + "el_deg"
    if el_name not in head:
        return None
    k = head.index(el_name)
    el = 0.5 * (float(a[k]) + float(b[k]))
    d = (x - y + 180.0) % 360.0 - 180.0
    return abs(d) * math.cos(math.radians(el))


def main():
    if len(sys.argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    rel = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-9
    with open(sys.argv[1]) as fa, open(sys.argv[2]) as fb:
        ra, rb = list(csv.reader(fa)), list(csv.reader(fb))
    if not ra or not rb or ra[0] != rb[0]:
        print("compare: headers differ")
        return 1
    if len(ra) != len(rb):
        print(f"compare: {len(ra) - 1} rows against {len(rb) - 1}")
        return 1
    head = ra[0]
    worst, where, differing, outside, numbers = 0.0, None, 0, 0, 0
    for i, (a, b) in enumerate(zip(ra[1:], rb[1:]), start=2):
        for j, (x, y) in enumerate(zip(a, b)):
            if x == y:
                try:
                    float(x)
                    numbers += 1
                except ValueError:
                    pass
                continue
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                print(f"compare: line {i} {head[j]}: '{x}' against '{y}'")
                return 1
            numbers += 1
            differing += 1
            scale = max(abs(fx), abs(fy))
            d = az_on_sky(head, j, a, b, fx, fy)
            if d is None:
                d = abs(fx - fy)
            else:
                scale = max(scale, 1.0)  # an Az near 0 deg: relative to 1 deg, not to the Az itself
            r = d / scale if scale > 0 else 0.0
            if r > rel:
                outside += 1
            if r > worst:
                worst, where = r, (i, head[j], x, y)
    print(f"compare: {len(ra) - 1} rows, {numbers} numbers, {differing} differ as printed, {outside} beyond {rel:g} relative")
    if where:
        i, name, x, y = where
        print(f"compare: worst relative difference {worst:.3g} at line {i} {name}: {x} against {y}")
    return 1 if outside else 0


if __name__ == "__main__":
    sys.exit(main())
