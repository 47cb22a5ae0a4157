"""The features that prove the redesign: spring ends and a tabulated tension law, in dynamics.

Independent truths: the energy balance with the spring's energy and the
dashpot's dissipation, the limit of a stiff spring (the fixed end, at rate
1/k), the law's own definitions (energy density = integral of the tension,
stretch(T) its inverse, the linear table = the linear law), and a slack
segment transmitting nothing (free fall at g).
"""

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import quad

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.errors import CaseError
from catenaria.integrate import simulate
from catenaria.physics.laws import LinearLaw, TabulatedLaw

TABLE = [[0.0, 0.0], [0.1, 0.15], [0.3, 0.65], [1.0, 3.45]]


def _spring_case(k, c=0.0, motion=None, N=12, **run):
    b = {"kind": "spring", "position": [0.6, -0.1], "stiffness": k, "damping": c}
    if motion is not None:
        b["motion"] = motion
    return load_case({
        "string": {"stiffness": 4.0}, "mesh": {"segments": N},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": b},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 6.0, "output_interval": 0.05, "rtol": 1e-9, "atol": 1e-12, **run},
    })


@pytest.mark.slow
def test_spring_end_energy_balance_with_dashpot_and_moving_anchor(tmp_path):
    case = _spring_case(5.0, 0.8, {"type": "sine", "amplitude": [0.05, 0.03], "frequency": 0.6})
    ds = xr.open_dataset(simulate(case, tmp_path / "run.nc", progress=False).path)
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))
    assert abs(float(ds.work[-1])) > 1e-3 and float(ds.dissipated[-1]) > 1e-2  # the agents do act
    assert float(np.abs(E - E[0]).max()) / scale < 1e-6
    # the force on the string at b is the spring force of the anchor
    last = ds.isel(time=-1)
    t = float(last.time)
    p = np.array([0.6, -0.1]) + np.array([0.05, 0.03]) * np.sin(2 * np.pi * 0.6 * t)
    pv = np.array([0.05, 0.03]) * 2 * np.pi * 0.6 * np.cos(2 * np.pi * 0.6 * t)
    r = np.array([float(last.x[-1]), float(last.z[-1])])
    v = np.array([float(last.vx[-1]), float(last.vz[-1])])
    spring = -5.0 * (r - p) - 0.8 * (v - pv)
    assert np.allclose([float(last.force_b_x), float(last.force_b_z)], spring, rtol=0, atol=1e-12)


def test_stiff_spring_reproduces_the_fixed_end():
    """The discrete equilibrium with a spring of stiffness k approaches the fixed end like 1/k."""
    fixed = discrete_static(load_case({
        "string": {"stiffness": 4.0}, "mesh": {"segments": 12},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.6, -0.1]}},
    }))
    errors = []
    for k in (1e3, 1e4, 1e5):
        sol = discrete_static(_spring_case(k))
        errors.append(float(np.max(np.abs(sol.position - fixed.position))))
        # the end force is the spring's: k times the stretch of the spring
        stretch = sol.position[-1] - np.array([0.6, -0.1])
        assert np.allclose(sol.force_b, -k * stretch, rtol=1e-8, atol=1e-13)
    rates = np.log10(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - 1.0) < 0.02), rates
    assert np.allclose(fixed.force_b, discrete_static(_spring_case(1e7)).force_b, rtol=1e-5)


@pytest.mark.slow
def test_spring_end_run_settles_on_its_discrete_equilibrium():
    case = _spring_case(2.0, 0.5, N=16, t_end=200.0, output_interval=0.5, stop_when_settled=True,
                        rtol=1e-8, atol=1e-11)
    result = simulate(case, None, progress=False)
    assert result.settled
    ds = result.dataset()
    r = np.column_stack([ds.x[-1].values, ds.z[-1].values])
    assert np.max(np.abs(r - discrete_static(case).position)) < 1e-8


def test_tabulated_law_definitions():
    law = TabulatedLaw(np.array(TABLE)[:, 0], np.array(TABLE)[:, 1])
    lam = np.linspace(1.0, 2.5, 41)  # inside and beyond the table
    T = law.elastic_tension(lam)
    assert np.allclose(law.stretch_of_tension(T), lam, rtol=0, atol=1e-14)
    for x in (1.05, 1.2, 1.9, 2.4):
        assert law.energy_density(np.array([x]))[0] == pytest.approx(
            quad(lambda y: float(law.elastic_tension(np.array([y]))[0]), 1.0, x, points=[1.1, 1.3, 2.0])[0],
            rel=1e-12)
    assert law.stiffness == pytest.approx(4.0)
    # a two-point table is the linear law, slack or not, in every output of evaluate
    for slack in (False, True):
        lin, tab = LinearLaw(3.0, 0.2, slack), TabulatedLaw(np.array([0.0, 1.0]), np.array([0.0, 3.0]), 0.2, slack)
        x, rate = np.linspace(0.7, 1.6, 19), np.linspace(-1.0, 1.0, 19)
        a, b = lin.evaluate(x, rate), tab.evaluate(x, rate)
        for name in ("tension", "elastic", "slope", "rate_coefficient", "theta_coefficient", "taut"):
            assert np.allclose(getattr(a, name), getattr(b, name), rtol=1e-15, atol=1e-15), name
        assert np.allclose(lin.energy_density(x), tab.energy_density(x), rtol=1e-14)


@pytest.mark.parametrize("table,message", [
    ([[0.0, 0.0]], "at least two"),
    ([[0.1, 0.0], [0.2, 1.0]], "start at [0, 0]"),
    ([[0.0, 0.0], [0.2, 1.0], [0.1, 2.0]], "increase strictly"),
    ([[0.0, 0.0], [0.2, 1.0], [0.3, 1.0]], "increase strictly"),
])
def test_bad_tension_tables_are_rejected_with_the_field(table, message):
    with pytest.raises(CaseError) as err:
        load_case({"string": {"stiffness": {"table": table}}})
    assert "string.stiffness" in str(err.value) and message in str(err.value)


def test_a_table_is_for_the_elastic_model_only():
    with pytest.raises(CaseError, match="elastic model only"):
        load_case({"string": {"model": "redistribution", "stiffness": {"table": TABLE}}})


@pytest.mark.slow
def test_a_fully_slack_line_falls_freely_at_g():
    """compression = 'slack': a slack segment transmits no force, viscous share included."""
    case = load_case({
        "string": {"stiffness": 1e4, "compression": "slack"}, "gravity": {"g": 9.81},
        "damping": {"drag": 0.0, "internal": 0.5, "transverse": 0.05}, "mesh": {"segments": 20},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}},
        "initial": {"shape": "straight"},  # the chord is 0.8 l: every segment is slack
        "run": {"t_end": 0.1, "output_interval": 0.01, "rtol": 1e-9, "atol": 1e-12},
    })
    ds = simulate(case, None, progress=False).dataset()
    t = ds.time.values
    interior = ds.z.isel(s=slice(2, -2))  # nodes the taut end regions have not reached yet
    fall = -0.5 * 9.81 * t**2
    still_slack = ds.segment_stretch.max("s_mid") < 1.0
    assert bool(still_slack[len(t) // 2])  # the line is still slack halfway through
    k = int(np.argmax(~still_slack.values)) if not bool(still_slack.all()) else len(t)
    assert np.allclose(interior.values[:k], fall[:k, None], rtol=0, atol=1e-9)
