"""The IMEX scheme (catenaria.imex) against independent truths: IDA, its order, energy, statics.

The line is the stiff benchmark line of ``bench/bench_moordyn.py`` (l = 100 m,
EA = 5e7 N, tension-only) on a coarse mesh, released from the straight
slack start: every segment snaps taut, the case the scheme is for.
"""

import math

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation.chain import Chain
from catenaria.discretisation.mesh import Mesh
from catenaria.errors import CaseError
from catenaria.integrate import simulate
from catenaria.stepping import absolute_tolerances
from lines import random_line

L, CHORD, LAM, EA, G = 100.0, 80.0, 500.0 / 9.81, 5e7, 9.81


def line(N=20, **run):
    return load_case({
        "string": {"length": L, "density": LAM, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": G},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [CHORD, 0.0]}},
        "mesh": {"segments": N},
        "initial": {"shape": "straight"},
        "run": {"t_end": 3.0, "output_interval": 0.25, **run},
    })


def positions(ds):
    return np.stack([ds.x.values, ds.z.values], axis=-1)


def run(case, tmp_path, name):
    result = simulate(case, tmp_path / name, progress=False)
    return result, xr.open_dataset(result.path)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """IDA at rtol 1e-10: the converged release transient (an independent integrator)."""
    tmp = tmp_path_factory.mktemp("imex")
    _, ds = run(line(method="ida", rtol=1e-10, atol=1e-12), tmp, "ida.nc")
    return positions(ds)


@pytest.mark.slow
@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_error_follows_the_tolerance_through_the_snaps(reference, tmp_path, rtol):
    result, ds = run(line(method="imex", rtol=rtol, atol=min(1e-9, 1e-2 * rtol)), tmp_path, "imex.nc")
    assert result.stats["solver_imex_steps"] > 0 and result.stats["solver_residual_calls"] == 0
    assert float(np.min(ds.segment_stretch.values.max(axis=0))) > 1.0  # every segment has snapped taut
    error = float(np.max(np.linalg.norm(positions(ds) - reference, axis=-1))) / L
    assert error <= 10 * rtol


def test_third_order_at_fixed_steps():
    """Fixed steps (no error control) h, h/2, h/4 of a swing about the static state: error / 8 per halving.

    (ROS34PW2 replaced the second-order ARS(2,2,2), whose test asserted orders in [1.8, 2.3].)
    """
    from catenaria.imex import scheme
    from catenaria.imex.forces import rhs_parameters

    from catenaria.statics import solve_static

    case = line(N=40, method="imex")
    mesh = Mesh.from_case(case)
    chain = Chain.from_case(case, mesh)
    r = solve_static(case).position.copy()  # the closed-form catenary (taut), pulled down in the middle
    r[:, 1] -= 0.005 * np.sin(np.linspace(0.0, math.pi, 41))
    y0, _ = chain.consistent_state(0.0, r, np.zeros_like(r))
    assert float(np.min(chain.diagnostics(0.0, y0)["segment_stretch"])) > 1.0  # taut: no snaps, a smooth motion
    P = rhs_parameters(chain, case.gravity, 0.0)
    free = np.asarray(chain.free_nodes, float)
    atol = np.full(y0.size, 1e30)  # every step accepted: the step is max_step

    def final(n, t_end=0.5):
        y, h = y0.copy(), t_end / n
        scheme.advance(y, 0.0, t_end, h, 1.0, atol, h, 10**7, P, chain._kidx, chain._kmass, free, np.zeros(4),
                       np.full(chain.N, -1.0))
        return chain.layout.blocks(y)[:, chain.layout.r].copy()

    exact = final(2**14)
    errors = [float(np.max(np.abs(final(n) - exact))) for n in (128, 256, 512, 1024)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 2.8) and np.all(orders < 3.8), (errors, orders)


def test_energy_balance_through_the_snaps(tmp_path):
    """kinetic + elastic + gravitational + dissipated - work stays constant (D: the scheme's own quadrature)."""
    result, ds = run(line(method="imex", rtol=1e-7, atol=1e-10), tmp_path, "imex.nc")
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(np.abs(ds.gravitational).max())
    assert float(ds.dissipated[-1]) > 0.1 * scale  # the snaps dissipate: the check is not trivial
    assert float(np.abs(E - E[0]).max()) / scale < 1e-4


def test_settles_where_ida_settles(tmp_path):
    """'auto': IMEX through the snaps, IDA once stiff-dominated; settled where IDA alone settles."""
    from catenaria.statics import solve_static

    case = line(N=20, t_end=200.0, output_interval=0.5, stop_when_settled=True)
    result, ds = run(case, tmp_path, "auto.nc")
    assert result.status == "settled"
    assert ds.attrs["method"] == "imex+ida" and result.stats["solver_imex_steps"] > 1000
    ida, ds_ida = run(line(N=20, t_end=200.0, output_interval=0.5, stop_when_settled=True, method="ida"),
                      tmp_path, "ida.nc")
    assert ida.status == "settled"
    assert np.max(np.abs(positions(ds)[-1] - positions(ds_ida)[-1])) <= 1e-6 * L
    # and on the static limit, to the chain's O(h^2) (5.7e-5 l at N = 50 in bench_moordyn)
    assert np.max(np.linalg.norm(positions(ds)[-1] - solve_static(case).position, axis=1)) <= 1e-3 * L


def test_method_recorded_and_refused(tmp_path):
    result, ds = run(line(method="ida", t_end=0.5), tmp_path, "ida.nc")
    assert ds.attrs["method"] == "ida" and "solver_imex_steps" not in result.stats
    result, ds = run(line(method="imex", t_end=0.5), tmp_path, "imex.nc")
    assert ds.attrs["method"] == "imex" and ds.attrs["solver_method_spans"] == "imex 0..0.5"
    # the redistribution model is a DAE: IMEX refuses it with the field named
    red = line(method="imex").model_dump()
    red["string"].update(model="redistribution", compression="spring")
    with pytest.raises(CaseError, match="run.method = 'imex'"):
        simulate(load_case(red), tmp_path / "red.nc", progress=False)


def test_same_tolerances_as_ida():
    """The scheme reads IDA's per-unknown absolute tolerances (one definition)."""
    case = line()
    chain = Chain.from_case(case)
    atol = absolute_tolerances(case, chain)
    lay = chain.layout
    B = atol.reshape(lay.nodes, lay.per_node)
    assert np.all(B[:, lay.r] == case.run.atol * L)


@pytest.mark.parametrize("dim", [2, 3])
def test_block_solve_is_the_dense_solve(dim):
    """The block-tridiagonal factor/solve equals numpy's dense solve of the assembled matrix.

    The segment blocks are not symmetric (the stiffness's rotation terms
    ``ke e w^T``, ``w`` across ``e``); held nodes at both ends.
    """
    from catenaria.imex import scheme

    rng = np.random.default_rng(7)
    n = 9
    e = rng.normal(size=(n - 1, dim))
    e /= np.linalg.norm(e, axis=1)[:, None]
    w = rng.normal(size=(n - 1, dim))
    w -= np.einsum("ij,ij->i", w, e)[:, None] * e
    kv, a, ke = rng.uniform(0.1, 5.0, n - 1), rng.uniform(0.0, 2.0, n - 1), rng.uniform(-1.0, 1.0, n - 1)
    C = np.array([kv[j] * np.outer(e[j], e[j]) + a[j] * (np.eye(dim) - np.outer(e[j], e[j]))
                  + ke[j] * np.outer(e[j], w[j]) for j in range(n - 1)])
    assert not np.allclose(C, np.transpose(C, (0, 2, 1)))
    mass, free = rng.uniform(0.5, 2.0, n), np.ones(n)
    free[0] = free[-1] = 0.0  # held nodes
    drag, k = 0.3, 0.7
    A = np.zeros((n * dim, n * dim))
    for i in range(n):
        blk = slice(i * dim, (i + 1) * dim)
        if not free[i]:
            A[blk, blk] = np.eye(dim)
            continue
        A[blk, blk] = mass[i] * (1 + k * drag) * np.eye(dim)
        for j, other in ((i - 1, i - 1), (i, i + 1)):  # segment j joins i and `other`
            if 0 <= j < n - 1:
                A[blk, blk] += k * C[j]
                if free[other]:
                    A[blk, other * dim:(other + 1) * dim] -= k * C[j]
    b = rng.normal(size=(n, dim))
    Dinv, Lf, x = np.zeros((n, dim, dim)), np.zeros((n, 2, dim, dim)), np.zeros((n, dim))
    scheme.factor(C, mass, free, drag, k, Dinv, Lf)
    scheme.solve(C, free, k, Dinv, Lf, b, x)
    assert np.allclose(x.ravel(), np.linalg.solve(A, b.ravel()), rtol=1e-12, atol=1e-12)


def test_phases_with_physics_terms_run_on_ida():
    """IMEX knows gravity and the linear drag only: a field, a fluid or a seabed must not be integrated without them."""
    base = {"string": {"stiffness": 50.0}, "mesh": {"segments": 10},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}},
            "run": {"t_end": 0.2, "output_interval": 0.1}}
    extras = [{"fields": [{"kind": "uniform", "force": [0.3, 0.0]}]},
              {"fluid": {"density": 0.5}, "string": {"stiffness": 50.0, "diameter": 0.1}},
              {"seabed": {"depth": 0.3}}]
    for extra in extras:
        case = load_case({**base, **extra})
        ds = simulate(case, None).dataset()
        assert ds.attrs["method"] == "ida", extra
        with pytest.raises(CaseError, match="run.method"):
            simulate(case.updated({"run.method": "imex"}), None)
    plain = simulate(load_case(base), None).dataset()
    assert plain.attrs["method"].startswith("imex")


def test_a_shifted_line_takes_the_same_steps():
    """Moving the whole release far from the origin moves its run with it: the same attempts, the same motion.

    The error control measures positions against the line's length, not
    against each coordinate (with a tolerance relative to the coordinates,
    the shifted run took 226 attempts against 239 and moved 2.5e-7 l
    differently). Round-off in the shifted coordinates (1e4 m) is all that
    may differ.
    """

    def run(offset):
        case = load_case({
            "string": {"length": L, "density": LAM, "stiffness": EA, "compression": "slack"},
            "gravity": {"g": G}, "mesh": {"segments": 20},
            "ends": {"a": {"kind": "fixed", "position": [offset, -offset]},
                     "b": {"kind": "fixed", "position": [CHORD + offset, -offset]}},
            "initial": {"shape": "straight"},
            "run": {"t_end": 2.0, "output_interval": 0.1, "method": "imex", "rtol": 1e-4, "atol": 1e-9,
                    "stop_when_settled": False},
        })
        res = simulate(case, None)
        ds = res.dataset()
        return res.stats["solver_steps"], np.stack([ds.x.values - offset, ds.z.values + offset], axis=-1)

    steps, xz = run(0.0)
    shifted_steps, shifted = run(1e4)
    assert shifted_steps == steps
    assert np.max(np.abs(shifted - xz)) <= 1e-9 * L


def _kernel_line(dim, seed, speed):
    """The 12-segment benchmark line (transverse lag on) at a random state with slack and taut segments:
    ``chain, r, v``, the kernel's parameters and each segment's branch (taut where stretched)."""
    from catenaria.imex.forces import rhs_parameters

    end_b = [CHORD, 0.0] if dim == 2 else [CHORD, 5.0, 0.0]
    case = load_case({
        "string": {"length": L, "density": LAM, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": G}, "mesh": {"segments": 12},
        "ends": {"a": {"kind": "fixed", "position": [0.0] * dim}, "b": {"kind": "fixed", "position": end_b}},
        "damping": {"transverse_ratio": 0.05}, "initial": {"shape": "straight"},
    })
    chain = Chain.from_case(case)
    r, v = random_line(chain, dim, [0.9, 1.0005, 1.002], np.random.default_rng(seed), speed=speed)
    taut = (np.linalg.norm(np.diff(r, axis=0), axis=1) > chain.h).astype(float)
    return chain, r, v, rhs_parameters(chain, case.gravity, 0.0), taut


def _residual_force(chain, r, v):
    """The net force on every node at ``r, v``: ``-`` the velocity rows of :meth:`Chain.residual` (at rest)."""
    lay = chain.layout
    y = np.zeros(lay.size)
    B = lay.blocks(y)
    B[:, lay.r], B[:, lay.v] = r, v
    res = np.zeros(lay.size)
    chain.residual(0.0, y, np.zeros(lay.size), res)
    return -lay.blocks(res)[:, lay.v]


@pytest.mark.parametrize("dim", [2, 3])
def test_chain_forces_are_the_chains_forces(dim):
    """The scheme's force kernel equals the chain's residual; its blocks are the residual's derivatives.

    Positions with taut and slack segments, moving nodes, Kelvin-Voigt and
    the transverse lag on, each segment on the law's own branch: the net
    force is ``-`` the residual's velocity rows; ``C_j`` its response to the
    next node's velocity (exact: linear in the velocities); ``K_j`` at rest
    its response to the next node's position (central differences).
    """
    from catenaria.imex.forces import chain_forces

    chain, r, v, P, taut = _kernel_line(dim, 3, 1.0)
    free = chain.free_nodes.astype(bool)

    def kernel(r, v):
        F, Fd = np.zeros(r.shape), np.zeros(r.shape)
        el, C, K = np.zeros(chain.N), np.zeros((chain.N, dim, dim)), np.zeros((chain.N, dim, dim))
        chain_forces(np.ascontiguousarray(r), np.ascontiguousarray(v), taut, P, F, Fd, el, C, K, True)
        return F, Fd, el, C, K

    F, Fd, el, C, K = kernel(r, v)
    scale = EA / 100
    assert np.allclose(F[free], _residual_force(chain, r, v)[free], rtol=1e-12, atol=1e-12 * scale)
    assert np.array_equal(el > 0, taut > 0)
    # the damping part: the force minus its value at rest (drag and the segment dampers are linear in v)
    assert np.allclose(Fd[free], (_residual_force(chain, r, v) - _residual_force(chain, r, 0 * v))[free], rtol=1e-9,
                       atol=1e-9 * scale)
    F0, _, _, C, K = kernel(r, 0 * v)
    for j in range(1, chain.N):  # node j free: its force responds to node j + 1 through segment j alone
        for q in range(dim):
            dv, dr = np.zeros_like(v), np.zeros_like(r)
            dv[j + 1, q], dr[j + 1, q] = 1e-3, 1e-9
            column = (_residual_force(chain, r, dv) - _residual_force(chain, r, 0 * v))[j] / 1e-3
            assert np.allclose(column, C[j, :, q], rtol=1e-9, atol=1e-9 * float(np.max(np.abs(C)))), (j, q)
            column = (_residual_force(chain, r + dr, 0 * v) - _residual_force(chain, r - dr, 0 * v))[j] / 2e-9
            assert np.allclose(column, K[j, :, q], rtol=1e-5, atol=1e-5 * float(np.max(np.abs(K)))), (j, q)
    assert np.any(C[:, 0, 0] == 0.0) and np.any(C[:, 0, 0] > 0.0)  # both kinds of segment were met


@pytest.mark.parametrize("dim", [2, 3])
def test_stiffness_blocks_carry_the_rotation_terms(dim):
    """While the line moves, ``K_j`` is the residual's position derivative but for the one term it leaves out.

    Central differences of the chain's residual (independent of the kernel)
    in the next node's position, at random positions (taut and slack
    segments) and velocities: ``K_j`` must equal them up to the transverse
    lag coefficient's length derivative ``(tau_t SE / h - a_j) / L_j w e^T``
    (``w`` the transverse velocity difference), which the W-method step
    leaves out (:func:`catenaria.imex.forces._rotation_stiffness`). The
    rotation terms it carries are large here: the blocks without them
    (``T^+ / L`` across the segment) miss the differences by far more than
    the tolerance, which the test checks too.
    """
    from catenaria.imex.forces import chain_forces

    chain, r, v, P, taut = _kernel_line(dim, 5, 2.0)
    tau_t = chain._kdamp[1]

    F, Fd = np.zeros(r.shape), np.zeros(r.shape)
    el, C, K = np.zeros(chain.N), np.zeros((chain.N, dim, dim)), np.zeros((chain.N, dim, dim))
    chain_forces(np.ascontiguousarray(r), np.ascontiguousarray(v), taut, P, F, Fd, el, C, K, True)
    missed_without = 0
    for j in range(1, chain.N):  # node j free: its force responds to node j + 1 through segment j alone
        d, u = r[j + 1] - r[j], v[j + 1] - v[j]
        Lj = float(np.linalg.norm(d))
        e = d / Lj
        w = u - (e @ u) * e
        T = EA * (Lj / chain.h[j] - 1.0)
        left_out = np.zeros((dim, dim))
        old = np.zeros((dim, dim))  # the blocks before the rotation terms: SE / h e e^T + T^+ / L (I - e e^T)
        if taut[j] > 0:
            a = tau_t * max(T, 0.0) / Lj
            left_out = (tau_t * EA / chain.h[j] - a) / Lj * np.outer(w, e)
            old = EA / chain.h[j] * np.outer(e, e) + max(T, 0.0) / Lj * (np.eye(dim) - np.outer(e, e))
        numeric = np.empty((dim, dim))
        for q in range(dim):
            dr = np.zeros_like(r)
            dr[j + 1, q] = 1e-7
            numeric[:, q] = (_residual_force(chain, r + dr, v) - _residual_force(chain, r - dr, v))[j] / 2e-7
        scale = float(np.max(np.abs(numeric)))
        assert np.allclose(K[j] + left_out, numeric, rtol=1e-5, atol=1e-5 * scale), j
        if taut[j] > 0 and not np.allclose(old + left_out, numeric, rtol=1e-3, atol=1e-3 * scale):
            missed_without += 1
    assert missed_without >= 2  # the rotation terms mattered on the taut segments met


def test_l_stable_on_a_stiff_linear_chain():
    """One step far beyond every time scale of a taut, weightless chain lands on its equilibrium (R(inf) = 0).

    The chain (EA = 5e7 N, 1 % pre-stretch, g = 0) starts displaced from its
    straight equilibrium along and across the line; the axial modes reach
    omega ~ 2e3 /s, Kelvin-Voigt's rates ~ 1e5 /s. A step of 1e5 s is
    ``|h lambda| > 1e5`` for all of them: an L-stable step damps each mode by
    ``|R(h lambda)| -> 0``, an A-stable one (trapezoidal rule: ``|R| -> 1``)
    would leave the displacement as it was.
    """
    from catenaria.imex import scheme
    from catenaria.imex.forces import rhs_parameters

    N, chord = 20, 1.01 * L
    case = load_case({
        "string": {"length": L, "density": LAM, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": 0.0}, "mesh": {"segments": N},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [chord, 0.0]}},
        "initial": {"shape": "straight"}, "run": {"method": "imex"},
    })
    chain = Chain.from_case(case)
    s = np.linspace(0.0, 1.0, N + 1)
    equilibrium = np.column_stack([chord * s, 0.0 * s])
    bump = np.sin(math.pi * s) * 1e-7 * L  # small: the chain is linear about its equilibrium
    r = equilibrium + np.column_stack([0.3 * bump * np.sin(3 * math.pi * s), bump])
    y, _ = chain.consistent_state(0.0, r, np.zeros_like(r))
    free = np.asarray(chain.free_nodes, float)
    h = 1e5
    scheme.advance(y, 0.0, h, h, 1.0, np.full(y.size, 1e30), h, 1, rhs_parameters(chain, case.gravity, 0.0),
                   chain._kidx, chain._kmass, free, np.zeros(4), np.full(N, -1.0))
    after = chain.layout.blocks(y)[:, chain.layout.r]
    assert np.max(np.abs(after - equilibrium)) <= 1e-3 * np.max(np.abs(r - equilibrium))


def test_a_law_that_carries_compression_is_one_branch(tmp_path):
    """compression = "spring": the compressed segments push, nothing is switched; imex agrees with IDA."""
    data = {"string": {"stiffness": 3.0, "compression": "spring"}, "mesh": {"segments": 12},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
            "initial": {"shape": "parabola"},
            "run": {"t_end": 2.0, "output_interval": 0.5, "rtol": 1e-9, "atol": 1e-12}}
    out = {}
    for method in ("ida", "imex"):
        data["run"]["method"] = method
        result, ds = run(load_case(data), tmp_path, f"{method}.nc")
        out[method] = positions(ds)
        if method == "imex":
            assert float(ds.segment_stretch.min()) < 1.0  # some segments are compressed: the case tests them
            assert result.stats["solver_imex_switches"] == 0
    assert np.max(np.abs(out["imex"] - out["ida"])) < 1e-7


@pytest.mark.parametrize("apart, located", [(1e-8, 1), (1e-5, 2)])
def test_crossings_within_a_fraction_of_an_impact_time_switch_together(apart, located):
    """Two slack segments draw taut ``apart`` seconds apart: one located switch for both, or one each.

    Weightless, undamped except Kelvin-Voigt, the middle node of a two-segment
    line flies straight until the first snap, so the crossing times are the
    closed form ``t_j = sqrt(h^2 - x_j^2) / V`` (``x_j`` the node's distance
    along the chord from end j). The impact time is ``m h / (EA tau)`` =
    0.01 s; at rtol 1e-6 the scheme switches together what crosses within
    1e-5 of it, 1e-7 s: 1e-8 s apart is one switch, 1e-5 s apart two.
    """
    from catenaria.imex import scheme
    from catenaria.imex.forces import rhs_parameters

    h, x, V = 1.0, 0.8, 1.0  # segment length, the node's distance from either end at the middle, its speed
    dx = apart / (x / (V * math.sqrt(h * h - x * x)) * 2)  # the node off the middle by dx: d(t1 - t0)/d(dx)
    t0, t1 = (math.sqrt(h * h - (x + dx) ** 2) / V, math.sqrt(h * h - (x - dx) ** 2) / V)
    assert t1 - t0 == pytest.approx(apart, rel=1e-3)
    case = load_case({
        "string": {"length": 2 * h, "density": 1.0, "stiffness": 1e4, "compression": "slack"},
        "gravity": {"g": 0.0}, "mesh": {"segments": 2},
        "damping": {"drag": 0.0, "internal": 0.01, "transverse": 0.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [2 * x, 0.0]}},
        "initial": {"shape": "straight"}, "run": {"method": "imex"},
    })
    chain = Chain.from_case(case)
    r = np.array([[0.0, 0.0], [x + dx, 0.0], [2 * x, 0.0]])
    y, _ = chain.consistent_state(0.0, r, np.array([[0.0, 0.0], [0.0, -V], [0.0, 0.0]]))
    stats, mask = np.zeros(4), np.full(2, -1.0)
    rtol = 1e-6
    t, _, status = scheme.advance(y, 0.0, t1 + 0.005, 0.0, rtol, absolute_tolerances(case, chain), math.inf, 10**5,
                                  rhs_parameters(chain, case.gravity, 0.0), chain._kidx, chain._kmass,
                                  np.asarray(chain.free_nodes, float), stats, mask)
    assert status == scheme.REACHED
    assert list(mask) == [1.0, 1.0]  # both taut
    assert stats[scheme.SWITCHES] == located
