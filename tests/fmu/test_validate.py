"""Static checks of every packaged FMU: fmpy's validator, fmu-manipulation-toolbox's checker,
the archive layout, and agreement of the XML with the library's own variable table."""
import shutil
import subprocess
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import BUNDLED, TEST_SCENES

ALL = [s.stem for s in BUNDLED + TEST_SCENES]


@pytest.mark.parametrize("name", ALL)
def test_fmpy_validate(fmu, name):
    problems = validate_fmu(fmu(name))
    assert problems == [], problems


@pytest.mark.parametrize("name", [s.stem for s in BUNDLED])
def test_fmutool_check(fmu, name):
    tool = shutil.which("fmutool")
    if tool is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    r = subprocess.run([tool, "-input", fmu(name), "-check"], capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


@pytest.mark.parametrize("name", ALL)
def test_archive_layout(fmu, name):
    md = read_model_description(fmu(name))
    mid = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu(name)) as z:
        names = z.namelist()
        for i in z.infolist():
            assert i.compress_type in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)
            assert not i.filename.startswith(("/", "./")) and "\\" not in i.filename
            assert (i.external_attr >> 16) & 0o170000 != 0o120000, "no symlinks"
        assert z.testzip() is None
    for must in ["modelDescription.xml", f"binaries/linux64/{mid}.so", "documentation/index.html",
                 "documentation/licenses/ancf-shell.txt", f"resources/{name}.json"]:
        assert must in names, must


@pytest.mark.parametrize("name", ALL)
def test_description_contents(fmu, name):
    md = read_model_description(fmu(name))
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canNotUseMemoryManagementFunctions
    vs = md.modelVariables
    assert vs[0].name == "time" and vs[0].causality == "independent" and vs[0].valueReference == 0
    assert sorted(v.valueReference for v in vs) == list(range(len(vs)))
    assert float(md.defaultExperiment.stepSize) > 0
    cats = {c for c in md.logCategories} if hasattr(md, "logCategories") else set()
    for v in vs:
        if v.type == "Real" and v.causality in ("parameter", "input", "output") and v.unit:
            assert v.unit in {u.name for u in md.unitDefinitions}
    outs = [v for v in vs if v.causality == "output"]
    assert len(outs) >= 1 and all(v.initial == "calculated" for v in outs)


def test_guid_is_content_derived(fmu, fmu_dir, tmp_path):
    """Same scene -> same GUID; changed scene -> different GUID."""
    import json
    from conftest import cli_path, scene_path
    a = read_model_description(fmu("iso_plate")).guid
    s = json.loads(scene_path("iso_plate").read_text())
    (tmp_path / "iso_plate.json").write_text(json.dumps(s))
    subprocess.run([str(cli_path()), "package", str(tmp_path / "iso_plate.json"), "--out", str(tmp_path / "a.fmu")],
                   check=True, capture_output=True)
    assert read_model_description(str(tmp_path / "a.fmu")).guid == a
    s["structural_damping"] = 0.09
    (tmp_path / "iso_plate.json").write_text(json.dumps(s))
    subprocess.run([str(cli_path()), "package", str(tmp_path / "iso_plate.json"), "--out", str(tmp_path / "b.fmu")],
                   check=True, capture_output=True)
    assert read_model_description(str(tmp_path / "b.fmu")).guid != a
