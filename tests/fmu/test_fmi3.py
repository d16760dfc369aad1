"""The FMI 3.0 Co-Simulation FMUs (`ancf-shell package --fmi-version 3`): model descriptions valid
against the standard's schema, results bit-identical to the FMI 2.0 FMU of the same scene through
fmpy, quasi-static static scenes, the FMI 3.0 meaning of a discarded step, FMU states, and the
FMI 3.0 misuse matrix from the FMU's own table (allowed_states_fmi3.json)."""
import atexit
import ctypes
import json
import os
import pathlib
import shutil
import zipfile
from ctypes import byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint32, c_void_p

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from conftest import BUNDLED, TEST_SCENES

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
TABLE = json.loads((pathlib.Path(__file__).parent / "allowed_states_fmi3.json").read_text())
STATES = TABLE["modes"]
I, INIT, SM, T, E = STATES
ALLOWED = {name: set(modes) for name, modes in TABLE["allowed"].items()}
UNSUPPORTED = TABLE["unsupported"]
FAILING = {"analysis.max_iterations": 8, "analysis.min_step": 2e-4, "load_scale": 1000.0}
SCENES = [s.stem for s in BUNDLED + TEST_SCENES]


def fmu3(fmu, name):
    return fmu(f"{name}_fmi3")


@atexit.register
def _cleanup():
    """The FMUs the slaves unpacked, removed when the tests end."""
    for d in Slave3._dirs.values():
        shutil.rmtree(d, ignore_errors=True)


class Slave3:
    """fmpy's FMU3Slave with name-based access and a message log."""

    _dirs = {}

    def __init__(self, path, name="instance"):
        if path not in Slave3._dirs:
            Slave3._dirs[path] = extract(path)
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []

        def log(env, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.s = FMU3Slave(guid=self.md.guid, unzipDirectory=Slave3._dirs[path],
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate(logMessage=log)
        self.c = self.s.component

    def set(self, **kw):
        for k, v in kw.items():
            if self.types[k] == "Int32":
                self.s.setInt32([self.vr[k]], [int(v)])
            else:
                self.s.setFloat64([self.vr[k]], [float(v)])

    def init(self, **params):
        self.set(**params)
        self.s.enterInitializationMode(startTime=0.0)
        self.s.exitInitializationMode()

    def get(self, *names):
        return self.s.getFloat64([self.vr[n] for n in names])

    def last(self):
        return self.messages[-1][2] if self.messages else ""

    def free(self):
        self.s.freeInstance()


def schema():
    from lxml import etree
    xsd = pathlib.Path(fmpy.__file__).parent / "schema" / "fmi3" / "fmi3ModelDescription.xsd"
    return etree, etree.XMLSchema(etree.parse(str(xsd)))


@pytest.mark.parametrize("name", SCENES)
def test_model_description_is_valid_fmi3(fmu, name):
    etree, xsd = schema()
    path = fmu3(fmu, name)
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        md = etree.fromstring(z.read("modelDescription.xml"))
    assert xsd.validate(md), xsd.error_log
    assert validate_fmu(path) == []
    d = read_model_description(path)
    assert d.fmiVersion == "3.0" and d.coSimulation is not None and d.modelExchange is None
    assert f"binaries/x86_64-linux/{d.coSimulation.modelIdentifier}.so" in names
    # the same variables as the FMI 2.0 FMU, in FMI 3.0 types
    d2 = read_model_description(fmu(name))
    assert d.guid == d2.guid
    kinds = {"Real": "Float64", "Integer": "Int32"}
    assert [(v.name, v.valueReference, v.causality, kinds[v.type]) for v in d2.modelVariables] == \
        [(v.name, v.valueReference, v.causality, v.type) for v in d.modelVariables]
    assert [u.variable.name for u in d.outputs] == [u.variable.name for u in d2.outputs]


def test_fmi2_description_is_not_fmi3(fmu):
    """The schema check can fail: the FMI 2.0 description does not validate as FMI 3.0."""
    etree, xsd = schema()
    with zipfile.ZipFile(fmu("iso_plate")) as z:
        assert not xsd.validate(etree.fromstring(z.read("modelDescription.xml")))


def test_iso_plate_is_bit_identical_to_fmi2(fmu):
    r3 = simulate_fmu(fmu3(fmu, "iso_plate"))
    r2 = simulate_fmu(fmu("iso_plate"))
    assert r3.dtype.names == r2.dtype.names and len(r3) == len(r2) > 1000
    for n in r2.dtype.names:
        assert np.array_equal(r3[n], r2[n]), n
    assert r3["time"][-1] == pytest.approx(4.0)


@pytest.mark.parametrize("name", [s.stem for s in BUNDLED])
def test_bundled_scenes_agree_with_fmi2(fmu, name):
    stop = 0.02
    r3 = simulate_fmu(fmu3(fmu, name), stop_time=stop, output_interval=1e-3)
    r2 = simulate_fmu(fmu(name), stop_time=stop, output_interval=1e-3)
    for n in r2.dtype.names:
        assert np.array_equal(r3[n], r2[n]), n


def test_static_scene_is_quasi_static(fmu):
    s = Slave3(fmu3(fmu, "iso_plate_static"))
    s.init()
    z1 = s.get("tip.z")[0]
    s.set(load_scale=0.5)
    assert s.s.doStep(0.0, 0.5)[3] == 0.5
    z_half = s.get("tip.z")[0]
    s.free()
    f = Slave3(fmu3(fmu, "iso_plate_static"), name="fresh")
    f.init(load_scale=0.5)
    want = f.get("tip.z")[0]
    f.free()
    assert z_half != z1 and abs(z_half - want) <= 1e-9 * abs(want)


def test_discarded_step_can_be_retried_in_step_mode(fmu):
    """FMI 3.0: a step that cannot be completed returns fmi3Discard with lastSuccessfulTime =
    tc and the state at tc; the instance stays in Step Mode, where a master may change a tunable
    parameter and retry."""
    s = Slave3(fmu3(fmu, "iso_plate"))
    s.init(**FAILING)
    z0 = s.get("tip.z")[0]
    ev, term, early, last = c_bool(), c_bool(), c_bool(), c_double(-1.0)
    st = s.s.dll.fmi3DoStep(s.c, c_double(0.0), c_double(1e-3), c_bool(True), byref(ev), byref(term), byref(early),
                            byref(last))
    assert st == DISCARD and "could not be completed" in s.last()
    assert "fmi2" not in s.last(), s.last()  # FMI 3.0 words
    assert (ev.value, term.value, early.value, last.value) == (False, False, False, 0.0)
    assert s.get("tip.z")[0] == z0
    s.set(load_scale=1.0)
    assert s.s.doStep(0.0, 1e-3)[3] == 1e-3
    assert s.get("tip.z")[0] != z0
    s.free()


def test_fmu_states_round_trip(fmu):
    """A saved state continues bit-identically, in the same instance and, serialized, in
    another."""
    s = Slave3(fmu3(fmu, "iso_plate"))
    s.init()
    for k in range(3):
        s.s.doStep(k * 1e-3, 1e-3)
    st = s.s.getFMUState()
    data = s.s.serializeFMUState(st)
    run = []
    for k in range(3, 6):
        s.s.doStep(k * 1e-3, 1e-3)
        run.append(s.get("tip.z")[0])
    s.s.setFMUState(st)
    again = []
    for k in range(3, 6):
        s.s.doStep(k * 1e-3, 1e-3)
        again.append(s.get("tip.z")[0])
    s.s.freeFMUState(st)
    o = Slave3(fmu3(fmu, "iso_plate"), name="other")
    st2 = o.s.deserializeFMUState(data)
    o.s.setFMUState(st2)
    other = []
    for k in range(3, 6):
        o.s.doStep(k * 1e-3, 1e-3)
        other.append(o.get("tip.z")[0])
    o.s.freeFMUState(st2)
    assert run == again == other
    s.free()
    o.free()


def test_refusals(fmu):
    """Event mode, intermediate variables, a wrong token, Model Exchange; an FMI 2.0 call on an
    FMI 3.0 instance."""
    path = fmu3(fmu, "iso_plate")
    d = read_model_description(path)
    unz = Slave3._dirs.get(path) or extract(path)
    Slave3._dirs[path] = unz
    for kw in [{"eventModeUsed": True}, {"requiredIntermediateVariables": [1]}]:
        x = FMU3Slave(guid=d.guid, unzipDirectory=unz, modelIdentifier=d.coSimulation.modelIdentifier,
                      instanceName="refused")
        with pytest.raises(Exception, match="Failed to instantiate"):
            x.instantiate(logMessage=lambda *a: None, **kw)
    x = FMU3Slave(guid="not-the-token", unzipDirectory=unz, modelIdentifier=d.coSimulation.modelIdentifier,
                  instanceName="refused")
    msgs = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        x.instantiate(logMessage=lambda env, st, cat, msg: msgs.append(msg.decode()))
    assert "instantiationToken" in msgs[-1]
    s = Slave3(path)
    s.s.dll.fmi2Terminate.argtypes, s.s.dll.fmi2Terminate.restype = [c_void_p], c_int
    assert s.s.dll.fmi2Terminate(s.c) == ERROR
    assert "FMI 3" in s.last() or "Fmi3" in s.last()
    s.free()


# ------------------------------------------------------------------------- the misuse matrix


def reach(fmu, state):
    """A fresh instance in `state`, with an FMU state taken right after instantiation (and its
    bytes, s.saved)."""
    s = Slave3(fmu3(fmu, "iso_plate"))
    st = s.s.getFMUState()
    s.saved = bytes(s.s.serializeFMUState(st))
    s.snap = c_void_p(st.value if hasattr(st, "value") else st)
    if state == INIT:
        s.s.enterInitializationMode(startTime=0.0)
    elif state in (SM, T, E):
        s.init()
        if state == T:
            s.s.terminate()
        if state == E:
            vr = (c_uint32 * 1)(123456)
            out = (c_double * 1)()
            assert s.s.dll.fmi3GetFloat64(s.c, vr, c_size_t(1), out, c_size_t(1)) == ERROR
    return s


def calls(s):
    """One well-formed call per function: name -> call() -> status."""
    d = ctypes.CDLL(s.s.dll._name)  # function objects without fmpy's argument types
    c = c_void_p(s.c)
    vz = (c_uint32 * 1)(s.vr["tip.z"])
    vscale = (c_uint32 * 1)(s.vr["load_scale"])
    vint = (c_uint32 * 1)(s.vr["analysis.max_iterations"])
    real = (c_double * 1)(1.0)
    integer = (c_int * 1)(100)
    buf = ctypes.create_string_buffer(1 << 20)
    one = c_size_t(1)
    size = c_size_t()
    newsnap = c_void_p()
    flags = [c_bool() for _ in range(5)]
    last = c_double()
    saved = s.saved
    snap = s.snap
    fn = lambda name: getattr(d, name)  # noqa: E731

    def typed(name, *args):
        f = fn(name)
        f.restype = c_int
        return f(c, *args)

    table = {
        "fmi3SetDebugLogging": lambda: typed("fmi3SetDebugLogging", c_bool(False), c_size_t(0), None),
        "fmi3FreeInstance": lambda: (fn("fmi3FreeInstance")(c), OK)[1],
        "fmi3EnterInitializationMode": lambda: typed("fmi3EnterInitializationMode", c_bool(False), c_double(0.0),
                                                     c_double(0.0), c_bool(False), c_double(0.0)),
        "fmi3ExitInitializationMode": lambda: typed("fmi3ExitInitializationMode"),
        "fmi3Terminate": lambda: typed("fmi3Terminate"),
        "fmi3Reset": lambda: typed("fmi3Reset"),
        "fmi3GetFloat64": lambda: typed("fmi3GetFloat64", vz, one, buf, one),
        "fmi3GetInt32": lambda: typed("fmi3GetInt32", vint, one, buf, one),
        "fmi3SetFloat64": lambda: typed("fmi3SetFloat64", vscale, one, real, one),
        # (a fixed parameter: after initialization the refusal is "fixed", not the state)
        "fmi3SetInt32": lambda: typed("fmi3SetInt32", vint, one, integer, one),
        "fmi3GetFMUState": lambda: typed("fmi3GetFMUState", byref(newsnap)),
        "fmi3SetFMUState": lambda: typed("fmi3SetFMUState", snap),
        "fmi3FreeFMUState": lambda: typed("fmi3FreeFMUState", byref(snap)),
        "fmi3SerializedFMUStateSize": lambda: typed("fmi3SerializedFMUStateSize", snap, byref(size)),
        "fmi3SerializeFMUState": lambda: typed("fmi3SerializeFMUState", snap, buf, c_size_t(len(buf))),
        "fmi3DeserializeFMUState": lambda: typed("fmi3DeserializeFMUState", saved, c_size_t(len(saved)),
                                                 byref(newsnap)),
        "fmi3DoStep": lambda: typed("fmi3DoStep", c_double(0.0), c_double(1e-3), c_bool(True), byref(flags[0]),
                                    byref(flags[1]), byref(flags[2]), byref(last)),
    }
    # the getters and setters of the types without variables: (vr, nvr, values, nValues), with
    # extra size arrays for Binary and no nValues for Clock
    for t in ["Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64", "Boolean", "String"]:
        for g in ["Get", "Set"]:
            table[f"fmi3{g}{t}"] = (lambda n: lambda: typed(n, vz, one, buf, one))(f"fmi3{g}{t}")
    for g in ["Get", "Set"]:
        table[f"fmi3{g}Binary"] = (lambda n: lambda: typed(n, vz, one, buf, buf, one))(f"fmi3{g}Binary")
        table[f"fmi3{g}Clock"] = (lambda n: lambda: typed(n, vz, one, buf))(f"fmi3{g}Clock")
    # the functions not provided: any arguments (refused before they are read)
    for n in UNSUPPORTED:
        table[n] = (lambda n: lambda: typed(n, *([buf] * 9)))(n)
    return table


def test_the_matrix_calls_every_function_of_the_table(fmu):
    s = reach(fmu, I)
    assert set(calls(s)) == set(ALLOWED)
    assert all(not ALLOWED[n] for n in UNSUPPORTED)
    s.free()


@pytest.mark.parametrize("state", STATES)
def test_every_function_in_every_state(fmu, state):
    for name, allowed in ALLOWED.items():
        s = reach(fmu, state)
        n0 = len(s.messages)
        st = calls(s)[name]()
        new = " | ".join(m[2] for m in s.messages[n0:])
        refused = "not allowed in state" in new
        if state in allowed:
            assert not refused, f"{name} in {state}: refused ({new})"
        else:
            why = (refused and state in new) or (name in UNSUPPORTED and "not supported" in new)
            assert st == ERROR and why, f"{name} in {state}: status {st}, log {new!r}"
        if name != "fmi3FreeInstance":
            s.free()
