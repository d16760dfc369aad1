"""Standard FMI input timing of a motion input, through fmpy: simulate_fmu (which sets each input
to its value at the start of the step) without derivatives, and fmpy's FMU2Slave with
fmi2SetRealInputDerivatives giving the slope (fmpy 0.3.32's simulate_fmu(set_input_derivatives=True)
fails on an FMU whose number of continuous inputs is not 9: its derivative buffer has a fixed size):
the clamp of the Iso plate moved by the `clamp_z` input against the same motion prescribed in the
scene and run by the CLI, with the same internal step, at communication steps of 10, 5 and 2.5 ms.

The rule (docs/fmi.md, "Inputs: timing"): over a step the prescribed coordinates move linearly
from where they are at tc to u(tc) + s h, with s the derivative given or else the slope from the
previous communication point. Promised: a ramp is followed exactly with derivatives (round-off);
a smooth input to O(h^2); without derivatives an input that starts with a slope lags on the first
step (O(h)), one that starts at rest is followed to O(h^2)."""
import json
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import Slave, cli_run

T_END = 0.05
DT = 2.5e-4
HS = [1e-2, 5e-3, 2.5e-3]
W = 2.0 * np.pi * 5.0
TABLE = np.linspace(0.0, T_END, 1001)
PROFILES = {
    # both start with a slope the FMU cannot know without a derivative
    "ramp": ({"ramp": {"t0": 0.0, "t1": 1.0, "value": 0.2}}, lambda t: 0.2 * t),
    "sine": ({"sine": {"amplitude": 0.01, "frequency": 5.0}}, lambda t: 0.01 * np.sin(W * t)),
    # starts at rest: smooth from the start (in the scene as a table of 1001 rows, whose linear
    # interpolation differs from the function by < 4e-9 m)
    "cosine": ({"table": [[float(t), float(0.01 * (1.0 - np.cos(W * t)))] for t in TABLE]},
               lambda t: 0.01 * (1.0 - np.cos(W * t))),
}


def reference(profile, tmp_path):
    """tip.z of the CLI run with the motion in the scene, every 2.5 ms."""
    translation = [{"constant": 0.0}, {"constant": 0.0}, profile]
    names, t, v = cli_run("clamp_profile", tmp_path, f"constraints.0.prescribed_motion.translation={json.dumps(translation)}",
                          f"analysis.dynamic.t_end={T_END}", f"analysis.dynamic.dt={DT}",
                          "analysis.dynamic.output_interval=2.5e-3")
    return t, v[:, names.index("tip.z")]


def through_fmpy(path, u, H, derivatives):
    """tip.z at the communication points of step H: u(tc) set before each fmi2DoStep(tc, H)."""
    if not derivatives:
        tt = np.linspace(0.0, T_END, 2001)
        signal = np.array(list(zip(tt, u(tt))), dtype=[("time", np.float64), ("clamp_z", np.float64)])
        r = simulate_fmu(path, start_values={"analysis.dt": DT}, input=signal, output_interval=H, stop_time=T_END,
                         output=["tip.z"])
        return r["time"], r["tip.z"]
    s = Slave(path, name=f"timing_{H}")
    s.init(**{"analysis.dt": DT})
    vr = s.vr["clamp_z"]
    t, z = [0.0], [s.get("tip.z")[0]]
    for k in range(int(round(T_END / H))):
        tc = k * H
        d = 1e-7  # the slope by a central difference of the input function
        s.set(clamp_z=float(u(tc)))
        s.s.setRealInputDerivatives([vr], [1], [float((u(tc + d) - u(tc - d)) / (2 * d))])
        s.step(H, k)
        t.append(s.t)
        z.append(s.get("tip.z")[0])
    s.free()
    return np.array(t), np.array(z)


def errors(fmu, tmp_path, name, derivatives):
    profile, u = PROFILES[name]
    tr, zr = reference(profile, tmp_path)
    out = []
    for H in HS:
        t, z = through_fmpy(fmu("clamp_input"), u, H, derivatives)
        # compare where both have rows: every 10 ms
        common = np.arange(1, int(round(T_END / 1e-2)) + 1) * 1e-2
        zi = np.array([z[np.argmin(np.abs(t - c))] for c in common])
        zc = np.array([zr[np.argmin(np.abs(tr - c))] for c in common])
        out.append(np.max(np.abs(zi - zc)))
    scale = np.max(np.abs(zr - zr[0]))
    orders = [math.log2(out[i] / out[i + 1]) for i in range(len(out) - 1)]
    print(f"{name}, derivatives {derivatives}: max |tip.z - CLI| at h = 10, 5, 2.5 ms:",
          ", ".join(f"{e:.3e}" for e in out), f"m (response scale {scale:.3e} m); orders",
          ", ".join(f"{o:.2f}" for o in orders))
    return out, orders, scale


def test_ramp_with_derivatives_is_exact(fmu, tmp_path):
    errs, _, scale = errors(fmu, tmp_path, "ramp", True)
    assert max(errs) < 1e-10 * scale


def test_ramp_without_derivatives_lags_one_step_at_the_start(fmu, tmp_path):
    errs, orders, scale = errors(fmu, tmp_path, "ramp", False)
    # the first step holds the clamp (no slope yet), a lag of r h (r = 0.2 m/s) that the plate
    # answers with a vibration of that size; first order over the three step sizes
    assert errs[0] > errs[1] > errs[2]
    assert all(e < 1.5 * 0.2 * H for e, H in zip(errs, HS)), errs
    assert math.log2(errs[0] / errs[2]) / 2 > 0.8


@pytest.mark.parametrize("name,derivatives", [("sine", True), ("cosine", True), ("cosine", False)],
                         ids=["sine with derivatives", "cosine with derivatives", "cosine extrapolated"])
def test_smooth_input_converges_at_second_order(fmu, tmp_path, name, derivatives):
    errs, orders, scale = errors(fmu, tmp_path, name, derivatives)
    assert errs[0] > errs[1] > errs[2]
    assert min(orders) > 1.6, orders
    # the rule moves the clamp within h^2 max|u''| of the input (half that with derivatives);
    # the plate's response error is of that size
    assert errs[-1] < 2.0 * HS[-1] ** 2 * 0.01 * W ** 2, errs


def test_sine_without_derivatives_lags_one_step_at_the_start(fmu, tmp_path):
    """A sine starts with the slope A w, which the first step cannot know: first order, as the
    ramp."""
    errs, orders, scale = errors(fmu, tmp_path, "sine", False)
    assert errs[0] > errs[1] > errs[2]
    assert all(e < 1.5 * 0.01 * W * H for e, H in zip(errs, HS)), errs
    assert math.log2(errs[0] / errs[2]) / 2 > 0.8
