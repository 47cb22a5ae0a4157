"""Damped runs settle to the paper's closed forms, at second order in h (figures 3-8).

The hanging configurations (figures 3 and 6) have closed forms quadratic in
``s``, which the chain's difference equations reproduce *exactly* at the
nodes: there is no discretisation error to observe an order from, so those
runs are checked for exactness instead. The end-force runs use ``Fx = 0.1``
rather than the paper's 0.01 on the uniform mesh: with 0.01 the string bends
through a radius of about ``Fx / w = 0.01 l`` near its low point, only 2
segments at N = 200, and the error there is 1.07e-4 l (still second order,
see ``test_paper_end_force_is_second_order``). With the paper's 0.01 on the
curvature-refined mesh (``fig5-curvature``, ``fig8-curvature``) the bound
and the order hold.
"""

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.integrate import simulate
from catenaria.statics import solve_static

FIXED_A = {"kind": "fixed", "position": [0.0, 0.0]}
CONFIGS = {
    # figure: (model, stiffness, end b, initial shape)
    "fig3": ("elastic", 1.2, {"kind": "free"}, {"shape": "straight", "direction": [1.0, -1.0]}),
    "fig4": ("elastic", 1.5, {"kind": "fixed", "position": [0.5, 0.0]}, {"shape": "parabola"}),
    "fig5": ("elastic", 0.8, {"kind": "force", "force": [0.1, 0.4]}, {"shape": "straight", "direction": [0.3, -1.0]}),
    "fig5-paper": ("elastic", 0.8, {"kind": "force", "force": [0.01, 0.4]}, {"shape": "straight", "direction": [0.3, -1.0]}),
    # the paper's Fx = 0.01 on a mesh refined at the bend (mesh.spacing = "curvature")
    "fig5-curvature": ("elastic", 0.8, {"kind": "force", "force": [0.01, 0.4]},
                       {"shape": "straight", "direction": [0.3, -1.0]}, "curvature"),
    "fig8-curvature": ("redistribution", 0.8, {"kind": "force", "force": [0.01, 0.4]},
                       {"shape": "straight", "direction": [0.3, -1.0]}, "curvature"),
    "fig6": ("redistribution", 1.2, {"kind": "free"}, {"shape": "straight", "direction": [1.0, -1.0]}),
    "fig7": ("redistribution", 0.4, {"kind": "fixed", "position": [0.5, 0.0]}, {"shape": "parabola"}),
    "fig8": ("redistribution", 0.8, {"kind": "force", "force": [0.1, 0.4]}, {"shape": "straight", "direction": [0.3, -1.0]}),
}


def _case(fig, N):
    model, SE, end_b, initial, *spacing = CONFIGS[fig]
    return load_case({
        "title": f"{fig} damped", "string": {"model": model, "stiffness": SE},
        "ends": {"a": FIXED_A, "b": end_b}, "mesh": {"segments": N, "spacing": (spacing or ["uniform"])[0]},
        "initial": initial,
        "run": {"t_end": 200.0, "output_interval": 0.5, "stop_when_settled": True},
    })


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """Settled runs for every figure at N = 50, 100, 200 (run once, shared by the tests)."""
    out = {}
    root = tmp_path_factory.mktemp("settle")
    for fig in CONFIGS:
        for N in (50, 100, 200):
            case = _case(fig, N)
            result = simulate(case, root / f"{fig}_{N}.nc", progress=False)
            out[fig, N] = (case, result, xr.open_dataset(result.path))
    return out


def _assert_second_order(errors):
    """Observed orders log2(e_N / e_2N) over N = 50, 100, 200 within 2.0 +- 0.15."""
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) <= 0.15), (errors, orders)


def _final_positions(ds):
    return np.column_stack([ds.x.isel(time=-1).values, ds.z.isel(time=-1).values])


def _node_error(case, ds):
    exact = solve_static(case)
    return float(np.max(np.linalg.norm(_final_positions(ds) - exact.position, axis=1))) / case.string.length


HANGING = ["fig3", "fig6"]
SMOOTH = ["fig4", "fig5", "fig7", "fig8", "fig5-curvature", "fig8-curvature"]


@pytest.mark.slow
@pytest.mark.parametrize("fig", HANGING)
def test_hanging_settles_exactly_onto_the_closed_form(settled, fig):
    for N in (50, 100, 200):
        case, result, ds = settled[fig, N]
        assert result.status == "settled", result.message
        assert _node_error(case, ds) <= 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("fig", SMOOTH)
def test_settles_to_closed_form_at_second_order(settled, fig):
    errors = []
    for N in (50, 100, 200):
        case, result, ds = settled[fig, N]
        assert result.status == "settled", result.message
        errors.append(_node_error(case, ds))
    assert errors[-1] <= 3e-5
    _assert_second_order(errors)


@pytest.mark.slow
def test_paper_end_force_is_second_order(settled):
    errors = [_node_error(*settled["fig5-paper", N][::2]) for N in (50, 100, 200)]
    _assert_second_order(errors)


@pytest.mark.slow
@pytest.mark.parametrize("fig", ["fig4", "fig7"])
def test_end_forces_converge_at_second_order(settled, fig):
    """Force on the string at each end (support reactions, or the applied force) vs the closed form."""
    errors = []
    for N in (50, 100, 200):
        case, result, ds = settled[fig, N]
        exact = solve_static(case)
        fa = np.array([float(ds.force_a_x[-1]), float(ds.force_a_z[-1])])
        errors.append(float(np.linalg.norm(fa - exact.force_a)))
    weight = case.weight_per_length * case.string.length
    assert errors[-1] / weight < 1e-4
    _assert_second_order(errors)


@pytest.mark.slow
@pytest.mark.parametrize("fig", list(CONFIGS))
def test_settled_state_is_the_discrete_equilibrium(settled, fig):
    case, result, ds = settled[fig, 100]
    direct = discrete_static(case)
    assert np.max(np.abs(_final_positions(ds) - direct.position)) <= 1e-8 * case.string.length


@pytest.mark.slow
@pytest.mark.parametrize("fig", ["fig6", "fig7", "fig8", "fig8-curvature"])
def test_redistribution_theta_and_length(settled, fig):
    theta_err = []
    for N in (50, 100, 200):
        case, result, ds = settled[fig, N]
        # the wire keeps its length at every output time
        assert float(np.abs(ds.length_error).max()) <= 1e-10 * case.string.length
        theta_err.append(abs(float(ds.theta[-1]) - solve_static(case).theta))
    if fig in HANGING:  # exact, like the positions
        assert max(theta_err) < 1e-12
        return
    _assert_second_order(theta_err)


@pytest.mark.slow
@pytest.mark.parametrize("fig", list(CONFIGS))
def test_damped_energy_balance(settled, fig):
    case, result, ds = settled[fig, 50]
    total = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))
    assert float(np.abs(total - total[0]).max()) / scale < 1e-6
