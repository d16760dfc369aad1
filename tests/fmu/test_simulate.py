"""fmpy's simulate_fmu against `ancf-shell run` (to the last bit), the golden first steps,
start values and time-varying inputs."""
import numpy as np
from fmpy import simulate_fmu

from conftest import Slave, cli_run, golden, run_on_grid


def sim(path, stop, h, **kw):
    return simulate_fmu(path, stop_time=stop, output_interval=h, **kw)


def test_ort_cylinder_matches_cli_bitwise(fmu, tmp_path):
    names, t, v = cli_run("ort_cylinder", tmp_path, "analysis.dynamic.t_end=0.1")
    # 1. The FMU stepped on the CLI's own row times reproduces it bit for bit.
    g = run_on_grid(fmu("ort_cylinder"), t, names)
    assert np.array_equal(g, v)
    # 2. fmpy's simulate_fmu steps on start + k h. It is bit-identical to the CLI where the CLI's
    #    row times are that grid too; the CLI now snaps row times to a 1e-12 s grid, which moves
    #    some step sizes by an ulp, so the comparison is to round-off.
    r = sim(fmu("ort_cylinder"), 0.1, 2e-3)
    assert len(r) == len(t) + 1 and r["time"][0] == 0.0
    assert np.allclose(r["time"][1:], t, rtol=0, atol=1e-15)
    same_grid = np.array_equal(r["time"][1:], t)
    for k, n in enumerate(names):
        if same_grid:
            assert np.array_equal(r[n][1:], v[:, k]), n
        else:
            assert np.allclose(r[n][1:], v[:, k], rtol=1e-12, atol=1e-15), n
    print(f"simulate_fmu vs CLI: same time grid {same_grid}, max |d| "
          f"{max(np.max(np.abs(r[n][1:] - v[:, k])) for k, n in enumerate(names)):.1e}")


def test_ort_cylinder_golden_first_steps(fmu):
    g = golden("UT_ANCFShellLam.txt")[:8]
    r = sim(fmu("ort_cylinder"), 8 * 2e-3, 2e-3)
    err = np.max(np.abs(r["tip.z"][1:9] - g[:, 1]))
    print(f"Ort cylinder first 8 steps, tip z vs golden: {err:.3e} m")
    assert err < 2e-6


def test_iso_plate_golden_first_steps_and_cli(fmu, tmp_path):
    g = golden("UT_ANCFShellIso.txt")[:10]
    r = sim(fmu("iso_plate"), 10e-3, 1e-3)
    err = np.max(np.abs(r["tip.z"][1:11] - g[:, 1]))
    print(f"Iso plate first 10 steps, tip z vs golden: {err:.3e} m")
    assert err < 5e-5
    names, t, v = cli_run("iso_plate", tmp_path, "analysis.dynamic.t_end=0.01")
    assert np.array_equal(run_on_grid(fmu("iso_plate"), t, names), v)
    assert np.allclose(r["tip.z"][1:], v[:, names.index("tip.z")], rtol=1e-12, atol=1e-15)


def test_load_scale_start_value_doubles_first_step(fmu):
    a = sim(fmu("ort_cylinder"), 2e-3, 2e-3)
    b = sim(fmu("ort_cylinder"), 2e-3, 2e-3, start_values={"load_scale": 2.0})
    da, db = a["tip.z"][1] - 1.0, b["tip.z"][1] - 1.0
    print(f"first-step deflection ratio with load_scale 2: {db / da:.9f}")
    assert abs(db / da - 2.0) < 1e-3


def test_parameter_start_value_equals_cli_override(fmu, tmp_path):
    """A material parameter set through FMI gives exactly the CLI's --set run."""
    names, t, v = cli_run("iso_plate", tmp_path, "analysis.dynamic.t_end=0.005",
                          "materials.steel_like.isotropic.E=4.2e8", "layers.0.thickness=0.012")
    g = run_on_grid(fmu("iso_plate"), t, names, params={"materials.steel_like.E": 4.2e8, "layers[1].thickness": 0.012})
    assert np.array_equal(g, v)


def test_time_varying_input_takes_effect(fmu, tmp_path):
    """A force input Fz(t) through fmpy's input table equals the same force applied inside the scene."""
    h = 1e-3
    times = np.arange(0, 0.0201, h)
    inp = np.zeros(len(times), dtype=[("time", np.float64), ("Fx", np.float64), ("Fy", np.float64), ("Fz", np.float64)])
    inp["time"] = times
    inp["Fz"] = -3.0  # constant extra load from t = 0
    r0 = sim(fmu("shell_tip_input"), 0.02, h)
    r1 = sim(fmu("shell_tip_input"), 0.02, h, input=inp)
    assert np.all(r1["tip.z"][2:] < r0["tip.z"][2:])
    # the same extra load inside the scene: the base load's force -5 N becomes a ramped -5 N plus a constant -3 N
    names, t, v = cli_run("shell_tip_input", tmp_path, "analysis.dynamic.t_end=0.02",
                          'loads.1.nodal_force.force=[0.0,0.0,-3.0]', 'loads.1.nodal_force.profile={"constant":1.0}')
    assert np.allclose(r1["tip.z"][1:], v[:, names.index("tip.z")], rtol=1e-12, atol=1e-15)
    g = run_on_grid(fmu("shell_tip_input"), t, names, inputs={"Fz": -3.0})
    assert np.array_equal(g, v)


def test_static_scene_constant_outputs(fmu, tmp_path):
    names, t, v = cli_run("ort_cylinder_static", tmp_path, "analysis.static.load_steps=5")
    r = sim(fmu("ort_cylinder_static"), 1.0, 0.5)
    for k, n in enumerate(names):
        if n in r.dtype.names:
            assert np.all(r[n] == v[-1, k]), n
    print(f"static laminate tip z {r['tip.z'][0]:.6f}")


def test_communication_step_changes_result_only_within_accuracy(fmu):
    """Internal step fixed (1e-3): communication steps of 1, 2 and 5 ms give the same trajectory
    up to round-off of the internal time."""
    ref = sim(fmu("iso_plate"), 0.02, 1e-3)
    for h in [2e-3, 5e-3]:
        r = sim(fmu("iso_plate"), 0.02, h)
        k = int(round(h / 1e-3))
        d = np.max(np.abs(r["tip.z"][1:] - ref["tip.z"][k::k]))
        print(f"communication step {h}: max |dz| vs 1 ms = {d:.2e} m")
        assert d < 1e-9


def test_debug_logging_and_categories(fmu):
    s = Slave(fmu("iso_plate"), logging=True)
    s.init()
    s.step(1e-3)
    cats = {c for _, c, _ in s.messages}
    assert {"logEvents", "logFmiCalls", "logSolver"} <= cats
    s.messages.clear()
    s.s.setDebugLogging(False, [])
    s.step(1e-3)
    assert s.messages == []
    s.s.setDebugLogging(True, ["logSolver"])
    s.step(1e-3)
    assert {c for _, c, _ in s.messages} == {"logSolver"}
    s.free()
