"""The closed forms of catenaria.statics.closed_forms against independent truths.

The truths are the continuum equations themselves, checked by finite
differences of the returned positions (boundary conditions, stretch,
static equations), high-order quadrature (the length constraint), the
paper's own root equations, and limits (SE -> inf, F -> 0, Fx -> 0, w -> 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from catenaria.errors import NoEquilibrium
from catenaria.statics import closed_forms as cf

# (l, w, SE, Fx, Fz): vertex inside the string, vertex beyond an end, negative Fx, end pushed down
END_FORCES = [
    (1.0, 1.0, 2.0, 0.3, 0.4),
    (2.0, 0.7, 5.0, 0.2, 1.7),
    (1.5, 1.3, 3.0, -0.4, 0.6),
    (1.0, 1.0, 4.0, 0.5, -0.3),
    (1.0, 1.0, 0.28, 0.01, 0.4),  # the paper's figures 5 and 8
]


def _shape(model: str, s, l, w, SE, Fx, Fz) -> cf.PlanarShape:
    if model == "elastic":
        return cf.elastic_end_force(s, l, w, SE, Fx, Fz)
    return cf.redistribution_end_force(s, l, w, SE, Fx, Fz)


def _position(shape_fn, s: np.ndarray) -> np.ndarray:
    sh = shape_fn(np.asarray(s, dtype=float))
    return np.stack([sh.x, sh.z], axis=-1)


def _r_s(shape_fn, s: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central difference of the positions (the forms are analytic past the ends)."""
    s = np.asarray(s, dtype=float)
    p = [_position(shape_fn, s + k * h) for k in (-2, -1, 1, 2)]
    return (p[0] - 8.0 * p[1] + 8.0 * p[2] - p[3]) / (12.0 * h)


def _fd_step(l: float, w: float, Fx: float) -> float:
    """Finite-difference step well inside the smallest length scale (``|Fx|/w`` at the vertex)."""
    return 1e-3 * min(l, abs(Fx) / w) if Fx else 1e-3 * l


def _internal_force_fd(shape_fn, s, SE, theta, h):
    """``SE (1 - (1+Theta)/|r_s|) r_s`` with ``r_s`` from finite differences."""
    rs = _r_s(shape_fn, s, h)
    norm = np.linalg.norm(rs, axis=-1, keepdims=True)
    return SE * (1.0 - (1.0 + theta) / norm) * rs


def _vertex_points(l: float, w: float, Fx: float, Fz: float) -> list[float] | None:
    """Breakpoints for quad around the vertex ``A = 0``, where ``|N|`` bends on the scale ``|Fx|/w``."""
    vertex = l - Fz / w
    pts = [vertex + k * abs(Fx) / w for k in (-100, -10, -1, 0, 1, 10, 100)]
    pts = [p for p in pts if 0.0 < p < l]
    return pts or None


# ---------------------------------------------------------------- hanging
@pytest.mark.parametrize("l, w, SE", [(1.0, 1.0, 0.5), (1.0, 1.0, 4.0), (2.5, 0.6, 1.3)])
def test_hanging_forms_are_the_end_force_family_with_zero_force(l, w, SE):
    s = np.linspace(0.0, l, 41)
    for paper, family in (
        (cf.elastic_hanging(s, l, w, SE), cf.elastic_end_force(s, l, w, SE, 0.0, 0.0)),
        (cf.redistribution_hanging(s, l, w, SE), cf.redistribution_end_force(s, l, w, SE, 0.0, 0.0)),
    ):
        np.testing.assert_allclose(family.z, paper.z, rtol=0, atol=1e-14 * l)
        np.testing.assert_array_equal(family.x, 0.0)
        np.testing.assert_allclose(family.stretch, paper.stretch, rtol=1e-14)
        np.testing.assert_allclose(family.tension, paper.tension, rtol=1e-14)
        assert family.theta == pytest.approx(paper.theta, rel=1e-14)


@pytest.mark.parametrize("l, w, SE", [(1.0, 1.0, 0.6), (2.0, 0.5, 3.0)])
def test_hanging_free_end_stretch(l, w, SE):
    el = cf.elastic_hanging(np.array([l]), l, w, SE)
    re = cf.redistribution_hanging(np.array([l]), l, w, SE)
    assert el.stretch[0] == pytest.approx(1.0, abs=1e-15)
    assert re.stretch[0] == pytest.approx(1.0 + re.theta, abs=1e-15)
    assert re.theta == pytest.approx(-w * l / (2 * SE), rel=1e-15)
    # the wire keeps its length: it ends at depth exactly l
    assert cf.redistribution_hanging(np.array([l]), l, w, SE).z[0] == pytest.approx(-l, abs=1e-15)


# ------------------------------------------------------- end-force family
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_force_boundary_condition_at_the_forced_end(model, l, w, SE, Fx, Fz):
    def fn(s):
        return _shape(model, s, l, w, SE, Fx, Fz)

    theta = fn(np.array([0.0])).theta
    force = _internal_force_fd(fn, np.array([l]), SE, theta, h=_fd_step(l, w, Fx))[0]
    np.testing.assert_allclose(force, [Fx, Fz], rtol=0, atol=1e-9 * max(1.0, SE))
    assert fn(np.array([0.0])).x[0] == 0.0 and fn(np.array([0.0])).z[0] == 0.0


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_stretch_is_the_norm_of_the_tangent(model, l, w, SE, Fx, Fz):
    def fn(s):
        return _shape(model, s, l, w, SE, Fx, Fz)

    s = np.linspace(0.0, l, 57)
    rs = _r_s(fn, s, h=_fd_step(l, w, Fx))
    np.testing.assert_allclose(np.linalg.norm(rs, axis=1), fn(s).stretch, rtol=1e-8)


def _static_residual(fn, l, w, SE, theta, h):
    """Max of ``|d/ds[SE (1 - (1+Theta)/|r_s|) r_s] - (0, w)|`` with the O(h^2) grid stencil.

    ``r_s`` by differences at half steps, the force there, and its divergence
    at the nodes: the usual second-order discrete operator.
    """
    s = np.arange(0.1 * l, 0.9 * l + 0.5 * h, h)
    s_half = np.concatenate([s - 0.5 * h, s[-1:] + 0.5 * h])
    pos = _position(fn, np.concatenate([s_half - 0.5 * h, s_half[-1:] + 0.5 * h]))
    rs = np.diff(pos, axis=0) / h
    norm = np.linalg.norm(rs, axis=1, keepdims=True)
    force = SE * (1.0 - (1.0 + theta) / norm) * rs
    div = np.diff(force, axis=0) / h
    return np.abs(div - np.array([0.0, w])).max()


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_static_equations_hold_to_second_order(model, l, w, SE, Fx, Fz):
    """eq 24 (elastic) / eq 75 (redistribution): d/ds[SE (1 - (1+Theta)/|r_s|) r_s] = (0, w)."""

    def fn(s):
        return _shape(model, s, l, w, SE, Fx, Fz)

    theta = fn(np.array([0.0])).theta
    h = 20.0 * _fd_step(l, w, Fx)
    coarse, fine = (_static_residual(fn, l, w, SE, theta, hh) for hh in (h, 0.5 * h))
    assert coarse < 0.05 * w
    # second order: halving h divides the error by ~4 (down to the rounding floor)
    assert fine < coarse / 3.0 + 1e-8 * w * max(1.0, SE)


@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_redistribution_wire_keeps_its_length(l, w, SE, Fx, Fz):
    def stretch(s: float) -> float:
        return float(cf.redistribution_end_force(np.array([s]), l, w, SE, Fx, Fz).stretch[0])

    length, _ = quad(stretch, 0.0, l, points=_vertex_points(l, w, Fx, Fz), epsabs=1e-13, epsrel=1e-13, limit=200)
    assert length == pytest.approx(l, abs=1e-10)


@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_theta_matches_eq_94(l, w, SE, Fx, Fz):
    """eq 94 written out with logarithms, as in the paper."""
    A0 = Fz - w * l
    f2 = Fx * Fx
    paper = -(1.0 / (2 * SE * w * l)) * (
        f2 * math.log((Fz + math.hypot(Fx, Fz)) / (A0 + math.hypot(Fx, A0)))
        + Fz * math.hypot(Fx, Fz) - A0 * math.hypot(Fx, A0)
    )
    assert cf.redistribution_theta(l, w, SE, Fx, Fz) == pytest.approx(paper, rel=1e-10)


@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_tension_is_se_times_stretch_minus_rest(l, w, SE, Fx, Fz):
    s = np.linspace(0.0, l, 31)
    for sh in (cf.elastic_end_force(s, l, w, SE, Fx, Fz), cf.redistribution_end_force(s, l, w, SE, Fx, Fz)):
        np.testing.assert_allclose(sh.tension, SE * (sh.stretch - 1.0 - sh.theta), rtol=1e-12, atol=1e-14)
        Nx, Nz = cf.internal_force(s, l, w, Fx, Fz)
        np.testing.assert_allclose(sh.tension, np.hypot(Nx, Nz), rtol=1e-14)


@pytest.mark.parametrize("l, w, SE, Fx, Fz", END_FORCES)
def test_min_stretch_matches_dense_sampling(l, w, SE, Fx, Fz):
    sh = cf.redistribution_end_force(np.linspace(0.0, l, 200_001), l, w, SE, Fx, Fz)
    assert cf.min_stretch(l, w, SE, Fx, Fz, sh.theta) == pytest.approx(sh.stretch.min(), abs=1e-9)


def test_vertical_force_is_the_limit_of_small_horizontal_force():
    l, w, SE, Fz = 1.0, 1.0, 2.0, 0.4
    s = np.linspace(0.0, l, 51)
    for fn in (cf.elastic_end_force, cf.redistribution_end_force):
        exact = fn(s, l, w, SE, 0.0, Fz)
        near = fn(s, l, w, SE, 1e-12, Fz)
        assert np.all(np.isfinite(exact.x)) and np.all(np.isfinite(exact.z))
        np.testing.assert_allclose(near.z, exact.z, atol=1e-11)
        np.testing.assert_allclose(near.x, exact.x, atol=1e-10)
        # folded vertical string: down to the point A = 0, then up to the end
        assert exact.z.min() < exact.z[-1]


def test_negative_horizontal_force_mirrors_the_shape():
    l, w, SE, Fx, Fz = 1.0, 1.0, 1.5, 0.2, 0.3
    s = np.linspace(0.0, l, 33)
    def inextensible(s, l, w, SE, Fx, Fz):
        return cf.inextensible_end_force(s, l, w, Fx, Fz)

    for fn in (cf.elastic_end_force, cf.redistribution_end_force, inextensible):
        pos, neg = fn(s, l, w, SE, Fx, Fz), fn(s, l, w, SE, -Fx, Fz)
        np.testing.assert_allclose(neg.x, -pos.x, atol=1e-15)
        np.testing.assert_allclose(neg.z, pos.z, atol=1e-15)


def test_weightless_limit_is_straight():
    """For w -> 0 the family tends to a straight string along F; no 1/w cancellation."""
    l, SE, Fx, Fz = 1.0, 2.0, 0.3, 0.4
    s = np.linspace(0.0, l, 21)
    X0, Z0 = cf.unit_tangent_integral(s, l, 0.0, Fx, Fz)
    np.testing.assert_allclose(X0, 0.6 * s, atol=1e-15)
    np.testing.assert_allclose(Z0, 0.8 * s, atol=1e-15)
    X, Z = cf.unit_tangent_integral(s, l, 1e-9, Fx, Fz)
    # the weight bends the string by O(w l/|F|) ~ 2e-9
    np.testing.assert_allclose(X, X0, atol=1e-8)
    np.testing.assert_allclose(Z, Z0, atol=1e-8)
    # I = l |F| - (Fz/|F|) w l^2/2 + O(w^2): the first-order term survives the 1/w of the closed form
    assert cf.force_norm_integral(l, 1e-9, Fx, Fz) == pytest.approx(0.5 * l - 0.8 * 1e-9 * l * l / 2, rel=1e-13)


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("SE", [0.7, math.inf])
def test_end_position_jacobian_matches_finite_differences(model, SE):
    l, w = 1.2, 0.9
    F = np.array([0.25, 0.35])
    r0, jac, theta = cf.end_position_and_jacobian(l, w, SE, F[0], F[1], model)
    sh = _shape(model, np.array([l]), l, w, SE, F[0], F[1]) if not math.isinf(SE) else cf.inextensible_end_force(
        np.array([l]), l, w, F[0], F[1])
    np.testing.assert_allclose(r0, [sh.x[0], sh.z[0]], atol=1e-15)
    h = 1e-6
    fd = np.empty((2, 2))
    for j in range(2):
        dF = np.zeros(2)
        dF[j] = h
        rp = cf.end_position_and_jacobian(l, w, SE, *(F + dF), model)[0]
        rm = cf.end_position_and_jacobian(l, w, SE, *(F - dF), model)[0]
        fd[:, j] = (rp - rm) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(jac, jac.T, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------- SE -> infinity
def test_end_force_converges_to_inextensible_like_one_over_se():
    l, w, Fx, Fz = 1.0, 1.0, 0.01, 0.4
    s = np.linspace(0.0, l, 101)
    ref = cf.inextensible_end_force(s, l, w, Fx, Fz)
    for fn in (cf.elastic_end_force, cf.redistribution_end_force):
        errs = []
        for SE in (1e2, 1e3, 1e4):
            sh = fn(s, l, w, SE, Fx, Fz)
            errs.append(max(np.abs(sh.x - ref.x).max(), np.abs(sh.z - ref.z).max()))
        assert 8.0 < errs[0] / errs[1] < 12.0
        assert 8.0 < errs[1] / errs[2] < 12.0
        assert errs[2] < 1e-3


def test_both_fixed_converges_to_classical_catenary():
    l, w, d = 1.0, 1.0, 0.5
    s = np.linspace(0.0, l, 101)
    ref = cf.classical_catenary(s, l, w, d)
    for fn in (cf.elastic_both_fixed, cf.redistribution_both_fixed):
        errs = []
        for SE in (1e2, 1e3, 1e4):
            sh = fn(s, l, w, SE, d)
            errs.append(max(np.abs(sh.x - ref.x).max(), np.abs(sh.z - ref.z).max()))
        assert 8.0 < errs[0] / errs[1] < 12.0 and 8.0 < errs[1] / errs[2] < 12.0


# ------------------------------------------------ symmetric both-ends-fixed
def test_catenary_mu_solves_eq_43():
    for l, d in [(1.0, 0.5), (1.0, 0.999999), (3.0, 0.01)]:
        mu = cf.catenary_mu(l, d)
        assert mu * l / 2 == pytest.approx(math.sinh(mu * d / 2), rel=1e-12)


@pytest.mark.parametrize("SE", [0.5, 1.0, 3.0, 10.0])
def test_elastic_mu_solves_eq_39(SE):
    l, w, d = 1.0, 1.0, 0.5
    mu = cf.elastic_mu(l, w, SE, d)
    assert mu * l / 2 == pytest.approx(math.sinh(mu * d / 2 - w * l / (2 * SE)), rel=1e-12)


@pytest.mark.parametrize("SE", [0.138, 0.2, 0.25, 0.4, 5.0])
def test_redistribution_mu_solves_eq_86(SE):
    l, w, d = 1.0, 1.0, 0.5
    mu = cf.redistribution_mu(l, w, SE, d)
    sh = cf.redistribution_both_fixed(np.array([0.5 * l]), l, w, SE, d)
    c = 1.0 + sh.theta
    assert mu * l / 2 == pytest.approx(math.sinh(mu * d / (2 * c) - w * l / (2 * c * SE)), rel=1e-10)
    assert sh.stretch[0] > 0.0


def test_redistribution_mu_rejects_stiffness_below_threshold():
    with pytest.raises(NoEquilibrium):
        cf.redistribution_mu(1.0, 1.0, 0.13, 0.5)


@pytest.mark.parametrize("form, SE", [(cf.elastic_both_fixed, 0.5), (cf.elastic_both_fixed, 3.0),
                                      (cf.elastic_both_fixed, math.inf),
                                      (cf.redistribution_both_fixed, 0.138), (cf.redistribution_both_fixed, 0.4)])
def test_symmetric_forms_are_the_end_force_family(form, SE):
    """eq 39-41 / 86-89 equal eq 58-59 / 92-94 at F = (w/mu, w l/2), and reach (d, 0)."""
    l, w, d = 1.0, 1.0, 0.5
    s = np.linspace(0.0, l, 81)
    sym = form(s, l, w, SE, d)
    if form is cf.elastic_both_fixed:
        fam = cf.elastic_end_force(s, l, w, SE, w / sym.mu, 0.5 * w * l)
    else:
        fam = cf.redistribution_end_force(s, l, w, SE, w / sym.mu, 0.5 * w * l)
    np.testing.assert_allclose(fam.x, sym.x, atol=1e-13)
    np.testing.assert_allclose(fam.z, sym.z, atol=1e-13)
    np.testing.assert_allclose(fam.stretch, sym.stretch, rtol=1e-12)
    assert fam.theta == pytest.approx(sym.theta, rel=1e-12, abs=1e-15)
    assert (sym.x[0], sym.z[0]) == (pytest.approx(0.0, abs=1e-15), pytest.approx(0.0, abs=1e-15))
    assert sym.x[-1] == pytest.approx(d, abs=1e-12)
    assert sym.z[-1] == pytest.approx(0.0, abs=1e-12)


def test_symmetric_redistribution_length_by_quadrature():
    """The stretch (eq 81) integrated by quadrature gives l (the Theta of eq 87 is the length constraint)."""
    l, w, SE, d = 1.0, 1.0, 0.138, 0.5
    sym = cf.redistribution_both_fixed(np.array([0.0]), l, w, SE, d)
    mu, theta = sym.mu, sym.theta

    def stretch(s: float) -> float:  # eq 81 with the constants of eq 86-87
        return (w / (mu * SE)) * math.sqrt(1.0 + (mu * (s - 0.5 * l)) ** 2) + 1.0 + theta

    length, _ = quad(stretch, 0.0, l, epsabs=1e-13, epsrel=1e-13, limit=200)
    assert length == pytest.approx(l, abs=1e-10)
    assert sym.stretch[0] == pytest.approx(stretch(0.0), rel=1e-14)


# --------------------------------------------- inextensible, any two points
@settings(max_examples=60, deadline=None)
@given(
    r=st.floats(0.0, 0.995),
    angle=st.floats(-math.pi / 2, math.pi / 2),
    l=st.floats(0.2, 5.0),
    w=st.floats(0.1, 10.0),
)
def test_inextensible_catenary_through_two_points(r, angle, l, w):
    D, H = r * l * math.cos(angle), r * l * math.sin(angle)
    D = max(D, 0.0)
    Fx, Fz = cf.inextensible_end_force_between(l, w, D, H)
    end = cf.inextensible_end_force(np.array([l]), l, w, Fx, Fz)
    assert end.x[0] == pytest.approx(D, abs=1e-11 * l)
    assert end.z[0] == pytest.approx(H, abs=1e-11 * l)


@pytest.mark.parametrize("D", [0.0, 1e-16, 1e-9])
@pytest.mark.parametrize("H", [-0.7, 0.0, 0.4])
def test_inextensible_catenary_through_vertically_aligned_points(D, H):
    l, w = 1.0, 2.0
    Fx, Fz = cf.inextensible_end_force_between(l, w, D, H)
    end = cf.inextensible_end_force(np.array([l]), l, w, Fx, Fz)
    assert end.x[0] == pytest.approx(D, abs=1e-14)
    assert end.z[0] == pytest.approx(H, abs=1e-12)
    assert Fz == pytest.approx(0.5 * w * (l + H), abs=1e-6)  # the folded string's vertical force
