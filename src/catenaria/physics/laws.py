"""Tension laws of the string: segment tension as a function of stretch, stretch rate and ``Theta``.

A law answers everything the chain and the statics need to know about the
material, so that neither knows which law it runs:

* :meth:`StringLaw.evaluate` -- tension and its derivatives in stretch,
  stretch rate and the multiplier ``Theta`` (the chain's residual and
  Jacobian);
* :meth:`StringLaw.energy_density` -- stored energy per unit rest length;
* :meth:`StringLaw.stretch_of_tension` and :meth:`StringLaw.compliance` --
  the statics (``|r_s| = stretch(|N|)`` along the end-force family).
* :meth:`StringLaw.kernel_table` -- the law as one piecewise-linear table
  for the compiled kernels (:mod:`catenaria.discretisation.kernels`).

Two laws:

* :class:`LinearLaw` -- the paper's ``T = SE (lam - 1)`` (eq 9); with the
  redistribution model's uniform multiplier the springs and the massless
  wire together carry ``SE (lam - 1 - Theta)`` (eq 63-67);
* :class:`TabulatedLaw` -- a strain-tension table (mooring ropes, as
  MoorDyn and OrcaFlex accept), piecewise linear, extrapolated with its last
  slope.

Damping. Kelvin-Voigt internal damping adds ``c d(lam)/dt`` with
``c = tau * stiffness`` (``stiffness`` the law's nominal axial stiffness).

Compression (:class:`Compression`, ``string.compression``). A fully
flexible string cannot carry compression (the paper: compressed states are
unstable). Three laws of the segment force, with ``T_el(lam)`` the springs'
tension (extrapolated below zero strain with the first slope) and ``c`` the
Kelvin-Voigt coefficient:

* ``SPRING`` -- the paper's spring chain: ``T = T_el + c lam'`` always (a
  segment shorter than its rest length pushes back);
* ``SLACK`` -- tension-only as mooring codes do it: ``T = T_el + c lam'`` on
  a taut segment (``T_el > 0``), **no force at all** on a slack one, neither
  elastic nor viscous, so a fully slack line falls freely. The force jumps
  by ``c lam'`` where a segment snaps taut or goes slack with ``lam' != 0``;
* ``TENSION_ONLY`` -- the continuous tension-only Kelvin-Voigt law
  ``T = max(0, T_el + c lam')``: never pushes and has no jump (a kink where
  ``T_el + c lam' = 0``). A taut segment that shortens fast goes slack
  before its spring is back at rest length (``T_el > 0``, ``T = 0``); a
  slack one that lengthens fast pulls while its spring is still compressed
  (``T_el < 0``, ``T > 0``).

``SLACK`` and ``TENSION_ONLY`` store the same energy (``integral of
T_el^+``) and have the same statics (at rest ``lam' = 0``: both are
``T_el^+``). MoorDyn (``source/Line.cpp``) is a fourth law: its elastic
tension is tension-only but its internal damping acts on slack segments
too, so a slack MoorDyn segment pushes when it shortens.

Dissipation. Each law also gives its dissipated power per unit rest length,
``q = (T - E) lam'`` with ``E`` the tension whose integral is the stored
energy (``T_el`` for ``SPRING``, ``T_el^+`` otherwise), and its derivatives
(the chain's ``D`` rows and their Jacobian). ``q >= 0`` in every branch:

* ``T_el + c lam'`` with ``E = T_el`` (``SPRING``, and a taut segment of
  ``SLACK`` or ``TENSION_ONLY`` while it pulls): ``q = c lam'^2``;
* ``SLACK`` on a slack segment: ``T = E = 0``, ``q = 0``;
* ``TENSION_ONLY``, pulling with the spring compressed (``T > 0``,
  ``T_el <= 0``, ``E = 0``): ``q = T lam'``, and ``T > 0`` needs
  ``c lam' > -T_el >= 0``, so ``lam' > 0``;
* ``TENSION_ONLY``, slack with the spring stretched (``T = 0``,
  ``T_el > 0``, ``E = T_el``): ``q = -T_el lam'``, and ``T = 0`` needs
  ``c lam' <= -T_el < 0``, so ``lam' < 0``;
* ``TENSION_ONLY``, slack with the spring compressed: ``T = E = 0``, ``q = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from .damping import resolve_damping


class Compression(IntEnum):
    """How a law treats compression (``string.compression``; the module docstring has the three laws).

    An int for the compiled kernels (:attr:`LawTable.mode`).
    """

    SPRING = 0
    SLACK = 1
    TENSION_ONLY = 2

    @classmethod
    def of(cls, value: "Compression | bool | str") -> "Compression":
        """A mode from its name (``string.compression``), itself, or a bool (the former ``slack`` flag)."""
        if isinstance(value, str):
            return cls[value.upper()]
        if isinstance(value, bool):
            return cls.SLACK if value else cls.SPRING
        return cls(value)


@dataclass
class LawState:
    """A law evaluated on every segment (arrays over segments).

    Attributes
    ----------
    tension : ndarray
        Total tension ``T`` (elastic, ``Theta`` and damping shares).
    elastic : ndarray
        The stored tension, whose integral is the stored energy: ``T``
        without the damping share (the static tension; ``T_el^+`` for the
        tension-only laws, where ``T - elastic`` is the dissipating share).
    slope : ndarray
        ``dT / d lam``.
    rate_coefficient : ndarray
        ``dT / d(d lam/dt)`` (the viscous coefficient; 0 on slack segments).
    theta_coefficient : ndarray
        ``dT / dTheta``.
    taut : ndarray of bool
        ``elastic > 0``.
    elastic_slope : ndarray
        ``d elastic / d lam`` (differs from ``slope`` only where a
        ``TENSION_ONLY`` segment pulls with its spring compressed or is slack
        with it stretched).
    dissipation : ndarray
        Dissipated power per unit rest length ``q = (T - elastic) d lam/dt``
        (``>= 0``; the module docstring).
    dissipation_stretch, dissipation_rate : ndarray
        ``dq / d lam`` and ``dq / d(d lam/dt)``.
    """

    tension: np.ndarray
    elastic: np.ndarray
    slope: np.ndarray
    rate_coefficient: np.ndarray
    theta_coefficient: np.ndarray
    taut: np.ndarray
    elastic_slope: np.ndarray
    dissipation: np.ndarray
    dissipation_stretch: np.ndarray
    dissipation_rate: np.ndarray


class LawTable(NamedTuple):
    """A law as the compiled kernels see it (:mod:`catenaria.discretisation.kernels`).

    One piecewise-linear strain-tension table, extrapolated linearly on both
    sides with the first and the last slope, plus the scalars of
    :meth:`StringLaw.evaluate`: ``T = tension[k] + slopes[k] (strain - strain[k])
    - stiffness Theta + viscous d(lam)/dt``, cut as :attr:`mode` says.
    """

    strain: np.ndarray
    tension: np.ndarray
    slopes: np.ndarray
    #: ``-dT/dTheta``
    stiffness: float
    #: ``dT/d(d lam/dt)`` on a taut segment
    viscous: float
    #: ``int(Compression)``
    mode: int

    @property
    def slack(self) -> bool:
        """Tension-only (``SLACK`` or ``TENSION_ONLY``): no force in a segment at rest shorter than its rest length."""
        return self.mode != Compression.SPRING


class StringLaw:
    """Interface of a tension law (vectorised over numpy arrays of stretch ``lam = |r_s|``).

    Subclasses define :meth:`_elastic` (tension and slope of the springs as
    functions of the strain ``lam - 1``), :meth:`energy_density`,
    :meth:`stretch_of_tension` and :attr:`stiffness`.
    """

    #: nominal axial stiffness EA (sets the viscous coefficient and the solver's scales)
    stiffness: float
    #: Kelvin-Voigt time constant tau
    internal: float
    #: how compression is treated
    compression: Compression
    #: whether T = stiffness (lam - 1) (the paper's closed forms apply)
    is_linear: bool = False

    def _elastic(self, strain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """The strain-tension points whose piecewise-linear interpolant is :meth:`_elastic`."""
        raise NotImplementedError

    def kernel_table(self) -> LawTable:
        """The law for the compiled kernels: its table and the scalars of :meth:`evaluate`."""
        # copies: writable, contiguous arrays (a read-only table would be a second compiled signature)
        strain, tension = (np.array(a, dtype=float) for a in self._table())
        return LawTable(strain, tension, np.diff(tension) / np.diff(strain), float(self.stiffness),
                        float(self.stiffness * self.internal), int(self.compression))

    @property
    def slack(self) -> bool:
        """Tension-only (``SLACK`` or ``TENSION_ONLY``): what the statics see (at rest both are ``T_el^+``)."""
        return self.compression != Compression.SPRING

    def _compression(self) -> None:
        object.__setattr__(self, "compression", Compression.of(self.compression))

    def evaluate(self, stretch: np.ndarray, stretch_rate: np.ndarray,
                 theta: np.ndarray | float = 0.0) -> LawState:
        """Tension and its derivatives for segments of given stretch, stretch rate and ``Theta``.

        ``Theta`` (redistribution model) is the wire's share: it lowers the
        springs' tension by ``stiffness * Theta``.
        """
        strain = stretch - 1.0
        spring, slope = self._elastic(strain)
        elastic = spring - self.stiffness * theta
        theta_coef = np.full_like(stretch, -self.stiffness)
        viscous = np.full_like(stretch, self.stiffness * self.internal)
        taut = elastic > 0.0
        mode = self.compression
        if mode == Compression.SLACK:
            elastic = np.where(taut, elastic, 0.0)
            slope = np.where(taut, slope, 0.0)
            viscous = np.where(taut, viscous, 0.0)
            theta_coef = np.where(taut, theta_coef, 0.0)
        if mode != Compression.TENSION_ONLY:
            tension = elastic + viscous * stretch_rate
            return LawState(tension, elastic, slope, viscous, theta_coef, taut, slope,
                            viscous * stretch_rate * stretch_rate, np.zeros_like(tension), 2 * viscous * stretch_rate)
        total = elastic + viscous * stretch_rate
        pulls = total > 0.0
        stored = np.where(taut, elastic, 0.0)
        elastic_slope = np.where(taut, slope, 0.0)
        tension = np.where(pulls, total, 0.0)
        rate_coef = np.where(pulls, viscous, 0.0)
        # q = (T - T_el^+) lam' by branch (module docstring); c lam'^2 where both pull, without the cancellation
        q = np.where(pulls == taut, rate_coef * stretch_rate * stretch_rate, (tension - stored) * stretch_rate)
        q_rate = np.where(pulls == taut, 2 * rate_coef * stretch_rate, np.where(pulls, total + viscous * stretch_rate,
                                                                                 -stored))
        q_stretch = np.where(pulls == taut, 0.0, np.where(pulls, slope, -elastic_slope) * stretch_rate)
        return LawState(tension, stored, np.where(pulls, slope, 0.0), rate_coef, np.where(pulls, theta_coef, 0.0),
                        taut, elastic_slope, q, q_stretch, q_rate)

    def elastic_tension(self, stretch: np.ndarray) -> np.ndarray:
        """Static tension ``T_el(lam)`` (0 in a slack segment of a tension-only law)."""
        T, _ = self._elastic(np.asarray(stretch, float) - 1.0)
        return np.maximum(T, 0.0) if self.slack else T

    def energy_density(self, stretch: np.ndarray) -> np.ndarray:
        """Stored energy per unit rest length, ``integral_1^lam T_el``.

        The redistribution wire's share (``-stiffness Theta``) stores
        nothing: it is a constraint force.
        """
        raise NotImplementedError

    def stretch_of_tension(self, tension: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`elastic_tension` on the taut branch (statics)."""
        raise NotImplementedError

    def compliance(self, tension: np.ndarray) -> np.ndarray:
        """``d lam / dT`` at a tension (``1 / slope``)."""
        raise NotImplementedError


@dataclass(frozen=True)
class LinearLaw(StringLaw):
    """``T = SE (lam - 1)``: the paper's string.

    Parameters
    ----------
    stiffness : float
        ``SE`` (EA).
    internal : float
        Kelvin-Voigt time constant ``tau``.
    compression : Compression, str or bool
        How compression is treated (a bool: ``True`` is ``SLACK``).
    """

    stiffness: float
    internal: float = 0.0
    compression: Compression = Compression.SPRING
    is_linear: bool = field(default=True, init=False)

    def __post_init__(self) -> None:
        self._compression()

    def _elastic(self, strain):
        return self.stiffness * strain, np.full_like(strain, self.stiffness)

    def _table(self):
        # 0 + SE (strain - 0) on the one interval, extrapolated both ways: SE strain to the last bit
        return np.array([0.0, 1.0]), np.array([0.0, self.stiffness])

    def energy_density(self, stretch):
        strain = np.asarray(stretch, float) - 1.0
        if self.slack:
            strain = np.maximum(strain, 0.0)
        return 0.5 * self.stiffness * strain * strain

    def stretch_of_tension(self, tension):
        return 1.0 + np.asarray(tension, float) / self.stiffness

    def compliance(self, tension):
        return np.full_like(np.asarray(tension, float), 1.0 / self.stiffness)


@dataclass(frozen=True, eq=False)
class TabulatedLaw(StringLaw):
    """A piecewise-linear strain-tension table.

    Parameters
    ----------
    strain, tension : array_like
        Table points ``(lam - 1, T)``, starting at ``(0, 0)``, both strictly
        increasing. Beyond the last point the last slope continues; below
        zero strain a spring chain (``SPRING``) pushes back with the
        first slope.
    internal : float
        Kelvin-Voigt time constant (viscous coefficient ``internal * stiffness``).
    compression : Compression, str or bool
        How compression is treated (a bool: ``True`` is ``SLACK``).
    """

    strain: np.ndarray
    tension: np.ndarray
    internal: float = 0.0
    compression: Compression = Compression.SPRING

    def __post_init__(self) -> None:
        self._compression()
        e = np.asarray(self.strain, float)
        T = np.asarray(self.tension, float)
        if e.ndim != 1 or e.shape != T.shape or e.size < 2:
            raise ValueError("a tension table needs at least two (strain, tension) points")
        if e[0] != 0.0 or T[0] != 0.0:
            raise ValueError(f"a tension table must start at (0, 0), got ({e[0]}, {T[0]})")
        if np.any(np.diff(e) <= 0) or np.any(np.diff(T) <= 0):
            raise ValueError("the strains and the tensions of a tension table must both increase strictly")
        slopes = np.diff(T) / np.diff(e)
        energy = np.concatenate([[0.0], np.cumsum(0.5 * (T[1:] + T[:-1]) * np.diff(e))])
        for name, value in (("strain", e), ("tension", T), ("_slopes", slopes), ("_energy", energy)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def stiffness(self) -> float:  # type: ignore[override]
        """The table's largest slope (its stiffest part)."""
        return float(np.max(self._slopes))

    def _segment(self, strain: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.strain, strain, side="right") - 1, 0, self._slopes.size - 1)

    def _elastic(self, strain):
        k = self._segment(strain)
        slope = self._slopes[k]
        return self.tension[k] + slope * (strain - self.strain[k]), slope

    def _table(self):
        return self.strain, self.tension

    def energy_density(self, stretch):
        strain = np.asarray(stretch, float) - 1.0
        k = self._segment(strain)
        de = strain - self.strain[k]
        E = self._energy[k] + self.tension[k] * de + 0.5 * self._slopes[k] * de * de
        return np.where(strain < 0.0, 0.0, E) if self.slack else E

    def _tension_segment(self, tension: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.tension, tension, side="right") - 1, 0, self._slopes.size - 1)

    def stretch_of_tension(self, tension):
        T = np.asarray(tension, float)
        k = self._tension_segment(T)
        return 1.0 + self.strain[k] + (T - self.tension[k]) / self._slopes[k]

    def compliance(self, tension):
        return 1.0 / self._slopes[self._tension_segment(np.asarray(tension, float))]


def law_from_case(case) -> StringLaw:
    """The tension law of a validated case (``string.stiffness`` a number or ``{table = ...}``)."""
    s = case.string
    tau = resolve_damping(case).internal
    mode = Compression.of(s.compression)
    table = s.table
    if table is not None:
        pts = np.asarray(table, float)
        return TabulatedLaw(pts[:, 0], pts[:, 1], tau, mode)
    return LinearLaw(s.stiffness, tau, mode)
