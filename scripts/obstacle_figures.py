"""Load-deflection curves of the bundled snapping scenes with the published points of Sze,
Liu & Lo (2004), "Popular benchmark problems for geometric nonlinear analysis of shells",
FEAD 40:1551-1569 (problems 3.8 and 3.5), written to docs/figures/.

Usage: .venv/bin/python scripts/obstacle_figures.py [path/to/ancf-shell]
(default ./target/release/ancf-shell; runs the scenes with `run --out`).
"""
import csv
import pathlib
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
CLI = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "target" / "release" / "ancf-shell")

ROOF = {  # (P/Pmax, -W_C)
    "snapping_roof": [(0.0877, 0.693), (0.3473, 3.087), (0.5647, 5.802), (0.7246, 9.339), (0.7421, 11.293),
                      (0.6649, 13.583), (0.5055, 15.217), (0.3245, 16.590), (0.1940, 18.299), (0.1729, 19.852),
                      (0.2950, 22.875), (0.5826, 25.940), (0.8549, 27.964), (1.0835, 29.374)],
    "snapping_roof_thin": [(0.0517, 1.846), (0.1583, 8.257), (0.1953, 12.892), (0.1806, 15.050), (0.0923, 16.602),
                           (0.0083, 17.008), (-0.0622, 15.780), (-0.1142, 14.451), (-0.1288, 15.778),
                           (-0.1055, 19.817), (-0.0006, 24.824), (0.3559, 31.720), (1.0313, 38.450)],
    # [0/90/0], 0 along the straight edges: the limit point, the minimum and the end
    "snapping_roof_laminate": [(0.3618, 9.884), (-0.0504, 19.024), (1.0192, 33.748)],
}
PULLOUT = [(0.05, 1.260, 1.471, 1.493), (0.10, 1.707, 2.217, 2.293), (0.20, 2.079, 2.904, 3.106),
           (0.30, 2.257, 3.227, 3.452), (0.40, 2.376, 3.443, 3.632), (0.50, 2.473, 3.653, 3.718),
           (0.525, 2.543, 4.061, 3.580), (0.60, 2.618, 4.274, 3.452), (0.80, 2.710, 4.455, 3.332),
           (1.00, 2.768, 4.551, 3.269)]


def run(scene):
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "out.csv"
        subprocess.run([CLI, "run", str(ROOT / "fmu" / "scenes" / f"{scene}.json"), "--out", str(out)],
                       check=True, stdout=subprocess.DEVNULL)
        with open(out) as f:
            rows = list(csv.DictReader(f))
    return rows


def roof(scene, title):
    rows = run(scene)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot([float(r["centre.w"]) for r in rows], [float(r["load_factor"]) for r in rows], "o-", ms=3,
            label="ancf-shell, arc length (quarter model 16 x 16)")
    ax.plot([p[1] for p in ROOF[scene]], [p[0] for p in ROOF[scene]], "ks", mfc="none", label="Sze et al. 2004")
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.set_xlabel("deflection under the load -W_C")
    ax.set_ylabel("P / Pmax (Pmax = 3000)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / f"{scene}.png", dpi=120)


def pullout():
    rows = run("pullout_cylinder")
    lf = [float(r["load_factor"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for k, (col, label) in enumerate([("A.uz", "W_A"), ("B.ux", "-U_B"), ("C.ux", "-U_C")]):
        line, = ax.plot([-float(r[col]) for r in rows], lf, "o-", ms=3, label=f"{label}, ancf-shell (1/8 model 24 x 24)")
        ax.plot([p[k + 1] for p in PULLOUT], [p[0] for p in PULLOUT], "s", mfc="none", color=line.get_color(),
                label=f"{label}, Sze et al. 2004")
    ax.set_xlabel("displacement")
    ax.set_ylabel("P / Pmax (Pmax = 40000)")
    ax.set_title("Pull-out of an open-ended cylinder (Sze 3.5)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "figures" / "pullout_cylinder.png", dpi=120)


roof("snapping_roof", "Hinged cylindrical roof, h = 12.7 (Sze 3.8)")
roof("snapping_roof_thin", "Hinged cylindrical roof, h = 6.35 (Sze 3.8): snap-back")
roof("snapping_roof_laminate", "Hinged roof, laminated [0/90/0], h = 12.7 (Sze 3.8)")
pullout()
