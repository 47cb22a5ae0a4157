"""Closed-form static shapes of the paper's strings (pure numpy).

Every function here is a pure function of the parameters

``l``
    unstretched length,
``w``
    weight per unstretched length ``lam g`` (gravity along ``-z``),
``SE``
    axial stiffness (``math.inf`` for the inextensible string),
``d``
    horizontal span of the symmetric both-ends-fixed problem,
``Fx, Fz``
    force applied **on** the string at ``s = l`` (end a fixed at the origin),
``s``
    array of unstretched arc lengths in ``[0, l]``,

and returns planar ``(x, z)`` coordinates with end a at the origin.
Equation numbers refer to G. Giordano, *generalized catenaries* (see
``docs/equations.md``).

The workhorse is :func:`end_force_shape`. Integrating the static equation
(eq 24 / eq 75) once gives the internal force
``N(s) = SE (1 - (1+Theta)/|r_s|) r_s = (Fx, A(s))`` with
``A(s) = Fz - w (l - s)``; on the tension branch ``r_s`` is parallel to
``N``, so ``r_s = N/SE + (1+Theta) N/|N|``, the stretch is
``1 + Theta + |N|/SE`` and the effective tension is ``|N|``. Integrating
once more gives eq 58-59 (elastic, ``Theta = 0``) and eq 92-93
(redistribution, ``Theta`` from the length constraint, eq 94). The
hanging string is the case ``F = 0``; the both-ends-fixed string is the
case where ``F`` is chosen so that ``r(l)`` hits the second support.
The paper's own forms for the hanging (eq 23, 73-74) and symmetric
both-fixed (eq 39-47, 86-89) strings are implemented separately from
their own formulas, so that they can be checked against the workhorse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import NoEquilibrium

__all__ = [
    "PlanarShape",
    "internal_force",
    "unit_tangent_integral",
    "force_norm_integral",
    "redistribution_theta",
    "min_force_norm",
    "min_stretch",
    "redistribution_end_force_threshold",
    "end_force_shape",
    "elastic_end_force",
    "redistribution_end_force",
    "inextensible_end_force",
    "end_position_and_jacobian",
    "elastic_hanging",
    "redistribution_hanging",
    "catenary_mu",
    "classical_catenary",
    "elastic_mu",
    "elastic_both_fixed",
    "redistribution_mu",
    "redistribution_both_fixed",
    "inextensible_end_force_between",
]


@dataclass(frozen=True)
class PlanarShape:
    """A planar static shape sampled at the arc lengths ``s``.

    Attributes
    ----------
    x, z : ndarray
        Position relative to end a (``s = 0``).
    stretch : ndarray
        ``|r_s|``.
    tension : ndarray
        Effective tension ``SE (|r_s| - 1 - Theta)``, equal to ``|N|``, the
        magnitude of the internal force (finite also for ``SE = inf``).
    theta : float
        Uniform multiplier ``Theta`` (0 for the elastic string).
    mu : float
        Catenary parameter ``w / Fx`` of the both-fixed family (nan otherwise).
    """

    x: np.ndarray
    z: np.ndarray
    stretch: np.ndarray
    tension: np.ndarray
    theta: float
    mu: float = math.nan


# ----------------------------------------------------------------- helpers
def _asinh_diff(b: np.ndarray | float, a: np.ndarray | float, delta: np.ndarray | float) -> np.ndarray:
    """``asinh(b) - asinh(a)`` without cancellation, given ``delta = b - a`` computed exactly.

    Uses ``asinh b - asinh a = asinh(delta (b + a) / (b sqrt(1+a^2) + a sqrt(1+b^2)))``,
    whose denominator has no cancellation for ``a b > 0``; for ``a b <= 0``
    the plain difference adds magnitudes and is already accurate. Passing
    ``delta`` (``w s/|Fx|``) instead of forming ``b - a`` keeps the relative
    accuracy when the weight is small compared with the force.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    same = a * b > 0
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        den = b * np.sqrt(1.0 + a * a) + a * np.sqrt(1.0 + b * b)
        # the ratio first: (b + a) * delta alone may overflow for huge arguments
        near = np.arcsinh(delta * ((b + a) / den))
    return np.where(same, near, np.arcsinh(b) - np.arcsinh(a))


def internal_force(s: np.ndarray, l: float, w: float, Fx: float, Fz: float) -> tuple[np.ndarray, np.ndarray]:
    """Internal force ``N(s) = (Fx, A(s))``, ``A(s) = Fz - w (l - s)`` (first integral of eq 24/75).

    ``N(s)`` is the force that the part ``[s, l]`` exerts on the part
    ``[0, s]``; ``N(l) = F`` and ``-N(0)`` is the force on the string at end a.
    """
    s = np.asarray(s, dtype=float)
    return np.full_like(s, Fx), Fz - w * (l - s)


def unit_tangent_integral(
    s: np.ndarray, l: float, w: float, Fx: float, Fz: float
) -> tuple[np.ndarray, np.ndarray]:
    """``int_0^s N/|N| ds'``: the inextensible catenary under end force ``F``.

    This is the ``(1+Theta)`` part of eq 58-59 / 92-93,
    ``X = (Fx/w) [asinh(A/|Fx|) - asinh(A0/|Fx|)]``,
    ``Z = (sqrt(Fx^2 + A^2) - sqrt(Fx^2 + A0^2)) / w``, evaluated in forms
    that stay exact for ``Fx = 0`` (a vertical, possibly folded string) and
    ``w = 0`` (a straight string along ``F``). With ``F = 0`` and ``w = 0``
    the direction is undetermined; the limit ``w -> 0+`` (straight down) is used.

    Returns
    -------
    X, Z : ndarray
    """
    s = np.asarray(s, dtype=float)
    _, A = internal_force(s, l, w, Fx, Fz)
    A0 = Fz - w * l
    n = np.hypot(Fx, A)
    n0 = math.hypot(Fx, A0)
    den = n + n0
    if not np.any(den > 0):  # w = 0 and F = 0
        return np.zeros_like(s), -s
    # sqrt(Fx^2+A^2) - sqrt(Fx^2+A0^2) = w s (A + A0) / (|N| + |N0|): no division by w
    with np.errstate(invalid="ignore", divide="ignore"):
        Z = np.where(den > 0, s * (A + A0) / den, 0.0)
    if Fx == 0.0:
        X = np.zeros_like(s)
    elif w == 0.0:
        X = Fx * s / n0
    else:
        f = abs(Fx)
        X = (Fx / w) * _asinh_diff(A / f, A0 / f, w * s / f)
    return X, Z


def force_norm_integral(l: float, w: float, Fx: float, Fz: float) -> float:
    """``I(F) = int_0^l |N(s)| ds`` (closed form via eq 83).

    ``I`` is convex in ``F`` and its gradient is ``int_0^l N/|N| ds``, the
    chord of the inextensible catenary.
    """
    A0 = Fz - w * l
    if w == 0.0:
        return l * math.hypot(Fx, Fz)
    nl, n0 = math.hypot(Fx, Fz), math.hypot(Fx, A0)
    # [A |N|] between A0 and Fz, rewritten with Fz - A0 = w l so that the 1/w cancels exactly
    val = 0.5 * l * (Fz * (Fz + A0) / (nl + n0) + n0)
    if Fx != 0.0:
        f = abs(Fx)
        val += Fx * Fx * float(_asinh_diff(Fz / f, A0 / f, w * l / f)) / (2.0 * w)
    return val


def redistribution_theta(l: float, w: float, SE: float, Fx: float, Fz: float) -> float:
    """Multiplier ``Theta`` of the redistribution string under end force ``F`` (eq 94).

    From the length constraint ``int |r_s| ds = (1+Theta) l + I(F)/SE = l``:
    ``Theta = -I(F) / (SE l)``; 0 for ``SE = inf``.
    """
    return -force_norm_integral(l, w, Fx, Fz) / (SE * l)


def min_force_norm(l: float, w: float, Fx: float, Fz: float) -> float:
    """Minimum over ``[0, l]`` of ``|N(s)|``.

    ``|Fx|`` if the point where ``A(s) = 0`` lies on the string, otherwise
    ``|N|`` at the end nearer to it.
    """
    A0 = Fz - w * l
    if A0 <= 0.0 <= Fz:
        return abs(Fx)
    return min(math.hypot(Fx, A0), math.hypot(Fx, Fz))


def min_stretch(l: float, w: float, SE: float, Fx: float, Fz: float, theta: float) -> float:
    """Minimum over ``[0, l]`` of the stretch ``1 + Theta + |N(s)|/SE``."""
    return 1.0 + theta + min_force_norm(l, w, Fx, Fz) / SE


def redistribution_end_force_threshold(l: float, w: float, Fx: float, Fz: float) -> float:
    """Smallest ``SE`` for which the redistribution wire under end force ``F`` has stretch >= 0.

    With ``Theta = -I/(SE l)`` (eq 94) the minimum stretch is
    ``1 + (min |N| - I/l)/SE``, so the threshold is ``I(F)/l - min |N|``
    (``w l/2`` for ``F = 0``, the hanging wire of eq 74).
    """
    return max(0.0, force_norm_integral(l, w, Fx, Fz) / l - min_force_norm(l, w, Fx, Fz))


# --------------------------------------------------------- end-force family
def end_force_shape(
    s: np.ndarray, l: float, w: float, SE: float, Fx: float, Fz: float, theta: float = 0.0
) -> PlanarShape:
    """Shape of a string fixed at the origin with force ``F`` on its end ``s = l``.

    ``r(s) = int_0^s [N/SE + (1+Theta) N/|N|] ds'`` (eq 58-59 with
    ``Theta = 0``, eq 92-93 with the ``Theta`` of eq 94); with
    ``SE = inf`` the inextensible end-force catenary.

    Parameters
    ----------
    s : array_like
        Arc lengths in ``[0, l]``.
    l, w, SE : float
        Length, weight per length, stiffness (may be ``inf``).
    Fx, Fz : float
        Force on the string at ``s = l``.
    theta : float
        The multiplier ``Theta`` (0: elastic string).

    Returns
    -------
    PlanarShape
        Stretch ``1 + Theta + |N|/SE``, tension ``|N|``.
    """
    s = np.asarray(s, dtype=float)
    X, Z = unit_tangent_integral(s, l, w, Fx, Fz)
    A0 = Fz - w * l
    Nx, A = internal_force(s, l, w, Fx, Fz)
    tension = np.hypot(Nx, A)
    # int_0^s N ds' / SE; zero for SE = inf
    x = Fx * s / SE + (1.0 + theta) * X
    z = (A0 * s + 0.5 * w * s * s) / SE + (1.0 + theta) * Z
    return PlanarShape(x=x, z=z, stretch=1.0 + theta + tension / SE, tension=tension, theta=float(theta))


def elastic_end_force(s: np.ndarray, l: float, w: float, SE: float, Fx: float, Fz: float) -> PlanarShape:
    """Elastic string, end a fixed at the origin, force ``F`` at ``s = l`` (eq 58-59)."""
    return end_force_shape(s, l, w, SE, Fx, Fz, theta=0.0)


def redistribution_end_force(s: np.ndarray, l: float, w: float, SE: float, Fx: float, Fz: float) -> PlanarShape:
    """Redistribution wire, end a fixed at the origin, force ``F`` at ``s = l`` (eq 90-94).

    Boundary condition eq 90, shape eq 92-93, ``Theta`` eq 94.

    The result is a smooth equilibrium only if its stretch is positive
    everywhere, i.e. ``SE >= I(F)/l - min |N|``
    (:func:`redistribution_end_force_threshold`).
    """
    return end_force_shape(s, l, w, SE, Fx, Fz, theta=redistribution_theta(l, w, SE, Fx, Fz))


def inextensible_end_force(s: np.ndarray, l: float, w: float, Fx: float, Fz: float) -> PlanarShape:
    """Classical inextensible string with force ``F`` at ``s = l`` (limit ``SE -> inf`` of eq 58-59)."""
    return end_force_shape(s, l, w, math.inf, Fx, Fz, theta=0.0)


def end_position_and_jacobian(
    l: float, w: float, SE: float, Fx: float, Fz: float, model: str
) -> tuple[np.ndarray, np.ndarray, float]:
    """End position ``r(l; F)`` of the end-force family and its Jacobian ``dr(l)/dF``.

    ``r(l; F) = (1/SE) int N ds + (1+Theta) grad I(F)`` is the gradient of a
    complementary-energy function of ``F``, so the Jacobian is symmetric:
    ``J = (l/SE) 1 + (1+Theta) H_I [- grad I grad I^T / (SE l)]``, the last
    term for the redistribution model (``Theta`` depends on ``F``), with
    ``H_I = int (1 - t t^T)/|N| ds`` (``t = N/|N|``) in closed form.
    Needs ``w > 0`` and ``Fx != 0``.

    Returns
    -------
    r_end : ndarray, shape (2,)
    jac : ndarray, shape (2, 2)
    theta : float
    """
    X, Z = unit_tangent_integral(np.array([l]), l, w, Fx, Fz)
    grad_i = np.array([X[0], Z[0]])
    theta = redistribution_theta(l, w, SE, Fx, Fz) if model == "redistribution" else 0.0
    c = 1.0 + theta
    A0 = Fz - w * l
    r_end = np.array([Fx * l / SE, (A0 * l + 0.5 * w * l * l) / SE]) + c * grad_i
    f = abs(Fx)
    nl, n0 = math.hypot(Fx, Fz), math.hypot(Fx, A0)
    hxx = (float(_asinh_diff(Fz / f, A0 / f, w * l / f)) - (Fz / nl - A0 / n0)) / w
    hxz = -Fx * l * (Fz + A0) / (nl * n0 * (nl + n0))
    hzz = (Fz / nl - A0 / n0) / w
    jac = np.eye(2) * (l / SE) + c * np.array([[hxx, hxz], [hxz, hzz]])
    if model == "redistribution":
        jac -= np.outer(grad_i, grad_i) / (SE * l)
    return r_end, jac, theta


# ------------------------------------------------------------------ hanging
def elastic_hanging(s: np.ndarray, l: float, w: float, SE: float) -> PlanarShape:
    """Elastic string hanging from the origin, free at ``s = l`` (eq 23).

    ``z(s) = w s^2/(2 SE) - s - w l s/SE``, stretch ``1 + w (l - s)/SE``,
    tension ``w (l - s)``.
    """
    s = np.asarray(s, dtype=float)
    z = w * s * s / (2.0 * SE) - s - w * l * s / SE
    tension = w * (l - s)
    return PlanarShape(x=np.zeros_like(s), z=z, stretch=1.0 + tension / SE, tension=tension, theta=0.0)


def redistribution_hanging(s: np.ndarray, l: float, w: float, SE: float) -> PlanarShape:
    """Redistribution wire hanging from the origin, free at ``s = l`` (eq 73-74).

    ``Theta = -w l/(2 SE)``, ``z(s) = -s - w s (l - s)/(2 SE)``, stretch
    ``1 + (w/SE)(l/2 - s)``, which is positive everywhere iff
    ``SE >= w l/2`` (the function does not check it).
    """
    s = np.asarray(s, dtype=float)
    theta = -w * l / (2.0 * SE)
    z = -s - w * s * (l - s) / (2.0 * SE)
    stretch = 1.0 + (w / SE) * (0.5 * l - s)
    return PlanarShape(x=np.zeros_like(s), z=z, stretch=stretch, tension=w * (l - s), theta=theta)


# ------------------------------------------------- symmetric both-ends-fixed
def _expand_bracket(f, lo: float, hi: float, limit: int = 200) -> float:
    """Double ``hi`` until ``f`` changes sign between ``lo`` and ``hi``."""
    flo = f(lo)
    for _ in range(limit):
        if np.sign(f(hi)) != np.sign(flo):
            return hi
        hi *= 2.0
    raise RuntimeError("no sign change found while bracketing a root")  # pragma: no cover


def _log_sinhc(y: float) -> float:
    """``log(sinh(y)/y)`` for ``y > 0``, accurate also for small ``y`` and safe from overflow."""
    if y < 0.5:
        y2 = y * y
        # sinh(y)/y - 1 by its Taylor series (error < y^12/13! here)
        m1 = (y2 / 6.0) * (1.0 + (y2 / 20.0) * (1.0 + (y2 / 42.0) * (1.0 + (y2 / 72.0) * (1.0 + y2 / 110.0))))
        return math.log1p(m1)
    return y - math.log(2.0 * y) + math.log1p(-math.exp(-2.0 * y))


def _solve_sinhc(rho_minus_1: float) -> float:
    """Positive root ``y`` of ``sinh(y)/y = rho``, given ``rho - 1 > 0`` (exact, for taut strings)."""
    if not rho_minus_1 > 0.0:
        raise ValueError("sinh(y)/y = rho needs rho > 1 (the string cannot reach the support)")
    target = math.log1p(rho_minus_1)

    def f(y: float) -> float:
        return _log_sinhc(y) - target

    lo = min(0.5, math.sqrt(6.0 * target))
    while f(lo) > 0:
        lo /= 2.0
    hi = _expand_bracket(f, lo, 1.0 + 2.0 * (target + math.log1p(target)))
    return brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps)


def catenary_mu(l: float, d: float) -> float:
    """Classical catenary parameter: positive root of ``mu l/2 = sinh(mu d/2)`` (eq 43), ``0 < d < l``."""
    return 2.0 * _solve_sinhc((l - d) / d) / d


def classical_catenary(s: np.ndarray, l: float, w: float, d: float) -> PlanarShape:
    """Inextensible string fixed at ``(0, 0)`` and ``(d, 0)`` (eq 42-46).

    ``x = d/2 + asinh(mu u)/mu``, ``z = (sqrt(1 + mu^2 u^2) - sqrt(1 + mu^2 l^2/4))/mu``,
    ``u = s - l/2``; tension ``(w/mu) sqrt(1 + mu^2 u^2)``.
    """
    return elastic_both_fixed(s, l, w, math.inf, d)


def elastic_mu(l: float, w: float, SE: float, d: float) -> float:
    """Root of ``mu l/2 = sinh(mu d/2 - w l/(2 SE))`` (eq 39), ``d > 0``.

    Written as ``f(mu) = asinh(mu l/2) - mu d/2 + w l/(2 SE) = 0``: ``f`` is
    concave with ``f(0) > 0`` (finite ``SE``), so the positive root is unique.
    ``SE = inf`` gives :func:`catenary_mu` (then ``d < l`` is needed).
    """
    if math.isinf(SE):
        return catenary_mu(l, d)
    if not d > 0:
        raise ValueError(f"the symmetric both-fixed form needs d > 0, got {d!r}")
    k = w * l / (2.0 * SE)

    def f(mu: float) -> float:
        return math.asinh(0.5 * mu * l) - 0.5 * mu * d + k

    hi = _expand_bracket(f, 0.0, 1.0 / l)
    return brentq(f, 0.0, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps)


def elastic_both_fixed(s: np.ndarray, l: float, w: float, SE: float, d: float) -> PlanarShape:
    """Elastic string fixed at ``(0, 0)`` and ``(d, 0)`` (eq 39-41, 47; ``SE = inf``: eq 42-46).

    ``mu`` solves eq 39; the shape is eq 40-41 and the stretch eq 47.

    With ``mu`` from :func:`elastic_mu` and ``u = s - l/2``:
    ``x = w u/(mu SE) + d/2 + asinh(mu u)/mu``,
    ``z = w s (s - l)/(2 SE) + (sqrt(1 + mu^2 u^2) - sqrt(1 + mu^2 l^2/4))/mu``,
    stretch ``1 + (w/(mu SE)) sqrt(1 + mu^2 u^2)``. The end forces are
    ``(Fx, Fz) = (w/mu, w l/2)`` at ``s = l`` (eq 60).
    """
    s = np.asarray(s, dtype=float)
    mu = elastic_mu(l, w, SE, d)
    u = s - 0.5 * l
    root = np.sqrt(1.0 + (mu * u) ** 2)
    x = w * u / (mu * SE) + 0.5 * d + np.arcsinh(mu * u) / mu
    z = w * s * (s - l) / (2.0 * SE) + (root - math.sqrt(1.0 + (0.5 * mu * l) ** 2)) / mu
    tension = (w / mu) * root
    return PlanarShape(x=x, z=z, stretch=1.0 + tension / SE, tension=tension, theta=0.0, mu=mu)


def _redistribution_theta_mu(l: float, w: float, SE: float, mu: float) -> float:
    """``Theta(mu) = -(w/(SE mu^2 l)) (a sqrt(1+a^2) + asinh a)``, ``a = mu l/2`` (eq 87)."""
    a = 0.5 * mu * l
    return -(w / (SE * mu * mu * l)) * (a * math.sqrt(1.0 + a * a) + math.asinh(a))


def redistribution_mu(l: float, w: float, SE: float, d: float) -> float:
    """Catenary parameter of the redistribution wire fixed at ``(0,0)``, ``(d,0)`` (eq 86).

    Solves ``x(l; mu) = d``, i.e. ``w l/(mu SE) + 2 (1+Theta(mu)) asinh(mu l/2)/mu = d``
    (eq 86 multiplied out, so ``1 + Theta = 0`` is harmless), ``Theta`` from eq 87.

    Root selection: all sign changes on a logarithmic grid around the
    classical ``mu`` are refined with Brent's method; the physical root is
    the one with positive stretch everywhere (minimum ``1 + Theta + w/(mu SE)``
    at mid-span). If several qualify, the one with the largest minimum
    stretch is taken (none has been observed: for ``0 < d < l`` the scan has
    found a single root in every case tried).

    Raises
    ------
    NoEquilibrium
        No root has positive stretch (``SE`` below the existence threshold).
    """
    if math.isinf(SE):
        return catenary_mu(l, d)
    if not 0 < d < l:
        raise ValueError(f"the symmetric redistribution form needs 0 < d < l, got d = {d!r}, l = {l!r}")

    def g(mu: float) -> float:
        c = 1.0 + _redistribution_theta_mu(l, w, SE, mu)
        return w * l / (mu * SE) + 2.0 * c * math.asinh(0.5 * mu * l) / mu - d

    mu_cat = catenary_mu(l, d)
    grid = mu_cat * np.logspace(-3, 3, 601)
    vals = np.array([g(m) for m in grid])
    roots = [brentq(g, grid[i], grid[i + 1], xtol=1e-300, rtol=4 * np.finfo(float).eps)
             for i in np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1]))]

    def smin(mu: float) -> float:
        return 1.0 + _redistribution_theta_mu(l, w, SE, mu) + w / (mu * SE)

    physical = [m for m in roots if smin(m) > 0]
    if not physical:
        raise NoEquilibrium(
            f"no redistribution equilibrium with positive stretch for l = {l:g}, d = {d:g}, "
            f"w = {w:g}, SE = {SE:g}"
        )
    return max(physical, key=smin)


def redistribution_both_fixed(s: np.ndarray, l: float, w: float, SE: float, d: float) -> PlanarShape:
    """Redistribution wire fixed at ``(0, 0)`` and ``(d, 0)`` (eq 86-89; stretch eq 81).

    With ``mu`` from :func:`redistribution_mu`, ``a = mu l/2``, ``u = s - l/2``:
    ``x = w s/(mu SE) + ((1+Theta)/mu)(asinh(mu u) + asinh a)``,
    ``z = w s^2/(2 SE) - w l s/(2 SE) + ((1+Theta)/mu)(sqrt(1 + mu^2 u^2) - sqrt(1 + a^2))``,
    stretch ``(w/(mu SE)) sqrt(1 + mu^2 u^2) + 1 + Theta``.
    """
    s = np.asarray(s, dtype=float)
    mu = redistribution_mu(l, w, SE, d)
    theta = 0.0 if math.isinf(SE) else _redistribution_theta_mu(l, w, SE, mu)
    a = 0.5 * mu * l
    u = s - 0.5 * l
    root = np.sqrt(1.0 + (mu * u) ** 2)
    c = (1.0 + theta) / mu
    x = w * s / (mu * SE) + c * (np.arcsinh(mu * u) + math.asinh(a))
    z = w * s * s / (2.0 * SE) - w * l * s / (2.0 * SE) + c * (root - math.sqrt(1.0 + a * a))
    tension = (w / mu) * root
    return PlanarShape(x=x, z=z, stretch=tension / SE + 1.0 + theta, tension=tension, theta=theta, mu=mu)


# --------------------------------------------- inextensible, unequal heights
def inextensible_end_force_between(l: float, w: float, D: float, H: float) -> tuple[float, float]:
    """Force at ``s = l`` that puts the inextensible string's end at ``(D, H)``.

    The classical catenary through two points: with ``mu = w/Fx``,
    ``sqrt(l^2 - H^2) = (2/mu) sinh(mu D/2)`` fixes ``mu`` (unique root);
    the tangent angles ``alpha, beta`` at the ends (``sinh alpha = A0/Fx``,
    ``sinh beta = Fz/Fx``) satisfy ``(alpha + beta)/2 = atanh(H/l)`` and
    ``beta - alpha = mu D``. For ``D = 0`` (``D <= 1e-14 l``) the string hangs folded:
    ``Fx = 0``, ``Fz = w (l + H)/2``.

    Parameters
    ----------
    l, w : float
        Length and weight per length (``w > 0``).
    D, H : float
        End position relative to the start, ``D >= 0``, ``D^2 + H^2 < l^2``.

    Returns
    -------
    Fx, Fz : float
    """
    if D < 0:
        raise ValueError(f"D must be >= 0, got {D!r}")
    if not math.hypot(D, H) < l:
        raise ValueError(f"the chord {math.hypot(D, H)!r} must be shorter than l = {l!r}")
    if D <= 1e-14 * l:  # vertical to rounding: the folded string (Fx -> 0 limit)
        return 0.0, 0.5 * w * (l + H)
    span = math.sqrt((l - H) * (l + H))  # length of the string "unfolded" horizontally
    chord = math.hypot(D, H)
    # rho - 1 = (span - D)/D with span - D = (l - chord)(l + chord)/(span + D) free of cancellation
    y = _solve_sinhc((l - chord) * (l + chord) / ((span + D) * D))  # y = mu D/2
    mu = 2.0 * y / D
    beta = math.atanh(H / l) + y
    Fx = w / mu
    return Fx, Fx * math.sinh(beta)
