"""Energy, frequency, release and 3-D checks of the dynamic elastic string."""

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.integrate import simulate

BOTH_FIXED = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}}
NO_DAMPING = {"drag": 0.0, "internal": 0.0, "transverse": 0.0}


def _run(tmp_path, data, name="run.nc"):
    case = load_case(data)
    result = simulate(case, tmp_path / name, progress=False)
    return case, result, xr.open_dataset(result.path)


def _total(ds):
    return ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work


def _energy_scale(ds):
    return float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))


@pytest.mark.slow
def test_undamped_energy_is_conserved_over_ten_periods(tmp_path):
    # antisymmetric swing of a catenary; its period is measured from the series
    # itself, so "ten periods" is checked, not assumed
    case, result, ds = _run(tmp_path, {
        "string": {"stiffness": 5.0}, "gravity": {"g": 4.0}, "ends": BOTH_FIXED, "mesh": {"segments": 10},
        "damping": NO_DAMPING,
        "initial": {"shape": "static", "perturbation": {"amplitude": [0.0, 0.05], "mode": 1}},
        "run": {"t_end": 10.0, "output_interval": 0.05, "rtol": 1e-8, "atol": 1e-12},
    })
    mid = ds.z.isel(s=3).values - ds.z.isel(s=3).values.mean()
    crossings = np.count_nonzero(np.diff(np.sign(mid)) != 0)
    assert crossings >= 20  # at least ten periods of the dominant mode
    E = _total(ds)
    assert float(ds.dissipated.max()) == 0.0 and float(np.abs(ds.work).max()) == 0.0
    assert float(np.abs(E - E[0]).max()) / _energy_scale(ds) < 1e-6


@pytest.mark.slow
def test_damped_energy_balance_with_work_and_ramps(tmp_path):
    """kinetic + elastic + gravitational + dissipated - work is constant, with all agents active."""
    case, result, ds = _run(tmp_path, {
        "string": {"stiffness": 3.0}, "mesh": {"segments": 20},
        "gravity": {"g": 1.0, "ramp_time": 2.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0],
                       "motion": {"type": "sine", "amplitude": [0.05, 0.02], "frequency": 0.5}},
                 "b": {"kind": "force", "force": {"type": "ramp", "start": [0.0, 0.0], "end": [0.3, 0.2], "t1": 3.0}}},
        "initial": {"shape": "straight", "direction": [1.0, -1.0]},
        "run": {"t_end": 8.0, "output_interval": 0.1, "rtol": 1e-9, "atol": 1e-12},
    })
    E = _total(ds)
    assert float(ds.dissipated[-1]) > 0.01 and abs(float(ds.work[-1])) > 0.01  # the terms are not trivial
    assert float(np.abs(E - E[0]).max()) / _energy_scale(ds) < 1e-6


def _zero_crossing_frequency(t, x):
    x = x - x.mean()
    idx = np.nonzero(np.diff(np.sign(x)) != 0)[0]
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    return (len(tc) - 1) / (2 * (tc[-1] - tc[0]))


@pytest.mark.slow
def test_taut_string_transverse_frequency(tmp_path):
    l, lam, SE, span = 1.0, 1.0, 10.0, 1.2
    case, result, ds = _run(tmp_path, {
        "string": {"stiffness": SE, "length": l, "density": lam}, "gravity": {"g": 0.0},
        "mesh": {"segments": 20}, "damping": NO_DAMPING,
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [span, 0.0]}},
        "initial": {"shape": "straight", "perturbation": {"amplitude": [0.0, 1e-4], "mode": 1}},
        "run": {"t_end": 4.0, "output_interval": 0.02, "rtol": 1e-9, "atol": 1e-13},
    })
    L = span
    T = SE * (L / l - 1)
    lam_s = lam * l / L
    f_theory = np.sqrt(T / lam_s) / (2 * L)
    f = _zero_crossing_frequency(ds.time.values, ds.z.isel(s=10).values)
    assert abs(f / f_theory - 1) < 5e-3


@pytest.mark.slow
def test_release_zeroes_the_reaction_and_the_string_swings(tmp_path):
    case, result, ds = _run(tmp_path, {
        "string": {"stiffness": 5.0}, "mesh": {"segments": 20},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                 "b": {"kind": "fixed", "position": [0.5, 0.0], "release_time": 1.0}},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 3.0, "output_interval": 0.05},
    })
    after = ds.time > 1.0
    before = ds.time < 1.0
    loaded = (ds.time > 0.5) & before  # the parabola start is stress-free; loaded by t = 0.5
    assert float(np.abs(ds.force_b_x.where(loaded, drop=True)).min()) > 0.01
    assert float(np.abs(ds.force_b_z.where(loaded, drop=True)).min()) > 0.1
    assert np.all(ds.force_b_x.where(after, drop=True).values == 0.0)
    assert np.all(ds.force_b_z.where(after, drop=True).values == 0.0)
    xb, zb = ds.x.isel(s=-1), ds.z.isel(s=-1)
    assert np.allclose(xb.where(before, drop=True), 0.5) and np.allclose(zb.where(before, drop=True), 0.0)
    # swung down under gravity: end b fell well below its support
    assert float(zb[-1]) < -0.3 and np.hypot(float(xb[-1]) - 0.5, float(zb[-1])) > 0.3
    assert result.stats["solver_phases"] == 2


@pytest.mark.slow
def test_out_of_plane_perturbation_oscillates_and_returns_to_the_plane(tmp_path):
    data = {
        "string": {"stiffness": 5.0}, "mesh": {"segments": 20},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0, 0.0]}},
        "initial": {"shape": "static", "perturbation": {"amplitude": [0.0, 0.05, 0.0], "mode": 1}},
        "damping": {"drag": 0.5, "internal": 0.2, "transverse": 0.05},
        "run": {"t_end": 80.0, "output_interval": 0.1, "stop_when_settled": True},
    }
    case, result, ds = _run(tmp_path, data)
    y_mid = ds.y.isel(s=10).values
    assert np.count_nonzero(np.diff(np.sign(y_mid[np.abs(y_mid) > 1e-6])) != 0) >= 4  # oscillates
    assert abs(y_mid[0]) > 0.04 and float(np.abs(ds.y.isel(time=-1)).max()) < 1e-8  # and decays
    planar = discrete_static(load_case({**data, "ends": BOTH_FIXED, "initial": {"shape": "parabola"}}))
    final = np.column_stack([ds.x[-1], ds.z[-1]])
    assert np.max(np.abs(final - planar.position)) < 1e-8
