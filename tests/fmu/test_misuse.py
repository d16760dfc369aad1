"""Misuse gives statuses and log lines, never a crash."""
import ctypes

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

from conftest import Slave

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


def last(s):
    return s.messages[-1][2] if s.messages else ""


def test_wrong_guid_and_model_exchange(fmu):
    s = Slave(fmu("iso_plate"))
    inst = s.s
    from ctypes import byref
    c = inst.fmi2Instantiate(b"x", 1, b"not-the-guid", b"file:///nonexistent", byref(s._cb), 0, 0)
    assert not c
    assert "GUID" in last(s)
    c = inst.fmi2Instantiate(b"x", 0, s.md.guid.encode(), b"", byref(s._cb), 0, 0)
    assert not c
    assert "Model Exchange" in last(s)
    s.free()


def test_wrong_state_calls(fmu):
    s = Slave(fmu("iso_plate"))
    with pytest.raises(FMICallException):
        s.s.doStep(0.0, 1e-3)
    assert "not allowed" in last(s)
    s.s.reset()
    with pytest.raises(FMICallException):
        s.s.exitInitializationMode()
    s.s.reset()
    s.init()
    with pytest.raises(FMICallException):
        s.s.enterInitializationMode()
    s.s.reset()
    s.init()
    with pytest.raises(FMICallException):
        s.s.setupExperiment(startTime=0.0)
    s.free()


def test_unknown_value_reference_and_types(fmu):
    s = Slave(fmu("iso_plate"))
    s.init()
    with pytest.raises(FMICallException):
        s.s.getReal([12345])
    assert "12345" in last(s)
    s.s.reset()
    s.init()
    with pytest.raises(FMICallException):
        s.s.getInteger([s.vr["tip.z"]])
    assert "Real" in last(s)
    s.s.reset()
    s.init()
    with pytest.raises(FMICallException):
        s.s.getBoolean([0])
    s.s.reset()
    s.init()
    with pytest.raises(FMICallException):
        s.s.getString([0])
    s.free()


def test_null_pointers(fmu):
    s = Slave(fmu("iso_plate"))
    s.init()
    vr = (ctypes.c_uint * 1)(s.vr["tip.z"])
    lib = s.s.dll
    lib.fmi2GetReal.restype = ctypes.c_int
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    assert lib.fmi2GetReal(s.s.component, vr, 1, None) == ERROR
    assert "NULL" in last(s)
    lib.fmi2DoStep.restype = ctypes.c_int
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert lib.fmi2DoStep(None, 0.0, 1e-3, 1) == ERROR
    s.s.reset()
    s.init()
    assert lib.fmi2GetReal(s.s.component, None, 0, None) == OK  # nvr = 0: nothing to do
    s.free()


def test_nan_and_inf_inputs_are_discarded(fmu):
    s = Slave(fmu("shell_tip_input"))
    s.init()
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(FMICallException) as e:
            s.set(Fz=bad)
        assert "discard" in str(e.value)
        assert "finite" in last(s)
    # the instance goes on with the previous value
    s.step(1e-3)
    assert np.isfinite(s.get("tip.z")[0])
    s.free()


def test_fixed_parameter_after_initialization(fmu):
    s = Slave(fmu("iso_plate"))
    s.init()
    with pytest.raises(FMICallException):
        s.set(**{"materials.steel_like.E": 1e9})
    assert "fixed" in last(s)
    s.free()


def test_invalid_parameter_value_is_an_error_naming_the_field(fmu):
    s = Slave(fmu("iso_plate"))
    s.s.setupExperiment(startTime=0.0)
    s.set(**{"layers[1].thickness": -0.01})
    s.s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.s.exitInitializationMode()
    assert "thickness" in last(s)
    s.free()


def test_corrupted_and_truncated_state(fmu):
    s = Slave(fmu("iso_plate"))
    s.init()
    s.step(1e-3)
    data = bytearray(s.s.serializeFMUstate(s.s.getFMUstate()))
    bad = data.copy()
    bad[len(bad) // 2] ^= 0xFF
    for b, word in [(bad, "checksum"), (data[:-5], "bytes"), (b"garbage" * 20, "magic")]:
        with pytest.raises(FMICallException):
            s.s.deSerializeFMUstate(bytes(b))
        assert word in last(s), last(s)
        s.s.reset()
    # a state of another FMU
    o = Slave(fmu("ort_cylinder"))
    o.init()
    other = o.s.serializeFMUstate(o.s.getFMUstate())
    with pytest.raises(FMICallException):
        s.s.deSerializeFMUstate(bytes(other))
    assert "GUID" in last(s)
    o.free()
    s.free()


def test_step_that_cannot_be_completed(fmu):
    """An impossible step returns Discard with terminated = true, the last successful time, and
    finite outputs; in Step Failed (strict FMI 2.0) a step or a setter is an error, and a master
    goes on from a saved state; fmpy's simulate_fmu stops cleanly on it."""
    params = {"analysis.max_iterations": 8, "analysis.min_step": 2e-4, "load_scale": 1000.0}
    s = Slave(fmu("iso_plate"))
    s.init(**params)
    saved = s.s.getFMUstate()
    with pytest.raises(FMICallException) as e:
        s.step(1e-3)
    assert "discard" in str(e.value)
    assert "could not be completed" in last(s)
    assert s.s.getBooleanStatus(fmi2Terminated)
    assert s.s.getRealStatus(fmi2LastSuccessfulTime) == 0.0
    assert np.all(np.isfinite(s.get("tip.x", "tip.y", "tip.z")))
    z0 = s.get("tip.z")
    with pytest.raises(FMICallException):
        s.step(5e-4)  # no step in Step Failed
    assert "not allowed in state Step Failed" in last(s)
    assert s.get("tip.z") == z0  # values stay readable (the error state)
    s.s.setFMUstate(saved)  # back to Step Complete, before the failed step
    s.set(load_scale=1.0)
    s.step(1e-3)
    assert not s.s.getBooleanStatus(fmi2Terminated)
    assert s.get("tip.z") != z0 and np.isfinite(s.get("tip.z"))
    s.s.freeFMUstate(saved)
    s.free()
    r = simulate_fmu(fmu("iso_plate"), stop_time=0.01, output_interval=1e-3, start_values=params)
    assert r["time"][-1] == 0.0 and np.all(np.isfinite(r["tip.z"]))


def test_unknown_log_category(fmu):
    s = Slave(fmu("iso_plate"))
    with pytest.raises(FMICallException):
        s.s.setDebugLogging(True, ["logNothing"])
    assert "logNothing" in last(s)
    s.free()
