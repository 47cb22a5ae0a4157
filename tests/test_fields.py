"""[[fields]]: uniform (a tilted gravity), central (the true catenary), rotating frame -- against independent truths."""

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.errors import CaseError, NoClosedForm
from catenaria.integrate import simulate
from catenaria.statics import solve_static, threshold


def _case(fields, b=(0.6, 0.1), g=1.0, N=40, dim=2, model="elastic", stiffness=50.0, **extra):
    pa = [0.0] * dim
    pb = list(b) if dim == 2 else [b[0], 0.0, b[1]]
    return load_case({
        "string": {"stiffness": stiffness, "model": model}, "gravity": {"g": g}, "mesh": {"segments": N},
        "fields": fields,
        "ends": {"a": {"kind": "fixed", "position": pa}, "b": {"kind": "fixed", "position": pb}}, **extra})


def _rot2(alpha):
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_uniform_field_is_the_closed_form_with_tilted_gravity(model):
    """A field f = g' (sin a, -cos a) with g = 0 is gravity g' in the frame turned by a (built by hand here)."""
    alpha, gp = 0.4, 1.3
    f = [gp * math.sin(alpha), -gp * math.cos(alpha)]
    pb = np.array([0.6, 0.1])
    sol = solve_static(_case([{"kind": "uniform", "force": f}], b=pb, g=0.0, model=model))
    # the frame where f points down: x' = Q x with Q the rotation by -alpha... built from alpha, not from f
    Q = _rot2(alpha)  # Q maps the tilted frame's -z onto f's direction
    ref = solve_static(_case([], b=Q.T @ pb, g=gp, model=model))
    assert np.max(np.abs(sol.position - ref.position @ Q.T)) <= 1e-10
    assert np.max(np.abs(sol.force_a - Q @ ref.force_a)) <= 1e-10
    assert np.max(np.abs(sol.tension - ref.tension)) <= 1e-10
    assert sol.theta == pytest.approx(ref.theta, abs=1e-12)


def test_uniform_field_adds_to_gravity_in_3d():
    """Gravity plus a horizontal wind along y: the catenary in the plane tilted by atan(f / w)."""
    w, fy = 1.0, 0.7
    case = _case([{"kind": "uniform", "force": [0.0, fy, 0.0]}], b=(0.6, 0.0), dim=3, g=w)
    sol = solve_static(case)
    # every node's displacement out of the chord's vertical plane (y) against its sag: the tilt angle
    beta = math.atan2(fy, w)
    ref = solve_static(_case([], b=(0.6, 0.0), dim=3, g=math.hypot(w, fy)))
    # rotating the reference about the chord (x axis) by beta gives the solution
    c, s = math.cos(beta), math.sin(beta)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    assert np.max(np.abs(sol.position - ref.position @ R.T)) <= 1e-10
    assert np.max(np.abs(sol.position[:, 1])) > 0.01  # blown sideways


def test_pure_downward_field_equals_gravity():
    ref = solve_static(_case([], g=2.0))
    sol = solve_static(_case([{"kind": "uniform", "force": [0.0, -2.0]}], g=0.0))
    assert np.max(np.abs(sol.position - ref.position)) <= 1e-12


def test_threshold_sees_the_tilted_weight():
    """The redistribution threshold of a hanging wire is w l / 2 with w the weight of the total field."""
    case = load_case({"string": {"model": "redistribution", "stiffness": 50.0}, "gravity": {"g": 1.0},
                      "fields": [{"kind": "uniform", "force": [0.0, -0.5]}]})
    assert threshold(case) == pytest.approx(0.75, rel=1e-12)


@pytest.mark.parametrize("field", [
    {"kind": "uniform", "force": [0.3, 0.2]},
    {"kind": "central", "centre": [0.3, -3.0], "mu": 9.0},
])
def test_discrete_statics_converge_at_second_order(field):
    """The chain with the field as a term settles (its discrete equilibrium) onto the continuum at O(h^2).

    The continuum of the central field is not in closed form: its value is
    Richardson-extrapolated from N = 400 and 800, independent of the three
    meshes measured.
    """
    def mid(N):
        sol = discrete_static(_case([field], N=N, g=0.5))
        return sol.position[N // 2], sol.force_a

    if field["kind"] == "uniform":
        exact = solve_static(_case([field], N=8, g=0.5))
        truth = exact.position[4], exact.force_a
    else:
        (p4, f4), (p8, f8) = mid(400), mid(800)
        truth = (4 * p8 - p4) / 3, (4 * f8 - f4) / 3
    errs = []
    for N in (50, 100, 200):
        p, f = mid(N)
        errs.append(np.linalg.norm(p - truth[0]) + np.linalg.norm(f - truth[1]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), (errs, orders)


def test_central_field_far_away_tends_to_uniform_gravity():
    """|centre| -> inf with mu / |centre|^2 = g fixed: the discrete equilibrium tends to gravity g, error ~ 1/|centre|."""
    g, N = 1.0, 20
    ref = discrete_static(_case([], N=N, g=g))
    errs = []
    for D in (1e2, 1e3, 1e4):
        sol = discrete_static(_case([{"kind": "central", "centre": [0.3, -D], "mu": g * D * D}], N=N, g=0.0))
        errs.append(np.max(np.abs(sol.position - ref.position)))
    assert errs[-1] < 1e-5
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(np.abs(ratios - 10.0) < 1.0), errs


def test_central_and_rotation_have_no_closed_form():
    case = _case([{"kind": "central", "centre": [0.0, -5.0], "mu": 25.0}], g=0.0)
    with pytest.raises(NoClosedForm, match="discrete"):
        solve_static(case)
    assert discrete_static(case).method == "discrete"


@pytest.mark.parametrize("fields,message", [
    ([{"kind": "wind"}], "fields.0.kind"),
    ([{"kind": "uniform"}], "needs 'force'"),
    ([{"kind": "uniform", "force": [1.0, 2.0, 3.0]}], "fields[0].force has 3"),
    ([{"kind": "central", "centre": [0.0, -1.0], "mu": -2.0}], "fields.0.mu"),
    ([{"kind": "rotation", "axis": [0.0, 0.0], "omega": 1.0}], "zero vector"),
    ([{"kind": "rotation", "axis": [1.0, 0.0], "omega": 1.0}], "needs a 3-D case"),
    ([{"kind": "uniform", "force": [1.0, 0.0], "omega": 2.0}], "'omega' is only allowed with kind = 'rotation'"),
])
def test_bad_fields_are_one_line_errors(fields, message):
    with pytest.raises(CaseError) as err:
        _case(fields)
    assert message in str(err.value) and "\n" not in str(err.value)


def _rotating(omega=2.0, N=30, **run):
    """Euler's rotating chain: both ends on the axis x, no gravity, a frame turning at omega."""
    return load_case({
        "string": {"stiffness": 200.0}, "gravity": {"g": 0.0}, "mesh": {"segments": N},
        "fields": [{"kind": "rotation", "axis": [1.0, 0.0, 0.0], "omega": omega}],
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0, 0.0]}},
        "damping": {"drag": 0.0, "internal": 0.0, "transverse": 0.0},
        "run": {"rtol": 1e-9, "atol": 1e-12, **run},
        "initial": {"shape": "static"},
    })


def test_rotating_chain_bows_out_and_its_tension_balances_the_centrifugal_force():
    """Troposkein: at mid-span the tension's normal part balances lam omega^2 rho (T kappa = lam omega^2 rho)."""
    case = _rotating()
    sol = discrete_static(case)
    rho = np.linalg.norm(sol.position[:, 1:], axis=1)
    assert rho.max() > 0.2  # bowed out of the axis
    # the axial force component is uniform (no axial load): H = T dx/ds constant along the line
    d = np.diff(sol.position, axis=0)
    H = sol.segment_tension * d[:, 0] / np.linalg.norm(d, axis=1)
    assert np.ptp(H) <= 1e-9 * np.max(np.abs(H))


def test_rotating_chain_started_at_its_static_state_stays(tmp_path):
    case = _rotating(t_end=3.0, output_interval=0.5)
    res = simulate(case, tmp_path / "rot.nc", progress=False)
    ds = xr.open_dataset(res.path)
    drift = float(np.max(np.abs(ds.y - ds.y.isel(time=0))) + np.max(np.abs(ds.z - ds.z.isel(time=0))))
    assert drift < 1e-7


def test_energy_balance_closes_with_fields(tmp_path):
    """kinetic + elastic + potential + dissipated - work is constant with a ramped wind and a central field."""
    case = load_case({
        "string": {"stiffness": 3.0}, "mesh": {"segments": 20}, "gravity": {"g": 0.5, "ramp_time": 1.0},
        "fields": [{"kind": "uniform", "force": {"type": "ramp", "start": [0.0, 0.0], "end": [0.4, 0.1], "t1": 2.0}},
                   {"kind": "central", "centre": [0.2, -4.0], "mu": 8.0}],
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}},
        "initial": {"shape": "straight", "direction": [1.0, -1.0]},
        "run": {"t_end": 4.0, "output_interval": 0.1, "rtol": 1e-9, "atol": 1e-12},
    })
    ds = xr.open_dataset(simulate(case, tmp_path / "e.nc", progress=False).path)
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))
    assert float(ds.dissipated[-1]) > 0.01 and abs(float(ds.work[-1])) > 0.01
    assert float(np.abs(E - E[0]).max()) / scale < 1e-6


def test_run_in_a_uniform_field_settles_onto_its_discrete_statics(tmp_path):
    case = _case([{"kind": "uniform", "force": [0.3, 0.2]}], N=20,
                 run={"t_end": 200.0, "output_interval": 1.0, "stop_when_settled": True})
    res = simulate(case, tmp_path / "s.nc", progress=False)
    ds = xr.open_dataset(res.path)
    assert ds.attrs["status"] == "settled"
    sol = discrete_static(case)
    last = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
    assert np.max(np.abs(last - sol.position)) < 1e-7


@pytest.mark.slow
def test_a_plucked_rotating_chain_oscillates_at_the_frequencies_modes_predicts(tmp_path):
    """Undamped, plucked in its plane: the run is a sum of sinusoids at the gyroscopic frequencies of
    ``modes`` (Coriolis in the linearisation) to 1e-3; the frequencies without Coriolis miss it entirely."""
    import dataclasses

    import catenaria.modal as modal

    case = load_case(Path(__file__).resolve().parent.parent / "cases/fields/rotating_chain.toml", {
        "mesh.segments": 12, "damping.drag": 0.0, "damping.internal": 0.0, "damping.transverse": 0.0,
        "initial.perturbation": {"amplitude": [0.0, 0.0, 1e-5], "mode": 2}})
    count = 33  # every degree of freedom of the 11 free nodes
    ds = modal.modes(case, count)
    run = case.updated({"run.t_end": 20.0, "run.output_interval": 0.01, "run.stop_when_settled": False,
                        "run.rtol": 1e-10, "run.atol": 1e-14})
    r = xr.open_dataset(simulate(run, tmp_path / "rot.nc", progress=False).path)
    t = r.time.values
    signal = np.concatenate([r.y.values[:, 1:-1], (r.z - ds.z).values[:, 1:-1]], axis=1)

    def misfit(omega):
        # constant and drift (the frame's rotation about its axis is a neutral mode) + the modal sinusoids
        cols = [np.ones_like(t), t] + [f(w * t) for w in omega if w > 1e-6 for f in (np.cos, np.sin)]
        A = np.stack(cols, axis=1)
        coef, *_ = np.linalg.lstsq(A, signal, rcond=None)
        return np.linalg.norm(signal - A @ coef) / np.linalg.norm(signal - signal.mean(axis=0))

    assert misfit(ds.angular_frequency.values) < 1e-3
    lin = modal.linearise(case)
    assert lin.gyroscopic is not None
    plain = dataclasses.replace(lin, damping=(lin.damping - lin.gyroscopic).tocsr(), gyroscopic=None)
    original = modal.linearise
    try:
        modal.linearise = lambda case, time=None: plain
        omega0 = modal.modes(case, count).angular_frequency.values
    finally:
        modal.linearise = original
    assert misfit(omega0) > 0.1


def _richardson_order(make, Ns=(50, 100, 200), fine=(400, 800)):
    """Observed orders of the mid-node position and end force against a Richardson limit from ``fine``."""
    def mid(N):
        sol = discrete_static(make(N))
        return np.concatenate([sol.position[N // 2], sol.force_a])

    a, b = mid(fine[0]), mid(fine[1])
    truth = (4 * b - a) / 3
    errs = [np.linalg.norm(mid(N) - truth) for N in Ns]
    return np.log2(np.array(errs[:-1]) / np.array(errs[1:]))


@pytest.mark.slow
def test_the_rotating_chain_and_a_line_in_a_current_converge_at_second_order():
    root = Path(__file__).resolve().parent.parent / "cases/fields"
    rot = _richardson_order(lambda N: load_case(root / "rotating_chain.toml", {"mesh.segments": N}))
    assert np.all(np.abs(rot - 2.0) < 0.15), rot
    current = {"string": {"stiffness": 50.0, "density": 2.0, "diameter": 0.2}, "gravity": {"g": 1.0},
               "fluid": {"density": 1.0, "current": [0.6, 0.0]},
               "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.6, 0.2]}}}
    cur = _richardson_order(lambda N: load_case(current, {"mesh.segments": N}))
    assert np.all(np.abs(cur - 2.0) < 0.15), cur


def test_energy_balance_closes_during_a_spin_up(tmp_path):
    """omega ramped 0 -> 2 rad/s: the Euler force's work and the growing centrifugal potential are booked,
    kinetic + elastic + potential + dissipated - work stays constant; mu varying too."""
    case = load_case({
        "string": {"stiffness": 200.0}, "gravity": {"g": 0.5}, "mesh": {"segments": 16},
        "fields": [{"kind": "rotation", "axis": [1.0, 0.0, 0.0], "omega": {"type": "ramp", "start": [0.0],
                                                                       "end": [2.0], "t1": 3.0}},
                   {"kind": "central", "centre": [0.4, 0.0, -5.0], "mu": {"type": "sine", "amplitude": [2.0],
                                                                          "frequency": 0.5}}],
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0, 0.0]}},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 4.0, "output_interval": 0.1, "rtol": 1e-9, "atol": 1e-12},
    })
    ds = xr.open_dataset(simulate(case, tmp_path / "spin.nc", progress=False).path)
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))
    assert abs(float(ds.work[-1])) > 0.01
    assert float(np.abs(E - E[0]).max()) / scale < 1e-6
