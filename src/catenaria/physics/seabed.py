"""The seabed: unilateral penalty contact of every node with a plane, and Coulomb friction on it.

A plane ``n . r = c`` (unit normal ``n`` out of the seabed) supports the
line where a node goes below it. Per unit length of line (the term's weight
is each node's share of the rest length), with the penetration
``delta = max(c - n . r, 0)`` and the normal velocity ``v_n = n . v``:

* normal force ``f_n n`` with ``f_n = max(k delta - c_d v_n, 0)`` where
  ``delta > 0``: a spring and a dashpot that push, never pull (a line
  lifting off faster than the spring relaxes simply leaves);
* Coulomb friction on the tangential velocity ``v_t = v - v_n n``,
  ``-mu f_n v_t / sqrt(|v_t|^2 + v_s^2)``, regularised over the stick band
  ``|v_t| ~ v_s``: below it the friction is viscous (a node "sticks" up to a
  creep of order ``v_s`` times the ratio of the applied to the limiting
  force), above it it has the Coulomb magnitude ``mu f_n``.

The stored energy is ``k delta^2 / 2`` per unit length; the rest of
``-F . v`` is dissipated (the dashpot, the friction, and the spring energy
that a node lifting off faster than ``k delta / c_d`` leaves behind), so the
energy balance closes.

Defaults scale with the line (:func:`seabed_defaults`): the penetration
under the line's own weight is ``1e-3`` of its diameter (or of the segment
length without a diameter), the normal motion of a unit length is
critically damped, and the stick band is ``1e-3 sqrt(g l)``, the same
fraction of the line's natural velocity scale for a thread and a mooring line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import MAXDIM
from ..jit import jit as _jit
from .terms import NodeTerm

#: penetration of a resting line under its own weight, as a fraction of its diameter (or segment length)
PENETRATION = 1e-3
#: stick band, as a fraction of the line's velocity scale sqrt(g l)
STICK = 1e-3


@dataclass(frozen=True)
class SeabedDefaults:
    """Resolved seabed parameters (the values a run uses and writes)."""

    stiffness: float
    damping: float
    stick_speed: float


def seabed_defaults(weight: float, density: float, size: float, g: float, length: float,
                    stiffness: float | None = None, damping: float | None = None,
                    stick_speed: float | None = None) -> SeabedDefaults:
    """The seabed's penalty stiffness, damping and stick band, scaled to the line where not given.

    Parameters
    ----------
    weight : float
        Weight of the line per unit length on the seabed (N/m; submerged weight in water).
    density : float
        Mass per unit length ``lam`` (kg/m).
    size : float
        The diameter, or the segment length without one (m).
    g, length : float
        Gravity and line length: the velocity scale ``sqrt(g l)``.
    stiffness, damping, stick_speed : float, optional
        Given values (kept).
    """
    k = stiffness if stiffness is not None else weight / (PENETRATION * size)
    c = damping if damping is not None else 2.0 * math.sqrt(k * density)
    vs = stick_speed if stick_speed is not None else STICK * math.sqrt(max(g, 0.0) * length)
    if not vs > 0:
        vs = STICK * math.sqrt(weight / density) if weight > 0 else STICK
    return SeabedDefaults(float(k), float(c), float(vs))


def contact(r: np.ndarray, v: np.ndarray, normal: np.ndarray, offset: float, k: float, c: float,
            mu: float, vs: float):
    """Seabed force per unit length on every node, its blocks, stored energy and dissipation.

    Parameters
    ----------
    r, v : ndarray, shape (n, dim)
        Node positions and velocities.
    normal : ndarray, shape (dim,)
        Unit normal of the seabed plane, pointing out of the seabed.
    offset : float
        The plane is ``normal . r = offset``.
    k, c, mu, vs : float
        Penalty stiffness, normal damping, friction coefficient, stick speed.

    Returns
    -------
    a : (n, dim)
        Force per unit length.
    a_r, a_v : (n, dim, dim)
        Its derivatives in the node's position and velocity.
    energy : (n,)
        Stored energy per unit length ``k delta^2 / 2``.
    q, q_r, q_v : (n,), (n, dim), (n, dim)
        Dissipated power per unit length and its gradients.
    """
    n = np.asarray(normal, dtype=float)
    N, dim = r.shape
    delta = offset - r @ n
    vn = v @ n
    fn_raw = k * delta - c * vn
    touching = delta > 0
    pushing = touching & (fn_raw > 0)
    fn = np.where(pushing, fn_raw, 0.0)
    vt = v - vn[:, None] * n
    q2 = np.einsum("ij,ij->i", vt, vt)
    s = np.sqrt(q2 + vs * vs)
    u = vt / s[:, None]
    a = fn[:, None] * (n - mu * u)
    # d fn / dr = -k n, d fn / dv = -c n where pushing
    on = pushing.astype(float)
    dfn_dr = -(k * on)[:, None] * n
    dfn_dv = -(c * on)[:, None] * n
    P = np.eye(dim) - np.outer(n, n)
    du_dv = (P[None] - u[:, :, None] * u[:, None, :]) / s[:, None, None]
    dir_ = n - mu * u
    a_r = dir_[:, :, None] * dfn_dr[:, None, :]
    a_v = dir_[:, :, None] * dfn_dv[:, None, :] - (mu * fn)[:, None, None] * du_dv
    dpos = np.where(touching, delta, 0.0)
    energy = 0.5 * k * dpos**2
    # q = -a.v - dE/dt = k delta v_n - fn v_n + mu fn |v_t|^2 / s   (on touching nodes; 0 elsewhere)
    kd = np.where(touching, k * delta, 0.0)
    ratio = q2 / s
    q = kd * vn - fn * vn + mu * fn * ratio
    dkd_dr = -(k * touching)[:, None] * n
    dratio_dv = vt * (2.0 / s - q2 / s**3)[:, None]
    q_r = dkd_dr * vn[:, None] + (mu * ratio - vn)[:, None] * dfn_dr
    q_v = (kd - fn)[:, None] * n + (mu * ratio - vn)[:, None] * dfn_dv + (mu * fn)[:, None] * dratio_dv
    return a, a_r, a_v, energy, q, q_r, q_v


class SeabedContact(NodeTerm):
    """The seabed on every node: penalty contact and friction per unit length (weight = node rest lengths)."""

    name = "seabed"

    def __init__(self, weight: np.ndarray, normal: np.ndarray, offset: float, stiffness: float, damping: float,
                 friction: float, stick_speed: float, rest_depth: float = 0.0, s: np.ndarray | None = None) -> None:
        super().__init__(weight)
        # node arc lengths (the touchdown output); from the rest-length shares if not given
        self.s = np.concatenate([[0.0], np.cumsum(2.0 * self.weight[:-1])]) if s is None else np.asarray(s, float)
        self.normal = np.asarray(normal, dtype=float)
        self.offset, self.k, self.c = float(offset), float(stiffness), float(damping)
        self.mu, self.vs = float(friction), float(stick_speed)
        self.rest_depth = float(rest_depth)
        n = np.zeros(MAXDIM)
        n[:self.normal.size] = self.normal
        self._prm = np.array([*n, self.offset, self.k, self.c, self.mu, self.vs])

    def outputs(self, t, r):
        # in contact, or on the plane to round-off (a support on the seabed)
        touching = self.offset - r @ self.normal >= -1e-9 * (np.max(np.abs(r)) + abs(self.offset))
        return grounded(self.s, touching)

    def static_guess(self, r):
        # nodes on or below the seabed start at the depth where the penalty carries the line's weight:
        # a start exactly on the plane sits on the contact's kink, where Newton sees no stiffness
        gap = r @ self.normal - self.offset
        scale = np.max(np.abs(r)) + abs(self.offset)
        on = gap <= 1e-9 * scale
        out = r.copy()
        out[on] -= (gap[on] + self.rest_depth)[:, None] * self.normal
        return out

    def _contact(self, r, v):
        return contact(r, v, self.normal, self.offset, self.k, self.c, self.mu, self.vs)

    def acceleration(self, t, r, v):
        a, a_r, a_v, *_ = self._contact(r, v)
        return a, a_r, a_v

    def potential(self, t, r):
        return self._contact(r, np.zeros_like(r))[3]

    def dissipation(self, t, r, v):
        return self._contact(r, v)[4:]

    def parameters(self, t):
        return self._prm  # constant in time: built once (the kernel reads it at every residual)


@_jit
def _seabed_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    off, k, c, mu, vs = prm[MAXDIM], prm[MAXDIM + 1], prm[MAXDIM + 2], prm[MAXDIM + 3], prm[MAXDIM + 4]
    vt = np.zeros(MAXDIM)
    u = np.zeros(MAXDIM)
    for i in range(w.size):
        a = i * p
        rn = 0.0
        vn = 0.0
        for q in range(dim):
            rn += prm[q] * y[a + r0 + q]
            vn += prm[q] * y[a + v0 + q]
        delta = off - rn
        if delta <= 0.0:
            continue
        fn = k * delta - c * vn
        pushing = fn > 0.0
        if not pushing:
            fn = 0.0
        q2 = 0.0
        for q in range(dim):
            vt[q] = y[a + v0 + q] - vn * prm[q]
            q2 += vt[q] * vt[q]
        s = math.sqrt(q2 + vs * vs)
        for q in range(dim):
            u[q] = vt[q] / s
        wi = w[i]
        ratio = q2 / s
        for q in range(dim):
            F[i, q] += wi * fn * (prm[q] - mu * u[q])
        # dissipation: k delta v_n - f_n v_n + mu f_n |v_t|^2 / s (the rest of -F.v after the stored energy's rate)
        Q[i] += wi * (k * delta * vn - fn * vn + mu * fn * ratio)
        if not jac:
            continue
        on = 1.0 if pushing else 0.0
        coef = mu * ratio - vn
        for q in range(dim):
            dfn_dr = -k * on * prm[q]
            dfn_dv = -c * on * prm[q]
            Qr[i, q] += wi * (-k * prm[q] * vn + coef * dfn_dr)
            Qv[i, q] += wi * ((k * delta - fn) * prm[q] + coef * dfn_dv + mu * fn * vt[q] * (2.0 / s - q2 / (s * s * s)))
            for j in range(dim):
                d = prm[j] - mu * u[j]
                Fr[i, j, q] += wi * d * dfn_dr
                proj = (1.0 if j == q else 0.0) - prm[j] * prm[q]
                Fv[i, j, q] += wi * (d * dfn_dv - mu * fn * (proj - u[j] * u[q]) / s)


SeabedContact.kernel = staticmethod(_seabed_kernel)


def grounded(s: np.ndarray, touching: np.ndarray) -> dict[str, float]:
    """Length on the seabed and the touchdown point's arc length, from the nodes in contact.

    The grounded length sums the rest lengths of the segments with both nodes in contact.
    The touchdown point ends the grounded run that starts at an end in
    contact (end a first); with neither end in contact it is the farthest
    node in contact from end a. NaN for both without contact.
    """
    if not np.any(touching):
        return {"grounded_length": math.nan, "touchdown_s": math.nan}
    if touching[0]:
        last = int(np.argmin(touching)) - 1 if not np.all(touching) else touching.size - 1
    elif touching[-1]:
        last = touching.size - int(np.argmin(touching[::-1]))
    else:
        last = int(np.nonzero(touching)[0][-1])
    both = touching[1:] & touching[:-1]
    return {"grounded_length": float(np.sum(np.diff(s)[both])), "touchdown_s": float(s[last])}


def seabed_from_case(case, length: np.ndarray, s: np.ndarray | None = None) -> list[NodeTerm]:
    """The ``[seabed]`` of a validated case as a term (node rest lengths ``length``, node arc lengths ``s``), or none."""
    bed = case.seabed
    if bed is None:
        return []
    normal, offset = bed.plane(case.dimension)
    lam = case.string.density
    size = case.string.diameter or case.string.length / case.mesh.segments
    rho = case.fluid.density if case.fluid is not None else 0.0
    submerged = (lam - rho * case.string.area) * case.gravity.g
    # the scale of the penalty: the line's weight where it rests (its dry weight if it floats; without
    # gravity its axial stiffness per length, the force scale the line has left)
    weight = submerged if submerged > 0 else lam * case.gravity.g
    if not weight > 0:
        weight = float(case.string.axial_stiffness) / case.string.length
    if not (math.isfinite(weight) and weight > 0):
        weight = lam
    d = seabed_defaults(weight, lam, size, case.gravity.g, case.string.length,
                        bed.stiffness, bed.damping, bed.stick_speed)
    return [SeabedContact(length, normal, offset, d.stiffness, d.damping, bed.friction, d.stick_speed,
                          rest_depth=max(submerged * float(normal[-1]), 0.0) / d.stiffness, s=s)]
