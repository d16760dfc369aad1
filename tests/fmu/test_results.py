"""VTK results read back by an independent reader (the `vtk` package): the .pvd lists every
written step with its time, point coordinates are reference + displacement, the cell data
holds the library's own ply strains and stresses (the scene's ply outputs in the CSV), the
solid view has one hexahedron per element and ply, and the modal run writes one mode shape per
mode."""
import json
import pathlib
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import ROOT, cli_path

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402


def read_vtu(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def arr(grid, where, name):
    data = grid.GetPointData() if where == "point" else grid.GetCellData()
    a = data.GetArray(name)
    assert a is not None, f"{where} array {name} missing"
    return vtk_to_numpy(a)


def run(scene, tmp_path, *extra):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    out = tmp_path / "out.csv"
    subprocess.run([str(cli_path()), "run", str(path), "--out", str(out), "--quiet", *extra],
                   check=True, capture_output=True, cwd=tmp_path)
    rows = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    names = out.read_text().splitlines()[0].split(",")
    return names, rows


def iso_plate(results, t_end=0.05):
    s = json.loads((ROOT / "fmu" / "scenes" / "iso_plate.json").read_text())
    s["analysis"]["dynamic"]["t_end"] = t_end
    s["results"] = results
    s["outputs"] += [
        {"name": "s11", "quantity": "ply_stress", "elements": [1], "ply": 0, "face": "top", "component": "11"},
        {"name": "e12", "quantity": "ply_strain", "elements": [1], "ply": 0, "face": "bottom", "component": "12"},
        {"name": "vm", "quantity": "von_mises", "elements": [0], "ply": 0, "face": "top"},
        {"name": "vm_max", "quantity": "von_mises", "elements": list(range(16)), "ply": 0, "face": "top"},
    ]
    return s


def test_pvd_steps_coordinates_and_ply_values(tmp_path):
    every = 10
    names, rows = run(iso_plate({"directory": "res", "every": every}), tmp_path)
    pvd = ET.parse(tmp_path / "res" / "iso_plate.pvd").getroot()
    sets = pvd.findall("./Collection/DataSet")
    # the initial state and every 10th of the 50 rows
    assert len(sets) == 1 + len(rows) // every
    times = [float(d.get("timestep")) for d in sets]
    assert times[0] == 0.0
    np.testing.assert_allclose(times[1:], rows[every - 1::every, 0], rtol=0, atol=1e-12)
    # reference grid of the 4x4 plate: node (i, j) at (i/4, j/4, 0), index 5 j + i
    ref = np.array([[i / 4, j / 4, 0.0] for j in range(5) for i in range(5)])
    col = {n: k for k, n in enumerate(names)}
    for d, row in zip(sets[1:], rows[every - 1::every]):
        g = read_vtu(tmp_path / "res" / d.get("file"))
        assert g.GetNumberOfPoints() == 25 and g.GetNumberOfCells() == 16
        assert g.GetCellType(0) == vtk.VTK_QUAD
        pts = vtk_to_numpy(g.GetPoints().GetData())
        np.testing.assert_allclose(pts - arr(g, "point", "displacement"), ref, atol=1e-12)
        # the tip node (1, 1) is the CSV's tip position
        np.testing.assert_allclose(pts[24], row[[col["tip.x"], col["tip.y"], col["tip.z"]]], rtol=1e-8)
        # the library's ply outputs are the cell data
        s = arr(g, "cell", "stress_ply0_top")
        e = arr(g, "cell", "strain_ply0_bottom")
        vm = arr(g, "cell", "von_mises_ply0_top")
        np.testing.assert_allclose(s[1, 0], row[col["s11"]], rtol=1e-8)
        np.testing.assert_allclose(e[1, 2], row[col["e12"]], rtol=1e-8)
        np.testing.assert_allclose(vm[0], row[col["vm"]], rtol=1e-8)
        np.testing.assert_allclose(vm.max(), row[col["vm_max"]], rtol=1e-8)
        assert np.abs(s).max() > 1e3, "a loaded plate is stressed"
        # the clamp's reactions balance: nonzero on the clamped nodes (x = 0) only
        r = arr(g, "point", "reaction_force")
        assert np.all(r[ref[:, 0] > 0.1] == 0.0) and np.abs(r).max() > 0


def test_fields_interval_and_solid(tmp_path):
    res = {"directory": str(tmp_path / "abs"), "name": "lam", "interval": 0.02,
           "fields": ["displacement", "stress"], "solid": True}
    run(iso_plate(res), tmp_path)
    sets = ET.parse(tmp_path / "abs" / "lam.pvd").getroot().findall("./Collection/DataSet")
    times = [float(d.get("timestep")) for d in sets]
    np.testing.assert_allclose(times, [0.0, 0.02, 0.04], atol=1e-12)
    g = read_vtu(tmp_path / "abs" / sets[-1].get("file"))
    pd, cd = g.GetPointData(), g.GetCellData()
    assert [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())] == ["displacement"]
    assert [cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())] == ["stress_ply0_bottom", "stress_ply0_top"]
    solid = ET.parse(tmp_path / "abs" / "lam_solid.pvd").getroot().findall("./Collection/DataSet")
    assert len(solid) == 3
    h = read_vtu(tmp_path / "abs" / solid[-1].get("file"))
    assert h.GetNumberOfCells() == 16 and h.GetCellType(0) == vtk.VTK_HEXAHEDRON
    assert h.GetNumberOfPoints() == 2 * 25
    # the solid's faces are the mid-surface offset by -+h/2 along D: thickness 0.01 m
    p = vtk_to_numpy(h.GetPoints().GetData())
    thick = np.linalg.norm(p[25:] - p[:25], axis=1)
    np.testing.assert_allclose(thick, 0.01, rtol=1e-3)
    np.testing.assert_allclose(arr(h, "cell", "stress_top"), arr(g, "cell", "stress_ply0_top"), rtol=1e-12)


def test_results_option_overrides_the_directory(tmp_path):
    run(iso_plate({"directory": "unused"}, t_end=0.003), tmp_path, "--results", "here")
    assert (tmp_path / "here" / "iso_plate.pvd").is_file()
    assert not (tmp_path / "unused").exists()


def test_modal_mode_shapes(tmp_path):
    scene = json.loads((ROOT / "examples" / "scenes" / "iso_plate_modal.json").read_text())
    scene["mesh"]["plate"].update(nx=4, ny=4)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(scene))
    out = subprocess.run([str(cli_path()), "run", str(path), "--out", str(tmp_path / "modes.csv")],
                         check=True, capture_output=True, text=True, cwd=tmp_path).stdout
    assert "frequency Hz" in out
    modes = np.loadtxt(tmp_path / "modes.csv", delimiter=",", skiprows=1)
    assert modes.shape == (6, 7)
    sets = ET.parse(tmp_path / "results" / "iso_plate_modal_modes.pvd").getroot().findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == [1, 2, 3, 4, 5, 6]
    g = read_vtu(tmp_path / "results" / sets[0].get("file"))
    shape = arr(g, "point", "mode_shape")
    np.testing.assert_allclose(arr(g, "cell", "frequency"), modes[0, 1], rtol=1e-8)
    # the first mode bends the plate: out of plane, zero at the clamp, largest at the free edge
    assert np.abs(shape[:, 2]).max() > 10 * np.abs(shape[:, :2]).max()
    x = vtk_to_numpy(g.GetPoints().GetData())[:, 0]
    assert np.all(shape[x == 0.0] == 0.0)
    assert np.argmax(np.abs(shape[:, 2])) in np.where(x == 1.0)[0]


def package(scene, tmp_path, name):
    """The FMU of `scene` (a dict), written as tmp_path/name.fmu."""
    import os
    src = tmp_path / f"{name}.json"
    src.write_text(json.dumps(scene))
    fmu = tmp_path / f"{name}.fmu"
    args = [str(cli_path()), "package", str(src), "--out", str(fmu)]
    if os.environ.get("ANCF_SHELL_LIB"):
        args += ["--lib", os.environ["ANCF_SHELL_LIB"]]
    subprocess.run(args, check=True, capture_output=True)
    return fmu


def test_fmu_writes_the_scenes_results(tmp_path):
    """An FMU built from a scene with a results block writes the collection relative to the
    master's working directory while fmpy steps it."""
    import os
    from fmpy import simulate_fmu
    fmu = package(iso_plate({"directory": "fmu_results", "every": 5}, t_end=0.05), tmp_path, "iso_results")
    work = tmp_path / "master"
    work.mkdir()
    cwd = os.getcwd()
    os.chdir(work)
    try:
        res = simulate_fmu(str(fmu), stop_time=0.05, output_interval=0.001)
    finally:
        os.chdir(cwd)
    sets = ET.parse(work / "fmu_results" / "iso_plate.pvd").getroot().findall("./Collection/DataSet")
    times = [float(d.get("timestep")) for d in sets]
    np.testing.assert_allclose(times, [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05], atol=1e-9)
    g = read_vtu(work / "fmu_results" / sets[-1].get("file"))
    np.testing.assert_allclose(vtk_to_numpy(g.GetPoints().GetData())[24],
                               [res["tip.x"][-1], res["tip.y"][-1], res["tip.z"][-1]], rtol=1e-8)


def test_fmu_step_goes_on_when_results_cannot_be_written(tmp_path):
    import os
    from fmpy import simulate_fmu
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    fmu = package(iso_plate({"directory": str(blocker / "sub")}, t_end=0.01), tmp_path, "iso_bad")
    messages = []
    res = simulate_fmu(str(fmu), stop_time=0.01, output_interval=0.001,
                       logger=lambda *a: messages.append(a[-1].decode() if isinstance(a[-1], bytes) else str(a[-1])))
    assert abs(res["time"][-1] - 0.01) < 1e-12
    assert any("no results are written" in m for m in messages), messages


def test_quasi_static_fmu_writes_each_equilibrium(tmp_path):
    """A static scene's FMU writes its first equilibrium at the start time and each new one
    (after an input changed) at the end of that step; a step without a change writes nothing."""
    import os
    from conftest import Slave
    scene = json.loads((ROOT / "tests" / "fmu" / "scenes" / "static_tip_input.json").read_text())
    scene["results"] = {"directory": "qs_results"}
    fmu = package(scene, tmp_path, "static_results")
    work = tmp_path / "master"
    work.mkdir()
    cwd = os.getcwd()
    os.chdir(work)
    try:
        s = Slave(str(fmu), name="qs")
        s.init()
        tips = [s.get("tip.z")[0]]
        for k, fz in enumerate([-20.0, -20.0, 10.0]):
            s.set(Fz=fz)
            s.step(0.5, k)
            tips.append(s.get("tip.z")[0])
        s.free()
    finally:
        os.chdir(cwd)
    sets = ET.parse(work / "qs_results" / "static_tip_input.pvd").getroot().findall("./Collection/DataSet")
    times = [float(d.get("timestep")) for d in sets]
    assert times == [0.0, 0.5, 1.5]  # no change in the step to 1.0: nothing new
    for d, z in zip(sets, [tips[0], tips[1], tips[3]]):
        g = read_vtu(work / "qs_results" / d.get("file"))
        pz = vtk_to_numpy(g.GetPoints().GetData())[:, 2]
        assert np.min(np.abs(pz - z)) < 1e-12
