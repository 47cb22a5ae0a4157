"""Static equilibrium of a case from the closed forms, and the existence threshold.

Every configuration is reduced to the end-force family of
:mod:`catenaria.statics.closed_forms` (end a fixed, force ``F`` on the
string at end b):

``hanging``
    ``F = 0``.
``end_force``
    ``F`` given.
``both_fixed``
    ``F`` is the root of ``r(l; F) = b - a`` (a 2-D root solve, the
    paper's section 2.3 sketch), see :func:`_both_fixed_force`.

Mirror cases (end a free or forced, end b fixed) are solved with the
reversed parametrisation ``s -> l - s`` (the equations are invariant under
it) and the result is reversed back.

3-D cases are solved in the vertical plane that contains the chord (both
fixed) or the horizontal part of the end force (end force); a hanging
string is vertical. Planar coordinates are ``(X, Z)`` with ``X`` along
the horizontal unit vector ``e_h`` of that plane; the planar horizontal
chord or force component is then ``>= 0``.

Root selection (both ends fixed)
--------------------------------
The end position ``r(l; F)`` is the gradient of a complementary-energy
function of ``F`` whose Hessian ``J`` satisfies, for every unit vector
``v`` (Cauchy-Schwarz on the ``Theta`` term),
``v^T J v >= int (v . n)^2 stretch / |N| ds``, ``n`` the unit normal.
Hence:

* elastic and inextensible strings: ``J`` is positive definite for every
  ``F``, the root is unique, and damped Newton on ``r(l; F) = b - a``
  converges from any start (here the inextensible catenary);
* redistribution wire: ``J`` is positive definite wherever the stretch is
  positive everywhere. The physical root is the one with positive stretch
  everywhere, taken on the branch that starts at the inextensible
  catenary (``1/SE = 0``) and is followed by continuation in ``1/SE``
  (tangent predictor, Newton corrector). While the stretch stays positive
  that branch cannot fold, so it ends only where the minimum stretch
  reaches zero: that is the existence threshold. Below it the root of
  the transcendental equations has negative stretch somewhere and
  :class:`~catenaria.errors.NoEquilibrium` is raised.

Fixed supports are taken at their ``position`` (a prescribed ``motion`` and
a ``release_time`` belong to runs, not to statics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from ..case import Case
from ..configuration import configuration as classify
from ..errors import CaseError, NoEquilibrium
from . import closed_forms as cf
from .solution import StaticSolution

__all__ = ["solve_static", "threshold", "StaticSolution"]

# Both-fixed root: Newton stops at this residual relative to the size of the terms
# summed in the end position (a few ulps), and accepts 1000 times more when rounding
# stops any further decrease. Relative accuracy of the threshold bisection.
_ROOT_RTOL = 4.0 * np.finfo(float).eps
_THRESHOLD_RTOL = 1e-6


@dataclass(frozen=True)
class _Plan:
    """A case reduced to a planar end-force problem."""

    configuration: str
    model: str
    l: float
    w: float
    SE: float
    origin: np.ndarray
    e_h: np.ndarray
    e_z: np.ndarray
    planar: tuple[float, float]  # chord (D, H) for both_fixed, force (Fx, Fz) for end_force
    mirrored: bool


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


def _plan(case: Case) -> _Plan:
    a, b = case.ends.a, case.ends.b
    mirrored = a.kind != "fixed"
    fixed, other = (b, a) if mirrored else (a, b)
    dim = case.dimension
    origin = np.asarray(fixed.position, dtype=float)
    e_z = np.zeros(dim)
    e_z[-1] = 1.0
    configuration = classify(case)
    if configuration == "hanging":
        vec = np.zeros(dim)
    elif configuration == "end_force":
        vec = np.asarray(other.force_function.value(0.0), dtype=float)
    else:
        vec = np.asarray(other.position, dtype=float) - origin
    horizontal, e_h = _split_horizontal(vec)
    return _Plan(
        configuration=configuration,
        model=case.string.model,
        l=case.string.length,
        w=case.weight_per_length,
        SE=case.string.stiffness,
        origin=origin,
        e_h=e_h,
        e_z=e_z,
        planar=(horizontal, float(vec[-1])),
        mirrored=mirrored,
    )


# ------------------------------------------------------ end-force family
def _given_force(plan: _Plan) -> _Planar:
    """Hanging (``F = 0``) and end-force cases: ``F`` is known, ``Theta`` explicit (eq 94)."""
    Fx, Fz = plan.planar if plan.configuration == "end_force" else (0.0, 0.0)
    l, w, SE = plan.l, plan.w, plan.SE
    if plan.model != "redistribution" or math.isinf(SE):
        return _Planar(Fx, Fz, 0.0)
    thr = 0.5 * w * l if plan.configuration == "hanging" else cf.redistribution_end_force_threshold(l, w, Fx, Fz)
    if SE < thr:
        raise NoEquilibrium(
            f"no smooth static equilibrium of the redistribution wire ({plan.configuration}): "
            f"string.stiffness = {SE:.6g} is below the existence threshold SE = {thr:.6g} "
            "(the stretch would be negative near the point of least tension)",
            threshold=thr,
        )
    return _Planar(Fx, Fz, cf.redistribution_theta(l, w, SE, Fx, Fz))


# ------------------------------------------------------- both ends fixed
def _newton(
    l: float, w: float, SE: float, model: str, target: np.ndarray, F0: np.ndarray, max_iter: int = 100
) -> np.ndarray | None:
    """Damped Newton on ``r(l; F) = target`` keeping ``Fx > 0``; None if it does not converge.

    The Newton step is a descent direction of ``|r(l; F) - target|`` whenever
    ``J`` is nonsingular, so backtracking on that norm is safe.
    """
    F = np.array(F0, dtype=float)
    # rounding floor: the end position sums terms as large as the elastic stretch l |N|/SE
    load = float(np.linalg.norm(F)) + w * l
    tol = _ROOT_RTOL * max(l, float(np.linalg.norm(target)), l * load / SE)
    r_end, jac, _ = cf.end_position_and_jacobian(l, w, SE, F[0], F[1], model)
    res = r_end - target
    norm = float(np.linalg.norm(res))
    for _ in range(max_iter):
        if norm <= tol:
            return F
        try:
            step = -np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            return None
        lam = 1.0
        while lam > 1e-10:
            trial = F + lam * step
            if trial[0] > 0.0 and np.all(np.isfinite(trial)):
                r_try, j_try, _ = cf.end_position_and_jacobian(l, w, SE, trial[0], trial[1], model)
                res_try = r_try - target
                n_try = float(np.linalg.norm(res_try))
                if n_try < (1.0 - 1e-4 * lam) * norm:
                    break
            lam *= 0.5
        else:
            # no decrease possible: converged to rounding, or stuck
            return F if norm <= 1e3 * tol else None
        F, res, jac, norm = trial, res_try, j_try, n_try
    return F if norm <= 1e3 * tol else None


class _RedistributionBranch:
    """The physical branch ``F(t)``, ``t = 1/SE``, of a redistribution wire between two supports.

    Starts at the inextensible catenary (``t = 0``) and is followed by
    continuation (tangent predictor, Newton corrector) while the stretch
    stays positive everywhere; in that region the Jacobian is positive
    definite, so the branch has no fold and the first ``t`` where the
    minimum stretch becomes negative ends it (the existence threshold is
    ``SE = 1/t`` there). Solved points are kept so that repeated queries
    (the threshold bisection) restart from the nearest solved ``t`` below.
    """

    def __init__(self, l: float, w: float, D: float, H: float) -> None:
        self.l, self.w = l, w
        self.target = np.array([D, H])
        F0 = np.array(cf.inextensible_end_force_between(l, w, D, H))
        F0 = _newton(l, w, math.inf, "redistribution", self.target, F0)
        if F0 is None:  # pragma: no cover - the inextensible problem is convex
            raise CaseError("could not solve the inextensible catenary between the supports")
        self._known: list[tuple[float, np.ndarray]] = [(0.0, F0)]
        self._end = math.inf  # smallest t known to lie beyond the branch's end

    def _tangent(self, t: float, F: np.ndarray) -> np.ndarray:
        """``dF/dt`` along the branch: ``-J^{-1} dR/dt``, ``dR/dt = int N ds - (I/l) grad I``."""
        l, w = self.l, self.w
        SE = math.inf if t == 0.0 else 1.0 / t
        _, jac, _ = cf.end_position_and_jacobian(l, w, SE, F[0], F[1], "redistribution")
        X, Z = cf.unit_tangent_integral(np.array([l]), l, w, F[0], F[1])
        i_over_l = cf.force_norm_integral(l, w, F[0], F[1]) / l
        drdt = np.array([F[0] * l, (F[1] - w * l) * l + 0.5 * w * l * l]) - i_over_l * np.array([X[0], Z[0]])
        return -np.linalg.solve(jac, drdt)

    def _physical(self, t: float, F: np.ndarray) -> bool:
        SE = 1.0 / t
        theta = cf.redistribution_theta(self.l, self.w, SE, F[0], F[1])
        return cf.min_stretch(self.l, self.w, SE, F[0], F[1], theta) >= 0.0

    def force(self, t: float) -> np.ndarray | None:
        """``F`` at ``t = 1/SE`` (``t > 0``), or None if ``t`` lies beyond the end of the branch."""
        if t >= self._end:
            return None
        t0, F = max((k for k in self._known if k[0] <= t), key=lambda k: k[0])
        dt = t - t0
        while t0 < t:
            t1 = min(t0 + dt, t)
            try:
                guess = F + (t1 - t0) * self._tangent(t0, F)
            except np.linalg.LinAlgError:
                guess = F
            F1 = _newton(self.l, self.w, 1.0 / t1, "redistribution", self.target, guess, max_iter=12)
            if F1 is None:
                dt *= 0.25
                if dt < 1e-10 * t:  # pragma: no cover - J is positive definite on the branch
                    self._end = t
                    return None
                continue
            if not self._physical(t1, F1):
                self._end = t1
                return None
            t0, F = t1, F1
            self._known.append((t0, F))
            dt *= 2.0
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
            f"ends: the chord between the fixed ends is {chord:.6g} but the inextensible string "
            f"(string.stiffness = inf) has length {l:.6g}; it cannot reach (the chord must be < length)"
        )
    if model == "redistribution" and taut and D > 0.0:
        raise CaseError(
            f"ends: the chord between the fixed ends ({chord:.6g}) equals the wire length {l:.6g}: the "
            "redistribution wire would be straight with unbounded tension (no smooth equilibrium); "
            "shorten the chord"
        )
    if D == 0.0:
        Fx, Fz = _vertical_force(l, w, SE, "elastic" if inextensible else model, H)
        theta = cf.redistribution_theta(l, w, SE, Fx, Fz) if model == "redistribution" else 0.0
        return _Planar(Fx, Fz, theta, math.inf)
    target = np.array([D, H])
    if model == "redistribution" and not inextensible:
        branch = branch or _RedistributionBranch(l, w, D, H)
        F = branch.force(1.0 / SE)
        if F is None:
            raise _below_threshold(plan, _both_fixed_threshold(plan, branch))
        return _Planar(F[0], F[1], cf.redistribution_theta(l, w, SE, F[0], F[1]), w / F[0])
    F = _newton(l, w, SE, "elastic", target, _initial_force(l, w, SE, D, H))
    if F is None:  # pragma: no cover - convex problem
        raise CaseError("the both-ends-fixed root solve did not converge")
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
        tension = plan.SE * (chord / plan.l - 1.0)
        D, H = plan.planar
        return _Planar(tension * D / chord, tension * H / chord, 0.0, 0.0)
    raise CaseError(
        "gravity.g = 0 with both ends fixed: the static shape is undetermined unless an elastic "
        f"string is stretched (chord {chord:.6g} > length {plan.l:.6g})"
    )


# ------------------------------------------------------------- assembling
def _min_stretch(plan: _Plan, sol: _Planar) -> float:
    return cf.min_stretch(plan.l, plan.w, plan.SE, sol.Fx, sol.Fz, sol.theta)


def _below_threshold(plan: _Plan, thr: float) -> NoEquilibrium:
    return NoEquilibrium(
        "no smooth static equilibrium of the redistribution wire (both ends fixed): "
        f"string.stiffness = {plan.SE:.6g} is below the existence threshold SE = {thr:.6g} "
        "for this geometry (the stretch would become negative where the tension is least)",
        threshold=thr,
    )


def _solve_planar(plan: _Plan) -> _Planar:
    if plan.configuration != "both_fixed":
        return _given_force(plan)
    sol = _both_fixed_force(plan)
    if plan.model == "redistribution" and _min_stretch(plan, sol) < 0.0:  # vertical supports
        raise _below_threshold(plan, _both_fixed_threshold(plan))
    return sol


def _to_space(plan: _Plan, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    return plan.origin + np.outer(x, plan.e_h) + np.outer(z, plan.e_z)


def _assemble(case: Case, plan: _Plan, sol: _Planar) -> StaticSolution:
    l, w, SE = plan.l, plan.w, plan.SE
    from ..discretisation.mesh import mesh_nodes

    s = mesh_nodes(case)
    # a mirrored plan is parametrised from the other end: evaluate at l - s, then reverse
    s_plan = (l - s)[::-1] if plan.mirrored else s
    nodes = cf.end_force_shape(s_plan, l, w, SE, sol.Fx, sol.Fz, sol.theta)
    mids = cf.end_force_shape(0.5 * (s_plan[1:] + s_plan[:-1]), l, w, SE, sol.Fx, sol.Fz, sol.theta)
    force_far = sol.Fx * plan.e_h + sol.Fz * plan.e_z
    force_near = -(sol.Fx * plan.e_h + (sol.Fz - w * l) * plan.e_z)
    position = _to_space(plan, nodes.x, nodes.z)
    arrays = [position, nodes.stretch, nodes.tension, mids.stretch, mids.tension]
    if plan.mirrored:
        arrays = [arr[::-1].copy() for arr in arrays]
        force_a, force_b = force_far, force_near
    else:
        force_a, force_b = force_near, force_far
    position, stretch, tension, seg_stretch, seg_tension = arrays
    return StaticSolution(
        s=s,
        position=position,
        stretch=stretch,
        tension=tension,
        segment_stretch=seg_stretch,
        segment_tension=seg_tension,
        theta=float(sol.theta),
        mu=float(sol.mu) if plan.configuration == "both_fixed" else math.nan,
        force_a=force_a,
        force_b=force_b,
        configuration=plan.configuration,
        method="closed_form",
        extra={"model": plan.model, "min_stretch": float(_min_stretch(plan, sol)),
               "planar_force": (float(sol.Fx), float(sol.Fz))},
    )


# ------------------------------------------------------------------ public
def solve_static(case: Case) -> StaticSolution:
    """Static equilibrium of a case from the paper's closed forms.

    Parameters
    ----------
    case : Case
        A validated case (:func:`catenaria.case.load_case`). One end must be
        fixed; the other fixed, free or forced (``force_function.value(0)``).

    Returns
    -------
    StaticSolution
        Sampled at the mesh nodes (:func:`catenaria.discretisation.mesh.mesh_nodes`) and at the segment
        midpoints; ``configuration`` is ``"hanging"``, ``"end_force"`` or
        ``"both_fixed"``; ``tension`` is ``|N|``, the magnitude of the internal
        force (equal to ``SE (|r_s| - 1 - Theta)`` for finite ``SE``).

    Raises
    ------
    NoEquilibrium
        Redistribution model below the existence threshold (``.threshold``
        carries it).
    CaseError
        A geometry the model cannot take: chord ``>= l`` for ``SE = inf``
        (or a non-vertical chord equal to ``l`` for the redistribution wire),
        or ``g = 0`` with both ends fixed and a slack chord.
    """
    plan = _plan(case)
    return _assemble(case, plan, _solve_planar(plan))


def _both_fixed_threshold(plan: _Plan, branch: _RedistributionBranch | None = None) -> float:
    """Bisection (in ``log SE``) on the existence of a positive-stretch root."""
    l, w = plan.l, plan.w
    D, H = plan.planar
    vertical = D <= 1e-14 * l
    if math.hypot(D, H) >= l * (1.0 - 1e-12):
        # taut: on a vertical it is the hanging wire (Appendix A), otherwise the straight
        # wire whose stretch tends to 1 for every SE
        return 0.5 * w * l if vertical else 0.0
    if not vertical:
        branch = branch or _RedistributionBranch(l, w, D, H)

    def exists(SE: float) -> bool:
        if branch is not None:
            return branch.force(1.0 / SE) is not None
        trial = replace(plan, SE=SE, model="redistribution")
        return _min_stretch(trial, _both_fixed_force(trial)) >= 0.0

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
      vertical at distance ``l`` it is the hanging value ``w l/2``.

    Returns 0.0 when there is no threshold: ``g = 0``, a non-vertical chord
    equal to ``l`` (the straight wire's stretch tends to 1 for every ``SE``,
    although :func:`solve_static` rejects that taut geometry), or a geometry
    whose equilibrium persists down to ``SE = 1e-12 w l``.
    """
    plan = _plan(case)
    l, w = plan.l, plan.w
    if w == 0.0:
        return 0.0
    if plan.configuration == "hanging":
        return 0.5 * w * l
    if plan.configuration == "end_force":
        return cf.redistribution_end_force_threshold(l, w, *plan.planar)
    return _both_fixed_threshold(plan)
