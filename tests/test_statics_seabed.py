"""The closed-form catenary on a seabed against MoorPy's catenary and against its own force balance."""

import math

import numpy as np
import pytest

from catenaria.errors import NoEquilibrium
from catenaria.statics.seabed import seabed_catenary

L, W = 100.0, 500.0

# (span, height, friction, EA): fairleads that leave part of the line on the seabed
TOUCHING = [(80.0, 30.0, 0.0, 5e7), (80.0, 30.0, 0.5, 5e7), (95.0, 20.0, 0.3, 5e7), (85.0, 20.0, 0.05, 1e6),
            (85.0, 20.0, 0.01, 1e6), (88.0, 35.0, 0.0, 2e5), (78.0, 25.0, 1.0, 1e9)]


@pytest.mark.parametrize("span, height, friction, EA", TOUCHING)
def test_matches_moorpy_catenary(span, height, friction, EA):
    catenary = pytest.importorskip("moorpy.Catenary").catenary
    line = seabed_catenary(L, W, EA, span, height, friction)
    fAH, fAV, fBH, fBV, info = catenary(span, height, L, EA, W, CB=friction, Tol=1e-13, MaxIter=500)
    assert fAV == 0.0 and info["LBot"] > 0  # MoorPy also has it touching down
    assert line.H == pytest.approx(-fBH, rel=1e-8)
    assert line.V == pytest.approx(-fBV, rel=1e-8)
    assert line.grounded == pytest.approx(info["LBot"], rel=1e-8)
    assert line.anchor_tension == pytest.approx(fAH, rel=1e-8, abs=1e-8 * line.H)


@pytest.mark.parametrize("span, height, friction, EA", TOUCHING)
def test_shape_reaches_the_fairlead_and_leaves_the_seabed_tangentially(span, height, friction, EA):
    line = seabed_catenary(L, W, EA, span, height, friction)
    s = np.linspace(0.0, L, 20001)
    shape = line.shape(s)
    # the end of the sampled shape is the fairlead, to round-off
    assert shape.x[-1] == pytest.approx(span, rel=1e-10)
    assert shape.z[-1] == pytest.approx(height, rel=1e-10)
    # the shape's own stretch integrates to its positions (trapezoid: O(ds^2) on a smooth shape)
    ds = np.diff(s)
    length = np.sum(np.hypot(np.diff(shape.x), np.diff(shape.z)))
    assert length == pytest.approx(np.sum(0.5 * (shape.stretch[1:] + shape.stretch[:-1]) * ds), rel=1e-7)
    # nothing below the seabed; on it, flat; the suspended part starts horizontal (V = 0 at touchdown)
    assert shape.z.min() >= 0.0
    assert np.all(shape.z[s <= line.grounded] == 0.0)
    just_after = line.shape(np.array([line.grounded, line.grounded + 1e-6]))
    slope = (just_after.z[1] - just_after.z[0]) / (just_after.x[1] - just_after.x[0])
    assert abs(slope) < 1e-5
    # fairlead tension |(H, V)| and the suspended length V / w
    assert shape.tension[-1] == pytest.approx(math.hypot(line.H, line.V), rel=1e-12)
    assert line.suspended == pytest.approx(line.V / W, rel=1e-12)


@pytest.mark.parametrize("friction", [0.05, 0.3, 1.0])
def test_friction_drops_the_tension_by_friction_w_per_metre(friction):
    line = seabed_catenary(L, W, 5e7, 80.0, 30.0, friction)
    s = np.linspace(0.0, line.grounded, 2001)
    T = line.tension_on_seabed(s)
    taut = T > 0
    # MoorPy's CB model: dT/ds = friction w on the taut grounded part, toward the anchor
    assert np.allclose(np.diff(T[taut]) / np.diff(s[taut]), friction * W, rtol=1e-9)
    assert T[-1] == pytest.approx(line.H, rel=1e-12)
    # the friction carried equals the tension lost: H - T_anchor = friction w (taut grounded length)
    taut_length = min(line.grounded, line.H / (friction * W))
    assert line.H - line.anchor_tension == pytest.approx(friction * W * taut_length, rel=1e-12)


def test_inextensible_limit_is_the_classical_tangent_catenary():
    line = seabed_catenary(L, W, math.inf, 80.0, 30.0)
    a = line.H / W
    # z = a (cosh(x/a) - 1) from the touchdown point; suspended length a sinh(x/a)
    x_s = 80.0 - line.touchdown
    assert a * (math.cosh(x_s / a) - 1.0) == pytest.approx(30.0, rel=1e-10)
    assert a * math.sinh(x_s / a) == pytest.approx(line.suspended, rel=1e-10)
    assert line.touchdown == pytest.approx(line.grounded, rel=1e-14)  # no stretch on the seabed


def test_stiff_line_tends_to_the_inextensible_one():
    ref = seabed_catenary(L, W, math.inf, 80.0, 30.0)
    errs = [abs(seabed_catenary(L, W, EA, 80.0, 30.0).H - ref.H) / ref.H for EA in (1e7, 1e8, 1e9)]
    # first order in 1/EA
    assert errs[0] / errs[1] == pytest.approx(10.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(10.0, rel=0.05)


def test_a_fairlead_beyond_lift_off_is_not_a_seabed_problem():
    catenary = pytest.importorskip("moorpy.Catenary").catenary
    assert seabed_catenary(L, W, 5e7, 90.0, 40.0) is None
    fAH, fAV, *_ = catenary(90.0, 40.0, L, 5e7, W, Tol=1e-12, MaxIter=500)
    assert fAV > 0.0  # the anchor end lifts off the seabed


def test_a_very_stretchy_line_always_touches_down():
    # the vertical force w l_s alone stretches the line by w l_s^2 / (2 EA): it cannot rise 25 m clear of the seabed
    line = seabed_catenary(L, W, 3e4, 110.0, 25.0, 0.4)
    assert line is not None and line.grounded > 0
    shape = line.shape(np.array([L]))
    assert shape.x[0] == pytest.approx(110.0, rel=1e-10) and shape.z[0] == pytest.approx(25.0, rel=1e-10)


def test_a_piled_up_line_has_no_unique_shape():
    with pytest.raises(NoEquilibrium, match="piles up"):
        seabed_catenary(L, W, 5e7, 60.0, 30.0)
