"""The method-of-lines chain: residual ``F(t, y, y') = 0`` and its analytic Jacobian.

Discretisation (the paper's discrete chain, eq 1-9): ``N`` segments of rest
length ``h = l / N`` between nodes ``i = 0..N``; node masses ``m_i = lam h``
(half at the two end nodes); segment ``j`` joins nodes ``j`` and ``j+1``
with length ``L_j``, unit vector ``e_j``, stretch ``lam_j = L_j / h`` and
tension ``T_j`` from :class:`~catenaria.models.StringLaw`. This is a
consistent second-order scheme for eq 9: settled states differ from the
closed forms by O(h^2), free and forced ends included.

Equations per node (``F_i = T_i e_i - T_{i-1} e_{i-1}``)::

    free node   r_i' - v_i - mu_i (e_{i-1} - e_i)          = 0
                m_i v_i' - F_i + m_i g(t) e_z + c m_i v_i - P_i(t) = 0
    held node   r_i - p(t) = 0,    v_i - p'(t) = 0          (algebraic)
    all nodes   D_i' - c m_i |v_i|^2 - SE tau h (d lam_i/dt)^2 = 0
                W_i' - (external power at node i)           = 0

``P_i`` is the applied force at a forced end. ``D`` and ``W`` accumulate
the dissipated energy and the work of the external agents (end forces,
moving supports through their reactions, a gravity ramp ``g'(t) m z``), so
that ``kinetic + elastic + gravitational + dissipated - work`` is constant.

Redistribution model (GGL stabilised index-2 form; ``Theta`` enters the
tension, ``T_j = SE (lam_j - 1 - Theta_j)``)::

    sigma_0 = 0,  sigma_i - sigma_{i-1} - L_{i-1} = 0,   sigma_N - l = 0   (mu_N row)
    rho_0 = 0,    rho_i - rho_{i-1} - L'_{i-1} = 0,      rho_N = 0         (Theta_N row)
    Theta_i - Theta_{i+1} = 0,  mu_i - mu_{i+1} = 0     (i < N)

``sigma`` is the running sum of segment lengths (the position constraint
``sum L = l`` becomes ``sigma_N = l``), ``rho`` the running sum of their
rates (the velocity constraint ``d/dt sum L = 0``), and the multipliers are
repeated per node with "equal to the neighbour" equations. Every equation
then couples a node to its neighbours only: the Jacobian is
block-tridiagonal with blocks of size ``2 dim + 6`` and a band solver costs
O(N) per step. ``mu`` is the Gear-Gupta-Leimkuhler multiplier that keeps
positions on the constraint; it vanishes on exact solutions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..case import Case
from ..damping import resolve_damping
from ..models import StringLaw
from ..supports import Support
from .layout import StateLayout
from .mesh import mesh_nodes


@dataclass
class SegmentState:
    """Kinematics of the segments for one state (all arrays over segments)."""

    d: np.ndarray  # (N, dim) r_{j+1} - r_j
    length: np.ndarray  # (N,)
    e: np.ndarray  # (N, dim) unit vectors
    du: np.ndarray  # (N, dim) v_{j+1} - v_j
    rate: np.ndarray  # (N,) dL/dt
    perp: np.ndarray  # (N, dim) transverse part of du, (I - e e^T) du
    tension: np.ndarray  # (N,)
    slope: np.ndarray  # (N,) dT/d(stretch)
    lag: np.ndarray  # (N,) tau_t max(T_elastic, 0) / L: transverse damping coefficient
    taut: np.ndarray  # (N,) bool, T_elastic > 0
    kv_tau: np.ndarray  # (N,) Kelvin-Voigt time where it acts (TEMP slack KV)


class Chain:
    """Residual and Jacobian of the discrete chain for one phase of a run.

    A *phase* is a stretch of time with a fixed set of held ends (a release
    starts a new phase with a new :class:`Chain`).

    Parameters
    ----------
    case : Case
        The validated case.
    held : tuple of bool
        Whether end a and end b are prescribed points in this phase.
    """

    def __init__(self, case: Case, held: tuple[bool, bool]) -> None:
        s = case.string
        self.case = case
        self.dim = case.dimension
        self.redistribution = s.model == "redistribution"
        self.layout = StateLayout(case.mesh.segments, self.dim, self.redistribution)
        self.N = case.mesh.segments
        self.length = s.length
        self.s = mesh_nodes(case)
        self.h = np.diff(self.s)  # rest lengths of the segments
        self.stiffness = s.stiffness
        damping = resolve_damping(case)  # absolute keys as given, relative ones scaled to the case
        self.tau, self.tau_t, self.drag = damping.internal, damping.transverse, damping.drag
        self.law = StringLaw(s.stiffness, self.tau, s.compression == "slack", self.redistribution)
        m = np.zeros(self.N + 1)
        m[:-1] += 0.5 * s.density * self.h
        m[1:] += 0.5 * s.density * self.h
        self.mass = m
        self.gravity = case.gravity
        self.supports = (Support.from_spec(case.ends.a), Support.from_spec(case.ends.b))
        self.held = held
        self.end_nodes = (0, self.N)
        self._rows, self._cols = self.layout.pattern()
        self._index = self.layout.pattern_index()
        self.n_residual_calls = 0
        self.n_jacobian_calls = 0

    # ------------------------------------------------------------ kinematics
    def segments(self, r: np.ndarray, v: np.ndarray, theta: np.ndarray | float = 0.0) -> SegmentState:
        """Segment lengths, directions, rates and tensions."""
        d = r[1:] - r[:-1]
        L = np.sqrt(np.einsum("ij,ij->i", d, d))
        e = d / L[:, None]
        du = v[1:] - v[:-1]
        rate = np.einsum("ij,ij->i", e, du)
        elastic, slope = self.law.tension(L / self.h, np.zeros_like(rate), theta)
        taut = elastic > 0.0
        if self.law.slack:  # TEMP slack KV: tension-only including the Kelvin-Voigt term, continuous
            raw = self.stiffness * (L / self.h - 1.0 + self.tau * rate / self.h)
            on = raw > 0.0
            T, slope, kv_tau = np.where(on, raw, 0.0), np.where(on, self.stiffness, 0.0), self.tau * on
        else:
            kv_tau = np.full_like(rate, self.tau)
            T = elastic + self.stiffness * kv_tau * rate / self.h
        lag = self.tau_t * np.where(taut, elastic, 0.0) / L
        return SegmentState(d, L, e, du, rate, du - rate[:, None] * e, T, slope, lag, taut, kv_tau)

    def internal_forces(self, seg: SegmentState) -> np.ndarray:
        """Net segment force on every node, ``f_i - f_{i-1}``.

        ``f_j = T_j e_j + tau_t T_j^+ de_j/dt``: the tension acts along a
        direction that lags the segment's rotation by ``tau_t`` (transverse
        relaxation; ``de/dt = (I - e e^T) du / L``).
        """
        f = seg.tension[:, None] * seg.e + seg.lag[:, None] * seg.perp
        F = np.zeros((self.N + 1, self.dim))
        F[:-1] += f
        F[1:] -= f
        return F

    def external_forces(self, t: float, v: np.ndarray) -> np.ndarray:
        """Gravity, drag and applied end forces on every node (no reactions)."""
        ext = -self.drag * self.mass[:, None] * v
        ext[:, -1] -= self.mass * self.gravity.value(t)
        for node, sup in zip(self.end_nodes, self.supports):
            if sup.kind == "force":
                ext[node] += sup.applied_force(t, self.dim)
        return ext

    def unpack(self, y: np.ndarray):
        """Positions, velocities and the multipliers ``Theta`` (per segment) and ``mu``."""
        B = self.layout.blocks(y)
        lay = self.layout
        r, v = B[:, lay.r], B[:, lay.v]
        if self.redistribution:
            return r, v, B[:-1, lay.theta], B[:, lay.mu]
        return r, v, 0.0, None

    # -------------------------------------------------------------- residual
    def residual(self, t: float, y: np.ndarray, yp: np.ndarray, res: np.ndarray) -> None:
        """Fill ``res`` with ``F(t, y, y')`` (IDA's ``resfn``)."""
        self.n_residual_calls += 1
        lay, dim = self.layout, self.dim
        B, Bp = lay.blocks(y), lay.blocks(yp)
        R = lay.blocks(res)
        r, v, theta, mu = self.unpack(y)
        seg = self.segments(r, v, theta)
        F = self.internal_forces(seg)
        ext = self.external_forces(t, v)
        m = self.mass[:, None]
        R[:, lay.r] = Bp[:, lay.r] - v
        if self.redistribution:
            R[:, lay.r] -= mu[:, None] * self._constraint_gradient(seg.e)
        R[:, lay.v] = m * Bp[:, lay.v] - F - ext
        # dissipation: drag on every node, Kelvin-Voigt on segment i at node i
        diss = self.drag * self.mass * np.einsum("ij,ij->i", v, v)
        diss[:-1] += self.stiffness * seg.kv_tau * seg.rate**2 / self.h + seg.lag * np.einsum(
            "ij,ij->i", seg.perp, seg.perp)
        R[:, lay.D] = Bp[:, lay.D] - diss
        power = self.gravity.rate(t) * self.mass * r[:, -1]
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                p, pv, pa = sup.point(t)
                R[node, lay.r] = r[node] - p
                R[node, lay.v] = v[node] - pv
                reaction = self.mass[node] * pa - F[node] - ext[node]
                # booked on the node left of the end segment, so W rows only look right (band)
                power[min(node, self.N - 1)] += reaction @ v[node]
            elif sup.kind == "force":
                power[node] += sup.applied_force(t, dim) @ v[node]
        R[:, lay.W] = Bp[:, lay.W] - power
        if self.redistribution:
            self._constraint_residual(B, seg, R)

    def _constraint_gradient(self, e: np.ndarray) -> np.ndarray:
        """``d(sum L)/d r_i = e_{i-1} - e_i`` for every node."""
        G = np.zeros((self.N + 1, self.dim))
        G[1:] += e
        G[:-1] -= e
        return G

    def _constraint_residual(self, B: np.ndarray, seg: SegmentState, R: np.ndarray) -> None:
        lay = self.layout
        sig, rho, th, mu = B[:, lay.sigma], B[:, lay.rho], B[:, lay.theta], B[:, lay.mu]
        R[0, lay.sigma] = sig[0]
        R[1:, lay.sigma] = sig[1:] - sig[:-1] - seg.length
        R[0, lay.rho] = rho[0]
        R[1:, lay.rho] = rho[1:] - rho[:-1] - seg.rate
        R[:-1, lay.theta] = th[:-1] - th[1:]
        R[-1, lay.theta] = rho[-1]
        R[:-1, lay.mu] = mu[:-1] - mu[1:]
        R[-1, lay.mu] = sig[-1] - self.length

    # -------------------------------------------------------------- Jacobian
    def jacobian_blocks(self, t: float, y: np.ndarray, cj: float) -> np.ndarray:
        """``dF/dy + cj dF/dy'`` as blocks ``J[i, k]`` = d res_i / d y_{i+k-1}.

        Shape ``(N+1, 3, p, p)`` with ``p`` unknowns per node.
        """
        lay, dim, N = self.layout, self.dim, self.N
        p = lay.per_node
        J = np.zeros((N + 1, 3, p, p))
        r, v, theta, mu = self.unpack(y)
        seg = self.segments(r, v, theta)
        se, tau, h = self.stiffness, seg.kv_tau, self.h
        e, L = seg.e, seg.length
        eye = np.eye(dim)
        ee = e[:, :, None] * e[:, None, :]
        Pm = eye - ee
        Pdu = seg.perp
        # df_j/dd_j and df_j/d(du_j) with f_j = T_j e_j
        K = (
            (seg.slope / h)[:, None, None] * ee
            + (se * tau / (h * L))[:, None, None] * e[:, :, None] * Pdu[:, None, :]
            + (seg.tension / L)[:, None, None] * Pm
        )
        C = (se * tau / h)[:, None, None] * ee
        # transverse relaxation f_t = a (I - e e^T) du, a = tau_t T^+ / L
        a = seg.lag
        da_dL = (self.tau_t * np.where(seg.taut, seg.slope / h, 0.0) - a) / L  # d a / d L
        K += (Pdu[:, :, None] * (da_dL[:, None] * e)[:, None, :]
              - (a / L)[:, None, None] * (seg.rate[:, None, None] * Pm + e[:, :, None] * Pdu[:, None, :]))
        C = C + a[:, None, None] * Pm
        m = self.mass
        rs, vs = lay.r, lay.v
        # velocity rows: m v' - F - ext
        J[:-1, 2, vs, rs] -= K
        J[:-1, 1, vs, rs] += K
        J[1:, 1, vs, rs] += K
        J[1:, 0, vs, rs] -= K
        J[:-1, 2, vs, vs] -= C
        J[:-1, 1, vs, vs] += C
        J[1:, 1, vs, vs] += C
        J[1:, 0, vs, vs] -= C
        J[:, 1, vs, vs] += ((cj + self.drag) * m)[:, None, None] * eye
        # position rows: r' - v - mu G
        J[:, 1, rs, rs] += cj * eye
        J[:, 1, rs, vs] -= eye
        # dissipation rows
        J[:, 1, lay.D, lay.D] = cj
        J[:, 1, lay.D, vs] -= 2 * self.drag * m[:, None] * v
        kv = 2 * se * tau * seg.rate / h  # d(SE tau rate^2 / h)/d rate
        J[:-1, 1, lay.D, vs] += kv[:, None] * e
        J[:-1, 2, lay.D, vs] -= kv[:, None] * e
        J[:-1, 2, lay.D, rs] -= (kv / L)[:, None] * Pdu
        J[:-1, 1, lay.D, rs] += (kv / L)[:, None] * Pdu
        # d(a |P du|^2): du part 2 a P du; d part |P du|^2 da/dd - 2 a rate P du / L
        pp = np.einsum("ij,ij->i", Pdu, Pdu)
        J[:-1, 2, lay.D, vs] -= 2 * a[:, None] * Pdu
        J[:-1, 1, lay.D, vs] += 2 * a[:, None] * Pdu
        dd = (pp * da_dL)[:, None] * e - (2 * a * seg.rate / L)[:, None] * Pdu
        J[:-1, 2, lay.D, rs] -= dd
        J[:-1, 1, lay.D, rs] += dd
        # work rows: W' - g'(t) m z - (end power)
        J[:, 1, lay.W, lay.W] = cj
        J[:, 1, lay.W, rs.start + dim - 1] -= self.gravity.rate(t) * m
        g_theta = self.theta_gradient(seg) if self.redistribution else None
        if self.redistribution:
            self._constraint_jacobian(J, seg, g_theta, Pm, L, Pdu, mu)
        if any(self.held):  # the reactions need the net forces once
            F_ext = self.internal_forces(seg) + self.external_forces(t, v)
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                self._held_node_jacobian(J, t, node, v, seg, K, C, F_ext[node], g_theta)
            elif sup.kind == "force":
                J[node, 1, lay.W, vs] -= sup.applied_force(t, dim)
        return J

    def _constraint_jacobian(self, J, seg, g, Pm, L, Pdu, mu) -> None:
        lay, se = self.layout, self.stiffness
        rs, vs = lay.r, lay.v
        e = seg.e
        # Theta in the tension: d(-F_i)/dTheta_i = +g_i, d(-F_i)/dTheta_{i-1} = -g_{i-1},
        # g_j = -df_j/dTheta_j = SE (e_j + tau_t [taut] (I - e e^T) du_j / L_j)
        J[:-1, 1, vs, lay.theta] += g
        J[1:, 0, vs, lay.theta] -= g
        # the dissipation a |P du|^2 depends on Theta through a
        J[:-1, 1, lay.D, lay.theta] += se * self.tau_t * seg.taut * np.einsum("ij,ij->i", Pdu, Pdu) / L
        # GGL term -mu_i (e_{i-1} - e_i) in the position rows
        Q = Pm / L[:, None, None]
        J[:-1, 1, rs, rs] -= mu[:-1, None, None] * Q
        J[1:, 1, rs, rs] -= mu[1:, None, None] * Q
        J[:-1, 2, rs, rs] += mu[:-1, None, None] * Q
        J[1:, 0, rs, rs] += mu[1:, None, None] * Q
        G = self._constraint_gradient(e)
        J[:, 1, rs, lay.mu] -= G
        # running sums
        J[0, 1, lay.sigma, lay.sigma] = 1.0
        J[1:, 1, lay.sigma, lay.sigma] = 1.0
        J[1:, 0, lay.sigma, lay.sigma] = -1.0
        J[1:, 1, lay.sigma, rs] = -e
        J[1:, 0, lay.sigma, rs] = e
        J[0, 1, lay.rho, lay.rho] = 1.0
        J[1:, 1, lay.rho, lay.rho] = 1.0
        J[1:, 0, lay.rho, lay.rho] = -1.0
        J[1:, 1, lay.rho, rs] = -Pdu / L[:, None]
        J[1:, 0, lay.rho, rs] = Pdu / L[:, None]
        J[1:, 1, lay.rho, vs] = -e
        J[1:, 0, lay.rho, vs] = e
        # neighbour equalities and the two constraint rows at node N
        J[:-1, 1, lay.theta, lay.theta] = 1.0
        J[:-1, 2, lay.theta, lay.theta] = -1.0
        J[-1, 1, lay.theta, lay.rho] = 1.0
        J[:-1, 1, lay.mu, lay.mu] = 1.0
        J[:-1, 2, lay.mu, lay.mu] = -1.0
        J[-1, 1, lay.mu, lay.sigma] = 1.0

    def theta_gradient(self, seg: SegmentState) -> np.ndarray:
        """``-df_j / dTheta_j`` for every segment (redistribution model)."""
        return self.stiffness * (seg.e + (self.tau_t * seg.taut / seg.length)[:, None] * seg.perp)

    def _held_node_jacobian(self, J, t, node, v, seg, K, C, net_force, g_theta) -> None:
        """Rows of a prescribed node: algebraic position/velocity, reaction power."""
        lay, dim, N = self.layout, self.dim, self.N
        rs, vs = lay.r, lay.v
        J[node, :, rs, :] = 0.0
        J[node, :, vs, :] = 0.0
        J[node, 1, rs, rs] = np.eye(dim)
        J[node, 1, vs, vs] = np.eye(dim)
        # W' - R.v with R = m p'' - F - ext: d(R.v) = R dv + v^T dR
        vn = v[node]
        m = self.mass[node]
        sup = self.supports[0 if node == 0 else 1]
        _, _, pa = sup.point(t)
        reaction = m * pa - net_force
        # dR/dy blocks equal the velocity-row blocks without the cj m term
        # the reaction power is booked on W of node min(node, N-1): its blocks relative to
        # that row are shifted by `shift` (node N's neighbour k is row N-1's neighbour k+1)
        row = min(node, N - 1)
        shift = node - row
        jr = np.zeros((3, lay.per_node))
        jr[1, vs] -= reaction
        dR_dr = np.zeros((3, dim, dim))
        dR_dv = np.zeros((3, dim, dim))
        if node < N:  # segment `node` to the right
            dR_dr[2] -= K[node]
            dR_dr[1] += K[node]
            dR_dv[2] -= C[node]
            dR_dv[1] += C[node]
        if node > 0:  # segment node-1 to the left
            dR_dr[1] += K[node - 1]
            dR_dr[0] -= K[node - 1]
            dR_dv[1] += C[node - 1]
            dR_dv[0] -= C[node - 1]
        dR_dv[1] += self.drag * m * np.eye(dim)
        for k in range(3):
            jr[k, rs] -= vn @ dR_dr[k]
            jr[k, vs] -= vn @ dR_dv[k]
        if self.redistribution:
            if node < N:
                jr[1, lay.theta] -= g_theta[node] @ vn
            if node > 0:
                jr[0, lay.theta] += g_theta[node - 1] @ vn
        for k in range(3):
            if 0 <= k + shift <= 2:
                J[row, k + shift, lay.W, :] += jr[k]
            else:
                assert not np.any(jr[k]), "held end N has no right neighbour"

    def jacobian_values(self, t: float, y: np.ndarray, cj: float) -> np.ndarray:
        """Jacobian entries in :meth:`StateLayout.pattern` order, inside the matrix."""
        self.n_jacobian_calls += 1
        return self.jacobian_blocks(t, y, cj).ravel()[self._index]

    def jacobian_dense(self, t: float, y: np.ndarray, cj: float) -> np.ndarray:
        """The full Jacobian as a dense matrix (tests, small problems)."""
        n = self.layout.size
        Jd = np.zeros((n, n))
        Jd[self._rows, self._cols] = self.jacobian_blocks(t, y, cj).ravel()[self._index]
        return Jd

    # ------------------------------------------------------ consistent start
    def accelerations(self, t: float, r: np.ndarray, v: np.ndarray, theta: float) -> np.ndarray:
        """Node accelerations for given positions, velocities and ``Theta``."""
        seg = self.segments(r, v, theta)
        a = (self.internal_forces(seg) + self.external_forces(t, v)) / self.mass[:, None]
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                a[node] = sup.point(t)[2]
        return a

    def consistent_theta(self, t: float, r: np.ndarray, v: np.ndarray) -> float:
        """``Theta`` from the acceleration-level constraint ``d^2/dt^2 sum L = 0``.

        The second derivative is piecewise affine in ``Theta`` (affine but for
        segments whose tension changes sign, which switches their transverse
        relaxation on or off): a secant from ``Theta = 0, 1``, then Newton
        steps on the branch, exact in a few iterations.
        """

        def lddot(theta: float) -> float:
            seg = self.segments(r, v, theta)
            da = np.diff(self.accelerations(t, r, v, theta), axis=0)
            return float(np.sum(np.einsum("ij,ij->i", seg.e, da) + np.einsum("ij,ij->i", seg.perp, seg.perp) / seg.length))

        f0, f1 = lddot(0.0), lddot(1.0)
        theta = -f0 / (f1 - f0)
        for _ in range(30):
            f = lddot(theta)
            delta = 1e-7 * (1.0 + abs(theta))
            step = f * delta / (lddot(theta + delta) - f)
            theta -= step
            if abs(step) <= 1e-14 * (1.0 + abs(theta)):
                break
        return theta

    def consistent_state(self, t: float, r: np.ndarray, v: np.ndarray, D: float = 0.0, W: float = 0.0):
        """Consistent ``(y, y')`` from positions and velocities.

        Held nodes are put on their supports; for the redistribution model
        the velocities are projected onto the velocity constraint and the
        multipliers come from the acceleration-level constraint; ``y'`` solves the residual exactly for
        the differential unknowns.
        """
        r = np.array(r, float)
        v = np.array(v, float)
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                p, pv, _ = sup.point(t)
                r[node], v[node] = p, pv
        if self.redistribution:
            v = self._project_velocity(t, r, v)
        theta = self.consistent_theta(t, r, v) if self.redistribution else 0.0
        Dn = np.zeros(self.N + 1)
        Wn = np.zeros(self.N + 1)
        Dn[0], Wn[0] = D, W
        lay = self.layout
        if self.redistribution:
            seg = self.segments(r, v, theta)
            sigma = np.concatenate([[0.0], np.cumsum(seg.length)])
            rho = np.concatenate([[0.0], np.cumsum(seg.rate)])
            y = lay.pack(r, v, Dn, Wn, sigma, rho, theta, 0.0)
        else:
            y = lay.pack(r, v, Dn, Wn)
        yp = np.zeros_like(y)
        Bp = lay.blocks(yp)
        Bp[:, lay.r] = v
        Bp[:, lay.v] = self.accelerations(t, r, v, theta)
        res = np.zeros_like(y)
        self.residual(t, y, yp, res)
        R = lay.blocks(res)
        # D' and W' from their own (explicit) rows
        Bp[:, lay.D] = -R[:, lay.D]
        Bp[:, lay.W] = -R[:, lay.W]
        return y, yp

    def length_defect(self, y: np.ndarray) -> float:
        """``sum L_j - l`` of a state."""
        r = self.layout.blocks(y)[:, self.layout.r]
        return float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))) - self.length

    def project(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Consistent ``(y, y')`` on the length constraint, closest to ``y`` in the mass metric.

        Newton on ``sum L = l`` along ``M^-1 grad(sum L)`` (quadratic convergence,
        two or three iterations), then the velocity projection and the
        multipliers of :meth:`consistent_state`. Accumulated energies are kept.
        """
        lay = self.layout
        B = lay.blocks(y)
        r, v = B[:, lay.r].copy(), B[:, lay.v].copy()
        free = np.ones(self.N + 1, bool)
        for node, held in zip(self.end_nodes, self.held):
            free[node] = not held
        for _ in range(8):
            seg = self.segments(r, v)
            defect = float(np.sum(seg.length)) - self.length
            if abs(defect) <= 1e-15 * self.length:
                break
            G = self._constraint_gradient(seg.e)
            Gf = G * (free / self.mass)[:, None]
            r -= (defect / float(np.sum(G * Gf))) * Gf
        return self.consistent_state(t, r, v, float(np.sum(B[:, lay.D])), float(np.sum(B[:, lay.W])))

    def _project_velocity(self, t: float, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Mass-weighted least change of the free nodes' velocities that gives ``d/dt sum L = 0``."""
        seg = self.segments(r, v)
        G = self._constraint_gradient(seg.e)
        free = np.ones(self.N + 1, bool)
        for node, held in zip(self.end_nodes, self.held):
            free[node] = not held
        Gf = G * (free / self.mass)[:, None]
        denom = float(np.sum(G * Gf))
        violation = float(np.sum(seg.rate))
        if denom == 0.0 or violation == 0.0:
            return v
        return v - (violation / denom) * Gf

    # ----------------------------------------------------------- diagnostics
    def diagnostics(self, t: float, y: np.ndarray) -> dict:
        """Physical output quantities of a state (what the run writes)."""
        lay = self.layout
        B = lay.blocks(y)
        r, v, theta, _ = self.unpack(y)
        seg = self.segments(r, v, theta)
        F = self.internal_forces(seg)
        ext = self.external_forces(t, v)
        seg_stretch = seg.length / self.h
        # effective tension without the damping share (the static quantity)
        seg_tension, _ = self.law.tension(seg_stretch, np.zeros_like(seg_stretch), theta)
        forces = []
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                forces.append(self.mass[node] * sup.point(t)[2] - F[node] - ext[node])
            else:
                forces.append(sup.applied_force(t, self.dim))
        g = self.gravity.value(t)
        th = float(B[0, lay.theta]) if self.redistribution else 0.0
        # held nodes are written where their supports are (IDA solves r = p(t) only to round-off)
        position, velocity = r.copy(), v.copy()
        for node, sup, held in zip(self.end_nodes, self.supports, self.held):
            if held:
                position[node], velocity[node] = sup.point(t)[:2]
        return {
            "position": position,
            "velocity": velocity,
            "stretch": to_nodes(seg_stretch, self.h),
            "tension": to_nodes(seg_tension, self.h),
            "segment_stretch": seg_stretch,
            "segment_tension": seg_tension,
            "theta": th,
            "length_error": self.length_defect(y),
            "gravity": g,
            "kinetic": float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", v, v))),
            "elastic": float(np.sum(self.h * self.law.elastic_energy_density(seg_stretch))),
            "gravitational": float(g * np.sum(self.mass * r[:, -1])),
            "dissipated": float(np.sum(B[:, lay.D])),
            "work": float(np.sum(B[:, lay.W])),
            "force_a": forces[0],
            "force_b": forces[1],
        }

    def static_residual(self, t: float, y: np.ndarray) -> float:
        """Largest net force per unit mass on a node that is free to move."""
        r, v, theta, _ = self.unpack(y)
        seg = self.segments(r, np.zeros_like(v), theta)
        acc = (self.internal_forces(seg) + self.external_forces(t, np.zeros_like(v))) / self.mass[:, None]
        for node, held in zip(self.end_nodes, self.held):
            if held:
                acc[node] = 0.0
        return float(np.max(np.linalg.norm(acc, axis=1)))


def to_nodes(segment_values: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Second-order node values of a segment quantity given at the segment midpoints.

    Interior nodes interpolate linearly between their two segment midpoints;
    the end nodes extrapolate linearly from the first two.
    """
    q = segment_values
    out = np.empty(q.size + 1)
    out[1:-1] = (q[:-1] * h[1:] + q[1:] * h[:-1]) / (h[1:] + h[:-1])
    out[0] = q[0] - (q[1] - q[0]) * h[0] / (h[0] + h[1])
    out[-1] = q[-1] + (q[-1] - q[-2]) * h[-1] / (h[-1] + h[-2])
    return out
