"""External fields ``[[fields]]``: the paper's potential ``U(r, t)`` beyond uniform gravity.

Each field is a :class:`~catenaria.physics.terms.NodeTerm` (force per node,
its blocks, potential, work and dissipation, compiled kernel):

* :class:`UniformField` -- a force per unit (rest) length ``f(t)``
  (``kind = "uniform"``: a steady wind, a tilted gravity);
  ``phi = -f . r`` per unit length, a time-dependent ``f`` does work
  ``-f' . r``;
* :class:`CentralField` -- ``U = -lam mu / |r - c|`` (``kind = "central"``:
  the true catenary of the paper's refs 28-29), ``mu`` in m^3 s^-2;
* :class:`Rotation` -- a frame rotating at ``omega(t)`` about the axis through
  ``point`` along ``axis`` (``kind = "rotation"``, 3-D): centrifugal
  acceleration ``omega^2 rho_perp`` (potential ``-omega^2 |rho_perp|^2 / 2``),
  Coriolis ``-2 Omega x v`` (no power) and, during a spin-up, the Euler
  force ``-Omega' x rho``; a steady rotation is a static problem in that
  frame (Euler's rotating chain, the troposkein).

``mu`` and ``omega`` are numbers or one-component time functions.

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
    """``phi = -mu(t) / |r - c|`` per unit mass: the attraction of a point mass at ``centre``.

    A varying ``mu`` does the work ``-mu' / |r - c|`` per unit mass.
    """

    name = "central"

    def __init__(self, weight: np.ndarray, centre, mu) -> None:
        super().__init__(weight)
        self.centre = np.asarray(centre, float)
        self.mu = mu  # a one-component TimeFunction

    def _mu(self, t):
        return float(self.mu.value(t)[0]), float(self.mu.rate(t)[0])

    def acceleration(self, t, r, v):
        mu, _ = self._mu(t)
        rho = r - self.centre
        d = np.sqrt(np.einsum("ij,ij->i", rho, rho))
        a = -mu * rho / d[:, None] ** 3
        dim = r.shape[1]
        a_r = -mu * (np.eye(dim)[None] / d[:, None, None] ** 3
                     - 3.0 * rho[:, :, None] * rho[:, None, :] / d[:, None, None] ** 5)
        return a, a_r, np.zeros_like(a_r)

    def potential(self, t, r):
        return -self._mu(t)[0] / np.linalg.norm(r - self.centre, axis=1)

    def work_rate(self, t, r, v):
        rate = self._mu(t)[1]
        rho = r - self.centre
        d = np.sqrt(np.einsum("ij,ij->i", rho, rho))
        return -rate / d, rate * rho / d[:, None] ** 3, np.zeros_like(r)

    def parameters(self, t):
        return np.concatenate([self.centre, self._mu(t)])

    def breakpoints(self):
        return self.mu.breakpoints()


@_jit
def _central_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0 = idx[0], idx[1], idx[2]
    mu, rate = prm[dim], prm[dim + 1]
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
        P[i] -= w[i] * rate / d
        for k in range(MAXDIM):
            if k == dim:
                break
            F[i, k] -= w[i] * mu * rho[k] / d3
            if jac:
                Pr[i, k] += w[i] * rate * rho[k] / d3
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
    """The rotating frame (3-D): centrifugal ``-Omega x (Omega x rho)``, Coriolis ``-2 Omega x v`` and, while
    ``omega(t)`` changes, the Euler force ``-Omega' x rho`` (the work of the spin-up)."""

    name = "rotation"

    def __init__(self, weight: np.ndarray, point, axis, omega) -> None:
        super().__init__(weight)
        axis = np.asarray(axis, float)
        self.point = np.asarray(point, float)
        self.axis = axis / np.linalg.norm(axis)
        self.omega = omega  # a one-component TimeFunction

    def _spin(self, t):
        w, wd = float(self.omega.value(t)[0]), float(self.omega.rate(t)[0])
        return w * self.axis, wd * self.axis, w * wd

    def acceleration(self, t, r, v):
        O, Od, _ = self._spin(t)
        rho = r - self.point
        a = (O @ O) * rho - (rho @ O)[:, None] * O - 2.0 * np.cross(O, v) - np.cross(Od, rho)
        n = r.shape[0]
        a_r = np.broadcast_to((O @ O) * np.eye(3) - np.outer(O, O) - _cross_matrix(Od), (n, 3, 3)).copy()
        a_v = np.broadcast_to(-2.0 * _cross_matrix(O), (n, 3, 3)).copy()
        return a, a_r, a_v

    def potential(self, t, r):
        O, _, _ = self._spin(t)
        return -0.5 * np.sum(np.cross(O, r - self.point) ** 2, axis=1)

    def work_rate(self, t, r, v):
        # dphi/dt at fixed r (the centrifugal potential grows with omega) + the Euler force's power
        _, Od, wwd = self._spin(t)
        rho = r - self.point
        perp = rho - (rho @ self.axis)[:, None] * self.axis
        euler = -np.cross(Od, rho)
        power = -wwd * np.einsum("ij,ij->i", perp, perp) + np.einsum("ij,ij->i", euler, v)
        return power, -2.0 * wwd * perp + np.cross(Od, v), euler

    def parameters(self, t):
        O, Od, wwd = self._spin(t)
        return np.concatenate([self.point, O, Od, self.axis, [wwd]])

    def breakpoints(self):
        return self.omega.breakpoints()


@_jit
def _rotation_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, r0, v0 = idx[0], idx[2], idx[3]
    O = prm[3:6]
    Od = prm[6:9]
    ax = prm[9:12]
    wwd = prm[12]
    OO = O[0] * O[0] + O[1] * O[1] + O[2] * O[2]
    x = np.empty(3)
    u = np.empty(3)
    eul = np.empty(3)
    for i in range(w.size):
        a = i * p
        for k in range(3):
            x[k] = y[a + r0 + k] - prm[k]
            u[k] = y[a + v0 + k]
        dot = x[0] * O[0] + x[1] * O[1] + x[2] * O[2]
        # Euler acceleration -Omega' x rho
        eul[0] = -(Od[1] * x[2] - Od[2] * x[1])
        eul[1] = -(Od[2] * x[0] - Od[0] * x[2])
        eul[2] = -(Od[0] * x[1] - Od[1] * x[0])
        wi = w[i]
        F[i, 0] += wi * (OO * x[0] - dot * O[0] - 2.0 * (O[1] * u[2] - O[2] * u[1]) + eul[0])
        F[i, 1] += wi * (OO * x[1] - dot * O[1] - 2.0 * (O[2] * u[0] - O[0] * u[2]) + eul[1])
        F[i, 2] += wi * (OO * x[2] - dot * O[2] - 2.0 * (O[0] * u[1] - O[1] * u[0]) + eul[2])
        xa = x[0] * ax[0] + x[1] * ax[1] + x[2] * ax[2]
        pp = 0.0
        ev = 0.0
        for k in range(3):
            perp = x[k] - xa * ax[k]
            pp += perp * perp
            ev += eul[k] * u[k]
        P[i] += wi * (-wwd * pp + ev)
        if jac:
            for k in range(3):
                for q in range(3):
                    Fr[i, k, q] += wi * ((OO if k == q else 0.0) - O[k] * O[q])
                Pr[i, k] += wi * (-2.0 * wwd * (x[k] - xa * ax[k]))
                Pv[i, k] += wi * eul[k]
            # Omega' x v, and -[Omega']_x in dF/dr
            Pr[i, 0] += wi * (Od[1] * u[2] - Od[2] * u[1])
            Pr[i, 1] += wi * (Od[2] * u[0] - Od[0] * u[2])
            Pr[i, 2] += wi * (Od[0] * u[1] - Od[1] * u[0])
            Fr[i, 0, 1] += wi * Od[2]
            Fr[i, 0, 2] -= wi * Od[1]
            Fr[i, 1, 0] -= wi * Od[2]
            Fr[i, 1, 2] += wi * Od[0]
            Fr[i, 2, 0] += wi * Od[1]
            Fr[i, 2, 1] -= wi * Od[0]
            # -2 [Omega]_x
            Fv[i, 0, 1] += 2.0 * wi * O[2]
            Fv[i, 0, 2] -= 2.0 * wi * O[1]
            Fv[i, 1, 0] -= 2.0 * wi * O[2]
            Fv[i, 1, 2] += 2.0 * wi * O[0]
            Fv[i, 2, 0] += 2.0 * wi * O[1]
            Fv[i, 2, 1] -= 2.0 * wi * O[0]


Rotation.kernel = staticmethod(_rotation_kernel)


def fields_from_case(case, mass: np.ndarray, length: np.ndarray) -> list[NodeTerm]:
    """The ``[[fields]]`` of a validated case as terms (node masses ``mass``, node rest lengths ``length``)."""
    terms: list[NodeTerm] = []
    for spec in case.fields:
        if spec.kind == "uniform":
            terms.append(UniformField(length, spec.force_function))
        elif spec.kind == "central":
            terms.append(CentralField(mass, spec.centre, spec.scalar_function("mu")))
        else:
            terms.append(Rotation(mass, spec.point, spec.axis, spec.scalar_function("omega")))
    return terms
