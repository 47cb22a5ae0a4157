"""The two string laws: segment tension as a function of stretch.

Both models share the chain of the paper (node masses ``lam h``, springs of
rest length ``h``). They differ in the tension a segment of stretch
``lam_j = L_j / h`` carries:

* elastic string (eq 9): ``T = SE (lam_j - 1)``;
* inextensible wire with mass redistribution (eq 63-67): the springs
  between the rings carry ``SE (lam_j - 1)`` and the massless wire the
  uniform tension ``-SE Theta``, so ``T = SE (lam_j - 1 - Theta)``, with
  ``Theta(t)`` the multiplier of the length constraint ``sum L_j = l``.

Kelvin-Voigt internal damping adds ``SE tau d(lam_j)/dt`` to either.

Compression. A fully flexible string cannot carry compression (the paper:
compressed states of the elastic string are unstable). Two choices for the
elastic string, selected by ``string.compression``:

* ``"spring"`` (default): the paper's spring chain; a segment shorter than
  its rest length pushes back with ``SE (lam_j - 1) < 0``. Smooth, and the
  static limits (always ``lam_j > 1``) are unaffected.
* ``"slack"``: tension-only, as mooring codes do: ``T = SE max(lam_j - 1, 0)``
  (the damping term is kept, so slack segments still dissipate).

The redistribution springs do carry compression (that is the physics of
the model), so it always uses ``"spring"``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StringLaw:
    """Segment tension law of the chain.

    Parameters
    ----------
    stiffness : float
        Axial stiffness ``SE``.
    internal : float
        Kelvin-Voigt time constant ``tau`` (0 = no internal damping).
    slack : bool
        Tension-only elastic response (``compression = "slack"``).
    redistribution : bool
        Whether the uniform multiplier ``Theta`` enters the tension.
    """

    stiffness: float
    internal: float = 0.0
    slack: bool = False
    redistribution: bool = False

    def tension(
        self, stretch: np.ndarray, stretch_rate: np.ndarray, theta: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tension and its derivative with respect to stretch.

        Returns
        -------
        T : ndarray
            Segment tension.
        dT_dstretch : ndarray
            ``dT / d lam`` (the derivatives in rate and Theta are the
            constants ``SE tau`` and ``-SE``).
        """
        se = self.stiffness
        strain = stretch - 1.0
        if self.redistribution:
            strain = strain - theta
        if self.slack:
            taut = strain > 0.0
            elastic = np.where(taut, se * strain, 0.0)
            slope = np.where(taut, se, 0.0)
        else:
            elastic = se * strain
            slope = np.full_like(stretch, se)
        return elastic + se * self.internal * stretch_rate, slope

    def elastic_energy_density(self, stretch: np.ndarray) -> np.ndarray:
        """Stored energy per unit rest length of the springs, ``SE (lam - 1)^2 / 2``.

        The wire's share (``-SE Theta``) stores nothing: it is a constraint force.
        """
        strain = stretch - 1.0
        if self.slack:
            strain = np.maximum(strain, 0.0)
        return 0.5 * self.stiffness * strain * strain
