"""Renders the figures of the VTK results (README, docs/scene.md) from the files the CLI
writes, offscreen with the `vtk` package (EGL or OSMesa; no display needed):

  docs/figures/results_iso_plate.png      the Iso plate at its largest tip deflection, von Mises
  docs/figures/results_ort_cylinder.png   the laminate cylinder (static) as a solid, ply stress s11
  docs/figures/results_iso_modes.png      the first four modes of the Iso plate (16x16)

  python scripts/results_figures.py [path/to/ancf-shell]   (default target/release/ancf-shell)
"""
import pathlib
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import vtk
from vtk.util.numpy_support import vtk_to_numpy

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


def run(cli, scene, work, *sets):
    args = [str(cli), "run", str(scene), "--quiet", "--results", str(work)]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, capture_output=True)


def steps(pvd):
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), pvd.parent / d.get("file")) for d in root.findall("./Collection/DataSet")]


def read(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def scalar(grid, name, component=None):
    """Selects a cell array (one component of it) as the active scalars; returns its range."""
    a = grid.GetCellData().GetArray(name)
    if component is not None:
        values = vtk_to_numpy(a)[:, component].copy()
        b = vtk.vtkDoubleArray()
        b.SetName(f"{name}_{component}")
        for v in values:
            b.InsertNextValue(v)
        grid.GetCellData().AddArray(b)
        name = b.GetName()
    grid.GetCellData().SetActiveScalars(name)
    return grid.GetCellData().GetArray(name).GetRange()


def actor(grid, rng, title=None, edges=True, opacity=1.0):
    m = vtk.vtkDataSetMapper()
    m.SetInputData(grid)
    m.SetScalarModeToUseCellData()
    m.SetScalarRange(rng)
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.667, 0.0)
    lut.Build()
    m.SetLookupTable(lut)
    a = vtk.vtkActor()
    a.SetMapper(m)
    a.GetProperty().SetEdgeVisibility(edges)
    a.GetProperty().SetEdgeColor(0.2, 0.2, 0.2)
    a.GetProperty().SetOpacity(opacity)
    bar = None
    if title:
        bar = vtk.vtkScalarBarActor()
        bar.SetLookupTable(lut)
        bar.SetTitle(title)
        bar.SetNumberOfLabels(5)
        bar.SetWidth(0.1)
        bar.GetTitleTextProperty().SetColor(0, 0, 0)
        bar.GetLabelTextProperty().SetColor(0, 0, 0)
    return a, bar


def outline(grid):
    m = vtk.vtkDataSetMapper()
    m.SetInputData(grid)
    m.ScalarVisibilityOff()
    a = vtk.vtkActor()
    a.SetMapper(m)
    a.GetProperty().SetRepresentationToWireframe()
    a.GetProperty().SetColor(0.5, 0.5, 0.5)
    return a


def text(s, x, y):
    t = vtk.vtkTextActor()
    t.SetInput(s)
    t.GetTextProperty().SetColor(0, 0, 0)
    t.GetTextProperty().SetFontSize(16)
    t.SetPosition(x, y)
    return t


def render(views, size, path, camera):
    """views: list of (viewport, actors, 2d actors, caption)."""
    w = vtk.vtkRenderWindow()
    w.SetOffScreenRendering(1)
    w.SetSize(*size)
    for vp, actors, overlays, caption in views:
        r = vtk.vtkRenderer()
        r.SetViewport(*vp)
        r.SetBackground(1, 1, 1)
        for a in actors:
            r.AddActor(a)
        for o in overlays:
            r.AddViewProp(o)
        if caption:
            r.AddViewProp(text(caption, 10, 10))
        camera(r.GetActiveCamera())
        r.ResetCamera()
        r.GetActiveCamera().Zoom(1.2)
        w.AddRenderer(r)
    w.Render()
    f = vtk.vtkWindowToImageFilter()
    f.SetInput(w)
    f.Update()
    p = vtk.vtkPNGWriter()
    p.SetFileName(str(path))
    p.SetInputConnection(f.GetOutputPort())
    p.Write()
    print("wrote", path)


def oblique(c):
    c.SetPosition(2.5, -2.0, 1.6)
    c.SetFocalPoint(0.5, 0.5, -0.3)
    c.SetViewUp(0, 0, 1)


def iso_plate(cli, work):
    run(cli, ROOT / "fmu" / "scenes" / "iso_plate.json", work, "results.every=20")
    series = steps(work / "iso_plate.pvd")
    # the state of the largest tip deflection
    t, f = max(series, key=lambda s: -vtk_to_numpy(read(s[1]).GetPoints().GetData())[24, 2])
    g = read(f)
    rng = scalar(g, "von_mises_ply0_top")
    a, bar = actor(g, rng, "von Mises, top (Pa)")
    ref = read(series[0][1])
    render([((0, 0, 1, 1), [a, outline(ref)], [bar], f"Iso plate, t = {t:g} s (of {len(series)} steps in iso_plate.pvd)")],
           (800, 560), FIG / "results_iso_plate.png", oblique)


def ort_cylinder(cli, work):
    scene = ROOT / "fmu" / "scenes" / "ort_cylinder_static.json"
    subprocess.run([str(cli), "run", str(scene), "--quiet", "--results", str(work),
                    "--set", "results.solid=true", "--set", "results.name=\"lam\""], check=True,
                   capture_output=True)
    t, f = steps(work / "lam_solid.pvd")[-1]
    g = read(f)
    rng = scalar(g, "stress_top", 0)
    a, bar = actor(g, rng, "ply s11, top face (Pa)")

    def cam(c):
        c.SetPosition(3.0, -1.5, 2.5)
        c.SetFocalPoint(0.5, 0.5, 0.3)
        c.SetViewUp(0, 0, 1)
    render([((0, 0, 1, 1), [a], [bar], "laminate cylinder (+-20 deg plies as hexahedra), static, fibre-frame s11")],
           (800, 560), FIG / "results_ort_cylinder.png", cam)


def iso_modes(cli, work):
    scene = ROOT / "examples" / "scenes" / "iso_plate_modal.json"
    out = subprocess.run([str(cli), "run", str(scene), "--results", str(work)], check=True, capture_output=True,
                         text=True).stdout
    print(out)
    modes = steps(work / "iso_plate_modal_modes.pvd")
    views = []
    for k, (_, f) in enumerate(modes[:4]):
        g = read(f)
        shape = vtk_to_numpy(g.GetPointData().GetArray("mode_shape"))
        scale = 0.3 / abs(shape).max()
        warp = vtk.vtkWarpVector()
        g.GetPointData().SetActiveVectors("mode_shape")
        warp.SetInputData(g)
        warp.SetScaleFactor(scale)
        warp.Update()
        w = warp.GetOutput()
        # colour by the out-of-plane shape (a point array), as cell data for the mapper
        p2c = vtk.vtkPointDataToCellData()
        p2c.SetInputData(w)
        p2c.Update()
        c = p2c.GetOutput()
        rng = scalar(c, "mode_shape", 2)
        a, _ = actor(c, rng, edges=False)
        freq = vtk_to_numpy(g.GetCellData().GetArray("frequency"))[0]
        vp = ((k % 2) / 2, (1 - k // 2) / 2, (k % 2 + 1) / 2, (2 - k // 2) / 2)
        views.append((vp, [a, outline(g)], [], f"mode {k + 1}: {freq:.3f} Hz"))
    render(views, (900, 720), FIG / "results_iso_modes.png", oblique)


def main():
    cli = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "target" / "release" / "ancf-shell"
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        iso_plate(cli, d / "iso")
        ort_cylinder(cli, d / "lam")
        iso_modes(cli, d / "modes")


if __name__ == "__main__":
    main()
