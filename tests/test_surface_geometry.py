"""The constraint surfaces' geometry (:mod:`catenaria.physics.surfaces`) and their case keys."""

import numpy as np
import pytest

import catenaria as cat
from catenaria.errors import CaseError
from catenaria.physics.surfaces import surfaces_from_case

ENDS2 = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}}
ENDS3 = {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0, 0.0]}}

SURFACES3 = [
    {"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 1.0]},
    {"kind": "sphere", "centre": [0.4, 0.0, 0.3], "radius": 0.5},
    {"kind": "cylinder", "point": [0.4, -2.0, 0.3], "axis": [0.0, 2.0, 0.0], "radius": 0.5},
    # an ellipsoid x^2/0.16 + y^2 + z^2/0.04 = 1 moved to centre (0.4, 0, 0): through both ends
    {"kind": "quadric", "matrix": [[6.25, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 25.0]],
     "vector": [-5.0, 0.0, 0.0], "constant": 0.0},
]


def _surface(spec, ends=ENDS3):
    return surfaces_from_case(cat.load_case({"ends": ends, "surfaces": [spec]}))[0]


@pytest.mark.parametrize("spec", SURFACES3, ids=lambda s: s["kind"])
def test_gradient_and_hessian_are_the_derivatives(spec):
    S = _surface(spec)
    rng = np.random.default_rng(1)
    r = rng.normal(size=(5, 3))
    eps = 1e-6
    for k in range(3):
        dr = np.zeros(3)
        dr[k] = eps
        fd = (S.value(r + dr) - S.value(r - dr)) / (2 * eps)
        assert np.allclose(fd, S.gradient(r)[:, k], rtol=1e-8, atol=1e-8)
        fd2 = (S.gradient(r + dr) - S.gradient(r - dr)) / (2 * eps)
        assert np.allclose(fd2, np.broadcast_to(S.hessian[:, k], fd2.shape), atol=1e-7)


@pytest.mark.parametrize("spec", SURFACES3[:3], ids=lambda s: s["kind"])
def test_named_kinds_are_distances_to_first_order(spec):
    """On a plane, sphere and cylinder |grad g| = 1 on the surface and g is the signed distance to O(d^2)."""
    S = _surface(spec)
    rng = np.random.default_rng(2)
    on = S.project(rng.normal(size=(20, 3)))
    assert np.max(np.abs(S.value(on))) < 1e-13
    assert np.allclose(np.linalg.norm(S.gradient(on), axis=1), 1.0, atol=1e-12)
    d = 1e-4
    off = on + d * S.normal(on)
    assert np.allclose(S.value(off), d, rtol=1e-3)


def test_projection_is_the_closest_point_of_a_sphere():
    S = _surface(SURFACES3[1])
    c = np.array([0.4, 0.0, 0.3])
    r = np.array([[2.0, 1.0, -1.0], [0.5, 0.1, 0.2]])
    expected = c + 0.5 * (r - c) / np.linalg.norm(r - c, axis=1, keepdims=True)
    assert np.allclose(S.project(r), expected, atol=1e-13)


def test_two_dimensional_cylinder_is_the_circle():
    S = _surface({"kind": "cylinder", "point": [0.4, 0.0], "axis": [0.0, 1.0, 0.0], "radius": 0.4}, ENDS2)
    th = np.linspace(0.0, 2 * np.pi, 9)
    r = np.c_[0.4 + 0.4 * np.cos(th), 0.4 * np.sin(th)]
    assert np.max(np.abs(S.value(r))) < 1e-15
    assert np.allclose(S.value(np.array([[0.4, 0.0]])), -0.2)  # (0 - R^2) / (2 R) at the centre


@pytest.mark.parametrize("spec, message", [
    ({"kind": "sphere", "centre": [0.4, 0.0], "radius": 0.3}, "ends.a.position = [0.0, 0.0] is not on surfaces[0]"),
    ({"kind": "sphere", "centre": [0.4, 0.0], "radius": 0.5, "side": "outside"}, "is inside surfaces[0]"),
    ({"kind": "quadric", "matrix": [[0, 0], [0, 0]], "vector": [0, 0], "constant": 1.0}, "degenerate quadric"),
    ({"kind": "quadric", "matrix": [[1, 0]], "vector": [0, 0], "constant": 0.0}, "'matrix' must be 2 x 2"),
    ({"kind": "plane", "point": [0.0, 0.0], "normal": [0.0, 0.0]}, "'normal' must not be the zero vector"),
    ({"kind": "cylinder", "point": [0.4, 0.0], "axis": [1.0, 0.0, 0.0], "radius": 0.4}, "a cylinder's axis is y"),
    ({"kind": "sphere", "centre": [0.4, 0.0], "radius": 0.4, "friction": -0.1}, "friction"),
    ({"kind": "sphere", "centre": [0.4, 0.0], "radius": 0.4, "normal": [0, 1]}, "'normal' is only allowed with kind"),
    ({"kind": "sphere", "centre": [0.4, 0.0]}, "needs 'radius'"),
    ({"kind": "sphere", "centre": [0.4, 0.0, 0.0], "radius": 0.4}, "surfaces[0].centre has 3"),
])
def test_bad_surfaces_are_one_line_errors(spec, message):
    with pytest.raises(CaseError) as err:
        cat.load_case({"ends": ENDS2, "surfaces": [spec]})
    assert message in str(err.value)
    assert "\n" not in str(err.value).strip()
