"""The elastic catenary of a line resting partly on a horizontal seabed (closed form).

A line of unstretched length ``l``, weight ``w`` per unstretched length
and axial stiffness ``SE`` (``math.inf``: inextensible) is anchored on the
seabed at the origin and held at the fairlead ``(span, height)`` above it.
If the fairlead is low or near enough, a length ``l_b`` of the line lies on
the seabed from the anchor to the *touchdown point* and the rest, of
unstretched length ``l_s = l - l_b``, hangs as an elastic catenary that
leaves the seabed tangentially (zero vertical force at touchdown), so the
fairlead's vertical force is ``V = w l_s`` and the horizontal tension ``H``
is uniform along the suspended part.

On the seabed the tension is horizontal. Without friction it is ``H`` all
along the grounded part; with Coulomb friction mobilised toward the anchor
(the assumption of MoorPy's ``CB`` model: the line has been pulled toward
the fairlead, so friction opposes that motion everywhere) it decreases by
``friction * w`` per metre from the touchdown point toward the anchor,
``T(s) = max(H - friction w (l_b - s), 0)``, and the part near the anchor
is slack where that bound reaches zero. That motion is along the grounded
line, so the coefficient is the seabed's *axial* one: a case's
``seabed.axial_friction`` (``seabed.friction`` when it is not given),
:func:`solve_on_seabed`.

The two unknowns ``(H, l_s)`` solve the fairlead's two coordinates:

* ``height = z_s(l_s; H)`` with the suspended part of the end-force family
  (:func:`~catenaria.statics.closed_forms.end_force_shape` with
  ``F = (H, w l_s)``) gives ``l_s(H)``, increasing in ``H``;
* ``span = l_b + (1/SE) int_0^{l_b} T ds + x_s(l_s; H)`` then fixes ``H``
  (one bracketed root).

The function returns ``None`` when the line does not touch the seabed (the
fairlead is so far that ``l_s`` would exceed ``l``): that line is the
both-ends-fixed catenary of :mod:`catenaria.statics.solve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import NoEquilibrium
from .closed_forms import PlanarShape, end_force_shape

__all__ = ["SeabedCatenary", "seabed_catenary", "grounded_stretch"]

_XTOL = 1e-15


@dataclass(frozen=True)
class SeabedCatenary:
    """A line lying partly on the seabed: its forces, touchdown point and shape.

    Attributes
    ----------
    l, w, SE, friction : float
        The line and the seabed friction coefficient it was solved with.
    H : float
        Horizontal tension of the suspended part (the fairlead's horizontal force).
    V : float
        Vertical force at the fairlead, ``w * suspended``.
    grounded : float
        Unstretched length on the seabed, from the anchor to the touchdown point.
    suspended : float
        Unstretched length of the suspended part, ``l - grounded``.
    touchdown : float
        Horizontal distance of the touchdown point from the anchor.
    anchor_tension : float
        Horizontal tension at the anchor, ``max(H - friction w grounded, 0)``.
    """

    l: float
    w: float
    SE: float
    friction: float
    H: float
    V: float
    grounded: float
    suspended: float
    touchdown: float
    anchor_tension: float

    def tension_on_seabed(self, s: np.ndarray) -> np.ndarray:
        """Tension at arc lengths ``s <= grounded`` measured from the anchor."""
        s = np.asarray(s, dtype=float)
        return np.maximum(self.H - self.friction * self.w * (self.grounded - s), 0.0)

    def shape(self, s: np.ndarray) -> PlanarShape:
        """Positions (anchor at the origin, seabed ``z = 0``), stretch and tension at arc lengths ``s``."""
        s = np.asarray(s, dtype=float)
        on = s <= self.grounded
        t_on = self.tension_on_seabed(np.minimum(s, self.grounded))
        x_on = np.minimum(s, self.grounded) + grounded_stretch(
            self.H, self.friction * self.w, np.minimum(s, self.grounded), self.grounded, self.SE)
        hang = end_force_shape(np.maximum(s - self.grounded, 0.0), self.suspended, self.w, self.SE,
                               self.H, self.V)
        x = np.where(on, x_on, self.touchdown + hang.x)
        z = np.where(on, 0.0, hang.z)
        tension = np.where(on, t_on, hang.tension)
        return PlanarShape(x=x, z=z, stretch=1.0 + tension / self.SE, tension=tension, theta=0.0)


def grounded_stretch(H: float, drop: float, s: np.ndarray | float, grounded: float, SE: float) -> np.ndarray:
    """``(1/SE) int_0^s max(H - drop (grounded - u), 0) du``: the elongation of the grounded part up to ``s``.

    ``drop`` is the tension lost per metre toward the anchor (``friction * w``).
    """
    s = np.asarray(s, dtype=float)
    if math.isinf(SE):
        return np.zeros_like(s)
    if drop <= 0.0:
        return H * s / SE
    slack = max(grounded - H / drop, 0.0)  # from the anchor to here the line carries no tension
    u = np.maximum(s - slack, 0.0)
    t0 = H - drop * (grounded - slack)  # tension where the taut part starts (0 if a slack part exists)
    return (t0 * u + 0.5 * drop * u * u) / SE


def _suspended_length(H: float, height: float, w: float, SE: float) -> float:
    """Unstretched suspended length ``l_s`` whose tangential catenary rises ``height`` at horizontal tension ``H``."""
    a = H / w
    if math.isinf(SE):
        return math.sqrt(height * (height + 2.0 * a))
    if a == 0.0:  # hanging vertically: height = ls + w ls^2 / (2 SE)
        return 2.0 * height / (1.0 + math.sqrt(1.0 + 2.0 * w * height / SE))
    # height = w ls^2 / (2 SE) + sqrt(a^2 + ls^2) - a is increasing in ls; the inextensible root bounds it
    hi = math.sqrt(height * (height + 2.0 * a))

    def rise(ls: float) -> float:
        return w * ls * ls / (2.0 * SE) + ls * ls / (math.hypot(a, ls) + a) - height

    return brentq(rise, 0.0, hi, xtol=_XTOL * max(hi, 1.0), rtol=4 * np.finfo(float).eps)


def _span(H: float, l: float, w: float, SE: float, height: float, friction: float) -> tuple[float, float]:
    """Horizontal fairlead position for horizontal tension ``H`` (and the suspended length)."""
    ls = _suspended_length(H, height, w, SE)
    lb = l - ls
    hang = end_force_shape(np.array([ls]), ls, w, SE, H, w * ls)
    ground = lb + float(grounded_stretch(H, friction * w, lb, lb, SE)) if lb > 0 else lb
    return ground + float(hang.x[0]), ls


def seabed_catenary(l: float, w: float, SE: float, span: float, height: float,
                    friction: float = 0.0) -> SeabedCatenary | None:
    """The line between an anchor on the seabed and a fairlead at ``(span, height)``, touching down.

    Parameters
    ----------
    l, w : float
        Unstretched length and weight per unstretched length (submerged weight in water), ``> 0``.
    SE : float
        Axial stiffness ``EA`` (``math.inf``: inextensible).
    span, height : float
        Fairlead position relative to the anchor: ``span > 0`` horizontally, ``height > 0`` above the seabed.
    friction : float
        Axial Coulomb friction coefficient of the seabed (along the line), mobilised toward the anchor (``>= 0``).

    Returns
    -------
    SeabedCatenary or None
        ``None`` if the line does not reach the seabed at this fairlead position
        (it hangs clear: the both-ends-fixed catenary).

    Raises
    ------
    NoEquilibrium
        The grounded part would be slack all along (``span`` too short for a
        taut line: it piles up on the seabed and its shape is not unique).

    Examples
    --------
    >>> line = seabed_catenary(100.0, 500.0, 5e7, 80.0, 30.0)
    >>> round(line.V / 500.0 + line.grounded, 12)  # suspended + grounded = l
    100.0
    """
    if not (l > 0 and w > 0 and SE > 0 and span > 0 and height > 0 and friction >= 0):
        raise ValueError("seabed_catenary needs l, w, SE, span, height > 0 and friction >= 0")
    # the suspended length grows with H toward sqrt(2 height SE / w): a line longer than that never lifts off
    ls_full = lambda H: _suspended_length(H, height, w, SE) - l  # noqa: E731
    if ls_full(0.0) >= 0.0:
        return None  # too short to reach the fairlead height even hanging vertically from it
    span_at = lambda H: _span(H, l, w, SE, height, friction)[0]  # noqa: E731
    hi = w * l
    if 2.0 * height * SE / w > l * l:
        while ls_full(hi) < 0.0:
            hi *= 2.0
        hi = brentq(ls_full, 0.0, hi, xtol=_XTOL * hi, rtol=4 * np.finfo(float).eps)  # lift-off
        if span > span_at(hi):
            return None
    else:
        while span_at(hi) < span:
            hi *= 2.0
    lo = 1e-12 * hi  # a practically vertical suspended part: the shortest taut span
    if span_at(lo) > span:
        raise NoEquilibrium(
            f"the fairlead at span {span!r} m is too close to the anchor for a taut line on the seabed "
            f"(a line of l = {l!r} m piles up; its shape is not unique)")
    H = brentq(lambda H: span_at(H) - span, lo, hi, xtol=_XTOL * hi, rtol=4 * np.finfo(float).eps)
    _, ls = _span(H, l, w, SE, height, friction)
    lb = l - ls
    touchdown = lb + float(grounded_stretch(H, friction * w, lb, lb, SE))
    return SeabedCatenary(l=l, w=w, SE=SE, friction=friction, H=H, V=w * ls, grounded=lb, suspended=ls,
                          touchdown=touchdown, anchor_tension=max(H - friction * w * lb, 0.0))


# ------------------------------------------------------------------ cases
def _anchored_line(case) -> tuple[int, np.ndarray, np.ndarray] | None:
    """``(anchor end index, anchor, fairlead)`` when the case is a line anchored on a horizontal seabed.

    That is: both ends fixed, a horizontal seabed, one end on it (to round-off)
    and the other above it, the elastic model with the linear law, gravity the only field.
    """
    from ..physics.laws import law_from_case  # the statics package reads laws, never the reverse

    bed = case.seabed
    if bed is None or case.ends.a.kind != "fixed" or case.ends.b.kind != "fixed":
        return None
    if case.string.model != "elastic" or not law_from_case(case).is_linear:
        return None
    dim = case.dimension
    n, c = bed.plane(dim)
    if not np.array_equal(n, np.eye(dim)[-1]):
        return None
    pa, pb = (np.asarray(e.position, dtype=float) for e in (case.ends.a, case.ends.b))
    tol = 1e-9 * max(case.string.length, abs(c))
    gaps = [float(p[-1]) - c for p in (pa, pb)]
    if abs(gaps[0]) <= tol and gaps[1] > tol:
        return 0, pa, pb
    if abs(gaps[1]) <= tol and gaps[0] > tol:
        return 1, pb, pa
    return None


def solve_on_seabed(case, s: np.ndarray):
    """The closed-form static line on the seabed of a case, sampled at ``s``; None where it does not apply.

    It applies to a line anchored on a horizontal seabed (:func:`_anchored_line`)
    whose fairlead leaves part of it on the seabed; otherwise the caller
    solves the case without the seabed (a line that hangs clear) or with the
    discrete solver.

    Returns
    -------
    StaticSolution or None
        With ``extra["seabed"]``: the :class:`SeabedCatenary`, and the
        touchdown point's arc length ``extra["touchdown_s"]`` and the grounded
        length ``extra["grounded_length"]`` in the case's ``s``.
    """
    from .solution import StaticSolution
    from .verify import verify

    found = _anchored_line(case)
    if found is None:
        return None
    anchor_end, anchor, fairlead = found
    l, w, SE = case.string.length, case.weight_per_length, float(case.string.stiffness)
    chord = fairlead - anchor
    horizontal = chord.copy()
    horizontal[-1] = 0.0
    span, height = float(np.linalg.norm(horizontal)), float(chord[-1])
    if span == 0.0 or w <= 0.0:
        return None
    # friction mobilised toward the anchor acts along the grounded line: the axial coefficient
    line = seabed_catenary(l, w, SE, span, height, case.seabed.axial)
    if line is None:
        return None
    e_h = horizontal / span
    e_z = np.eye(case.dimension)[-1]
    s_line = s if anchor_end == 0 else (l - s)[::-1]  # arc length from the anchor
    nodes = line.shape(s_line)
    mids = line.shape(0.5 * (s_line[1:] + s_line[:-1]))
    # the suspended part, checked like every other static solution (shape = integral of r_s, second support)
    hang = s_line >= line.grounded
    s_hang = np.concatenate([[0.0], s_line[hang] - line.grounded])
    x_hang = np.concatenate([[0.0], nodes.x[hang] - line.touchdown])
    z_hang = np.concatenate([[0.0], nodes.z[hang]])
    st = 1.0 + np.hypot(line.H, w * s_hang) / SE
    verify("seabed", "elastic", line.suspended / l, 1.0, SE / (w * l), None,
           (line.H / (w * l), line.V / (w * l)), 0.0, s_hang / l,
           PlanarShape(x=x_hang / l, z=z_hang / l, stretch=st, tension=np.hypot(line.H, w * s_hang) / (w * l),
                       theta=0.0),
           target=((span - line.touchdown) / l, height / l))
    position = anchor + np.outer(nodes.x, e_h) + np.outer(nodes.z, e_z)
    arrays = [position, nodes.stretch, nodes.tension, mids.stretch, mids.tension]
    force_anchor = -line.anchor_tension * e_h
    force_fairlead = line.H * e_h + line.V * e_z
    touchdown_s = line.grounded
    if anchor_end == 1:
        arrays = [a[::-1].copy() for a in arrays]
        touchdown_s = l - line.grounded
    position, stretch, tension, seg_stretch, seg_tension = arrays
    force_a, force_b = (force_anchor, force_fairlead) if anchor_end == 0 else (force_fairlead, force_anchor)
    return StaticSolution(
        s=s, position=position, stretch=stretch, tension=tension, segment_stretch=seg_stretch,
        segment_tension=seg_tension, theta=0.0, mu=math.nan, force_a=force_a, force_b=force_b,
        configuration="both_fixed", method="closed_form",
        extra={"model": "elastic", "min_stretch": float(np.min(stretch)), "seabed": line,
               "touchdown_s": float(touchdown_s), "grounded_length": float(line.grounded),
               "planar_force": (float(line.H), float(line.V))})
