"""Spring ends in statics (both models): the end force is the spring force of the solved end position."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.errors import NoEquilibrium
from catenaria.statics import closed_forms as cf
from catenaria.statics import solve_static, threshold


def spring_case(model="elastic", SE=2.0, anchor=(0.5, 0.1), k=1e3, a=(0.0, 0.0), mirrored=False, N=64,
                stiffness=None, g=1.0):
    fixed = {"kind": "fixed", "position": list(a)}
    spring = {"kind": "spring", "position": [p + q for p, q in zip(a, anchor)], "stiffness": k}
    ends = {"a": spring, "b": fixed} if mirrored else {"a": fixed, "b": spring}
    return load_case({
        "string": {"model": model, "stiffness": SE if stiffness is None else stiffness, "length": 1.0},
        "gravity": {"g": g},
        "ends": ends,
        "mesh": {"segments": N},
    })


def fixed_case(model, SE, anchor, a=(0.0, 0.0), N=64):
    return load_case({
        "string": {"model": model, "stiffness": SE, "length": 1.0},
        "ends": {"a": {"kind": "fixed", "position": list(a)},
                 "b": {"kind": "fixed", "position": [p + q for p, q in zip(a, anchor)]}},
        "mesh": {"segments": N},
    })


def assert_spring_equation(sol, anchor, k, a=(0.0, 0.0), end="b"):
    p = np.add(a, anchor)
    r_end = sol.position[-1] if end == "b" else sol.position[0]
    force = sol.force_b if end == "b" else sol.force_a
    # 1e-10 relative to the forces; a stiff spring amplifies the rounding of the end position by k
    atol = 1e-10 * (1.0 + np.abs(force).max()) + 100 * np.finfo(float).eps * k
    np.testing.assert_allclose(force, -k * (r_end - p), rtol=0, atol=atol)


@pytest.mark.parametrize("model, SE, anchor", [
    ("elastic", 2.0, (0.5, 0.1)), ("elastic", math.inf, (0.5, 0.1)), ("redistribution", 0.4, (0.5, 0.0)),
    ("elastic", 0.8, (0.3, 0.2, -0.4)), ("redistribution", 0.5, (0.2, -0.3, 0.1)),
])
def test_stiff_spring_reproduces_the_fixed_end_at_rate_one_over_k(model, SE, anchor):
    a = (0.0,) * len(anchor)
    fixed = solve_static(fixed_case(model, SE, anchor, a))
    errs = []
    for k in (1e3, 1e4, 1e5, 1e6):
        sol = solve_static(spring_case(model, SE, anchor, k, a))
        assert sol.configuration == "spring"
        assert_spring_equation(sol, anchor, k, a)
        errs.append(np.abs(sol.position - fixed.position).max())
        # to first order the end sits at the anchor displaced by -F/k
        np.testing.assert_allclose(sol.position[-1] - np.add(a, anchor), -fixed.force_b / k,
                                   rtol=0, atol=50.0 * np.abs(fixed.force_b).max() / k ** 2)
    rates = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(rates, 10.0, rtol=0.02)
    assert errs[-1] < 2e-6


@pytest.mark.parametrize("model, SE", [("elastic", 2.0), ("elastic", 0.3), ("elastic", math.inf),
                                       ("redistribution", 0.4), ("redistribution", 0.2)])
@pytest.mark.parametrize("anchor, k", [((0.6, 0.1), 2.0), ((1.2, -0.3), 0.7), ((0.2, -1.6), 5.0)])
def test_soft_spring_force_and_shape_are_the_end_force_family(model, SE, anchor, k):
    try:
        sol = solve_static(spring_case(model, SE, anchor, k, a=(0.3, -0.2)))
    except NoEquilibrium:
        assert model == "redistribution"
        return
    assert_spring_equation(sol, anchor, k, a=(0.3, -0.2))
    Fx, Fz = sol.force_b
    form = cf.redistribution_end_force if model == "redistribution" else cf.elastic_end_force
    ref = form(sol.s, 1.0, 1.0, SE, Fx, Fz) if not math.isinf(SE) else cf.inextensible_end_force(
        sol.s, 1.0, 1.0, Fx, Fz)
    np.testing.assert_allclose(sol.position - [0.3, -0.2], np.stack([ref.x, ref.z], axis=1), atol=1e-12)
    np.testing.assert_allclose(sol.stretch, ref.stretch, atol=1e-12)
    assert sol.theta == pytest.approx(ref.theta, abs=1e-13)  # eq 94 with the solved force
    np.testing.assert_allclose(sol.force_a + sol.force_b, [0.0, 1.0], atol=1e-13)
    if model == "redistribution":
        assert sol.stretch.min() >= 0.0
        # the length constraint: int |r_s| ds = l
        assert (1 + sol.theta) + cf.force_norm_integral(1.0, 1.0, Fx, Fz) / SE == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("model, SE", [("elastic", 1.5), ("redistribution", 0.6)])
def test_spring_at_end_a_is_the_mirror(model, SE):
    direct = solve_static(spring_case(model, SE, (0.5, 0.2), 3.0, a=(0.1, 0.4)))
    # mirror: end b fixed at (0.1, 0.4), end a on the same spring and anchor
    mirror = solve_static(spring_case(model, SE, (0.5, 0.2), 3.0, a=(0.1, 0.4), mirrored=True))
    np.testing.assert_allclose(mirror.position, direct.position[::-1], atol=1e-14)
    np.testing.assert_allclose(mirror.stretch, direct.stretch[::-1], atol=1e-14)
    np.testing.assert_allclose(mirror.force_a, direct.force_b, atol=1e-14)
    np.testing.assert_allclose(mirror.force_b, direct.force_a, atol=1e-14)
    assert_spring_equation(mirror, (0.5, 0.2), 3.0, a=(0.1, 0.4), end="a")


@pytest.mark.parametrize("model, SE", [("elastic", 0.8), ("redistribution", 0.8), ("elastic", math.inf)])
def test_anchor_on_the_vertical_of_the_support(model, SE):
    sol = solve_static(spring_case(model, SE, (0.0, -0.4), 4.0, a=(0.2, 0.0)))
    np.testing.assert_allclose(sol.position[:, 0], 0.2, atol=1e-15)
    assert_spring_equation(sol, (0.0, -0.4), 4.0, a=(0.2, 0.0))
    # continuity with an anchor slightly off the vertical
    near = solve_static(spring_case(model, SE, (1e-9, -0.4), 4.0, a=(0.2, 0.0)))
    np.testing.assert_allclose(near.position, sol.position, atol=1e-7)


def test_weightless_spring_is_straight_towards_the_anchor():
    sol = solve_static(spring_case("elastic", 2.0, (1.2, 0.5), 3.0, g=0.0))
    # |F| = k (|p| - l (1 + |F|/SE)): |F| = k (|p| - l) / (1 + k l/SE)
    T = 3.0 * (1.3 - 1.0) / (1.0 + 3.0 / 2.0)
    np.testing.assert_allclose(sol.tension, T, rtol=1e-13)
    np.testing.assert_allclose(sol.position[-1], np.array([1.2, 0.5]) * (1.0 + T / 2.0) / 1.3, rtol=1e-13)


def test_spring_threshold_brackets_existence():
    c = spring_case("redistribution", 1.0, (0.6, 0.1), 2.0)
    thr = threshold(c)
    assert 0.0 < thr < 0.5
    sol = solve_static(c.updated({"string.stiffness": thr * (1 + 1e-5)}))
    assert 0.0 <= sol.stretch.min() < 1e-3
    with pytest.raises(NoEquilibrium):
        solve_static(c.updated({"string.stiffness": thr * (1 - 1e-5)}))
    # a stiff spring has the threshold of the fixed end
    stiff = threshold(spring_case("redistribution", 1.0, (0.5, 0.0), 1e7))
    assert stiff == pytest.approx(threshold(fixed_case("redistribution", 1.0, (0.5, 0.0))), rel=1e-5)


def test_redistribution_spring_far_below_its_threshold():
    c = spring_case("redistribution", 1e-6, (0.3, 0.0), 1e3)
    with pytest.raises(NoEquilibrium, match="below the existence threshold") as err:
        solve_static(c)
    assert err.value.threshold == pytest.approx(threshold(c), rel=1e-12)
    assert solve_static(c.updated({"string.stiffness": err.value.threshold})).stretch.min() >= 0.0
