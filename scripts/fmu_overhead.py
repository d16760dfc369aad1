"""FMU overhead per fmi2DoStep: the same steps through fmpy (FMU2Slave, one doStep per internal
step) and in-process (`ancf-shell run`, whose reported time covers the solve only). Both are
timed in CPU time of the calling thread (the FMU steps in the master's thread), which leaves
out the time a loaded machine keeps the thread waiting; wall time is printed beside it.

Usage (repository root, after `cargo build --release`):
    .venv/bin/python scripts/fmu_overhead.py [scene ...]
Prints a Markdown table (median of 7 interleaved repeats).
"""
import os

# numpy (imported by fmpy) must not start OpenBLAS threads that spin on the other core
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

BIN = "target/release/ancf-shell"
REPEATS = 7


def cli_times(scene, t_end):
    out = subprocess.run([BIN, "run", scene, "--quiet", "--set", f"analysis.dynamic.t_end={t_end}"],
                         check=True, capture_output=True, text=True).stdout
    return (float(re.search(r"cpu time\s+([\d.]+) s", out).group(1)),
            float(re.search(r"wall time\s+([\d.]+) s", out).group(1)))


def fmu_times(unzipped, md, dt, steps):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    c0, t0 = time.thread_time(), time.perf_counter()
    for k in range(steps):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t = (k + 1) * dt
    cpu, wall = time.thread_time() - c0, time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return cpu, wall


def main():
    scenes = sys.argv[1:] or ["fmu/scenes/iso_plate.json", "fmu/scenes/ort_cylinder.json"]
    print(f"cpu: {open('/proc/cpuinfo').read().split('model name')[1].split(':')[1].splitlines()[0].strip()}")
    print("| scene | steps | in-process solve, CPU (s) | through fmpy, CPU (s) | overhead per doStep (us) | overhead (CPU) | overhead (wall) |")
    print("|---|---|---|---|---|---|---|")
    for scene in scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        dt = {"iso_plate": 1e-3, "ort_cylinder": 2e-3}.get(name, 1e-3)
        steps = 500
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, name + ".fmu")
            subprocess.run([BIN, "package", scene, "--out", path], check=True, capture_output=True)
            md = read_model_description(path)
            unzipped = extract(path)
            a, b, aw, bw = [], [], [], []
            for _ in range(REPEATS):
                c, w = cli_times(scene, steps * dt)
                a.append(c)
                aw.append(w)
                c, w = fmu_times(unzipped, md, dt, steps)
                b.append(c)
                bw.append(w)
            ma, mb = statistics.median(a), statistics.median(b)
            maw, mbw = statistics.median(aw), statistics.median(bw)
            per = (mb - ma) / steps * 1e6
            print(f"| {name} | {steps} | {ma:.3f} | {mb:.3f} | {per:.1f} | {100 * (mb - ma) / ma:+.2f} % "
                  f"| {100 * (mbw - maw) / maw:+.2f} % |")


if __name__ == "__main__":
    main()
