#!/usr/bin/env python3
"""The uncertainty study's table (docs/results.md, "The uncertainty study"): per strategy, the
success rate over all runs, by clearance and by friction, the mean and largest peak forces, the
jams and the final e_K; then what the failures were.

    cdsim sweep assets/sweeps/uncertainty.toml --out out/uncertainty
    python3 assets/sweeps/uncertainty_table.py out/uncertainty/results.csv
"""
import csv
import math
import statistics
import sys

from nist_table import mean, number  # the NIST table's readers of the same results.csv


def rate(rows):
    return 100 * sum(r["success"] == "true" for r in rows) / len(rows) if rows else math.nan


def levels(rows, column):
    return sorted({number(r[column]) for r in rows})


def main(path):
    rows = list(csv.DictReader(open(path, newline="")))
    strategies = list(dict.fromkeys(r["variant"] for r in rows))
    clearances = levels(rows, "hole.clearance")
    frictions = levels(rows, "physics.friction")
    n = len(rows) // len(strategies)
    mm = " / ".join(f"{1e3 * c:g}" for c in clearances)
    mu = " / ".join(f"{f:g}" for f in frictions)
    print(f"| strategy | success (all {n}) | clearance {mm} mm | friction {mu} | mean peak lateral (N) "
          "| mean peak contact (N) | largest peak contact (N) | jammed | final e_K |")
    print("|---|---|---|---|---|---|---|---|---|")
    for s in strategies:
        sel = [r for r in rows if r["variant"] == s]
        by = lambda column, values: " / ".join(
            f"{rate([r for r in sel if number(r[column]) == v]):.0f} %" for v in values)
        peaks = [number(r["peak_contact_force_n"]) for r in sel]
        print(f"| `{s}` | {rate(sel):.1f} % | {by('hole.clearance', clearances)} | "
              f"{by('physics.friction', frictions)} | {mean([number(r['peak_lateral_force_n']) for r in sel]):.2f} | "
              f"{mean(peaks):.2f} | {max(p for p in peaks if not math.isnan(p)):.1f} | "
              f"{sum(r['jammed'] == 'true' for r in sel)} | {mean([number(r['e_K_final']) for r in sel]):.3f} |")
    failed = [r for r in rows if r["success"] != "true"]
    jams = [r for r in failed if r["jammed"] == "true"]
    stalls = [r for r in failed if r["jammed"] != "true"]
    print()
    print(f"Failures: {len(failed)} of {len(rows)}.")
    if jams:
        depth = [1e3 * number(r["jam_depth_m"]) for r in jams]
        print(f"- jammed in the bore: {len(jams)}, at {min(depth):.0f}–{max(depth):.0f} mm "
              f"(median {statistics.median(depth):.1f} mm), wedged by Whitney's criterion: "
              f"{sum(r['wedged'] == 'true' for r in jams)}")
    if stalls:
        depth = [1e3 * number(r["max_insertion_depth_m"]) for r in stalls]
        peak = [number(r["peak_contact_force_n"]) for r in stalls]
        at = sorted({f"{1e3 * number(r['hole.clearance']):g}" for r in stalls})
        print(f"- short of the inserted depth without a jam flag: {len(stalls)} (clearance {', '.join(at)} mm), "
              f"deepest at {min(depth):.0f}–{max(depth):.0f} mm, peak contact {min(peak):.0f}–{max(peak):.0f} N")


if __name__ == "__main__":
    main(sys.argv[1])
