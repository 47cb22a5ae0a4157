"""Scale invariance and post-solve verification of the statics (issue 11, class 2)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from catenaria.case import load_case
from catenaria.cli import main
from catenaria.errors import CaseError, NoEquilibrium, UnverifiedSolution
from catenaria.statics import closed_forms as cf
from catenaria.statics import solve as solve_module
from catenaria.statics import solve_static, threshold
from catenaria.statics.verify import RTOL, verify


ROPE = [[0.0, 0.0], [0.02, 0.1], [0.05, 0.6], [0.08, 1.6]]  # (strain, tension / (w l))


def scaled_case(kind: str, model: str, SE: float, geometry: tuple[float, ...], lam: float, mu: float,
                dim: int = 2, N: int = 16, k: float = 3.0):
    """A case with unit length and weight, its lengths multiplied by ``lam`` and its forces by ``mu``.

    ``kind``: "hanging", "end_force" (geometry = force / (w l)), "both_fixed"
    (geometry = chord / l), "spring" (geometry = anchor / l, stiffness ``k`` w).
    ``model = "table"``: the elastic string with the table :data:`ROPE`
    (``SE`` multiplies its tensions).
    """
    def vec(v, scale):
        v = [scale * x for x in v]
        return v if dim == 3 else [v[0], v[-1]]

    a = {"kind": "fixed", "position": vec((0.3, -0.1, 0.2), lam)}
    if kind == "hanging":
        b = {"kind": "free"}
    elif kind == "end_force":
        b = {"kind": "force", "force": vec(geometry, mu)}
    else:
        b = {"kind": "fixed", "position": [p + q for p, q in zip(a["position"], vec(geometry, lam))]}
        if kind == "spring":
            b.update(kind="spring", stiffness=k * mu / lam)
    stiffness = {"table": [[e, T * SE * mu] for e, T in ROPE]} if model == "table" else SE * mu
    return load_case({
        # w l = density g l = mu: density = mu / lam with g = 1
        "string": {"model": "elastic" if model == "table" else model, "stiffness": stiffness, "length": lam,
                   "density": mu / lam},
        "gravity": {"g": 1.0},
        "ends": {"a": a, "b": b},
        "mesh": {"segments": N},
    })


def assert_same_after_scaling(ref, sol, lam: float, mu: float, rtol: float = 1e-12) -> None:
    # positions relative to the size of the string, forces to the weight plus the end forces
    np.testing.assert_allclose(sol.position / lam, ref.position, rtol=0,
                               atol=rtol * max(1.0, np.abs(ref.position).max()))
    f_scale = 1.0 + np.abs(ref.force_a).max() + np.abs(ref.force_b).max()
    for name in ("force_a", "force_b"):
        np.testing.assert_allclose(getattr(sol, name) / mu, getattr(ref, name), rtol=0, atol=rtol * f_scale)
    np.testing.assert_allclose(sol.tension / mu, ref.tension, rtol=0, atol=rtol * f_scale)
    np.testing.assert_allclose(sol.stretch, ref.stretch, rtol=0, atol=rtol * np.abs(ref.stretch).max())
    assert sol.theta == pytest.approx(ref.theta, rel=rtol, abs=rtol)
    if not math.isnan(ref.mu):
        assert sol.mu * lam == pytest.approx(ref.mu, rel=1e-10)


SCALE = st.floats(-6.0, 8.0)  # decimal logarithm of the scale factors


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(["hanging", "end_force", "both_fixed", "spring"]),
       model=st.sampled_from(["elastic", "redistribution", "table"]),
       se_log=st.floats(-0.3, 2.0), r=st.floats(0.05, 0.9), angle=st.floats(-1.4, 1.4),
       lam_log=SCALE, mu_log=SCALE, dim=st.sampled_from([2, 3]))
def test_a_case_and_its_scaled_copy_give_the_same_solution(kind, model, se_log, r, angle, lam_log, mu_log, dim):
    """1e-6 m threads and 1e8 m lines: the same nondimensional problem, the same answer to ~1e-12."""
    SE = 10.0 ** se_log
    geometry = (r * math.cos(angle), 0.4 * r * math.cos(angle), r * math.sin(angle))
    lam, mu = 10.0 ** lam_log, 10.0 ** mu_log
    try:
        ref = solve_static(scaled_case(kind, model, SE, geometry, 1.0, 1.0, dim))
    except NoEquilibrium as err:
        with pytest.raises(NoEquilibrium) as scaled_err:
            solve_static(scaled_case(kind, model, SE, geometry, lam, mu, dim))
        assert scaled_err.value.threshold / mu == pytest.approx(err.value.threshold, rel=1e-9)
        return
    sol = solve_static(scaled_case(kind, model, SE, geometry, lam, mu, dim))
    assert_same_after_scaling(ref, sol, lam, mu)


@pytest.mark.parametrize("lam", [1e-6, 1e-2, 1e3, 1e8])
def test_threshold_scales_with_the_weight(lam):
    geometry = (0.5, 0.0, 0.1)
    ref = threshold(scaled_case("both_fixed", "redistribution", 1.0, geometry, 1.0, 1.0))
    for mu in (1e-6, 1.0, 1e8):
        thr = threshold(scaled_case("both_fixed", "redistribution", 1.0, geometry, lam, mu))
        # the bisection's own accuracy is 1e-6; the scaled problem takes the same bisection steps
        assert thr / mu == pytest.approx(ref, rel=1e-12)


# ------------------------------------------------------- the issue's example
ISSUE_CASE = """
[string]
model = "redistribution"
length = 1e8
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "fixed"
position = [5e7, 0.0]
[mesh]
segments = 2
"""


def test_issue_example_exits_3_with_the_scaled_threshold(tmp_path: Path, capsys):
    """Issue 11: SE = 1 with w l = 1e8 is far below the threshold; it used to print end b at 33 554 432."""
    path = tmp_path / "wire.toml"
    path.write_text(ISSUE_CASE)
    with pytest.raises(NoEquilibrium) as err:
        solve_static(load_case(path))
    unit = load_case(path).updated({"string.length": 1.0, "ends.b.position": [0.5, 0.0]})
    assert err.value.threshold == pytest.approx(1e8 * threshold(unit), rel=1e-12)
    assert err.value.threshold == pytest.approx(0.136127e8, rel=1e-5)  # Fig. 7 geometry, d = l/2
    assert main(["statics", str(path), "-o", str(tmp_path / "out.nc")]) == 3
    assert "below the existence threshold" in capsys.readouterr().err
    assert not (tmp_path / "out.nc").exists()


def test_verification_catches_a_wrong_root(monkeypatch):
    """Without the bounded continuation steps the branch lands on a rounding-made root; the check refuses it."""
    monkeypatch.setattr(solve_module, "_T_FIRST", math.inf)
    with pytest.raises(UnverifiedSolution, match="failed its check"):
        solve_static(load_case(ISSUE_CASE_DICT))


ISSUE_CASE_DICT = {
    "string": {"model": "redistribution", "length": 1e8},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [5e7, 0.0]}},
    "mesh": {"segments": 2},
}


# ------------------------------------------------------------ verify itself
def _good(model="elastic", SE=2.0, F=(0.3, 0.6)):
    s = np.linspace(0.0, 1.0, 33)
    theta = cf.redistribution_theta(1.0, 1.0, SE, *F) if model == "redistribution" else 0.0
    return s, cf.end_force_shape(s, 1.0, 1.0, SE, *F, theta), theta


def test_verify_accepts_the_closed_forms():
    s, nodes, _ = _good()
    end = (nodes.x[-1], nodes.z[-1])
    verify("both_fixed", "elastic", 1.0, 1.0, 2.0, None, (0.3, 0.6), 0.0, s, nodes, target=end)
    s, nodes, theta = _good("redistribution", 0.9)
    verify("end_force", "redistribution", 1.0, 1.0, 0.9, None, (0.3, 0.6), theta, s, nodes)


@pytest.mark.parametrize("defect, message", [
    ("target", "second support"), ("shape", "integral of r_s"), ("nan", "non-finite"),
    ("spring", "spring equation"), ("theta", "length constraint"), ("stretch", "stretch"),
])
def test_verify_rejects_each_defect(defect, message):
    model = "redistribution" if defect in ("theta", "stretch") else "elastic"
    s, nodes, theta = _good(model, 0.9 if model == "redistribution" else 2.0)
    end = np.array([nodes.x[-1], nodes.z[-1]])
    configuration, target, k, F = "both_fixed", end, None, (0.3, 0.6)
    if defect == "target":
        target = end + [0.0, 10 * RTOL]
    elif defect == "shape":
        nodes.x[5] += 10 * RTOL
    elif defect == "nan":
        nodes.z[3] = math.nan
    elif defect == "spring":
        # the anchor that makes F the spring force, missed by a little
        k = 50.0
        configuration, target = "spring", end + np.array(F) / k + [20 * RTOL, 0.0]
    elif defect == "theta":
        configuration, target = "end_force", None
        theta = theta * (1.0 + 1e-6)
        nodes = cf.end_force_shape(s, 1.0, 1.0, 0.9, *F, theta)
    elif defect == "stretch":
        configuration, target = "end_force", None
        nodes.stretch[7] = -1e-3
    with pytest.raises(UnverifiedSolution, match=message):
        verify(configuration, model, 1.0, 1.0, 0.9 if model == "redistribution" else 2.0, None, F, theta, s,
               nodes, target=target, spring=k)
    if defect == "spring":  # and the exact anchor passes
        verify("spring", model, 1.0, 1.0, 2.0, None, F, theta, s, nodes, target=end + np.array(F) / k, spring=k)


# ------------------------------------------------------ extreme but valid numbers
def test_overflowing_weight_is_a_case_error():
    c = load_case({"string": {"length": 1e200, "density": 1e200}, "mesh": {"segments": 4}})
    with pytest.raises(CaseError, match=r"string.density \* gravity.g \* string.length"):
        solve_static(c)


@pytest.mark.parametrize("table", [False, True])
def test_nearly_coincident_supports(table):
    """A chord of 1e-14 l: the vertical, folded string (its vertex may fall on a quadrature node)."""
    stiffness = {"table": [[0.0, 0.0], [1.0, 1.0]]} if table else 1.0
    c = load_case({"string": {"stiffness": stiffness}, "mesh": {"segments": 64},
                   "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                            "b": {"kind": "fixed", "position": [1e-14 * math.cos(1.0), 1e-14 * math.sin(1.0)]}}})
    sol = solve_static(c)
    assert np.all(np.isfinite(sol.position))
    np.testing.assert_allclose(sol.position[32], [0.0, -0.5 - 0.125], atol=1e-12)  # the fold, eq 23 at s = l/2


@settings(max_examples=80, deadline=None)
@given(model=st.sampled_from(["elastic", "redistribution"]), l_log=st.floats(-300, 300),
       se_log=st.floats(-300, 300), w_log=st.floats(-300, 300), kind=st.sampled_from(["fixed", "force", "free",
                                                                                       "spring"]),
       b=st.tuples(st.floats(-1e30, 1e30), st.floats(-1e30, 1e30)), k_log=st.floats(-300, 300),
       table=st.booleans())
def test_extreme_numbers_give_a_clear_error_or_a_verified_result(model, l_log, se_log, w_log, kind, b, k_log,
                                                                 table):
    end = {"kind": kind}
    if kind in ("fixed", "spring"):
        end["position"] = list(b)
    if kind == "spring":
        end["stiffness"] = 10.0 ** k_log
    if kind == "force":
        end["force"] = list(b)
    SE = 10.0 ** se_log
    stiffness = {"table": [[0.0, 0.0], [0.1, 0.1 * SE], [0.3, 0.5 * SE]]} if table and model == "elastic" else SE
    try:
        c = load_case({"string": {"model": model, "length": 10.0 ** l_log, "stiffness": stiffness,
                                  "density": 10.0 ** w_log}, "ends": {"a": {"kind": "fixed", "position": [0, 0]},
                                                                      "b": end}, "mesh": {"segments": 8}})
    except CaseError:
        return
    for f in (solve_static, threshold):
        try:
            result = f(c)
        except (CaseError, NoEquilibrium, UnverifiedSolution) as err:
            assert err.exit_code in (2, 3) and "\n" not in str(err)
            continue
        if f is solve_static:
            assert all(np.all(np.isfinite(v)) for v in (result.position, result.stretch, result.tension,
                                                        result.force_a, result.force_b))
        else:
            assert math.isfinite(result) and result >= 0.0
