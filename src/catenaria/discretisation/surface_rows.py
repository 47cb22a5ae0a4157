"""Strings on surfaces: the per-node constraint rows of ``[[surfaces]]``, as one add-on to the chain.

Every surface ``k`` is a quadric ``g_k(r) = r.A r + b.r + c``
(:mod:`catenaria.physics.surfaces`) with the gradient ``G_k = 2 A r + b``
and the constant Hessian ``H_k = 2 A``. A free node ``i`` on surface ``k``
carries two multipliers (:mod:`.layout`): ``nu_ik``, whose reaction
``nu_ik G_k(r_i)`` holds the velocity-level constraint, and ``eta_ik``,
the Gear-Gupta-Leimkuhler multiplier that keeps the position on the
surface (stabilised index 2, as the length constraint of :mod:`.constraint`)::

    r_i' - v_i - [length GGL term] - sum_k eta_ik G_k(r_i)           = 0
    m_i v_i' - F_i - ext_i - sum_k (nu_ik G_k(r_i) + f_ik)           = 0
    g_k(r_i) = 0            (eta_ik row)
    G_k(r_i) . v_i = 0      (nu_ik row)
    D_i' - ... - sum_k q_ik = 0

A node the surface does not hold (a held end, a node off a unilateral
surface) has the rows ``nu_ik = 0``, ``eta_ik = 0``. Every row is
node-local, so the Jacobian keeps its block-tridiagonal band.

Friction (capstan): regularised Coulomb on the tangential velocity
``v_t = (I - n n^T) v`` (``n = G / |G|``), the seabed's law
(:mod:`catenaria.physics.seabed`) with the normal reaction
``N = |nu| |G|`` as its normal force::

    f = -mu N v_t / s,   s = sqrt(|v_t|^2 + v_s^2),   q = -f . v = mu N |v_t|^2 / s >= 0

booked in the ``D`` rows. The reaction does no work (``G . v = 0``), so
``kinetic + elastic + gravity + dissipated - work`` stays constant.

``side = "outside"`` (``g >= 0``) is an active set: which nodes a surface
holds is :attr:`SurfaceRows.active`, chosen at a consistent start
(:meth:`SurfaceRows.select`) and switched by the integrator's root
functions (:meth:`SurfaceRows.events`): a held node leaves when its
reaction would pull (``nu`` falls through 0), a free one joins when it
reaches the surface (``g`` falls through ``-CONTACT_SLACK l``; the impact
is inelastic, the normal velocity is removed and its kinetic energy booked
as dissipated).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverFailure
from ..jit import AVAILABLE, MAXDIM
from ..jit import jit as _jit
from ..physics.surfaces import Surface, reaction_outputs
from .constraint import length_gradient

#: a node off a unilateral surface joins it when g falls below -CONTACT_SLACK l (the root function's
#: offset: a node released at g = -round-off must still see the crossing)
CONTACT_SLACK = 1e-10
#: relative defect of the projection (|g| against l; sum L - l against l)
PROJECTION_TOLERANCE = 1e-14
#: smoothing length of the position projection's metric, relative to l (see SurfaceRows.project_positions)
SMOOTHING = 0.1
#: relative size of a velocity-constraint violation a restart does not project (as the length's)
VELOCITY_TOLERANCE = 1e-12


class SurfaceRows:
    """The rows of ``K`` surfaces on a chain of ``nodes`` nodes.

    Parameters
    ----------
    surfaces : sequence of Surface
        The constraint surfaces, in order (slot ``k`` of :class:`.layout.StateLayout`).
    free : ndarray of bool, shape (nodes,)
        Nodes free to move (held ends carry no surface rows).
    length : float
        The string length: the scale of the tolerances.
    """

    def __init__(self, surfaces: tuple[Surface, ...], free: np.ndarray, length: float) -> None:
        self.surfaces = tuple(surfaces)
        self.K = len(self.surfaces)
        self.free = np.asarray(free, bool)
        self.scale = float(length)
        self.unilateral = np.array([s.side == "outside" for s in self.surfaces], bool)
        #: (nodes, K): which node each surface holds; bilateral: every free node; unilateral: chosen at the start
        self.active = np.repeat(self.free[:, None], self.K, axis=1) & ~self.unilateral[None, :]
        self._slots = None
        d = self.surfaces[0].dim if self.surfaces else 2
        self.A = np.ascontiguousarray([s.A for s in self.surfaces], dtype=float).reshape(self.K, d, d)
        self.b = np.ascontiguousarray([s.b for s in self.surfaces], dtype=float).reshape(self.K, d)
        self.c = np.array([s.c for s in self.surfaces], dtype=float)
        self.mu = np.array([s.friction for s in self.surfaces], dtype=float)
        self.vs = np.array([s.stick_speed for s in self.surfaces], dtype=float)

    # ------------------------------------------------------------ geometry
    def values(self, r: np.ndarray) -> np.ndarray:
        """``g_k(r_i)``, shape (nodes, K)."""
        return np.stack([s.value(r) for s in self.surfaces], axis=1)

    def gradients(self, r: np.ndarray) -> np.ndarray:
        """``G_k(r_i)``, shape (nodes, K, dim)."""
        return np.stack([s.gradient(r) for s in self.surfaces], axis=1)

    def defect(self, r: np.ndarray) -> float:
        """Largest ``|g|`` over the nodes a surface holds (0 if it holds none)."""
        g = np.abs(self.values(r))[self.active]
        return float(np.max(g)) if g.size else 0.0

    # ------------------------------------------------------------ friction
    def friction(self, r: np.ndarray, v: np.ndarray, nu: np.ndarray, jac: bool = False):
        """Friction force, its dissipation and (``jac``) their derivatives, per node (numpy reference).

        Returns ``f (n, dim)``, ``q (n,)`` and with ``jac`` the blocks
        ``f_r, f_v (n, dim, dim)``, ``f_nu (n, K, dim)``, ``q_r, q_v (n, dim)``, ``q_nu (n, K)``.
        """
        n_, dim = r.shape
        f, q = np.zeros((n_, dim)), np.zeros(n_)
        if jac:
            f_r, f_v = np.zeros((n_, dim, dim)), np.zeros((n_, dim, dim))
            f_nu, q_r, q_v, q_nu = np.zeros((n_, self.K, dim)), np.zeros((n_, dim)), np.zeros((n_, dim)), \
                np.zeros((n_, self.K))
        eye = np.eye(dim)
        for k, surf in enumerate(self.surfaces):
            if surf.friction == 0.0:
                continue
            on = self.active[:, k]
            G = surf.gradient(r)
            gn = np.linalg.norm(G, axis=1)
            nrm = G / gn[:, None]
            vn = np.einsum("ij,ij->i", v, nrm)
            vt = v - vn[:, None] * nrm
            q2 = np.einsum("ij,ij->i", vt, vt)
            s = np.sqrt(q2 + surf.stick_speed**2)
            u = vt / s[:, None]
            mu = surf.friction
            nk = np.where(on, nu[:, k], 0.0)
            c = mu * np.abs(nk) * gn
            w = q2 / s
            f -= c[:, None] * u
            q += c * w
            if not jac:
                continue
            H = surf.hessian
            P = eye - nrm[:, :, None] * nrm[:, None, :]
            # d v_t / d r = -(n v^T + (n.v) I) P H / |G|
            PH = P @ H / gn[:, None, None]
            dvt_dr = -(nrm[:, :, None] * v[:, None, :] + vn[:, None, None] * eye) @ PH
            Iu = (eye - u[:, :, None] * u[:, None, :]) / s[:, None, None]
            nH = nrm @ H  # d|G|/dr
            sg = np.sign(nk) * on
            f_r -= (mu * np.abs(nk))[:, None, None] * u[:, :, None] * nH[:, None, :] \
                + c[:, None, None] * (Iu @ dvt_dr)
            f_v -= c[:, None, None] * (P - u[:, :, None] * u[:, None, :]) / s[:, None, None]
            f_nu[:, k] -= (mu * sg * gn)[:, None] * u
            dw = vt * (2.0 / s - q2 / s**3)[:, None]
            q_v += c[:, None] * dw
            q_r += (mu * np.abs(nk) * w)[:, None] * nH + c[:, None] * np.einsum("ij,ijk->ik", dw, dvt_dr)
            q_nu[:, k] += mu * sg * gn * w
        if jac:
            return f, q, f_r, f_v, f_nu, q_r, q_v, q_nu
        return f, q

    # ------------------------------------------------------------ rows (numpy reference)
    def residual(self, lay, B: np.ndarray, R: np.ndarray) -> None:
        """Add the surfaces' terms to the ``r, v, D`` rows of ``R`` and write the ``nu, eta`` rows."""
        r, v = B[:, lay.r], B[:, lay.v]
        nu = np.stack([B[:, lay.nu(k)] for k in range(self.K)], axis=1)
        for k, surf in enumerate(self.surfaces):
            on = self.active[:, k]
            G = surf.gradient(r)
            eta = np.where(on, B[:, lay.eta(k)], 0.0)
            R[:, lay.r] -= eta[:, None] * G
            R[:, lay.v] -= np.where(on, nu[:, k], 0.0)[:, None] * G
            R[:, lay.nu(k)] = np.where(on, np.einsum("ij,ij->i", G, v), nu[:, k])
            R[:, lay.eta(k)] = np.where(on, surf.value(r), B[:, lay.eta(k)])
        if self.mu.any():
            f, q = self.friction(r, v, nu)
            R[:, lay.v] -= f
            R[:, lay.D] -= q

    def jacobian(self, lay, B: np.ndarray, J: np.ndarray) -> None:
        """Add the surfaces' blocks (all in the node's own block ``J[:, 1]``)."""
        r, v = B[:, lay.r], B[:, lay.v]
        rs, vs = lay.r, lay.v
        nu = np.stack([B[:, lay.nu(k)] for k in range(self.K)], axis=1)
        for k, surf in enumerate(self.surfaces):
            on = self.active[:, k]
            onf = on.astype(float)
            G = surf.gradient(r) * onf[:, None]
            H = surf.hessian
            eta = B[:, lay.eta(k)] * onf
            nk = nu[:, k] * onf
            J[:, 1, rs, rs] -= eta[:, None, None] * H
            J[:, 1, rs, lay.eta(k)] -= G
            J[:, 1, vs, rs] -= nk[:, None, None] * H
            J[:, 1, vs, lay.nu(k)] -= G
            J[:, 1, lay.nu(k), rs] = (v @ H) * onf[:, None]
            J[:, 1, lay.nu(k), vs] = G
            J[:, 1, lay.nu(k), lay.nu(k)] = 1.0 - onf
            J[:, 1, lay.eta(k), rs] = G
            J[:, 1, lay.eta(k), lay.eta(k)] = 1.0 - onf
        if self.mu.any():
            _, _, f_r, f_v, f_nu, q_r, q_v, q_nu = self.friction(r, v, nu, jac=True)
            J[:, 1, vs, rs] -= f_r
            J[:, 1, vs, vs] -= f_v
            J[:, 1, lay.D, rs] -= q_r
            J[:, 1, lay.D, vs] -= q_v
            for k in range(self.K):
                J[:, 1, vs, lay.nu(k)] -= f_nu[:, k]
                J[:, 1, lay.D, lay.nu(k)] -= q_nu[:, k]

    # ------------------------------------------------------------ rows (compiled)
    def kernel_arrays(self, lay) -> tuple:
        """What :func:`surface_residual` / :func:`surface_jacobian` read besides ``y``.

        ``active`` is passed as it is: the events switch it in place between calls.
        """
        if self._slots is None:
            self._slots = np.array([[lay.nu(k), lay.eta(k)] for k in range(self.K)], dtype=np.int64).reshape(self.K, 2)
        return (self._slots, self.A, self.b, self.c, self.mu, self.vs, self.active)

    # ------------------------------------------------------------ consistent start
    @staticmethod
    def _split(rows: list) -> tuple[np.ndarray, np.ndarray, bool]:
        """Nodes and surfaces of the ``(i, k)`` rows, and whether the length row (``None``, last) is there."""
        keys = rows[:-1] if rows and rows[-1] is None else rows
        pairs = np.array(keys, dtype=np.int64).reshape(len(keys), 2)
        return pairs[:, 0], pairs[:, 1], len(keys) < len(rows)

    def _constraint_matrix(self, chain, r: np.ndarray, rows: list) -> sp.csr_matrix:
        """Rows of ``d c / d r`` (``(i, k)`` surface rows, ``None`` the length row), ``(len(rows), nodes*dim)``."""
        dim = r.shape[1]
        I, K, length = self._split(rows)
        m = I.size
        data = [self.gradients(r)[I, K].ravel()] if m else []
        ii = [np.repeat(np.arange(m), dim)]
        jj = [(I[:, None] * dim + np.arange(dim)[None, :]).ravel()]
        if length:
            data.append(length_gradient(chain.segments(r, np.zeros_like(r)).e).ravel())
            ii.append(np.full(r.size, m))
            jj.append(np.arange(r.size))
        return sp.csr_matrix((np.concatenate(data), (np.concatenate(ii), np.concatenate(jj))),
                             shape=(len(rows), r.size))

    def _rows(self, chain) -> list:
        rows = [(int(i), int(k)) for i, k in zip(*np.nonzero(self.active))]
        return rows + ([None] if chain.redistribution else [])

    def project_positions(self, chain, r: np.ndarray) -> np.ndarray:
        """Positions on every held surface (and on ``sum L = l``) near ``r``.

        Gauss-Newton on the constraints ``c(r) = 0`` (the surfaces' node-local
        rows and the length's dense one, jointly), each step the least change
        in the smoothed mass metric ``m (|dr|^2 + ell^2 |dr_s|^2)``,
        ``ell = SMOOTHING l``, from its sparse KKT system, with a backtracking
        line search on ``|c|``. The mass metric alone fixes a length defect
        along the discrete curvature, node by node: on a fine mesh its steps
        are rough and Gauss-Newton crawls (a 5 % defect at N = 256 did not
        converge in 200 steps); the smoothed steps converge in ~4 at every N.

        Raises
        ------
        SolverFailure
            Newton does not reach the constraints (the string cannot lie on its surfaces).
        """
        r = np.array(r, float)
        rows = self._rows(chain)
        if not rows:
            return r
        n, dim = r.shape
        free = np.flatnonzero(np.repeat(chain.free_nodes > 0, dim))
        h = float(np.mean(chain.h))
        lap = sp.diags([2.0 * np.ones(n), -np.ones(n - 1), -np.ones(n - 1)], [0, -1, 1])
        metric = sp.diags(chain.mass) + (SMOOTHING * self.scale / h) ** 2 * float(np.mean(chain.mass)) * lap
        metric = sp.kron(metric, sp.eye(dim)).tocsr()[free][:, free]
        c = self._constraint_values(chain, r, rows)
        for _ in range(100):
            if np.max(np.abs(c)) <= PROJECTION_TOLERANCE * self.scale:
                return r
            C = self._constraint_matrix(chain, r, rows).tocsc()[:, free]
            kkt = sp.bmat([[metric, C.T], [C, None]]).tocsc()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", spla.MatrixRankWarning)
                    solution = spla.spsolve(kkt, np.concatenate([np.zeros(free.size), c]))
            except (RuntimeError, spla.MatrixRankWarning) as err:
                raise SolverFailure(f"surfaces: the string cannot be put on its surfaces: their constraints are "
                                    f"dependent at its nodes ({err})") from err
            step = np.zeros(r.size)
            step[free] = solution[:free.size]
            step = step.reshape(r.shape)
            if not np.all(np.isfinite(step)):
                break
            if np.max(np.abs(step)) <= 8 * np.finfo(float).eps * max(float(np.max(np.abs(r))), self.scale):
                return r  # at round-off (a sum of many lengths is not known closer than ~N eps l)
            norm, alpha = float(np.linalg.norm(c)), 1.0
            while True:
                trial = r - alpha * step
                c_trial = self._constraint_values(chain, trial, rows)
                if float(np.linalg.norm(c_trial)) < (1.0 - 1e-4 * alpha) * norm or alpha < 1e-8:
                    break
                alpha *= 0.5
            if alpha < 1e-8:  # no descent left: round-off, or no point meets the constraints
                break
            r, c = trial, c_trial
        if np.max(np.abs(c)) <= 1e-9 * self.scale:  # Newton stalled at round-off of a curved surface
            return r
        worst = rows[int(np.argmax(np.abs(c)))]
        where = "the length constraint" if worst is None else \
            f"{self.surfaces[worst[1]].name} at node {worst[0]} (s = {chain.s[worst[0]]:.6g})"
        raise SolverFailure(f"surfaces: the string cannot be put on its surfaces: {where} keeps a defect "
                            f"{np.max(np.abs(c)):.3g} (the held ends, the length and the surfaces are incompatible)")

    def _constraint_values(self, chain, r, rows) -> np.ndarray:
        I, K, length = self._split(rows)
        out = self.values(r)[I, K] if I.size else np.empty(0)
        if length:
            out = np.append(out, float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))) - chain.length)
        return out

    def project_velocity(self, chain, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Mass-weighted least change of the free velocities that meets every velocity constraint."""
        rows = self._rows(chain)
        if not rows:
            return v
        C = self._constraint_matrix(chain, r, rows)
        cv = C @ v.ravel()
        scale = float(np.max(np.abs(C).multiply(np.abs(v.ravel())[None, :]).sum(axis=1))) if v.any() else 0.0
        if not np.any(cv) or np.max(np.abs(cv)) <= VELOCITY_TOLERANCE * scale:
            return v
        w = np.repeat(chain.free_nodes / chain.mass, r.shape[1])
        S = (C.multiply(w[None, :]) @ C.T).tocsc()
        lam = spla.spsolve(S, cv) if S.shape[0] > 1 else cv / S.toarray()[0]
        return v - (w * (C.T @ np.atleast_1d(lam))).reshape(v.shape)

    def multipliers(self, chain, t: float, r: np.ndarray, v: np.ndarray, force: np.ndarray):
        """``nu`` from the acceleration-level constraints ``G . a + v.H.v = 0`` at every held node.

        ``force`` is the net force without the surfaces (internal, terms,
        end loads). Node by node a ``K x K`` system in the mass metric; the
        friction (which depends on ``|nu|``) by fixed-point iteration.
        Returns ``(nu (nodes, K), reaction force (nodes, dim))``.
        """
        n_, dim = r.shape
        nu = np.zeros((n_, self.K))
        if not self.active.any():
            return nu, np.zeros_like(r)
        Minv = np.linalg.inv(chain.mass_matrices(r))
        G = self.gradients(r)  # (n, K, dim)
        curv = np.stack([np.einsum("ij,jk,ik->i", v, s.hessian, v) for s in self.surfaces], axis=1)
        nodes = np.nonzero(self.active.any(axis=1))[0]
        for _ in range(100):
            fric = self.friction(r, v, nu)[0] if self.mu.any() else 0.0
            f = force + fric
            new = np.zeros_like(nu)
            for i in nodes:
                ks = np.nonzero(self.active[i])[0]
                Gi = G[i, ks]
                S = Gi @ Minv[i] @ Gi.T
                new[i, ks] = np.linalg.solve(S, -(Gi @ Minv[i] @ f[i] + curv[i, ks]))
            change = float(np.max(np.abs(new - nu)))
            nu = new
            if not self.mu.any() or change <= 1e-14 * max(float(np.max(np.abs(nu))), 1e-300):
                break
        fric = self.friction(r, v, nu)[0] if self.mu.any() else 0.0
        return nu, np.einsum("ik,ikd->id", nu, G) + fric

    def select(self, chain, t: float, r: np.ndarray, v: np.ndarray, theta, join: bool,
               keep_off: np.ndarray | None = None) -> None:
        """Choose the nodes the unilateral surfaces hold, for a consistent start.

        ``join``: every free node on or inside a unilateral surface that is
        not leaving it (``g <= CONTACT_SLACK l`` and ``G . v <= 0``) joins,
        but those of ``keep_off`` (``(nodes, K)``: the nodes an event just let
        go). Two nodes that reach the surface at one instant give one root:
        the second is past its crossing when the integrator restarts, and
        would go through the surface unseen if it did not join here.
        Without ``join`` (once the velocities are tangent): every held node
        whose reaction would pull (``nu < 0``) leaves, the most pulling
        first, until none pulls.
        """
        if not self.unilateral.any():
            return
        if join:
            g, G = self.values(r), self.gradients(r)
            vn = np.einsum("ikd,id->ik", G, v)
            joins = (g <= CONTACT_SLACK * self.scale) & ((vn <= 0.0) | (g < 0.0)) & self.free[:, None]
            if keep_off is not None:
                joins &= ~keep_off
            self.active[:, self.unilateral] |= joins[:, self.unilateral]
            return  # the pulling ones leave after the velocities are projected (a second call)
        for _ in range(self.active.sum() + 1):
            nu = chain.surface_multipliers(t, r, v, theta)
            pulling = self.active & self.unilateral[None, :] & (nu < 0.0)
            if not pulling.any():
                return
            worst = np.unravel_index(np.argmin(np.where(pulling, nu, np.inf)), nu.shape)
            self.active[worst] = False

    def events(self, lay, y: np.ndarray, out: np.ndarray) -> None:
        """Root functions of the unilateral surfaces, one per (free node, unilateral surface), into ``out``.

        A held node: ``nu`` (falls through 0: it would pull, it leaves); a
        node off the surface: ``g + CONTACT_SLACK l`` (falls through 0: it
        reaches the surface).
        """
        B = lay.blocks(y)
        r = B[:, lay.r]
        m = 0
        for k in np.nonzero(self.unilateral)[0]:
            g = self.surfaces[k].value(r[self.free]) + CONTACT_SLACK * self.scale
            nu = B[self.free, lay.nu(k)]
            on = self.active[self.free, k]
            out[m:m + g.size] = np.where(on, nu, g)
            m += g.size

    def event_nodes(self) -> list[tuple[int, int]]:
        """``(node, surface)`` of every root function of :meth:`events`, in order."""
        return [(int(i), int(k)) for k in np.nonzero(self.unilateral)[0] for i in np.nonzero(self.free)[0]]

    def outputs(self, lay, B: np.ndarray) -> dict:
        """``normal_reaction`` per node (N, positive pushing out along ``grad g``) and ``surface_defect``."""
        nu = np.stack([B[:, lay.nu(k)] for k in range(self.K)], axis=1)
        return reaction_outputs(self.surfaces, B[:, lay.r], nu, self.active)


@_jit
def _friction_node(r, v, nu, A, b, mu, vs, dim, jac, f, fr, fv, fnu, qr, qv):
    """One node's friction on one surface: adds ``f`` (and with ``jac`` its blocks); returns ``(q, q_nu)``.

    The same expressions as :meth:`SurfaceRows.friction`.
    """
    G = np.zeros(MAXDIM)
    nrm = np.zeros(MAXDIM)
    vt = np.zeros(MAXDIM)
    gg = 0.0
    for c in range(dim):
        s = b[c]
        for q in range(dim):
            s += 2.0 * A[c, q] * r[q]
        G[c] = s
        gg += s * s
    gn = math.sqrt(gg)
    vn = 0.0
    for c in range(dim):
        nrm[c] = G[c] / gn
        vn += v[c] * nrm[c]
    q2 = 0.0
    for c in range(dim):
        vt[c] = v[c] - vn * nrm[c]
        q2 += vt[c] * vt[c]
    s = math.sqrt(q2 + vs * vs)
    anu = abs(nu)
    cc = mu * anu * gn
    w = q2 / s
    for c in range(dim):
        f[c] -= cc * vt[c] / s
    sg = 0.0 if nu == 0.0 else (1.0 if nu > 0.0 else -1.0)
    if not jac:
        return cc * w, mu * sg * gn * w
    # PH = (I - n n^T) H / |G|, dvt/dr = -(n v^T + vn I) PH, nH = n^T H
    PH = np.zeros((MAXDIM, MAXDIM))
    nH = np.zeros(MAXDIM)
    for c in range(dim):
        for q in range(dim):
            h = 0.0
            for j in range(dim):
                P = (1.0 if c == j else 0.0) - nrm[c] * nrm[j]
                h += P * 2.0 * A[j, q]
            PH[c, q] = h / gn
            nH[q] += nrm[c] * 2.0 * A[c, q]
    dvt = np.zeros((MAXDIM, MAXDIM))
    for c in range(dim):
        for q in range(dim):
            t = 0.0
            for j in range(dim):
                t += (nrm[c] * v[j] + (vn if c == j else 0.0)) * PH[j, q]
            dvt[c, q] = -t
    for c in range(dim):
        u_c = vt[c] / s
        fnu[c] -= mu * sg * gn * u_c
        dw = vt[c] * (2.0 / s - q2 / (s * s * s))
        qv[c] += cc * dw
        for q in range(dim):
            u_q = vt[q] / s
            iu = 0.0
            for j in range(dim):
                iu += ((1.0 if c == j else 0.0) - u_c * vt[j] / s) * dvt[j, q]
            fr[c, q] -= mu * anu * u_c * nH[q] + cc * iu / s
            P = (1.0 if c == q else 0.0) - nrm[c] * nrm[q]
            fv[c, q] -= cc * (P - u_c * u_q) / s
    for q in range(dim):
        t = 0.0
        for c in range(dim):
            t += vt[c] * (2.0 / s - q2 / (s * s * s)) * dvt[c, q]
        qr[q] += mu * anu * w * nH[q] + cc * t
    return cc * w, mu * sg * gn * w


@_jit
def surface_residual(y, res, idx, slots, A, b, c, mu, vs, active):
    """The surfaces' rows on top of the compiled residual (:meth:`SurfaceRows.residual`)."""
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    n = active.shape[0]
    K = slots.shape[0]
    f = np.zeros(MAXDIM)
    dummy2 = np.zeros((MAXDIM, MAXDIM))
    dummy1 = np.zeros(MAXDIM)
    for i in range(n):
        a = i * p
        for k in range(K):
            inu, ieta = a + slots[k, 0], a + slots[k, 1]
            if not active[i, k]:
                res[inu] = y[inu]
                res[ieta] = y[ieta]
                continue
            nu, eta = y[inu], y[ieta]
            gv = 0.0
            gval = c[k]
            for q in range(dim):
                G = b[k, q]
                rq = y[a + r0 + q]
                gval += b[k, q] * rq
                for j in range(dim):
                    G += 2.0 * A[k, q, j] * y[a + r0 + j]
                    gval += rq * A[k, q, j] * y[a + r0 + j]
                res[a + r0 + q] -= eta * G
                res[a + v0 + q] -= nu * G
                gv += G * y[a + v0 + q]
            res[inu] = gv
            res[ieta] = gval
            if mu[k] != 0.0:
                for q in range(dim):
                    f[q] = 0.0
                qd, _ = _friction_node(y[a + r0:a + r0 + dim], y[a + v0:a + v0 + dim], nu, A[k], b[k], mu[k],
                                       vs[k], dim, False, f, dummy2, dummy2, dummy1, dummy1, dummy1)
                for q in range(dim):
                    res[a + v0 + q] -= f[q]
                res[a + iD] -= qd


@_jit
def surface_jacobian(J, y, idx, slots, A, b, mu, vs, active):
    """The surfaces' blocks on top of the compiled Jacobian (:meth:`SurfaceRows.jacobian`)."""
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    n = active.shape[0]
    K = slots.shape[0]
    f = np.zeros(MAXDIM)
    fr = np.zeros((MAXDIM, MAXDIM))
    fv = np.zeros((MAXDIM, MAXDIM))
    fnu = np.zeros(MAXDIM)
    qr = np.zeros(MAXDIM)
    qv = np.zeros(MAXDIM)
    for i in range(n):
        a = i * p
        for k in range(K):
            inu, ieta = slots[k, 0], slots[k, 1]
            if not active[i, k]:
                J[i, 1, inu, inu] = 1.0
                J[i, 1, ieta, ieta] = 1.0
                continue
            nu, eta = y[a + inu], y[a + ieta]
            for q in range(dim):
                G = b[k, q]
                Hv = 0.0
                for j in range(dim):
                    H = 2.0 * A[k, q, j]
                    G += H * y[a + r0 + j]
                    Hv += H * y[a + v0 + j]
                    J[i, 1, r0 + q, r0 + j] -= eta * H
                    J[i, 1, v0 + q, r0 + j] -= nu * H
                J[i, 1, r0 + q, ieta] -= G
                J[i, 1, v0 + q, inu] -= G
                J[i, 1, inu, r0 + q] = Hv
                J[i, 1, inu, v0 + q] = G
                J[i, 1, ieta, r0 + q] = G
            if mu[k] != 0.0:
                for q in range(dim):
                    f[q] = 0.0
                    fnu[q] = 0.0
                    qr[q] = 0.0
                    qv[q] = 0.0
                    for j in range(dim):
                        fr[q, j] = 0.0
                        fv[q, j] = 0.0
                _, qnu = _friction_node(y[a + r0:a + r0 + dim], y[a + v0:a + v0 + dim], nu, A[k], b[k], mu[k],
                                        vs[k], dim, True, f, fr, fv, fnu, qr, qv)
                for q in range(dim):
                    J[i, 1, v0 + q, inu] -= fnu[q]
                    J[i, 1, iD, r0 + q] -= qr[q]
                    J[i, 1, iD, v0 + q] -= qv[q]
                    for j in range(dim):
                        J[i, 1, v0 + q, r0 + j] -= fr[q, j]
                        J[i, 1, v0 + q, v0 + j] -= fv[q, j]
                J[i, 1, iD, inu] -= qnu


def surface_rows_from_case(case, free: np.ndarray) -> SurfaceRows | None:
    """The ``[[surfaces]]`` of a case as the chain's add-on (None without surfaces)."""
    from ..physics.surfaces import surfaces_from_case

    surfaces = surfaces_from_case(case)
    return SurfaceRows(surfaces, free, case.string.length) if surfaces else None


def _warm_up() -> None:
    """Load (the first time ever: compile) the surface kernels with the chain's argument types, at import.

    As :func:`.kernels._warm_up`: a run's first residual is then as fast as its others.
    """
    from types import SimpleNamespace

    from .kernels import layout_index

    idx = layout_index(SimpleNamespace(per_node=8, dim=2, r=slice(0, 2), v=slice(2, 4), D=4, W=5,
                                       redistribution=False))
    y = np.zeros(3 * 8)
    y[8::8] = np.arange(1, 3)
    slots = np.array([[6, 7]], dtype=np.int64)
    A, b = np.eye(2)[None] * 0.5, np.zeros((1, 2))
    c, mu, vs = np.array([-0.5]), np.array([0.1]), np.array([1e-3])
    active = np.ones((3, 1), dtype=np.bool_)
    surface_residual(y, np.zeros_like(y), idx, slots, A, b, c, mu, vs, active)
    surface_jacobian(np.zeros((3, 3, 8, 8)), y, idx, slots, A, b, mu, vs, active)


if AVAILABLE:
    _warm_up()
