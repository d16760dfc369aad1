#!/usr/bin/env python3
"""Parameter sweeps of an ancf-shell model on Dask.

Runs a packaged FMU (through fmpy's ``simulate_fmu`` with start values) or a scene through the
CLI (``ancf-shell run --set``) once per case of a parameter grid (cartesian product of value
lists) and/or a sample (Latin hypercube or uniform random over ranges, seeded), spread over the
workers of a ``dask.distributed`` cluster: a LocalCluster by default, or any running scheduler
(``--scheduler tcp://host:8786``: dask-jobqueue, Kubernetes, hand-started workers). The results
are gathered into one table, one row per run: the parameters, the final outputs, wall time and
status (``ok`` or ``failed`` with the message). A failed run never stops the sweep.

Usage (from the repository root; the full description is docs/sweep.md):

    .venv/bin/python scripts/sweep.py --fmu ort_cylinder.fmu \\
        --grid layers.0.angle_deg=0,15,30,45 --derive 'layers.1.angle_deg=-{layers.0.angle_deg}' \\
        --stop-time 1 --workers 2 --out results.csv
    .venv/bin/python scripts/sweep.py --scene fmu/scenes/ort_cylinder_static.json \\
        --sample materials.ply.orthotropic.E.0=1e8:4e8 --samples 20 --seed 1 --out results.parquet

As a module (``scripts/`` on ``sys.path``)::

    import sweep
    target = sweep.fmu_target("ort_cylinder.fmu", stop_time=1.0)
    cases = sweep.build_cases(grid={"layers.0.angle_deg": [0, 15, 30]},
                              derive={"layers.1.angle_deg": "-{layers.0.angle_deg}"})
    table = sweep.run_sweep(target, cases, workers=2)      # a pandas DataFrame
    sweep.write_table(table, "results.csv")

Parameter names are either scene paths (the ``--set`` form, ``layers.0.angle_deg``) or FMU
variable names (``layers[1].angle``); each is translated to what the backend needs, so one sweep
description runs on both. Only the client needs pandas (and pyarrow for Parquet); the workers
need numpy and fmpy (FMU mode) and receive the FMU, the scene and the CLI binary from the client.
"""

import argparse
import ast
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

# Fixed columns of the result table, after the parameters and the outputs.
STATUS_COLUMNS = ["status", "message", "wall_s", "cpu_s", "t_reached", "worker"]


# --------------------------------------------------------------------------------------------
# What to run
# --------------------------------------------------------------------------------------------


@dataclass
class Target:
    """One model to sweep: an FMU (``kind == "fmu"``) or a scene run by the CLI (``"cli"``).

    Build it with :func:`fmu_target` or :func:`cli_target`. It carries the model's bytes
    (``payload``; and the CLI binary's, ``bin_payload``) so that workers on other machines need
    no shared file system; each worker unpacks them once per sweep into a private cache folder.
    """

    kind: str
    label: str  # the path the model was read from (for messages)
    payload: bytes
    digest: str
    stop_time: float
    step_size: float | None = None
    outputs: list = field(default_factory=list)
    timeout: float | None = None
    variables: dict = field(default_factory=dict)  # FMU: name -> (causality, type)
    units: dict = field(default_factory=dict)  # FMU: name -> unit (for axis labels)
    scene: dict | None = None  # CLI: the parsed scene
    bin_payload: bytes | None = None
    bin_digest: str | None = None
    token: str = field(default_factory=lambda: uuid.uuid4().hex[:12])

    def __repr__(self):
        return f"Target({self.kind}, {self.label}, stop_time={self.stop_time})"


def _digest(data):
    return hashlib.sha256(data).hexdigest()[:16]


def fmu_target(path, stop_time=None, step_size=None, outputs=None, timeout=None):
    """A sweep target from a packaged FMU.

    stop_time: simulation end (default: the FMU's DefaultExperiment stopTime); step_size: the
    communication step (fmpy's ``output_interval``; default: the DefaultExperiment stepSize, as
    ``simulate_fmu`` picks it); outputs: the variables to report (default: every output);
    timeout: per run, in seconds of wall time (checked after every communication step).
    """
    from fmpy import read_model_description

    md = read_model_description(str(path))
    variables = {v.name: (v.causality, v.type) for v in md.modelVariables}
    units = {v.name: v.unit for v in md.modelVariables if getattr(v, "unit", None)}
    if stop_time is None:
        de = md.defaultExperiment
        stop_time = float(de.stopTime) if de is not None and de.stopTime is not None else 1.0
    all_outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    if outputs:
        unknown = [o for o in outputs if o not in variables]
        if unknown:
            raise ValueError(f"unknown output(s) {', '.join(unknown)}; the FMU has: {', '.join(all_outputs)}")
    payload = Path(path).read_bytes()
    return Target(kind="fmu", label=str(path), payload=payload, digest=_digest(payload),
                  stop_time=float(stop_time), step_size=step_size,
                  outputs=list(outputs) if outputs else all_outputs, timeout=timeout,
                  variables=variables, units=units)


def default_bin():
    """The CLI: $ANCF_SHELL_BIN, else target/release/ancf-shell, else ``ancf-shell`` on PATH."""
    env = os.environ.get("ANCF_SHELL_BIN")
    if env:
        return env
    local = ROOT / "target" / "release" / "ancf-shell"
    if local.is_file():
        return str(local)
    return shutil.which("ancf-shell") or "ancf-shell"


def cli_target(scene, bin=None, stop_time=None, step_size=None, outputs=None, timeout=None):
    """A sweep target from a scene file run by ``ancf-shell run``.

    stop_time sets ``analysis.dynamic.t_end`` and step_size ``analysis.dynamic.output_interval``
    (dynamic scenes only; default: the scene's own); outputs: the scene's output names to report
    (default: all); timeout: per run, in seconds (the process is killed).
    """
    text = Path(scene).read_text()
    doc = json.loads(text)
    analysis = doc.get("analysis", {})
    dynamic = analysis.get("dynamic")
    if dynamic is None and (stop_time is not None or step_size is not None):
        raise ValueError("--stop-time/--step-size apply to dynamic scenes only (this one is static: "
                         "its rows are load factors up to 1)")
    if stop_time is None:
        stop_time = float(dynamic.get("t_end", 1.0)) if dynamic is not None else 1.0
    names = [o.get("name") for o in doc.get("outputs", [])]
    if outputs:
        unknown = [o for o in outputs if o not in names]
        if unknown:
            raise ValueError(f"unknown output(s) {', '.join(unknown)}; the scene has: {', '.join(names)}")
    bin_path = Path(bin or default_bin())
    if not bin_path.is_file():
        found = shutil.which(str(bin_path))
        if not found:
            raise ValueError(f"the CLI binary {bin_path} does not exist (--bin or $ANCF_SHELL_BIN)")
        bin_path = Path(found)
    bin_payload = bin_path.read_bytes()
    payload = text.encode()
    return Target(kind="cli", label=str(scene), payload=payload, digest=_digest(payload),
                  stop_time=float(stop_time), step_size=step_size,
                  outputs=list(outputs) if outputs else names, timeout=timeout, scene=doc,
                  bin_payload=bin_payload, bin_digest=_digest(bin_payload))


# --------------------------------------------------------------------------------------------
# Parameter names: scene paths <-> FMU variable names
# --------------------------------------------------------------------------------------------

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")


def _segment(s):
    """A scene key as a segment of a structured FMI name (quoted unless an identifier)."""
    if _IDENT.match(s) and s != "der":
        return s
    return "'" + s.replace("\\", "\\\\").replace("'", "\\'") + "'"


def _unsegment(s):
    if len(s) >= 2 and s[0] == "'" and s[-1] == "'":
        return s[1:-1].replace("\\'", "'").replace("\\\\", "\\")
    return s


def _one_based(m, g):
    return int(m[g]) + 1


# scene path -> FMU variable name (the rules of the FMU's variable table, docs/fmi.md)
_SCENE_TO_FMU = [
    (r"layers\.(\d+)\.angle_deg", lambda m: f"layers[{_one_based(m, 1)}].angle"),
    (r"layers\.(\d+)\.thickness", lambda m: f"layers[{_one_based(m, 1)}].thickness"),
    (r"materials\.(.+)\.orthotropic\.(E|nu|G)\.(\d)", lambda m: f"materials.{_segment(m[1])}.{m[2]}[{_one_based(m, 3)}]"),
    (r"materials\.(.+)\.(?:isotropic|orthotropic)\.(E|nu|rho)", lambda m: f"materials.{_segment(m[1])}.{m[2]}"),
    (r"gravity\.(\d)", lambda m: f"gravity[{_one_based(m, 1)}]"),
    (r"point_masses\.(\d+)\.mass", lambda m: f"point_masses[{_one_based(m, 1)}].mass"),
    (r"springs\.(\d+)\.(stiffness|damping)\.(\d)", lambda m: f"springs[{_one_based(m, 1)}].{m[2]}[{_one_based(m, 3)}]"),
    (r"analysis\.dynamic\.dt", lambda m: "analysis.dt"),
    (r"analysis\.dynamic\.integrator\.(\w+)", lambda m: f"analysis.{m[1]}"),
    (r"analysis\.static\.(\w+)", lambda m: f"analysis.{m[1]}"),
]


def _fmu_to_scene(name, scene):
    """FMU variable name -> scene path, or None when the name is not of that form."""
    dynamic = "dynamic" in scene.get("analysis", {})
    m = re.fullmatch(r"layers\[(\d+)\]\.(angle|thickness)", name)
    if m:
        return f"layers.{int(m[1]) - 1}.{'angle_deg' if m[2] == 'angle' else 'thickness'}"
    m = re.fullmatch(r"materials\.(.+)\.(E|nu|G)\[(\d)\]", name)
    if m:
        return f"materials.{_unsegment(m[1])}.orthotropic.{m[2]}.{int(m[3]) - 1}"
    m = re.fullmatch(r"materials\.(.+)\.(E|nu|rho)", name)
    if m:
        mat = _unsegment(m[1])
        kinds = list(scene.get("materials", {}).get(mat, {}).keys()) or ["isotropic"]
        return f"materials.{mat}.{kinds[0]}.{m[2]}"
    m = re.fullmatch(r"gravity\[(\d)\]", name)
    if m:
        return f"gravity.{int(m[1]) - 1}"
    m = re.fullmatch(r"point_masses\[(\d+)\]\.mass", name)
    if m:
        return f"point_masses.{int(m[1]) - 1}.mass"
    m = re.fullmatch(r"springs\[(\d+)\]\.(stiffness|damping)\[(\d)\]", name)
    if m:
        return f"springs.{int(m[1]) - 1}.{m[2]}.{int(m[3]) - 1}"
    if name == "analysis.dt":
        return "analysis.dynamic.dt"
    m = re.fullmatch(r"analysis\.(alpha|reltol|abstol|max_iterations|min_step)", name)
    if m and dynamic:
        return f"analysis.dynamic.integrator.{m[1]}"
    m = re.fullmatch(r"analysis\.(load_steps|max_iterations|tolerance|min_increment)", name)
    if m and not dynamic:
        return f"analysis.static.{m[1]}"
    return None


def resolve_name(name, target):
    """The backend's name for a swept parameter: an FMU variable (FMU mode) or a scene path for
    ``--set`` (CLI mode). Raises ValueError for a name the FMU does not have as a parameter."""
    if target.kind == "fmu":
        candidates = [name]
        for pattern, make in _SCENE_TO_FMU:
            m = re.fullmatch(pattern, name)
            if m:
                candidates.append(make(m))
                break
        for c in candidates:
            if c in target.variables and target.variables[c][0] in ("parameter", "input"):
                return c
        params = [n for n, (caus, _) in target.variables.items() if caus == "parameter"]
        raise ValueError(f"{name!r} is not a parameter of {target.label}; its parameters are: {', '.join(params)}")
    if name == "load_scale":
        raise ValueError("load_scale is an FMU parameter with no scene field; sweep it with --fmu, "
                         "or sweep the loads' own fields with --scene")
    return _fmu_to_scene(name, target.scene) or name


# --------------------------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------------------------


def split_top(text, sep=","):
    """Splits at `sep` outside brackets, braces and double quotes (so JSON values may hold it)."""
    parts, depth, quote, cur = [], 0, False, []
    i = 0
    while i < len(text):
        c = text[i]
        if quote:
            if c == "\\" and i + 1 < len(text):
                cur.append(c)
                i += 1
                c = text[i]
            elif c == '"':
                quote = False
        elif c == '"':
            quote = True
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == sep and depth == 0:
            parts.append("".join(cur))
            cur = []
            i += 1
            continue
        cur.append(c)
        i += 1
    parts.append("".join(cur))
    return [p.strip() for p in parts]


def parse_value(text):
    """A value as JSON (numbers, booleans, arrays, objects), else the trimmed text as a string."""
    text = text.strip()
    try:
        return json.loads(text)
    except ValueError:
        return text


_LINSPACE = re.compile(r"^\s*([^:,]+):([^:,]+):(\d+)\s*$")


def parse_values(text):
    """`v1,v2,...` (each a JSON value or a string) or `lo:hi:n` (n evenly spaced values, ends
    included)."""
    m = _LINSPACE.match(text)
    if m:
        try:
            lo, hi, n = float(m[1]), float(m[2]), int(m[3])
        except ValueError:
            m = None
        else:
            if n < 1:
                raise ValueError(f"{text!r}: need at least one value")
            return [float(v) for v in np.linspace(lo, hi, n)] if n > 1 else [lo]
    return [parse_value(v) for v in split_top(text)]


def _assignment(text, what):
    if "=" not in text:
        raise ValueError(f"{what} {text!r}: expected NAME=...")
    name, rest = text.split("=", 1)
    name = name.strip()
    if not name:
        raise ValueError(f"{what} {text!r}: empty name")
    return name, rest


_FUNCS = {"abs": abs, "min": min, "max": max, "round": round, **{
    f: getattr(math, f) for f in ("sqrt", "exp", "log", "log10", "sin", "cos", "tan", "radians", "degrees")}}
_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a ** b, ast.Mod: lambda a, b: a % b,
           ast.FloorDiv: lambda a, b: a // b}


def evaluate(expr, values):
    """Evaluates a derived-parameter expression: numbers, + - * / // % **, parentheses, {name}
    for another parameter of the case, and abs min max round sqrt exp log log10 sin cos tan
    radians degrees. Raises KeyError for a {name} the case lacks, ValueError for anything else."""
    names = []

    def placeholder(m):
        names.append(m[1])
        return f"_v{len(names) - 1}"

    src = re.sub(r"\{([^{}]+)\}", placeholder, expr)
    env = {}
    for i, n in enumerate(names):
        if n not in values:
            raise KeyError(n)
        env[f"_v{i}"] = values[n]
    tree = ast.parse(src, mode="eval")

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.Name) and node.id in env:
            return env[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS
                and not node.keywords):
            return _FUNCS[node.func.id](*[ev(a) for a in node.args])
        raise ValueError(f"{expr!r}: not allowed in an expression: {ast.dump(node)[:60]}")

    return ev(tree)


def build_cases(grid=None, sample=None, samples=0, seed=0, method="lhs", derive=None, cases=None):
    """The list of cases (dicts name -> value) of a sweep.

    grid: {name: [values]}, the cartesian product in the given order (the last name varies
    fastest). sample: {name: (lo, hi)}, `samples` points drawn with numpy's default_rng(seed),
    by Latin hypercube (`method="lhs"`: each range cut in `samples` equal strata, one point in
    each, strata paired at random) or independently uniform (`"uniform"`). With both, every
    grid point is combined with every sample point. derive: {name: expression} computed for
    each case in the given order (see :func:`evaluate`), skipped for a case that sets the name
    itself or lacks a name the expression uses. cases: explicit cases appended at the end.
    With none of these, one case with no parameters (the model as it is).
    """
    grid = dict(grid or {})
    sample = dict(sample or {})
    if method not in ("lhs", "uniform"):
        raise ValueError(f"method {method!r}: use 'lhs' or 'uniform'")
    for name, values in grid.items():
        if len(values) == 0:
            raise ValueError(f"grid {name}: no values")
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())] if grid else [{}]
    if sample:
        if samples < 1:
            raise ValueError("a sample needs samples >= 1")
        rng = np.random.default_rng(seed)
        draws = {}
        for name, (lo, hi) in sample.items():
            lo, hi = float(lo), float(hi)
            if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
                raise ValueError(f"sample {name}: range {lo}:{hi} must be finite with lo <= hi")
            if method == "lhs":
                u = (rng.permutation(samples) + rng.random(samples)) / samples
            else:
                u = rng.random(samples)
            draws[name] = lo + u * (hi - lo)
        drawn = [{n: float(draws[n][k]) for n in sample} for k in range(samples)]
        points = [{**p, **d} for p in points for d in drawn]
    elif samples:
        raise ValueError("samples given without any --sample range")
    out = [dict(p) for p in points] + [dict(c) for c in (cases or [])]
    for case in out:
        for name, expr in (derive or {}).items():
            if name in case:
                continue
            try:
                case[name] = evaluate(expr, case)
            except KeyError:
                pass
    if grid or sample or not cases:
        return out
    return out[1:]  # explicit cases only: no empty baseline case


# --------------------------------------------------------------------------------------------
# One run (executes on a worker)
# --------------------------------------------------------------------------------------------


def _cache_root():
    return os.environ.get("ANCF_SWEEP_CACHE") or tempfile.gettempdir()


def _materialize(digest, token, payload, name, unzip=False, executable=False):
    """Writes (or unzips) a payload once per sweep and host into a private folder; returns the
    file's path (or the unzipped folder). Safe against concurrent workers on one host."""
    final = Path(_cache_root()) / f"ancf-sweep-{token}-{digest}"
    if not final.exists():
        tmp = Path(tempfile.mkdtemp(prefix=f".ancf-sweep-{token}-", dir=_cache_root()))
        try:
            if unzip:
                zip_path = tmp / name
                zip_path.write_bytes(payload)
                with zipfile.ZipFile(zip_path) as z:
                    z.extractall(tmp / "fmu")
                zip_path.unlink()
            else:
                p = tmp / name
                p.write_bytes(payload)
                if executable:
                    p.chmod(0o755)
            try:
                os.rename(tmp, final)
            except OSError:  # another worker of this host was first
                pass
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return final / "fmu" if unzip else final / name


def cleanup(target):
    """Removes this host's cached copies of a target's files (a Target or its token); run_sweep
    calls it on every worker at the end."""
    token = target if isinstance(target, str) else target.token
    for d in Path(_cache_root()).glob(f"ancf-sweep-{token}-*"):
        shutil.rmtree(d, ignore_errors=True)


def _children_cpu():
    """CPU seconds of this process's finished child processes (the CLI runs)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _worker_name():
    return f"{socket.gethostname()}:{os.getpid()}"


def _coerce(type_, value, name):
    if type_ == "Integer":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise ValueError(f"{name}: {value!r} is not an integer")
        return int(value)
    if type_ == "Boolean":
        return bool(value)
    if type_ == "String":
        return str(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}: {value!r} is not a number")
    return float(value)


def _short(message, limit=2000):
    message = " ".join(str(message).split())
    return message if len(message) <= limit else message[: limit - 3] + "..."


def _prepare(target):
    """The one-off work of a worker (imports, unpacking the model), kept out of the run's wall
    time: the unzipped FMU folder, or the (scene, binary) paths."""
    if target.kind == "fmu":
        import fmpy.fmi2  # noqa: F401
        import fmpy.simulation  # noqa: F401

        return str(_materialize(target.digest, target.token, target.payload, "model.fmu", unzip=True))
    if target.kind == "cli":
        scene = _materialize(target.digest, target.token, target.payload, "scene.json")
        binary = _materialize(target.bin_digest, target.token, target.bin_payload, "ancf-shell", executable=True)
        return scene, binary
    raise ValueError(f"unknown target kind {target.kind!r}")


def _run_fmu(target, params, unzipdir):
    """Simulates the FMU once; returns (outputs, t_reached, error or None)."""
    from fmpy import calloc, free, read_model_description, simulate_fmu
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    start_values = {}
    for name, value in params.items():
        var = resolve_name(name, target)
        start_values[var] = _coerce(target.variables[var][1], value, name)
    md = read_model_description(unzipdir, validate=False)
    messages = []  # (status, message) of the FMU's log calls at discard/error level and above

    def logger(env, instance, status, category, message):
        if status >= 2:
            messages.append(message.decode(errors="replace").replace("%%", "%"))

    # the instance is made here (not by simulate_fmu) to capture the FMU's own messages and to
    # free it also when initialization fails
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="sweep")
    slave.instantiate(callbacks=callbacks, loggingOn=False)
    t0 = time.perf_counter()
    try:
        result = simulate_fmu(unzipdir, model_description=md, fmu_instance=slave,
                              stop_time=target.stop_time, output_interval=target.step_size,
                              start_values=start_values, output=target.outputs,
                              timeout=target.timeout)
    except Exception as e:  # invalid parameters, fmi2Error from a step, ...
        raise RuntimeError("; ".join(messages) or str(e)) from None
    finally:
        slave.freeInstance()
    elapsed = time.perf_counter() - t0
    outputs = {o: float(result[o][-1]) for o in target.outputs}
    t = float(result["time"][-1])
    error = None
    if not _reached(t, target.stop_time):
        if target.timeout is not None and elapsed > target.timeout:
            error = f"timeout: stopped after {elapsed:.3g} s (limit {target.timeout:g} s) at t = {t:g}"
        else:
            error = f"stopped at t = {t:g} before {target.stop_time:g}: " + ("; ".join(messages) or "step discarded")
    return outputs, t, error


def _reached(t, stop):
    return t >= stop - 1e-9 * max(1.0, abs(stop))


def _run_cli(target, params, prepared):
    """Runs `ancf-shell run` once; returns (outputs, t_reached, error or None)."""
    scene, binary = prepared
    sets = []
    dynamic = "dynamic" in target.scene.get("analysis", {})
    if dynamic:
        sets.append(f"analysis.dynamic.t_end={json.dumps(target.stop_time)}")
        if target.step_size is not None:
            sets.append(f"analysis.dynamic.output_interval={json.dumps(target.step_size)}")
    for name, value in params.items():
        sets.append(f"{resolve_name(name, target)}={json.dumps(value)}")
    with tempfile.TemporaryDirectory(prefix="ancf-sweep-run-", dir=_cache_root()) as tmp:
        csv = Path(tmp) / "out.csv"
        args = [str(binary), "run", str(scene), "--out", str(csv), "--quiet"]
        for s in sets:
            args += ["--set", s]
        try:
            p = subprocess.run(args, capture_output=True, text=True, timeout=target.timeout)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"timeout: killed after {target.timeout:g} s") from None
        if p.returncode != 0:
            lines = [ln.removeprefix("ancf-shell: ") for ln in p.stderr.strip().splitlines()]
            raise RuntimeError("; ".join(lines) or f"exit status {p.returncode}")
        rows = csv.read_text().strip().splitlines()
    header = rows[0].split(",")
    last = [float(x) for x in rows[-1].split(",")] if len(rows) > 1 else [math.nan] * len(header)
    values = dict(zip(header, last))
    outputs = {o: values.get(o, math.nan) for o in target.outputs}
    t = values.get("time", math.nan)
    error = None if _reached(t, target.stop_time) else f"stopped at t = {t:g} before {target.stop_time:g}"
    return outputs, t, error


def run_case(target, params, case=0):
    """Runs one case and returns its row (a dict): case, the parameters, the outputs (NaN for a
    failed run), status ("ok" or "failed"), message, wall_s, cpu_s, t_reached, worker. Never raises
    for a failed run: a bad value, a solver failure, a timeout or any exception is reported in
    the row. wall_s is the run alone (instantiate, simulate, free; or the CLI process), not the
    worker's one-off imports and unpacking; cpu_s is its CPU time (this thread's, plus the CLI
    process's)."""
    row = {"case": case, **params}
    outputs = {o: math.nan for o in target.outputs}
    t, error = math.nan, None
    try:
        prepared = _prepare(target)
    except Exception as e:
        prepared, error = None, f"cannot prepare the model on this worker: {type(e).__name__}: {e}"
    t0 = time.perf_counter()
    c0 = time.thread_time(), _children_cpu()
    if prepared is not None:
        try:
            run = _run_fmu if target.kind == "fmu" else _run_cli
            outputs, t, error = run(target, params, prepared)
        except Exception as e:
            error = _short(e) or type(e).__name__
    if error:  # a failed run reports no outputs (t_reached says how far it came)
        outputs = {o: math.nan for o in target.outputs}
    row.update(outputs)
    row.update(status="failed" if error else "ok", message=_short(error) if error else "",
               wall_s=time.perf_counter() - t0,
               cpu_s=time.thread_time() - c0[0] + _children_cpu() - c0[1], t_reached=t,
               worker=_worker_name())
    return row


# --------------------------------------------------------------------------------------------
# The sweep (client side)
# --------------------------------------------------------------------------------------------


def open_client(scheduler=None, workers=2, dashboard=None):
    """A dask.distributed Client: connected to `scheduler` (an address such as tcp://host:8786,
    or a cluster object of dask-jobqueue / dask-kubernetes), else on a new LocalCluster of
    `workers` processes with one thread each (the FMU and the solver are single-threaded)."""
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=dashboard)
    client = Client(cluster)
    client._ancf_own_cluster = cluster  # closed with the client by run_sweep
    return client


def _failed_row(case, params, target, message):
    row = {"case": case, **params, **{o: math.nan for o in target.outputs}}
    row.update(status="failed", message=_short(message), wall_s=math.nan, cpu_s=math.nan,
               t_reached=math.nan, worker="")
    return row


def _threads(client):
    try:
        return sum(client.nthreads().values())
    except Exception:
        return 0


def run_sweep(target, cases, client=None, scheduler=None, workers=2, runner=None, progress=None,
              in_flight=None):
    """Runs every case on a Dask cluster and returns the table (a pandas DataFrame, one row per
    case in case order; `table.attrs["elapsed_s"]` is the sweep's wall time, from the first
    submission to the last result; after Ctrl-C, `table.attrs["interrupted"]` is true and the
    cases not finished are failed rows).

    client: an existing dask.distributed Client (kept open); else one is opened with
    :func:`open_client` (scheduler, workers) and closed at the end. runner: the function run
    per case, `runner(target, params, case) -> row` (default :func:`run_case`). progress: called
    with each row as it arrives. in_flight: how many runs are submitted at a time (default: the
    cluster's worker threads, re-read as workers come and go, at least 1), so that no run waits
    in a worker's queue: a worker that dies takes only its own run with it. Parameter names are
    checked before anything runs (ValueError); a task that fails on the worker (an exception
    outside run_case, a worker that died) gives a failed row, and the sweep goes on.
    """
    import pandas as pd
    from dask.distributed import as_completed

    runner = runner or run_case
    cases = [dict(c) for c in cases]
    for name in dict.fromkeys(n for c in cases for n in c):
        resolve_name(name, target)
    own = client is None
    if own:
        client = open_client(scheduler, workers)
    rows = {}
    running = {}  # future -> case index
    interrupted = False
    t0 = time.perf_counter()
    try:
        # the model goes to every worker once (workers that join later fetch it from the others);
        # held by all, it draws no run to one worker for data locality
        client.wait_for_workers(1)
        remote_target = client.scatter(target, broadcast=True, hash=False)
        todo = iter(enumerate(cases))
        done = as_completed()

        def fill():
            limit = in_flight or max(_threads(client), 1)
            while len(running) < limit:
                nxt = next(todo, None)
                if nxt is None:
                    return
                i, params = nxt
                fut = client.submit(runner, remote_target, params, i, pure=False, retries=0)
                running[fut] = i
                done.add(fut)

        try:
            fill()
            for fut in done:
                i = running.pop(fut)
                try:
                    row = fut.result()
                except Exception as e:  # the task itself failed: exception, KilledWorker, ...
                    row = _failed_row(i, cases[i], target, f"worker error: {type(e).__name__}: {e}")
                fut.release()  # a result gathered is not recomputed when its worker goes
                rows[i] = row
                if progress:
                    progress(row)
                fill()
        except KeyboardInterrupt:
            interrupted = True
            client.cancel(list(running))
            for i, params in enumerate(cases):
                rows.setdefault(i, _failed_row(i, params, target, "not run: the sweep was interrupted"))
        elapsed = time.perf_counter() - t0
        remote_target.release()
        try:
            client.run(cleanup, target.token)
        except Exception:
            pass
    finally:
        running.clear()
        if own:
            cluster = getattr(client, "_ancf_own_cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    for row in rows.values():  # JSON values (CLI mode) as their JSON text
        for k, v in row.items():
            if isinstance(v, (list, dict)):
                row[k] = json.dumps(v)
    params = list(dict.fromkeys(n for c in cases for n in c))
    columns = ["case"] + params + [o for o in target.outputs if o not in params] + STATUS_COLUMNS
    table = pd.DataFrame([rows[i] for i in sorted(rows)], columns=columns)
    table.attrs["elapsed_s"] = elapsed
    table.attrs["interrupted"] = interrupted
    return table


def write_table(table, path):
    """Writes the table: Parquet for a .parquet/.pq path (needs pyarrow), else CSV (floats in
    shortest round-trip form, an empty cell where a case leaves a parameter at the model's own
    value or a failed run has no output)."""
    path = Path(path)
    if path.suffix.lower() in (".parquet", ".pq"):
        table = table.copy()
        for c in table.columns:  # a column of mixed strings and numbers: all as text
            values = table[c].dropna()
            if table[c].dtype == object and len({isinstance(v, str) for v in values}) > 1:
                table[c] = table[c].map(lambda v: v if isinstance(v, str) or v is None
                                        or (isinstance(v, float) and math.isnan(v)) else json.dumps(v))
        table.to_parquet(path, index=False)
    else:
        table.to_csv(path, index=False)


def parquet_available():
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def unit_of(name, target):
    """The unit of a parameter or output as the FMU declares it ('' when unknown)."""
    try:
        var = resolve_name(name, target) if name not in target.outputs else name
    except ValueError:
        return ""
    return target.units.get(var, "")


def plot(table, x, y, path, title=None, xlabel=None, ylabel=None):
    """Plots column y against column x for the ok rows (failed ones marked at the bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = table[table["status"] == "ok"].sort_values(x)
    bad = table[table["status"] != "ok"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(ok[x], ok[y], "o-", label=f"{y} (ok runs)")
    if len(bad) and x in bad and bad[x].notna().any():
        ymin = ok[y].min() if len(ok) else 0.0
        ax.plot(bad[x], [ymin] * len(bad), "rx", label="failed runs")
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(ylabel or y)
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def _parse_args(argv):
    p = argparse.ArgumentParser(
        prog="sweep.py",
        description="Parameter sweeps of an ancf-shell FMU or scene on Dask (docs/sweep.md).")
    model = p.add_mutually_exclusive_group(required=True)
    model.add_argument("--fmu", help="the packaged FMU to simulate (fmpy)")
    model.add_argument("--scene", help="the scene to run with the CLI (ancf-shell run --set)")
    p.add_argument("--bin", help="the CLI binary for --scene (default $ANCF_SHELL_BIN, "
                   "target/release/ancf-shell, ancf-shell on PATH)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...|LO:HI:N",
                   help="a grid axis: a list of values, or N evenly spaced values (repeatable; "
                   "the cartesian product is run)")
    p.add_argument("--sample", action="append", default=[], metavar="NAME=LO:HI",
                   help="a sampled range (repeatable)")
    p.add_argument("--samples", type=int, default=0, help="number of sample points")
    p.add_argument("--seed", type=int, default=0, help="random seed of the sample (default 0)")
    p.add_argument("--method", choices=["lhs", "uniform"], default="lhs",
                   help="sampling: Latin hypercube (default) or independent uniform")
    p.add_argument("--derive", action="append", default=[], metavar="NAME=EXPR",
                   help="a parameter computed from others, e.g. 'layers.1.angle_deg=-{layers.0.angle_deg}'")
    p.add_argument("--case", action="append", default=[], metavar="NAME=V[,NAME=V...]",
                   help="an explicit extra case (repeatable)")
    p.add_argument("--stop-time", type=float, help="simulation end time (default: the model's)")
    p.add_argument("--step-size", type=float,
                   help="communication step (FMU) / output interval (CLI); default: the model's")
    p.add_argument("--outputs", help="comma-separated outputs to report (default: all)")
    p.add_argument("--timeout", type=float, help="per-run wall-time limit, seconds")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                   "(instead of a LocalCluster)")
    p.add_argument("--dashboard", help="LocalCluster dashboard address, e.g. :8787 (default: none)")
    p.add_argument("--out", default="sweep.csv", help="the table: .csv, or .parquet/.pq (pyarrow)")
    p.add_argument("--plot", metavar="FILE.png", help="also plot an output against a parameter")
    p.add_argument("--plot-x", help="x column of --plot (default: the first parameter)")
    p.add_argument("--plot-y", help="y column of --plot (default: the first output)")
    p.add_argument("--dry-run", action="store_true", help="print the cases and exit")
    p.add_argument("--quiet", "-q", action="store_true", help="no line per finished run")
    return p.parse_args(argv)


def main(argv=None):
    a = _parse_args(argv)
    try:
        grid = {}
        for g in a.grid:
            name, rest = _assignment(g, "--grid")
            grid[name] = parse_values(rest)
        sample = {}
        for s in a.sample:
            name, rest = _assignment(s, "--sample")
            bounds = rest.split(":")
            if len(bounds) != 2:
                raise ValueError(f"--sample {s!r}: expected NAME=LO:HI")
            sample[name] = (float(bounds[0]), float(bounds[1]))
        derive = dict(_assignment(d, "--derive") for d in a.derive)
        extra = []
        for c in a.case:
            case = {}
            for piece in split_top(c):
                name, rest = _assignment(piece, "--case")
                case[name] = parse_value(rest)
            extra.append(case)
        cases = build_cases(grid, sample, a.samples, a.seed, a.method, derive, extra)
        outputs = [o.strip() for o in a.outputs.split(",")] if a.outputs else None
        if a.fmu:
            target = fmu_target(a.fmu, a.stop_time, a.step_size, outputs, a.timeout)
        else:
            target = cli_target(a.scene, a.bin, a.stop_time, a.step_size, outputs, a.timeout)
        for name in dict.fromkeys(n for c in cases for n in c):
            resolve_name(name, target)
        if Path(a.out).suffix.lower() in (".parquet", ".pq") and not parquet_available():
            raise ValueError(f"{a.out}: Parquet needs pyarrow (pip install pyarrow), or write .csv")
    except (ValueError, OSError) as e:
        print(f"sweep: {e}", file=sys.stderr)
        return 2
    if a.dry_run:
        for i, c in enumerate(cases):
            print(i, json.dumps(c))
        return 0

    def progress(row):
        if not a.quiet:
            outs = " ".join(f"{o}={row[o]:.9g}" for o in target.outputs[:3])
            tail = outs if row["status"] == "ok" else row["message"]
            print(f"[{row['case']:>4}] {row['status']:<6} {row['wall_s']:7.2f} s  {tail}", file=sys.stderr)

    t0 = time.perf_counter()
    try:
        client = open_client(a.scheduler, a.workers, a.dashboard)
    except Exception as e:
        print(f"sweep: cannot open the Dask cluster: {e}", file=sys.stderr)
        return 2
    started = time.perf_counter() - t0
    try:
        where = a.scheduler or f"a LocalCluster of {a.workers} worker(s)"
        n_workers = len(client.scheduler_info().get("workers", {}))
        print(f"sweep: {len(cases)} run(s) of {target.label} on {where} ({n_workers} worker(s) up, "
              f"{started:.1f} s to start)", file=sys.stderr)
        table = run_sweep(target, cases, client=client, progress=progress)
    finally:
        cluster = getattr(client, "_ancf_own_cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
    write_table(table, a.out)
    ok = int((table["status"] == "ok").sum())
    print(f"sweep: {len(table)} run(s), {ok} ok, {len(table) - ok} failed, in "
          f"{table.attrs['elapsed_s']:.2f} s (sum of the runs' wall times {table['wall_s'].sum():.2f} s, "
          f"CPU {table['cpu_s'].sum():.2f} s); table {a.out}", file=sys.stderr)
    if a.plot:
        params = [c for c in table.columns if c not in ["case"] + target.outputs + STATUS_COLUMNS]
        x = a.plot_x or (params[0] if params else "case")
        y = a.plot_y or target.outputs[0]
        ux, uy = unit_of(x, target), unit_of(y, target)
        plot(table, x, y, a.plot, title=f"{Path(target.label).name}: {len(table)} runs, {y} at t = {target.stop_time:g}",
             xlabel=f"{x} ({ux})" if ux else x, ylabel=f"{y} ({uy})" if uy else y)
        print(f"sweep: figure {a.plot}", file=sys.stderr)
    return 130 if table.attrs.get("interrupted") else 0


if __name__ == "__main__":
    sys.exit(main())
