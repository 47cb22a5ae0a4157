"""Static equilibrium of a case: closed forms, quadrature for other laws, root solves, threshold.

Every configuration is reduced to the end-force family (end a fixed, force
``F`` on the string at end b): the closed forms of
:mod:`catenaria.statics.closed_forms` for the linear law (elastic and
redistribution models; results unchanged), quadrature of
``r_s = stretch(|N|) N/|N|`` (:mod:`catenaria.statics.general`) for any
other increasing tension law of the elastic string:

``hanging``
    ``F = 0``.
``end_force``
    ``F`` given.
``both_fixed``
    ``F`` is the root of ``r(l; F) = b - a`` (a 2-D root solve, the
    paper's section 2.3 sketch), see :func:`_both_fixed_force`.
``spring``
    the end is tied to an anchor ``p`` by a linear spring ``k``:
    ``F = -k (r(l; F) - p)``, a 2-D root solve with the Jacobian
    ``1 + k dr(l)/dF``, see :func:`_spring_force`.

Mirror cases (end a free, forced or on a spring, end b fixed) are solved
with the reversed parametrisation ``s -> l - s`` (the equations are
invariant under it) and the result is reversed back.

3-D cases are solved in the vertical plane that contains the chord (both
fixed), the anchor (spring) or the horizontal part of the end force (end
force); a hanging string is vertical. Planar coordinates are ``(X, Z)``
with ``X`` along the horizontal unit vector ``e_h`` of that plane; the
planar horizontal chord or force component is then ``>= 0``.

Scale invariance
----------------
The planar problem is solved nondimensionally: lengths in units of ``l``,
forces in units of ``w l`` (without gravity: of the end force, ``k l``, or
the stiffness), so a 1e-6 m thread and a 1e8 m line with the same ``w l/SE``
are the same problem to rounding. Every solution is then checked by
:func:`catenaria.statics.verify.verify` (boundary conditions, the spring
equation, the length constraint, finite values) before it is returned.

Root selection (both ends fixed)
--------------------------------
The end position ``r(l; F)`` is the gradient of a complementary-energy
function of ``F`` whose Hessian ``J`` satisfies, for every unit vector
``v`` (Cauchy-Schwarz on the ``Theta`` term),
``v^T J v >= int (v . n)^2 stretch / |N| ds``, ``n`` the unit normal.
Hence:

* elastic and inextensible strings (any increasing law): ``J`` is positive
  definite for every ``F``, the root is unique, and damped Newton on
  ``r(l; F) = b - a`` converges from any start (here the inextensible
  catenary, or the linear law's root for another law); with a spring,
  ``1 + k J`` is positive definite as well (the root minimises the
  complementary energy plus ``|F|^2/(2k) - p . F``);
* redistribution wire: ``J`` is positive definite wherever the stretch is
  positive everywhere. The physical root is the one with positive stretch
  everywhere, taken on the branch that starts at the inextensible
  catenary (``1/SE = 0``) and is followed by continuation in ``1/SE``
  (tangent predictor, Newton corrector, steps at most doubling ``1/SE``).
  While the stretch stays positive that branch cannot fold, so it ends
  only where the minimum stretch reaches zero: that is the existence
  threshold. Below it the root of the transcendental equations has
  negative stretch somewhere and :class:`~catenaria.errors.NoEquilibrium`
  is raised. A spring end follows the same continuation (Jacobian
  ``1 + k J``).

Fixed supports and anchors are taken at their ``position`` (a prescribed
``motion`` and a ``release_time`` belong to runs, not to statics).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from ..case import Case
from ..errors import CaseError, CatenariaError, NoClosedForm, NoEquilibrium, UnverifiedSolution
from ..physics.ends import configuration as ends_configuration
from ..physics.ends import ends_from_case
from ..physics.laws import StringLaw, TabulatedLaw, law_from_case
from . import closed_forms as cf
from . import general
from .sampling import node_coordinates
from .seabed import solve_on_seabed
from .surfaces import plane_case, solve_on_surfaces, uniform_load
from .solution import StaticSolution
from .verify import verify

__all__ = ["solve_static", "threshold", "StaticSolution"]

# Both-fixed root: Newton stops at this residual relative to the size of the terms
# summed in the end position (a few ulps), and accepts 1000 times more when rounding
# stops any further decrease. Relative accuracy of the threshold bisection.
_ROOT_RTOL = 4.0 * np.finfo(float).eps
_THRESHOLD_RTOL = 1e-6
# first continuation step of the redistribution branch in t = 1/SE (units 1/(w l)); later
# steps at most double t, so that the branch's end (the threshold) is not stepped over
_T_FIRST = 0.5


@dataclass(frozen=True)
class _Plan:
    """A case reduced to a nondimensional planar end-force problem.

    ``l``, ``w``, ``SE``, ``planar`` and ``k`` are in units of the length
    scale ``L`` (``l``) and the force scale ``W``; ``law`` is the statics
    law in these units, None for the linear law (closed forms).
    """

    configuration: str
    model: str
    l: float
    w: float
    SE: float
    origin: np.ndarray
    e_h: np.ndarray
    e_z: np.ndarray
    planar: tuple[float, float]  # chord (D, H) for both_fixed, anchor for spring, force (Fx, Fz) for end_force
    mirrored: bool
    law: general.Response | None = None
    k: float = math.nan
    L: float = 1.0
    W: float = 1.0


@dataclass(frozen=True)
class _Planar:
    """The solved planar problem: force at the far end and the multiplier."""

    Fx: float
    Fz: float
    theta: float
    mu: float = math.nan


# ------------------------------------------------------------------ planning
def _split_horizontal(v: np.ndarray) -> tuple[float, np.ndarray]:
    """Length of the horizontal part of ``v`` and its unit vector (x axis if it is zero)."""
    h = np.zeros_like(v)
    h[:-1] = v[:-1]
    norm = float(np.linalg.norm(h))
    if norm == 0.0:
        e_h = np.zeros_like(v)
        e_h[0] = 1.0
        return 0.0, e_h
    return norm, h / norm


def _response(law: StringLaw, W: float) -> general.Response:
    """The statics law with tensions in units of ``W`` (a table's interior tensions are its kinks)."""
    kinks = tuple(float(T) / W for T in law.tension[1:-1]) if isinstance(law, TabulatedLaw) else ()
    return general.Response(
        stretch=lambda T: law.stretch_of_tension(np.asarray(T) * W),
        compliance=lambda T: law.compliance(np.asarray(T) * W) * W,
        kinks=kinks,
    )


def _plan(case: Case) -> _Plan:
    """Reduce a case to its nondimensional planar end-force problem (see the module docstring)."""
    end_a, end_b = ends_from_case(case)
    configuration = ends_configuration(end_a, end_b)
    mirrored = end_a.kind != "fixed"
    fixed, other = (end_b, end_a) if mirrored else (end_a, end_b)
    dim = case.dimension
    origin = np.asarray(fixed.position, dtype=float)
    e_z = np.zeros(dim)
    e_z[-1] = 1.0
    k = math.nan
    if configuration == "hanging":
        vec = np.zeros(dim)
    elif configuration == "end_force":
        vec = np.asarray(other.force.value(0.0), dtype=float)
    else:  # both_fixed: the chord; spring: the anchor
        vec = np.asarray(other.position, dtype=float) - origin
        k = float(other.stiffness) if configuration == "spring" else math.nan
    horizontal, e_h = _split_horizontal(vec)
    law = law_from_case(case)
    SE = float(law.stiffness)
    l, w = case.string.length, case.weight_per_length
    if not math.isfinite(w * l):
        raise CaseError(
            f"string.density * gravity.g * string.length = {w * l} overflows: the weight w l of the string "
            "must be a finite number of newtons"
        )
    # force scale: the weight, else the applied force, the spring over l, or the stiffness
    F_norm = float(np.linalg.norm(vec)) if configuration == "end_force" else 0.0
    for W in (w * l, F_norm, k * l, SE, 1.0):
        if math.isfinite(W) and W > 0.0:
            break
    L = l
    # forces are scaled by W, positions (chord, anchor) by L
    P = W if configuration == "end_force" else L
    return _Plan(
        configuration=configuration,
        model=case.string.model,
        l=1.0,
        w=w * l / W,
        SE=SE / W,
        origin=origin,
        e_h=e_h,
        e_z=e_z,
        planar=(horizontal / P, float(vec[-1]) / P),
        mirrored=mirrored,
        # the redistribution model's springs are linear (case validation)
        law=None if law.is_linear else _response(law, W),
        k=k * L / W,
        L=L,
        W=W,
    )


def _family(plan: _Plan, model: str | None = None) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """``F -> (r(l; F), dr(l)/dF)`` of the plan's law (needs ``Fx != 0``)."""
    l, w, SE = plan.l, plan.w, plan.SE
    if plan.law is not None:
        return lambda F: general.end_position_and_jacobian(plan.law, l, w, F[0], F[1])
    model = model or plan.model
    return lambda F: cf.end_position_and_jacobian(l, w, SE, F[0], F[1], model)[:2]


def _end_height(plan: _Plan, Fz: float, model: str | None = None) -> float:
    """``z(l)`` of the family for ``Fx = 0`` (a vertical string, possibly folded)."""
    l, w, SE = plan.l, plan.w, plan.SE
    if plan.law is not None:
        return float(general.end_position(plan.law, l, w, 0.0, Fz)[1])
    model = model or plan.model
    theta = cf.redistribution_theta(l, w, SE, 0.0, Fz) if model == "redistribution" else 0.0
    return float(cf.end_force_shape(np.array([l]), l, w, SE, 0.0, Fz, theta).z[0])


def _bracket_root(f: Callable[[float], float], lo: float, hi: float) -> float:
    """Root of an increasing ``f``: widen ``[lo, hi]`` until ``f`` changes sign, then Brent."""
    for _ in range(200):
        if f(lo) <= 0.0:
            break
        lo = 2.0 * lo - hi
    for _ in range(200):
        if f(hi) >= 0.0:
            break
        hi = 2.0 * hi - lo
    return brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps)


def _verify(plan: _Plan, sol: _Planar, s_plan: np.ndarray, nodes: cf.PlanarShape) -> None:
    verify(plan.configuration, plan.model, plan.l, plan.w, plan.SE, plan.law, (sol.Fx, sol.Fz), sol.theta,
           s_plan, nodes, target=plan.planar if plan.configuration in ("both_fixed", "spring") else None,
           spring=plan.k if plan.configuration == "spring" else None)


# ------------------------------------------------------ end-force family
def _no_equilibrium(plan: _Plan, thr: float, where: str) -> NoEquilibrium:
    return NoEquilibrium(
        f"no smooth static equilibrium of the redistribution wire ({plan.configuration}): "
        f"string.stiffness = {plan.SE * plan.W:.6g} is below the existence threshold "
        f"SE = {thr * plan.W:.6g}{where} (the stretch would be negative where the tension is least)",
        threshold=thr * plan.W,
    )


def _given_force(plan: _Plan) -> _Planar:
    """Hanging (``F = 0``) and end-force cases: ``F`` is known, ``Theta`` explicit (eq 94)."""
    Fx, Fz = plan.planar if plan.configuration == "end_force" else (0.0, 0.0)
    l, w, SE = plan.l, plan.w, plan.SE
    if plan.model != "redistribution" or math.isinf(SE):
        return _Planar(Fx, Fz, 0.0)
    thr = 0.5 * w * l if plan.configuration == "hanging" else cf.redistribution_end_force_threshold(l, w, Fx, Fz)
    if SE < thr:
        raise _no_equilibrium(plan, thr, "")
    return _Planar(Fx, Fz, cf.redistribution_theta(l, w, SE, Fx, Fz))


# ------------------------------------------------------- both ends fixed
def _damped_newton(
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    F0: np.ndarray,
    tol: Callable[[np.ndarray], float],
    max_iter: int = 100,
) -> np.ndarray | None:
    """Damped Newton on ``res(F) = 0`` keeping ``Fx > 0``; None if it does not converge.

    ``evaluate(F)`` returns the residual and its Jacobian, ``tol(F)`` the
    rounding floor of the residual there. The Newton step is a descent
    direction of ``|res|`` whenever the Jacobian is nonsingular, so
    backtracking on that norm is safe.
    """
    F = np.array(F0, dtype=float)
    res, jac = evaluate(F)
    norm = float(np.linalg.norm(res))
    for _ in range(max_iter):
        if norm <= tol(F):
            return F
        try:
            step = -np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            return None
        lam = 1.0
        while lam > 1e-10:
            trial = F + lam * step
            if trial[0] > 0.0 and np.all(np.isfinite(trial)):
                res_try, j_try = evaluate(trial)
                n_try = float(np.linalg.norm(res_try))
                if n_try < (1.0 - 1e-4 * lam) * norm:
                    break
            lam *= 0.5
        else:
            # no decrease possible: converged to rounding, or stuck
            return F if norm <= 1e3 * tol(F) else None
        F, res, jac, norm = trial, res_try, j_try, n_try
    return F if norm <= 1e3 * tol(F) else None


def _newton(
    l: float, w: float, SE: float, model: str, target: np.ndarray, F0: np.ndarray, max_iter: int = 100
) -> np.ndarray | None:
    """Damped Newton on the closed-form ``r(l; F) = target`` keeping ``Fx > 0``; None if it fails."""
    # rounding floor: the end position sums terms as large as the elastic stretch l |N|/SE
    load = float(np.linalg.norm(F0)) + w * l
    floor = _ROOT_RTOL * max(l, float(np.linalg.norm(target)), l * load / SE)

    def evaluate(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r_end, jac, _ = cf.end_position_and_jacobian(l, w, SE, F[0], F[1], model)
        return r_end - target, jac

    return _damped_newton(evaluate, F0, lambda F: floor, max_iter)


def _general_newton(plan: _Plan, target: np.ndarray, F0: np.ndarray) -> np.ndarray | None:
    """Damped Newton on the quadrature ``r(l; F) = target`` for the plan's law."""
    family = _family(plan)
    law, l, w = plan.law, plan.l, plan.w

    def evaluate(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r_end, jac = family(F)
        return r_end - target, jac

    def floor(F: np.ndarray) -> float:
        # the quadrature sums terms as large as l stretch(max |N|)
        top = float(law.stretch(np.array(np.hypot(F[0], abs(F[1]) + w * l))))
        return _ROOT_RTOL * max(l, float(np.linalg.norm(target)), l * top)

    return _damped_newton(evaluate, F0, floor)


class _RedistributionBranch:
    """The physical branch ``F(t)``, ``t = 1/SE``, of a redistribution wire between two supports or on a spring.

    Starts at the inextensible string (``t = 0``) and is followed by
    continuation (tangent predictor, Newton corrector) while the stretch
    stays positive everywhere; in that region the Jacobian (``J``, or
    ``1 + k J`` with a spring) is positive definite, so the branch has no
    fold and the first ``t`` where the minimum stretch becomes negative ends
    it (the existence threshold is ``SE = 1/t`` there). Solved points are
    kept so that repeated queries (the threshold bisection) restart from the
    nearest solved ``t`` below.
    """

    def __init__(self, plan: _Plan) -> None:
        self.plan = replace(plan, model="redistribution", law=None)
        l, w = plan.l, plan.w
        self.target = np.array(plan.planar)
        if plan.configuration == "spring":
            # the inextensible string on the spring, from the spring force of the hanging end (0, -l)
            F0 = self._solve(math.inf, -plan.k * (np.array([0.0, -l]) - self.target), 100)
        else:
            F0 = _newton(l, w, math.inf, "redistribution", self.target,
                         np.array(cf.inextensible_end_force_between(l, w, *self.target)))
        if F0 is None:  # pragma: no cover - the inextensible problem is convex
            raise UnverifiedSolution(f"could not solve the inextensible string ({plan.configuration})")
        self._known: list[tuple[float, np.ndarray]] = [(0.0, F0)]
        self._end = math.inf  # smallest t known to lie beyond the branch's end

    def _solve(self, SE: float, guess: np.ndarray, max_iter: int) -> np.ndarray | None:
        plan = self.plan
        if plan.configuration == "spring":
            return _spring_newton(replace(plan, SE=SE), guess, max_iter)
        return _newton(plan.l, plan.w, SE, "redistribution", self.target, guess, max_iter=max_iter)

    def _tangent(self, t: float, F: np.ndarray) -> np.ndarray:
        """``dF/dt`` along the branch: ``-J^{-1} dR/dt``, ``dR/dt = int N ds - (I/l) grad I`` (times ``k``)."""
        l, w = self.plan.l, self.plan.w
        SE = math.inf if t == 0.0 else 1.0 / t
        _, jac, _ = cf.end_position_and_jacobian(l, w, SE, F[0], F[1], "redistribution")
        X, Z = cf.unit_tangent_integral(np.array([l]), l, w, F[0], F[1])
        i_over_l = cf.force_norm_integral(l, w, F[0], F[1]) / l
        drdt = np.array([F[0] * l, (F[1] - w * l) * l + 0.5 * w * l * l]) - i_over_l * np.array([X[0], Z[0]])
        if self.plan.configuration == "spring":
            k = self.plan.k
            return -np.linalg.solve(np.eye(2) + k * jac, k * drdt)
        return -np.linalg.solve(jac, drdt)

    def _physical(self, t: float, F: np.ndarray) -> bool:
        l, w, SE = self.plan.l, self.plan.w, 1.0 / t
        theta = cf.redistribution_theta(l, w, SE, F[0], F[1])
        return cf.min_stretch(l, w, SE, F[0], F[1], theta) >= 0.0

    def force(self, t: float) -> np.ndarray | None:
        """``F`` at ``t = 1/SE`` (``t > 0``), or None if ``t`` lies beyond the end of the branch."""
        if t >= self._end:
            return None
        t0, F = max((k for k in self._known if k[0] <= t), key=lambda k: k[0])
        dt = t - t0
        while t0 < t:
            t1 = min(t0 + dt, t, max(2.0 * t0, _T_FIRST))
            try:
                guess = F + (t1 - t0) * self._tangent(t0, F)
            except np.linalg.LinAlgError:
                guess = F
            F1 = self._solve(1.0 / t1, guess, 12)
            if F1 is None:
                dt = 0.25 * (t1 - t0)
                if dt < 1e-10 * t:  # pragma: no cover - J is positive definite on the branch
                    self._end = t
                    return None
                continue
            if not self._physical(t1, F1):
                self._end = t1
                return None
            dt = 2.0 * (t1 - t0)
            t0, F = t1, F1
            self._known.append((t0, F))
        return F


def _vertical_force(l: float, w: float, SE: float, model: str, H: float) -> tuple[float, float]:
    """Both supports on one vertical (``D = 0``): ``Fx = 0`` and ``Fz`` in closed form.

    With ``p = Fz - w l/2`` the string is folded at ``A = 0`` when
    ``|p| < w l/2``.

    * elastic: ``H = l p/SE + clip(2 p/w, -l, l)`` is piecewise linear and
      increasing in ``p``;
    * redistribution (``|H| <= l``): with ``q = 2 p/(w l)``,
      ``H = l q + beta q (1 - q^2)``, ``beta = w l^2/(4 SE)``. The physical
      root (positive stretch ``1 - (w l/(4 SE))(1 + q^2)`` at the fold) lies
      on the increasing middle branch ``|q| < sqrt((1 + l/beta)/3)``, where
      it is unique; it is returned whatever its stretch (the caller checks).
    """
    half = 0.5 * w * l
    if model == "redistribution":
        beta = w * l * l / (4.0 * SE)
        qm = 1.0 if beta <= 0.5 * l else math.sqrt((1.0 + l / beta) / 3.0)

        def z_end(q: float) -> float:
            return l * q + beta * q * (1.0 - q * q) - H

        lo, hi = z_end(-qm), z_end(qm)
        if lo == 0.0 or hi == 0.0:  # a taut vertical wire: q = -1 or 1, the hanging string
            q = -qm if lo == 0.0 else qm
        else:
            q = brentq(z_end, -qm, qm, xtol=1e-16, rtol=4 * np.finfo(float).eps)
        return 0.0, half * (1.0 + q)
    slope_fold = l / SE + 2.0 / w
    p = H / slope_fold
    if abs(p) > half:  # straight: the fold has left the string
        p = (H - math.copysign(l, H)) * SE / l
    return 0.0, half + p


def _both_fixed_force(plan: _Plan, branch: _RedistributionBranch | None = None) -> _Planar:
    """Force at end b that brings the end-force family to the second support.

    Raises
    ------
    CaseError
        ``SE = inf`` (or the redistribution wire) with a chord that the
        string cannot span without infinite tension, or ``g = 0`` with a
        slack chord (shape undetermined).
    """
    l, w, SE, model = plan.l, plan.w, plan.SE, plan.model
    D, H = plan.planar
    chord = math.hypot(D, H)
    if D <= 1e-14 * l:
        D = 0.0
    inextensible = math.isinf(SE)
    taut = chord >= l * (1.0 - 1e-12)
    if w == 0.0:
        return _weightless(plan, chord)
    if inextensible and taut:
        raise CaseError(
            f"ends: the chord between the fixed ends is {chord * plan.L:.6g} but the inextensible string "
            f"(string.stiffness = inf) has length {l * plan.L:.6g}; it cannot reach (the chord must be < length)"
        )
    if model == "redistribution" and taut and D > 0.0:
        raise CaseError(
            f"ends: the chord between the fixed ends ({chord * plan.L:.6g}) equals the wire length "
            f"{l * plan.L:.6g}: the redistribution wire would be straight with unbounded tension (no smooth "
            "equilibrium); shorten the chord"
        )
    if plan.law is not None:
        return _general_both_fixed(plan, D, H)
    if D == 0.0:
        Fx, Fz = _vertical_force(l, w, SE, "elastic" if inextensible else model, H)
        theta = cf.redistribution_theta(l, w, SE, Fx, Fz) if model == "redistribution" else 0.0
        return _Planar(Fx, Fz, theta, math.inf)
    target = np.array([D, H])
    if model == "redistribution" and not inextensible:
        branch = branch or _RedistributionBranch(plan)
        F = branch.force(1.0 / SE)
        if F is None:
            raise _below_threshold(plan, _both_fixed_threshold(plan, branch))
        return _Planar(F[0], F[1], cf.redistribution_theta(l, w, SE, F[0], F[1]), w / F[0])
    F = _newton(l, w, SE, "elastic", target, _initial_force(l, w, SE, D, H))
    if F is None:  # pragma: no cover - convex problem
        raise UnverifiedSolution("the both-ends-fixed root solve did not converge")
    return _Planar(F[0], F[1], 0.0, w / F[0])


def _general_both_fixed(plan: _Plan, D: float, H: float) -> _Planar:
    """Both ends fixed, any increasing law: Newton from the linear law's root (nominal ``SE``)."""
    l, w = plan.l, plan.w
    if D == 0.0:
        # Fx = 0: z(l; Fz) is increasing in Fz (the fold moves along the string)
        Fz = _bracket_root(lambda Fz: _end_height(plan, Fz) - H, 0.0, w * l)
        return _Planar(0.0, Fz, 0.0, math.inf)
    linear = _both_fixed_force(replace(plan, law=None, model="elastic"))
    F = _general_newton(plan, np.array([D, H]), np.array([linear.Fx, linear.Fz]))
    if F is None:  # pragma: no cover - convex problem
        raise UnverifiedSolution("the both-ends-fixed root solve of the tabulated law did not converge")
    return _Planar(F[0], F[1], 0.0, w / F[0])


def _initial_force(l: float, w: float, SE: float, D: float, H: float) -> np.ndarray:
    """Start for Newton: the inextensible catenary if it exists, else the straight stretched string."""
    chord = math.hypot(D, H)
    if chord < l * (1.0 - 1e-9):
        return np.array(cf.inextensible_end_force_between(l, w, D, H))
    tension = SE * max(chord / l - 1.0, 0.0) + w * l
    return np.array([tension * D / chord, tension * H / chord + 0.5 * w * l])


def _weightless(plan: _Plan, chord: float) -> _Planar:
    """``g = 0``: a straight string along the chord (elastic, chord > l); otherwise undetermined."""
    if plan.model == "elastic" and not math.isinf(plan.SE) and chord > plan.l:
        if plan.law is None:
            tension = plan.SE * (chord / plan.l - 1.0)
        else:
            law = plan.law
            tension = _bracket_root(lambda T: float(law.stretch(np.array(T))) - chord / plan.l,
                                    0.0, plan.SE * (chord / plan.l - 1.0))
        D, H = plan.planar
        return _Planar(tension * D / chord, tension * H / chord, 0.0, 0.0)
    raise CaseError(
        "gravity.g = 0 with both ends fixed: the static shape is undetermined unless an elastic "
        f"string is stretched (chord {chord * plan.L:.6g} > length {plan.l * plan.L:.6g})"
    )


# ------------------------------------------------------------- spring end
def _spring_force(plan: _Plan) -> _Planar | None:
    """End b on a spring ``k`` to the anchor ``p``: the root of ``G(F) = F + k (r(l; F) - p)``.

    ``dG/dF = 1 + k J`` with the symmetric ``J = dr(l)/dF`` of the family;
    for the elastic string (any increasing law) it is positive definite
    and the root is unique. The redistribution wire follows its branch from
    the inextensible string (:class:`_RedistributionBranch`); None beyond
    the branch's end (below the threshold). On a vertical the root is
    found by bracketing and the caller checks its stretch.
    """
    l, w, SE, k = plan.l, plan.w, plan.SE, plan.k
    D, H = plan.planar
    p = np.array([D, H])
    model = plan.model
    if model == "redistribution" and math.isinf(SE):
        model = "elastic"  # the inextensible limit of both models
    if w == 0.0:
        return _weightless_spring(plan, model)
    if D <= 1e-14 * l:
        # Fx = 0: Fz + k (z(l; Fz) - H) is increasing in Fz (elastic: z(l) is)
        def g(Fz: float) -> float:
            return Fz + k * (_end_height(plan, Fz, model) - H)

        Fz = _bracket_root(g, -w * l, w * l)
        theta = cf.redistribution_theta(l, w, SE, 0.0, Fz) if model == "redistribution" else 0.0
        return _Planar(0.0, Fz, theta)

    if model == "redistribution":
        F = _RedistributionBranch(plan).force(1.0 / SE)
        if F is None:
            return None
        return _Planar(F[0], F[1], cf.redistribution_theta(l, w, SE, F[0], F[1]))
    # start: the spring force with the end where the string would hang (F = 0), Fx = k D > 0
    F0 = -k * (np.array([0.0, _end_height(plan, 0.0, "elastic")]) - p)
    F = _spring_newton(replace(plan, model="elastic"), F0)
    if F is None:
        raise UnverifiedSolution("the spring-end root solve did not converge")  # pragma: no cover - convex
    return _Planar(F[0], F[1], 0.0)


def _spring_newton(plan: _Plan, F0: np.ndarray, max_iter: int = 100) -> np.ndarray | None:
    """Damped Newton on ``G(F) = F + k (r(l; F) - p) = 0``, ``dG/dF = 1 + k J``; None if it fails."""
    l, w, SE, k = plan.l, plan.w, plan.SE, plan.k
    p = np.array(plan.planar)
    family = _family(plan)

    def evaluate(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r_end, jac = family(F)
        return F + k * (r_end - p), np.eye(2) + k * jac

    def floor(F: np.ndarray) -> float:
        # rounding floor: k times the terms summed in the end position (as large as l stretch)
        load = float(np.linalg.norm(F)) + w * l
        top = float(plan.law.stretch(np.array(load))) if plan.law is not None else 1.0 + load / SE
        return _ROOT_RTOL * max(load, k * max(l, float(np.linalg.norm(p)), l * top))

    return _damped_newton(evaluate, F0, floor, max_iter)


def _weightless_spring(plan: _Plan, model: str) -> _Planar:
    """``g = 0``: the string lies straight towards the anchor, with ``|F| = k (|p| - l stretch(|F|))``."""
    l, SE, k = plan.l, plan.SE, plan.k
    D, H = plan.planar
    reach = math.hypot(D, H)
    if model != "elastic" or reach <= l:
        raise CaseError(
            "gravity.g = 0 with a spring end: the static shape is undetermined unless an elastic string "
            f"is stretched (anchor at distance {reach * plan.L:.6g} > length {l * plan.L:.6g})"
        )
    law = plan.law or general.Response.linear(SE)
    T = _bracket_root(lambda T: T - k * (reach - l * float(law.stretch(np.array(T)))), 0.0, k * reach)
    return _Planar(T * D / reach, T * H / reach, 0.0)


# ------------------------------------------------------------- assembling
def _min_stretch(plan: _Plan, sol: _Planar) -> float:
    return cf.min_stretch(plan.l, plan.w, plan.SE, sol.Fx, sol.Fz, sol.theta)


def _below_threshold(plan: _Plan, thr: float) -> NoEquilibrium:
    return _no_equilibrium(plan, thr, " for this geometry")


def _solve_planar(plan: _Plan) -> _Planar:
    if plan.configuration in ("hanging", "end_force"):
        return _given_force(plan)
    if plan.configuration == "spring":
        sol = _spring_force(plan)
        if sol is None or plan.model == "redistribution" and _min_stretch(plan, sol) < 0.0:
            raise _below_threshold(plan, _spring_threshold(plan))
        return sol
    sol = _both_fixed_force(plan)
    if plan.model == "redistribution" and _min_stretch(plan, sol) < 0.0:  # vertical supports
        raise _below_threshold(plan, _both_fixed_threshold(plan))
    return sol


def _to_space(plan: _Plan, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    return plan.origin + plan.L * (np.outer(x, plan.e_h) + np.outer(z, plan.e_z))


def _planar_shape(plan: _Plan, sol: _Planar, s: np.ndarray) -> cf.PlanarShape:
    l, w, SE = plan.l, plan.w, plan.SE
    if plan.law is None:
        return cf.end_force_shape(s, l, w, SE, sol.Fx, sol.Fz, sol.theta)
    return general.shape(plan.law, s, l, w, sol.Fx, sol.Fz)


def _assemble(plan: _Plan, sol: _Planar, s: np.ndarray) -> StaticSolution:
    """Sample the solved plan at ``s`` (dimensional), verify it, and scale it back."""
    l, w, L, W = plan.l, plan.w, plan.L, plan.W
    s_nd = s / L
    s_nd[-1] = l  # exactly the far end
    # a mirrored plan is parametrised from the other end: evaluate at l - s, then reverse
    s_plan = (l - s_nd)[::-1] if plan.mirrored else s_nd
    nodes = _planar_shape(plan, sol, s_plan)
    mids = _planar_shape(plan, sol, 0.5 * (s_plan[1:] + s_plan[:-1]))
    _verify(plan, sol, s_plan, nodes)
    force_far = W * (sol.Fx * plan.e_h + sol.Fz * plan.e_z)
    force_near = -W * (sol.Fx * plan.e_h + (sol.Fz - w * l) * plan.e_z)
    position = _to_space(plan, nodes.x, nodes.z)
    arrays = [position, nodes.stretch, W * nodes.tension, mids.stretch, W * mids.tension]
    if plan.mirrored:
        arrays = [arr[::-1].copy() for arr in arrays]
        force_a, force_b = force_far, force_near
    else:
        force_a, force_b = force_near, force_far
    position, stretch, tension, seg_stretch, seg_tension = arrays
    if not all(np.all(np.isfinite(arr)) for arr in (*arrays, force_a, force_b)):
        raise UnverifiedSolution(
            f"the static solution ({plan.configuration}) overflows in the case's units (positions up to "
            f"{L:.3g} m times the stretch, forces up to {W:.3g} N times the nondimensional force)"
        )
    return StaticSolution(
        s=s,
        position=position,
        stretch=stretch,
        tension=tension,
        segment_stretch=seg_stretch,
        segment_tension=seg_tension,
        theta=float(sol.theta),
        mu=float(sol.mu) / L if plan.configuration == "both_fixed" else math.nan,
        force_a=force_a,
        force_b=force_b,
        configuration=plan.configuration,
        method="closed_form" if plan.law is None else "quadrature",
        extra={"model": plan.model, "min_stretch": float(_min_stretch(plan, sol)) if plan.law is None
               else float(np.min(nodes.stretch)), "planar_force": (float(W * sol.Fx), float(W * sol.Fz))},
    )


@contextmanager
def _numerical_guard(configuration: str):
    """Turn a floating-point breakdown inside the solve into :class:`UnverifiedSolution` (exit 3)."""
    try:
        with np.errstate(all="ignore"):
            yield
    except CatenariaError:
        raise
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as err:
        # overflow, a NaN met by brentq, a bracket never found, a singular Jacobian
        raise UnverifiedSolution(
            f"the static solve ({configuration}) broke down in floating point ({type(err).__name__}: "
            f"{str(err)[:80]}); no verified solution"
        ) from None


def _nodes(case: Case, s: np.ndarray | None) -> np.ndarray:
    l = case.string.length
    if s is None:
        return node_coordinates(case, solve_static)
    s = np.array(s, dtype=float)
    if s.ndim != 1 or s.size < 2 or s[0] != 0.0 or s[-1] != l or np.any(np.diff(s) <= 0.0):
        raise ValueError(f"s must increase from 0 to string.length = {l!r}, got {s!r}")
    return s


# ------------------------------------------------------------------ fields
def _rotation_to_down(q: np.ndarray) -> np.ndarray:
    """The proper rotation ``R`` with ``R q / |q| = -e_z`` (2 or 3 components)."""
    a = q / np.linalg.norm(q)
    if a.size == 2:
        return np.array([[-a[1], a[0]], [-a[0], -a[1]]])
    b = np.array([0.0, 0.0, -1.0])
    c = float(a @ b)
    if c < -1.0 + 1e-14:  # straight up: half a turn about x
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(a, b)
    V = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + V + V @ V / (1.0 + c)


_DISCRETE = "; the static state is the discrete chain's equilibrium (Newton on the run's residual)"


def _needs_tilt(case: Case) -> bool:
    """Whether the case has more than the paper's loads (fields, a fluid, end masses)."""
    ends = (case.ends.a, case.ends.b)
    return bool(case.fields or case.masses or (case.fluid is not None and case.fluid.density > 0.0)
                or any(end.mass or end.volume or end.drag_area for end in ends))


def _tilted(case: Case) -> tuple[Case, np.ndarray]:
    """A case with uniform loads as the same case under a tilted gravity, and the rotation ``R`` to it.

    The weight per unit length ``q = -(lam - rho_f A) g e_z + sum f`` (gravity,
    buoyancy, uniform fields) is uniform, so in the frame where ``q`` points
    down the case is the paper's catenary with ``g' = |q| / lam``; a point
    mass at a free or forced end is the end force ``-(M - rho_f V) g e_z``
    (the end-force family). Supports, anchors and end forces are rotated by
    ``R``, the solution is rotated back by ``R^T``.
    """
    kinds = sorted({spec.kind for spec in case.fields} - {"uniform"})
    if kinds:
        raise NoClosedForm(f"fields: kind = {' and '.join(repr(k) for k in kinds)} has no closed-form statics"
                           + _DISCRETE)
    if case.masses:
        raise NoClosedForm("masses: a point mass along the line joins two catenary arcs, not solved in closed form"
                           + _DISCRETE)
    fluid, spec = case.fluid, case.string
    rho = 0.0 if fluid is None else fluid.density
    if rho > 0.0 and fluid.current is not None and np.any(fluid.current_function.value(0.0)):
        dragged = spec.diameter > 0.0 and (spec.drag_normal > 0.0 or spec.drag_tangential > 0.0)
        if dragged or any(getattr(case.ends, n).drag_area for n in ("a", "b")):
            raise NoClosedForm("fluid.current: the drag of a steady current depends on the line's shape, "
                               "no closed form" + _DISCRETE)
    dim = case.dimension
    g = case.gravity.g
    q = uniform_load(case)  # every field is uniform here
    data = case.to_dict()
    for key in ("fields", "fluid", "masses", "initial"):  # a start is not part of statics (its vectors are in the old frame)
        data.pop(key, None)
    norm = float(np.linalg.norm(q))
    R = np.eye(dim) if norm == 0.0 else _rotation_to_down(q)
    data["gravity"] = {"g": norm / case.string.density, "ramp_time": 0.0}
    for name in ("a", "b"):
        spec, end = getattr(case.ends, name), data["ends"][name]
        end.pop("motion", None)
        for key in ("mass", "volume", "drag_area"):
            end.pop(key, None)
        body = np.zeros(dim)
        body[-1] = -((spec.mass or 0.0) - rho * (spec.volume or 0.0)) * g
        if np.any(body) and spec.kind == "spring":
            raise NoClosedForm(f"ends.{name}.mass: a body on a spring end is not solved in closed form" + _DISCRETE)
        if spec.position is not None:
            end["position"] = [float(x) for x in R @ np.asarray(spec.position, float)]
        if spec.force is not None or np.any(body):
            force = body if spec.force is None else body + np.asarray(spec.force_function.value(0.0), float)
            end.update(kind="force", force=[float(x) for x in R @ force])
    from ..case import case_from_dict

    return case_from_dict(data), R


def _solve_tilted(case: Case, s: np.ndarray | None) -> StaticSolution:
    nodes = _nodes(case, s)
    tilted, R = _tilted(case)
    sol = solve_static(tilted, nodes)
    # rows of positions are vectors: r = R^T r' is r'_row @ R
    return replace(sol, position=sol.position @ R, force_a=R.T @ sol.force_a, force_b=R.T @ sol.force_b,
                   extra=dict(sol.extra, tilt=R))


# ------------------------------------------------------------------ public
def solve_static(case: Case, s: np.ndarray | None = None) -> StaticSolution:
    """Static equilibrium of a case, verified before it is returned.

    Parameters
    ----------
    case : Case
        A validated case (:func:`catenaria.case.load_case`). One end must be
        fixed; the other fixed, free, forced (``force_function.value(0)``)
        or on a spring.
    s : array_like, optional
        Unstretched arc lengths to sample at, increasing from 0 to ``l``
        (a run's ``Mesh.s``); default: the case's own mesh
        (:func:`~catenaria.statics.sampling.node_coordinates`).

    Returns
    -------
    StaticSolution
        Sampled at ``s`` and at the midpoints; ``configuration`` is
        ``"hanging"``, ``"end_force"``, ``"both_fixed"`` or ``"spring"``;
        ``method`` is ``"closed_form"`` (linear law) or ``"quadrature"``;
        ``tension`` is ``|N|``, the magnitude of the internal force (equal
        to ``SE (|r_s| - 1 - Theta)`` for the linear law with finite ``SE``).

    Raises
    ------
    NoEquilibrium
        Redistribution model below the existence threshold (``.threshold``
        carries it when known).
    UnverifiedSolution
        The solution failed its post-solve check (:mod:`.verify`).
    CaseError
        A geometry the model cannot take: chord ``>= l`` for ``SE = inf``
        (or a non-vertical chord equal to ``l`` for the redistribution wire),
        or ``g = 0`` with both ends fixed and a slack chord.

    Examples
    --------
    Hanging from one end (the paper's eq 23): the stretch at the support is
    ``1 + w l / SE``.

    >>> case = cat.load_case("cases/paper/fig3.toml", {"string.stiffness": 2.0})
    >>> sol = cat.solve_static(case)
    >>> sol.configuration, sol.method
    ('hanging', 'closed_form')
    >>> w, l = case.weight_per_length, case.string.length
    >>> bool(np.isclose(sol.stretch[0], 1 + w * l / 2.0))
    True
    """
    if case.surfaces:  # a frictionless plane: the catenary of the plane; other surfaces: NoClosedForm
        return solve_on_surfaces(case, _nodes(case, s), solve_static)
    if _needs_tilt(case):
        if case.seabed is not None and not np.array_equal(_tilted(case)[1], np.eye(case.dimension)):
            # the seabed stays where it is: only a weight that still points down (a submerged weight) keeps
            # the closed form on it
            raise NoClosedForm("seabed: with loads that tilt the weight (fields, a buoyant line) the line on the "
                               "seabed has no closed form" + _DISCRETE)
        return _solve_tilted(case, s)
    nodes = _nodes(case, s)
    if case.seabed is not None:
        on_bed = solve_on_seabed(case, nodes)
        if on_bed is not None:
            return on_bed
    plan = _plan(case)
    with _numerical_guard(plan.configuration):
        sol = _assemble(plan, _solve_planar(plan), nodes)
    if case.seabed is not None:
        _clear_of_seabed(case, sol)
    return sol


def _clear_of_seabed(case: Case, sol: StaticSolution) -> None:
    """A solution without the seabed holds with it only if no node lies below it."""
    n, c = case.seabed.plane(case.dimension)
    depth = float(np.max(c - sol.position @ n))
    if depth > 1e-9 * max(case.string.length, abs(c)):
        raise NoClosedForm(
            f"seabed: the line touches it {depth:.3g} m deep without a seabed, and is not a line anchored on a "
            "horizontal seabed (the closed form's case); the static state is the discrete chain's equilibrium "
            "with the seabed's penalty contact (Newton on the run's residual)")


def _bisect_threshold(exists: Callable[[float], bool], w: float, l: float) -> float:
    """Bisection (in ``log SE``) for the smallest ``SE`` where ``exists`` holds."""
    hi = w * l
    while not exists(hi):
        hi *= 2.0
        if hi > 1e12 * w * l:  # pragma: no cover - would need a pathological geometry
            raise NoEquilibrium("no redistribution equilibrium found for any stiffness")
    lo = 0.5 * hi
    while exists(lo):
        hi, lo = lo, 0.5 * lo
        if lo < 1e-12 * w * l:
            return 0.0
    while hi / lo - 1.0 > _THRESHOLD_RTOL:
        mid = math.sqrt(hi * lo)
        if exists(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _both_fixed_threshold(plan: _Plan, branch: _RedistributionBranch | None = None) -> float:
    """Bisection on the existence of a positive-stretch root."""
    l, w = plan.l, plan.w
    D, H = plan.planar
    vertical = D <= 1e-14 * l
    if math.hypot(D, H) >= l * (1.0 - 1e-12):
        # taut: on a vertical it is the hanging wire (Appendix A), otherwise the straight
        # wire whose stretch tends to 1 for every SE
        return 0.5 * w * l if vertical else 0.0
    if not vertical:
        branch = branch or _RedistributionBranch(plan)

    def exists(SE: float) -> bool:
        if branch is not None:
            return branch.force(1.0 / SE) is not None
        trial = replace(plan, SE=SE, model="redistribution")
        return _min_stretch(trial, _both_fixed_force(trial)) >= 0.0

    return _bisect_threshold(exists, w, l)


def _spring_threshold(plan: _Plan) -> float:
    """Bisection on the existence of a positive-stretch spring root (on the branch unless vertical)."""
    branch = None if plan.planar[0] <= 1e-14 * plan.l or plan.w == 0.0 else _RedistributionBranch(plan)

    def exists(SE: float) -> bool:
        if branch is not None:
            return branch.force(1.0 / SE) is not None
        trial = replace(plan, SE=SE, model="redistribution")
        sol = _spring_force(trial)
        return sol is not None and _min_stretch(trial, sol) >= 0.0

    return _bisect_threshold(exists, plan.w, plan.l)


def threshold(case: Case) -> float:
    """Smallest stiffness ``SE`` with a smooth redistribution equilibrium for the case's geometry.

    The case's ends, length and weight are used with the model taken as
    ``"redistribution"`` (the stiffness of the case is ignored).

    * hanging: ``w l/2`` exactly (eq 74, Appendix A);
    * end force: ``I(F)/l - min_s |N(s)|`` (the stretch
      ``1 - I/(SE l) + |N|/SE`` of eq 92-94 is then zero at its minimum);
    * both ends fixed: bisection on ``SE`` (relative accuracy 1e-6, the
      value returned is on the existing side) with the criterion "the
      physical root has positive stretch everywhere"; for supports on one
      vertical at distance ``l`` it is the hanging value ``w l/2``;
    * spring end: the same bisection on the spring root's stretch.

    Returns 0.0 when there is no threshold: ``g = 0``, a non-vertical chord
    equal to ``l`` (the straight wire's stretch tends to 1 for every ``SE``,
    although :func:`solve_static` rejects that taut geometry), or a geometry
    whose equilibrium persists down to ``SE = 1e-12 w l``.

    Examples
    --------
    Hanging from one end the threshold is ``w l / 2`` (the paper's eq 73-74):

    >>> hanging = cat.load_case({"string": {"model": "redistribution"}})  # end a fixed at the origin, b free
    >>> round(float(cat.threshold(hanging)), 9)
    0.5
    >>> round(float(cat.threshold(cat.load_case("cases/paper/fig7.toml"))), 6)  # both ends fixed, d = 0.5
    0.136127
    """
    if case.surfaces:  # on a plane: the threshold of the catenary in the plane; other surfaces have none
        return threshold(plane_case(case)[0])
    if case.seabed is not None:
        raise NoClosedForm("seabed: the existence threshold of a wire resting on a seabed has no closed form; "
                           "the discrete static solve decides (initial.shape = 'static', catenaria statics)")
    if _needs_tilt(case):  # a uniform field is a tilted gravity (no closed form for the others)
        return threshold(_tilted(case)[0])
    plan = replace(_plan(case), model="redistribution", law=None)
    l, w = plan.l, plan.w
    if w == 0.0:
        return 0.0
    with _numerical_guard(plan.configuration):
        if plan.configuration == "hanging":
            thr = 0.5 * w * l
        elif plan.configuration == "end_force":
            thr = cf.redistribution_end_force_threshold(l, w, *plan.planar)
        elif plan.configuration == "spring":
            thr = _spring_threshold(plan)
        else:
            thr = _both_fixed_threshold(plan)
    if not math.isfinite(plan.W * thr):
        raise UnverifiedSolution(f"the threshold ({plan.configuration}) overflows: {thr:.3g} w l")
    return plan.W * thr
