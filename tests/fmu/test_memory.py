"""A model too large for the machine: the FMU refuses it at fmi2Instantiate with the memory
estimate logged, and the master's process goes on to simulate another FMU. The master runs in a
subprocess under an address-space limit (RLIMIT_AS, as `ulimit -v`), so an abort would show as
its death, not take the test process with it. The `memory_limit` parameter refuses a model at
fmi2ExitInitializationMode."""
import json
import subprocess
import sys
import textwrap

import pytest
from fmpy.fmi1 import FMICallException

from conftest import ROOT, Slave, cli_path

# the child: instantiate the huge FMU (refused), then simulate a small one in the same process
CHILD = textwrap.dedent("""
    import resource, sys
    limit = int(sys.argv[3])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    from fmpy import calloc, extract, free, read_model_description, simulate_fmu
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    huge, small, unzipdir = sys.argv[1], sys.argv[2], sys.argv[4]
    messages = []
    def logger(env, inst, status, category, message):
        messages.append(message.decode().replace("%%", "%"))
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    md = read_model_description(huge)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(huge, unzipdir=unzipdir),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="huge")
    try:
        s.instantiate(callbacks=cb)
        print("INSTANTIATED")
    except Exception as e:
        print("REFUSED", e)
    s.freeLibrary()
    for m in messages:
        print("LOG", m)
    r = simulate_fmu(small)
    print("TIP", r["tip.z"][-1])
""")


def test_huge_model_is_refused_and_the_master_goes_on(tmp_path, fmu):
    scene = json.loads((ROOT / "fmu" / "scenes" / "iso_plate_static.json").read_text())
    scene["name"] = "iso_plate_huge"
    scene["mesh"]["plate"].update(nx=4096, ny=4096)
    (tmp_path / "huge.json").write_text(json.dumps(scene))
    huge = tmp_path / "huge.fmu"
    p = subprocess.run([str(cli_path()), "package", str(tmp_path / "huge.json"), "--out", str(huge)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "needs an estimated" in p.stderr  # the packager's note: not built on this machine
    child = subprocess.run([sys.executable, "-c", CHILD, str(huge), fmu("iso_plate_static"), str(4 << 30),
                            str(tmp_path / "unzipped")],
                           capture_output=True, text=True, timeout=300)
    print(child.stdout, child.stderr)
    assert child.returncode == 0, f"the master process died: {child.returncode} {child.stderr}"
    out = child.stdout.splitlines()
    assert any(l.startswith("REFUSED") for l in out), child.stdout
    logs = [l for l in out if l.startswith("LOG")]
    assert any("the model needs an estimated" in l and "GiB" in l for l in logs), logs
    tip = [float(l.split()[1]) for l in out if l.startswith("TIP")]
    assert tip and abs(tip[0] - (-0.643938)) < 1e-5, out


def test_memory_limit_parameter_refuses_at_exit_initialization(fmu):
    s = Slave(fmu("iso_plate_static"))
    s.set(memory_limit=0.01)
    with pytest.raises(FMICallException):
        s.init()
    assert any("needs an estimated" in m[2] and "memory_limit of 10.2 KiB" in m[2] for m in s.messages), s.messages
    s.free()
    s = Slave(fmu("iso_plate_static"))
    s.init()  # the start value 0: the memory available to the process
    assert abs(s.get("tip.z")[0] - (-0.643938)) < 1e-5
    s.free()
