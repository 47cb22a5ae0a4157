"""The length constraint of the redistribution model, as one add-on to the chain.

The inextensible wire with mass redistribution holds its total length,
``sum_j L_j = l``, with a uniform multiplier ``Theta`` that enters every
segment's tension (``dT/dTheta`` from the law). Written in the stabilised
index-2 form of Gear-Gupta-Leimkuhler and kept banded with running sums::

    sigma_0 = 0,  sigma_i - sigma_{i-1} - L_{i-1} = 0,   sigma_N - l = 0   (mu_N row)
    rho_0 = 0,    rho_i - rho_{i-1} - L'_{i-1} = 0,      rho_N = 0         (Theta_N row)
    Theta_i - Theta_{i+1} = 0,  mu_i - mu_{i+1} = 0     (i < N)
    position rows gain  - mu_i (e_{i-1} - e_i)

``sigma`` is the running sum of segment lengths (the position constraint
``sum L = l`` becomes ``sigma_N = l``), ``rho`` the running sum of their
rates (the velocity constraint ``d/dt sum L = 0``), and the multipliers are
repeated per node with "equal to the neighbour" equations. Every equation
then couples a node to its neighbours only. ``mu`` is the GGL multiplier
that keeps positions on the constraint; it vanishes on exact solutions.

:data:`UNCONSTRAINED` is the null add-on of the elastic string: the chain
calls the same hooks and they do nothing.
"""

from __future__ import annotations

import numpy as np


#: relative size of a velocity-constraint violation (against sum |L'_j|) that a start does not project
VELOCITY_TOLERANCE = 1e-10


def length_gradient(e: np.ndarray) -> np.ndarray:
    """``d(sum L)/d r_i = e_{i-1} - e_i`` for every node (segment unit vectors ``e``)."""
    G = np.zeros((e.shape[0] + 1, e.shape[1]))
    G[1:] += e
    G[:-1] -= e
    return G


class Unconstrained:
    """No constraint (the elastic string): every hook is a no-op.

    The hooks receive the :class:`~catenaria.discretisation.chain.Chain`
    (``chain``) for its mesh, layout and kinematics.
    """

    active = False
    #: held to by :meth:`Chain.length_defect` (nothing to hold)
    length = np.nan

    def multipliers(self, B: np.ndarray, lay) -> tuple:
        """``Theta`` per segment and ``mu`` per node of a state's blocks (0 and None here)."""
        return 0.0, None

    def position_rows(self, R, lay, seg, mu) -> None:
        pass

    def residual(self, chain, B, seg, R) -> None:
        pass

    def jacobian(self, chain, J, seg, g, Pm, Pdu, mu) -> None:
        pass

    def project_velocity(self, chain, t, r, v) -> np.ndarray:
        return v

    def consistent_theta(self, chain, t, r, v) -> float:
        return 0.0

    def extras(self, seg) -> dict:
        return {}


UNCONSTRAINED = Unconstrained()


class LengthConstraint(Unconstrained):
    """``sum L_j = l`` held by ``Theta`` (and the GGL multiplier ``mu``).

    Parameters
    ----------
    length : float
        The wire length ``l``.
    """

    active = True

    def __init__(self, length: float) -> None:
        self.length = length

    def multipliers(self, B, lay):
        return B[:-1, lay.theta], B[:, lay.mu]

    def position_rows(self, R, lay, seg, mu):
        R[:, lay.r] -= mu[:, None] * length_gradient(seg.e)

    def residual(self, chain, B, seg, R):
        lay = chain.layout
        sig, rho, th, mu = B[:, lay.sigma], B[:, lay.rho], B[:, lay.theta], B[:, lay.mu]
        R[0, lay.sigma] = sig[0]
        R[1:, lay.sigma] = sig[1:] - sig[:-1] - seg.length
        R[0, lay.rho] = rho[0]
        R[1:, lay.rho] = rho[1:] - rho[:-1] - seg.rate
        R[:-1, lay.theta] = th[:-1] - th[1:]
        R[-1, lay.theta] = rho[-1]
        R[:-1, lay.mu] = mu[:-1] - mu[1:]
        R[-1, lay.mu] = sig[-1] - self.length

    def jacobian(self, chain, J, seg, g, Pm, Pdu, mu):
        lay = chain.layout
        rs, vs = lay.r, lay.v
        e, L = seg.e, seg.length
        # Theta in the tension: d(-F_i)/dTheta_i = +g_i, d(-F_i)/dTheta_{i-1} = -g_{i-1},
        # g_j = -df_j/dTheta_j (Chain.theta_gradient)
        J[:-1, 1, vs, lay.theta] += g
        J[1:, 0, vs, lay.theta] -= g
        # the dissipation a |P du|^2 depends on Theta through a = tau_t T_el^+ / L
        J[:-1, 1, lay.D, lay.theta] -= (chain.tau_t * seg.taut * seg.theta_coefficient
                                        * np.einsum("ij,ij->i", Pdu, Pdu) / L)
        # GGL term -mu_i (e_{i-1} - e_i) in the position rows
        Q = Pm / L[:, None, None]
        J[:-1, 1, rs, rs] -= mu[:-1, None, None] * Q
        J[1:, 1, rs, rs] -= mu[1:, None, None] * Q
        J[:-1, 2, rs, rs] += mu[:-1, None, None] * Q
        J[1:, 0, rs, rs] += mu[1:, None, None] * Q
        J[:, 1, rs, lay.mu] -= length_gradient(e)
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

    def project_velocity(self, chain, t, r, v):
        """Mass-weighted least change of the free nodes' velocities that gives ``d/dt sum L = 0``."""
        seg = chain.segments(r, v)
        G = length_gradient(seg.e)
        Gf = G * (chain.free_nodes / chain.mass)[:, None]
        denom = float(np.sum(G * Gf))
        violation = float(np.sum(seg.rate))
        # a violation below what the solver resolves (the state IDA stored holds d/dt sum L = 0 to
        # its Newton tolerance, ~1e-11 of the segments' rates) is left alone: projecting it would
        # only add noise, and a restart must continue from the stored state exactly
        if denom == 0.0 or abs(violation) <= VELOCITY_TOLERANCE * float(np.sum(np.abs(seg.rate))):
            return v
        return v - (violation / denom) * Gf

    def consistent_theta(self, chain, t, r, v):
        """``Theta`` from the acceleration-level constraint ``d^2/dt^2 sum L = 0``.

        The second derivative is piecewise affine in ``Theta`` (affine but for
        segments whose tension changes sign, which switches their transverse
        relaxation on or off): a secant from ``Theta = 0`` and a probe, then
        secant steps between successive iterates, exact on an affine branch.
        The probe starts at 1 and is widened until it moves the constraint
        well above its round-off: the slope is ~ SE / (lam h^2) against a
        constraint ~ g / h, so the scale of ``Theta`` is ~ w l / SE, and a
        unit probe on a heavy, soft wire (w l / SE ~ 1e15) changes nothing
        in floating point.
        """

        def lddot(theta: float) -> float:
            seg = chain.segments(r, v, theta)
            da = np.diff(chain.accelerations(t, r, v, theta), axis=0)
            return float(np.sum(np.einsum("ij,ij->i", seg.e, da)
                                + np.einsum("ij,ij->i", seg.perp, seg.perp) / seg.length))

        f_prev = lddot(0.0)
        if f_prev == 0.0:
            return 0.0
        theta_prev, theta = 0.0, 1.0
        f = lddot(theta)
        while abs(f - f_prev) <= 1e-6 * abs(f_prev):
            if theta > 1e300:  # Theta does not move the constraint: any value is consistent
                return 0.0
            theta *= 1e3
            f = lddot(theta)
        for _ in range(60):
            if f == f_prev or f == 0.0:
                break
            step = f * (theta - theta_prev) / (f - f_prev)
            theta_prev, f_prev = theta, f
            theta -= step
            f = lddot(theta)
            if abs(step) <= 1e-14 * abs(theta):
                break
        return theta

    def extras(self, seg):
        return dict(sigma=np.concatenate([[0.0], np.cumsum(seg.length)]),
                    rho=np.concatenate([[0.0], np.cumsum(seg.rate)]))

    def project_positions(self, chain, r: np.ndarray) -> np.ndarray:
        """Closest positions on ``sum L = l`` in the mass metric (Newton along ``M^-1 grad``)."""
        r = r.copy()
        for _ in range(8):
            seg = chain.segments(r, np.zeros_like(r))
            defect = float(np.sum(seg.length)) - self.length
            if abs(defect) <= 1e-15 * self.length:
                break
            G = length_gradient(seg.e)
            Gf = G * (chain.free_nodes / chain.mass)[:, None]
            r -= (defect / float(np.sum(G * Gf))) * Gf
        return r
