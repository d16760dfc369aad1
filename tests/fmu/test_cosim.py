"""System-level co-simulation with a Python master built on fmpy.

Shell + mass-spring: the shell FMU (force input at the corner node, corner position and
   velocity out) is coupled to a point mass m on a spring k (all three axes) attached at that
   node. The master solves the interface force of each communication step implicitly: it saves
   the FMU state, and iterates (chord Newton, Jacobian by finite differences) on
   F = -k (x(t+H) - X) - m (v(t+H) - v(t)) / H, restoring the state before each trial. As H
   shrinks (the FMU's internal step set equal to H through the parameter analysis.dt) the result
   converges to the same system modelled monolithically in one scene (point mass + spring),
   run by the CLI with a fine step.
(The clamp moved by an FMU input against the same motion prescribed in a scene: test_input_timing.py.)"""
import math

import numpy as np

from conftest import Slave, cli_run

M, K = 0.5, 200.0
T_END = 0.08
REF_DT = 1.25e-4


def cosim(path, H):
    s = Slave(path, name=f"cosim_{H}")
    s.init(**{"analysis.dt": H})
    outs = ["tip.x", "tip.y", "tip.z", "tip.vx", "tip.vy", "tip.vz"]
    y = np.array(s.get(*outs))
    X0 = y[:3].copy()
    F = np.zeros(3)
    J = None
    n = int(round(T_END / H))
    zs, iters = [], 0

    def trial(st, k, F):
        s.s.setFMUstate(st)
        s.set(Fx=F[0], Fy=F[1], Fz=F[2])
        s.step(H, k)
        y1 = np.array(s.get(*outs))
        r = F + K * (y1[:3] - X0) + M * (y1[3:] - y[3:]) / H
        return r, y1

    for k in range(n):
        st = s.s.getFMUstate()
        r, y1 = trial(st, k, F)
        if J is None:  # finite-difference Jacobian, once
            J = np.zeros((3, 3))
            for j in range(3):
                dF = np.zeros(3)
                dF[j] = 1e-3
                rj, _ = trial(st, k, F + dF)
                J[:, j] = (rj - r) / 1e-3
        for _ in range(30):
            if np.max(np.abs(r)) < 1e-6:
                break
            F = F - np.linalg.solve(J, r)
            r, y1 = trial(st, k, F)
            iters += 1
        assert np.max(np.abs(r)) < 1e-6, f"interface iteration did not converge at step {k}: {r}"
        s.s.freeFMUstate(st)
        y = y1
        zs.append(y[:3].copy())
    s.free()
    return np.array(zs), iters / n


def test_shell_mass_spring_converges_to_monolithic(fmu, tmp_path):
    names, t, v = cli_run("shell_mass_spring", tmp_path, f"analysis.dynamic.t_end={T_END}",
                          f"analysis.dynamic.dt={REF_DT}")
    ref = v[:, [names.index("tip.x"), names.index("tip.y"), names.index("tip.z")]]
    errs = []
    hs = [4e-3, 2e-3, 1e-3, 5e-4]
    for H in hs:
        z, it = cosim(fmu("shell_tip_input"), H)
        every = int(round(H / REF_DT))
        e = np.max(np.abs(z - ref[every - 1::every][: len(z)]))
        errs.append(e)
        print(f"H = {H:.1e}: max |x_cosim - x_mono| = {e:.3e} m ({it:.1f} extra interface iterations per step)")
    scale = np.max(np.abs(ref[:, 2] - ref[0, 2]))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    print("observed orders", ", ".join(f"{o:.2f}" for o in orders), f"(deflection scale {scale:.3e} m)")
    assert all(errs[i + 1] < errs[i] for i in range(len(errs) - 1))
    assert min(orders) > 0.8
    assert errs[-1] < 0.02 * scale

