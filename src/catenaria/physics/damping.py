"""Effective damping coefficients of a case: absolute keys as given, relative keys scaled to the case.

A damping default must mean the same thing for a 1 m thread and a 100 m
mooring line, so the defaults are dimensionless and scaled by the case:

* drag rate ``c = drag_rate * sqrt(g / l)`` (s-1): the slow swing modes of a
  hanging line have frequencies ~ ``sqrt(g / l)``;
* Kelvin-Voigt time ``tau = internal_ratio * 2 l / (pi c_a)`` with the
  axial wave speed ``c_a = sqrt(SE / lam)``: ``internal_ratio`` is the
  damping ratio of the lowest axial mode (frequency ``pi c_a / l``), a
  property of the line, not of the mesh (MoorDyn's negative ``BA`` is the
  ratio of the grid-scale mode instead: ``BA = -internal_ratio 2 N / pi``);
* transverse relaxation time ``tau_t = transverse_ratio * sqrt(l / g)``.

Without gravity (``g = 0``) the case time scale ``sqrt(l / g)`` is replaced
by the axial transit time ``l / c_a``. For the unit case (``l = g = 1``) the
default drag and transverse values are the former absolute defaults (2 and
0.05), and the internal default gives tau = 0.19 for SE = 1 (formerly 0.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..case import Case

#: defaults of the relative keys, used when neither the absolute nor the relative key is given
DEFAULT_DRAG_RATE = 2.0
DEFAULT_INTERNAL_RATIO = 0.3
DEFAULT_TRANSVERSE_RATIO = 0.05


@dataclass(frozen=True)
class Damping:
    """Absolute damping coefficients the chain uses.

    Attributes
    ----------
    drag : float
        Viscous drag rate ``c`` (force ``-c lam v`` per length), s-1.
    internal : float
        Kelvin-Voigt time constant ``tau`` (tension gains ``SE tau d(stretch)/dt``), s.
    transverse : float
        Transverse relaxation time ``tau_t``, s.
    """

    drag: float
    internal: float
    transverse: float


def case_time_scale(case: Case) -> float:
    """``sqrt(l / g)``, or the axial transit time ``l / sqrt(SE / lam)`` without gravity."""
    s = case.string
    if case.gravity.g > 0:
        return math.sqrt(s.length / case.gravity.g)
    return s.length / math.sqrt(s.axial_stiffness / s.density)


def resolve_damping(case: Case) -> Damping:
    """The effective absolute damping of a case (absolute keys win; relative keys scaled).

    Parameters
    ----------
    case : Case
        The validated case (``DampingSpec`` guarantees at most one of each pair).

    Returns
    -------
    Damping
    """
    spec, s = case.damping, case.string
    time_scale = case_time_scale(case)

    def pick(absolute: float | None, relative: float | None, default: float, scale: float) -> float:
        if absolute is not None:
            return absolute
        ratio = default if relative is None else relative
        return ratio * scale if ratio else 0.0  # a zero ratio is zero even for an infinite scale

    axial_speed = math.sqrt(s.axial_stiffness / s.density)  # inf for the inextensible limit: tau = 0
    return Damping(
        drag=pick(spec.drag, spec.drag_rate, DEFAULT_DRAG_RATE, 1.0 / time_scale if time_scale > 0 else math.inf),
        internal=pick(spec.internal, spec.internal_ratio, DEFAULT_INTERNAL_RATIO,
                      2 * s.length / (math.pi * axial_speed) if axial_speed > 0 else math.inf),
        transverse=pick(spec.transverse, spec.transverse_ratio, DEFAULT_TRANSVERSE_RATIO, time_scale),
    )
