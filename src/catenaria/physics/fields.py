"""External fields ``[[fields]]``: the paper's potential ``U(r, t)`` beyond uniform gravity.

Each field is a :class:`~catenaria.physics.terms.NodeTerm` (force per node,
its blocks, potential, work and dissipation, compiled kernel):

* :class:`UniformField` -- a force per unit (rest) length ``f(t)``
  (``kind = "uniform"``: a steady wind, a tilted gravity);
  ``phi = -f . r`` per unit length, a time-dependent ``f`` does work
  ``-f' . r``;
* :class:`CentralField` -- ``U = -lam mu / |r - c|`` (``kind = "central"``:
  the true catenary of the paper's refs 28-29), ``mu`` in m^3 s^-2;
* :class:`Rotation` -- a frame rotating at ``omega`` about the axis through
  ``point`` along ``axis`` (``kind = "rotation"``, 3-D): centrifugal
  acceleration ``omega^2 rho_perp`` (potential ``-omega^2 |rho_perp|^2 / 2``)
  and Coriolis ``-2 Omega x v`` (no power); a steady rotation is a static
  problem in that frame (Euler's rotating chain, the troposkein).

:func:`fields_from_case` builds them from the case (node masses, node rest
lengths).
"""

from __future__ import annotations

import numpy as np

from ..jit import MAXDIM
from ..jit import jit as _jit
from .terms import NodeTerm


class UniformField(NodeTerm):
    """A force ``f(t)`` per unit rest length (weight = the nodes' rest lengths)."""

    name = "uniform"

    def __init__(self, weight: np.ndarray, force) -> None:
        super().__init__(weight)
        self.load = force  # a TimeFunction: force per unit rest length

    def acceleration(self, t, r, v):
        n, dim = r.shape
        a = np.broadcast_to(np.asarray(self.load.value(t), float), (n, dim)).copy()
        z = np.zeros((n, dim, dim))
        return a, z, z.copy()

    def potential(self, t, r):
        return -(r @ np.asarray(self.load.value(t), float))

    def work_rate(self, t, r, v):
        rate = np.asarray(self.load.rate(t), float)
        return -(r @ rate), np.broadcast_to(-rate, r.shape).copy(), np.zeros_like(r)

    def parameters(self, t):
        return np.concatenate([np.asarray(self.load.value(t), float), np.asarray(self.load.rate(t), float)])

    def breakpoints(self):
        return self.load.breakpoints()


@_jit
def _uniform_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0 = idx[0], idx[1], idx[2]
    for i in range(w.size):
        for k in range(MAXDIM):
            if k == dim:
                break
            F[i, k] += w[i] * prm[k]
            P[i] -= w[i] * prm[dim + k] * y[i * p + r0 + k]
            if jac:
                Pr[i, k] -= w[i] * prm[dim + k]


UniformField.kernel = staticmethod(_uniform_kernel)


class CentralField(NodeTerm):
    """``phi = -mu / |r - c|`` per unit mass: the attraction of a point mass at ``centre``."""

    name = "central"

    def __init__(self, weight: np.ndarray, centre, mu: float) -> None:
        super().__init__(weight)
        self.centre, self.mu = np.asarray(centre, float), float(mu)

    def acceleration(self, t, r, v):
        rho = r - self.centre
        d = np.sqrt(np.einsum("ij,ij->i", rho, rho))
        a = -self.mu * rho / d[:, None] ** 3
        dim = r.shape[1]
        a_r = -self.mu * (np.eye(dim)[None] / d[:, None, None] ** 3
                          - 3.0 * rho[:, :, None] * rho[:, None, :] / d[:, None, None] ** 5)
        return a, a_r, np.zeros_like(a_r)

    def potential(self, t, r):
        return -self.mu / np.linalg.norm(r - self.centre, axis=1)

    def parameters(self, t):
        return np.concatenate([self.centre, [self.mu]])


@_jit
def _central_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0 = idx[0], idx[1], idx[2]
    mu = prm[dim]
    rho = np.empty(MAXDIM)
    for i in range(w.size):
        dd = 0.0
        for k in range(MAXDIM):
            if k == dim:
                break
            rho[k] = y[i * p + r0 + k] - prm[k]
            dd += rho[k] * rho[k]
        d = np.sqrt(dd)
        d3 = d * dd
        for k in range(MAXDIM):
            if k == dim:
                break
            F[i, k] -= w[i] * mu * rho[k] / d3
            if jac:
                for q in range(MAXDIM):
                    if q == dim:
                        break
                    Fr[i, k, q] -= w[i] * mu * ((1.0 / d3 if k == q else 0.0) - 3.0 * rho[k] * rho[q] / (d3 * dd))


CentralField.kernel = staticmethod(_central_kernel)


def _cross_matrix(omega: np.ndarray) -> np.ndarray:
    """``[Omega]_x`` with ``[Omega]_x v = Omega x v``."""
    o0, o1, o2 = omega
    return np.array([[0.0, -o2, o1], [o2, 0.0, -o0], [-o1, o0, 0.0]])


class Rotation(NodeTerm):
    """The rotating frame: centrifugal ``-Omega x (Omega x rho)`` and Coriolis ``-2 Omega x v`` (3-D)."""

    name = "rotation"

    def __init__(self, weight: np.ndarray, point, axis, omega: float) -> None:
        super().__init__(weight)
        axis = np.asarray(axis, float)
        self.point = np.asarray(point, float)
        self.Omega = float(omega) * axis / np.linalg.norm(axis)

    def acceleration(self, t, r, v):
        O = self.Omega
        rho = r - self.point
        a = (O @ O) * rho - (rho @ O)[:, None] * O - 2.0 * np.cross(O, v)
        n = r.shape[0]
        a_r = np.broadcast_to((O @ O) * np.eye(3) - np.outer(O, O), (n, 3, 3)).copy()
        a_v = np.broadcast_to(-2.0 * _cross_matrix(O), (n, 3, 3)).copy()
        return a, a_r, a_v

    def potential(self, t, r):
        rho = r - self.point
        return -0.5 * np.sum(np.cross(self.Omega, rho) ** 2, axis=1)

    def parameters(self, t):
        return np.concatenate([self.point, self.Omega])


@_jit
def _rotation_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, r0, v0 = idx[0], idx[2], idx[3]
    O0, O1, O2 = prm[3], prm[4], prm[5]
    OO = O0 * O0 + O1 * O1 + O2 * O2
    for i in range(w.size):
        a = i * p
        x0, x1, x2 = y[a + r0] - prm[0], y[a + r0 + 1] - prm[1], y[a + r0 + 2] - prm[2]
        u0, u1, u2 = y[a + v0], y[a + v0 + 1], y[a + v0 + 2]
        dot = x0 * O0 + x1 * O1 + x2 * O2
        wi = w[i]
        F[i, 0] += wi * (OO * x0 - dot * O0 - 2.0 * (O1 * u2 - O2 * u1))
        F[i, 1] += wi * (OO * x1 - dot * O1 - 2.0 * (O2 * u0 - O0 * u2))
        F[i, 2] += wi * (OO * x2 - dot * O2 - 2.0 * (O0 * u1 - O1 * u0))
        if jac:
            Om = (O0, O1, O2)
            for k in range(3):
                for q in range(3):
                    Fr[i, k, q] += wi * ((OO if k == q else 0.0) - Om[k] * Om[q])
            # -2 [Omega]_x
            Fv[i, 0, 1] += 2.0 * wi * O2
            Fv[i, 0, 2] -= 2.0 * wi * O1
            Fv[i, 1, 0] -= 2.0 * wi * O2
            Fv[i, 1, 2] += 2.0 * wi * O0
            Fv[i, 2, 0] += 2.0 * wi * O1
            Fv[i, 2, 1] -= 2.0 * wi * O0


Rotation.kernel = staticmethod(_rotation_kernel)


def fields_from_case(case, mass: np.ndarray, length: np.ndarray) -> list[NodeTerm]:
    """The ``[[fields]]`` of a validated case as terms (node masses ``mass``, node rest lengths ``length``)."""
    terms: list[NodeTerm] = []
    for spec in case.fields:
        if spec.kind == "uniform":
            terms.append(UniformField(length, spec.force_function))
        elif spec.kind == "central":
            terms.append(CentralField(mass, spec.centre, spec.mu))
        else:
            terms.append(Rotation(mass, spec.point, spec.axis, spec.omega))
    return terms
