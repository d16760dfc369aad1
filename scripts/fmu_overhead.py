"""FMU overhead per fmi2DoStep: the same steps through fmpy (FMU2Slave, one doStep per internal
step) and in-process (`ancf-shell run`, whose wall time covers the solve only).

Usage (repository root, after `cargo build --release`):
    .venv/bin/python scripts/fmu_overhead.py [scene ...]
Prints a Markdown table (median of 5 interleaved repeats).
"""
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

BIN = "target/release/ancf-shell"


def cli_wall(scene, t_end):
    out = subprocess.run([BIN, "run", scene, "--quiet", "--set", f"analysis.dynamic.t_end={t_end}"],
                         check=True, capture_output=True, text=True).stdout
    return float(re.search(r"wall time\s+([\d.]+) s", out).group(1))


def fmu_wall(unzipped, md, dt, steps):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t = (k + 1) * dt
    wall = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return wall


def main():
    scenes = sys.argv[1:] or ["fmu/scenes/iso_plate.json", "fmu/scenes/ort_cylinder.json"]
    print(f"cpu: {open('/proc/cpuinfo').read().split('model name')[1].split(':')[1].splitlines()[0].strip()}")
    print("| scene | steps | in-process solve (s) | through fmpy (s) | overhead per doStep (us) | overhead |")
    print("|---|---|---|---|---|---|")
    for scene in scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        dt = {"iso_plate": 1e-3, "ort_cylinder": 2e-3}.get(name, 1e-3)
        steps = 500
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, name + ".fmu")
            subprocess.run([BIN, "package", scene, "--out", path], check=True, capture_output=True)
            md = read_model_description(path)
            unzipped = extract(path)
            a, b = [], []
            for _ in range(5):
                a.append(cli_wall(scene, steps * dt))
                b.append(fmu_wall(unzipped, md, dt, steps))
            ma, mb = statistics.median(a), statistics.median(b)
            per = (mb - ma) / steps * 1e6
            print(f"| {name} | {steps} | {ma:.3f} | {mb:.3f} | {per:.1f} | {100 * (mb - ma) / ma:+.2f} % |")


if __name__ == "__main__":
    main()
