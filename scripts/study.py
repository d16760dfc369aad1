#!/usr/bin/env python3
"""Speed-accuracy study of the ANCF shell solver, and the report figures.

Runs the release CLI (target/release/ancf-shell) on the bundled scenes with `--set` overrides,
measures the error against reference data and the solver's wall time, and writes

    docs/study.md            method, tables, Pareto fronts, recommended settings, presets
    docs/figures/*.png       tip histories, mesh convergence, Pareto fronts

Usage (from the repository root):

    .venv/bin/python scripts/study.py                 # everything, from scratch
    .venv/bin/python scripts/study.py --cache FILE    # keep/reuse raw run results in FILE

Timings are the solver's own `wall time` line: the median of 3 runs, or a single run where the
first run took longer than --long seconds. Runs are strictly sequential.
"""

import argparse
import json
import math
import os
import platform
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "ancf-shell"
SCENES = "fmu/scenes"
DOC = ROOT / "docs" / "study.md"
FIG = ROOT / "docs" / "figures"
GOLD_ISO = ROOT / "tests/data/chrono/UT_ANCFShellIso.txt"
GOLD_LAM = ROOT / "tests/data/chrono/UT_ANCFShellLam.txt"

LAM_STATIC = f"{SCENES}/ort_cylinder_static.json"
ISO_STATIC = f"{SCENES}/iso_plate_static.json"
ISO_DYN = f"{SCENES}/iso_plate.json"
LAM_DYN = f"{SCENES}/ort_cylinder.json"

ANSYS = -0.80207          # ANSYS 64x64 SHELL181 tip uz of the static laminate (m)
ISO_END = -0.643744       # golden Iso tip z at 4 s (the damped end state; 4x4 mesh)
T_SWEEP = 1.0             # simulated time of every dynamic sweep run (s)
OUT_DT = 0.04             # row interval of the dynamic sweep runs (s): a multiple of every dt swept
LEVELS = (0.10, 0.01, 0.001)
INT = "analysis.dynamic.integrator"

# ---------------------------------------------------------------------------------------------
# running the CLI
# ---------------------------------------------------------------------------------------------

RE_STEPS = re.compile(r"^steps\s+(\d+) \((\d+) cut-backs[,)]", re.M)
RE_NEWTON = re.compile(r"^newton\s+(\d+) iterations \(([\d.]+) per step\), (\d+) factorizations", re.M)
RE_WALL = re.compile(r"^wall time\s+([\d.]+) s", re.M)


class Runner:
    """Runs the CLI with --set overrides; median-of-N timing; optional JSON cache of results."""

    def __init__(self, tmp, cache=None, reps=3, long_run=5.0, timeout=300.0, log=True):
        self.tmp = Path(tmp)
        self.cache_path = Path(cache) if cache else None
        self.cache = {}
        if self.cache_path and self.cache_path.exists():
            self.cache = json.loads(self.cache_path.read_text())
        self.reps, self.long_run, self.timeout, self.log = reps, long_run, timeout, log
        self.count = 0
        self.used = set()
        self.fresh = 0

    def save(self):
        if self.cache_path:
            self.cache_path.write_text(json.dumps(self.cache))

    def run(self, scene, sets=None, reps=None, label=""):
        """sets: ordered {dotted.path: value}; applied in order (values JSON-encoded)."""
        sets = dict(sets or {})
        reps = self.reps if reps is None else reps
        # canonical key; the overrides themselves are applied in insertion order (an `integrator={}`
        # reset always comes before its sub-fields)
        key = json.dumps([scene, sorted((k, json.dumps(v)) for k, v in sets.items())])
        self.used.add(key)
        hit = self.cache.get(key)
        if hit is not None and (not hit["ok"] or hit["long"] or len(hit["walls"]) >= reps):
            return hit
        csv = self.tmp / f"run{self.count}.csv"
        self.count += 1
        self.fresh += 1
        cmd = [str(BIN), "run", scene, "--quiet", "--out", str(csv)]
        cmd += [f"--set={k}={json.dumps(v)}" for k, v in sets.items()]
        walls, res = [], {"ok": False, "error": "", "sets": sets, "scene": scene, "long": False}
        for rep in range(reps):
            try:
                p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=self.timeout)
            except subprocess.TimeoutExpired:
                res["error"] = f"timeout after {self.timeout:.0f} s"
                break
            if p.returncode != 0:
                msg = (p.stderr.strip().splitlines() or ["exit %d" % p.returncode])[-1]
                res["error"] = msg.replace("ancf-shell: ", "")
                break
            walls.append(float(RE_WALL.search(p.stdout).group(1)))
            if rep == 0:
                s, n = RE_STEPS.search(p.stdout), RE_NEWTON.search(p.stdout)
                res.update(steps=int(s.group(1)), cutbacks=int(s.group(2)),
                           iterations=int(n.group(1)), factorizations=int(n.group(3)))
                head = csv.read_text().splitlines()[0].split(",")
                data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
                res["columns"] = {h: data[:, i].tolist() for i, h in enumerate(head)}
                if walls[0] > self.long_run:
                    res["long"] = True
                    break
        res["walls"] = walls
        if walls and not res["error"]:
            res["ok"] = True
            res["wall"] = statistics.median(walls)
        if csv.exists():
            csv.unlink()
        if self.log:
            desc = " ".join(f"{k.split('.')[-1]}={v}" for k, v in sets.items())
            state = f"{res['wall']:.3f} s x{len(walls)}" if res["ok"] else "FAILED " + res["error"][:80]
            print(f"  [{label}] {Path(scene).stem} {desc}: {state}", flush=True)
        self.cache[key] = res
        self.save()
        return res


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------

def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def pareto(points):
    """points: (wall, err, payload) -> the non-dominated ones, by increasing wall time."""
    front, best = [], math.inf
    for p in sorted((p for p in points if p[0] is not None and p[1] is not None), key=lambda p: (p[0], p[1])):
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def cheapest(points, level):
    ok = [p for p in points if p[0] is not None and p[1] is not None and p[1] <= level]
    return min(ok, key=lambda p: p[0]) if ok else None


def pct(x, digits=3):
    if x is None or not np.isfinite(x):
        return "—"
    return f"{100 * x:.{digits}g} %"


def sec(x):
    if x is None:
        return "—"
    return f"{x:.3g} s" if x >= 0.01 else f"{1000 * x:.2g} ms"


def table(headers, rows):
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def lam_mesh(n):
    return {"mesh.cylinder_panel.nx": n, "mesh.cylinder_panel.ny": n}


def plate_mesh(n):
    return {"mesh.plate.nx": n, "mesh.plate.ny": n}


FAMILIES = {
    # the scene's own integrator block: alpha 0, a0 = 0, symmetric tangent, 100 iterations
    "chrono": "Chrono-compatible (α 0, a0 zero)",
    # the solver's defaults (alpha -0.05, consistent a0, 20 iterations) with the exact tangent
    "hht": "default HHT (α −0.05, a0 consistent)",
}


def dyn(family, dt, reltol, jac, extra=None, t_end=T_SWEEP):
    s = {}
    if family == "hht":
        # the study's HHT family keeps the exact tangent it was measured with (the default
        # tangent is the symmetric part since 2026-12-21: BENCHMARKS.md, "Damped models")
        s[INT] = {"tangent": "exact"}
    s.update({"analysis.dynamic.t_end": t_end, "analysis.dynamic.dt": dt, "analysis.dynamic.output_interval": OUT_DT,
              f"{INT}.reltol": reltol, f"{INT}.jacobian": jac})
    s.update({f"{INT}.{k}": v for k, v in (extra or {}).items()})
    return s


def static_final(res, col="tip.uz"):
    if not res["ok"]:
        return None
    c = res["columns"]
    if abs(c["time"][-1] - 1.0) > 1e-9:
        return None
    return c[col][-1]


def status(res):
    if res["ok"]:
        return "ok" + (" (1 run)" if len(res["walls"]) == 1 else "")
    return "FAILED: " + res["error"].replace("|", "/")[:90]


# ---------------------------------------------------------------------------------------------
# 1. static laminate
# ---------------------------------------------------------------------------------------------

LAM_VARIANTS = {
    "default (2x2x2, ANS+EAS)": {},
    "ANS off": {"element.ans": False},
    "EAS off": {"element.eas": False},
    "in-plane 3x3": {"element.in_plane_points": 3},
    "thickness 1/layer": {"element.thickness_points": 1},
    "thickness 3/layer": {"element.thickness_points": 3},
}
DEFAULT_EL = "default (2x2x2, ANS+EAS)"
LAM_MESHES = [2, 4, 8, 16, 32]
LAM_FINE = 64


def study_static(R):
    print("static laminate: mesh x element variants", flush=True)
    rows = []
    for vname, vs in LAM_VARIANTS.items():
        for n in LAM_MESHES + ([LAM_FINE] if not vs else []):
            r = R.run(LAM_STATIC, {**lam_mesh(n), **vs}, label="static")
            rows.append(dict(group=vname, n=n, res=r, uz=static_final(r), load_steps=5, tol=1e-10))
    ref = next(r["uz"] for r in rows if r["group"] == DEFAULT_EL and r["n"] == LAM_FINE)
    print("static laminate: Newton tolerance x load steps", flush=True)
    combos = [(n, ls, tol) for n in (8, 16) for ls in (1, 2, 5, 10) for tol in (1e-2, 1e-4, 1e-6, 1e-10)]
    combos += [(4, 1, 1e-4), (4, 1, 1e-6), (32, 1, 1e-6), (32, 2, 1e-6), (32, 2, 1e-10), (64, 1, 1e-6)]
    solver = []
    for n, ls, tol in combos:
        s = {**lam_mesh(n), "analysis.static.load_steps": ls, "analysis.static.tolerance": tol}
        r = R.run(LAM_STATIC, s, label="static-solver")
        solver.append(dict(group="solver", n=n, res=r, uz=static_final(r), load_steps=ls, tol=tol))
    base = {r["n"]: r["uz"] for r in rows if r["group"] == DEFAULT_EL}
    for r in rows + solver:
        ok = r["uz"] is not None
        r["e_ansys"] = abs(r["uz"] - ANSYS) / abs(ANSYS) if ok else None
        r["e_own"] = abs(r["uz"] - ref) / abs(ref) if ok and r["n"] != LAM_FINE else None
        r["e_solver"] = (abs(r["uz"] - base[r["n"]]) / abs(base[r["n"]])
                         if ok and r["group"] == "solver" and base.get(r["n"]) else 0.0 if ok else None)
        r["wall"] = r["res"].get("wall")
    return rows, solver, ref


def static_richardson(rows):
    d = {r["n"]: r["uz"] for r in rows if r["group"] == DEFAULT_EL}
    if all(d.get(n) is not None for n in (16, 32, 64)):
        d1, d2 = d[16] - d[32], d[32] - d[64]
        if d2 != 0 and d1 / d2 > 1:
            p_obs = math.log2(d1 / d2)
            return p_obs, d[64] - d2 / (2 ** p_obs - 1), d[64]
    return None


def static_desc(r):
    el = "default element" if r["group"] in ("solver", DEFAULT_EL) else r["group"]
    return (f"{r['n']}x{r['n']}, {el}, {r['load_steps']} load step{'s' if r['load_steps'] > 1 else ''}, "
            f"tol {r['tol']:.0e}")


def recommend_static(points, levels=LEVELS):
    """Cheapest point within each level whose solver share is at most a tenth of the level."""
    rows = []
    for lv in levels:
        ok = [p for p in points if p[1] is not None and p[1] <= lv and p[2]["e_solver"] <= lv / 10]
        p = min(ok, key=lambda p: p[0]) if ok else None
        rows.append([pct(lv), "not reached" if p is None else static_desc(p[2]),
                     "—" if p is None else pct(p[1]), "—" if p is None else sec(p[0])])
    return table(["accuracy level", "cheapest setting meeting it", "error", "wall time"], rows)


# ---------------------------------------------------------------------------------------------
# 2. Iso plate, dynamic
# ---------------------------------------------------------------------------------------------

def load_gold_iso():
    g = np.loadtxt(GOLD_ISO)
    return g[:, 0], g[:, 1]


def dyn_configs():
    c = []
    # Chrono-compatible integrator (the scene's), 4x4
    for dt in (1e-3, 2e-3, 5e-3, 1e-2):
        for rt in (1e-2, 1e-4):
            c.append(("chrono", 4, dt, rt, "once_per_step", {}))
    for rt in (1e-3, 1e-5, 1e-6):
        c.append(("chrono", 4, 1e-3, rt, "once_per_step", {}))
    for dt, rt in ((1e-3, 1e-2), (1e-3, 1e-4), (5e-3, 1e-4)):
        c.append(("chrono", 4, dt, rt, "reuse", {}))
    for dt in (1e-3, 5e-3):
        c.append(("chrono", 4, dt, 1e-4, "every_iteration", {}))
    c.append(("chrono", 4, 1e-3, 1e-4, "once_per_step", {"initial_acceleration": "consistent"}))
    # the solver's default HHT, 4x4
    for dt in (1e-3, 2e-3, 5e-3, 1e-2, 2e-2):
        for rt in (1e-2, 1e-4):
            for jac in ("reuse", "once_per_step"):
                c.append(("hht", 4, dt, rt, jac, {}))
    for dt in (1e-3, 5e-3, 1e-2):
        c.append(("hht", 4, dt, 1e-4, "every_iteration", {}))
    for dt in (1e-3, 5e-3):
        c.append(("hht", 4, dt, 1e-6, "reuse", {}))
    # other meshes (compared against the 16x16 reference only)
    for n in (2, 8):
        for dt in (1e-3, 5e-3) + ((1e-2,) if n == 2 else ()):
            c.append(("hht", n, dt, 1e-4, "reuse", {}))
        c.append(("chrono", n, 1e-3, 1e-4, "once_per_step", {}))
    c.append(("hht", 8, 5e-3, 1e-4, "once_per_step", {}))
    c.append(("hht", 8, 1e-2, 1e-2, "once_per_step", {}))
    # error-controlled steps: dt is the first and the largest step
    for tol in EC_TOLERANCES:
        c.append(("hht", 4, 2e-2, 1e-6, "reuse", {"error_tolerance": tol}))
    return c


EC_TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)
REF16 = ("hht", 16, 1e-3, 1e-6, "reuse", {})
REF4T = ("hht", 4, 2.5e-4, 1e-8, "once_per_step", {})


def dyn_run(R, cfg, reps=None, label="dyn"):
    fam, n, dt, rt, jac, extra = cfg
    return R.run(ISO_DYN, {**plate_mesh(n), **dyn(fam, dt, rt, jac, extra)}, reps=reps, label=label)


def dyn_desc(r):
    ex = "".join(f", {k.replace('_', ' ')} {v}" for k, v in r["extra"].items())
    return f"{r['n']}x{r['n']}, {r['family']}, dt {r['dt']:g} s, reltol {r['reltol']:.0e}, {r['jac']}{ex}"


def study_dynamic(R):
    gt, gz = load_gold_iso()
    print("iso dynamic: references", flush=True)
    ref16 = dyn_run(R, REF16, reps=1, label="dyn-ref")
    ref4t = dyn_run(R, REF4T, reps=1, label="dyn-ref")
    for r in (ref16, ref4t):
        if not r["ok"]:
            raise SystemExit("reference run failed: " + r["error"])
    rt_, rz = np.array(ref16["columns"]["time"]), np.array(ref16["columns"]["tip.z"])
    tt, tz = np.array(ref4t["columns"]["time"]), np.array(ref4t["columns"]["tip.z"])
    win = gt <= T_SWEEP + 1e-12
    peak_gold = float(np.max(np.abs(gz[win])))
    peak_ref = float(np.max(np.abs(rz)))
    peak_4 = float(np.max(np.abs(tz)))

    def errs(res, n):
        if not res["ok"]:
            return None, None, None
        t, z = np.array(res["columns"]["time"]), np.array(res["columns"]["tip.z"])
        e_ref = float(np.max(np.abs(z - np.interp(t, rt_, rz))) / peak_ref)
        if n != 4:
            return None, e_ref, None
        e_gold = float(np.max(np.abs(z - np.interp(t, gt, gz))) / peak_gold)
        e_time = float(np.max(np.abs(z - np.interp(t, tt, tz))) / peak_4)
        return e_gold, e_ref, e_time

    print("iso dynamic: integrator sweep and meshes", flush=True)
    rows = []
    for cfg in dyn_configs():
        r = dyn_run(R, cfg)
        e_gold, e_ref, e_time = errs(r, cfg[1])
        rows.append(dict(family=cfg[0], n=cfg[1], dt=cfg[2], reltol=cfg[3], jac=cfg[4], extra=cfg[5], res=r,
                         wall=r.get("wall"), e_gold=e_gold, e_ref=e_ref, e_time=e_time))
    # Richardson estimate of the mesh error of the reference from the 4x4 / 8x8 runs (default HHT,
    # dt 1 ms): e(n) = |z_n - z_16| ~ E(n) - E(16) with E(n) = C n^-p
    pick = {r["n"]: r["e_ref"] for r in rows if r["family"] == "hht" and r["dt"] == 1e-3 and r["jac"] == "reuse"
            and r["reltol"] == 1e-4 and not r["extra"]}
    rich = None
    if pick.get(4) and pick.get(8) and pick[4] > pick[8]:
        p = math.log2(pick[4] / pick[8] - 1)
        e16 = pick[8] / (2 ** p - 1)
        rich = dict(p=p, E16=e16, E8=pick[8] + e16, E4=pick[4] + e16, E32=e16 / 2 ** p)
    # a step that was cut back must grow again across output rows: rows every step (the default
    # output_interval = dt) against rows every OUT_DT (the step controller once forgot its count
    # of good steps at every row)
    cfg = ("hht", 4, 2e-3, 1e-4, "once_per_step", {})
    every_row = {k: v for k, v in dyn(cfg[0], *cfg[2:5]).items() if k != "analysis.dynamic.output_interval"}
    rows_dt = R.run(ISO_DYN, {**plate_mesh(4), **every_row}, label="dyn-rows")
    rows_40 = dyn_run(R, cfg)
    g_vs_4t = float(np.max(np.abs(np.interp(tt, gt, gz) - tz)) / peak_4)
    info = dict(peak_gold=peak_gold, peak_ref=peak_ref, ref16=ref16, ref4t=ref4t, rich=rich, gold_vs_ref4t=g_vs_4t,
                rows_dt=rows_dt, rows_40=rows_40)
    return rows, info


# ---------------------------------------------------------------------------------------------
# 3. presets (proposed in docs/study.md; measured here on both cases)
# ---------------------------------------------------------------------------------------------

# n: elements along each side of the panel (nx = ny = n for `plate` and `cylinder_panel`), i.e. an
# element size of about span/n in each in-plane direction. dt = T1 / dt_per_period, rounded down
# to 1, 2 or 5 x 10^k. The integrator is the solver's default HHT (alpha -0.05, consistent a0).
PRESETS = {
    "coarse": dict(n=4, in_plane_points=2, thickness_points=2, ans=True, eas=True,
                   static_tolerance=1e-4, load_steps=1, dt_per_period=50, reltol=1e-2, jacobian="once_per_step"),
    "standard": dict(n=8, in_plane_points=2, thickness_points=2, ans=True, eas=True,
                     static_tolerance=1e-6, load_steps=1, dt_per_period=100, reltol=1e-4, jacobian="once_per_step"),
    "fine": dict(n=32, in_plane_points=2, thickness_points=2, ans=True, eas=True,
                 static_tolerance=1e-10, load_steps=2, dt_per_period=500, reltol=1e-6, jacobian="reuse"),
}
ISO_DYN_MAX_N = 16   # the dynamic Iso plate is measured up to 16x16 (32x32 is out of the time budget)


def first_period(t, z):
    """Period of the first mode from the zero crossings of z - z(end) in the golden record."""
    d = z - z[-1]
    idx = np.where(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]
    tc = t[idx]
    return float(2 * np.mean(np.diff(tc[:6]))) if len(tc) >= 3 else float("nan")


def round_dt(dt):
    k = math.floor(math.log10(dt))
    m = dt / 10 ** k
    m = 5 if m >= 5 else 2 if m >= 2 else 1
    return float(f"{m}e{k}")


def study_presets(R, static_ref, drows, dinfo, T1):
    gt, gz = load_gold_iso()
    rt_ = np.array(dinfo["ref16"]["columns"]["time"])
    rz = np.array(dinfo["ref16"]["columns"]["tip.z"])
    tt = np.array(dinfo["ref4t"]["columns"]["time"])
    tz = np.array(dinfo["ref4t"]["columns"]["tip.z"])
    out = {}
    print("presets", flush=True)
    for name, p in PRESETS.items():
        el = {}
        for f in ("in_plane_points", "thickness_points", "ans", "eas"):
            if p[f] != {"in_plane_points": 2, "thickness_points": 2, "ans": True, "eas": True}[f]:
                el[f"element.{f}"] = p[f]
        s = {**lam_mesh(p["n"]), **el, "analysis.static.load_steps": p["load_steps"],
             "analysis.static.tolerance": p["static_tolerance"]}
        rs = R.run(LAM_STATIC, s, label=f"preset {name}")
        uz = static_final(rs)
        n_iso = min(p["n"], ISO_DYN_MAX_N)
        dt = round_dt(T1 / p["dt_per_period"])
        cfg = ("hht", n_iso, dt, p["reltol"], p["jacobian"], {})
        is_ref = cfg == REF16
        rd = dyn_run(R, cfg, reps=1 if is_ref else None, label=f"preset {name}")
        e_ref = e_gold = e_time = None
        if rd["ok"]:
            t, z = np.array(rd["columns"]["time"]), np.array(rd["columns"]["tip.z"])
            if not is_ref:
                e_ref = float(np.max(np.abs(z - np.interp(t, rt_, rz))) / dinfo["peak_ref"])
            if n_iso == 4:
                e_gold = float(np.max(np.abs(z - np.interp(t, gt, gz))) / dinfo["peak_gold"])
        # time-integration share: the same time settings on the 4x4 mesh against the time-converged 4x4
        r4 = dyn_run(R, ("hht", 4, dt, p["reltol"], p["jacobian"], {}), label=f"preset {name} 4x4")
        if r4["ok"]:
            t, z = np.array(r4["columns"]["time"]), np.array(r4["columns"]["tip.z"])
            e_time = float(np.max(np.abs(z - np.interp(t, tt, tz))) / np.max(np.abs(tz)))
        out[name] = dict(p=p, n_iso=n_iso, dt=dt, static=rs, uz=uz, is_ref=is_ref,
                         e_ansys=abs(uz - ANSYS) / abs(ANSYS) if uz is not None else None,
                         e_own=abs(uz - static_ref) / abs(static_ref) if uz is not None and p["n"] != LAM_FINE else None,
                         dyn=rd, e_gold=e_gold, e_ref=e_ref, e_time=e_time)
    return out


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------

def _history(ax_top, ax_bot, gt, gz, t, z, gold_label, our_label, title, loc):
    ax_top.plot(gt, gz, "k-", lw=2.4, alpha=0.35, label=gold_label)
    ax_top.plot(t, z, "C0-", lw=1.0, label=our_label)
    ax_top.set_ylabel("tip z (m)")
    ax_top.legend(loc=loc)
    ax_top.set_title(title)
    ax_top.grid(alpha=0.3)
    ax_bot.plot(t, 1e3 * (z - np.interp(t, gt, gz)), "C3-", lw=0.8)
    ax_bot.set_ylabel("ours − golden (mm)")
    ax_bot.set_xlabel("time (s)")
    ax_bot.grid(alpha=0.3)


def fig_tip_history_iso(R):
    r = R.run(ISO_DYN, {}, reps=1, label="fig")
    gt, gz = load_gold_iso()
    t, z = np.array(r["columns"]["time"]), np.array(r["columns"]["tip.z"])
    d = z - np.interp(t, gt, gz)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, gridspec_kw=dict(height_ratios=[3, 1.3]))
    _history(a, b, gt, gz, t, z, "Chrono golden (UT_ANCFShellIso.txt)", "ancf-shell, 4x4, HHT dt 1 ms",
             "Isotropic plate: tip z under a sudden −50 N corner load", "lower right")
    fig.tight_layout()
    fig.savefig(FIG / "tip_history_iso.png", dpi=130)
    plt.close(fig)
    return dict(max_dev=float(np.max(np.abs(d))), at=float(t[np.argmax(np.abs(d))]), end=float(z[-1]),
                wall=r["wall"], steps=r["steps"])


def fig_tip_history_lam(R):
    r = R.run(LAM_DYN, {}, reps=1, label="fig")
    g = np.loadtxt(GOLD_LAM)
    gt, gz = g[:, 0], g[:, 1]   # golden columns: t, tip z, tip x, tip y
    t, z = np.array(r["columns"]["time"]), np.array(r["columns"]["tip.z"])
    d = z - np.interp(t, gt, gz)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, gridspec_kw=dict(height_ratios=[3, 1.3]))
    _history(a, b, gt, gz, t, z, "Chrono golden (UT_ANCFShellLam.txt)", "ancf-shell, 6x6, HHT dt 2 ms",
             "Laminated (±20°) quarter cylinder: tip z under a sudden −10 N load", "upper right")
    fig.tight_layout()
    fig.savefig(FIG / "tip_history_lam.png", dpi=130)
    plt.close(fig)
    return dict(max_dev=float(np.max(np.abs(d))), at=float(t[np.argmax(np.abs(d))]), end=float(z[-1]),
                gold_end=float(gz[-1]), wall=r["wall"], travel=float(np.max(np.abs(gz - 1.0))))


def fig_convergence_laminate(rows):
    fig, (a, b) = plt.subplots(1, 2, figsize=(11.5, 4.5))
    for i, vname in enumerate(LAM_VARIANTS):
        pts = [(r["n"], r["uz"]) for r in rows if r["group"] == vname and r["uz"] is not None]
        if not pts:
            continue
        n, uz = zip(*pts)
        style = dict(marker="os^vD<"[i], color=f"C{i}", lw=1.6 if i == 0 else 1.0, ms=5)
        if vname != "ANS off":
            a.plot(n, uz, label=vname, **style)
        b.loglog(n, [abs(u - ANSYS) / abs(ANSYS) for u in uz], label=vname, **style)
    a.axhline(ANSYS, color="k", ls="--", lw=1, label="ANSYS 64x64 SHELL181: −0.80207 m")
    a.set_xscale("log", base=2)
    a.set_xticks(LAM_MESHES + [LAM_FINE], [str(n) for n in LAM_MESHES + [LAM_FINE]])
    a.set_xlabel("elements per side n (n x n mesh)")
    a.set_ylabel("tip uz (m)")
    a.set_title("Static laminate: tip vertical displacement")
    a.grid(alpha=0.3, which="both")
    a.legend(fontsize=8, loc="upper right")
    ans = [r for r in rows if r["group"] == "ANS off" and r["uz"] is not None]
    if ans:
        a.text(0.03, 0.35, "ANS off (not shown): " + ", ".join(f"{r['uz']:.3f}" for r in ans) + " m",
               transform=a.transAxes, fontsize=7, color="C1")
    for lv in LEVELS:
        b.axhline(lv, color="grey", lw=0.6, ls=":")
    b.set_xscale("log", base=2)
    b.set_xticks(LAM_MESHES + [LAM_FINE], [str(n) for n in LAM_MESHES + [LAM_FINE]])
    b.set_xlabel("elements per side n")
    b.set_ylabel("|uz − ANSYS| / |ANSYS|")
    b.set_title("Relative error against ANSYS")
    b.grid(alpha=0.3, which="both")
    b.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(FIG / "convergence_laminate.png", dpi=130)
    plt.close(fig)


def fig_convergence_iso(R):
    pts = []
    for n in (2, 4, 8, 16, 32):
        r = R.run(ISO_STATIC, plate_mesh(n), reps=1, label="fig")
        pts.append((n, static_final(r, "tip.z"), r.get("wall")))
    fig, ax = plt.subplots(figsize=(6.4, 4.3))
    good = [p for p in pts if p[1] is not None]
    ax.plot([p[0] for p in good], [p[1] for p in good], "o-", color="C0",
            label="ancf-shell, static (ANS+EAS, 2x2x2)")
    ax.axhline(ISO_END, color="k", ls="--", lw=1, label="golden tip z at 4 s (4x4): −0.643744 m")
    ax.set_xscale("log", base=2)
    ax.set_xticks([p[0] for p in pts], [str(p[0]) for p in pts])
    ax.set_xlabel("elements per side n (n x n mesh)")
    ax.set_ylabel("tip z (m)")
    ax.set_title("Isotropic plate, static: tip z against mesh")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(FIG / "convergence_iso.png", dpi=130)
    plt.close(fig)
    return pts


def _log_labels(axis):
    """Plain labels on a log axis: decades and their 2 and 5 multiples."""
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))

    def minor(v, _):
        m = v / 10 ** math.floor(math.log10(v) + 1e-9)
        return f"{v:g}" if round(m) in (2, 5) and abs(m - round(m)) < 1e-6 else ""
    axis.set_minor_formatter(FuncFormatter(minor))


def _pareto_panel(ax, groups, title, ylabel):
    allp = []
    for i, (gname, pts) in enumerate(groups.items()):
        pts = [p for p in pts if p[1] is not None and p[0] is not None]
        if not pts:
            continue
        allp += pts
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "os^vD<>ph*"[i % 10],
                  color=f"C{i % 10}", ms=5, alpha=0.8, ls="none", label=gname)
    front = pareto(allp)
    if front:
        xs, ys = [], []
        for j, p in enumerate(front):
            xs.append(p[0])
            ys.append(p[1])
            if j + 1 < len(front):
                xs.append(front[j + 1][0])
                ys.append(p[1])
        ax.plot(xs, ys, "k-", lw=1.2, alpha=0.7, label="Pareto front")
    for lv in LEVELS:
        ax.axhline(lv, color="grey", lw=0.6, ls=":")
    _log_labels(ax.xaxis)
    ax.tick_params(axis="x", which="minor", labelsize=7)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6.5, framealpha=0.7)


def fig_pareto_static(rows, solver):
    ga, gb = {}, {}
    for r in rows + solver:
        g = r["group"] if r["group"] != "solver" else "default element: load steps / tolerance"
        ga.setdefault(g, []).append((r["wall"], r["e_ansys"], r))
        gb.setdefault(g, []).append((r["wall"], r["e_own"], r))
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8))
    _pareto_panel(a, ga, "Static laminate vs ANSYS (−0.80207 m)", "relative error in tip uz")
    _pareto_panel(b, gb, "Static laminate vs own 64x64 reference (meshes up to 32x32)", "relative error in tip uz")
    fig.tight_layout()
    fig.savefig(FIG / "pareto_static.png", dpi=130)
    plt.close(fig)


def fig_pareto_dynamic(rows):
    ga, gt, gb = {}, {}, {}
    for r in rows:
        if r["n"] == 4:
            k = f"{r['family']}, {r['jac']}" + (", a0 consistent" if "initial_acceleration" in r["extra"] else "") \
                + (", error-controlled" if "error_tolerance" in r["extra"] else "")
            ga.setdefault(k, []).append((r["wall"], r["e_gold"], r))
            gt.setdefault(k, []).append((r["wall"], r["e_time"], r))
        gb.setdefault(f"{r['n']}x{r['n']}, {r['family']}", []).append((r["wall"], r["e_ref"], r))
    fig, axs = plt.subplots(1, 3, figsize=(17, 5))
    yl = "max |Δ tip z| / peak |tip z|"
    _pareto_panel(axs[0], ga, f"Iso plate 4x4, 0–{T_SWEEP:g} s, vs Chrono golden", yl)
    _pareto_panel(axs[1], gt, f"Iso plate 4x4, 0–{T_SWEEP:g} s, vs time-converged 4x4", yl)
    _pareto_panel(axs[2], gb, f"Iso plate, 0–{T_SWEEP:g} s, vs own 16x16 reference", yl)
    fig.tight_layout()
    fig.savefig(FIG / "pareto_dynamic.png", dpi=130)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------------

def recommend_table(points, desc, levels=LEVELS):
    rows = []
    for lv in levels:
        p = cheapest(points, lv)
        rows.append([pct(lv), "not reached" if p is None else desc(p[2]),
                     "—" if p is None else pct(p[1]), "—" if p is None else sec(p[0])])
    return table(["accuracy level", "cheapest setting meeting it", "error", "wall time"], rows)


def front_table(points, desc):
    return table(["wall time", "error", "setting"], [[sec(p[0]), pct(p[1]), desc(p[2])] for p in pareto(points)])


def find(rows, **kw):
    for r in rows:
        if all(r.get(k) == v for k, v in kw.items()):
            return r
    return None


def write_report(ctx):
    rows, solver, ref = ctx["static"]
    drows, dinfo = ctx["dynamic"]
    L = []
    w = L.append
    w("# Speed-accuracy study")
    w("")
    w("Generated by `scripts/study.py`; do not edit by hand. To regenerate these tables and all the PNGs")
    w("below (`docs/figures/*.png`, except `scaling.png`, which is made elsewhere), run from the repository root:")
    w("")
    w("```sh")
    w("cargo build --release                                      # target/release/ancf-shell")
    w("python3 -m venv .venv && .venv/bin/pip install matplotlib  # once")
    w(".venv/bin/python scripts/study.py")
    w("```")
    w("")
    if ctx["fresh"] >= ctx["nruns"]:
        w(f"The last run, on {ctx['date']} at commit {ctx['commit']}, took {ctx['elapsed'] / 60:.1f} min "
          f"({ctx['nruns']} distinct settings, all run afresh) on the machine below.")
    else:
        w(f"The last run, on {ctx['date']} at commit {ctx['commit']}, took {ctx['elapsed'] / 60:.1f} min, but "
          f"took {ctx['nruns'] - ctx['fresh']} of its "
          f"{ctx['nruns']} settings from a `--cache` file; a fresh run takes longer.")
    w("")
    # ---------------- summary
    w("## Summary")
    w("")
    w("Cheapest measured settings per accuracy level (details and the reasoning in the sections below):")
    w("")
    srows = []
    pts_sa = [(r["wall"], r["e_ansys"], r) for r in rows + solver if r["res"]["ok"]]
    pts_sb = [(r["wall"], r["e_own"], r) for r in rows + solver if r["res"]["ok"] and r["e_own"] is not None]
    pg = [(r["wall"], r["e_gold"], r) for r in drows if r["res"]["ok"] and r["e_gold"] is not None]
    pr = [(r["wall"], r["e_ref"], r) for r in drows if r["res"]["ok"]]
    ptm = [(r["wall"], r["e_time"], r) for r in drows if r["res"]["ok"] and r["e_time"] is not None]

    def rec(points, lv, desc, static=False):
        ok = [p for p in points if p[1] is not None and p[1] <= lv and (not static or p[2]["e_solver"] <= lv / 10)]
        p = min(ok, key=lambda p: p[0]) if ok else None
        return "not reached" if p is None else f"{desc(p[2])}: {pct(p[1])}, {sec(p[0])}"

    for lv in LEVELS:
        srows.append([pct(lv), rec(pts_sa, lv, static_desc, True), rec(pg, lv, dyn_desc), rec(pr, lv, dyn_desc)])
    w(table(["level", "static laminate vs ANSYS", f"Iso plate 4x4 (0–{T_SWEEP:g} s) vs golden",
             f"Iso plate (0–{T_SWEEP:g} s) vs own 16x16"], srows))
    w("")
    for line in ctx["findings"]:
        w(f"- {line}")
    w("")
    w("## Method")
    w("")
    w(f"- **Machine:** {ctx['cpu']} (`/proc/cpuinfo` model name), {ctx['ncpu']} logical cores, {ctx['os']}; the")
    w(f"  machine was shared with other jobs (load average {ctx['load0']:.1f} at the start of the run,")
    w(f"  {ctx['load1']:.1f} at the end), so timings carry a noise of some ±20 % and are slower than on an idle")
    w("  machine. Compare timings with each other, not with other machines.")
    w("- **Solver:** `target/release/ancf-shell run SCENE --quiet --out FILE --set path=value ...` on the bundled")
    w("  scenes; one solver process at a time.")
    w("- **Cost:** the `wall time` of the CLI summary (the solve itself, without process start and scene parsing):")
    w(f"  the **median of 3 runs**; settings whose first run took longer than {ctx['long_run']:g} s were run once")
    w("  (marked `1 run`).")
    w("- **Static laminate** (`fmu/scenes/ort_cylinder_static.json`: ±20° two-ply quarter cylinder, R = 1 m,")
    w("  clamped on a straight edge, −10 N at the free corner, large deflection): error = |uz − ref| / |ref| of")
    w("  `tip.uz` at load factor 1. ref = **ANSYS** SHELL181 64x64, −0.80207 m, and ref = **our own converged")
    w(f"  value**, the 64x64 mesh with the default element and the scene's solver settings: {ref:.6f} m")
    w(f"  ({pct(abs(ref - ANSYS) / abs(ANSYS))} from ANSYS). Mesh n x n: n elements around the arc and n along y.")
    w("- **Iso plate, dynamic** (`fmu/scenes/iso_plate.json`: 1 m x 1 m x 0.01 m cantilever, sudden −50 N corner")
    w(f"  load, α_d = 0.08 s). To keep the sweep affordable every sweep run simulates **0 to {T_SWEEP:g} s**, not")
    w(f"  the full 4 s: the window holds the first and largest swing (peak |tip z| {dinfo['peak_gold']:.4f} m at")
    w("  0.356 s) and the first rebound, where the errors are largest (Fig. 2 shows the full 4 s with the scene's")
    w("  settings). Error = max over the rows of |tip z − ref z|, divided by the reference's peak |tip z|. Rows")
    w(f"  every {OUT_DT * 1e3:g} ms (`output_interval` {OUT_DT:g}, a multiple of every dt swept, so every row is a golden time")
    w(f"  and a row of every reference; {round(T_SWEEP / OUT_DT)} rows per run). The interval is not left at its default (= dt)")
    w("  because of a step-controller issue (see the findings). Three references:")
    w("  - **Chrono's golden data** (`tests/data/chrono/UT_ANCFShellIso.txt`, 4x4 mesh): for 4x4 runs only;")
    w("  - a **time-converged 4x4** solution (default HHT, dt 0.25 ms, reltol 1e-8), for 4x4 runs: this isolates")
    w(f"    the time-integration and Newton error. The golden data itself is {pct(dinfo['gold_vs_ref4t'])} from it")
    w("    (see the findings: Chrono starts from a0 = 0);")
    w("  - **our own 16x16** solution at **dt 1 ms** (default HHT, reltol 1e-6, `reuse`), for every mesh: the golden")
    w("    data is for the 4x4 mesh only, so meshes other than 4x4 are compared with this reference, and its")
    w("    error for 4x4 runs includes the 4x4 mesh's own discretisation error. The 16x16 reference's time error")
    same = find(drows, family="hht", n=4, dt=1e-3, reltol=1e-6, jac="reuse", extra={})
    w(f"    is that of the same settings in the 4x4 time study ({pct(same['e_time']) if same else '—'}); its mesh error "
      "is estimated below.")
    w(f"- **Integrators.** `chrono` = the scene's {FAMILIES['chrono']}, symmetric tangent, abstol 1e-6,")
    w(f"  max_iterations 100. `hht` = the solver's {FAMILIES['hht']}, exact tangent, abstol 1e-6,")
    w("  max_iterations 20 (`--set analysis.dynamic.integrator={}` before the other overrides). Swept: `dt`")
    w("  (the nominal step: the step controller halves a step whose Newton fails and doubles it back after 4")
    w("  good steps, so the *steps* column shows how many steps were really taken), `reltol`, and `jacobian`:")
    w("  `every_iteration` (full Newton), `once_per_step` (modified Newton, Chrono's choice), `reuse` (the")
    w("  factorisation is kept across steps until a step needs more than 4 iterations or the step size changes).")
    w("- **Pareto front:** the settings no other setting beats on both error and wall time. **Recommended")
    w("  setting** for a level: the cheapest measured point within it. For the static case a point also has to")
    w("  owe at most a tenth of the level to the Newton tolerance (its difference from the same mesh solved to")
    w("  1e-10), so that a loose tolerance whose error happens to cancel the mesh error is not recommended.")
    w("")

    # ---------------- static
    w("## 1. Static laminate")
    w("")
    w("![Static laminate mesh convergence](figures/convergence_laminate.png)")
    w("")
    w("Fig. 5. Mesh convergence with the default element (2x2 in-plane Gauss points, 2 points through each ply,")
    w("ANS and EAS on) and with one element setting changed at a time; the scene's solver settings (5 load")
    w("steps, tolerance 1e-10). 64x64 was run for the default element only, to bound the study's runtime.")
    w("")
    tr = []
    for r in rows:
        res = r["res"]
        tr.append([r["group"], f"{r['n']}x{r['n']}", f"{r['uz']:.6f}" if r["uz"] is not None else "—",
                   pct(r["e_ansys"]), pct(r["e_own"]) if r["n"] != LAM_FINE else "(reference)",
                   sec(r["wall"]), res.get("iterations", "—"), status(res)])
    w(table(["element", "mesh", "tip uz (m)", "vs ANSYS", "vs own 64x64", "wall time", "Newton it.", "status"], tr))
    w("")
    failed = [r for r in rows + solver if not r["res"]["ok"]]
    w(f"Failed runs: {len(failed)}." + ("" if not failed else " " + "; ".join(
        f"{static_desc(r)}: {r['res']['error'][:160]}" for r in failed)))
    w("")
    if ctx.get("static_rich"):
        p_obs, lim, d64 = ctx["static_rich"]
        w(f"Convergence order observed from 16/32/64 (default element): p ≈ {p_obs:.2f}, about first order, as")
        w(f"expected for the displacement under a point load. Richardson extrapolation gives uz ≈ {lim:.5f} m,")
        w(f"{pct(abs(lim - ANSYS) / abs(ANSYS))} from ANSYS; the 64x64 reference is itself about "
          f"{pct(abs(d64 - lim) / abs(lim))} from that limit, so errors")
        w("\"vs own 64x64\" below 0.05 % are not meaningful.")
        w("")
    w("### Newton tolerance and load steps")
    w("")
    w("Default element. *Solver share* = the difference from the same mesh solved with tolerance 1e-10 and 5")
    w("load steps.")
    w("")
    tr = []
    for r in solver:
        res = r["res"]
        tr.append([f"{r['n']}x{r['n']}", r["load_steps"], f"{r['tol']:.0e}",
                   f"{r['uz']:.6f}" if r["uz"] is not None else "—", pct(r["e_solver"]), pct(r["e_ansys"]),
                   pct(r["e_own"]), sec(r["wall"]), res.get("iterations", "—"), status(res)])
    w(table(["mesh", "load steps", "tolerance", "tip uz (m)", "solver share", "vs ANSYS", "vs own 64x64",
             "wall time", "Newton it.", "status"], tr))
    w("")
    w("### Pareto front and recommended settings")
    w("")
    w("![Static Pareto fronts](figures/pareto_static.png)")
    w("")
    w("**Against ANSYS (−0.80207 m):**")
    w("")
    w(recommend_static(pts_sa))
    w("")
    w("**Against our own 64x64 reference** (meshes up to 32x32):")
    w("")
    w(recommend_static(pts_sb))
    w("")
    w("Pareto front against ANSYS (every point on it; note the loose-tolerance points whose error happens to")
    w("cancel part of the mesh error):")
    w("")
    w(front_table(pts_sa, static_desc))
    w("")

    # ---------------- dynamic
    w("## 2. Iso plate, dynamic")
    w("")
    w("![Iso plate tip history](figures/tip_history_iso.png)")
    w("")
    fi = ctx["fig_iso"]
    w(f"Fig. 2. The full 4 s record with the scene's settings (4x4, Chrono-compatible HHT, dt 1 ms, "
      f"{fi['steps']} steps):")
    w(f"max |tip z − golden| = {fi['max_dev'] * 1e3:.3f} mm ({pct(fi['max_dev'] / dinfo['peak_gold'])} of the peak) "
      f"at t = {fi['at']:.3f} s; tip z(4 s) = {fi['end']:.6f} m")
    w(f"against the golden {ISO_END} m; wall time {sec(fi['wall'])} (1 run).")
    w("")
    r16, r4 = dinfo["ref16"], dinfo["ref4t"]
    w(f"References: the 16x16 run took {sec(r16['wall'])} ({r16['steps']} steps, {r16['iterations']} Newton "
      f"iterations), its tip z at {T_SWEEP:g} s is {r16['columns']['tip.z'][-1]:.6f} m and its peak |tip z|")
    w(f"{dinfo['peak_ref']:.5f} m (golden 4x4: {dinfo['peak_gold']:.5f} m). The time-converged 4x4 took "
      f"{sec(r4['wall'])} ({r4['steps']} steps).")
    rich = dinfo["rich"]
    if rich:
        w(f"Mesh error, estimated by Richardson extrapolation from the 4x4 and 8x8 errors against 16x16 (default")
        w(f"HHT, dt 1 ms): order p ≈ {rich['p']:.2f}; estimated error against the mesh-converged solution: 4x4")
        w(f"≈ {pct(rich['E4'])}, 8x8 ≈ {pct(rich['E8'])}, 16x16 ≈ {pct(rich['E16'])}, 32x32 ≈ {pct(rich['E32'])}"
          " (not run). The \"vs own 16x16\" column therefore understates the true error of the")
        w("coarse meshes by about the 16x16 value.")
    w("")
    tr = []
    for r in drows:
        res = r["res"]
        jac = r["jac"] + "".join(f", {k.replace('_', ' ')} {v}" for k, v in r["extra"].items())
        tr.append([f"{r['n']}x{r['n']}", r["family"], f"{r['dt']:g}", f"{r['reltol']:.0e}", jac,
                   f"{res.get('steps', '—')} ({res.get('cutbacks', '—')})", res.get("iterations", "—"),
                   res.get("factorizations", "—"), sec(r["wall"]), pct(r["e_gold"]), pct(r["e_time"]),
                   pct(r["e_ref"]), status(res)])
    w(table(["mesh", "integrator", "dt (s)", "reltol", "jacobian", "steps (cut-backs)", "Newton it.", "factor.",
             "wall time", "vs golden", "vs 4x4 time-conv.", "vs own 16x16", "status"], tr))
    w("")
    failed = [r for r in drows if not r["res"]["ok"]]
    w(f"Failed runs: {len(failed)}." + ("" if not failed else " " + "; ".join(
        f"{dyn_desc(r)}: {r['res']['error'][:160]}" for r in failed)))
    w("")
    w("### Pareto fronts and recommended settings")
    w("")
    w("![Dynamic Pareto fronts](figures/pareto_dynamic.png)")
    w("")
    w("**4x4 against the Chrono golden data** (reproducing the report's Fig. 2):")
    w("")
    w(recommend_table(pg, dyn_desc))
    w("")
    w("**4x4 against the time-converged 4x4** (time integration and Newton error alone):")
    w("")
    w(recommend_table(ptm, dyn_desc))
    w("")
    w("**Any mesh against our own 16x16 reference** (the physical answer; mesh error included):")
    w("")
    w(recommend_table(pr, dyn_desc))
    w("")
    if rich:
        w(f"The 0.1 % level against the physical answer needs a mesh finer than 8x8: 16x16 is estimated at "
          f"{pct(rich['E16'])} and 32x32 at {pct(rich['E32'])};")
        w(f"the 16x16 run costs {sec(r16['wall'])} for {T_SWEEP:g} s simulated here.")
        w("")
    w("Pareto fronts (every point on them):")
    w("")
    w("*vs golden:*")
    w("")
    w(front_table(pg, dyn_desc))
    w("")
    w("*vs time-converged 4x4:*")
    w("")
    w(front_table(ptm, dyn_desc))
    w("")
    w("*vs own 16x16:*")
    w("")
    w(front_table(pr, dyn_desc))
    w("")

    # ---------------- other figures
    w("## 3. The other report figures")
    w("")
    fl = ctx["fig_lam"]
    w("![Laminate tip history](figures/tip_history_lam.png)")
    w("")
    w("Fig. 4. `fmu/scenes/ort_cylinder.json` (6x6, Chrono-compatible HHT, dt 2 ms, 8 s) against")
    w(f"`UT_ANCFShellLam.txt` (column 1 = tip z): max |tip z − golden| = {fl['max_dev'] * 1e3:.3f} mm at "
      f"t = {fl['at']:.3f} s ({pct(fl['max_dev'] / fl['travel'])} of the")
    w(f"tip's largest vertical travel); tip z(8 s) = {fl['end']:.6f} m (golden {fl['gold_end']:.6g} m); "
      f"wall time {sec(fl['wall'])} (1 run).")
    w("")
    w("![Iso plate static convergence](figures/convergence_iso.png)")
    w("")
    w("Fig. 3. `fmu/scenes/iso_plate_static.json` (default element, 5 load steps): tip z against the mesh. The")
    w("dashed line is the golden record's value at 4 s (4x4 mesh, nearly at rest), which the static 4x4")
    w("solution reproduces; the finer meshes show the plate's own mesh convergence.")
    w("")
    w(table(["mesh", "tip z (m)", "wall time (1 run)"],
            [[f"{n}x{n}", f"{z:.6f}" if z is not None else "failed", sec(t)] for n, z, t in ctx["fig_conv_iso"]]))
    w("")

    # ---------------- presets
    pre = ctx["presets"]
    w("## Fidelity presets")
    w("")
    w("Proposed values for a `preset` field with `coarse`, `standard` and `fine`, aimed at about 10 %, 1 % and")
    w("0.1 % on the tip displacement of a load case like the two studied (a point load on a panel, static")
    w("or a step in time). A preset would set these fields; anything the scene sets explicitly should win.")
    w("")
    w("- **Mesh:** n elements along each side of the panel (`nx = ny = n` for `plate` and `cylinder_panel`), i.e.")
    w("  an element size of about span/n in each in-plane direction (quarter cylinder: 1.571 m / n around the")
    w("  arc, 1 m / n along y; plate: 1 m / n). For an explicit mesh: element edges no longer than span/n.")
    w(f"- **Step:** dt = T1 / N, with T1 the period of the lowest mode the load excites (Iso plate: T1 ="
      f" {ctx['T1']:.3f} s,")
    w("  from the zero crossings of the golden record), rounded down to 1, 2 or 5 × 10^k. Without an estimate")
    w("  of T1 a preset cannot choose dt, so dt stays the scene's value and the preset sets the rest.")
    w("- **Integrator:** the solver's default HHT (α −0.05, `initial_acceleration` `consistent`, `tangent`")
    w("  `exact`, abstol 1e-6, max_iterations 20), with `reltol` and `jacobian` as below. The Chrono-compatible")
    w("  settings (α 0, a0 zero) are only for reproducing Chrono.")
    w("")
    keys = ["elements per side n", "element.in_plane_points", "element.thickness_points", "element.ans",
            "element.eas", "analysis.static.tolerance", "analysis.static.load_steps",
            "analysis.dynamic.dt", "analysis.dynamic.integrator.reltol", "analysis.dynamic.integrator.jacobian"]
    vals = {}
    for name, v in pre.items():
        p = v["p"]
        vals[name] = [str(p["n"]), str(p["in_plane_points"]), str(p["thickness_points"]), str(p["ans"]).lower(),
                      str(p["eas"]).lower(), f"{p['static_tolerance']:.0e}", str(p["load_steps"]),
                      f"T1 / {p['dt_per_period']} (Iso plate: {v['dt']:g} s)", f"{p['reltol']:.0e}",
                      f"`{p['jacobian']}`"]
    w(table(["field"] + list(pre), [[k] + [vals[n][i] for n in pre] for i, k in enumerate(keys)]))
    w("")
    w("Measured: the static laminate at the preset's n x n mesh and solver settings; the Iso plate 0 to "
      f"{T_SWEEP:g} s at the preset's mesh (at most {ISO_DYN_MAX_N}x{ISO_DYN_MAX_N}) and time settings; and, to")
    w("separate the time-integration share, the same time settings on the 4x4 Iso plate against the")
    w("time-converged 4x4.")
    w("")
    tr = []
    for name, v in pre.items():
        if v["is_ref"] and rich:
            e_iso = f"≈ {pct(rich['E16'])} (est.; this is the reference run)"
        else:
            e_iso = pct(v["e_ref"])
        tr.append([name, f"{v['p']['n']}x{v['p']['n']}", pct(v["e_ansys"]),
                   pct(v["e_own"]) if v["e_own"] is not None else "(reference mesh)",
                   sec(v["static"].get("wall")), f"{v['n_iso']}x{v['n_iso']}, dt {v['dt']:g} s",
                   e_iso, pct(v["e_time"]), sec(v["dyn"].get("wall")) + ("" if len(v["dyn"]["walls"]) > 1 else " (1 run)")])
    w(table(["preset", "laminate mesh", "laminate vs ANSYS", "laminate vs own 64x64", "laminate wall",
             "Iso run", "Iso vs own 16x16", "time share (4x4)", "Iso wall"], tr))
    w("")
    for line in ctx["preset_notes"]:
        w(f"- {line}")
    w("")
    DOC.write_text("\n".join(L) + "\n")


def findings(ctx):
    """Data-driven summary lines for the report."""
    rows, solver, ref = ctx["static"]
    drows, dinfo = ctx["dynamic"]
    out = []
    g = {(r["group"], r["n"]): r for r in rows}

    def e(group, n, key="e_ansys"):
        r = g.get((group, n))
        return None if r is None else r[key]

    out.append(f"**ANS is essential**: without it the element locks (tip uz {g[('ANS off', 32)]['uz']:.3f} m on "
               f"32x32, {pct(e('ANS off', 32))} error). **EAS off** leaves a stiff error that mesh refinement does "
               f"not remove ({pct(e('EAS off', 8))} at 8x8, {pct(e('EAS off', 32))} at 32x32).")
    out.append(f"**1 thickness point per ply is wrong** (too flexible: {pct(e('thickness 1/layer', 32))} at 32x32); "
               f"3 points per ply and 3x3 in-plane points change nothing measurable against 2 (3x3 is worse on "
               f"coarse meshes: {pct(e('in-plane 3x3', 4))} vs {pct(e(DEFAULT_EL, 4))} at 4x4) and cost more. "
               "Keep the default 2x2x2 with ANS and EAS.")
    s = {(r["n"], r["load_steps"], r["tol"]): r for r in solver}
    a, b = s.get((16, 1, 1e-6)), g.get((DEFAULT_EL, 16))
    if a and b and a["wall"] and b["wall"]:
        out.append(f"**Static solver:** Newton converges quadratically, so a tolerance of 1e-6 already gives a "
                   f"solver share below 1e-7; this laminate also converges in **one load step** "
                   f"({a['res']['iterations']} iterations against {b['res']['iterations']} with 5 steps), "
                   f"{b['wall'] / a['wall']:.1f}x cheaper at 16x16. Tolerance 1e-2 gives erratic errors "
                   f"(up to {pct(max(r['e_solver'] for r in solver if r['tol'] == 1e-2 and r['e_solver'] is not None))}): "
                   "do not use it.")
    lim = ctx.get("static_rich")
    out.append(f"**Mesh:** the static laminate converges at about first order beyond 16x16 (point load); 1 % "
               f"needs 8x8 ({pct(e(DEFAULT_EL, 8))}), and 0.1 % against ANSYS needs 64x64 "
               f"({pct(e(DEFAULT_EL, 64))})" + (f"; our extrapolated limit is {pct(abs(lim[1] - ANSYS) / abs(ANSYS))} "
                                                 "from ANSYS." if lim else "."))
    c1 = find(drows, family="chrono", n=4, dt=1e-3, reltol=1e-4, jac="once_per_step", extra={})
    c2 = find(drows, family="chrono", n=4, dt=2e-3, reltol=1e-4, jac="once_per_step", extra={})
    h1 = find(drows, family="hht", n=4, dt=1e-3, reltol=1e-4, jac="reuse", extra={})
    h10 = find(drows, family="hht", n=4, dt=1e-2, reltol=1e-4, jac="once_per_step", extra={})
    if c1 and c2 and h1 and h10:
        out.append(f"**Chrono's a0 = 0 costs accuracy:** the Chrono-compatible settings reproduce the golden "
                   f"data to {pct(c1['e_gold'])} at dt 1 ms, but starting a sudden load from a0 = 0 adds a "
                   f"first-order time error: {pct(c1['e_time'])} at dt 1 ms, {pct(c2['e_time'])} at 2 ms against "
                   f"the time-converged solution (the golden data carries the same {pct(dinfo['gold_vs_ref4t'])}). "
                   f"The default HHT (consistent a0) has {pct(h1['e_time'])} at 1 ms and still "
                   f"{pct(h10['e_time'])} at a nominal 10 ms.")
    ca = find(drows, family="chrono", n=4, dt=1e-3, reltol=1e-4, jac="once_per_step",
              extra={"initial_acceleration": "consistent"})
    if ca and ca["res"]["ok"] and c1:
        if ca["res"]["cutbacks"] > 10:
            out.append(f"α = 0 with a consistent a0 is a bad pair: the undamped high modes the sudden load excites "
                       f"make Newton fail and the step controller cut back ({ca['res']['cutbacks']} cut-backs, "
                       f"{sec(ca['wall'])} against {sec(c1['wall'])}). Use α < 0 (the default −0.05) with it.")
        else:
            out.append(f"α = 0 with a consistent a0 runs as fast as with a0 = 0 ({ca['res']['cutbacks']} cut-backs, "
                       f"{sec(ca['wall'])} against {sec(c1['wall'])}) and removes the start-up error "
                       f"({pct(ca['e_time'])} against {pct(c1['e_time'])} vs time-converged): the HHT predictor "
                       f"follows the undamped high modes the sudden load excites (docs/scene.md, \"Predictor\").")
    worst = None
    for dt in (5e-3, 1e-2):
        lo = find(drows, family="chrono", n=4, dt=dt, reltol=1e-2, jac="once_per_step", extra={})
        hi = find(drows, family="chrono", n=4, dt=dt, reltol=1e-4, jac="once_per_step", extra={})
        if lo and hi and lo["wall"] and hi["wall"] and (worst is None or lo["wall"] / hi["wall"] > worst[0]):
            worst = (lo["wall"] / hi["wall"], lo, hi)
    if worst and worst[0] > 1.5:
        _, lo, hi = worst
        out.append(f"**A loose reltol can cost time:** with the Chrono settings at dt {lo['dt'] * 1e3:g} ms, reltol "
                   f"1e-2 took {lo['res']['steps']} steps ({lo['res']['cutbacks']} cut-backs, {sec(lo['wall'])}) "
                   f"against {hi['res']['steps']} steps ({hi['res']['cutbacks']} cut-backs, {sec(hi['wall'])}) with "
                   "1e-4: poorly converged steps make the following ones fail.")
    a, b = dinfo["rows_dt"], dinfo["rows_40"]
    if a["ok"] and b["ok"] and a["steps"] <= 1.2 * b["steps"]:
        out.append(f"**Step controller across output rows:** a step that Newton cut back grows again across "
                   f"output rows and FMU communication steps (an earlier fault this study found; regression test "
                   f"`cut_back_step_regrows_across_advance_calls`): 4x4, default HHT, dt 2 ms, 1 s takes "
                   f"{a['steps']} steps ({a['cutbacks']} cut-backs, {sec(a['wall'])}) with a row every step and "
                   f"{b['steps']} steps ({b['cutbacks']} cut-backs, {sec(b['wall'])}) with rows every "
                   f"{OUT_DT * 1e3:g} ms.")
    elif a["ok"] and b["ok"]:
        out.append(f"**Solver issue found (step controller):** the count of good steps that lets a cut-back step "
                   f"grow again restarts at every output row (`successes` is local to `advance()` in "
                   f"`src/integrate/hht.rs` at the time). With the default `output_interval` = dt, one cut-back therefore halves "
                   f"the step for the rest of the run: 4x4, default HHT, dt 2 ms, 1 s took {a['steps']} steps "
                   f"({a['cutbacks']} cut-back{'s' if a['cutbacks'] != 1 else ''}, {sec(a['wall'])}) with a row every "
                   f"step, against {b['steps']} steps ({b['cutbacks']} cut-backs, {sec(b['wall'])}) with rows every "
                   f"{OUT_DT * 1e3:g} ms. The FMU's communication step plays the same role. This study therefore "
                   f"writes rows every {OUT_DT * 1e3:g} ms.")
    big = [r for r in drows if r["family"] == "hht" and r["n"] == 4 and r["jac"] == "once_per_step" and r["reltol"] == 1e-4]
    if big:
        out.append("**Large nominal steps buy little:** Newton (20 iterations) fails at long steps and the step is cut back; "
                   "4x4 default HHT, `once_per_step`: " + ", ".join(
                       f"dt {r['dt'] * 1e3:g} ms → {r['res']['steps']} steps, {sec(r['wall'])}" for r in big if r["res"]["ok"])
                   + f" for {T_SWEEP:g} s.")
    mesh = {r["n"]: r for r in drows if r["family"] == "hht" and r["dt"] == 1e-3 and r["jac"] == "reuse"
            and r["reltol"] == 1e-4 and not r["extra"]}
    if all(n in mesh for n in (2, 4, 8)):
        h4 = [r for r in drows if r["family"] == "hht" and r["n"] == 4 and r["e_time"] is not None
              and "error_tolerance" not in r["extra"]]
        out.append(f"**Dynamic error is mesh error:** against the 16x16 reference, 2x2 / 4x4 / 8x8 are "
                   f"{pct(mesh[2]['e_ref'])} / {pct(mesh[4]['e_ref'])} / {pct(mesh[8]['e_ref'])} off, while with the "
                   f"default HHT no dt (up to 20 ms), reltol or Jacobian mode of the sweep moves the 4x4 result by more "
                   f"than {pct(max(r['e_time'] for r in h4))}. The time step is not what limits accuracy here.")
    ec = [r for r in drows if "error_tolerance" in r["extra"] and r["res"]["ok"] and r["e_time"] is not None]
    if ec:
        out.append("**Error-controlled steps** (4x4, default HHT, exact tangent, reltol 1e-6, dt 20 ms as the first "
                   "and largest step): error against the time-converged 4x4 per `error_tolerance`: " + ", ".join(
                       f"{r['extra']['error_tolerance']:.0e} → {pct(r['e_time'])} ({r['e_time'] / r['extra']['error_tolerance']:.2f}x, "
                       f"{r['res']['steps']} steps, {sec(r['wall'])})" for r in ec)
                   + f". The {OUT_DT * 1e3:g} ms rows cap the step at the loose tolerances.")
    modes = []
    for dt in (1e-3, 5e-3, 1e-2):
        ws = {j: find(drows, family="hht", n=4, dt=dt, reltol=1e-4, jac=j, extra={})
              for j in ("reuse", "once_per_step", "every_iteration")}
        if all(v and v["wall"] for v in ws.values()):
            modes.append(f"dt {dt * 1e3:g} ms: " + ", ".join(f"`{j}` {sec(v['wall'])}" for j, v in ws.items()))
    if modes:
        out.append("**Jacobian mode** (4x4, default HHT, reltol 1e-4): " + "; ".join(modes) + ". `reuse` pays at "
                   "small steps, where the kept matrix stays good; at larger steps its stale matrix costs "
                   "cut-backs; full Newton (`every_iteration`) pays for a factorisation per iteration.")
    return out


def preset_notes(ctx):
    pre = ctx["presets"]
    notes = [
        "Element: the default 2x2 in-plane, 2 per ply, ANS and EAS on in all three presets: the study finds "
        "no cheaper or more accurate choice (1 point per ply is wrong, more points cost without gain, ANS/EAS off lock).",
        "Static: Newton converges quadratically, so the tolerance is cheap (1e-6 for `standard`; `fine` keeps "
        "1e-10). One load step suffices for these cases; the increment control halves it automatically when an "
        "increment fails, so `load_steps` 1–2 is a safe default only for moderately nonlinear cases. Strongly "
        "nonlinear cases (snap-through, follower loads) may still need more steps set by hand.",
        "Dynamic: the accuracy is governed by the mesh; with the default HHT the time step only needs to "
        "resolve the response (T1/50 gives a time share of a few 0.01 %). `jacobian`: `once_per_step` at "
        "the larger steps of `coarse` and `standard`, `reuse` at the small step of `fine` (see the findings).",
    ]
    f = pre.get("fine")
    if f and ctx["dynamic"][1]["rich"]:
        rich = ctx["dynamic"][1]["rich"]
        notes.append(f"`fine` on the Iso plate: the preset's 32x32 mesh was not run dynamically (estimated "
                     f"{pct(rich['E32'])}, at roughly 4–5x the 16x16 cost); the 16x16 row is the reference run, "
                     f"whose error is estimated by Richardson extrapolation. On the laminate `fine` reaches "
                     f"0.1 % against our own converged answer but {pct(f['e_ansys'])} against ANSYS (the "
                     "0.1 % against ANSYS needs 64x64, see section 1).")
    return notes


# ---------------------------------------------------------------------------------------------

def source_commit():
    """The checkout's commit (short hash), marked `+changes` when tracked files differ from it."""
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", help="JSON file to keep and reuse raw run results (default: none)")
    ap.add_argument("--reps", type=int, default=3, help="timed repetitions per setting (median); default 3")
    ap.add_argument("--long", type=float, default=5.0,
                    help="run a setting only once if its first run takes longer than this (s); default 5")
    args = ap.parse_args()
    if not BIN.exists():
        raise SystemExit(f"{BIN} is missing: run `cargo build --release` first")
    FIG.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="ancf-study-") as tmp:
        R = Runner(tmp, cache=args.cache, reps=args.reps, long_run=args.long)
        ctx = dict(cpu=cpu_name(), ncpu=os.cpu_count(), load0=load0, long_run=args.long,
                   os=f"{platform.system()} {platform.release()}", date=time.strftime("%Y-%m-%d"),
                   commit=source_commit())
        ctx["static"] = study_static(R)
        ctx["static_rich"] = static_richardson(ctx["static"][0])
        ctx["dynamic"] = study_dynamic(R)
        gt, gz = load_gold_iso()
        ctx["T1"] = first_period(gt, gz)
        ctx["presets"] = study_presets(R, ctx["static"][2], ctx["dynamic"][0], ctx["dynamic"][1], ctx["T1"])
        print("figures", flush=True)
        ctx["fig_iso"] = fig_tip_history_iso(R)
        ctx["fig_lam"] = fig_tip_history_lam(R)
        ctx["fig_conv_iso"] = fig_convergence_iso(R)
        fig_convergence_laminate(ctx["static"][0])
        fig_pareto_static(ctx["static"][0], ctx["static"][1])
        fig_pareto_dynamic(ctx["dynamic"][0])
        ctx["elapsed"] = time.time() - t0
        ctx["load1"] = os.getloadavg()[0]
        ctx["nruns"] = len(R.used)
        ctx["fresh"] = R.fresh
        ctx["findings"] = findings(ctx)
        ctx["preset_notes"] = preset_notes(ctx)
        write_report(ctx)
    print(f"wrote {DOC.relative_to(ROOT)} and {FIG.relative_to(ROOT)}/*.png in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
