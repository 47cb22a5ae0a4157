"""The end-force family for any monotone tension law, by quadrature (pure numpy).

With end a fixed at the origin and the force ``F = (Fx, Fz)`` on the string
at ``s = l``, the internal force is ``N(s) = (Fx, A(s))``,
``A(s) = Fz - w (l - s)`` (the first integral of the static equation, as in
:mod:`catenaria.statics.closed_forms`), and on the taut branch

``r_s = stretch(|N|) N/|N|``,

``stretch`` the inverse of the tension law (the statics law). The shape is
``r(s) = int_0^s r_s ds'`` and the Jacobian of the end position is

``dr(l)/dF = int_0^l [stretch/|N| (1 - t t^T) + compliance t t^T] ds``,

``t = N/|N|``, ``compliance = d stretch/d tension``: symmetric positive
definite for ``Fx != 0`` (it is the Hessian of the complementary energy),
so the root solves of :mod:`catenaria.statics.solve` are well posed for
every increasing law.

Quadrature
----------
Gauss-Legendre of order :data:`ORDER` on subintervals whose ends are

* the images ``s(u)`` of a uniform grid of step :data:`U_STEP` in
  ``u = asinh(A/|Fx|)``: the integrand is analytic in ``s`` with its
  nearest singularities at ``A = +-i |Fx|``, at distance ``|Fx| cosh u / w``
  from the real axis, so on these subintervals the Bernstein-ellipse
  parameter is ``>= 8`` and order 20 reaches rounding;
* the points where ``|N(s)|`` crosses a kink tension of the law (the
  tensions of a strain-tension table), where ``stretch`` is only
  continuous;
* the vertex ``A = 0`` when ``Fx = 0`` (``|N|`` has a corner there);
* for a shape, the requested sample points, so that the cumulative sums
  of the subinterval integrals are the positions there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .closed_forms import PlanarShape

__all__ = ["Response", "ORDER", "U_STEP", "breakpoints", "integrate", "end_position_and_jacobian",
           "end_position", "shape", "force_norm_integral"]

#: Gauss-Legendre order on each subinterval
ORDER = 20
#: largest subinterval in the catenary angle variable ``u = asinh(A/|Fx|)``
U_STEP = 0.5

_GX, _GW = np.polynomial.legendre.leggauss(ORDER)


@dataclass(frozen=True)
class Response:
    """The statics of a string law: stretch and compliance as functions of the tension.

    Attributes
    ----------
    stretch : callable
        ``|r_s|`` as a function of the tension ``T >= 0`` (vectorised).
    compliance : callable
        ``d stretch / d T`` (vectorised).
    kinks : tuple of float
        Tensions where ``stretch`` is not smooth (a table's tensions).
    """

    stretch: Callable[[np.ndarray], np.ndarray]
    compliance: Callable[[np.ndarray], np.ndarray]
    kinks: tuple[float, ...] = ()

    @classmethod
    def linear(cls, SE: float, theta: float = 0.0) -> "Response":
        """``stretch = 1 + Theta + T/SE``: the elastic (``Theta = 0``) and redistribution strings."""
        return cls(lambda T: 1.0 + theta + np.asarray(T) / SE, lambda T: np.full(np.shape(T), 1.0 / SE))


def breakpoints(l: float, w: float, Fx: float, Fz: float, kinks: Sequence[float] = ()) -> np.ndarray:
    """Sorted subinterval ends in ``[0, l]`` for the integrands of the family (see the module doc)."""
    pts = [np.array([0.0, l])]
    if w > 0.0:
        A0 = Fz - w * l
        f = abs(Fx)
        if f > 0.0:
            u0, u1 = math.asinh(A0 / f), math.asinh(Fz / f)
            n = max(1, math.ceil((u1 - u0) / U_STEP))
            u = np.linspace(u0, u1, n + 1)[1:-1]
            pts.append(l - (Fz - f * np.sinh(u)) / w)
        else:
            pts.append(np.array([l - Fz / w]))
        for T in kinks:
            if T > f:
                a = math.sqrt((T - f) * (T + f))
                pts.append(np.array([l - (Fz - a) / w, l - (Fz + a) / w]))
    s = np.concatenate(pts)
    return np.unique(s[(s >= 0.0) & (s <= l)])


def integrate(fun: Callable[[np.ndarray], np.ndarray], edges: np.ndarray) -> np.ndarray:
    """Gauss-Legendre integrals of ``fun`` over each ``[edges[i], edges[i+1]]``.

    ``fun`` maps an array of ``s`` of shape ``(m, ORDER)`` to values of shape
    ``(m, ORDER, ...)``; the result has shape ``(m, ...)``.
    """
    half = 0.5 * (edges[1:] - edges[:-1])
    mid = 0.5 * (edges[1:] + edges[:-1])
    s = mid[:, None] + half[:, None] * _GX[None, :]
    vals = fun(s)
    weights = (half[:, None] * _GW[None, :]).reshape(half.shape + (ORDER,) + (1,) * (vals.ndim - 2))
    return np.sum(vals * weights, axis=1)


def _tangent_terms(resp: Response, l: float, w: float, Fx: float, Fz: float, s: np.ndarray):
    A = Fz - w * (l - s)
    n = np.hypot(Fx, A)
    if w == 0.0 and Fx == 0.0 and Fz == 0.0:  # no load at all: straight down (the w -> 0+ limit)
        tx, tz = np.zeros_like(s), -np.ones_like(s)
    else:
        # |N| = 0 only at the vertex of a vertical string (Fx = 0), a point of measure zero that
        # rounding of A can put on a quadrature node: no direction there
        with np.errstate(invalid="ignore", divide="ignore"):
            tx, tz = np.where(n > 0.0, Fx / n, 0.0), np.where(n > 0.0, A / n, 0.0)
    return n, tx, tz


def _r_s(resp: Response, l: float, w: float, Fx: float, Fz: float) -> Callable[[np.ndarray], np.ndarray]:
    def fun(s: np.ndarray) -> np.ndarray:
        n, tx, tz = _tangent_terms(resp, l, w, Fx, Fz, s)
        st = resp.stretch(n)
        return np.stack([st * tx, st * tz], axis=-1)

    return fun


def end_position(resp: Response, l: float, w: float, Fx: float, Fz: float) -> np.ndarray:
    """``r(l; F)``, shape ``(2,)``."""
    edges = breakpoints(l, w, Fx, Fz, resp.kinks)
    return integrate(_r_s(resp, l, w, Fx, Fz), edges).sum(axis=0)


def end_position_and_jacobian(resp: Response, l: float, w: float, Fx: float, Fz: float
                              ) -> tuple[np.ndarray, np.ndarray]:
    """``r(l; F)`` and the symmetric Jacobian ``dr(l)/dF`` (needs ``Fx != 0``).

    Returns
    -------
    r_end : ndarray, shape (2,)
    jac : ndarray, shape (2, 2)
    """

    def fun(s: np.ndarray) -> np.ndarray:
        n, tx, tz = _tangent_terms(resp, l, w, Fx, Fz, s)
        st, c = resp.stretch(n), resp.compliance(n)
        bend = st / n  # stretch/|N| on the normal part, compliance on the tangential part
        return np.stack([st * tx, st * tz, bend * tz * tz + c * tx * tx, (c - bend) * tx * tz,
                         bend * tx * tx + c * tz * tz], axis=-1)

    edges = breakpoints(l, w, Fx, Fz, resp.kinks)
    v = integrate(fun, edges).sum(axis=0)
    return v[:2], np.array([[v[2], v[3]], [v[3], v[4]]])


def force_norm_integral(l: float, w: float, Fx: float, Fz: float) -> float:
    """``I(F) = int_0^l |N| ds`` by quadrature (independent of the closed form eq 83)."""
    edges = breakpoints(l, w, Fx, Fz)
    return float(integrate(lambda s: np.hypot(Fx, Fz - w * (l - s)), edges).sum())


def shape(resp: Response, s: np.ndarray, l: float, w: float, Fx: float, Fz: float) -> PlanarShape:
    """The shape ``r(s)`` at the sample points ``s`` (in ``[0, l]``) by cumulative quadrature.

    Stretch ``stretch(|N|)`` and tension ``|N|`` are exact at ``s``.
    """
    s = np.asarray(s, dtype=float)
    edges = np.unique(np.concatenate([breakpoints(l, w, Fx, Fz, resp.kinks), s]))
    cum = np.concatenate([np.zeros((1, 2)), np.cumsum(integrate(_r_s(resp, l, w, Fx, Fz), edges), axis=0)])
    r = cum[np.searchsorted(edges, s)]
    tension = np.hypot(Fx, Fz - w * (l - s))
    return PlanarShape(x=r[:, 0], z=r[:, 1], stretch=resp.stretch(tension), tension=tension, theta=0.0)
