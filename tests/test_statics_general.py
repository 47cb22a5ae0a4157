"""The quadrature end-force family (statics/general.py) against closed forms and independent quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from catenaria.statics import closed_forms as cf
from catenaria.statics import general

# a rope-like table: soft at first, stiffening (strain, tension), in units of w l = 1
STRAIN = np.array([0.0, 0.02, 0.05, 0.08])
TENSION = np.array([0.0, 0.1, 0.6, 1.6])


def table_response(strain=STRAIN, tension=TENSION) -> general.Response:
    """Inverse of the piecewise-linear table, extrapolated with the last slope (written here, not imported)."""
    slope = np.diff(tension) / np.diff(strain)

    def stretch(T):
        T = np.asarray(T, dtype=float)
        inside = np.interp(T, tension, strain)
        beyond = strain[-1] + (T - tension[-1]) / slope[-1]
        return 1.0 + np.where(T > tension[-1], beyond, inside)

    def compliance(T):
        i = np.clip(np.searchsorted(tension, np.asarray(T, dtype=float), side="right") - 1, 0, slope.size - 1)
        return 1.0 / slope[i]

    return general.Response(stretch, compliance, tuple(tension[1:-1]) + (float(tension[-1]),))


@pytest.mark.parametrize("SE", [0.1, 1.0, 10.0, 1e4])
@pytest.mark.parametrize("F", [(0.01, 0.4), (1e-6, 0.5), (0.3, -0.2), (2.0, 3.0), (0.0, 0.3), (0.0, 0.0),
                               (1e-9, 0.7), (5.0, 0.5), (-0.4, 1.2)])
def test_linear_response_reproduces_the_closed_form_family(SE, F):
    s = np.linspace(0.0, 1.0, 97)
    ref = cf.end_force_shape(s, 1.0, 1.0, SE, *F)
    got = general.shape(general.Response.linear(SE), s, 1.0, 1.0, *F)
    np.testing.assert_allclose(got.x, ref.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.z, ref.z, rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.stretch, ref.stretch, rtol=1e-15)
    if F[0] != 0.0 and abs(F[0]) > 1e-7:
        r_end, jac = general.end_position_and_jacobian(general.Response.linear(SE), 1.0, 1.0, *F)
        r_ref, j_ref, _ = cf.end_position_and_jacobian(1.0, 1.0, SE, *F, "elastic")
        np.testing.assert_allclose(r_end, r_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(jac, j_ref, rtol=1e-11, atol=1e-12 * np.abs(j_ref).max())


def test_redistribution_response_and_force_norm_integral():
    F, SE = (0.2, 0.7), 0.6
    theta = cf.redistribution_theta(1.0, 1.0, SE, *F)
    s = np.linspace(0.0, 1.0, 41)
    ref = cf.redistribution_end_force(s, 1.0, 1.0, SE, *F)
    got = general.shape(general.Response.linear(SE, theta), s, 1.0, 1.0, *F)
    np.testing.assert_allclose(np.stack([got.x, got.z]), np.stack([ref.x, ref.z]), rtol=0, atol=1e-14)
    assert general.force_norm_integral(1.0, 1.0, *F) == pytest.approx(cf.force_norm_integral(1.0, 1.0, *F),
                                                                      rel=1e-14)


def test_weightless_family_is_straight_along_the_force():
    resp = table_response()
    got = general.shape(resp, np.linspace(0.0, 2.0, 5), 2.0, 0.0, 0.3, 0.4)
    stretch = float(resp.stretch(np.array(0.5)))
    np.testing.assert_allclose(got.x, 0.6 * stretch * np.linspace(0.0, 2.0, 5), rtol=1e-14)
    np.testing.assert_allclose(got.z, 0.8 * stretch * np.linspace(0.0, 2.0, 5), rtol=1e-14)


def test_table_hanging_is_the_integral_of_the_strain():
    """Hanging (F = 0): z(l) = -(1/w) int_0^{w l} stretch(T) dT, exact by the trapezoid rule on the table."""
    resp = table_response()
    for w in (0.5, 1.0, 3.0):  # w l = 3 is beyond the table (linear extrapolation)
        T = np.unique(np.concatenate([TENSION[TENSION < w], [w]]))
        exact = -np.trapezoid(resp.stretch(T), T) / w
        got = general.end_position(resp, 1.0, w, 0.0, 0.0)
        assert got[0] == 0.0
        assert got[1] == pytest.approx(exact, rel=1e-14)


@settings(max_examples=30, deadline=None)
@given(Fx=st.floats(1e-3, 3.0), Fz=st.floats(-1.0, 3.0), w=st.floats(0.2, 3.0))
def test_table_end_position_matches_adaptive_quadrature(Fx, Fz, w):
    """An independent adaptive quadrature (QUADPACK, breakpoints at the vertex and the table kinks)."""
    resp, l = table_response(), 1.0

    def r_s(s: float, i: int) -> float:
        N = np.array([Fx, Fz - w * (l - s)])
        n = math.hypot(*N)
        return float(resp.stretch(np.array(n))) * N[i] / n

    pts = [l - Fz / w]
    for T in TENSION:
        if T > Fx:
            a = math.sqrt(T * T - Fx * Fx)
            pts += [l - (Fz - a) / w, l - (Fz + a) / w]
    pts = sorted(p for p in pts if 0.0 < p < l) or None
    ref = [quad(r_s, 0.0, l, args=(i,), points=pts, epsabs=1e-14, epsrel=1e-13, limit=400)[0] for i in (0, 1)]
    got = general.end_position(resp, l, w, Fx, Fz)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11)


@pytest.mark.parametrize("F", [(0.05, 0.4), (0.3, 1.1), (1.0, -0.3)])
def test_table_jacobian_is_the_derivative_of_the_end_position(F):
    resp = table_response()
    r_end, jac = general.end_position_and_jacobian(resp, 1.0, 1.0, *F)
    np.testing.assert_allclose(r_end, general.end_position(resp, 1.0, 1.0, *F), rtol=0, atol=1e-15)
    h = 1e-6
    fd = np.empty((2, 2))
    for j in range(2):
        dF = np.zeros(2)
        dF[j] = h
        fd[:, j] = (general.end_position(resp, 1.0, 1.0, *(F + dF))
                    - general.end_position(resp, 1.0, 1.0, *(F - dF))) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)
    assert jac[0, 1] == jac[1, 0] and np.all(np.linalg.eigvalsh(jac) > 0)  # symmetric positive definite


def test_table_stiffer_than_the_load_is_the_linear_law():
    """|N| below the first kink everywhere: the table is the linear law with its first slope."""
    strain, tension = np.array([0.0, 0.1, 0.2]), np.array([0.0, 10.0, 30.0])
    s = np.linspace(0.0, 1.0, 21)
    got = general.shape(table_response(strain, tension), s, 1.0, 1.0, 0.3, 0.6)
    ref = cf.end_force_shape(s, 1.0, 1.0, 100.0, 0.3, 0.6)
    np.testing.assert_allclose(np.stack([got.x, got.z]), np.stack([ref.x, ref.z]), rtol=0, atol=1e-14)


def test_breakpoints_resolve_the_vertex_and_the_kinks():
    edges = general.breakpoints(1.0, 1.0, 1e-3, 0.5, kinks=(0.2,))
    assert edges[0] == 0.0 and edges[-1] == 1.0 and np.all(np.diff(edges) > 0)
    # |N| = 0.2 at A = +-sqrt(0.2^2 - Fx^2): s = 0.5 +- 0.19999...
    a = math.sqrt(0.04 - 1e-6)
    assert np.min(np.abs(edges - (0.5 + a))) < 1e-15 and np.min(np.abs(edges - (0.5 - a))) < 1e-15
    # near the vertex s = 0.5 the subintervals are of the size Fx / w
    assert np.min(np.abs(edges - 0.5)) < 1e-3


# ------------------------------------------------------- whole cases (solve_static)
from catenaria.case import load_case  # noqa: E402
from catenaria.physics.laws import law_from_case  # noqa: E402
from catenaria.statics import solve_static  # noqa: E402


def law_case(stiffness, b=None, force=None, spring=None, a=(0.0, 0.0), mirrored=False, N=48, g=1.0):
    """A case whose end b is fixed at ``b``, forced by ``force``, on ``spring = (anchor, k)`` or free."""
    fixed = {"kind": "fixed", "position": list(a)}
    if b is not None:
        other = {"kind": "fixed", "position": list(b)}
    elif force is not None:
        other = {"kind": "force", "force": list(force)}
    elif spring is not None:
        other = {"kind": "spring", "position": list(spring[0]), "stiffness": spring[1]}
    else:
        other = {"kind": "free"}
    ends = {"a": other, "b": fixed} if mirrored else {"a": fixed, "b": other}
    return load_case({"string": {"stiffness": stiffness, "length": 1.3, "density": 0.7},
                      "gravity": {"g": g}, "ends": ends, "mesh": {"segments": N}})


CONFIGURATIONS = [
    {}, {"force": (0.01, 0.4)}, {"force": (-0.3, 0.7)}, {"force": (0.0, 0.3)}, {"force": (0.2, -0.5)},
    {"b": (0.6, 0.0)}, {"b": (0.7, 0.35)}, {"b": (0.3, -0.9)}, {"b": (1.6, -0.4)}, {"b": (0.0, 0.5)},
    {"b": (0.0, -0.8)}, {"b": (1e-9, -0.8)}, {"b": (0.4, 0.3, -0.2), "a": (0.0, 0.0, 0.0)},
    {"force": (0.1, -0.2, 0.3), "a": (0.0, 0.0, 0.0)}, {"b": (0.6, 0.1), "mirrored": True},
    {"force": (0.2, 0.3), "mirrored": True}, {"spring": ((0.8, 0.1), 2.0)}, {"spring": ((0.5, -0.2), 1e4)},
    {"spring": ((0.0, -0.9), 3.0)}, {"spring": ((0.4, 0.2, -0.6), 0.5), "a": (0.0, 0.0, 0.0)},
    {"spring": ((0.8, 0.1), 2.0), "mirrored": True}, {"b": (1.6, 0.3), "g": 0.0},
    {"spring": ((1.8, 0.3), 2.0), "g": 0.0},
]


@pytest.mark.parametrize("SE", [0.4, 3.0, 200.0])
@pytest.mark.parametrize("config", CONFIGURATIONS)
def test_linear_table_reproduces_the_closed_forms(SE, config):
    """A one-segment table is the linear law: the quadrature solver gives the closed forms to 1e-10."""
    ref = solve_static(law_case(SE, **config))
    sol = solve_static(law_case({"table": [[0.0, 0.0], [0.5, 0.5 * SE]]}, **config))
    assert ref.method == "closed_form" and sol.method == "quadrature"
    assert sol.configuration == ref.configuration
    scale = 1.0 + np.abs(ref.force_a).max() + np.abs(ref.force_b).max()
    np.testing.assert_allclose(sol.position, ref.position, rtol=0, atol=1e-10)
    np.testing.assert_allclose(sol.stretch, ref.stretch, rtol=0, atol=1e-10)
    np.testing.assert_allclose(sol.segment_stretch, ref.segment_stretch, rtol=0, atol=1e-10)
    np.testing.assert_allclose(sol.tension, ref.tension, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(sol.force_a, ref.force_a, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(sol.force_b, ref.force_b, rtol=0, atol=1e-10 * scale)


ROPE = {"table": [[0.0, 0.0], [0.02, 0.1], [0.05, 0.6], [0.08, 1.6]]}


@pytest.mark.parametrize("config", [c for c in CONFIGURATIONS if c.get("g", 1.0) > 0.0])
def test_table_solution_satisfies_the_law_and_the_ends(config):
    c = law_case(ROPE, **config)
    sol = solve_static(c)
    law = law_from_case(c)
    w, l = c.weight_per_length, c.string.length
    assert sol.method == "quadrature"
    # the law: T_el(stretch) = |N| at every node
    np.testing.assert_allclose(law.elastic_tension(sol.stretch), sol.tension, rtol=1e-12, atol=1e-14)
    # the internal force is N(s) = F_b + w (l - s) e_z (direction from the end force)
    F = sol.force_b
    N = F[None, :] - np.outer(w * (l - sol.s), np.eye(sol.dimension)[-1])
    np.testing.assert_allclose(np.linalg.norm(N, axis=1), sol.tension, rtol=1e-12, atol=1e-14)
    weight = np.zeros(sol.dimension)
    weight[-1] = w * l
    np.testing.assert_allclose(sol.force_a + sol.force_b, weight, rtol=0, atol=1e-13)
    a = np.asarray(config.get("a", (0.0, 0.0)))
    near, far = (sol.position[-1], sol.position[0]) if config.get("mirrored") else (sol.position[0],
                                                                                     sol.position[-1])
    np.testing.assert_allclose(near, a, atol=1e-15)
    if "b" in config:
        np.testing.assert_allclose(far, config["b"], rtol=0, atol=1e-12)
    if "spring" in config:
        p, k = config["spring"]
        force = sol.force_a if config.get("mirrored") else sol.force_b
        np.testing.assert_allclose(force, -k * (far - np.asarray(p)), rtol=0, atol=1e-10 * (1 + 1e-3 * k))
    # a soft rope sags more than the linear law with the table's largest slope
    if "b" in config and np.linalg.norm(config["b"]) < 1.3 and config["b"][0] > 0.1:
        stiff = solve_static(law_case(law.stiffness, **config))
        assert sol.position[:, -1].min() < stiff.position[:, -1].min()


def test_solve_static_samples_on_the_given_nodes():
    c = law_case(ROPE, b=(0.7, 0.35))
    s = 1.3 * np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(3).uniform(0.0, 1.0, 30)]))
    sol = solve_static(c, s)
    np.testing.assert_array_equal(sol.s, s)
    dense = solve_static(c, np.linspace(0.0, 1.3, 1301))
    # the same shape: the dense solution interpolated at s (quadratic interpolation error, 1e-6 scale)
    for j in range(2):
        np.testing.assert_allclose(np.interp(s, dense.s, dense.position[:, j]), sol.position[:, j], atol=1e-6)
    np.testing.assert_allclose(sol.position[-1], [0.7, 0.35], atol=1e-12)
    for bad in ([0.0, 0.5], [0.1, 1.3], [0.0, 0.8, 0.4, 1.3], [[0.0, 1.3]]):
        with pytest.raises(ValueError, match="s must increase"):
            solve_static(c, bad)


def test_statics_does_not_import_the_discretisation():
    import subprocess
    import sys

    code = ("import sys, catenaria.statics, catenaria.statics.general, catenaria.statics.verify; "
            "print([m for m in sys.modules if m.startswith('catenaria.discretisation')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
