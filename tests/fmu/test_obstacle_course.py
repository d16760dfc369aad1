"""The obstacle-course scenes (symmetry planes, linear statics, arc length) from their FMUs:
the outputs of a static FMU equal the last row of `ancf-shell run` to the last bit."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import cli_run

SCENES = ["pinched_cylinder", "twisted_beam", "raasch_hook", "snapping_roof", "snapping_roof_thin",
          "snapping_roof_laminate", "pullout_cylinder"]


@pytest.mark.parametrize("name", SCENES)
def test_static_fmu_equals_cli(fmu, tmp_path, name):
    names, t, v = cli_run(name, tmp_path)
    r = simulate_fmu(fmu(name), stop_time=1.0, output_interval=0.5)
    for k, n in enumerate(names):
        assert np.all(r[n] == v[-1, k]), (n, r[n], v[-1, k])
    print(f"{name}: {dict(zip(names, v[-1]))}")
