"""solve_static and threshold on whole cases: supports, balance, mirrors, 3-D, thresholds."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from catenaria.case import load_case
from catenaria.errors import CaseError, NoEquilibrium
from catenaria.statics import StaticSolution, solve_static, threshold
from catenaria.statics import closed_forms as cf

CASES = Path(__file__).resolve().parents[1] / "cases" / "paper"


def case(model="elastic", SE=1.0, a=(0.0, 0.0), b=None, force=None, free_a=False, l=1.0, lam=1.0, g=1.0,
         N=64, force_a=None):
    """A case with end a fixed at ``a`` and end b fixed at ``b``, forced by ``force`` or free."""
    fixed_a = {"kind": "fixed", "position": list(a)}
    if b is not None:
        end_b = {"kind": "fixed", "position": list(b)}
    elif force is not None:
        end_b = {"kind": "force", "force": list(force)}
    else:
        end_b = {"kind": "free"}
    ends = {"a": fixed_a, "b": end_b}
    if free_a or force_a is not None:  # mirror: the fixed end is b, at ``a``
        ends = {"a": {"kind": "force", "force": list(force_a)} if force_a is not None else {"kind": "free"},
                "b": fixed_a}
    return load_case({
        "string": {"model": model, "stiffness": SE, "length": l, "density": lam},
        "gravity": {"g": g},
        "ends": ends,
        "mesh": {"segments": N},
    })


def assert_balance(sol: StaticSolution, w: float, l: float, tol: float = 1e-12) -> None:
    weight = np.zeros(sol.dimension)
    weight[-1] = w * l
    np.testing.assert_allclose(sol.force_a + sol.force_b, weight, rtol=0, atol=tol * max(1.0, w * l))


def _vertex_points(l: float, w: float, Fx: float, Fz: float) -> list[float] | None:
    """Breakpoints for quad around the vertex ``A = 0``, where ``|N|`` bends on the scale ``|Fx|/w``."""
    vertex = l - Fz / w
    pts = [vertex + k * abs(Fx) / w for k in (-100, -10, -1, 0, 1, 10, 100)]
    pts = [p for p in pts if 0.0 < p < l]
    return pts or None


# ------------------------------------------------------------- basic layout
def test_solution_layout_and_metadata():
    sol = solve_static(case(b=(0.5, 0.0), N=40))
    assert sol.s.shape == (41,) and sol.position.shape == (41, 2)
    assert sol.stretch.shape == sol.tension.shape == (41,)
    assert sol.segment_stretch.shape == sol.segment_tension.shape == (40,)
    np.testing.assert_allclose(sol.s, np.linspace(0, 1, 41))
    assert sol.configuration == "both_fixed" and sol.method == "closed_form"
    assert math.isnan(solve_static(case()).mu) and math.isnan(solve_static(case(force=(0.1, 0.2))).mu)


# ------------------------------------------------------------------ hanging
@pytest.mark.parametrize("model, SE", [("elastic", 0.5), ("elastic", math.inf), ("redistribution", 0.6),
                                       ("redistribution", 0.5)])
def test_hanging_translated_matches_paper_form(model, SE):
    a = (0.3, 2.0)
    sol = solve_static(case(model, SE, a=a, N=50))
    l, w = 1.0, 1.0
    if math.isinf(SE):
        ref_z, ref_stretch, theta = -sol.s, np.ones_like(sol.s), 0.0
    else:
        form = cf.elastic_hanging if model == "elastic" else cf.redistribution_hanging
        ref = form(sol.s, l, w, SE)
        ref_z, ref_stretch, theta = ref.z, ref.stretch, ref.theta
    assert sol.configuration == "hanging"
    np.testing.assert_allclose(sol.position[:, 0], a[0], atol=1e-15)
    np.testing.assert_allclose(sol.position[:, 1], a[1] + ref_z, atol=1e-13)
    np.testing.assert_allclose(sol.stretch, ref_stretch, atol=1e-13)
    # free end: stretch 1 (elastic), 1 + Theta (redistribution); no force
    assert sol.stretch[-1] == pytest.approx(1.0 + theta, abs=1e-14)
    np.testing.assert_array_equal(sol.force_b, 0.0)
    np.testing.assert_allclose(sol.tension, w * (l - sol.s), atol=1e-14)
    assert_balance(sol, w, l)


def test_redistribution_hanging_below_threshold_raises():
    w, l = 2.0 * 0.8, 1.0
    with pytest.raises(NoEquilibrium) as err:
        solve_static(case("redistribution", 0.79, lam=2.0, g=0.8))
    assert err.value.threshold == w * l / 2
    assert "0.8" in str(err.value)
    solve_static(case("redistribution", w * l / 2, lam=2.0, g=0.8))  # the threshold itself is admissible


def test_hanging_threshold_is_half_the_weight():
    assert threshold(case("redistribution", 3.0, l=2.0, lam=0.5, g=3.0)) == 0.5 * (0.5 * 3.0) * 2.0
    assert threshold(case("elastic", 3.0, l=2.0, lam=0.5, g=3.0)) == 1.5  # model is taken as redistribution
    assert threshold(case("redistribution", 3.0, g=0.0)) == 0.0


# ------------------------------------------------------------------ end force
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("force", [(0.01, 0.4), (-0.3, 0.7), (0.0, 0.3), (0.2, -0.5), (0.0, 0.0)])
def test_end_force_case(model, force):
    SE = 1.5
    sol = solve_static(case(model, SE, a=(1.0, -1.0), force=force))
    ref = (cf.elastic_end_force if model == "elastic" else cf.redistribution_end_force)(
        sol.s, 1.0, 1.0, SE, *force)
    np.testing.assert_allclose(sol.position - [1.0, -1.0], np.stack([ref.x, ref.z], axis=1), atol=1e-14)
    np.testing.assert_allclose(sol.force_b, force, atol=1e-15)
    assert sol.theta == pytest.approx(ref.theta, abs=1e-15)
    assert_balance(sol, 1.0, 1.0)


def test_end_force_with_zero_force_is_hanging():
    for model in ("elastic", "redistribution"):
        hang, forced = solve_static(case(model, 0.7)), solve_static(case(model, 0.7, force=(0.0, 0.0)))
        np.testing.assert_allclose(forced.position, hang.position, atol=1e-15)
        np.testing.assert_allclose(forced.stretch, hang.stretch, atol=1e-15)


def test_end_force_threshold_is_exact():
    c = case("redistribution", 1.0, force=(0.01, 0.4))
    thr = threshold(c)
    sol = solve_static(c.updated({"string.stiffness": thr * (1 + 1e-9)}))
    assert 0.0 <= sol.extra["min_stretch"] < 1e-8
    with pytest.raises(NoEquilibrium) as err:
        solve_static(c.updated({"string.stiffness": thr * (1 - 1e-9)}))
    assert err.value.threshold == pytest.approx(thr)


# --------------------------------------------------------------- mirrors
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("force", [None, (0.2, 0.3)])
def test_mirror_case_is_the_reversed_solution(model, force):
    direct = solve_static(case(model, 0.9, a=(0.4, 0.1), force=force))
    mirror = solve_static(case(model, 0.9, a=(0.4, 0.1), free_a=force is None, force_a=force))
    np.testing.assert_allclose(mirror.position, direct.position[::-1], atol=1e-15)
    np.testing.assert_allclose(mirror.stretch, direct.stretch[::-1], atol=1e-15)
    np.testing.assert_allclose(mirror.segment_tension, direct.segment_tension[::-1], atol=1e-15)
    np.testing.assert_allclose(mirror.force_a, direct.force_b, atol=1e-15)
    np.testing.assert_allclose(mirror.force_b, direct.force_a, atol=1e-15)
    assert mirror.configuration == direct.configuration


# -------------------------------------------------------------- both fixed
@pytest.mark.parametrize("model, SE", [("elastic", 0.5), ("elastic", 3.0), ("elastic", math.inf),
                                       ("redistribution", 0.138), ("redistribution", 0.25),
                                       ("redistribution", math.inf)])
def test_general_solve_reproduces_symmetric_form(model, SE):
    l, w, d = 1.0, 1.0, 0.5
    sol = solve_static(case(model, SE, b=(d, 0.0), N=80))
    form = cf.elastic_both_fixed if model == "elastic" else cf.redistribution_both_fixed
    ref = form(sol.s, l, w, SE, d)
    assert sol.force_b[1] == pytest.approx(w * l / 2, abs=1e-12)
    assert sol.force_b[0] == pytest.approx(w / ref.mu, rel=1e-11)
    assert sol.mu == pytest.approx(ref.mu, rel=1e-11)
    assert sol.theta == pytest.approx(ref.theta, rel=1e-10, abs=1e-15)
    np.testing.assert_allclose(sol.position, np.stack([ref.x, ref.z], axis=1), atol=1e-11)
    np.testing.assert_allclose(sol.stretch, ref.stretch, atol=1e-10)
    np.testing.assert_allclose(sol.position[-1], [d, 0.0], atol=1e-12)
    assert_balance(sol, w, l)


@pytest.mark.parametrize("model, SE", [("elastic", 0.8), ("redistribution", 0.3), ("elastic", math.inf)])
def test_unequal_heights_are_continuous_with_equal_heights(model, SE):
    sym = solve_static(case(model, SE, b=(0.5, 0.0)))
    errs = []
    for H in (1e-3, 1e-4):
        sol = solve_static(case(model, SE, b=(0.5, H)))
        np.testing.assert_allclose(sol.position[-1], [0.5, H], atol=1e-12)
        errs.append(np.abs(sol.position - sym.position).max())
    # the shape depends smoothly on the height difference: the change is O(H)
    assert errs[0] < 10 * 1e-3 and 5.0 < errs[0] / errs[1] < 20.0


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("H", [-0.6, 0.0, 0.35])
def test_vertical_supports(model, H):
    SE = 0.8
    sol = solve_static(case(model, SE, a=(0.2, 0.0), b=(0.2, H)))
    np.testing.assert_allclose(sol.position[:, 0], 0.2, atol=1e-15)
    np.testing.assert_allclose(sol.position[-1], [0.2, H], atol=1e-13)
    assert_balance(sol, 1.0, 1.0)
    # continuity with a nearly vertical chord (Fx -> 0 limit)
    near = solve_static(case(model, SE, a=(0.2, 0.0), b=(0.2 + 1e-9, H)))
    np.testing.assert_allclose(near.position, sol.position, atol=1e-7)
    np.testing.assert_allclose(near.force_b, sol.force_b, atol=1e-7)


def test_appendix_a_geometry_gives_the_hanging_wire():
    """Supports at z = 0 and z = -l: the stretch is 1 + (w/SE)(l/2 - s) (eq 74, Appendix A)."""
    SE = 0.7
    sol = solve_static(case("redistribution", SE, b=(0.0, -1.0)))
    np.testing.assert_allclose(sol.stretch, 1.0 + (0.5 - sol.s) / SE, atol=1e-13)
    np.testing.assert_allclose(sol.position[-1], [0.0, -1.0], atol=1e-14)
    with pytest.raises(NoEquilibrium):
        solve_static(case("redistribution", 0.49, b=(0.0, -1.0)))
    assert threshold(case("redistribution", 1.0, b=(0.0, -1.0))) == 0.5


def test_elastic_chord_longer_than_length_and_weightless():
    sol = solve_static(case("elastic", 2.0, b=(1.3, -0.4)))
    np.testing.assert_allclose(sol.position[-1], [1.3, -0.4], atol=1e-13)
    assert sol.stretch.min() > 1.0
    straight = solve_static(case("elastic", 2.0, b=(1.2, 0.5), g=0.0))
    np.testing.assert_allclose(straight.stretch, 1.3, rtol=1e-14)
    np.testing.assert_allclose(straight.position[1:, 1] / straight.position[1:, 0], 0.5 / 1.2, rtol=1e-13)
    with pytest.raises(CaseError):
        solve_static(case("elastic", 2.0, b=(0.5, 0.0), g=0.0))


def test_inextensible_cannot_reach():
    with pytest.raises(CaseError, match="cannot reach"):
        solve_static(case("elastic", math.inf, b=(1.0, 0.0)))
    with pytest.raises(CaseError, match="cannot reach"):
        solve_static(case("elastic", math.inf, b=(0.8, 0.7)))
    with pytest.raises(CaseError):  # a straight non-vertical wire would need unbounded tension
        solve_static(case("redistribution", 1.0, b=(0.6, 0.8)))


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_tension_is_the_internal_force(model):
    SE = 0.9
    sol = solve_static(case(model, SE, b=(0.4, -0.2)))
    np.testing.assert_allclose(sol.tension, SE * (sol.stretch - 1.0 - sol.theta), rtol=1e-11)
    Fx, Fz = sol.force_b
    np.testing.assert_allclose(sol.tension, np.hypot(Fx, Fz - (1.0 - sol.s)), rtol=1e-14)
    inext = solve_static(case(model, math.inf, b=(0.4, -0.2)))
    np.testing.assert_allclose(inext.stretch, 1.0)
    Fx, Fz = inext.force_b
    np.testing.assert_allclose(inext.tension, np.hypot(Fx, Fz - (1.0 - inext.s)), rtol=1e-14)
    assert inext.tension.min() > 0


def test_segment_values_are_the_midpoint_values():
    sol = solve_static(case("redistribution", 0.4, b=(0.3, 0.1), N=10))
    ref = cf.redistribution_end_force(sol.s_mid, 1.0, 1.0, 0.4, *sol.force_b)
    np.testing.assert_allclose(sol.segment_stretch, ref.stretch, rtol=1e-14)
    np.testing.assert_allclose(sol.segment_tension, ref.tension, rtol=1e-14)


# ----------------------------------------------------------- property tests
SE_LOG = st.floats(-1.3, 3.0)


@settings(max_examples=60, deadline=None)
@given(se_log=SE_LOG, r=st.floats(0.0, 1.6), angle=st.floats(-math.pi, math.pi),
       shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5)), l=st.floats(0.3, 3.0), w=st.floats(0.2, 3.0))
def test_elastic_both_fixed_properties(se_log, r, angle, shift, l, w):
    b = (shift[0] + r * l * math.cos(angle), shift[1] + r * l * math.sin(angle))
    sol = solve_static(case("elastic", 10.0 ** se_log, a=shift, b=b, l=l, g=w))
    np.testing.assert_allclose(sol.position[0], shift, atol=1e-15)
    np.testing.assert_allclose(sol.position[-1], b, atol=1e-12 * max(1.0, l))
    assert_balance(sol, w, l)
    assert sol.stretch.min() >= 1.0 - 1e-15


@settings(max_examples=60, deadline=None)
@given(se_log=SE_LOG, r=st.floats(0.0, 0.97), angle=st.floats(-math.pi, math.pi), l=st.floats(0.3, 3.0))
def test_redistribution_both_fixed_properties(se_log, r, angle, l):
    SE = 10.0 ** se_log
    b = (r * l * math.cos(angle), r * l * math.sin(angle))
    try:
        sol = solve_static(case("redistribution", SE, b=b, l=l))
    except NoEquilibrium as err:
        assert err.threshold is not None and err.threshold > SE
        return
    np.testing.assert_allclose(sol.position[-1], b, atol=1e-12 * max(1.0, l))
    assert_balance(sol, 1.0, l)
    assert sol.extra["min_stretch"] >= 0.0 and sol.stretch.min() >= 0.0
    # the wire keeps its length: quadrature of the stretch of the solved planar force
    Fx, Fz = sol.extra["planar_force"]

    def stretch(s: float) -> float:
        return float(cf.redistribution_end_force(np.array([s]), l, 1.0, SE, Fx, Fz).stretch[0])

    length, _ = quad(stretch, 0.0, l, points=_vertex_points(l, 1.0, Fx, Fz), epsabs=1e-13, epsrel=1e-13, limit=200)
    assert length == pytest.approx(l, abs=1e-10 * l)


@settings(max_examples=40, deadline=None)
@given(model=st.sampled_from(["elastic", "redistribution"]), se_log=st.floats(-0.3, 2.0),
       r=st.floats(0.05, 0.95), elevation=st.floats(-1.4, 1.4), azimuth=st.floats(-math.pi, math.pi))
def test_three_dimensional_case_is_the_rotated_planar_one(model, se_log, r, elevation, azimuth):
    SE = 10.0 ** se_log
    D, H = r * math.cos(elevation), r * math.sin(elevation)
    a3 = (0.5, -0.2, 1.0)
    b3 = (a3[0] + D * math.cos(azimuth), a3[1] + D * math.sin(azimuth), a3[2] + H)
    try:
        planar = solve_static(case(model, SE, b=(D, H)))
    except NoEquilibrium:
        with pytest.raises(NoEquilibrium):
            solve_static(case(model, SE, a=a3, b=b3))
        return
    sol = solve_static(case(model, SE, a=a3, b=b3))
    e_h = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    expect = np.asarray(a3) + np.outer(planar.position[:, 0], e_h) + np.outer(planar.position[:, 1], [0, 0, 1])
    np.testing.assert_allclose(sol.position, expect, atol=1e-12)
    np.testing.assert_allclose(sol.position[-1], b3, atol=1e-12)
    np.testing.assert_allclose(sol.stretch, planar.stretch, atol=1e-12)
    assert_balance(sol, 1.0, 1.0)


def test_three_dimensional_end_force_and_hanging():
    force = (0.03, -0.04, 0.4)
    sol = solve_static(case("redistribution", 0.5, a=(1.0, 2.0, 3.0), force=force))
    planar = solve_static(case("redistribution", 0.5, force=(0.05, 0.4)))
    e_h = np.array([0.6, -0.8, 0.0])
    np.testing.assert_allclose(sol.position[:, :2] - [1.0, 2.0], np.outer(planar.position[:, 0], e_h[:2]),
                               atol=1e-15)
    np.testing.assert_allclose(sol.position[:, 2] - 3.0, planar.position[:, 1], atol=1e-15)
    np.testing.assert_allclose(sol.force_b, force, atol=1e-16)
    assert_balance(sol, 1.0, 1.0)
    hang = solve_static(case("elastic", 2.0, a=(1.0, 2.0, 3.0)))
    np.testing.assert_allclose(hang.position[:, :2], [[1.0, 2.0]] * len(hang.s), atol=0)


# --------------------------------------------------------------- threshold
@pytest.fixture(scope="module")
def fig7_threshold():
    return threshold(load_case(CASES / "fig7.toml"))


def test_fig7_threshold_is_just_below_the_papers_value(fig7_threshold):
    assert 0.13 < fig7_threshold < 0.138
    # the paper's SE = 0.138 is "close to the threshold": small but positive minimum stretch
    near = solve_static(load_case(CASES / "fig7.toml", {"string.stiffness": 0.138}))
    assert 0.0 < near.extra["min_stretch"] < 0.02


def test_fig7_threshold_brackets_existence(fig7_threshold):
    c = load_case(CASES / "fig7.toml")
    above = solve_static(c.updated({"string.stiffness": fig7_threshold * (1 + 1e-4)}))
    assert 0.0 < above.extra["min_stretch"] < 1e-3
    assert above.stretch.min() >= 0.0
    with pytest.raises(NoEquilibrium) as err:
        solve_static(c.updated({"string.stiffness": fig7_threshold * (1 - 1e-4)}))
    assert err.value.threshold == pytest.approx(fig7_threshold, rel=1e-6)
    assert f"{err.value.threshold:.6g}" in str(err.value)


def test_threshold_ignores_the_case_stiffness_and_model(fig7_threshold):
    c = load_case(CASES / "fig7.toml", {"string.stiffness": 50.0, "string.model": "elastic"})
    assert threshold(c) == pytest.approx(fig7_threshold, rel=2e-6)


def test_threshold_without_gravity_or_with_taut_chord():
    assert threshold(case("redistribution", 1.0, b=(0.5, 0.0), g=0.0)) == 0.0
    assert threshold(case("redistribution", 1.0, b=(0.6, 0.8))) == 0.0


# ------------------------------------------------------------ Appendix A
def discrete_vertical_chain(N: int, SE: float, lam: float, g: float, l: float) -> np.ndarray:
    """Equilibrium of Appendix A: N springs (rest L = l/N, k = SE/L), N - 1 masses m = lam l/(N-1),
    z_0 = 0 and z_N = -l fixed; solves (A3) k(-z_{j+1} + 2 z_j - z_{j-1}) + m g = 0 directly."""
    L = l / N
    k = SE / L
    m = lam * l / (N - 1)
    K = k * (2.0 * np.eye(N - 1) - np.eye(N - 1, k=1) - np.eye(N - 1, k=-1))
    rhs = -m * g * np.ones(N - 1)
    rhs[-1] += k * (-l)  # the fixed end z_N = -l
    z = np.linalg.solve(K, rhs)
    return np.concatenate([[0.0], z, [-l]])


@pytest.mark.parametrize("N", [3, 10, 101])
def test_appendix_a_masses_stay_ordered_iff_stiffness_above_threshold(N):
    lam, g, l = 1.3, 0.9, 1.7
    thr = lam * g * l / 2
    for SE, ordered in ((thr * (1 + 1e-6), True), (thr * (1 - 1e-6), False), (3 * thr, True), (0.3 * thr, False)):
        z = discrete_vertical_chain(N, SE, lam, g, l)
        lengths = -np.diff(z)  # d_j = z_{j-1} - z_j
        assert bool(np.all(lengths > 0)) is ordered
        assert bool(np.all(z[1:-1] > -l)) is ordered
    assert threshold(case("redistribution", 1.0, lam=lam, g=g, l=l)) == pytest.approx(thr, rel=1e-15)


def test_appendix_a_chain_converges_to_the_continuum_wire():
    lam, g, l, SE = 1.0, 1.0, 1.0, 0.8
    sol = solve_static(case("redistribution", SE, b=(0.0, -l), N=200))
    errs = []
    for N in (50, 100, 200):
        z = discrete_vertical_chain(N, SE, lam, g, l)
        s_mid = (np.arange(N) + 0.5) * l / N
        cont = np.interp(s_mid, sol.s, sol.stretch)
        errs.append(np.abs(-np.diff(z) / (l / N) - cont).max())
    assert errs[2] < 1e-2 and 1.8 < errs[0] / errs[1] < 2.2  # first order in 1/N ((N-1) vs N masses)


# --------------------------------------------------------------- paper files
def _figure_stiffnesses(path: Path) -> list[float]:
    text = path.read_text()
    line = re.search(r"#\s*string\.stiffness\s*=\s*(.+)", text).group(1)
    return [math.inf if v.strip() == "inf" else float(v) for v in line.split(",")]


@pytest.mark.parametrize("fig, configuration, model", [
    (3, "hanging", "elastic"), (4, "both_fixed", "elastic"), (5, "end_force", "elastic"),
    (6, "hanging", "redistribution"), (7, "both_fixed", "redistribution"), (8, "end_force", "redistribution"),
])
def test_paper_cases_solve_for_every_listed_stiffness(fig, configuration, model):
    path = CASES / f"fig{fig}.toml"
    base = load_case(path)
    values = _figure_stiffnesses(path)
    assert values == sorted(values) and base.string.stiffness in values
    assert base.string.model == model
    for SE in values:
        sol = solve_static(base.updated({"string.stiffness": SE}))
        assert sol.configuration == configuration
        assert sol.stretch.min() >= 0.0


# ------------------------------------------------------------------ MoorPy
@pytest.mark.parametrize("D, H, SE", [(0.5, 0.2, 2.0), (0.5, -0.3, 1.0), (0.7, 0.1, 10.0), (1.1, 0.2, 3.0)])
def test_elastic_both_fixed_matches_moorpy(D, H, SE):
    catenary = pytest.importorskip("moorpy.Catenary").catenary
    # CB < 0: the seabed is far below, so no part of the line touches it
    fAH, fAV, fBH, fBV, info = catenary(D, H, 1.0, SE, 1.0, CB=-100.0, Tol=1e-12, MaxIter=200)
    assert info["ProfileType"] == 1
    sol = solve_static(case("elastic", SE, b=(D, H)))
    # MoorPy returns the forces the line exerts on its end points
    np.testing.assert_allclose(sol.force_a, [-fAH, -fAV], atol=1e-8)
    np.testing.assert_allclose(sol.force_b, [-fBH, -fBV], atol=1e-8)
