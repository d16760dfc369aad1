"""The README's demo: simulate an FMU with fmpy and write its outputs as CSV (time,<outputs>).

Usage: demo.py FMU GOLDEN OUT.csv   (GOLDEN is only named in the printout; scripts/demo.sh
compares the CSV with it)
"""
import csv
import sys
import time

from fmpy import read_model_description, simulate_fmu

fmu, golden, out = sys.argv[1:4]
md = read_model_description(fmu)
outputs = [v.name for v in md.modelVariables if v.causality == "output"]
t0 = time.perf_counter()
res = simulate_fmu(fmu, stop_time=4.0, output_interval=1e-3, output=outputs)
wall = time.perf_counter() - t0
print(f"fmpy simulate_fmu {fmu}: {len(res)} rows, {wall:.2f} s wall, outputs {outputs}")
with open(out, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["time"] + outputs)
    for row in res:
        w.writerow([repr(float(row["time"]))] + [repr(float(row[n])) for n in outputs])
print(f"reference: {golden}")
