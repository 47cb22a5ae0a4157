"""End conditions of the string in time: fixed, moving, released, free, forced.

A :class:`Support` answers, at time ``t``, whether its node is held and
where, and which force is applied. Everything comes from case data
(:mod:`catenaria.timefunctions`); nothing is evaluated as code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .case import EndSpec
from .timefunctions import TimeFunction


@dataclass(frozen=True)
class Support:
    """Time-dependent behaviour of one end.

    Parameters
    ----------
    kind : {"fixed", "free", "force"}
        The end's kind at ``t = 0``.
    position : ndarray or None
        Reference position of a fixed end.
    motion : TimeFunction or None
        Displacement of a fixed end from ``position``.
    release_time : float or None
        A fixed end becomes free from this time on.
    force : TimeFunction or None
        Applied force of a forced end.
    """

    kind: str
    position: np.ndarray | None
    motion: TimeFunction | None
    release_time: float | None
    force: TimeFunction | None

    @classmethod
    def from_spec(cls, spec: EndSpec) -> "Support":
        pos = None if spec.position is None else np.asarray(spec.position, float)
        return cls(spec.kind, pos, spec.motion, spec.release_time, spec.force_function)

    def held(self, t: float) -> bool:
        """Whether the end is a prescribed point at time ``t`` (before any release)."""
        if self.kind != "fixed":
            return False
        return self.release_time is None or t < self.release_time

    def point(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of a fixed end at ``t``."""
        assert self.position is not None
        if self.motion is None:
            zero = np.zeros_like(self.position)
            return self.position, zero, zero
        return (
            self.position + self.motion.value(t),
            self.motion.rate(t),
            self.motion.acceleration(t),
        )

    def applied_force(self, t: float, dim: int) -> np.ndarray:
        """Applied end force at ``t`` (zero unless ``kind == "force"``)."""
        if self.force is None:
            return np.zeros(dim)
        return self.force.value(t)

    def breakpoints(self) -> list[float]:
        """Times where the end's data are not smooth (integrator stops there)."""
        times: list[float] = []
        for f in (self.motion, self.force):
            if f is not None:
                times += f.breakpoints()
        return times
