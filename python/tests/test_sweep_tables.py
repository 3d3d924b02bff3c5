"""The scripts that print docs/results.md's sweep tables, on a results.csv small enough to count
by hand."""

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COLUMNS = ["case", "variant", "hole.clearance", "physics.friction", "success", "jammed", "wedged",
           "jam_depth_m", "max_insertion_depth_m", "peak_lateral_force_n", "peak_contact_force_n",
           "e_K_final"]


def row(case, variant, clearance, friction, outcome, lateral, contact):
    """One case: `outcome` is "in", "jam" (at 20 mm, wedged) or "stall" (36 mm, no jam flag)."""
    return {"case": case, "variant": variant, "hole.clearance": clearance, "physics.friction": friction,
            "success": str(outcome == "in").lower(), "jammed": str(outcome == "jam").lower(),
            "wedged": str(outcome == "jam").lower(), "jam_depth_m": "0.02" if outcome == "jam" else "",
            "max_insertion_depth_m": "0.04" if outcome == "in" else ("0.036" if outcome == "stall" else "0.02"),
            "peak_lateral_force_n": lateral, "peak_contact_force_n": contact, "e_K_final": 0.1}


def test_the_uncertainty_table_counts_by_strategy_clearance_and_friction(tmp_path):
    rows = [
        row(0, "cds_cms", 0.0001, 0.2, "in", 1.0, 4.0),
        row(1, "cds_cms", 0.0001, 0.8, "jam", 3.0, 10.0),
        row(2, "cds_cms", 0.0004, 0.2, "in", 2.0, 6.0),
        row(3, "cds_cms", 0.0004, 0.8, "in", 2.0, 8.0),
        row(4, "isotropic", 0.0001, 0.2, "stall", 4.0, 12.0),
        row(5, "isotropic", 0.0001, 0.8, "jam", 4.0, 14.0),
        row(6, "isotropic", 0.0004, 0.2, "in", 2.0, 6.0),
        row(7, "isotropic", 0.0004, 0.8, "in", 2.0, 8.0),
    ]
    path = tmp_path / "results.csv"
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        w.writerows(rows)
    out = subprocess.run([sys.executable, str(ROOT / "assets/sweeps/uncertainty_table.py"), str(path)],
                         check=True, capture_output=True, text=True).stdout
    lines = out.splitlines()
    assert lines[0].startswith("| strategy | success (all 4) | clearance 0.1 / 0.4 mm | friction 0.2 / 0.8 |")
    assert lines[2] == "| `cds_cms` | 75.0 % | 50 % / 100 % | 100 % / 50 % | 2.00 | 7.00 | 10.0 | 1 | 0.100 |"
    assert lines[3] == "| `isotropic` | 50.0 % | 0 % / 100 % | 50 % / 50 % | 3.00 | 10.00 | 14.0 | 1 | 0.100 |"
    assert "Failures: 3 of 8." in out
    assert "- jammed in the bore: 2, at 20–20 mm (median 20.0 mm), wedged by Whitney's criterion: 2" in out
    assert "without a jam flag: 1 (clearance 0.1 mm), deepest at 36–36 mm, peak contact 12–12 N" in out
