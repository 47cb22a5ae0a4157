"""Runs started from a natural mode ring at the predicted frequency and decay at the predicted rate.

The prediction (catenaria.modes: the linearised chain's damped eigenvalue)
and the measurement (a damped-sinusoid fit of the run's modal coordinate,
analysis.modal_fit) are independent computations: an eigen-solve of the
Jacobian at rest against a nonlinear time integration by IDA. Small N,
small amplitude (linear regime), a few periods.
"""

from __future__ import annotations

import numpy as np
import pytest

import catenaria as cat
from catenaria import analysis

DAMPING = {"drag": 0.1, "internal": 0.01, "transverse": 0.02}


def _case(model: str, dim: int, initial: dict) -> cat.Case:
    return cat.load_case({
        "string": {"model": model, "stiffness": 1e3},
        "ends": {"a": {"kind": "fixed", "position": [0.0] * dim}, "b": {"kind": "free"}},
        "mesh": {"segments": 20}, "damping": DAMPING,
        "initial": {"shape": "static", **initial},
        "run": {"t_end": 12.0, "output_interval": 0.04, "rtol": 1e-9, "atol": 1e-12},
    })


@pytest.mark.slow
@pytest.mark.parametrize("model, dim, initial, number", [
    ("elastic", 2, {"mode": {"number": 2, "amplitude": 1e-4}}, 2),
    ("redistribution", 3, {"velocity_mode": {"number": 3, "amplitude": 1e-4}}, 3),
])
def test_run_from_a_mode_rings_and_decays_as_predicted(model, dim, initial, number):
    case = _case(model, dim, initial)
    modes = cat.modes(case, count=6)
    ds = cat.simulate(case, None, progress=False).dataset()
    fit = analysis.modal_fit(ds, modes, number)
    assert abs(float(fit.frequency_error.sel(mode=number))) < 5e-3
    assert abs(float(fit.decay_rate_error.sel(mode=number))) < 5e-3
    assert float(modes.decay_rate.sel(mode=number)) > 0.05  # damping is really there (drag alone gives 0.05)
    # only the started mode moves (linear regime): the others stay below 1e-3 of it
    q = np.abs(analysis.modal_amplitudes(ds, modes)).max("time")
    others = q.drop_sel(mode=number)
    assert float(others.max()) < 1e-3 * float(q.sel(mode=number))
    if model == "redistribution":
        assert float(np.abs(ds.length_error).max()) < 1e-9


@pytest.mark.slow
def test_report_shows_measured_against_predicted(tmp_path):
    from PIL import Image

    from catenaria.cli import main
    from catenaria.report import REPORT_FILES

    case = _case("elastic", 2, {"mode": {"number": 1, "amplitude": 1e-4}}).updated(
        {"mesh.segments": 10, "run.t_end": 8.0, "run.output_interval": 0.05})
    run = tmp_path / "run.nc"
    cat.simulate(case, run, progress=False)
    modes_path = tmp_path / "modes.nc"
    cat.write_modes(cat.modes(case, count=4), modes_path)
    out = tmp_path / "report"
    assert main(["report", str(run), "-o", str(out), "--modes", str(modes_path), "--no-animation"]) == 0
    text = (out / "summary.md").read_text()
    assert "## Modes" in text
    row = next(line for line in text.splitlines() if line.startswith("| 1 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert abs(float(cells[3])) < 5e-3 and abs(float(cells[6])) < 5e-3  # frequency and decay errors
    assert not any(line.startswith("| 2 |") for line in text.splitlines())  # mode 2 not excited
    with Image.open(out / REPORT_FILES["modes"]) as im:
        assert im.size == (1100, 450)
    # without --modes the report computes them: same table
    assert main(["report", str(run), "-o", str(out), "--no-animation", "--overwrite"]) == 0
    assert row in (out / "summary.md").read_text()
