"""Post-solve verification of a planar static solution, independent of the solver that found it.

Every static solution is checked before :func:`catenaria.statics.solve_static`
returns it (issue 11: no silent wrong answer). The checks are made on the
nondimensional planar problem (``l = 1``, forces in units of ``w l``), with
the end position recomputed by quadrature of ``r_s`` (:mod:`.general`),
not by the closed forms or the root solve that produced the force:

* every value finite, the stretch positive (redistribution wire) or ``>= 1``
  (elastic string);
* the sampled shape is the integral of ``r_s``: ``|r(s_i) - int_0^{s_i} r_s|``
  at every node, in particular the first node at end a (``s = 0``);
* the far end: at the second support (both fixed), or the spring equation
  ``F = -k (r(l) - p)`` (spring end); the end force itself for a forced
  end is the applied one by construction;
* the length constraint ``int |r_s| ds = l`` of the redistribution wire,
  with ``int |N| ds`` by quadrature (not the closed form eq 83 that gave
  ``Theta``).

Positions are compared with :data:`RTOL` times the size of the stretched
string ``l max(stretch)``, forces with :data:`RTOL` times ``|F| + w l`` (and
``k`` times the position tolerance at a spring); the length with
:data:`RTOL` times ``l``. A failure raises
:class:`~catenaria.errors.UnverifiedSolution` naming the check.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UnverifiedSolution
from . import general
from .closed_forms import PlanarShape

__all__ = ["RTOL", "verify"]

#: relative tolerance of every check
RTOL = 1e-9


def _fail(configuration: str, what: str, err: float, tol: float) -> UnverifiedSolution:
    return UnverifiedSolution(
        f"the static solution ({configuration}) failed its check: {what} is off by {err:.3g} "
        f"(tolerance {tol:.3g}, relative {RTOL:g}); the problem is too ill-conditioned in double "
        "precision (e.g. tension / stiffness or weight / stiffness far beyond 1e6)"
    )


def verify(
    configuration: str,
    model: str,
    l: float,
    w: float,
    SE: float,
    response: general.Response | None,
    force: tuple[float, float],
    theta: float,
    s: np.ndarray,
    nodes: PlanarShape,
    target: tuple[float, float] | None = None,
    spring: float | None = None,
) -> None:
    """Check a solved planar problem (end a at the origin, force ``force`` on the string at ``s = l``).

    Parameters
    ----------
    configuration, model : str
        For the messages and the length check (``"redistribution"``).
    l, w, SE : float
        Nondimensional length, weight per length, nominal stiffness.
    response : Response or None
        The statics law; None for the linear law ``1 + Theta + T/SE``.
    force : (Fx, Fz)
        The solved force on the string at ``s = l``.
    theta : float
        The multiplier ``Theta`` (0 for the elastic string).
    s : ndarray
        The sample points of ``nodes`` (in ``[0, l]``).
    nodes : PlanarShape
        The sampled shape to check.
    target : (D, H), optional
        The far support (both fixed) or the spring's anchor (spring).
    spring : float, optional
        The spring stiffness ``k`` (spring end).

    Raises
    ------
    UnverifiedSolution
        A check failed.
    """
    Fx, Fz = force
    resp = response or general.Response.linear(SE, theta)
    values = [Fx, Fz, theta, *nodes.x, *nodes.z, *nodes.stretch, *nodes.tension]
    if not all(math.isfinite(v) for v in values):
        raise UnverifiedSolution(f"the static solution ({configuration}) has non-finite values")
    smin = float(np.min(nodes.stretch))
    if model == "redistribution" and smin < 0.0:
        raise _fail(configuration, "the stretch (must be >= 0)", -smin, 0.0)
    if model != "redistribution" and smin < 1.0 - RTOL:
        raise _fail(configuration, "the stretch (must be >= 1)", 1.0 - smin, RTOL)
    quad = general.shape(resp, np.unique(np.concatenate([s, [l]])), l, w, Fx, Fz)
    scale = l * max(1.0, float(np.max(quad.stretch)))
    tol = RTOL * scale
    at = np.searchsorted(np.unique(np.concatenate([s, [l]])), s)
    err = float(np.max(np.hypot(nodes.x - quad.x[at], nodes.z - quad.z[at])))
    if not err <= tol:
        raise _fail(configuration, "the shape (against the integral of r_s)", err, tol)
    end = np.array([quad.x[-1], quad.z[-1]])
    if configuration == "both_fixed":
        err = float(np.linalg.norm(end - np.asarray(target)))
        if not err <= tol:
            raise _fail(configuration, "the end position at the second support", err, tol)
    if configuration == "spring":
        residual = np.array([Fx, Fz]) + spring * (end - np.asarray(target))
        ftol = RTOL * (math.hypot(Fx, Fz) + w * l) + spring * tol
        err = float(np.linalg.norm(residual))
        if not err <= ftol:
            raise _fail(configuration, "the spring equation F = -k (r_end - anchor)", err, ftol)
    if model == "redistribution" and not math.isinf(SE):
        length = (1.0 + theta) * l + general.force_norm_integral(l, w, Fx, Fz) / SE
        err = abs(length - l)
        if not err <= RTOL * l:
            raise _fail(configuration, "the length constraint int |r_s| ds = l", err, RTOL * l)
