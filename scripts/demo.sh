#!/usr/bin/env bash
# The main job on the bundled default scene: build, simulate the report's isotropic plate
# (4 s, 4000 steps of Chrono-compatible HHT) and print the tip history next to Chrono's golden
# data. With the FMU part present it packages the scene as an FMU and simulates that FMU
# through fmpy (venv in .venv); otherwise it runs the same scene through the CLI.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then . "$HOME/.cargo/env"; fi
scene=fmu/scenes/iso_plate.json
golden=tests/data/chrono/UT_ANCFShellIso.txt
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cargo build --release --quiet
if [ -f tests/fmu/demo.py ]; then
  [ -x .venv/bin/python ] || { python3 -m venv .venv && .venv/bin/pip install -q fmpy; }
  ./target/release/ancf-shell package "$scene" --out "$out/iso_plate.fmu"
  .venv/bin/python tests/fmu/demo.py "$out/iso_plate.fmu" "$golden" "$out/result.csv"
else
  ./target/release/ancf-shell run "$scene" --out "$out/result.csv"
fi
python3 - "$out/result.csv" "$golden" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
gold = {round(float(l.split()[0]), 6): float(l.split()[1]) for l in open(sys.argv[2]) if l.strip()}
print(f"{'t (s)':>8} {'tip z (m)':>12} {'Chrono golden':>14} {'difference':>11}")
worst = 0.0
for r in rows:
    t = round(float(r['time']), 6)
    if t in gold:
        worst = max(worst, abs(float(r['tip.z']) - gold[t]))
    if t in (0.001, 0.01, 0.1, 0.356, 0.5, 1.0, 2.0, 3.0, 4.0) and t in gold:
        z = float(r['tip.z'])
        print(f"{t:8.3f} {z:12.6f} {gold[t]:14.6f} {z - gold[t]:+11.2e}")
print(f"max |difference| over the {len(rows)} steps: {worst:.2e} m")
PY
