"""``ds.catenaria``: the accessor returns exactly what the analysis and figure functions return."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from matplotlib.axes import Axes

import catenaria as cat
from catenaria import analysis, figures
from catenaria.errors import CaseError

SAG = {
    "title": "accessor sag",
    "string": {"stiffness": 2.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}},
    "mesh": {"segments": 12},
    "damping": {"drag": 0.5, "internal": 0.1},
    "initial": {"shape": "parabola"},
    "run": {"t_end": 12.0, "output_interval": 0.1},
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("acc") / "sag.nc"
    cat.simulate(cat.load_case(SAG), path, progress=False)
    with cat.open_output(path) as ds:
        yield ds.load()


@pytest.fixture(scope="module")
def modes():
    return cat.modes(cat.load_case(SAG), count=3)


def test_registered_on_open_output(run):
    assert run.catenaria.kind == "run"
    assert run.catenaria.case.mesh.segments == 12


@pytest.mark.parametrize("static", ["discrete", "closed_form"])
def test_distance_to_static_equals_analysis(run, static):
    xr.testing.assert_identical(run.catenaria.distance_to_static(static), analysis.distance_to_static(run, static))


def test_relaxation_metrics_equals_analysis(run):
    xr.testing.assert_identical(run.catenaria.relaxation_metrics(), analysis.relaxation_metrics(run))
    xr.testing.assert_identical(run.catenaria.relaxation_metrics(tolerance=1e-4, static="closed_form"),
                                analysis.relaxation_metrics(run, tolerance=1e-4, static="closed_form"))


def test_energy_budget_and_sag_equal_analysis(run):
    xr.testing.assert_identical(run.catenaria.energy_budget(), analysis.energy_budget(run))
    xr.testing.assert_identical(run.catenaria.sag(), analysis.sag(run))


def test_modal_amplitudes_equal_analysis(run, modes):
    xr.testing.assert_identical(run.catenaria.modal_amplitudes(modes), analysis.modal_amplitudes(run, modes))
    xr.testing.assert_identical(run.catenaria.modal_amplitudes(modes, velocity=True),
                                analysis.modal_amplitudes(run, modes, velocity=True))


def test_static_limit_equals_analysis(run):
    a, b = run.catenaria.static_limit(), analysis.static_limit(run)
    np.testing.assert_array_equal(a.position, b.position)


def _lines(ax: Axes) -> list[np.ndarray]:
    return [np.column_stack(line.get_data()) for line in ax.get_lines()]


def test_plot_shapes_draws_what_the_figure_function_draws(run):
    ax = run.catenaria.plot.shapes(n=5)
    assert isinstance(ax, Axes)
    reference = figures.shape_snapshots(run, n=5).axes[0]
    got, want = _lines(ax), _lines(reference)
    assert len(got) == len(want) >= 2
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)
    # the first snapshot is the initial state, the dashed line the static limit
    np.testing.assert_array_equal(got[0], np.column_stack([run.x[0], run.z[0]]))
    np.testing.assert_array_equal(got[-1], run.catenaria.static_limit().position[:, [0, -1]])


def test_plot_fields_and_energy(run):
    axes = run.catenaria.plot.fields()
    assert len(axes) == 2 and all(isinstance(ax, Axes) for ax in axes)
    mesh = axes[1].collections[0].get_array()
    assert np.nanmax(mesh) == pytest.approx(float(run.tension.max()))  # the tension map holds the tensions
    axes = run.catenaria.plot.energy()
    assert len(axes) == 2
    kinetic = axes[0].get_lines()[0].get_ydata()
    np.testing.assert_array_equal(kinetic, run.kinetic.values)


def test_static_dataset(tmp_path):
    case = cat.load_case(SAG)
    path = tmp_path / "static.nc"
    from catenaria.output import write_static

    sol = cat.solve_static(case)
    write_static(sol, case, path)
    with cat.open_output(path) as ds:
        assert ds.catenaria.kind == "static"
        axes = ds.catenaria.plot.shapes()
        np.testing.assert_array_equal(axes[0].get_lines()[0].get_xydata(), sol.position[:, [0, -1]])
        xr.testing.assert_identical(ds.catenaria.sag(), analysis.sag(ds))
        with pytest.raises(CaseError, match="needs a run file"):
            ds.catenaria.energy_budget()


def test_import_registers_for_plain_xarray(tmp_path, run):
    path = tmp_path / "r.nc"
    run.to_netcdf(path)
    code = ("import xarray as xr, catenaria.accessor; "
            f"ds = xr.open_dataset({str(path)!r}); print(ds.catenaria.kind)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "run"
