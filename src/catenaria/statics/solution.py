"""The result type shared by every static solver (closed forms and discrete)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class StaticSolution:
    """A static equilibrium sampled on the mesh of a case.

    Attributes
    ----------
    s : ndarray, shape (N+1,)
        Unstretched arc length at the nodes.
    position : ndarray, shape (N+1, dim)
        Node positions; columns (x, z) or (x, y, z).
    stretch : ndarray, shape (N+1,)
        ``|r_s|`` at the nodes.
    tension : ndarray, shape (N+1,)
        Effective tension ``SE (|r_s| - 1 - Theta)`` at the nodes
        (``Theta = 0`` for the elastic string; the inextensible limit
        carries its own tension here).
    segment_stretch, segment_tension : ndarray, shape (N,)
        The same at the segment midpoints ``s_mid``.
    theta : float
        Uniform multiplier ``Theta`` (0 for the elastic string).
    mu : float
        Catenary parameter ``mu`` of the both-ends-fixed family (nan when
        the configuration has none).
    force_a, force_b : ndarray, shape (dim,)
        Force exerted **on the string** at end a (s = 0) and end b (s = l):
        support reactions at fixed ends, the applied force at a forced end,
        zero at a free end.
    configuration : str
        ``"hanging"``, ``"both_fixed"`` or ``"end_force"``.
    method : str
        ``"closed_form"`` or ``"discrete"``.
    surface_reaction : ndarray, shape (N+1, n_surfaces), optional
        On surfaces (``[[surfaces]]``): the multiplier ``nu_ik`` of node ``i``
        on surface ``k``, the normal reaction ``nu_ik grad g_k(r_i)`` on the
        node (N; ``|grad g| = 1`` on the named kinds, so ``nu`` is its signed
        magnitude, positive pushing outward); 0 off contact and at held nodes.
        None without surfaces.

    Examples
    --------
    >>> sol = cat.solve_static(cat.load_case({"string": {"stiffness": 4.0}}))  # hanging, l = w = 1
    >>> sol.position.shape  # N + 1 nodes, columns (x, z)
    (201, 2)
    >>> bool(np.allclose(sol.force_a, [0.0, 1.0]))  # the support carries the weight w l
    True
    """

    s: np.ndarray
    position: np.ndarray
    stretch: np.ndarray
    tension: np.ndarray
    segment_stretch: np.ndarray
    segment_tension: np.ndarray
    theta: float
    mu: float
    force_a: np.ndarray
    force_b: np.ndarray
    configuration: str
    method: str = "closed_form"
    extra: dict = field(default_factory=dict)
    surface_reaction: np.ndarray | None = None

    @property
    def s_mid(self) -> np.ndarray:
        return 0.5 * (self.s[1:] + self.s[:-1])

    @property
    def dimension(self) -> int:
        return self.position.shape[1]
