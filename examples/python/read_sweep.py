"""Reading cdsim's outputs: a sweep's results table in one line of pandas, and a run's recording
as a table by rerun's own reader. Usage: python read_sweep.py SWEEP_DIR [RECORDING.rrd]"""

import sys

import pandas as pd

import cdsim

sweep_dir = sys.argv[1]
results = pd.read_parquet(f"{sweep_dir}/results.parquet")  # the one line
print(results.groupby("variant")[["success", "peak_lateral_force_n"]].mean())

if len(sys.argv) > 2:
    table = cdsim.read_recording(sys.argv[2], contents="/metrics/**")
    print(table.num_rows, "ticks;", [c for c in table.column_names if "e_K" in c])
