"""End conditions of the string: one class per kind, in the spirit of py-pde's boundary conditions.

An end condition says, at time ``t``,

* whether its node is a **held point** (:attr:`EndCondition.held`; then the
  chain replaces the node's equations by ``r = p(t), v = p'(t)`` and the
  reaction is what the support must supply);
* otherwise which **load** it puts on the end node (:meth:`EndCondition.load`:
  force, its derivatives, the power it feeds in, what it dissipates and
  what it stores), so that ``kinetic + elastic + gravitational +
  dissipated - work`` stays constant;
* its **role in statics** (:attr:`EndCondition.kind`; :func:`configuration`).

A release is a change of condition: :meth:`EndCondition.active` gives the
condition in force at ``t`` (a released :class:`Fixed` end is :class:`Free`
from its ``release_time`` on); the integrator starts a new phase there.

Adding an end kind = one class here (+ its TOML keys in ``case.py``).
Everything comes from case data (:mod:`catenaria.timefunctions`); nothing is
evaluated as code.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..timefunctions import TimeFunction


@dataclass
class EndLoad:
    """What a loaded end does to its node (vectors of the node's dimension).

    Attributes
    ----------
    force : ndarray
        Force on the string's end node.
    force_dr, force_dv : float
        ``d force / d r`` and ``d force / d v`` (isotropic: scalar times the identity).
    power : float
        External power fed into the system (string + end device) by the agent.
    power_dv, power_dr : ndarray
        Its gradients in the end node's velocity and position.
    dissipation : float
        Power dissipated in the end device (a dashpot).
    dissipation_dv : ndarray
        Its gradient in the end node's velocity.
    energy : float
        Energy stored in the end device (a spring).
    """

    force: np.ndarray
    force_dr: float = 0.0
    force_dv: float = 0.0
    power: float = 0.0
    power_dv: np.ndarray | float = 0.0
    power_dr: np.ndarray | float = 0.0
    dissipation: float = 0.0
    dissipation_dv: np.ndarray | float = 0.0
    energy: float = 0.0


class EndCondition:
    """Interface of an end condition (see the module docstring)."""

    #: the TOML kind
    kind: str = ""
    #: a prescribed point (the node's equations are replaced by the motion of the support)
    held: bool = False
    #: has a point (a support or an anchor) that initial shapes can start from
    anchored: bool = False
    #: that point moves (``point(t)`` depends on ``t``)
    moves: bool = False

    def active(self, t: float) -> "EndCondition":
        """The condition in force at ``t`` (a released end is free afterwards)."""
        return self

    def load(self, t: float, r: np.ndarray, v: np.ndarray) -> EndLoad:
        """Load on the end node at position ``r`` and velocity ``v`` (loaded ends)."""
        raise NotImplementedError

    def point(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of a held point or an anchor."""
        raise NotImplementedError

    def breakpoints(self) -> list[float]:
        """Times where the end's data are not smooth (the integrator starts a phase there)."""
        return []

    def release_time(self) -> float | None:
        """Time at which the condition changes (None: never)."""
        return None


class _AtPoint:
    """The ends that sit at ``position`` (+ ``motion(t)``): supports and spring anchors."""

    position: np.ndarray
    motion: TimeFunction | None

    @property
    def moves(self) -> bool:
        return self.motion is not None

    def point(self, t):
        if self.motion is None:
            return self._still
        return self.position + self.motion.value(t), self.motion.rate(t), self.motion.acceleration(t)

    @cached_property
    def _still(self):
        # the same for every residual call, so built once, and read-only: nobody may write into it
        zero = np.zeros_like(self.position)
        still = (self.position.copy(), zero, zero.copy())
        for a in still:
            a.flags.writeable = False
        return still

    def breakpoints(self):
        return [] if self.motion is None else self.motion.breakpoints()


@dataclass(frozen=True, eq=False)
class Fixed(_AtPoint, EndCondition):
    """A support at ``position`` (+ ``motion(t)``), optionally released at ``release``."""

    position: np.ndarray
    motion: TimeFunction | None = None
    release: float | None = None
    kind = "fixed"
    held = True
    anchored = True

    def active(self, t: float) -> EndCondition:
        return FREE if self.release is not None and t >= self.release else self

    def release_time(self):
        return self.release


@dataclass(frozen=True, eq=False)
class Forced(EndCondition):
    """An applied end force ``force(t)`` (a free end is a zero force)."""

    force: TimeFunction | None = None
    kind = "force"

    def load(self, t, r, v):
        if self.force is None:
            return EndLoad(np.zeros_like(r))
        F = np.asarray(self.force.value(t), float)
        return EndLoad(F, power=float(F @ v), power_dv=F)

    def breakpoints(self):
        return [] if self.force is None else self.force.breakpoints()


class Free(Forced):
    """A free end: no force."""

    kind = "free"

    def __init__(self) -> None:
        super().__init__(None)


FREE = Free()


@dataclass(frozen=True, eq=False)
class Spring(_AtPoint, EndCondition):
    """A linear spring (``stiffness`` N/m) and dashpot (``damping`` N s/m) to an anchor.

    The anchor is at ``position`` (+ ``motion(t)``): a fairlead on a
    compliant body. Force on the string's end node
    ``F = -k (r - p) - c (v - p')``; the anchor feeds in ``F . p'``, the
    dashpot dissipates ``c |v - p'|^2``, the spring stores ``k |r - p|^2 / 2``.
    """

    position: np.ndarray
    stiffness: float
    damping: float = 0.0
    motion: TimeFunction | None = None
    kind = "spring"
    anchored = True

    def load(self, t, r, v):
        k, c = self.stiffness, self.damping
        p, pv, _ = self.point(t)
        dr, dv = r - p, v - pv
        F = -k * dr - c * dv
        return EndLoad(F, -k, -c, power=float(F @ pv), power_dv=-c * pv, power_dr=-k * pv,
                       dissipation=float(c * dv @ dv), dissipation_dv=2 * c * dv,
                       energy=float(0.5 * k * dr @ dr))


def end_from_spec(spec) -> EndCondition:
    """The end condition of one ``[ends.a]`` / ``[ends.b]`` table of a validated case."""
    pos = None if spec.position is None else np.asarray(spec.position, float)
    if spec.kind == "fixed":
        return Fixed(pos, spec.motion, spec.release_time)
    if spec.kind == "spring":
        return Spring(pos, spec.stiffness, spec.damping, spec.motion)
    if spec.kind == "force":
        return Forced(spec.force_function)
    return FREE


def ends_from_case(case) -> tuple[EndCondition, EndCondition]:
    """End conditions ``(a, b)`` of a validated case."""
    return end_from_spec(case.ends.a), end_from_spec(case.ends.b)


#: configuration names by the set of the two end kinds (one end is always fixed)
_CONFIGURATIONS = {
    frozenset({"fixed"}): "both_fixed",
    frozenset({"fixed", "free"}): "hanging",
    frozenset({"fixed", "force"}): "end_force",
    frozenset({"fixed", "spring"}): "spring",
}


def configuration(a: EndCondition, b: EndCondition) -> str:
    """The static configuration of two end conditions.

    ``"both_fixed"``, ``"hanging"`` (one end free), ``"end_force"`` or
    ``"spring"`` (one end tied to an anchor by a spring).
    """
    return _CONFIGURATIONS.get(frozenset({a.kind, b.kind}), "other")
