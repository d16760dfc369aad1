"""Scaling plot from `ancf-shell bench scaling` output (read from stdin or a file).

Usage: ./target/release/ancf-shell bench scaling | .venv/bin/python scripts/scaling_figure.py
"""
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

text = open(sys.argv[1]).read() if len(sys.argv) > 1 else sys.stdin.read()
rows = []
for line in text.splitlines():
    m = re.match(r"\|\s*(\d+)x\d+\s*\|\s*(\d+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)", line)
    if m:
        rows.append(tuple(float(v) for v in m.groups()))
n = [r[1] for r in rows]
fig, ax = plt.subplots(figsize=(6, 4.2))
for col, label in [(2, "elements + assembly"), (3, "numeric Cholesky"), (4, "solve"), (5, "Newton iteration total")]:
    ax.loglog(n, [r[col] for r in rows], "o-", label=label)
ax.loglog(n, [rows[0][5] * (x / n[0]) for x in n], "k:", label="linear growth")
ax.set_xlabel("unknowns")
ax.set_ylabel("time per Newton iteration (s)")
ax.set_title("Clamped square plate 8x8 to 128x128, one thread")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig("docs/figures/scaling.png", dpi=120)
print("wrote docs/figures/scaling.png from", len(rows), "rows")
