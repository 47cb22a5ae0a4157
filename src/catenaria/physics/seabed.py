"""The seabed: unilateral penalty contact of every node with a plane, and Coulomb friction on it.

A plane ``n . r = c`` (unit normal ``n`` out of the seabed) supports the
line where a node goes below it. Per unit length of line, with the
penetration ``delta = max(c - n . r, 0)`` and the normal velocity
``v_n = n . v``:

* normal force ``f_n n`` with ``f_n = max(k delta - c_d v_n, 0)`` where
  ``delta > 0``: a spring and a dashpot that push, never pull (a line
  lifting off faster than the spring relaxes simply leaves). One
  :class:`SeabedContact` (a node term: each node sees only itself).
* anisotropic Coulomb friction on the tangential velocity
  ``v_t = v - v_n n``, with an axial coefficient ``mu_A`` along the line's
  axis on the seabed and a transverse one ``mu_T`` across it::

      phi = -f_n D v_t / sqrt(|v_t|^2 + v_s^2),
      D = mu_T (I - n n^T) + (mu_A - mu_T) p p^T / (p . p + tau),

  ``p = (I - n n^T) d`` the line's axis projected on the seabed (``d`` a
  segment's chord; ``tau = (1e-6 h)^2`` keeps a segment standing normal
  to the seabed, whose axis on it is undefined, smooth: there ``D`` tends
  to the transverse ``mu_T``). Sliding at ``|v_t| >> v_s`` along the axis
  the friction is ``mu_A f_n``, across it ``mu_T f_n``, obliquely it lies
  on the ellipse with those semi-axes (an elliptic friction cone); below
  the stick band ``|v_t| ~ v_s`` it is viscous (a node "sticks" up to a
  creep of order ``v_s`` times the ratio of the applied to the limiting
  force). With ``mu_A = mu_T = mu``, ``D v_t = mu v_t`` and the law is the
  isotropic ``-mu f_n v_t / sqrt(|v_t|^2 + v_s^2)``. The axis couples a
  node to its neighbours, so the friction is a :class:`SeabedFriction`
  (a :class:`~catenaria.physics.terms.NeighbourTerm`): every segment
  carries half its rest length's friction to each of its two nodes, with
  its own axis and the node's own ``f_n`` and velocity.

  *Dissipation >= 0 (proof).* The friction dissipates
  ``q = -phi . v = f_n (v . D v) / sqrt(|v_t|^2 + v_s^2)``. ``D`` is
  symmetric with eigenvalues ``0`` (along ``n``), ``mu_T`` (in the plane,
  across ``p``) and ``mu_T + (mu_A - mu_T) |p|^2 / (|p|^2 + tau)``, a
  convex combination of ``mu_T, mu_A >= 0`` (along ``p``): ``D`` is
  positive semi-definite, ``f_n >= 0`` and the root is positive, so
  ``q >= 0`` for every node and segment, hence in sum.

  The direction is the one of the orthotropic law of a line on a
  surface (the force ``-f_n D v_hat``: axial and transverse parts of the
  unit slip, each scaled by its coefficient); the associated
  (maximum-dissipation) law ``-f_n M v / sqrt(v . M v + ...)`` with
  ``M = D^2`` would make the stick band's width depend on the direction
  of the slip, so the key ``stick_speed`` would mean different things
  along and across the line. MoorDyn-F (OpenFAST's ``MoorDyn_Line.f90``)
  also splits the slip along the node's tangent (the mean of its two
  segments' directions, not projected on the seabed) and across it, but
  treats the two parts independently (a square friction set: a 45 deg
  slip meets ``sqrt(mu_A^2 + mu_T^2) f_n``), with a piecewise-linear ramp
  ``mu cv v`` capped at ``mu f_n`` (a kink, and a ramp slope that does
  not scale with ``f_n``) and a static-to-kinetic ratio ``mc`` (a jump
  down from ``mc mu f_n`` to ``mu f_n`` at the cap) that is not modelled
  here (kinetic = static friction, a smooth law Newton and IDA can use).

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
from .terms import NeighbourLoads, NeighbourTerm, NodeLoads, NodeTerm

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


#: a segment's axis on the seabed is regularised below this fraction of its rest length (a segment normal to it)
AXIS_EPS = 1e-6


def _normal_contact(r: np.ndarray, v: np.ndarray, normal: np.ndarray, offset: float, k: float, c: float):
    """The normal force per unit length ``f_n`` on every node, its gradients, the stored energy and the
    normal part's dissipation (see :func:`contact`)."""
    n = np.asarray(normal, dtype=float)
    delta = offset - r @ n
    vn = v @ n
    fn_raw = k * delta - c * vn
    touching = delta > 0
    pushing = touching & (fn_raw > 0)
    fn = np.where(pushing, fn_raw, 0.0)
    # d fn / dr = -k n, d fn / dv = -c n where pushing
    on = pushing.astype(float)
    dfn_dr = -(k * on)[:, None] * n
    dfn_dv = -(c * on)[:, None] * n
    energy = 0.5 * k * np.where(touching, delta, 0.0) ** 2
    # q = -f_n n.v - dE/dt = k delta v_n - f_n v_n on touching nodes (0 elsewhere)
    kd = np.where(touching, k * delta, 0.0)
    q = kd * vn - fn * vn
    q_r = -(k * touching)[:, None] * n * vn[:, None] - vn[:, None] * dfn_dr
    q_v = (kd - fn)[:, None] * n - vn[:, None] * dfn_dv
    return fn, dfn_dr, dfn_dv, energy, q, q_r, q_v


def friction_law(v: np.ndarray, fn: np.ndarray, dfn_dr: np.ndarray, dfn_dv: np.ndarray, normal: np.ndarray,
                 transverse: float, axial: float, vs: float, chord: np.ndarray | None = None,
                 tau: np.ndarray | float = 0.0, blocks: bool = True):
    """The regularised anisotropic Coulomb friction per unit length ``phi = -f_n D v_t / sqrt(|v_t|^2 + v_s^2)``.

    See the module docstring for ``D`` and the proof that it dissipates.

    Parameters
    ----------
    v : ndarray, shape (m, dim)
        Velocities of the nodes.
    fn, dfn_dr, dfn_dv : ndarray, shapes (m,), (m, dim), (m, dim)
        Their normal forces per unit length and the gradients in their own position and velocity.
    normal : ndarray, shape (dim,)
        Unit normal of the seabed.
    transverse, axial : float
        ``mu_T`` and ``mu_A``.
    vs : float
        Stick speed.
    chord : ndarray, shape (m, dim), optional
        The segment chord ``d`` that gives the axis (None: isotropic, ``mu_T``).
    tau : float or ndarray (m,)
        The axis' regularisation ``tau``.
    blocks : bool
        False: ``phi`` alone (the force of a diagnostic), the rest ``None``.

    Returns
    -------
    phi : (m, dim)
        Friction per unit length.
    phi_r, phi_v, phi_d : (m, dim, dim)
        Its derivatives in the node's position (through ``f_n``), its velocity and the chord.
    q : (m,)
        Dissipated power per unit length ``-phi . v``.
    q_r, q_v, q_d : (m, dim)
        Its gradients.
    """
    n = np.asarray(normal, dtype=float)
    m_, dim = v.shape
    P = np.eye(dim) - np.outer(n, n)
    vt = v - (v @ n)[:, None] * n
    s = np.sqrt(np.einsum("ij,ij->i", vt, vt) + vs * vs)
    Dv = transverse * vt
    D = np.broadcast_to(transverse * P, (m_, dim, dim)).copy()
    phi_d = np.zeros((m_, dim, dim))
    if chord is not None:
        p = chord - (chord @ n)[:, None] * n
        m = np.einsum("ij,ij->i", p, p) + tau
        beta = np.einsum("ij,ij->i", p, v) / m
        delta = axial - transverse
        Dv = Dv + (delta * beta)[:, None] * p
        if not blocks:
            return -(fn / s)[:, None] * Dv, None, None, None, None, None, None, None
        D += delta * p[:, :, None] * p[:, None, :] / m[:, None, None]
        # d(D v)/dd = delta (beta P + p (v_t - 2 beta p)^T / m)
        phi_d = -(fn * delta / s)[:, None, None] * (
            beta[:, None, None] * P + p[:, :, None] * ((vt - 2 * beta[:, None] * p) / m[:, None])[:, None, :])
    phi = -(fn / s)[:, None] * Dv
    phi_r = -Dv[:, :, None] * (dfn_dr / s[:, None])[:, None, :]
    phi_v = (-Dv[:, :, None] * (dfn_dv / s[:, None])[:, None, :] - (fn / s)[:, None, None] * D
             + (fn / s**3)[:, None, None] * Dv[:, :, None] * vt[:, None, :])
    q = -np.einsum("ij,ij->i", phi, v)
    q_r = -np.einsum("ikq,ik->iq", phi_r, v)
    q_v = -phi - np.einsum("ikq,ik->iq", phi_v, v)
    q_d = -np.einsum("ikq,ik->iq", phi_d, v)
    return phi, phi_r, phi_v, phi_d, q, q_r, q_v, q_d


def contact(r: np.ndarray, v: np.ndarray, normal: np.ndarray, offset: float, k: float, c: float,
            mu: float, vs: float):
    """Seabed force per unit length on every node with isotropic friction, its blocks, stored energy and dissipation.

    The node's own law: the normal contact of :class:`SeabedContact` and the friction law
    (:func:`friction_law`) with equal coefficients, where no axis is needed.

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
    fn, dfn_dr, dfn_dv, energy, q, q_r, q_v = _normal_contact(r, v, n, offset, k, c)
    a = fn[:, None] * n
    a_r = n[None, :, None] * dfn_dr[:, None, :]
    a_v = n[None, :, None] * dfn_dv[:, None, :]
    if mu > 0:
        phi, phi_r, phi_v, _, qf, qf_r, qf_v, _ = friction_law(v, fn, dfn_dr, dfn_dv, n, mu, mu, vs)
        a, a_r, a_v = a + phi, a_r + phi_r, a_v + phi_v
        q, q_r, q_v = q + qf, q_r + qf_r, q_v + qf_v
    return a, a_r, a_v, energy, q, q_r, q_v


class SeabedContact(NodeTerm):
    """The seabed's normal contact on every node: penalty spring and dashpot per unit length (weight = node rest
    lengths). The friction is :class:`SeabedFriction`."""

    name = "seabed"
    varies = False

    def __init__(self, weight: np.ndarray, normal: np.ndarray, offset: float, stiffness: float, damping: float,
                 rest_depth: float = 0.0, s: np.ndarray | None = None) -> None:
        super().__init__(weight)
        # node arc lengths (the touchdown output); from the rest-length shares if not given
        self.s = np.concatenate([[0.0], np.cumsum(2.0 * self.weight[:-1])]) if s is None else np.asarray(s, float)
        self.normal = np.asarray(normal, dtype=float)
        self.offset, self.k, self.c = float(offset), float(stiffness), float(damping)
        self.rest_depth = float(rest_depth)
        n = np.zeros(MAXDIM)
        n[:self.normal.size] = self.normal
        self._prm = np.array([*n, self.offset, self.k, self.c])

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
        return contact(r, v, self.normal, self.offset, self.k, self.c, 0.0, 1.0)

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
def _penetration(y, a, r0, v0, dim, prm):
    """``(delta, v_n)`` of the node whose state starts at ``y[a]`` (the plane's normal and offset lead ``prm``)."""
    rn = 0.0
    vn = 0.0
    for q in range(dim):
        rn += prm[q] * y[a + r0 + q]
        vn += prm[q] * y[a + v0 + q]
    return prm[MAXDIM] - rn, vn


@_jit
def _seabed_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    k, c = prm[MAXDIM + 1], prm[MAXDIM + 2]
    for i in range(w.size):
        delta, vn = _penetration(y, i * p, r0, v0, dim, prm)
        if delta <= 0.0:
            continue
        fn = k * delta - c * vn
        pushing = fn > 0.0
        if not pushing:
            fn = 0.0
        wi = w[i]
        for q in range(dim):
            F[i, q] += wi * fn * prm[q]
        # dissipation: k delta v_n - f_n v_n (the rest of -F.v after the stored energy's rate)
        Q[i] += wi * (k * delta * vn - fn * vn)
        if not jac:
            continue
        on = 1.0 if pushing else 0.0
        for q in range(dim):
            dfn_dr = -k * on * prm[q]
            dfn_dv = -c * on * prm[q]
            Qr[i, q] += wi * (-k * prm[q] * vn - vn * dfn_dr)
            Qv[i, q] += wi * ((k * delta - fn) * prm[q] - vn * dfn_dv)
            for j in range(dim):
                Fr[i, j, q] += wi * prm[j] * dfn_dr
                Fv[i, j, q] += wi * prm[j] * dfn_dv


SeabedContact.kernel = staticmethod(_seabed_kernel)


class SeabedFriction(NeighbourTerm):
    """The seabed's friction (see the module docstring): every segment carries ``h_j / 2`` of its friction to each
    of its nodes, with the segment's axis on the seabed and the node's own normal force and velocity.

    Node ``i``'s force depends on ``r_{i-1}, r_i, r_{i+1}, v_i``; a segment's dissipation is booked on
    its left node (it depends on the segment's two nodes).

    Parameters
    ----------
    lengths : ndarray, shape (N,)
        Segment rest lengths ``h_j``.
    normal, offset, stiffness, damping :
        The plane and the normal law of :class:`SeabedContact` (the friction's ``f_n``).
    transverse, axial : float
        Friction coefficients ``mu_T`` (across the line) and ``mu_A`` (along it).
    stick_speed : float
        ``v_s``.
    """

    name = "seabed_friction"
    varies = False

    def __init__(self, lengths: np.ndarray, normal: np.ndarray, offset: float, stiffness: float, damping: float,
                 transverse: float, axial: float, stick_speed: float) -> None:
        h = np.asarray(lengths, dtype=float)
        w = np.zeros(h.size + 1)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
        super().__init__(w)
        self.h = h
        self.normal = np.asarray(normal, dtype=float)
        self.offset, self.k, self.c = float(offset), float(stiffness), float(damping)
        self.mu_t, self.mu_a, self.vs = float(transverse), float(axial), float(stick_speed)
        self.tau = (AXIS_EPS * h) ** 2
        n = np.zeros(MAXDIM)
        n[:self.normal.size] = self.normal
        self._prm = np.concatenate([n, [self.offset, self.k, self.c, self.mu_t, self.mu_a, self.vs],
                                    self.tau, 0.5 * h])

    def parameters(self, t):
        return self._prm

    def _ends(self, r, v, blocks=True):
        """The friction law at the left and right node of every segment, with the segment's chord."""
        fn, dfn_dr, dfn_dv = _normal_contact(r, v, self.normal, self.offset, self.k, self.c)[:3]
        d = np.diff(r, axis=0)
        law = (self.normal, self.mu_t, self.mu_a, self.vs, d, self.tau, blocks)
        left = friction_law(v[:-1], fn[:-1], dfn_dr[:-1], dfn_dv[:-1], *law)
        right = friction_law(v[1:], fn[1:], dfn_dr[1:], dfn_dv[1:], *law)
        return left, right

    def force(self, t, r, v):
        left, right = self._ends(r, v, blocks=False)
        F = np.zeros_like(r)
        F[:-1] += 0.5 * self.h[:, None] * left[0]
        F[1:] += 0.5 * self.h[:, None] * right[0]
        return F

    def loads(self, t, r, v):
        (phL, phL_r, phL_v, phL_d, qL, qL_r, qL_v, qL_d), (phR, phR_r, phR_v, phR_d, qR, qR_r, _, qR_d) = \
            self._ends(r, v)
        hv, hm = 0.5 * self.h[:, None], 0.5 * self.h[:, None, None]
        out = NodeLoads.zeros(*r.shape)
        out.force[:-1] += hv * phL
        out.force[1:] += hv * phR
        # the chord d = r_{j+1} - r_j: -I at the left node, +I at the right one
        out.force_dr[:-1] += hm * (phL_r - phL_d)
        out.force_dr[1:] += hm * (phR_r + phR_d)
        out.force_dv[:-1] += hm * phL_v
        out.force_dv[1:] += hm * phR_v
        out.dissipation[:-1] = 0.5 * self.h * (qL + qR)
        out.dissipation_dr[:-1] = hv * (qL_r - qL_d - qR_d)
        out.dissipation_dv[:-1] = hv * qL_v
        return out

    def neighbour_loads(self, t, r, v):
        (_, _, _, phL_d, _, _, _, qL_d), (_, _, _, phR_d, _, qR_r, qR_v, qR_d) = self._ends(r, v)
        hv, hm = 0.5 * self.h[:, None], 0.5 * self.h[:, None, None]
        out = NeighbourLoads.zeros(*r.shape)
        out.force_rm[1:] = -hm * phR_d
        out.force_rp[:-1] = hm * phL_d
        out.dissipation_rp[:-1] = hv * (qL_d + qR_r + qR_d)
        out.dissipation_vp[:-1] = hv * qR_v
        return out


@_jit
def _friction_segments(y, idx, prm, jac, F, Q, Fr, Fv, Qr, Qv, Frm, Frp, Qrp, Qvp, own, nb):
    """The friction of every segment on its two nodes (the numpy :meth:`SeabedFriction.loads` and
    :meth:`~SeabedFriction.neighbour_loads`): ``own`` adds the force, dissipation and (with ``jac``) the
    node's own blocks, ``nb`` the blocks in the neighbours."""
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    k, c = prm[MAXDIM + 1], prm[MAXDIM + 2]
    mut, mua, vs = prm[MAXDIM + 3], prm[MAXDIM + 4], prm[MAXDIM + 5]
    N = (prm.size - MAXDIM - 6) // 2
    t0, h0 = MAXDIM + 6, MAXDIM + 6 + N
    dl = mua - mut
    pp = np.zeros(MAXDIM)
    vt = np.zeros(MAXDIM)
    Dv = np.zeros(MAXDIM)
    phi = np.zeros(MAXDIM)
    qr = np.zeros(MAXDIM)
    qv = np.zeros(MAXDIM)
    qd = np.zeros(MAXDIM)
    phr = np.zeros((MAXDIM, MAXDIM))
    phv = np.zeros((MAXDIM, MAXDIM))
    phd = np.zeros((MAXDIM, MAXDIM))
    for j in range(N):
        a, b = j * p, (j + 1) * p
        dn = 0.0
        for x in range(dim):
            dn += prm[x] * (y[b + r0 + x] - y[a + r0 + x])
        m = prm[t0 + j]
        for x in range(dim):
            pp[x] = y[b + r0 + x] - y[a + r0 + x] - dn * prm[x]
            m += pp[x] * pp[x]
        h = prm[h0 + j]
        for end in range(2):
            e = j + end
            base = e * p
            delta, vn = _penetration(y, base, r0, v0, dim, prm)
            if delta <= 0.0:
                continue
            fn = k * delta - c * vn
            if fn <= 0.0:  # not pushing: no friction, and none of its derivatives
                continue
            q2 = 0.0
            pv = 0.0
            for x in range(dim):
                vt[x] = y[base + v0 + x] - vn * prm[x]
                q2 += vt[x] * vt[x]
                pv += pp[x] * y[base + v0 + x]
            s = math.sqrt(q2 + vs * vs)
            beta = pv / m
            vdv = 0.0
            for x in range(dim):
                Dv[x] = mut * vt[x] + dl * beta * pp[x]
                phi[x] = -fn * Dv[x] / s
                vdv += Dv[x] * y[base + v0 + x]
            if own:
                for x in range(dim):
                    F[e, x] += h * phi[x]
                Q[j] += h * fn * vdv / s
            if not (jac or nb):
                continue
            for x in range(dim):
                for z in range(dim):
                    proj = (1.0 if x == z else 0.0) - prm[x] * prm[z]
                    Dxz = mut * proj + dl * pp[x] * pp[z] / m
                    phr[x, z] = Dv[x] * k * prm[z] / s
                    phv[x, z] = Dv[x] * c * prm[z] / s - fn * Dxz / s + fn * Dv[x] * vt[z] / (s * s * s)
                    phd[x, z] = -(fn * dl / s) * (beta * proj + pp[x] * (vt[z] - 2.0 * beta * pp[z]) / m)
            for z in range(dim):
                qr[z] = 0.0
                qv[z] = -phi[z]
                qd[z] = 0.0
                for x in range(dim):
                    vx = y[base + v0 + x]
                    qr[z] -= phr[x, z] * vx
                    qv[z] -= phv[x, z] * vx
                    qd[z] -= phd[x, z] * vx
            sign = -1.0 if end == 0 else 1.0
            if own and jac:
                for x in range(dim):
                    for z in range(dim):
                        Fr[e, x, z] += h * (phr[x, z] + sign * phd[x, z])
                        Fv[e, x, z] += h * phv[x, z]
                for z in range(dim):
                    if end == 0:
                        Qr[j, z] += h * (qr[z] - qd[z])
                        Qv[j, z] += h * qv[z]
                    else:
                        Qr[j, z] -= h * qd[z]
            if nb:
                for x in range(dim):
                    for z in range(dim):
                        if end == 0:
                            Frp[j, x, z] += h * phd[x, z]
                        else:
                            Frm[j + 1, x, z] -= h * phd[x, z]
                for z in range(dim):
                    if end == 0:
                        Qrp[j, z] += h * qd[z]
                    else:
                        Qrp[j, z] += h * (qr[z] + qd[z])
                        Qvp[j, z] += h * qv[z]


@_jit
def _friction_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    _friction_segments(y, idx, prm, jac, F, Q, Fr, Fv, Qr, Qv, Fr, Fr, Qr, Qr, True, False)


@_jit
def _friction_neighbour_kernel(y, idx, w, prm, Frm, Frp, Prp, Pvp, Qrp, Qvp):
    _friction_segments(y, idx, prm, True, Prp, w, Frm, Frm, Qrp, Qrp, Frm, Frp, Qrp, Qvp, False, True)


SeabedFriction.kernel = staticmethod(_friction_kernel)
SeabedFriction.neighbour_kernel = staticmethod(_friction_neighbour_kernel)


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
    """The ``[seabed]`` of a validated case as terms (node rest lengths ``length``, node arc lengths ``s``): the
    contact, and the friction if any; none without a seabed."""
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
    terms = [SeabedContact(length, normal, offset, d.stiffness, d.damping,
                           rest_depth=max(submerged * float(normal[-1]), 0.0) / d.stiffness, s=s)]
    mu_t, mu_a = bed.friction, bed.axial
    if mu_t > 0 or mu_a > 0:  # frictionless: no term (nothing to compute)
        lengths = np.diff(s) if s is not None else 2.0 * np.asarray(length)[:-1]  # as SeabedContact's s
        terms.append(SeabedFriction(lengths, normal, offset, d.stiffness, d.damping, mu_t, mu_a, d.stick_speed))
    return terms
