#!/usr/bin/env python3
"""Writes the Raasch hook scene (Knight 1997, "The Raasch challenge for shell elements", AIAA J.
35(2)): a strip of two circular arcs that curve opposite ways, in the x-y plane, 20 wide along z,
clamped at one end, a unit in-plane shear force along the width at the other.

  arc 1: radius 14, 60 degrees, centre (0, 30), from the clamp at (0, 16) (the point straight
         below the centre) counter-clockwise to the joint (14 sin 60, 30 - 14 cos 60) = (12.124, 23)
  arc 2: radius 46, 150 degrees, centre (0, 30) + (14 + 46) (sin 60, -cos 60) = (51.962, 0), from
         the joint clockwise to the free end (51.962 + 46, 0) = (97.962, 0)

The centres lie on either side of the joint on its normal, so the arcs join tangentially (the
tangent there is (cos 60, sin 60) on both) and curve opposite ways.

Nodes are numbered along the strip first (i = 0 at the clamp to n1 + n2 at the free end), then
across the width (j = 0 at z = 0 to nw at z = 20): node i + j (n1 + n2 + 1). Elements run
counter-clockwise about the gradient (the unit normal t x e_z, t the tangent along the strip).
The load is shared consistently by the free-end nodes (1/(2 nw) at the two corners, 1/nw
between); the output node is the free end's mid-width node (nw even).

  scripts/raasch_hook_mesh.py [--n1 6] [--n2 48] [--nw 16] [--out fmu/scenes/raasch_hook.json]

The defaults give the bundled scene: elements about 2.4 and 2.5 long on the two arcs, 1.25 wide
(the tip deflection converges with the elements across the width: tests/obstacle_linear.rs).
"""
import argparse
import json
import math

R1, A1, C1 = 14.0, math.radians(60.0), (0.0, 30.0)
R2, A2 = 46.0, math.radians(150.0)
C2 = (C1[0] + (R1 + R2) * math.sin(A1), C1[1] - (R1 + R2) * math.cos(A1))
WIDTH, THICKNESS, E, NU = 20.0, 2.0, 3300.0, 0.35


def midline(n1, n2):
    """Points and unit tangents along the strip's edge z = 0, clamp first."""
    pts = []
    for k in range(n1 + 1):
        phi = A1 * k / n1  # arc 1: counter-clockwise from the bottom of its circle
        pts.append(((C1[0] + R1 * math.sin(phi), C1[1] - R1 * math.cos(phi)), (math.cos(phi), math.sin(phi))))
    for k in range(1, n2 + 1):
        psi = 0.5 * math.pi + A1 - A2 * k / n2  # arc 2: clockwise, the radius from C2 at 150 deg to 0
        pts.append(((C2[0] + R2 * math.cos(psi), C2[1] + R2 * math.sin(psi)), (math.sin(psi), -math.cos(psi))))
    return pts


def scene(n1, n2, nw):
    if nw % 2:
        raise SystemExit("--nw must be even (the output node is on the mid-width line)")
    line = midline(n1, n2)
    n = len(line)
    nodes = []
    for j in range(nw + 1):
        z = WIDTH * j / nw
        for (x, y), (tx, ty) in line:
            # normal t x e_z = (ty, -tx, 0)
            nodes.append({"position": [round(x, 12), round(y, 12), round(z, 12)],
                          "gradient": [round(ty, 15), round(-tx, 15), 0.0]})
    elements = [[i + j * n, i + 1 + j * n, i + 1 + (j + 1) * n, i + (j + 1) * n]
                for j in range(nw) for i in range(n - 1)]
    tip = [n - 1 + j * n for j in range(nw + 1)]
    return {
        "name": "raasch_hook",
        "description": (
            "Raasch hook (Knight 1997, AIAA J. 35(2):375-381; the linear obstacle course): a strip of two "
            "circular arcs curving opposite ways, radius 14 over 60 degrees from the clamp and radius 46 over "
            "150 degrees to the free end, joined tangentially, width 20, thickness 2, E = 3300, nu = 0.35, a "
            "unit in-plane shear force along the width at the free end; reference tip deflection along the "
            f"load 5.02. Mesh {n1} + {n2} elements along the arcs x {nw} across the width (scripts/"
            "raasch_hook_mesh.py), the load shared consistently by the free-end nodes; linear statics."),
        "mesh": {"explicit": {"nodes": nodes, "elements": elements}},
        "materials": {"hook": {"isotropic": {"E": E, "nu": NU, "rho": 1.0}}},
        "layers": [{"material": "hook", "thickness": THICKNESS}],
        "node_sets": {
            "clamp": {"indices": [j * n for j in range(nw + 1)]},
            "tip_ends": {"indices": [tip[0], tip[-1]]},
            "tip_inner": {"indices": tip[1:-1]},
            "tip": {"indices": [tip[nw // 2]]},
        },
        "constraints": [{"fix": {"name": "clamp", "set": "clamp"}}],
        "loads": [
            {"nodal_force": {"set": "tip_ends", "force": [0.0, 0.0, 0.5 / nw]}},
            {"nodal_force": {"set": "tip_inner", "force": [0.0, 0.0, 1.0 / nw]}},
        ],
        "outputs": [
            {"name": "tip.ux", "quantity": "displacement", "set": "tip", "component": "x"},
            {"name": "tip.uy", "quantity": "displacement", "set": "tip", "component": "y"},
            {"name": "tip.uz", "quantity": "displacement", "set": "tip", "component": "z"},
            {"name": "clamp.fz", "quantity": "reaction_force", "constraint": "clamp", "component": "z"},
        ],
        "analysis": {"static": {"geometry": "linear"}},
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n1", type=int, default=6, help="elements along arc 1 (radius 14, 60 degrees)")
    p.add_argument("--n2", type=int, default=48, help="elements along arc 2 (radius 46, 150 degrees)")
    p.add_argument("--nw", type=int, default=16, help="elements across the width (even)")
    p.add_argument("--out", default="fmu/scenes/raasch_hook.json", help="scene file ('-': standard output)")
    a = p.parse_args()
    text = json.dumps(scene(a.n1, a.n2, a.nw), indent=1) + "\n"
    if a.out == "-":
        print(text, end="")
    else:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
