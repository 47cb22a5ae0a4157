"""One consistency test for every physics term (:mod:`catenaria.physics.terms`), and the chain with fields.

For every term: its force is minus the gradient of its potential (where it
has one), its blocks and power gradients equal central differences, its
energy identity ``dU/dt + Q - P = -F . v`` holds along any motion, and its
compiled kernel equals its numpy reference. Then the chain that assembles
them: Jacobian vs finite differences, compiled vs numpy, with held ends.
"""

import numpy as np
import pytest

from catenaria.case import FieldSpec, GravitySpec, load_case
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain
from catenaria.physics.fields import CentralField, Rotation, UniformField
from catenaria.physics.fluid import MorisonDrag, PointDrag
from catenaria.physics.seabed import SeabedContact, SeabedFriction
from catenaria.physics.terms import Gravity, LinearDrag, NeighbourLoads, NeighbourTerm, NodeLoads, SegmentLoads
from catenaria.timefunctions import constant

from test_chain import _random_state

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

RAMP = {"type": "ramp", "start": [0.1, -0.2, 0.3], "end": [0.5, 0.4, -0.6], "t0": 0.0, "t1": 4.0}


def _timefunction(data, dim):
    from catenaria.case import FieldSpec

    data = dict(data, start=data["start"][:dim], end=data["end"][:dim])
    return FieldSpec(kind="uniform", force=data).force_function


def _terms(dim, n):
    """Every term kind, on random positive weights."""
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 2.0, n)
    terms = {
        "gravity-ramp": Gravity(w, GravitySpec(g=1.7, ramp_time=4.0)),
        "buoyancy": Gravity(-0.3 * w, GravitySpec(g=9.81)),
        "drag": LinearDrag(w, 0.8),
        "uniform": UniformField(w, constant([0.3, -0.1, 0.2][:dim])),
        "uniform-ramp": UniformField(w, _timefunction(RAMP, dim)),
        "central": CentralField(w, [0.2, -3.0, -4.0][:dim] if dim == 3 else [0.2, -5.0], constant([30.0])),
        "point-drag": PointDrag(w, _timefunction(RAMP, dim), dim),
    }
    terms["central-varying"] = CentralField(w, [0.2, -3.0, -4.0][:dim] if dim == 3 else [0.2, -5.0],
                                            FieldSpec(kind="central", centre=[0.0] * dim, mu={
                                                "type": "sine", "amplitude": [5.0], "frequency": 0.3}
                                            ).scalar_function("mu"))
    if dim == 3:
        terms["rotation"] = Rotation(w, [0.1, 0.2, -0.3], [0.3, -0.2, 1.0], constant([1.4]))
        terms["rotation-spin-up"] = Rotation(w, [0.1, 0.2, -0.3], [0.3, -0.2, 1.0], FieldSpec(
            kind="rotation", axis=[0.0, 0.0, 1.0], omega={"type": "sine", "amplitude": [1.2], "frequency": 0.4}
        ).scalar_function("omega"))
    normal = np.array([0.3, -0.2, 1.0][-dim:])
    normal = normal / np.linalg.norm(normal)
    terms["seabed"] = SeabedContact(w, normal, 0.2, 5.0, 0.7)
    h = rng.uniform(0.5, 2.0, n - 1)  # segment lengths: the friction sees the line's axis
    terms["seabed-friction"] = SeabedFriction(h, normal, 0.2, 5.0, 0.7, 0.4, 0.15, 0.3)
    terms["seabed-friction-isotropic"] = SeabedFriction(h, normal, 0.2, 5.0, 0.7, 0.4, 0.4, 0.3)
    terms["seabed-friction-axial-only"] = SeabedFriction(h, normal, 0.2, 5.0, 0.7, 0.0, 0.6, 0.3)
    return terms


CASES = [(dim, name) for dim in (2, 3) for name in _terms(dim, 2)]


def _state(dim, n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, dim)), rng.normal(size=(n, dim))


@pytest.mark.parametrize("dim,name", CASES)
def test_term_consistency(dim, name):
    n, t, eps = 5, 1.3, 1e-6
    term = _terms(dim, n)[name]
    r, v = _state(dim, n)
    L = term.loads(t, r, v)
    w = term.weight

    def fd(f, x, k, c):
        dx = np.zeros_like(x)
        dx[k, c] = eps
        return (f(x + dx) - f(x - dx)) / (2 * eps)

    # force = -grad U at rest, but for the part external agents power (dP/dv at rest: a spin-up's Euler force)
    if term.potential(t, r) is not None:
        rest = term.loads(t, r, np.zeros_like(v))
        at_rest = rest.force - rest.power_dv
        for k in range(n):
            for c in range(dim):
                grad = fd(lambda x: term.energy(t, x), r, k, c)
                assert abs(grad + at_rest[k, c]) <= 1e-7 * max(1.0, abs(grad))
    # blocks and gradients vs central differences (node i's loads depend on node i only, or also on its
    # neighbours' positions and, for its power and dissipation, on node i + 1: a NeighbourTerm)
    neighbours = isinstance(term, NeighbourTerm)
    if neighbours:
        NB = term.neighbour_loads(t, r, v)
        own_F = np.array([fd(lambda x: term.loads(t, x, v).force, r, k, c)[k] for k in range(n) for c in range(dim)])
        assert np.any(np.abs(own_F) > 1e-3)
        if dim == 3 and term.mu_a != term.mu_t:  # they see the axis (in 2D it is the plane's one direction)
            assert np.any(np.abs(NB.force_rm) > 1e-3) and np.any(np.abs(NB.force_rp) > 1e-3)
        for k in range(n):
            for c in range(dim):
                for wrt in (0, 1):
                    def loads(x, wrt=wrt):
                        return term.loads(t, x, v) if wrt == 0 else term.loads(t, r, x)
                    x = r if wrt == 0 else v
                    dF = fd(lambda x: loads(x).force, x, k, c)
                    dQ = fd(lambda x: loads(x).dissipation, x, k, c)
                    dP = fd(lambda x: loads(x).power, x, k, c)
                    want_F = np.zeros((n, dim))
                    want_F[k] = (L.force_dr if wrt == 0 else L.force_dv)[k, :, c]
                    if wrt == 0:  # node k's position moves its neighbours' forces (the chord)
                        if k + 1 < n:
                            want_F[k + 1] = NB.force_rm[k + 1, :, c]
                        if k > 0:
                            want_F[k - 1] = NB.force_rp[k - 1, :, c]
                    assert np.allclose(dF, want_F, rtol=1e-6, atol=1e-8)
                    want_Q, want_P = np.zeros(n), np.zeros(n)
                    want_Q[k] = (L.dissipation_dr if wrt == 0 else L.dissipation_dv)[k, c]
                    want_P[k] = (L.power_dr if wrt == 0 else L.power_dv)[k, c]
                    if k > 0:
                        want_Q[k - 1] = (NB.dissipation_rp if wrt == 0 else NB.dissipation_vp)[k - 1, c]
                        want_P[k - 1] = (NB.power_rp if wrt == 0 else NB.power_vp)[k - 1, c]
                    assert np.allclose(dQ, want_Q, rtol=1e-6, atol=1e-8)
                    assert np.allclose(dP, want_P, rtol=1e-6, atol=1e-8)
    for k in range(n) if not neighbours else ():
        for c in range(dim):
            for part, wrt in (("r", 0), ("v", 1)):
                def loads(x, wrt=wrt):
                    return term.loads(t, x, v) if wrt == 0 else term.loads(t, r, x)
                x = r if wrt == 0 else v
                dF = fd(lambda x: loads(x).force, x, k, c)
                dP = fd(lambda x: loads(x).power, x, k, c)
                dQ = fd(lambda x: loads(x).dissipation, x, k, c)
                block = L.force_dr if wrt == 0 else L.force_dv
                assert np.allclose(dF[k], block[k, :, c], rtol=1e-6, atol=1e-8)
                assert np.allclose(np.delete(dF, k, axis=0), 0.0)
                assert np.isclose(dP[k], (L.power_dr if wrt == 0 else L.power_dv)[k, c], rtol=1e-6, atol=1e-8)
                assert np.isclose(dQ[k], (L.dissipation_dr if wrt == 0 else L.dissipation_dv)[k, c],
                                  rtol=1e-6, atol=1e-8)
    # energy identity along r(t) = r + v t: dU/dt + Q - P = -F . v
    dU = (term.energy(t + eps, r + eps * v) - term.energy(t - eps, r - eps * v)) / (2 * eps)
    balance = dU + np.sum(L.dissipation) - np.sum(L.power) + np.sum(L.force * v)
    assert abs(balance) <= 1e-7 * max(1.0, np.sum(np.abs(L.force * v)))
    # dissipation is never negative
    assert np.all(L.dissipation >= 0.0)
    # compiled kernel = numpy reference (the chain's node-major state)
    if kernels.AVAILABLE:
        p = 2 * dim + 2
        idx = np.array([p, dim, 0, dim, 2 * dim, 2 * dim + 1, -1, -1, -1, -1, 0], dtype=np.int64)
        y = np.zeros(n * p)
        B = y.reshape(n, p)
        B[:, :dim], B[:, dim:2 * dim] = r, v
        acc = NodeLoads.zeros(n, dim)
        term.kernel(y, idx, w, np.asarray(term.parameters(t), float), True, *acc.arrays())
        for got, ref in zip(acc.arrays(), L.arrays()):
            assert np.allclose(got, ref, rtol=1e-13, atol=1e-13 * max(1.0, np.max(np.abs(ref))))
        if neighbours:
            nb = NeighbourLoads.zeros(n, dim)
            term.neighbour_kernel(y, idx, w, np.asarray(term.parameters(t), float), *nb.arrays())
            for got, ref in zip(nb.arrays(), NB.arrays()):
                assert np.allclose(got, ref, rtol=1e-13, atol=1e-13 * max(1.0, np.max(np.abs(ref))))


def _field_case(dim, kind_b="fixed", model="elastic", N=6, fields=None):
    zero = [0.0] * dim
    end_b = {"kind": kind_b}
    if kind_b in ("fixed", "spring"):
        end_b["position"] = [0.5] + [0.0] * (dim - 1)
    if kind_b == "spring":
        end_b["stiffness"] = 3.0
    if fields is None:
        fields = [{"kind": "uniform", "force": {**RAMP, "start": RAMP["start"][:dim], "end": RAMP["end"][:dim]}},
                  {"kind": "central", "centre": [0.1] * (dim - 1) + [-6.0], "mu": 40.0}]
        if dim == 3:
            fields.append({"kind": "rotation", "point": [0.0, 0.1, 0.0], "axis": [0.2, 0.0, 1.0], "omega": 1.3})
    return load_case({
        "string": {"model": model, "stiffness": 2.0},
        "mesh": {"segments": N},
        "gravity": {"g": 1.0, "ramp_time": 5.0},
        "fields": fields,
        "damping": {"drag": 0.7, "internal": 0.3, "transverse": 0.1},
        "ends": {"a": {"kind": "fixed", "position": zero,
                       "motion": {"type": "sine", "amplitude": [0.1] * dim, "frequency": 0.3}},
                 "b": end_b},
    })


CHAIN_CASES = [(2, "fixed", "elastic"), (3, "free", "elastic"), (3, "fixed", "redistribution"),
               (3, "spring", "elastic"), (2, "free", "redistribution")]


def _jacobian_error(chain, seed, state=_random_state):
    """Largest relative difference of the analytic Jacobian and central differences of the residual
    (at ``state(chain, rng)``)."""
    rng = np.random.default_rng(seed)
    y = state(chain, rng)
    yp = rng.normal(size=y.size)
    t, cj, eps = 1.3, 3.7, 1e-6
    J = chain.jacobian_dense(t, y, cj, yp)  # yp: the added mass's d(M(r) v')/dr

    def F(yy, yyp):
        out = np.zeros(y.size)
        chain.residual(t, yy, yyp, out)
        return out

    Jfd = np.zeros_like(J)
    for k in range(y.size):
        dy = np.zeros(y.size)
        dy[k] = eps
        Jfd[:, k] = (F(y + dy, yp) - F(y - dy, yp) + cj * (F(y, yp + dy) - F(y, yp - dy))) / (2 * eps)
    return np.max(np.abs(J - Jfd) / np.maximum(1.0, np.abs(Jfd)))


def _assert_compiled_equals_numpy(case, seed, state=_random_state):
    ref = Chain.from_case(case.updated({"run.kernels": "numpy"}))
    fast = Chain.from_case(case)
    rng = np.random.default_rng(seed)
    for t in (1.3, 6.0):
        y = state(ref, rng)
        yp = rng.normal(size=y.size)
        a, b = np.full(y.size, np.nan), np.full(y.size, np.nan)
        ref.residual(t, y, yp, a)
        fast.residual(t, y, yp, b)
        assert np.all(np.isfinite(b)) and np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))
        Ja, Jb = ref.jacobian_blocks(t, y, 2.5, yp), fast.jacobian_blocks(t, y, 2.5, yp)
        assert np.max(np.abs(Ja - Jb)) <= 1e-12 * np.max(np.abs(Ja))


@pytest.mark.parametrize("dim,kind_b,model", CHAIN_CASES)
def test_chain_with_fields_jacobian_matches_finite_differences(dim, kind_b, model):
    chain = Chain.from_case(_field_case(dim, kind_b, model))
    assert len(chain._extra) == (3 if dim == 3 else 2)
    assert _jacobian_error(chain, 2) < 1e-6


@needs_numba
@pytest.mark.parametrize("dim,kind_b,model", CHAIN_CASES)
def test_chain_with_fields_compiled_matches_numpy(dim, kind_b, model):
    _assert_compiled_equals_numpy(_field_case(dim, kind_b, model), 4)


def test_energy_diagnostics_include_the_fields():
    """The potential written as 'gravitational' is the sum of every term's energy."""
    case = _field_case(3, "free")
    chain = Chain.from_case(case)
    rng = np.random.default_rng(0)
    y = _random_state(chain, rng)
    r = chain.layout.blocks(y)[:, chain.layout.r]
    diag = chain.diagnostics(2.0, y)
    g = case.gravity.value(2.0)
    expected = g * np.sum(chain.mass * r[:, -1]) + sum(term.energy(2.0, r) for term in chain._extra)
    assert diag["gravitational"] == pytest.approx(expected, rel=1e-13)


def _morison(dim):
    return MorisonDrag(0.7, 0.2, _timefunction(RAMP, dim), dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_segment_term_consistency(dim):
    """Morison drag: blocks in the chord and the midpoint velocity vs central differences, F . u = -Q,
    F . U = P, and the compiled kernel equals the numpy reference."""
    N, t, eps = 4, 1.3, 1e-6
    term = _morison(dim)
    rng = np.random.default_rng(7)
    d, u = rng.normal(size=(N, dim)), rng.normal(size=(N, dim))
    F, F_d, F_u, P, P_d, P_u, Q, Q_d, Q_u = term.segment_loads(t, d, u)
    U = term.current.value(t)
    assert np.allclose(Q, -np.einsum("ij,ij->i", F, u - U), rtol=1e-13) and np.all(Q >= 0.0)
    assert np.allclose(P, F @ U, rtol=1e-13)
    for k in range(dim):
        dx = np.zeros((N, dim))
        dx[:, k] = eps
        for x, blocks, grads in ((0, (F_d, P_d, Q_d), None), (1, (F_u, P_u, Q_u), None)):
            plus = term.segment_loads(t, d + dx, u) if x == 0 else term.segment_loads(t, d, u + dx)
            minus = term.segment_loads(t, d - dx, u) if x == 0 else term.segment_loads(t, d, u - dx)
            for got, i in zip(blocks, (0, 3, 6)):
                fd = (plus[i] - minus[i]) / (2 * eps)
                ref = got[:, :, k] if got.ndim == 3 else got[:, k]
                assert np.allclose(fd, ref, rtol=1e-6, atol=1e-8)
    if kernels.AVAILABLE:
        p = 2 * dim + 2
        idx = np.array([p, dim, 0, dim, 2 * dim, 2 * dim + 1, -1, -1, -1, -1, 0], dtype=np.int64)
        r = np.concatenate([np.zeros((1, dim)), np.cumsum(d, axis=0)])
        v = np.zeros((N + 1, dim))
        for j in range(N):  # node velocities whose midpoints are u
            v[j + 1] = 2 * u[j] - v[j]
        y = np.zeros((N + 1) * p)
        B = y.reshape(N + 1, p)
        B[:, :dim], B[:, dim:2 * dim] = r, v
        acc = SegmentLoads.zeros(N, dim)
        term.kernel(y, idx, np.asarray(term.parameters(t), float), True, *acc.arrays())
        ref = term.loads(t, r, v)
        for got, want in zip(acc.arrays(), ref.arrays()):
            assert np.allclose(got, want, rtol=1e-12, atol=1e-13)


def _wet_case(dim, kind_b, model):
    case = _field_case(dim, kind_b, model)
    body = {"mass": 0.3, "volume": 0.1, "drag_area": 0.2} if kind_b != "fixed" else {}
    return case.updated({
        "string.diameter": 0.1,
        "fluid": {"density": 2.0, "current": {"type": "ramp", "start": [0.1] * dim,
                                              "end": [0.3] + [0.0] * (dim - 2) + [-0.2], "t1": 4.0}},
        "masses": [{"s": 0.5, "mass": 0.2, "volume": 0.05, "drag_area": 0.1}],
        **{f"ends.b.{k}": v for k, v in body.items()},
    })


@pytest.mark.parametrize("dim,kind_b,model", CHAIN_CASES)
def test_chain_in_a_fluid_jacobian_matches_finite_differences(dim, kind_b, model):
    chain = Chain.from_case(_wet_case(dim, kind_b, model))
    assert {t.name for t in chain.terms} >= {"morison", "point_drag"} and chain.inertia is not None
    assert _jacobian_error(chain, 6) < 1e-6


@needs_numba
@pytest.mark.parametrize("dim,kind_b,model", CHAIN_CASES)
def test_chain_in_a_fluid_compiled_matches_numpy(dim, kind_b, model):
    _assert_compiled_equals_numpy(_wet_case(dim, kind_b, model), 8)


@pytest.mark.parametrize("dim,name", CASES)
def test_term_force_alone_is_the_force_of_its_loads(dim, name):
    term = _terms(dim, 4)[name]
    r, v = _state(dim, 4, seed=3)
    assert np.allclose(term.force(0.7, r, v), term.loads(0.7, r, v).force, rtol=1e-14, atol=0.0)


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_added_mass_kernel_equals_its_numpy_reference(dim):
    from catenaria.physics.fluid import AddedMass

    N = 5
    rng = np.random.default_rng(9)
    inertia = AddedMass(rng.uniform(0.5, 1.5, N))
    r, v, a = rng.normal(size=(N + 1, dim)), rng.normal(size=(N + 1, dim)), rng.normal(size=(N + 1, dim))
    p = 2 * dim + 2
    idx = np.array([p, dim, 0, dim, 2 * dim, 2 * dim + 1, -1, -1, -1, -1, 0], dtype=np.int64)
    y, yp = np.zeros((N + 1) * p), np.zeros((N + 1) * p)
    y.reshape(N + 1, p)[:, :dim], y.reshape(N + 1, p)[:, dim:2 * dim] = r, v
    yp.reshape(N + 1, p)[:, dim:2 * dim] = a
    got = inertia.compiled(y, yp, idx, True)
    G, P, _ = inertia.inertia(r, v, a)
    want = (G, P) + tuple(inertia.blocks(r, v, a))
    for g, w in zip(got, want):
        assert np.allclose(g, w, rtol=1e-12, atol=1e-13)
