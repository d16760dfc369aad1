"""Shared fixtures of the FMU tests: paths, the packaged FMUs, the CLI, and a small fmpy-based
master (`Slave`). run.sh builds the library and CLI and sets ANCF_SHELL_BIN / ANCF_FMU_DIR;
without them the tests look for target/release and package into a temporary directory."""
import atexit
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "fmu" / "scenes").glob("*.json"))
TEST_SCENES = sorted((pathlib.Path(__file__).parent / "scenes").glob("*.json"))
# the committed copy of ../shared/reference/chrono (Chrono's golden data, BSD-3)
GOLDEN = ROOT / "tests" / "data" / "chrono"


def cli_path():
    p = os.environ.get("ANCF_SHELL_BIN")
    if p:
        return pathlib.Path(p)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "ancf-shell"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    d = os.environ.get("ANCF_FMU_DIR")
    if d and all((pathlib.Path(d) / (s.stem + ".fmu")).is_file() for s in BUNDLED + TEST_SCENES):
        return pathlib.Path(d)
    d = tmp_path_factory.mktemp("fmus")
    for s in BUNDLED + TEST_SCENES:
        subprocess.run([str(cli_path()), "package", str(s), "--out", str(d / (s.stem + ".fmu"))],
                       check=True, capture_output=True)
    return d


@pytest.fixture(scope="session")
def fmu(fmu_dir):
    """fmu('iso_plate') -> path of the packaged FMU of that scene."""
    return lambda name: str(fmu_dir / f"{name}.fmu")


def scene_path(name):
    for s in BUNDLED + TEST_SCENES:
        if s.stem == name:
            return s
    raise KeyError(name)


def cli_run(name, tmp_path, *sets):
    """Runs `ancf-shell run` on a scene; returns (names, times, values[rows, outputs])."""
    out = tmp_path / f"{name}-{abs(hash(sets))}.csv"
    args = [str(cli_path()), "run", str(scene_path(name)), "--out", str(out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, capture_output=True)
    lines = out.read_text().strip().splitlines()
    names = lines[0].split(",")[1:]
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return names, data[:, 0], data[:, 1:]


def golden(name):
    return np.loadtxt(GOLDEN / name)


def _cleanup():
    for d in Slave._dirs.values():
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)


class Slave:
    """A thin wrapper of fmpy's FMU2Slave with name-based access and a message log."""

    _dirs = {}

    def __init__(self, path, name="instance", logging=False):
        if path not in Slave._dirs:
            Slave._dirs[path] = extract(path)
        self.dir = Slave._dirs[path]
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []

        def logger(env, inst, status, category, message):
            # the message is a printf format without arguments: only %% needs undoing (fmpy's
            # own logging proxy would format it, but it keeps one global callback per process)
            self.messages.append((status, category.decode(), message.decode().replace("%%", "%")))

        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        self._logger = fmi2CallbackLoggerTYPE(logger)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate(callbacks=cb, loggingOn=logging)
        self.t = 0.0

    def set(self, **kw):
        for k, v in kw.items():
            k = k.replace("__", ".")
            if self.types[k] == "Integer":
                self.s.setInteger([self.vr[k]], [int(v)])
            else:
                self.s.setReal([self.vr[k]], [float(v)])

    def init(self, stop=None, **params):
        self.s.setupExperiment(startTime=0.0, stopTime=stop)
        self.set(**params)
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.t = 0.0

    def get(self, *names):
        return self.s.getReal([self.vr[n] for n in names])

    def step(self, h, k=None):
        """One step; with k, of the grid k*h (tc = k h, size (k+1) h - tc, as fmpy does)."""
        if k is None:
            tc, size = self.t, h
        else:
            tc, size = k * h, (k + 1) * h - k * h
        self.s.doStep(currentCommunicationPoint=tc, communicationStepSize=size)
        self.t = tc + size

    def free(self):
        self.s.freeInstance()


def run_on_grid(path, times, names, params=None, inputs=None):
    """Drives an FMU through fmpy's FMU2Slave on a given time grid (e.g. the CLI's row times):
    tc = times[k-1], h = times[k] - times[k-1]. Returns outputs[rows, names]."""
    s = Slave(path, name="grid")
    s.init(**(params or {}))
    rows, t = [], 0.0
    for tk in times:
        if inputs:
            s.set(**inputs)
        s.s.doStep(currentCommunicationPoint=t, communicationStepSize=tk - t)
        t = tk
        rows.append(s.get(*names))
    s.free()
    return np.array(rows)
