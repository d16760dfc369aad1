"""The parameter-sweep tool (scripts/sweep.py) on a two-worker Dask LocalCluster: ply-angle
variants of the laminate FMU plus failing cases (one row per run, the failures recorded, the ok
rows equal to a direct fmpy simulate_fmu in this process), the CLI backend against
`ancf-shell run --set`, a worker that dies, and the case builders."""
import math
import os
import sys

import numpy as np
import pytest
from conftest import ROOT, cli_path, scene_path

pytest.importorskip("dask.distributed")
pd = pytest.importorskip("pandas")
sys.path.insert(0, str(ROOT / "scripts"))
import sweep  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402

STOP = 0.05  # s: a few tens of steps of the laminate per run
ANGLES = [0.0, 15.0, 30.0, 45.0]
OUTPUTS = ["tip.x", "tip.y", "tip.z"]


@pytest.fixture(scope="module")
def client():
    import dask
    from dask.distributed import Client, LocalCluster

    # a worker that dies fails its task at once (no re-run on the other worker)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        c = Client(cluster)
        yield c
        c.close()
        cluster.close()


def ply_cases():
    return sweep.build_cases(grid={"layers.0.angle_deg": ANGLES},
                             derive={"layers.1.angle_deg": "-{layers.0.angle_deg}"},
                             cases=[{"layers.0.thickness": -0.005}])


def test_fmu_sweep_matches_simulate_fmu(client, fmu, tmp_path):
    path = fmu("ort_cylinder")
    target = sweep.fmu_target(path, stop_time=STOP)
    cases = ply_cases()
    assert len(cases) == 5
    table = sweep.run_sweep(target, cases, client=client)
    out = tmp_path / "results.csv"
    sweep.write_table(table, out)
    t = pd.read_csv(out, keep_default_na=False, na_values=[""])
    assert list(t["case"]) == [0, 1, 2, 3, 4]
    assert list(t.columns) == (["case", "layers.0.angle_deg", "layers.1.angle_deg", "layers.0.thickness"]
                               + OUTPUTS + sweep.STATUS_COLUMNS)
    ok, bad = t[t["status"] == "ok"], t[t["status"] == "failed"]
    assert len(ok) == 4 and list(bad["case"]) == [4], t[["status", "message"]]
    msg = bad["message"].iloc[0]
    assert "layers.0.thickness" in msg and "-0.005" in msg, msg
    assert bad[OUTPUTS].isna().all(axis=None)
    assert (ok["message"].isna() | (ok["message"] == "")).all()
    assert np.allclose(ok["t_reached"], STOP, rtol=0, atol=1e-12)
    assert (ok["wall_s"] > 0).all() and (ok["cpu_s"] > 0).all()
    assert ok["worker"].nunique() >= 1
    for _, row in ok.iterrows():
        a = row["layers.0.angle_deg"]
        assert row["layers.1.angle_deg"] == -a
        ref = simulate_fmu(path, stop_time=STOP,
                           start_values={"layers[1].angle": a, "layers[2].angle": -a})
        for o in OUTPUTS:
            assert abs(row[o] - ref[o][-1]) <= 1e-12, (a, o, row[o], ref[o][-1])
    # the ply angle matters: four distinct tips
    assert ok["tip.z"].nunique() == 4


def test_cli_sweep_matches_run(client, tmp_path):
    import subprocess

    scene = scene_path("ort_cylinder")
    target = sweep.cli_target(scene, bin=str(cli_path()), stop_time=STOP, outputs=["tip.z"])
    # an FMU-style name is translated to the scene path for --set
    cases = [{"layers[1].angle": 30.0, "layers.1.angle_deg": -30.0}, {"structural_damping": -1.0}]
    table = sweep.run_sweep(target, cases, client=client)
    assert list(table["status"]) == ["ok", "failed"], table[["status", "message"]]
    assert "structural_damping" in table["message"][1]
    assert math.isnan(table["tip.z"][1])
    assert table["cpu_s"][0] > 0  # the CLI process's CPU time
    csv = tmp_path / "ref.csv"
    subprocess.run([str(cli_path()), "run", str(scene), "--quiet", "--out", str(csv),
                    "--set", f"analysis.dynamic.t_end={STOP}", "--set", "layers.0.angle_deg=30.0",
                    "--set", "layers.1.angle_deg=-30.0"], check=True, capture_output=True)
    last = csv.read_text().strip().splitlines()[-1].split(",")
    assert float(last[0]) == pytest.approx(STOP)
    assert table["tip.z"][0] == float(last[3])


def _dies_on_case_1(target, params, case):
    if case == 1:
        os._exit(3)
    return sweep.run_case(target, params, case)


def test_worker_failure_is_a_failed_row(client, fmu):
    target = sweep.fmu_target(fmu("ort_cylinder"), stop_time=0.01)
    cases = [{"layers.0.angle_deg": a} for a in (0.0, 10.0, 20.0)]
    table = sweep.run_sweep(target, cases, client=client, runner=_dies_on_case_1)
    assert list(table["status"]) == ["ok", "failed", "ok"], table[["status", "message"]]
    assert "worker error" in table["message"][1]


def test_timeout_and_step_failure(fmu):
    # without Dask: run_case directly
    path = fmu("ort_cylinder")
    slow = sweep.fmu_target(path, stop_time=STOP, timeout=1e-9)
    row = sweep.run_case(slow, {})
    assert row["status"] == "failed" and row["message"].startswith("timeout"), row
    target = sweep.fmu_target(path, stop_time=STOP)
    row = sweep.run_case(target, {"analysis.max_iterations": 1, "analysis.min_step": 2e-3})
    assert row["status"] == "failed" and "Newton" in row["message"] and row["t_reached"] < STOP, row
    row = sweep.run_case(target, {"analysis.max_iterations": 2.5})
    assert row["status"] == "failed" and "not an integer" in row["message"], row
    sweep.cleanup(slow)
    sweep.cleanup(target)


def test_names_and_cases(fmu):
    target = sweep.fmu_target(fmu("ort_cylinder"))
    assert target.stop_time == 8.0
    assert sweep.resolve_name("layers.0.angle_deg", target) == "layers[1].angle"
    assert sweep.resolve_name("materials.ply.orthotropic.G.2", target) == "materials.ply.G[3]"
    assert sweep.resolve_name("analysis.dynamic.integrator.alpha", target) == "analysis.alpha"
    assert sweep.resolve_name("load_scale", target) == "load_scale"
    with pytest.raises(ValueError, match="not a parameter"):
        sweep.resolve_name("layers.5.angle_deg", target)
    with pytest.raises(ValueError, match="not a parameter"):
        sweep.run_sweep(target, [{"nonsense": 1}])
    cli = sweep.cli_target(scene_path("iso_plate"), bin=str(cli_path()))
    assert sweep.resolve_name("materials.steel_like.E", cli) == "materials.steel_like.isotropic.E"
    assert sweep.resolve_name("analysis.reltol", cli) == "analysis.dynamic.integrator.reltol"
    assert sweep.resolve_name("gravity[3]", cli) == "gravity.2"

    grid = sweep.build_cases(grid={"a": [1, 2], "b": ["x", "y", "z"]})
    assert grid[:4] == [{"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 1, "b": "z"}, {"a": 2, "b": "x"}]
    assert len(grid) == 6
    assert sweep.parse_values("0:90:16")[1] == 6.0 and len(sweep.parse_values("0:90:16")) == 16
    assert sweep.parse_values('1,[2,3],"s",t') == [1, [2, 3], "s", "t"]
    lhs = sweep.build_cases(sample={"u": (0.0, 1.0), "v": (10.0, 20.0)}, samples=8, seed=3)
    assert lhs == sweep.build_cases(sample={"u": (0.0, 1.0), "v": (10.0, 20.0)}, samples=8, seed=3)
    for name, lo in (("u", 0.0), ("v", 10.0)):
        span = 1.0 if name == "u" else 10.0
        strata = sorted(int((c[name] - lo) / span * 8) for c in lhs)
        assert strata == list(range(8))  # one point in each of the 8 strata
    uni = sweep.build_cases(sample={"u": (0.0, 1.0)}, samples=5, seed=1, method="uniform")
    assert len(uni) == 5 and all(0.0 <= c["u"] <= 1.0 for c in uni)
    both = sweep.build_cases(grid={"g": [1, 2]}, sample={"u": (0, 1)}, samples=3)
    assert len(both) == 6
    derived = sweep.build_cases(grid={"a": [2.0]}, derive={"b": "-{a}", "c": "sqrt({a} * {b} + 8)"},
                                cases=[{"a": 3.0, "b": 1.0}, {"z": 1}])
    assert derived == [{"a": 2.0, "b": -2.0, "c": 2.0}, {"a": 3.0, "b": 1.0, "c": math.sqrt(11)}, {"z": 1}]
    assert sweep.build_cases() == [{}]
    assert sweep.build_cases(cases=[{"a": 1}]) == [{"a": 1}]
    with pytest.raises(ValueError):
        sweep.evaluate("__import__('os')", {})


def test_parquet(tmp_path):
    pytest.importorskip("pyarrow")
    table = pd.DataFrame({"case": [0, 1], "a": [1.5, float("nan")], "status": ["ok", "failed"]})
    sweep.write_table(table, tmp_path / "t.parquet")
    back = pd.read_parquet(tmp_path / "t.parquet")
    assert back["a"][0] == 1.5 and math.isnan(back["a"][1]) and list(back["status"]) == ["ok", "failed"]
