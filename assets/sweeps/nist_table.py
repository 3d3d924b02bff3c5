#!/usr/bin/env python3
"""The NIST sweep's table (docs/results.md, "NIST task board"): per strategy and part, the success
rate with its 95 % Wilson interval and the mean peak lateral and axial contact forces.

    python3 assets/sweeps/nist_table.py out/nist/results.csv
"""
import csv
import math
import sys

PARTS = ["round_4", "round_8", "round_12", "round_16", "ket_8", "ket_12", "ket_16"]


def wilson(k, n, z=1.96):
    """The 95 % Wilson score interval of k successes in n runs (as `cdsim plot` draws it)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def mean(xs):
    xs = [x for x in xs if not math.isnan(x)]
    return sum(xs) / len(xs) if xs else math.nan


def number(s):
    try:
        return float(s)
    except ValueError:
        return math.nan


def main(path):
    rows = list(csv.DictReader(open(path, newline="")))
    strategies = list(dict.fromkeys(r["variant"] for r in rows))
    print("| strategy | part | runs | success (95 % interval) | mean peak lateral (N) | mean peak axial (N) |")
    print("|---|---|---|---|---|---|")
    for s in strategies:
        for part in PARTS + ["all"]:
            sel = [r for r in rows if r["variant"] == s and (part == "all" or r["part.nist"] == part)]
            n = len(sel)
            k = sum(r["success"] == "true" for r in sel)
            lo, hi = wilson(k, n)
            lat = mean([number(r["peak_lateral_force_n"]) for r in sel])
            ax = mean([number(r["peak_axial_force_n"]) for r in sel])
            name = f"**{part}**" if part == "all" else part
            print(f"| `{s}` | {name} | {n} | {100 * k / n:.0f} % ({100 * lo:.0f}–{100 * hi:.0f} %) | {lat:.2f} | {ax:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1])
