"""A line in a fluid ``[fluid]``: buoyancy, Morison drag on the velocity relative to a current, point bodies.

Terms (:mod:`catenaria.physics.terms`):

* buoyancy -- a :class:`~catenaria.physics.terms.Gravity` on the negative
  displaced mass ``rho_f (A l_i + V_i)`` of every node (line and point
  bodies): the weight per length becomes the submerged weight
  ``(lam - rho_f A) g``;
* :class:`MorisonDrag` -- per segment, quadratic drag on the relative
  velocity ``u = (v_j + v_{j+1}) / 2 - U(t)`` of its midpoint split into
  its normal and tangential parts, per unit stretched length ``L``::

      f = -rho_f / 2 (C_dn D |u_n| u_n + C_dt pi D |u_t| u_t)

  shared half and half by the segment's nodes; it dissipates ``-f . u``
  and the current does the work ``f . U``;
* :class:`PointDrag` -- a point body's ``-rho_f C_d A |u| u / 2`` at its node.

The linear ``[damping]`` keys stay as numerical damping on top.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import MAXDIM
from ..jit import jit as _jit
from .terms import Gravity, NodeTerm, SegmentTerm


def _current(function, t, dim):
    if function is None:
        return np.zeros(dim), np.zeros(dim)
    return np.asarray(function.value(t), float), np.asarray(function.rate(t), float)


class PointDrag(NodeTerm):
    """``F_i = -w_i |u| u`` with ``u = v_i - U(t)``, ``w_i = rho_f C_d A_i / 2``."""

    name = "point_drag"

    def __init__(self, weight: np.ndarray, current, dim: int) -> None:
        super().__init__(weight)
        self.current, self.dim = current, dim

    def _u(self, t, v):
        return v - _current(self.current, t, v.shape[1])[0]

    def acceleration(self, t, r, v):
        u = self._u(t, v)
        speed = np.sqrt(np.einsum("ij,ij->i", u, u))
        safe = np.where(speed > 0.0, speed, 1.0)
        a_v = -(speed[:, None, None] * np.eye(r.shape[1])[None]
                + np.where(speed > 0.0, 1.0 / safe, 0.0)[:, None, None] * u[:, :, None] * u[:, None, :])
        return -speed[:, None] * u, np.zeros_like(a_v), a_v

    def work_rate(self, t, r, v):
        U = _current(self.current, t, v.shape[1])[0]
        a, _, a_v = self.acceleration(t, r, v)
        return a @ U, np.zeros_like(r), np.einsum("ikq,k->iq", a_v, U)

    def dissipation(self, t, r, v):
        U = _current(self.current, t, v.shape[1])[0]
        u = v - U
        a, _, a_v = self.acceleration(t, r, v)
        # Q = -a . u: the drag's power against the relative motion
        return -np.einsum("ij,ij->i", a, u), np.zeros_like(r), -(a + np.einsum("ikq,ik->iq", a_v, u))

    def parameters(self, t):
        return _current(self.current, t, self.dim)[0]


@_jit
def _point_drag_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, v0 = idx[0], idx[1], idx[3]
    u = np.empty(MAXDIM)
    for i in range(w.size):
        if w[i] == 0.0:
            continue
        ss = 0.0
        for k in range(MAXDIM):
            if k == dim:
                break
            u[k] = y[i * p + v0 + k] - prm[k]
            ss += u[k] * u[k]
        speed = math.sqrt(ss)
        for k in range(MAXDIM):
            if k == dim:
                break
            f = -w[i] * speed * u[k]
            F[i, k] += f
            P[i] += f * prm[k]
            Q[i] -= f * u[k]
        if jac:
            for k in range(MAXDIM):
                if k == dim:
                    break
                for q in range(MAXDIM):
                    if q == dim:
                        break
                    d = -w[i] * ((speed if k == q else 0.0) + (u[k] * u[q] / speed if speed > 0.0 else 0.0))
                    Fv[i, k, q] += d
                    Pv[i, q] += d * prm[k]
                    Qv[i, q] -= d * u[k]
                Qv[i, k] -= -w[i] * speed * u[k]


PointDrag.kernel = staticmethod(_point_drag_kernel)


class MorisonDrag(SegmentTerm):
    """Normal and tangential quadratic drag per segment (see the module docstring).

    Parameters
    ----------
    normal, tangential : float
        ``rho_f C_dn D / 2`` and ``rho_f C_dt pi D / 2`` (force per stretched length per speed^2).
    current : TimeFunction or None
    """

    name = "morison"

    def __init__(self, normal: float, tangential: float, current, dim: int) -> None:
        self.cn, self.ct, self.current, self.dim = float(normal), float(tangential), current, dim

    def segment_loads(self, t, d, ubar):
        """``F, F_d, F_u, P, P_d, P_u, Q, Q_d, Q_u`` per segment (numpy reference)."""
        U = _current(self.current, t, self.dim)[0]
        u = ubar - U
        L = np.sqrt(np.einsum("ij,ij->i", d, d))
        e = d / L[:, None]
        a = np.einsum("ij,ij->i", u, e)
        un = u - a[:, None] * e
        n = np.sqrt(np.einsum("ij,ij->i", un, un))
        dim = d.shape[1]
        eye = np.eye(dim)[None]
        g = self.cn * n[:, None] * un + self.ct * np.abs(a)[:, None] * a[:, None] * e
        safe = np.where(n > 0.0, n, 1.0)
        nn = np.where(n > 0.0, 1.0 / safe, 0.0)[:, None, None] * un[:, :, None] * un[:, None, :]
        Pm = eye - e[:, :, None] * e[:, None, :]
        g_u = self.cn * (n[:, None, None] * Pm + nn) + 2 * self.ct * np.abs(a)[:, None, None] * e[:, :, None] * e[:, None, :]
        A_n = n[:, None, None] * eye + nn  # d(|u_n| u_n)/d(u_n)
        du_n_de = -(e[:, :, None] * u[:, None, :] + a[:, None, None] * eye)
        g_e = self.cn * A_n @ du_n_de + self.ct * (2 * np.abs(a)[:, None, None] * e[:, :, None] * u[:, None, :]
                                                    + (np.abs(a) * a)[:, None, None] * eye)
        F = -L[:, None] * g
        F_d = -(g[:, :, None] * e[:, None, :] + g_e @ Pm)
        F_u = -L[:, None, None] * g_u
        P = F @ U
        P_d = np.einsum("ikq,k->iq", F_d, U)
        P_u = np.einsum("ikq,k->iq", F_u, U)
        Q = -np.einsum("ij,ij->i", F, u)
        Q_d = -np.einsum("ikq,ik->iq", F_d, u)
        Q_u = -(F + np.einsum("ikq,ik->iq", F_u, u))
        return F, F_d, F_u, P, P_d, P_u, Q, Q_d, Q_u

    def parameters(self, t):
        return np.concatenate([[self.cn, self.ct], _current(self.current, t, self.dim)[0]])


@_jit
def _morison_kernel(y, idx, prm, jac, F, Fd, Fu, P, Pd, Pu, Q, Qd, Qu):
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    cn, ct = prm[0], prm[1]
    N = F.shape[0]
    d = np.empty(MAXDIM)
    u = np.empty(MAXDIM)
    e = np.empty(MAXDIM)
    un = np.empty(MAXDIM)
    g = np.empty(MAXDIM)
    gu = np.empty((MAXDIM, MAXDIM))
    ge = np.empty((MAXDIM, MAXDIM))
    An = np.empty((MAXDIM, MAXDIM))
    Dn = np.empty((MAXDIM, MAXDIM))
    for j in range(N):
        a0, b0 = j * p, (j + 1) * p
        LL = 0.0
        for k in range(dim):
            d[k] = y[b0 + r0 + k] - y[a0 + r0 + k]
            u[k] = 0.5 * (y[a0 + v0 + k] + y[b0 + v0 + k]) - prm[2 + k]
            LL += d[k] * d[k]
        L = math.sqrt(LL)
        a = 0.0
        for k in range(dim):
            e[k] = d[k] / L
            a += u[k] * e[k]
        nn2 = 0.0
        for k in range(dim):
            un[k] = u[k] - a * e[k]
            nn2 += un[k] * un[k]
        n = math.sqrt(nn2)
        aa = abs(a)
        for k in range(dim):
            g[k] = cn * n * un[k] + ct * aa * a * e[k]
            F[j, k] = -L * g[k]
        pw = 0.0
        qd = 0.0
        for k in range(dim):
            pw += F[j, k] * prm[2 + k]
            qd -= F[j, k] * u[k]
        P[j] = pw
        Q[j] = qd
        if not jac:
            continue
        for k in range(dim):
            for q in range(dim):
                dkq = 1.0 if k == q else 0.0
                Pkq = dkq - e[k] * e[q]
                unun = un[k] * un[q] / n if n > 0.0 else 0.0
                gu[k, q] = cn * (n * Pkq + unun) + 2 * ct * aa * e[k] * e[q]
                An[k, q] = n * dkq + unun
                Dn[k, q] = -(e[k] * u[q] + a * dkq)
        for k in range(dim):
            for q in range(dim):
                s = 0.0
                for m in range(dim):
                    s += An[k, m] * Dn[m, q]
                ge[k, q] = cn * s + ct * (2 * aa * e[k] * u[q] + (aa * a if k == q else 0.0))
        for k in range(dim):
            for q in range(dim):
                s = 0.0
                for m in range(dim):
                    s += ge[k, m] * ((1.0 if m == q else 0.0) - e[m] * e[q])
                Fd[j, k, q] = -(g[k] * e[q] + s)
                Fu[j, k, q] = -L * gu[k, q]
        for q in range(dim):
            pd = 0.0
            pu = 0.0
            qdd = 0.0
            quu = 0.0
            for k in range(dim):
                pd += Fd[j, k, q] * prm[2 + k]
                pu += Fu[j, k, q] * prm[2 + k]
                qdd -= Fd[j, k, q] * u[k]
                quu -= Fu[j, k, q] * u[k]
            Pd[j, q] = pd
            Pu[j, q] = pu
            Qd[j, q] = qdd
            Qu[j, q] = quu - F[j, q]


MorisonDrag.kernel = staticmethod(_morison_kernel)


def added_mass_of(case, mesh) -> "AddedMass | None":
    """The added mass of a case's line in its fluid (None in vacuum, without a diameter or with C_a = 0)."""
    fluid, spec = case.fluid, case.string
    if fluid is None or fluid.density == 0.0 or spec.area == 0.0 or spec.added_mass == 0.0:
        return None
    return AddedMass(spec.added_mass * fluid.density * spec.area * mesh.h)


def fluid_terms(case, mesh, bodies) -> list:
    """The terms of ``[fluid]`` for a case on ``mesh`` with point ``bodies`` (:class:`~.masses.PointMasses`)."""
    fluid = case.fluid
    if fluid is None or fluid.density == 0.0:
        return []
    rho, spec, dim = fluid.density, case.string, case.dimension
    current = fluid.current_function
    terms: list = []
    displaced = rho * (spec.area * mesh.mass / mesh.density + bodies.volume)
    if np.any(displaced > 0.0):
        terms.append(Gravity(-displaced, case.gravity))
    cn, ct = 0.5 * rho * spec.drag_normal * spec.diameter, 0.5 * rho * spec.drag_tangential * math.pi * spec.diameter
    if cn > 0.0 or ct > 0.0:
        terms.append(MorisonDrag(cn, ct, current, dim))
    if np.any(bodies.drag_area > 0.0):
        terms.append(PointDrag(0.5 * rho * bodies.drag_area, current, dim))
    return terms


class AddedMass:
    """Added mass on the normal acceleration: node ``i`` carries ``M_i = sum_j m_j (I - e_j e_j^T) / 2``.

    ``m_j = C_a rho_f A h_j`` per segment (per rest length, like the buoyancy:
    the displaced volume does not change when the line stretches), lumped half
    on each node. The velocity rows gain ``M_i(r) v_i'`` (so the mass matrix,
    and the ``modes``, see it); the kinetic energy gains ``v_i^T M_i v_i / 2``;
    since ``M`` turns with the line, ``d/dt`` of that energy exceeds the power
    of the forces by ``P_a = sum_i v_i^T M_i' v_i / 2``, the work the fluid
    exchanges with the line in this (Morison) model, booked on the W rows so
    the energy balance closes. Per segment, with ``a_k = v_k . e``,
    ``b_k = v_k . e'`` and ``e' = (I - e e^T) (v_{j+1} - v_j) / L``:
    ``P_a = -m_j (a_j b_j + a_{j+1} b_{j+1}) / 2``.

    Not a :class:`~catenaria.physics.terms.NodeTerm`: it is inertia, not a
    force; the chain asks it for ``M v'``, its blocks (which need ``y'``) and
    ``P_a``: numpy (:meth:`inertia`, :meth:`blocks`, the test oracle) or its compiled
    kernel (:meth:`compiled`).
    """

    name = "added_mass"
    kernel = None

    def __init__(self, segment_mass: np.ndarray) -> None:
        self.m = np.ascontiguousarray(segment_mass, dtype=float)
        self._buffers: dict = {}

    def compiled(self, y: np.ndarray, yp: np.ndarray, idx: np.ndarray, jac: bool) -> tuple[np.ndarray, ...]:
        """``G, P`` and with ``jac`` ``M, XL, XR, P_d, P_vL, P_vR`` from the kernel (the chain's state vectors)."""
        dim = int(idx[1])
        out = self._buffers.get(dim)
        if out is None:
            out = self._buffers[dim] = _added_mass_buffers(self.m.size + 1, dim)
        self.kernel(y, yp, idx, self.m, jac, *out)
        return out

    def _geometry(self, r, v):
        d = np.diff(r, axis=0)
        L = np.sqrt(np.einsum("ij,ij->i", d, d))
        e = d / L[:, None]
        dim = r.shape[1]
        P = np.eye(dim)[None] - e[:, :, None] * e[:, None, :]
        du = np.diff(v, axis=0)
        edot = np.einsum("ikq,iq->ik", P, du) / L[:, None]
        return d, L, e, P, du, edot

    def matrices(self, r: np.ndarray) -> np.ndarray:
        """``M_i`` of every node, ``(n, dim, dim)``."""
        _, _, e, P, _, _ = self._geometry(r, np.zeros_like(r))
        M = np.zeros((r.shape[0], r.shape[1], r.shape[1]))
        half = 0.5 * self.m[:, None, None] * P
        M[:-1] += half
        M[1:] += half
        return M

    def inertia(self, r: np.ndarray, v: np.ndarray, acc: np.ndarray):
        """``M_i a_i`` per node, ``P_a`` per segment, and the added kinetic energy."""
        d, L, e, P, du, edot = self._geometry(r, v)
        M = self.matrices(r)
        G = np.einsum("ikq,iq->ik", M, acc)
        aL, aR = np.einsum("ij,ij->i", v[:-1], e), np.einsum("ij,ij->i", v[1:], e)
        bL, bR = np.einsum("ij,ij->i", v[:-1], edot), np.einsum("ij,ij->i", v[1:], edot)
        power = -0.5 * self.m * (aL * bL + aR * bR)
        kinetic = 0.5 * float(np.einsum("ij,ikq,iq->", v, M, v))
        return G, power, kinetic

    def blocks(self, r: np.ndarray, v: np.ndarray, acc: np.ndarray):
        """Derivatives: ``M`` (n, dim, dim); ``dG_j/dd_j``, ``dG_{j+1}/dd_j`` (N, dim, dim);
        ``dP_a/dd``, ``dP_a/dv_j``, ``dP_a/dv_{j+1}`` (N, dim)."""
        d, L, e, P, du, edot = self._geometry(r, v)
        m = self.m
        eye = np.eye(r.shape[1])[None]

        def dG(a):  # d(m/2 P a)/dd = -m/2 (e a^T + (e.a) I) P / L
            ea = np.einsum("ij,ij->i", e, a)
            return -0.5 * m[:, None, None] * (e[:, :, None] * a[:, None, :] + ea[:, None, None] * eye) @ P \
                / L[:, None, None]

        XL, XR = dG(acc[:-1]), dG(acc[1:])
        vL, vR = v[:-1], v[1:]
        aL, aR = np.einsum("ij,ij->i", vL, e), np.einsum("ij,ij->i", vR, e)
        bL, bR = np.einsum("ij,ij->i", vL, edot), np.einsum("ij,ij->i", vR, edot)
        PvL = np.einsum("ikq,iq->ik", P, vL) / L[:, None]
        PvR = np.einsum("ikq,iq->ik", P, vR) / L[:, None]
        c = np.einsum("ij,ij->i", e, du)
        Pdu = np.einsum("ikq,iq->ik", P, du)

        def grad_b(a, b, Pv):  # d(v_k . e')/dd
            return -(a[:, None] * Pdu + (c * L)[:, None] * Pv) / L[:, None] ** 2 - (b / L)[:, None] * e

        half = -0.5 * m[:, None]
        P_d = half * (bL[:, None] * PvL + aL[:, None] * grad_b(aL, bL, PvL)
                      + bR[:, None] * PvR + aR[:, None] * grad_b(aR, bR, PvR))
        P_vL = half * (aL[:, None] * (edot - PvL) + bL[:, None] * e - aR[:, None] * PvR)
        P_vR = half * (aL[:, None] * PvL + aR[:, None] * (edot + PvR) + bR[:, None] * e)
        return self.matrices(r), XL, XR, P_d, P_vL, P_vR


@_jit
def _added_mass_kernel(y, yp, idx, m, jac, G, P, M, XL, XR, Pd, PvL, PvR):
    """:meth:`AddedMass.inertia` (``G``, ``P``) and with ``jac`` :meth:`AddedMass.blocks` (the rest), compiled."""
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    N = m.size
    d = np.empty(MAXDIM)
    e = np.empty(MAXDIM)
    du = np.empty(MAXDIM)
    ed = np.empty(MAXDIM)
    Pm = np.empty((MAXDIM, MAXDIM))
    vL = np.empty(MAXDIM)
    vR = np.empty(MAXDIM)
    gL = np.empty(MAXDIM)
    gR = np.empty(MAXDIM)
    PvLv = np.empty(MAXDIM)
    PvRv = np.empty(MAXDIM)
    Pdu = np.empty(MAXDIM)
    G[:] = 0.0
    if jac:
        M[:] = 0.0
    for j in range(N):
        a0, b0 = j * p, (j + 1) * p
        LL = 0.0
        for k in range(dim):
            d[k] = y[b0 + r0 + k] - y[a0 + r0 + k]
            vL[k] = y[a0 + v0 + k]
            vR[k] = y[b0 + v0 + k]
            du[k] = vR[k] - vL[k]
            gL[k] = yp[a0 + v0 + k]
            gR[k] = yp[b0 + v0 + k]
            LL += d[k] * d[k]
        L = math.sqrt(LL)
        for k in range(dim):
            e[k] = d[k] / L
        for k in range(dim):
            for q in range(dim):
                Pm[k, q] = (1.0 if k == q else 0.0) - e[k] * e[q]
        half = 0.5 * m[j]
        aL = aR = bL = bR = c = 0.0
        for k in range(dim):
            s = 0.0
            sL = 0.0
            sR = 0.0
            for q in range(dim):
                s += Pm[k, q] * du[q]
                sL += Pm[k, q] * gL[q]
                sR += Pm[k, q] * gR[q]
            Pdu[k] = s
            ed[k] = s / L
            G[j, k] += half * sL
            G[j + 1, k] += half * sR
        for k in range(dim):
            aL += vL[k] * e[k]
            aR += vR[k] * e[k]
            bL += vL[k] * ed[k]
            bR += vR[k] * ed[k]
            c += e[k] * du[k]
        P[j] = -half * (aL * bL + aR * bR)
        if not jac:
            continue
        eaL = eaR = 0.0
        for k in range(dim):
            eaL += e[k] * gL[k]
            eaR += e[k] * gR[k]
        for k in range(dim):
            for q in range(dim):
                M[j, k, q] += half * Pm[k, q]
                M[j + 1, k, q] += half * Pm[k, q]
                xl = 0.0
                xr = 0.0
                for s_ in range(dim):
                    xl += (e[k] * gL[s_] + (eaL if k == s_ else 0.0)) * Pm[s_, q]
                    xr += (e[k] * gR[s_] + (eaR if k == s_ else 0.0)) * Pm[s_, q]
                XL[j, k, q] = -half * xl / L
                XR[j, k, q] = -half * xr / L
        for k in range(dim):
            sL = 0.0
            sR = 0.0
            for q in range(dim):
                sL += Pm[k, q] * vL[q]
                sR += Pm[k, q] * vR[q]
            PvLv[k] = sL / L
            PvRv[k] = sR / L
        for k in range(dim):
            gbL = -(aL * Pdu[k] + c * L * PvLv[k]) / (L * L) - (bL / L) * e[k]
            gbR = -(aR * Pdu[k] + c * L * PvRv[k]) / (L * L) - (bR / L) * e[k]
            Pd[j, k] = -half * (bL * PvLv[k] + aL * gbL + bR * PvRv[k] + aR * gbR)
            PvL[j, k] = -half * (aL * (ed[k] - PvLv[k]) + bL * e[k] - aR * PvRv[k])
            PvR[j, k] = -half * (aL * PvLv[k] + aR * (ed[k] + PvRv[k]) + bR * e[k])


AddedMass.kernel = staticmethod(_added_mass_kernel)


def _added_mass_buffers(n: int, dim: int) -> tuple[np.ndarray, ...]:
    """Scratch arrays of :func:`_added_mass_kernel` for ``n`` nodes: ``G, P, M, XL, XR, Pd, PvL, PvR``."""
    N = n - 1
    return (np.zeros((n, dim)), np.zeros(N), np.zeros((n, dim, dim)), np.zeros((N, dim, dim)),
            np.zeros((N, dim, dim)), np.zeros((N, dim)), np.zeros((N, dim)), np.zeros((N, dim)))
