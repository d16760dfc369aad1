"""FMU state: save/restore, serialization into a fresh instance in another process, reset,
independent instances."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import Slave

H = 2e-3


def run(s, k0, n, out="tip.z"):
    z = []
    for k in range(k0, k0 + n):
        s.step(H, k)
        z.append(s.get(out)[0])
    return np.array(z)


def test_save_restore_same_instance(fmu):
    s = Slave(fmu("ort_cylinder"))
    s.init()
    run(s, 0, 5)
    st = s.s.getFMUstate()
    a = run(s, 5, 5)
    s.s.setFMUstate(st)
    assert s.s.getReal([0])[0] == pytest.approx(5 * H, abs=0)
    b = run(s, 5, 5)
    assert np.array_equal(a, b)
    # overwrite the same state object, restore twice
    s.s.getFMUstate()  # a second, independent state
    s.s.setFMUstate(st)
    c = run(s, 5, 5)
    assert np.array_equal(a, c)
    s.s.freeFMUstate(st)
    s.free()


def test_serialized_state_in_another_process(fmu, tmp_path):
    s = Slave(fmu("ort_cylinder"))
    s.init()
    run(s, 0, 5)
    st = s.s.getFMUstate()
    data = s.s.serializeFMUstate(st)
    a = run(s, 5, 5)
    s.free()
    (tmp_path / "state.bin").write_bytes(bytes(data))
    code = textwrap.dedent(f"""
        import sys, numpy as np
        sys.path.insert(0, {str(tmp_path.parent)!r}); sys.path.insert(0, {__file__.rsplit('/', 1)[0]!r})
        from conftest import Slave
        s = Slave({fmu("ort_cylinder")!r}, name="fresh")
        st = s.s.deSerializeFMUstate(open({str(tmp_path / "state.bin")!r}, "rb").read())
        s.s.setFMUstate(st)   # restored in Instantiated, as fmpy's simulate_fmu(fmu_state=...) does
        z = []
        for k in range(5, 10):
            s.step({H}, k); z.append(s.get("tip.z")[0])
        np.save({str(tmp_path / "z.npy")!r}, np.array(z))
        s.s.freeFMUstate(st); s.free()
    """)
    subprocess.run([sys.executable, "-c", code], check=True)
    b = np.load(tmp_path / "z.npy")
    assert np.array_equal(a, b)


def test_fmpy_continue_from_serialized_state(fmu, tmp_path):
    """fmpy's own pattern (tests/test_fmu_state.py): stop early, serialize, continue in a new
    simulate_fmu call; the continued run equals the uninterrupted one."""
    full = simulate_fmu(fmu("ort_cylinder"), stop_time=0.02, output_interval=H)
    state = {}

    def stop_at(time, recorder):
        if time >= 0.01 - 1e-12:
            state["t"] = time
            return False
        return True

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = fmu("ort_cylinder")
    md = read_model_description(path)
    d = extract(path, unzipdir=tmp_path / "unzipped")
    inst = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    inst.instantiate()
    simulate_fmu(path, stop_time=0.02, output_interval=H, fmu_instance=inst, model_description=md,
                 step_finished=stop_at, terminate=False)
    data = inst.serializeFMUstate(inst.getFMUstate())
    inst.freeInstance()
    rest = simulate_fmu(path, start_time=state["t"], stop_time=0.02, output_interval=H, fmu_state=bytes(data),
                        initialize=False)
    assert rest["time"][-1] == pytest.approx(0.02)
    assert rest["tip.z"][-1] == pytest.approx(full["tip.z"][-1], rel=0, abs=1e-12)


def test_reset_gives_a_fresh_instance(fmu):
    s = Slave(fmu("ort_cylinder"))
    s.init(**{"load_scale": 1.5})
    a = run(s, 0, 6)
    s.s.reset()
    s.init(**{"load_scale": 1.5})
    b = run(s, 0, 6)
    assert np.array_equal(a, b)
    s.s.reset()
    s.init()
    c = run(s, 0, 6)
    f = Slave(fmu("ort_cylinder"), name="fresh")
    f.init()
    d = run(f, 0, 6)
    assert np.array_equal(c, d)
    f.free()
    s.free()


def test_two_instances_independent(fmu):
    a = Slave(fmu("ort_cylinder"), name="a")
    b = Slave(fmu("ort_cylinder"), name="b")
    a.init()
    b.init(**{"materials.ply.E[1]": 4e8, "load_scale": 3.0})
    za, zb = [], []
    for k in range(6):  # interleaved
        a.step(H, k)
        b.step(H, k)
        za.append(a.get("tip.z")[0])
        zb.append(b.get("tip.z")[0])
    ref = Slave(fmu("ort_cylinder"), name="ref")
    ref.init()
    zr = run(ref, 0, 6)
    assert np.array_equal(np.array(za), zr)
    assert not np.allclose(zb, za)
    for s in (a, b, ref):
        s.free()


def test_tunable_load_scale_between_steps(fmu):
    s = Slave(fmu("ort_cylinder"))
    s.init()
    run(s, 0, 3)
    s.set(load_scale=0.0)
    z = run(s, 3, 3)
    assert s.get("load_scale")[0] == 0.0
    s.free()
    r = Slave(fmu("ort_cylinder"), name="ref")
    r.init()
    zr = run(r, 0, 6)[3:]
    assert not np.allclose(z, zr)
    r.free()


def test_instances_on_two_threads(fmu):
    """Two instances stepping at the same time on two threads (ctypes releases the GIL) give
    the results of sequential runs."""
    import threading
    ref = Slave(fmu("ort_cylinder"), name="seq")
    ref.init()
    zr = run(ref, 0, 8)
    ref.free()
    res = {}

    def work(name):
        s = Slave(fmu("ort_cylinder"), name=name)
        s.init()
        res[name] = run(s, 0, 8)
        s.free()

    ts = [threading.Thread(target=work, args=(n,)) for n in ("t1", "t2")]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert np.array_equal(res["t1"], zr) and np.array_equal(res["t2"], zr)
