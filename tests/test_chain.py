"""The discretisation: analytic Jacobian vs finite differences, band structure, consistent starts."""

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.discretisation.chain import Chain, to_nodes
from catenaria.discretisation.layout import StateLayout

CONFIGS = [
    ("elastic", "free", 2, "spring"),
    ("elastic", "force", 3, "spring"),
    ("elastic", "fixed", 2, "slack"),
    ("redistribution", "fixed", 2, "spring"),
    ("redistribution", "force", 3, "spring"),
    ("redistribution", "free", 2, "spring"),
    # the end conditions and laws of the redesign: a spring end (moving anchor, dashpot),
    # a tabulated tension law (kinks at the table points), with and without slack
    ("elastic", "spring", 2, "spring"),
    ("elastic", "spring", 3, "slack"),
    ("redistribution", "spring", 2, "spring"),
    ("elastic", "fixed", 2, "table"),
    ("elastic", "spring", 3, "table-slack"),
    # the continuous tension-only law: its four branches (pulling or not, spring stretched or not)
    ("elastic", "fixed", 2, "tension_only"),
    ("elastic", "spring", 3, "tension_only"),
    ("elastic", "force", 2, "table-tension_only"),
]

#: a stiffening rope: strain-tension points (slopes 1.5, 2.5, 4)
TABLE = [[0.0, 0.0], [0.1, 0.15], [0.3, 0.65], [1.0, 3.45]]


def _case(model, kind_b, dim, compression, N=6):
    zero = [0.0] * dim
    end_b = {"kind": kind_b}
    if kind_b == "fixed":
        end_b["position"] = [0.5] + [0.0] * (dim - 1)
    if kind_b == "force":
        end_b["force"] = {"type": "sine", "amplitude": [0.01] + [0.02] * (dim - 2) + [0.4], "frequency": 0.2}
    if kind_b == "spring":
        end_b.update(position=[0.5] + [0.0] * (dim - 1), stiffness=3.0, damping=0.4,
                     motion={"type": "sine", "amplitude": [0.05] * dim, "frequency": 0.4})
    stiffness = 2.0
    if compression.startswith("table"):
        stiffness = {"table": TABLE}
        compression = compression.partition("-")[2] or "spring"
    return load_case({
        "string": {"model": model, "stiffness": stiffness, "compression": compression},
        "mesh": {"segments": N},
        "gravity": {"g": 1.0, "ramp_time": 5.0},
        "damping": {"drag": 0.7, "internal": 0.3, "transverse": 0.1},
        "ends": {"a": {"kind": "fixed", "position": zero,
                       "motion": {"type": "sine", "amplitude": [0.1] * dim, "frequency": 0.3}},
                 "b": end_b},
    })


def _random_state(chain, rng):
    lay = chain.layout
    y = rng.normal(size=lay.size)
    B = lay.blocks(y)
    s = np.linspace(0.0, 1.0, lay.nodes)
    B[:, lay.r] = s[:, None] * np.array([1.0] + [0.3] * (chain.dim - 1)) + 0.05 * rng.normal(size=(lay.nodes, chain.dim))
    # stretches on both sides of 1, so the slack branch is exercised too
    B[::2, lay.r] *= 0.8
    return y


@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_jacobian_matches_finite_differences(model, kind_b, dim, compression):
    case = _case(model, kind_b, dim, compression)
    chain = Chain.from_case(case)
    rng = np.random.default_rng(1)
    y = _random_state(chain, rng)
    yp = rng.normal(size=y.size)
    t, cj = 1.3, 3.7
    J = chain.jacobian_dense(t, y, cj)
    Jfd = finite_difference_jacobian(chain, t, y, yp, cj)
    scale = np.maximum(1.0, np.abs(Jfd))
    assert np.max(np.abs(J - Jfd) / scale) < 1e-6


def finite_difference_jacobian(chain, t, y, yp, cj, eps=1e-6):
    """``dF/dy + cj dF/dy'`` of ``chain.residual`` by central differences (dense)."""

    def F(yy, yyp):
        out = np.zeros(y.size)
        chain.residual(t, yy, yyp, out)
        return out

    Jfd = np.zeros((y.size, y.size))
    for k in range(y.size):
        dy = np.zeros(y.size)
        dy[k] = eps
        Jfd[:, k] = (F(y + dy, yp) - F(y - dy, yp)) / (2 * eps) + cj * (F(y, yp + dy) - F(y, yp - dy)) / (2 * eps)
    return Jfd


@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_residual_couples_exactly_the_declared_pattern(model, kind_b, dim, compression):
    """Perturbing one unknown changes only residual rows the pattern declares, and the band is tight."""
    case = _case(model, kind_b, dim, compression, N=9)
    chain = Chain.from_case(case)
    lay = chain.layout
    declared = np.zeros((lay.size, lay.size), bool)
    declared[chain._rows, chain._cols] = True
    rng = np.random.default_rng(2)
    y = _random_state(chain, rng)
    yp = rng.normal(size=y.size)
    base = np.zeros(y.size)
    chain.residual(0.7, y, yp, base)
    seen = np.zeros_like(declared)
    for k in range(y.size):
        for target in (y, yp):
            pert = target.copy()
            pert[k] += 1e-3
            out = np.zeros(y.size)
            args = (pert, yp) if target is y else (y, pert)
            chain.residual(0.7, *args, out)
            seen[np.abs(out - base) > 1e-14, k] = True
    assert not np.any(seen & ~declared)  # nothing outside the pattern
    rows, cols = np.nonzero(seen)
    assert (int(np.max(rows - cols)), int(np.max(cols - rows))) == lay.bandwidth()  # the band is used


@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_jacobian_writes_only_the_pattern(model, kind_b, dim, compression):
    case = _case(model, kind_b, dim, compression)
    chain = Chain.from_case(case)
    J = chain.jacobian_blocks(0.3, _random_state(chain, np.random.default_rng(4)), 2.0)
    outside = np.ones(J.size, bool)
    outside[chain.layout.pattern_index()] = False
    assert not np.any(J.ravel()[outside])


def test_bandwidth_formula():
    """The widest couplings: velocity rows to the neighbours' r and v (lower p + 2d - 1, upper p + d - 1)."""
    for dim, redis in [(2, False), (3, False), (2, True), (3, True)]:
        lay = StateLayout(10, dim, redis)
        p = lay.per_node
        assert lay.bandwidth() == (p + 2 * dim - 1, p + dim - 1)


@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_consistent_state_solves_the_residual(model, kind_b, dim, compression):
    case = _case(model, kind_b, dim, compression, N=8)
    chain = Chain.from_case(case)
    rng = np.random.default_rng(3)
    y0 = _random_state(chain, rng)
    B = chain.layout.blocks(y0)
    r, v = B[:, chain.layout.r], 0.1 * rng.normal(size=B[:, chain.layout.v].shape)
    y, yp = chain.consistent_state(0.4, r, v)
    if chain.redistribution:  # the constraint holds for the consistent state's own length
        r = chain.layout.blocks(y)[:, chain.layout.r]
        chain.length = float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))
        y, yp = chain.consistent_state(0.4, r, v)
    res = np.zeros(y.size)
    chain.residual(0.4, y, yp, res)
    assert np.max(np.abs(res)) < 1e-12
    if chain.redistribution:
        # the acceleration-level constraint holds: d/dt of sum(L') vanishes along (y, yp)
        eps = 1e-6
        lay = chain.layout
        y1, y2 = y - eps * yp, y + eps * yp
        seg1 = chain.segments(lay.blocks(y1)[:, lay.r], lay.blocks(y1)[:, lay.v])
        seg2 = chain.segments(lay.blocks(y2)[:, lay.r], lay.blocks(y2)[:, lay.v])
        assert abs(np.sum(seg2.rate) - np.sum(seg1.rate)) / (2 * eps) < 1e-6


@pytest.mark.parametrize("graded", [False, True])
def test_to_nodes_is_second_order(graded):
    errors = []
    for N in (20, 40):
        u = np.linspace(0, 1, N + 1)
        s = u**2 * (3 - 2 * u) if graded else u  # a smooth non-uniform map
        mid = 0.5 * (s[1:] + s[:-1])
        errors.append(np.max(np.abs(to_nodes(np.cos(3 * mid), np.diff(s)) - np.cos(3 * s))))
    assert 3.5 < errors[0] / errors[1] < 4.5
