"""``run.method = "settle"`` (catenaria.imex.capture): snaps captured by backward Euler, against independent truths.

The line is the stiff benchmark line of ``bench/bench_moordyn.py`` (l = 100 m,
EA = 5e7 N, tension-only), released from the straight slack start on coarse
meshes: every segment snaps taut, several times. The truths: the closed-form
elastic catenary (``solve_static``) and its O(h^2) convergence in N, a
settle that takes the same simulated time on every mesh, and the same time
step on every mesh.
"""

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.integrate import simulate
from catenaria.statics import solve_static

L, CHORD, LAM, EA, G = 100.0, 80.0, 500.0 / 9.81, 5e7, 9.81


def line(N, dim=2, **run):
    a, b = [0.0, 0.0], [CHORD, 0.0]
    if dim == 3:  # the same line along the plane y = 0 of 3-D space
        a, b = [0.0, 0.0, 0.0], [CHORD, 0.0, 0.0]
    return load_case({
        "string": {"length": L, "density": LAM, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": G},
        "ends": {"a": {"kind": "fixed", "position": a}, "b": {"kind": "fixed", "position": b}},
        "mesh": {"segments": N},
        "initial": {"shape": "straight"},
        "run": {"t_end": 200.0, "output_interval": 0.5, "stop_when_settled": True, "method": "settle", **run},
    })


def settle(case, tmp_path, name):
    result = simulate(case, tmp_path / name, progress=False)
    return result, xr.open_dataset(result.path)


def distance(ds, case):
    """Largest node distance of the last state to the closed-form catenary on the same nodes, / l."""
    coords = [ds.x.values[-1]] + ([ds.y.values[-1]] if "y" in ds else []) + [ds.z.values[-1]]
    return float(np.max(np.linalg.norm(np.stack(coords, axis=-1) - solve_static(case).position, axis=1))) / L


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("settle")
    out = {}
    for N in (10, 20, 40):
        case = line(N)
        result, ds = settle(case, tmp, f"n{N}.nc")
        out[N] = (case, result, ds)
    return out


def test_settles_to_the_closed_form_at_second_order(runs):
    """Every mesh settles, on the closed-form catenary to the chain's own O(h^2): the error quarters per doubling."""
    d = {}
    for N, (case, result, ds) in runs.items():
        assert result.status == "settled" and bool(ds.attrs["settled"])
        assert ds.attrs["method"] == "capture+imex+ida"
        assert result.stats["solver_capture_steps"] > 0 and result.stats["solver_imex_switches"] == 0
        d[N] = distance(ds, case)
    for N in (10, 20):
        assert 3.5 < d[N] / d[2 * N] < 4.5, d


def test_the_settle_takes_the_same_time_on_every_mesh(runs):
    """The damping defaults are properties of the line, the step of the mesh-free time scale: so is the settle."""
    times = [result.settle_time for _, result, _ in runs.values()]
    assert max(times) <= 1.15 * min(times), times


def test_the_capture_steps_do_not_grow_with_the_mesh(runs):
    """~2.5 N snaps, but steps and Newton iterations that do not grow with N (a scheme that locates the snaps
    takes steps in proportion to N: 4x from N = 10 to 40). The capture span ends at a quiet check (every
    0.0375 sqrt(l / g), 120 steps), so the step counts differ by a few of those."""
    steps = {N: result.stats["solver_capture_steps"] for N, (_, result, _) in runs.items()}
    iterations = {N: result.stats["solver_capture_iterations"] for N, (_, result, _) in runs.items()}
    spans = {N: ds.attrs["solver_method_spans"] for N, (_, _, ds) in runs.items()}
    assert steps[40] <= 1.2 * steps[10], steps
    assert all(iterations[N] <= 10 * steps[N] for N in steps), (iterations, steps)
    assert all(s.startswith("capture 0..") for s in spans.values()), spans


def test_settles_where_the_resolved_run_settles(runs, tmp_path):
    """The same settled state as 'auto' (the snaps located and resolved to rtol): the static state does not
    depend on the path to it."""
    case, _, ds = runs[20]
    auto, ds_auto = settle(case.model_copy(update={"run": case.run.model_copy(update={"method": "auto"})}),
                           tmp_path, "auto.nc")
    assert auto.status == "settled"
    a = np.stack([ds.x.values[-1], ds.z.values[-1]], axis=-1)
    b = np.stack([ds_auto.x.values[-1], ds_auto.z.values[-1]], axis=-1)
    assert np.max(np.abs(a - b)) <= 1e-6 * L


def test_three_dimensional_line_settles_in_its_plane(runs, tmp_path):
    """The general (3-D) kernels: the same line in 3-D space settles in its plane, on the 2-D run's shape."""
    case = line(20, dim=3)
    result, ds = settle(case, tmp_path, "n20_3d.nc")
    assert result.status == "settled"
    assert float(np.max(np.abs(ds.y.values[-1]))) <= 1e-9 * L
    assert abs(distance(ds, case) - distance(runs[20][2], runs[20][0])) <= 1e-3 * distance(ds, case)


@pytest.mark.parametrize("dim", [2, 3])
def test_step_forces_blocks_are_the_step_force_derivatives(dim):
    """The capture step's force kernel: its blocks are its exact derivatives; at rest it is the chain's force.

    A step of ``hs`` from positions ``r0`` to ``r1 = r0 + hs v1`` (taut and
    slack segments, every segment lengthening and turning: Kelvin-Voigt and
    the transverse lag on): node j's force responds to node j + 1's end
    velocity through segment j alone as ``C_j + hs K_j`` (central differences
    of the kernel in ``v1``, positions following ``r0 + hs v1``); the
    end-point kernel's blocks miss the turning terms and fail this. At rest
    (``v1 = 0``) it equals :func:`chain_forces`, whose forces are the chain's
    residual (tests/test_imex.py): the equilibria are the same.
    """
    from catenaria.discretisation.chain import Chain
    from catenaria.imex.forces import chain_forces, rhs_parameters, step_forces, step_start

    case = line(12, dim)
    chain = Chain.from_case(case)
    P = rhs_parameters(chain, case.gravity, 0.0)
    rng = np.random.default_rng(5)
    hs = 1e-3
    steps = rng.normal(size=(chain.N, dim))
    steps /= np.linalg.norm(steps, axis=1)[:, None]
    steps *= (chain.h * rng.choice([0.9, 1.0005, 1.002], chain.N))[:, None]
    r1 = np.vstack([np.zeros(dim), np.cumsum(steps, axis=0)])
    length = np.linalg.norm(steps, axis=1)[:, None]
    side = rng.normal(size=steps.shape)
    side -= np.sum(side * steps, axis=1)[:, None] * steps / length**2
    turned = steps + 0.02 * length * side / np.linalg.norm(side, axis=1)[:, None]  # turned by 0.02 rad ...
    turned *= 0.999 * length / np.linalg.norm(turned, axis=1)[:, None]  # ... and 0.1 % shorter at the start
    r0 = np.vstack([np.zeros(dim), np.cumsum(turned, axis=0)])
    v1 = (r1 - r0) / hs
    taut = (np.linalg.norm(np.diff(r1, axis=0), axis=1) > chain.h).astype(float)
    L0, a0, dirs = np.zeros(chain.N), np.zeros(chain.N), np.zeros((chain.N, dim))
    step_start(np.ascontiguousarray(r0), P, L0, a0, dirs)

    def kernel(v, start=True):
        r = np.ascontiguousarray(r0 + hs * v)
        F, Fd = np.zeros(r.shape), np.zeros(r.shape)
        el, C, K = np.zeros(chain.N), np.zeros((chain.N, dim, dim)), np.zeros((chain.N, dim, dim))
        if start:
            step_forces(r, np.ascontiguousarray(v), taut, P, F, Fd, el, C, K, True, L0, a0, dirs, hs)
        else:
            chain_forces(r, np.ascontiguousarray(v), taut, P, F, Fd, el, C, K, True)
        return F, C, K

    F, C, K = kernel(v1)
    _, C_end, K_end = kernel(v1, start=False)
    assert np.all(np.linalg.norm(np.diff(r1, axis=0), axis=1) > L0)
    misses = 0.0
    for j in range(1, chain.N):
        for q in range(dim):
            dv = np.zeros_like(v1)
            dv[j + 1, q] = 1e-6
            column = (kernel(v1 + dv)[0] - kernel(v1 - dv)[0])[j] / 2e-6
            block = C[j, :, q] + hs * K[j, :, q]
            scale = float(np.max(np.abs(C + hs * K)))
            assert np.allclose(column, block, rtol=1e-5, atol=1e-6 * scale), (j, q)
            misses = max(misses, float(np.max(np.abs(column - (C_end[j, :, q] + hs * K_end[j, :, q])))) / scale)
    assert misses > 1e-4  # the end-point blocks are not the step force's derivatives
    rest = np.zeros_like(v1)
    assert np.allclose(kernel(rest)[0], kernel(rest, start=False)[0], rtol=1e-12, atol=1e-9)
