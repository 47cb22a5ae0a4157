"""The surfaces' rows in the chain: Jacobian vs finite differences, compiled vs numpy, pattern, consistent start."""

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain
from catenaria.errors import CaseError

from test_chain import _case, _random_state, finite_difference_jacobian

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

CONFIGS = [
    ("elastic", "fixed", 2),
    ("elastic", "free", 3),
    ("redistribution", "fixed", 2),
    ("redistribution", "force", 3),
    ("elastic", "spring", 3),
]


def _surfaces(dim):
    """Two surfaces through the ends (0, ...) and (0.5, 0, ...): a bilateral one and a unilateral one, both rough."""
    if dim == 2:
        return [
            {"kind": "sphere", "centre": [0.25, -0.4], "radius": float(np.hypot(0.25, 0.4)), "friction": 0.3,
             "stick_speed": 0.05},
            {"kind": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0], "side": "outside", "friction": 0.5,
             "stick_speed": 0.02},
        ]
    A = [[0.3, 0.1, -0.2], [0.1, -0.4, 0.05], [-0.2, 0.05, 0.7]]
    return [
        # r.A r + b.r = 0 at r = (0.5, 0, 0): b_x = -0.5 A_xx
        {"kind": "quadric", "matrix": A, "vector": [-0.15, 0.8, 0.6], "constant": 0.0, "friction": 0.4,
         "stick_speed": 0.03},
        {"kind": "cylinder", "point": [0.25, 0.0, -0.5], "axis": [0.0, 1.0, 0.0],
         "radius": float(np.hypot(0.25, 0.5)), "side": "outside", "friction": 0.2, "stick_speed": 0.05},
    ]


def _chain(model, kind_b, dim, kernels="compiled", N=6):
    base = _case(model, kind_b, dim, "spring", N=N)
    case = load_case({**base.model_dump(mode="json", exclude_none=True), "surfaces": _surfaces(dim),
                      "run": {"kernels": kernels}})
    chain = Chain.from_case(case, surfaces=True)
    # some nodes on the unilateral surface, some off it
    chain.surfaces.active[::2, 1] = chain.surfaces.free[::2]
    return chain


def _state(chain, rng):
    y = _random_state(chain, rng)
    lay = chain.layout
    B = lay.blocks(y)
    for k in range(chain.surfaces.K):  # multipliers of both signs: the friction's |nu| on both branches
        B[:, lay.nu(k)] = rng.normal(scale=2.0, size=lay.nodes)
        B[:, lay.eta(k)] = rng.normal(scale=0.3, size=lay.nodes)
    return y


@pytest.mark.parametrize("model,kind_b,dim", CONFIGS)
def test_surface_jacobian_matches_finite_differences(model, kind_b, dim):
    chain = _chain(model, kind_b, dim)
    rng = np.random.default_rng(11)
    y = _state(chain, rng)
    yp = rng.normal(size=y.size)
    t, cj = 1.3, 3.7
    J = chain.jacobian_dense(t, y, cj)
    Jfd = finite_difference_jacobian(chain, t, y, yp, cj)
    scale = np.maximum(1.0, np.abs(Jfd))
    assert np.max(np.abs(J - Jfd) / scale) < 1e-6
    # the surfaces' columns are really exercised (reactions, friction, GGL term)
    lay = chain.layout
    cols = [n * lay.per_node + lay.nu(k) for n in range(lay.nodes) for k in range(2)]
    assert np.count_nonzero(Jfd[:, cols]) > 2 * lay.nodes


@needs_numba
@pytest.mark.parametrize("model,kind_b,dim", CONFIGS)
def test_compiled_surface_rows_match_numpy(model, kind_b, dim):
    ref, fast = _chain(model, kind_b, dim, "numpy", N=7), _chain(model, kind_b, dim, N=7)
    assert (ref.kernels, fast.kernels) == ("numpy", "compiled")
    rng = np.random.default_rng(5)
    for t in (1.3, 6.0):
        for _ in range(3):
            y = _state(ref, rng)
            yp = rng.normal(size=y.size)
            cj = float(rng.uniform(0.5, 50.0))
            a, b = np.full(y.size, np.nan), np.full(y.size, np.nan)
            ref.residual(t, y, yp, a)
            fast.residual(t, y, yp, b)
            assert np.all(np.isfinite(b)) and np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))
            Ja, Jb = ref.jacobian_blocks(t, y, cj), fast.jacobian_blocks(t, y, cj)
            assert np.max(np.abs(Ja - Jb)) <= 1e-12 * np.max(np.abs(Ja))


@pytest.mark.parametrize("model,kind_b,dim", CONFIGS[:3])
def test_surface_rows_stay_in_the_declared_pattern(model, kind_b, dim):
    chain = _chain(model, kind_b, dim, N=7)
    lay = chain.layout
    declared = np.zeros((lay.size, lay.size), bool)
    declared[chain._rows, chain._cols] = True
    rng = np.random.default_rng(2)
    y = _state(chain, rng)
    yp = rng.normal(size=y.size)
    base = np.zeros(y.size)
    chain.residual(0.7, y, yp, base)
    for k in range(y.size):
        for target in (y, yp):
            pert = target.copy()
            pert[k] += 1e-3
            out = np.zeros(y.size)
            chain.residual(0.7, *((pert, yp) if target is y else (y, pert)), out)
            assert not np.any((np.abs(out - base) > 1e-14) & ~declared[:, k])
    J = chain.jacobian_blocks(0.3, y, 2.0)
    outside = np.ones(J.size, bool)
    outside[lay.pattern_index()] = False
    assert not np.any(J.ravel()[outside])


@pytest.mark.parametrize("model,kind_b,dim", CONFIGS)
def test_consistent_start_is_on_the_surfaces_and_solves_the_residual(model, kind_b, dim):
    """Positions on the surfaces, velocities tangent, nu from the acceleration level: residual 0, g'' = 0."""
    chain = _chain(model, kind_b, dim, N=8)
    lay = chain.layout
    rng = np.random.default_rng(3)
    B = lay.blocks(_state(chain, rng))
    r = B[:, lay.r] * 0.5
    v = 0.1 * rng.normal(size=r.shape)
    if chain.redistribution:
        chain.length = 0.9  # a length the ends and the surfaces allow
    y, yp = chain.consistent_state(0.4, r, v)
    res = np.zeros(y.size)
    chain.residual(0.4, y, yp, res)
    assert np.max(np.abs(res)) < 1e-10
    Y = lay.blocks(y)
    rows = chain.surfaces
    assert rows.active[:, 0].sum() == rows.free.sum()  # the bilateral surface holds every free node
    assert chain.surface_defect(y) < 1e-13
    # the acceleration-level constraint: d/dt (G . v) = 0 along (y, y') on every held node
    eps = 1e-6
    for k, surf in enumerate(rows.surfaces):
        on = rows.active[:, k]
        if not on.any():
            continue
        gv = [np.einsum("ij,ij->i", surf.gradient(lay.blocks(z)[:, lay.r]), lay.blocks(z)[:, lay.v])[on]
              for z in (y - eps * yp, y + eps * yp)]
        assert np.max(np.abs(gv[1] - gv[0]) / (2 * eps)) < 1e-6
        # a unilateral surface holds only nodes it pushes
        if surf.side == "outside":
            assert np.all(Y[on, lay.nu(k)] >= 0.0)


def test_layout_of_surfaces_appends_two_slots_each():
    from catenaria.discretisation.layout import StateLayout

    for dim, red in [(2, False), (3, True)]:
        base, lay = StateLayout(5, dim, red), StateLayout(5, dim, red, 2)
        assert lay.per_node == base.per_node + 4
        assert [lay.nu(0), lay.eta(0), lay.nu(1), lay.eta(1)] == list(range(base.per_node, base.per_node + 4))
        assert lay.bandwidth() == (base.bandwidth()[0] + 4, base.bandwidth()[1] + 4)


def test_a_chain_that_would_drop_the_surface_rows_is_refused():
    """Statics and modes build theirs from ``without_surfaces``; any other caller must take the rows."""
    case = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "fixed", "position": [0.8, 0.0]}},
                      "surfaces": [{"kind": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0],
                                    "side": "outside"}]})
    with pytest.raises(CaseError, match="surfaces"):
        Chain.from_case(case)
