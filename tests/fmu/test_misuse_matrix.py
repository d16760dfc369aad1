"""The FMI misuse matrix: every function in every state of the co-simulation state machine,
with NULL pointers, a NULL component, bad steps, use after terminate and double free. A call
the state does not allow returns fmi2Error with a log line naming the state (or saying that the
FMU does not provide the function); an allowed call is never refused for its state; nothing
crashes. Where each function is allowed is the FMU's own table (src/fmi/machine.rs), which its
unit tests write to allowed_states.json."""
import ctypes
import json
import pathlib
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

import pytest

from conftest import Slave

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
TABLE = json.loads((pathlib.Path(__file__).parent / "allowed_states.json").read_text())
STATES = TABLE["modes"]
I, INIT, SC, SF, T, E = STATES
ALLOWED = {name: set(modes) for name, modes in TABLE["allowed"].items()}
UNSUPPORTED = TABLE["unsupported"]
FAILING = {"analysis.max_iterations": 8, "analysis.min_step": 2e-4, "load_scale": 1000.0}


def prototypes(dll):
    p = {
        "fmi2SetDebugLogging": [c_void_p, c_int, c_size_t, c_void_p],
        "fmi2SetupExperiment": [c_void_p, c_int, c_double, c_double, c_int, c_double],
        "fmi2EnterInitializationMode": [c_void_p],
        "fmi2ExitInitializationMode": [c_void_p],
        "fmi2Terminate": [c_void_p],
        "fmi2Reset": [c_void_p],
        "fmi2GetReal": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2GetInteger": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2GetBoolean": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2GetString": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2SetReal": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2SetInteger": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2SetBoolean": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2SetString": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2GetFMUstate": [c_void_p, c_void_p],
        "fmi2SetFMUstate": [c_void_p, c_void_p],
        "fmi2FreeFMUstate": [c_void_p, c_void_p],
        "fmi2SerializedFMUstateSize": [c_void_p, c_void_p, c_void_p],
        "fmi2SerializeFMUstate": [c_void_p, c_void_p, c_void_p, c_size_t],
        "fmi2DeSerializeFMUstate": [c_void_p, c_void_p, c_size_t, c_void_p],
        "fmi2GetDirectionalDerivative": [c_void_p, c_void_p, c_size_t, c_void_p, c_size_t, c_void_p, c_void_p],
        "fmi2SetRealInputDerivatives": [c_void_p, c_void_p, c_size_t, c_void_p, c_void_p],
        "fmi2GetRealOutputDerivatives": [c_void_p, c_void_p, c_size_t, c_void_p, c_void_p],
        "fmi2DoStep": [c_void_p, c_double, c_double, c_int],
        "fmi2CancelStep": [c_void_p],
        "fmi2GetStatus": [c_void_p, c_int, c_void_p],
        "fmi2GetRealStatus": [c_void_p, c_int, c_void_p],
        "fmi2GetIntegerStatus": [c_void_p, c_int, c_void_p],
        "fmi2GetBooleanStatus": [c_void_p, c_int, c_void_p],
        "fmi2GetStringStatus": [c_void_p, c_int, c_void_p],
    }
    fns = {}
    for name, args in p.items():
        f = getattr(dll, name)
        f.argtypes, f.restype = args, c_int
        fns[name] = f
    dll.fmi2FreeInstance.argtypes, dll.fmi2FreeInstance.restype = [c_void_p], None
    return fns


def reach(fmu, state):
    """A fresh instance in `state`, with an FMU state taken right after instantiation (and its
    bytes, s.saved)."""
    s = Slave(fmu("iso_plate"))
    f = prototypes(s.s.dll)
    c = s.s.component
    snap = c_void_p()
    assert f["fmi2GetFMUstate"](c, byref(snap)) == OK
    size = c_size_t()
    assert f["fmi2SerializedFMUstateSize"](c, snap, byref(size)) == OK
    buf = ctypes.create_string_buffer(size.value)
    assert f["fmi2SerializeFMUstate"](c, snap, buf, size.value) == OK
    s.saved = buf.raw
    if state == INIT:
        f["fmi2SetupExperiment"](c, 0, 0.0, 0.0, 0, 0.0)
        f["fmi2EnterInitializationMode"](c)
    elif state in (SC, T, E):
        s.init()
        if state == T:
            s.s.terminate()
        if state == E:
            vr = (c_uint * 1)(123456)
            out = (c_double * 1)()
            assert f["fmi2GetReal"](c, vr, 1, out) == ERROR
    elif state == SF:
        s.init(**FAILING)
        assert f["fmi2DoStep"](c, 0.0, 1e-3, 1) == DISCARD
    return s, f, c, snap


def calls(s, f, snap):
    """One well-formed call per function: name -> call(component) -> status."""
    vz = (c_uint * 1)(s.vr["tip.z"])
    vscale = (c_uint * 1)(s.vr["load_scale"])
    vint = (c_uint * 1)(s.vr["analysis.max_iterations"])
    real = (c_double * 1)(1.0)
    integer = (c_int * 1)(100)
    order = (c_int * 1)(1)
    boolean = (c_int * 1)(0)
    string = (c_char_p * 1)(b"x")
    size = c_size_t()
    buf = ctypes.create_string_buffer(1 << 20)
    out = (c_double * 1)()
    status = c_int()
    newsnap = c_void_p()
    saved = s.saved
    t = 0.0  # every state of `reach` is at the start time (the failed step was rolled back)

    def free_instance(c):
        s.s.dll.fmi2FreeInstance(c)  # (returns nothing; s.free() frees again, which is ignored)
        return OK

    return {
        "fmi2SetDebugLogging": lambda c: f["fmi2SetDebugLogging"](c, 0, 0, None),
        "fmi2FreeInstance": free_instance,
        "fmi2SetupExperiment": lambda c: f["fmi2SetupExperiment"](c, 0, 0.0, 0.0, 0, 0.0),
        "fmi2EnterInitializationMode": lambda c: f["fmi2EnterInitializationMode"](c),
        "fmi2ExitInitializationMode": lambda c: f["fmi2ExitInitializationMode"](c),
        "fmi2Terminate": lambda c: f["fmi2Terminate"](c),
        "fmi2Reset": lambda c: f["fmi2Reset"](c),
        "fmi2GetReal": lambda c: f["fmi2GetReal"](c, vz, 1, out),
        "fmi2GetInteger": lambda c: f["fmi2GetInteger"](c, vint, 1, integer),
        "fmi2GetBoolean": lambda c: f["fmi2GetBoolean"](c, vz, 1, boolean),
        "fmi2GetString": lambda c: f["fmi2GetString"](c, vz, 1, string),
        "fmi2SetReal": lambda c: f["fmi2SetReal"](c, vscale, 1, real),
        # (a fixed parameter: after initialization the refusal is "fixed", not the state)
        "fmi2SetInteger": lambda c: f["fmi2SetInteger"](c, vint, 1, integer),
        "fmi2SetBoolean": lambda c: f["fmi2SetBoolean"](c, vz, 1, boolean),
        "fmi2SetString": lambda c: f["fmi2SetString"](c, vz, 1, string),
        "fmi2GetFMUstate": lambda c: f["fmi2GetFMUstate"](c, byref(newsnap)),
        "fmi2SetFMUstate": lambda c: f["fmi2SetFMUstate"](c, snap),
        "fmi2FreeFMUstate": lambda c: f["fmi2FreeFMUstate"](c, byref(snap)),
        "fmi2SerializedFMUstateSize": lambda c: f["fmi2SerializedFMUstateSize"](c, snap, byref(size)),
        "fmi2SerializeFMUstate": lambda c: f["fmi2SerializeFMUstate"](c, snap, buf, len(buf)),
        "fmi2DeSerializeFMUstate": lambda c: f["fmi2DeSerializeFMUstate"](c, saved, len(saved), byref(newsnap)),
        "fmi2GetDirectionalDerivative": lambda c: f["fmi2GetDirectionalDerivative"](c, vz, 1, vscale, 1, real, out),
        "fmi2SetRealInputDerivatives": lambda c: f["fmi2SetRealInputDerivatives"](c, vz, 1, order, real),
        "fmi2GetRealOutputDerivatives": lambda c: f["fmi2GetRealOutputDerivatives"](c, vz, 1, order, out),
        "fmi2DoStep": lambda c: f["fmi2DoStep"](c, t, 1e-3, 1),
        "fmi2CancelStep": lambda c: f["fmi2CancelStep"](c),
        "fmi2GetStatus": lambda c: f["fmi2GetStatus"](c, 0, byref(status)),
        "fmi2GetRealStatus": lambda c: f["fmi2GetRealStatus"](c, 2, byref(out)),
        "fmi2GetBooleanStatus": lambda c: f["fmi2GetBooleanStatus"](c, 3, byref(status)),
        "fmi2GetIntegerStatus": lambda c: f["fmi2GetIntegerStatus"](c, 0, byref(status)),
        "fmi2GetStringStatus": lambda c: f["fmi2GetStringStatus"](c, 0, byref(c_char_p())),
    }


def test_the_matrix_calls_every_function_of_the_table(fmu):
    s, f, _, snap = reach(fmu, I)
    assert set(calls(s, f, snap)) == set(ALLOWED)
    assert set(UNSUPPORTED) <= set(ALLOWED) and all(not ALLOWED[n] for n in UNSUPPORTED)
    s.free()


@pytest.mark.parametrize("state", STATES)
def test_every_function_in_every_state(fmu, state):
    for name, allowed in ALLOWED.items():
        s, f, c, snap = reach(fmu, state)
        call = calls(s, f, snap)[name]
        n0 = len(s.messages)
        st = call(c)
        new = " | ".join(m[2] for m in s.messages[n0:])
        refused = "not allowed in state" in new
        if state in allowed:
            assert not refused, f"{name} in {state}: refused ({new})"
        else:
            # (the functions the FMU does not provide are refused in every state)
            why = (refused and state in new) or (name in UNSUPPORTED and "not supported" in new)
            assert st == ERROR and why, f"{name} in {state}: status {st}, log {new!r}"
        s.free()


def test_null_component_everywhere(fmu):
    s = Slave(fmu("iso_plate"))
    f = prototypes(s.s.dll)
    for name, fn in f.items():
        # NULL for every pointer, zeros for the numbers
        a = [0 if t in (c_int, c_size_t) else 0.0 if t is c_double else None for t in fn.argtypes]
        assert fn(*a) == ERROR, name
    s.s.dll.fmi2FreeInstance(None)  # ignored
    s.free()


def test_null_argument_pointers(fmu):
    s = Slave(fmu("iso_plate"))
    s.init()
    f = prototypes(s.s.dll)
    c = s.s.component
    vz = (c_uint * 1)(s.vr["tip.z"])
    cases = [
        ("fmi2GetReal", (c, vz, 1, None)), ("fmi2GetReal", (c, None, 1, (c_double * 1)())),
        ("fmi2SetReal", (c, vz, 1, None)), ("fmi2GetInteger", (c, vz, 1, None)),
        ("fmi2SetInteger", (c, None, 1, None)), ("fmi2GetFMUstate", (c, None)),
        ("fmi2SetFMUstate", (c, None)),
        ("fmi2SerializedFMUstateSize", (c, None, None)), ("fmi2SerializeFMUstate", (c, None, None, 10)),
        ("fmi2DeSerializeFMUstate", (c, None, 10, None)), ("fmi2GetStatus", (c, 0, None)),
        ("fmi2GetRealStatus", (c, 2, None)), ("fmi2GetBooleanStatus", (c, 3, None)),
        ("fmi2SetDebugLogging", (c, 1, 2, None)),
    ]
    for name, a in cases:
        n0 = len(s.messages)
        assert f[name](*a) == ERROR, name
        assert any("NULL" in m[2] for m in s.messages[n0:]), name
        s.s.reset()
        s.init()
    # freeing "no state" is a no-op, as the standard has it
    assert f["fmi2FreeFMUstate"](c, None) == OK
    assert f["fmi2FreeFMUstate"](c, byref(c_void_p())) == OK
    s.free()


def test_bad_steps(fmu):
    s = Slave(fmu("iso_plate"))
    f = prototypes(s.s.dll)
    c = s.s.component
    for tc, h, why in [(0.0, 0.0, "> 0"), (0.0, -1e-3, "> 0"), (0.0, float("nan"), "finite"),
                       (0.5, 1e-3, "not the FMU's time"), (0.0, 0.02, "past stopTime")]:
        s.s.reset()
        s.init(stop=0.01)
        n0 = len(s.messages)
        assert f["fmi2DoStep"](c, tc, h, 1) == ERROR, (tc, h)
        assert any(why in m[2] for m in s.messages[n0:]), (why, s.messages[n0:])
    # the step up to the stop time itself is fine
    s.s.reset()
    s.init(stop=0.01)
    assert f["fmi2DoStep"](c, 0.0, 0.01, 1) == OK
    s.free()


def test_use_after_terminate_and_double_free(fmu):
    s = Slave(fmu("iso_plate"))
    f = prototypes(s.s.dll)
    c = s.s.component
    s.init()
    s.step(1e-3)
    s.s.terminate()
    z = (c_double * 1)()
    vz = (c_uint * 1)(s.vr["tip.z"])
    assert f["fmi2GetReal"](c, vz, 1, z) == OK  # final values stay readable
    n0 = len(s.messages)
    assert f["fmi2DoStep"](c, 1e-3, 1e-3, 1) == ERROR
    assert "not allowed in state Terminated" in " ".join(m[2] for m in s.messages[n0:])
    dll = s.s.dll
    dll.fmi2FreeInstance(c)
    dll.fmi2FreeInstance(c)  # a second free of the same component is ignored
    assert f["fmi2GetReal"](c, vz, 1, z) == ERROR  # and the freed component is refused
    assert f["fmi2DoStep"](c, 1e-3, 1e-3, 1) == ERROR
    s.s.freeLibrary()
