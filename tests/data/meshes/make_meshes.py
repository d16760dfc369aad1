"""Writes the Gmsh test meshes of tests/mesh_files.rs with Gmsh itself (pip install gmsh):

- iso_plate_4x4.msh: the Iso plate (1 x 1 m at z = 0) as 4 x 4 transfinite quads; physical
  groups "clamp" (the edge x = 0) and "plate" (the surface).
- cylinder_panel_8x8.msh: the quarter cylinder panel of the laminate scenes (R = 1 m, 90 deg,
  L = 1 m, axis along y through (0, y, 1)), 8 x 8 transfinite quads, normals towards the axis;
  physical groups "clamp" (the straight edge at x = 0) and "panel".
- plate_hole.msh: a 1 x 1 m plate with a central hole of radius 0.2 m, unstructured quads
  (recombined); physical groups "clamp" (x = 0), "hole" (the circle) and "plate".
(Gmsh saves only the elements of physical groups, so every surface has one.)
- plate_tri.msh: the plate as triangles (refused: not 4-node quadrilaterals).

    .venv/bin/python tests/data/meshes/make_meshes.py
"""
import math
import pathlib

import gmsh

HERE = pathlib.Path(__file__).parent


def start(name):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.model.add(name)


def finish(name):
    gmsh.model.mesh.generate(2)
    gmsh.write(str(HERE / name))
    gmsh.finalize()


def plate(n, quads=True, name="iso_plate_4x4.msh"):
    start(name)
    occ = gmsh.model.occ
    s = occ.addRectangle(0, 0, 0, 1, 1)
    occ.synchronize()
    curves = [c for _, c in gmsh.model.getBoundary([(2, s)], oriented=False)]
    for c in curves:
        gmsh.model.mesh.setTransfiniteCurve(c, n + 1)
    gmsh.model.mesh.setTransfiniteSurface(s)
    if quads:
        gmsh.model.mesh.setRecombine(2, s)
    left = [c for c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[0]) < 1e-9]
    gmsh.model.addPhysicalGroup(1, left, name="clamp")
    gmsh.model.addPhysicalGroup(2, [s], name="plate")
    finish(name)


def cylinder_panel(n, name="cylinder_panel_8x8.msh"):
    start(name)
    geo = gmsh.model.geo
    r = 1.0
    c0 = geo.addPoint(0, 0, r)
    a0 = geo.addPoint(0, 0, 0)
    b0 = geo.addPoint(r, 0, r)
    arc = geo.addCircleArc(a0, c0, b0)
    geo.mesh.setTransfiniteCurve(arc, n + 1)
    # the arc swept along +y: X_xi along the arc, X_eta along y, their cross product towards the axis
    out = geo.extrude([(1, arc)], 0, 1, 0, numElements=[n], recombine=True)
    geo.synchronize()
    surface = [t for d, t in out if d == 2][0]
    clamp = []
    for _, c in gmsh.model.getBoundary([(2, surface)], oriented=False):
        xs = gmsh.model.getValue(1, c, [0.5])
        if abs(xs[0]) < 1e-9 and abs(xs[2]) < 1e-9:
            clamp.append(c)
    gmsh.model.addPhysicalGroup(1, clamp, name="clamp")
    gmsh.model.addPhysicalGroup(2, [surface], name="panel")
    finish(name)


def plate_hole(name="plate_hole.msh"):
    start(name)
    occ = gmsh.model.occ
    sq = occ.addRectangle(0, 0, 0, 1, 1)
    hole = occ.addDisk(0.5, 0.5, 0, 0.2, 0.2)
    out, _ = occ.cut([(2, sq)], [(2, hole)])
    occ.synchronize()
    s = out[0][1]
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.08)
    gmsh.option.setNumber("Mesh.RecombineAll", 1)
    gmsh.option.setNumber("Mesh.Algorithm", 8)
    curves = [c for _, c in gmsh.model.getBoundary([(2, s)], oriented=False)]
    left = [c for c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[0]) < 1e-9]
    circle = [c for c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[0] - 0.5) < 1e-6
              and abs(gmsh.model.occ.getCenterOfMass(1, c)[1] - 0.5) < 1e-6]
    gmsh.model.addPhysicalGroup(1, left, name="clamp")
    gmsh.model.addPhysicalGroup(1, circle, name="hole")
    gmsh.model.addPhysicalGroup(2, [s], name="plate")
    finish(name)


if __name__ == "__main__":
    plate(4)
    plate(4, quads=False, name="plate_tri.msh")
    cylinder_panel(8)
    plate_hole()
    print("written:", sorted(p.name for p in HERE.glob("*.msh")))
