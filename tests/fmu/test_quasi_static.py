"""A static scene's FMU is quasi-static: an input or `load_scale` changed in step mode is solved
at the next fmi2DoStep, from the last equilibrium; the outputs then equal a fresh CLI static
solve at the same loads (to the Newton tolerance)."""
import json

import numpy as np

from conftest import Slave, cli_run

SCENE = "static_tip_input"


def cli_tip_z(tmp_path, fz, scale=1.0):
    """tip.z of `ancf-shell run` with the input's force as a load, and the scene's load scaled."""
    loads = [{"nodal_force": {"set": "tip", "force": [0.0, 0.0, -50.0 * scale]}}]
    if fz != 0.0:
        loads.append({"nodal_force": {"set": "tip", "force": [0.0, 0.0, fz]}})
    names, _, v = cli_run(SCENE, tmp_path, f"loads={json.dumps(loads)}")
    return v[-1, names.index("tip.z")]


def test_outputs_follow_a_changing_input_as_static_solves(fmu, tmp_path):
    s = Slave(fmu(SCENE), name="quasi_static")
    s.init()
    z0 = s.get("tip.z")[0]
    assert abs(z0 - cli_tip_z(tmp_path, 0.0)) <= 1e-9 * abs(z0)
    t, H = 0.0, 0.25
    seen = []
    for k, (fz, scale) in enumerate([(-20.0, 1.0), (-40.0, 1.0), (10.0, 1.0), (10.0, 0.5), (0.0, 1.0)]):
        s.set(Fz=fz, load_scale=scale)
        s.step(H, k)
        z = s.get("tip.z")[0]
        want = cli_tip_z(tmp_path, fz, scale)
        print(f"Fz = {fz:6.1f} N, load_scale {scale}: FMU tip.z {z:.12f} m, CLI {want:.12f} m, "
              f"relative difference {abs(z - want) / abs(want):.2e}")
        assert abs(z - want) <= 1e-9 * abs(want)
        seen.append(z)
    # back to the start values: back to the first solution
    assert abs(seen[-1] - z0) <= 1e-9 * abs(z0)
    assert len(set(np.round(seen, 9))) == 5  # every change moved the tip
    # without a change a step only advances the time
    s.step(H, 5)
    assert s.get("tip.z")[0] == seen[-1]
    s.free()
