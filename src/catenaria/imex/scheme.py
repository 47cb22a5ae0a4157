"""A linearly implicit step for the chain's wave phases: ROS34PW2 with the slack/taut switches located.

The stiffness of the damped chain is in its springs and its damping:
Kelvin-Voigt makes every axial mode above ``2 / tau`` overdamped, with
``lambda ~ -tau omega^2`` up to ``4 SE tau / (lam h^2)``, the springs carry
the grid's wave frequencies ``2 c / h``. A linearly implicit (Rosenbrock)
step with the force Jacobian -- stiffness ``K_j`` and damping ``C_j`` per
segment (:func:`.forces.chain_forces`) -- is stable for any step, so the
step is set by accuracy, not by the grid. In the second-order form every
stage costs one block-tridiagonal solve with ``dim x dim`` blocks of
``M (1 + k drag) + k L(C) + k^2 L(K)`` (``k = gamma h``, ``L`` the
chain's Laplacian; one factorisation per step).

Scheme: ROS34PW2 (Rang & Angermann 2005, BIT 45, 761-787): four stages,
third order, a W-method (its order holds with an approximate Jacobian:
the rotation terms are in, the transverse lag's length derivative is left
out, :func:`.forces._rotation_stiffness`), L-stable and stiffly accurate, with an embedded
second-order solution for the error estimate (max norm over the free
positions and velocities with IDA's ``rtol`` and per-unknown ``atol``, the
relative parts taken of the line's scales: its length for the positions,
its largest speed for the velocities; step factor ``0.9 err^(-1/3)``
within [0.2, 5]). A position's error does not depend on where the origin
is: relative to each coordinate, the nodes near the origin held the free
fall before the first snap to ~40 steps (N = 100), and a line far from
the origin got a looser tolerance than one near it (at equal error, 1e-5 l
on the benchmark: 1.03 / 0.95 / 1.09x fewer attempts at N = 100 / 200 /
400; the point is the invariance, tested). The speed scale is the line's,
not the node's: the nodes next to a support barely move, and a tolerance
relative to their own speed held every step to their velocity error
(N = 100: 1e-5 l at ~1.6x the attempts, measured). IDA's root-mean-square
norm instead gained as much but let the error at a snap, a few unknowns,
grow to ~sqrt(n) tolerances: error / rtol 7 and 18 at rtol 1e-7 and 1e-8
(this norm: 1.7, 2.9).

Snaps: the tension-only law has a kink at zero strain and Kelvin-Voigt
switches on there (a segment drawing taut is a near-inelastic impact). A
step across that switch is only first order, whatever the scheme
(measured), so every segment's branch of the law is held fixed within a
step and switched where its elastic tension crosses zero: after an
accepted step the first crossing is located on the cubic Hermite
interpolant of the positions, the step ends there (its state from the
cubic Hermite interpolants of the positions, the velocities and ``D``:
third order, as the step; the step is not redone) and the segment is
switched, with every other segment that crosses within
:data:`SWITCH_WINDOW` impact times of it (the mirror segment of a
symmetric line). The impact after a snap is then the stiff, L-stable start
of the next step, which starts at :data:`IMPACT_START` times the impact's
time scale ``1 / ((visc / h) (1 / m_j + 1 / m_j+1))`` and doubles, for at
most :data:`IMPACT_UNCHECKED` steps without the error test (the embedded
solution is not L-stable: there it measures the impact's decaying stiff
mode), back to the step the snap cut, unless the estimate exceeds
:data:`IMPACT_ERR_MAX`; in the :data:`IMPACT_STEPS` steps after a snap the
estimate is Shampine's filtered one, ``(I - gamma h J)^-1 e``, which damps
what is left of that mode in it. (A crossing and back within one
step is not seen.)
The continuous tension-only law (``compression =
"tension_only"``) is switched the same way where its total tension
``T_el + c lam'`` crosses zero (a kink, not a jump: no impact follows, so
none of the impact treatment); measured against letting the step control
meet the kinks (each stage on its own state's branch), the location takes
1.6-2.3x fewer attempts at equal error (formulation.md).

Dissipated energy ``D``, per node: the stages' quadrature of the
dissipated power (weights ``b``; third order for smooth motion), except in
the :data:`IMPACT_STEPS` steps after a snap, whose stages see the
pre-impact velocities: there the work of the step's damping impulse (the
damping forces at the stages and their implicit terms, weighted as the
solution) at the step's mean velocity, exact for an impact (it dissipates
``(v_0 + v_1) / 2 . M (v_1 - v_0)``).
"""

from __future__ import annotations

import math

import numpy as np

from ..discretisation import kernels as _kernels
from .forces import _jit, chain_forces

#: ROS34PW2 (Rang & Angermann 2005): gamma, the stage tables alpha (propagation) and gamma (Jacobian), the
#: weights b of the third-order solution and b - bhat (bhat: the embedded second-order one)
GAMMA = 4.3586652150845900e-01
ALPHA = ((0.0, 0.0, 0.0), (8.7173304301691801e-01, 0.0, 0.0), (8.4457060015369423e-01, -1.1299064236484185e-01, 0.0),
         (0.0, 0.0, 1.0))
GAMMAS = ((0.0, 0.0, 0.0), (-8.7173304301691801e-01, 0.0, 0.0), (-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0),
          (2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01))
B = (2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, 4.3586652150845900e-01)
BHAT = (3.7810903145819369e-01, -9.6042292212423178e-02, 5.0e-01, 2.1793326075422950e-01)

#: steps after a snap whose dissipation is booked as the work of the damping impulse (exact for an impact; the
#: stages' quadrature of the dissipated power, third order for smooth motion, is not: its stages see the
#: pre-impact velocities)
IMPACT_STEPS = 8

#: after a snap the step starts at this many impact times (the L-stable step damps the impact's stiff mode) ...
#: (with the rotation terms in the matrix, :func:`.forces._rotation_stiffness`; rtol 2e-4, N = 100 / 200 / 400,
#: IMPACT_START and IMPACT_UNCHECKED 5 and 3: 1 396 / 2 878 / 5 987 attempts, error 5.9e-6 / 4.5e-6 / 5.9e-6 l;
#: 10 and 4: 1 111 / 2 189 / 4 763, 5.6e-6 / 4.4e-6 / 5.9e-6; 20 and 3: 1 023 / 1 969 / 4 439 but 1.3e-5 /
#: 4.6e-6 / 1.8e-5 l; 20 and 4 at rtol 1e-4: 3.7e-5 l at N = 50 (10 and 4: 3.5e-6): the error no longer followed
#: the tolerance)
IMPACT_START = 10.0
#: ... and up to this many accepted steps skip the error test, each step twice the last, until the step is back
#: at the one the snap cut: the embedded second-order solution is not L-stable (its stability function tends to
#: -0.478 at infinity; no other second-order combination of the four stages is: they are b + s (bhat - b), with
#: R(inf) = -0.478 s), so after a snap its estimate measures the decaying stiff mode of the impact, not the
#: error of the solution (~0.48 x that mode's amplitude at any step size), and the step resolved that mode:
#: ~30 steps per snap growing 15 % a step. N = 100, rtol 5e-5: 3 unchecked steps at the controller's growth
#: (1.13) 2 689 attempts, doubling 2 517, error 7.84e-6 -> 7.82e-6 l. More unchecked steps lose accuracy
#: somewhere: 5 (2 044 attempts at N = 100) gave 7.8 rtol at N = 20, rtol 1e-4 (3 steps: 0.25). Filtering the
#: estimate through (I - gamma h J)^-1, once or twice, after every snap or always, instead of skipping it:
#: 1.3-1.6x the attempts. (Those numbers are for the matrix without the rotation terms and 3 unchecked steps; with
#: them, 4: see IMPACT_START.)
IMPACT_UNCHECKED = 4
#: ... the factor between the step sizes of two unchecked steps
IMPACT_GROWTH = 2.0
#: ... unless the estimate exceeds this many tolerances (a stiff mode of more than ~2000 tolerances: the
#: L-stable step leaves R(5 gamma ...) of it, which a tight tolerance does not allow; rtol 1e-7 broke the
#: energy balance of test_imex without it)
IMPACT_ERR_MAX = 1e3

#: crossings within this many impact times of the located one, and within ``10 rtol`` of them, are switched with
#: it (segments j and N-1-j of a symmetric line cross ~2e-9 s apart, 1e-4 impact times: one step and one switch
#: for both; N = 100, rtol 5e-5: 6 % fewer force evaluations, the same error). Switching a segment early by
#: ``dt`` changes its impact's impulse by ``dt`` / impact time, relatively: bounded by ``10 rtol`` (at rtol 1e-8
#: a fixed 1e-3 doubled the error, 2.9e-8 -> 5.8e-8 l). A window of a fraction of the step does not work:
#: switching 1e-4 of a step late raised the error 10x.
SWITCH_WINDOW = 1e-3

#: statuses of :func:`advance`
REACHED, BUDGET, TOO_SMALL = 0, 1, 2
#: stats slots (accumulated over calls): accepted, rejected, force evaluations, located switches
STEPS, REJECTED, RHS_CALLS, SWITCHES = 0, 1, 2, 3


@_jit
def _inv(A, out, dim):
    """``out = A^-1`` for a 2x2 or 3x3 block (SPD here: no pivoting needed)."""
    if dim == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        out[0, 0] = A[1, 1] / det
        out[1, 1] = A[0, 0] / det
        out[0, 1] = -A[0, 1] / det
        out[1, 0] = -A[1, 0] / det
    else:
        a, b, c = A[0, 0], A[0, 1], A[0, 2]
        d, e, f = A[1, 0], A[1, 1], A[1, 2]
        g, h, i = A[2, 0], A[2, 1], A[2, 2]
        co0, co1, co2 = e * i - f * h, -(d * i - f * g), d * h - e * g
        det = a * co0 + b * co1 + c * co2
        out[0, 0] = co0 / det
        out[1, 0] = co1 / det
        out[2, 0] = co2 / det
        out[0, 1] = -(b * i - c * h) / det
        out[1, 1] = (a * i - c * g) / det
        out[2, 1] = -(a * h - b * g) / det
        out[0, 2] = (b * f - c * e) / det
        out[1, 2] = -(a * f - c * d) / det
        out[2, 2] = (a * e - b * d) / det


@_jit
def _factor2(C, mass, free, drag, k, Dinv, Lf):
    """:func:`factor` for 2-D blocks, in scalars (the common case; ~5x faster than the general loops)."""
    n = mass.size
    p00 = p01 = p10 = p11 = 0.0  # previous pivot's inverse
    for i in range(n):
        if free[i] > 0.0:
            m = mass[i] * (1.0 + k * drag)
            d00, d01, d10, d11 = m, 0.0, 0.0, m
            if i > 0:
                d00 += k * C[i - 1, 0, 0]
                d01 += k * C[i - 1, 0, 1]
                d10 += k * C[i - 1, 1, 0]
                d11 += k * C[i - 1, 1, 1]
            if i < n - 1:
                d00 += k * C[i, 0, 0]
                d01 += k * C[i, 0, 1]
                d10 += k * C[i, 1, 0]
                d11 += k * C[i, 1, 1]
            if i > 0 and free[i - 1] > 0.0:
                # both off-diagonal blocks of segment i - 1 are A = -k C_{i-1}: L = A Dinv_{i-1};  D -= L A
                a00, a01, a10, a11 = -k * C[i - 1, 0, 0], -k * C[i - 1, 0, 1], -k * C[i - 1, 1, 0], -k * C[i - 1, 1, 1]
                l00 = a00 * p00 + a01 * p10
                l01 = a00 * p01 + a01 * p11
                l10 = a10 * p00 + a11 * p10
                l11 = a10 * p01 + a11 * p11
                Lf[i, 0, 0, 0], Lf[i, 0, 0, 1], Lf[i, 0, 1, 0], Lf[i, 0, 1, 1] = l00, l01, l10, l11
                d00 -= l00 * a00 + l01 * a10
                d01 -= l00 * a01 + l01 * a11
                d10 -= l10 * a00 + l11 * a10
                d11 -= l10 * a01 + l11 * a11
            else:
                Lf[i, 0, 0, 0] = Lf[i, 0, 0, 1] = Lf[i, 0, 1, 0] = Lf[i, 0, 1, 1] = 0.0
        else:
            d00, d01, d10, d11 = 1.0, 0.0, 0.0, 1.0
            Lf[i, 0, 0, 0] = Lf[i, 0, 0, 1] = Lf[i, 0, 1, 0] = Lf[i, 0, 1, 1] = 0.0
        det = 1.0 / (d00 * d11 - d01 * d10)
        p00, p01, p10, p11 = d11 * det, -d01 * det, -d10 * det, d00 * det
        Dinv[i, 0, 0], Dinv[i, 0, 1], Dinv[i, 1, 0], Dinv[i, 1, 1] = p00, p01, p10, p11
        # the back sweep's factor U = Dinv_i k C_i (x_i = Dinv_i w_i + U x_i+1: one product on its critical path)
        if i < n - 1 and free[i] > 0.0 and free[i + 1] > 0.0:
            c00, c01, c10, c11 = k * C[i, 0, 0], k * C[i, 0, 1], k * C[i, 1, 0], k * C[i, 1, 1]
            Lf[i, 1, 0, 0], Lf[i, 1, 0, 1] = p00 * c00 + p01 * c10, p00 * c01 + p01 * c11
            Lf[i, 1, 1, 0], Lf[i, 1, 1, 1] = p10 * c00 + p11 * c10, p10 * c01 + p11 * c11
        else:
            Lf[i, 1, 0, 0] = Lf[i, 1, 0, 1] = Lf[i, 1, 1, 0] = Lf[i, 1, 1, 1] = 0.0


@_jit
def factor(C, mass, free, drag, k, Dinv, Lf):
    """Block LU of ``M (1 + k drag) + k L(C)`` (``L`` the damping Laplacian; held nodes: identity rows).

    ``Dinv[i]`` the inverted pivot blocks, ``Lf[i, 0]`` the elimination
    factors (block Thomas) and, in 2-D, ``Lf[i, 1]`` the back sweep's
    ``Dinv_i k C_i``, for :func:`solve` (``Lf``: ``(n, 2, dim, dim)``). Both off-diagonal blocks of segment
    ``j`` are ``-k C_j`` (not symmetric: the stiffness's rotation terms); the
    matrix is dominated by its diagonal, the node masses and the axial
    blocks, so no pivoting is needed.
    """
    n, dim = mass.size, C.shape[1]
    if dim == 2:
        _factor2(C, mass, free, drag, k, Dinv, Lf)
        return
    Dp = np.empty((dim, dim))
    for i in range(n):
        for c in range(dim):
            for q in range(dim):
                dd = 0.0
                if free[i] > 0.0:
                    if i > 0:
                        dd += k * C[i - 1, c, q]
                    if i < n - 1:
                        dd += k * C[i, c, q]
                    if c == q:
                        dd += mass[i] * (1.0 + k * drag)
                else:
                    dd = 1.0 if c == q else 0.0
                Dp[c, q] = dd
        if i > 0:
            # A_i = -k C_{i-1} (if both nodes free) = B_{i-1}, the block above the diagonal
            if free[i] > 0.0 and free[i - 1] > 0.0:
                for c in range(dim):
                    for q in range(dim):
                        s = 0.0
                        for m in range(dim):
                            s += -k * C[i - 1, c, m] * Dinv[i - 1, m, q]
                        Lf[i, 0, c, q] = s
                for c in range(dim):
                    for q in range(dim):
                        s = 0.0
                        for m in range(dim):
                            s += Lf[i, 0, c, m] * (-k * C[i - 1, m, q])
                        Dp[c, q] -= s
            else:
                for c in range(dim):
                    for q in range(dim):
                        Lf[i, 0, c, q] = 0.0
        _inv(Dp, Dinv[i], dim)


@_jit
def solve(C, free, k, Dinv, Lf, b, x):
    """``x`` from the factors of :func:`factor` and the right-hand side ``b`` (``(n, dim)``; held rows: b)."""
    n, dim = b.shape
    if dim == 2:
        w0 = w1 = 0.0
        for i in range(n):  # forward sweep; x holds Dinv_i w_i
            s0, s1 = b[i, 0], b[i, 1]
            if i > 0:
                s0 -= Lf[i, 0, 0, 0] * w0 + Lf[i, 0, 0, 1] * w1
                s1 -= Lf[i, 0, 1, 0] * w0 + Lf[i, 0, 1, 1] * w1
            x[i, 0] = Dinv[i, 0, 0] * s0 + Dinv[i, 0, 1] * s1
            x[i, 1] = Dinv[i, 1, 0] * s0 + Dinv[i, 1, 1] * s1
            w0, w1 = s0, s1
        x0 = x1 = 0.0
        for i in range(n - 1, -1, -1):  # x_i = Dinv_i w_i + (Dinv_i k C_i) x_i+1 (zero unless both nodes free)
            x0, x1 = (x[i, 0] + Lf[i, 1, 0, 0] * x0 + Lf[i, 1, 0, 1] * x1,
                      x[i, 1] + Lf[i, 1, 1, 0] * x0 + Lf[i, 1, 1, 1] * x1)
            x[i, 0], x[i, 1] = x0, x1
        return
    w = x  # forward sweep in place: x[i + 1] is only read after it was overwritten by the back sweep
    t = np.empty(3)
    for i in range(n):
        for c in range(dim):
            s = b[i, c]
            if i > 0:
                for m in range(dim):
                    s -= Lf[i, 0, c, m] * w[i - 1, m]
            w[i, c] = s
    for i in range(n - 1, -1, -1):
        for c in range(dim):
            s = w[i, c]
            if i < n - 1 and free[i] > 0.0 and free[i + 1] > 0.0:
                for m in range(dim):
                    s -= (-k * C[i, c, m]) * x[i + 1, m]
            t[c] = s
        for c in range(dim):
            s = 0.0
            for m in range(dim):
                s += Dinv[i, c, m] * t[m]
            x[i, c] = s


@_jit
def laplacian(Kb, x, out, add):
    """``out (+)= L(K) x``: ``(L x)_i = K_{i-1} (x_i - x_{i-1}) - K_i (x_{i+1} - x_i)`` (``= -dF/dr x`` for ``K``)."""
    n, dim = x.shape
    if not add:
        for i in range(n):
            for c in range(dim):
                out[i, c] = 0.0
    if dim == 2:
        for j in range(n - 1):
            x0, x1 = x[j + 1, 0] - x[j, 0], x[j + 1, 1] - x[j, 1]
            f0 = Kb[j, 0, 0] * x0 + Kb[j, 0, 1] * x1
            f1 = Kb[j, 1, 0] * x0 + Kb[j, 1, 1] * x1
            out[j, 0] -= f0
            out[j, 1] -= f1
            out[j + 1, 0] += f0
            out[j + 1, 1] += f1
        return
    for j in range(n - 1):
        for c in range(dim):
            f = 0.0
            for q in range(dim):
                f += Kb[j, c, q] * (x[j + 1, q] - x[j, q])
            out[j, c] -= f
            out[j + 1, c] += f


@_jit
def crossing(ra, rb, va, vb, qa, qb, wa, wb, hh, hj, P):
    """First fraction of the step where the segment's switch function changes sign (bisection).

    The segment joins nodes a and b, at ``ra, rb`` with velocities ``va, vb``
    at the step's start and ``qa, qb``, ``wa, wb`` at its end; its length
    inside the step is that of the cubic Hermite interpolants, its elastic
    tension the law's (:func:`~catenaria.discretisation.kernels.law_point`,
    rest length ``hj``): its elastic tension, or for ``"tension_only"``
    ``T_el + c lam'`` with ``lam'`` from the interpolants' derivatives.
    """
    st, tt, sl, stiff, visc = P[7], P[8], P[9], P[10], P[11]
    total = P[12] == _kernels.TENSION_ONLY
    dim = ra.size
    lo, hi = 0.0, 1.0
    taut = True
    for it in range(41):
        th = 0.0 if it == 0 else 0.5 * (lo + hi)
        h00, h10 = 2 * th**3 - 3 * th**2 + 1, th**3 - 2 * th**2 + th
        h01, h11 = -2 * th**3 + 3 * th**2, th**3 - th**2
        g00, g10, g01, g11 = 6 * th**2 - 6 * th, 3 * th**2 - 4 * th + 1, -6 * th**2 + 6 * th, 3 * th**2 - 2 * th
        s = 0.0
        sd = 0.0
        for c in range(dim):
            d = (h00 * (rb[c] - ra[c]) + h10 * hh * (vb[c] - va[c]) + h01 * (qb[c] - qa[c])
                 + h11 * hh * (wb[c] - wa[c]))
            dd = (g00 * (rb[c] - ra[c]) + g10 * hh * (vb[c] - va[c]) + g01 * (qb[c] - qa[c])
                  + g11 * hh * (wb[c] - wa[c])) / hh
            s += d * d
            sd += d * dd
        switch = _kernels.law_point(math.sqrt(s) / hj, 0.0, 0.0, st, tt, sl, stiff, visc, _kernels.SPRING)[1]
        if total:
            switch += visc / hj * sd / math.sqrt(s)
        side = switch > 0.0
        if it == 0:
            taut = side
        elif side == taut:
            lo = th
        else:
            hi = th
    return hi


@_jit
def _impact_rate(P, mass, free, j):
    """``1 /`` the impact time of segment ``j`` drawing taut: ``(visc / h) (1 / m_j + 1 / m_j+1)``."""
    return P[11] / P[2][j] * (free[j] / mass[j] + free[j + 1] / mass[j + 1])


@_jit
def _state(y, idx, r, v, D):
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    for i in range(r.shape[0]):
        for c in range(dim):
            r[i, c] = y[i * p + r0 + c]
            v[i, c] = y[i * p + v0 + c]
        D[i] = y[i * p + iD]


@_jit
def _store(y, r, v, D, idx):
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    for i in range(r.shape[0]):
        for c in range(dim):
            y[i * p + r0 + c] = r[i, c]
            y[i * p + v0 + c] = v[i, c]
        y[i * p + iD] = D[i]


@_jit
def _stage_point(i, krf, kvf, rf, vf, alpha, gam, Yrf, Yvf, grf, gvf):
    """Stage ``i``'s point ``Y_i = y + sum_j alpha_ij k_j`` and ``g = sum_j gamma_ij k_j`` (flat arrays).

    One loop per stage with its own terms only (with the flat combination
    and error loops: 1.15x less per attempt at N = 400 than the loop over
    ``j < i`` per unknown).
    """
    m = rf.size
    if i == 0:
        for q in range(m):
            Yrf[q], Yvf[q], grf[q], gvf[q] = rf[q], vf[q], 0.0, 0.0
    elif i == 1:
        a0, g0 = alpha[1, 0], gam[1, 0]
        for q in range(m):
            Yrf[q], Yvf[q] = rf[q] + a0 * krf[0, q], vf[q] + a0 * kvf[0, q]
            grf[q], gvf[q] = g0 * krf[0, q], g0 * kvf[0, q]
    elif i == 2:
        a0, a1, g0, g1 = alpha[2, 0], alpha[2, 1], gam[2, 0], gam[2, 1]
        for q in range(m):
            Yrf[q] = rf[q] + a0 * krf[0, q] + a1 * krf[1, q]
            Yvf[q] = vf[q] + a0 * kvf[0, q] + a1 * kvf[1, q]
            grf[q] = g0 * krf[0, q] + g1 * krf[1, q]
            gvf[q] = g0 * kvf[0, q] + g1 * kvf[1, q]
    else:
        a0, a1, a2, g0, g1, g2 = alpha[3, 0], alpha[3, 1], alpha[3, 2], gam[3, 0], gam[3, 1], gam[3, 2]
        for q in range(m):
            Yrf[q] = rf[q] + a0 * krf[0, q] + a1 * krf[1, q] + a2 * krf[2, q]
            Yvf[q] = vf[q] + a0 * kvf[0, q] + a1 * kvf[1, q] + a2 * kvf[2, q]
            grf[q] = g0 * krf[0, q] + g1 * krf[1, q] + g2 * krf[2, q]
            gvf[q] = g0 * kvf[0, q] + g1 * kvf[1, q] + g2 * kvf[2, q]


@_jit
def _stage_rhs(K, C, x, g, hh, free, out):
    """``out += -L(K) x - h L(C) g`` (held rows 0): one pass over the segments (:func:`_stage` puts the nodes' part,
    ``h (F - drag M g)``, in ``out``)."""
    n, dim = x.shape
    if dim == 2:
        for j in range(n - 1):
            x0, x1 = x[j + 1, 0] - x[j, 0], x[j + 1, 1] - x[j, 1]
            g0, g1 = hh * (g[j + 1, 0] - g[j, 0]), hh * (g[j + 1, 1] - g[j, 1])
            f0 = K[j, 0, 0] * x0 + K[j, 0, 1] * x1 + C[j, 0, 0] * g0 + C[j, 0, 1] * g1
            f1 = K[j, 1, 0] * x0 + K[j, 1, 1] * x1 + C[j, 1, 0] * g0 + C[j, 1, 1] * g1
            out[j, 0] += f0
            out[j, 1] += f1
            out[j + 1, 0] -= f0
            out[j + 1, 1] -= f1
    else:
        for j in range(n - 1):
            for c in range(dim):
                f = 0.0
                for q in range(dim):
                    f += K[j, c, q] * (x[j + 1, q] - x[j, q]) + hh * C[j, c, q] * (g[j + 1, q] - g[j, q])
                out[j, c] += f
                out[j + 1, c] -= f
    for p in range(n):
        if free[p] <= 0.0:
            for c in range(dim):
                out[p, c] = 0.0


@_jit
def _stage(i, krf, kvf, Fsum, Gsum, Psum, hh, P, mass, free, freem, C, K, Bk, Dinv, Lf, Yr, Yv, gv, F, Fd, w1, w2,
           wb, flat):
    """Stage ``i``: ``kr, kv`` of ``(I - gamma h J) k_i = h f(Y_i) + h J sum_j gamma_ij k_j``, ``F, Fd = f(Y_i)``.

    Adds the stage's share of the step's damping impulse to ``Fsum, Gsum``
    (the impulse is ``Fsum - (L(C) + drag M) Gsum``). ``freem``: ``free`` per
    unknown; ``krf, kvf`` ``(4, n dim)``; ``flat``: the flat arrays under
    ``Yr, Yv, gr, gv, w1, Fsum, Gsum``.
    """
    n, dim = Yr.shape
    m = n * dim
    drag = P[3]
    bi = wb[i]
    k = GAMMA * hh
    Yrf, Yvf, grf, gvf, w1f, Fsf, Gsf = flat
    gr = grf.reshape(n, dim)
    # one pass over the nodes: the stage's dissipated power; k_r = rho + k k_v with rho = h (V + g_v); and the
    # nodes' part of A k_v = h F - L(K)(h g_r + k rho) - h (L(C) + drag M) g_v (_stage_rhs adds the segments')
    for p in range(n):
        pw = 0.0
        for c in range(dim):
            pw -= Fd[p, c] * Yv[p, c]
            rho = hh * (Yv[p, c] + gv[p, c])
            w1[p, c] = hh * gr[p, c] + k * rho
            Yr[p, c] = rho
            w2[p, c] = hh * (F[p, c] - drag * mass[p] * gv[p, c])
        Psum[p] += bi * hh * pw
    _stage_rhs(K, C, w1, gv, hh, free, w2)
    solve(Bk, free, k, Dinv, Lf, w2, w1)
    Fdf = Fd.reshape(m)
    bh = bi * hh
    for q in range(m):  # the held nodes' rows of k are zero (freem; their rows of w1 are already)
        kvf[i, q] = w1f[q]
        krf[i, q] = (Yrf[q] + k * w1f[q]) * freem[q]
        # the damping impulse, weighted: h Fd(Y_i) - (L(C) + drag M)(h g_v + k k_v) (held rows unread)
        Fsf[q] += bh * Fdf[q]
        Gsf[q] += bi * (hh * gvf[q] + k * w1f[q])


@_jit
def _combine(krf, kvf, rf, vf, b, be, rnf, vnf, erf, evf):
    """The step's solution ``rn, vn = y + sum b_i k_i`` and the error ``er, ev = sum (b_i - bhat_i) k_i`` (flat)."""
    m = rf.size
    b0, b1, b2, b3, e0, e1, e2, e3 = b[0], b[1], b[2], b[3], be[0], be[1], be[2], be[3]
    for q in range(m):
        rnf[q] = rf[q] + b0 * krf[0, q] + b1 * krf[1, q] + b2 * krf[2, q] + b3 * krf[3, q]
        vnf[q] = vf[q] + b0 * kvf[0, q] + b1 * kvf[1, q] + b2 * kvf[2, q] + b3 * kvf[3, q]
        erf[q] = e0 * krf[0, q] + e1 * krf[1, q] + e2 * krf[2, q] + e3 * krf[3, q]
        evf[q] = e0 * kvf[0, q] + e1 * kvf[1, q] + e2 * kvf[2, q] + e3 * kvf[3, q]


@_jit
def _filter(Ks, Bk, free, mass, k, Dinv, Lf, er, ev, wr, wv):
    """Shampine's filtered estimate ``(I - gamma h J)^-1 e`` of the error ``er, ev`` (in place; ``wr, wv`` scratch).

    It damps the impact's stiff transient in the estimate (N = 100, rtol
    5e-5: 2 517 -> 2 296 attempts, same error; in every step: as many fewer
    attempts, but a solve more per attempt): ``x_v = A^-1 (M e_v - k L(K)
    e_r)``, ``x_r = e_r + k x_v``.
    """
    n, dim = er.shape
    laplacian(Ks, er, wr, False)
    for i in range(n):
        for c in range(dim):
            wv[i, c] = (mass[i] * ev[i, c] - k * wr[i, c]) if free[i] > 0.0 else 0.0
    solve(Bk, free, k, Dinv, Lf, wv, ev)
    for i in range(n):
        for c in range(dim):
            er[i, c] += k * ev[i, c]


@_jit
def _error_norm(erf, evf, atol_r, atol_v, tr, tv):
    """The max norm of the error estimate: positions against ``atol_r + tr``, velocities against ``atol_v + tv``
    (inf where an estimate is NaN)."""
    err = 0.0
    for q in range(erf.size):
        e = abs(erf[q]) / (atol_r[q] + tr)
        if e > err or e != e:
            err = e if e == e else math.inf
        e = abs(evf[q]) / (atol_v[q] + tv)
        if e > err or e != e:
            err = e if e == e else math.inf
    return err


@_jit
def advance(y, t, t_end, h, rtol, atol, hmax, max_steps, P, idx, mass, free, stats, mask):
    """Step ``y`` (in place) from ``t`` to exactly ``t_end`` with ROS34PW2, step control and located switches.

    ``h <= 0``: the first step is chosen here. ``mask``: each segment's
    branch of the law (1 taut, 0 slack), carried from call to call; a
    negative first entry: taken from the state. Returns ``t, h_next, status``.
    """
    p, r0, v0 = idx[0], idx[2], idx[3]
    n, dim = mass.size, idx[1]
    N = n - 1
    m = n * dim  # the (n, dim) arrays the loops over every unknown see flat are views of flat ones
    rf, vf, rnf, vnf, w1f, w2f = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    Yrf, Yvf, grf, gvf, Fsf, Gsf = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    r, v, rn, vn, w1, w2 = (rf.reshape(n, dim), vf.reshape(n, dim), rnf.reshape(n, dim), vnf.reshape(n, dim),
                            w1f.reshape(n, dim), w2f.reshape(n, dim))
    Yr, Yv, gr, gv, Fsum, Gsum = (Yrf.reshape(n, dim), Yvf.reshape(n, dim), grf.reshape(n, dim), gvf.reshape(n, dim),
                                  Fsf.reshape(n, dim), Gsf.reshape(n, dim))
    flat = (Yrf, Yvf, grf, gvf, w1f, Fsf, Gsf)
    D = np.empty(n)
    _state(y, idx, r, v, D)
    F, Fd = np.empty((n, dim)), np.empty((n, dim))
    nb = N * dim * dim  # the segment blocks, flat under their (N, dim, dim) views
    Cf, Kf, Csf, Ksf, Bkf = np.zeros(nb), np.zeros(nb), np.zeros(nb), np.zeros(nb), np.empty(nb)
    C, K, Cs, Ks, Bk = (Cf.reshape(N, dim, dim), Kf.reshape(N, dim, dim), Csf.reshape(N, dim, dim),
                        Ksf.reshape(N, dim, dim), Bkf.reshape(N, dim, dim))
    Dinv, Lf = np.empty((n, dim, dim)), np.zeros((n, 2, dim, dim))
    el0, el1, elx = np.empty(N), np.empty(N), np.empty(N)
    kr, kv = np.empty((4, m)), np.empty((4, m))  # the stages' k, flat
    Psum = np.empty(n)
    impact = 0  # steps since the last snap that still book D as the damping impulse's work
    alpha, gam = np.zeros((4, 3)), np.zeros((4, 3))
    b, be = np.empty(4), np.empty(4)
    for i in range(4):
        b[i], be[i] = B[i], B[i] - BHAT[i]
        for j in range(3):
            alpha[i, j], gam[i, j] = ALPHA[i][j], GAMMAS[i][j]
    slack = P[12] != _kernels.SPRING  # a law that carries compression has one branch: nothing to switch
    impacts = P[12] == _kernels.SLACK  # a snap of "slack" is an impact; "tension_only"'s switch is a kink
    if mask[0] < 0.0:
        chain_forces(r, v, mask, P, F, Fd, el0, C, K, False)
        for j in range(N):
            mask[j] = 1.0 if el0[j] > 0.0 or not slack else 0.0
    chain_forces(r, v, mask, P, F, Fd, el0, Cs, Ks, True)
    stats[RHS_CALLS] += 1
    grp, ths = np.zeros(N), np.empty(N)  # segments switched together with the located one; crossings
    dD = np.empty(n)  # the step's D
    F0, Fd0 = F.copy(), Fd.copy()  # the forces at the step's start
    if h <= 0.0:
        h = min(hmax, t_end - t, 1e-4)
    hmin = 16.0 * 2.2e-16 * max(abs(t), abs(t_end))
    attempts = 0
    rejected = False
    unchecked = 0  # accepted steps after a snap that may still skip the error test ...
    h_resume = 0.0  # ... until the step is back at the one the snap cut
    window = min(SWITCH_WINDOW, 10.0 * rtol)
    atol_r, atol_v = np.empty(m), np.empty(m)  # per unknown, inf on the held nodes (they carry no error)
    freem = np.empty(m)
    for i_ in range(n):
        for c in range(dim):
            freem[i_ * dim + c] = free[i_]
            atol_r[i_ * dim + c] = atol[i_ * p + r0 + c] if free[i_] > 0.0 else math.inf
            atol_v[i_ * dim + c] = atol[i_ * p + v0 + c] if free[i_] > 0.0 else math.inf
    while t < t_end:
        if attempts >= max_steps:
            _store(y, r, v, D, idx)
            return t, h, BUDGET
        last = t + 1.1 * h >= t_end
        hh = t_end - t if last else min(h, hmax)
        attempts += 1
        k = GAMMA * hh
        for q in range(nb):
            Bkf[q] = Csf[q] + k * Ksf[q]
        factor(Bk, mass, free, P[3], k, Dinv, Lf)
        Fsum[:] = 0.0
        Gsum[:] = 0.0
        Psum[:] = 0.0
        for i in range(4):
            _stage_point(i, kr, kv, rf, vf, alpha, gam, Yrf, Yvf, grf, gvf)
            if i == 0:  # the step's start, whose forces the last accepted step left
                _stage(i, kr, kv, Fsum, Gsum, Psum, hh, P, mass, free, freem, Cs, Ks, Bk, Dinv, Lf, Yr, Yv, gv, F0, Fd0,
                       w1, w2, b, flat)
            else:
                chain_forces(Yr, Yv, mask, P, F, Fd, elx, C, K, False)
                _stage(i, kr, kv, Fsum, Gsum, Psum, hh, P, mass, free, freem, Cs, Ks, Bk, Dinv, Lf, Yr, Yv, gv, F, Fd,
                       w1, w2, b, flat)
        stats[RHS_CALLS] += 3
        vmax = 0.0  # the line's largest speed at either end of the step: the scale of the velocities' error
        _combine(kr, kv, rf, vf, b, be, rnf, vnf, w1f, w2f)
        for q in range(vf.size):
            vmax = max(vmax, abs(vf[q]), abs(vnf[q]))
        tv, tr = rtol * vmax, rtol * P[6]
        unchecked_step = unchecked > 0
        if impact > 0 and not unchecked_step:
            _filter(Ks, Bk, free, mass, k, Dinv, Lf, w1, w2, Yr, Yv)
        err = _error_norm(w1f, w2f, atol_r, atol_v, tr, tv)
        if impact > 0 and unchecked_step and err > IMPACT_ERR_MAX:  # the filtered estimate decides (it is smaller)
            _filter(Ks, Bk, free, mass, k, Dinv, Lf, w1, w2, Yr, Yv)
            err = _error_norm(w1f, w2f, atol_r, atol_v, tr, tv)
        bypass = unchecked_step and err <= IMPACT_ERR_MAX
        if bypass:
            err = 0.0
        if err > 1.0:
            stats[REJECTED] += 1
            rejected = True
            h = hh * max(0.2, 0.9 / err ** (1.0 / 3.0)) if err < math.inf else 0.2 * hh
            if h < hmin:
                _store(y, r, v, D, idx)
                return t, h, TOO_SMALL
            continue
        chain_forces(rn, vn, mask, P, F, Fd, el1, C, K, True)
        stats[RHS_CALLS] += 1
        if impact > 0:  # an impact: the work of the step's damping impulse, Fsum - (L(C) + drag M) Gsum
            laplacian(Cs, Gsum, w1, False)
            for i_ in range(n):
                dD[i_] = 0.0
                for c in range(dim):
                    dD[i_] -= (Fsum[i_, c] - w1[i_, c] - P[3] * mass[i_] * Gsum[i_, c]) * 0.5 * (v[i_, c] + vn[i_, c])
        else:  # smooth: the stages' quadrature of the dissipated power (third order)
            for i_ in range(n):
                dD[i_] = Psum[i_]
        theta = 1.0  # the fraction of the step kept: it ends at its first switch
        if slack:
            first, jmin = 2.0, -1
            for j in range(N):
                ths[j] = 2.0
                if (el1[j] > 0.0) != (mask[j] > 0.0) and (el0[j] > 0.0) == (mask[j] > 0.0):
                    ths[j] = crossing(r[j], r[j + 1], v[j], v[j + 1], rn[j], rn[j + 1], vn[j], vn[j + 1], hh,
                                      P[2][j], P)
                    if ths[j] < first:
                        first, jmin = ths[j], j
            if jmin >= 0 and first < 0.999:
                for j in range(N):  # the crossings within a small fraction of an impact time switch together
                    if ths[j] < 1.0 and (ths[j] - first) * hh * _impact_rate(P, mass, free, j) <= window:
                        grp[j] = 1.0
                grp[jmin] = 1.0
                stats[SWITCHES] += 1
                theta = max(first, 1e-6)
                last = False
                # the state at the switch from the step's cubic Hermite interpolants (positions from the
                # velocities, velocities from the accelerations, D from the dissipated power): the step is
                # not redone (N = 100: 6 % fewer force evaluations, the same error)
                th = theta
                h00, h10 = 2 * th**3 - 3 * th**2 + 1, th**3 - 2 * th**2 + th
                h01, h11 = -2 * th**3 + 3 * th**2, th**3 - th**2
                for i_ in range(n):
                    pw0 = pw = 0.0  # the dissipated power at the step's start and end
                    for c in range(dim):
                        a0 = F0[i_, c] * free[i_] / mass[i_]  # the accelerations at the start and end
                        a1 = F[i_, c] * free[i_] / mass[i_]
                        pw0 -= Fd0[i_, c] * v[i_, c]
                        pw -= Fd[i_, c] * vn[i_, c]
                        rq = h00 * r[i_, c] + h10 * hh * v[i_, c] + h01 * rn[i_, c] + h11 * hh * vn[i_, c]
                        vn[i_, c] = h00 * v[i_, c] + h10 * hh * a0 + h01 * vn[i_, c] + h11 * hh * a1
                        rn[i_, c] = rq
                    if impact > 0:
                        dD[i_] *= th
                    else:
                        dD[i_] = h01 * dD[i_] + hh * (h10 * pw0 + h11 * pw)
                hh *= th
                # the switch functions there (the other segments' branches); the forces and blocks of the new
                # branches follow below
                chain_forces(rn, vn, mask, P, F, Fd, el1, C, K, False)
                stats[RHS_CALLS] += 1
        stats[STEPS] += 1
        if bypass:
            unchecked -= 1
        if impact > 0:
            impact -= 1
        for i_ in range(n):
            if free[i_] > 0.0:
                D[i_] += dD[i_]
        switched = False
        h_impact = math.inf
        for j in range(N):
            if slack and ((el1[j] > 0.0) != (mask[j] > 0.0) or grp[j] > 0.0):
                mask[j] = 1.0 - mask[j]
                switched = True
                if mask[j] > 0.0 and impacts:
                    impact = IMPACT_STEPS
                if grp[j] > 0.0 and mask[j] > 0.0 and impacts:  # a located snap: the step restarts at the impact's time
                    rate = _impact_rate(P, mass, free, j)
                    h_impact = min(h_impact, 1.0 / rate) if rate > 0.0 else h_impact
            grp[j] = 0.0
        r, rn, rf, rnf = rn, r, rnf, rf  # the end is the next step's start (swapped, not copied)
        v, vn, vf, vnf = vn, v, vnf, vf
        if switched:
            chain_forces(r, v, mask, P, F, Fd, el0, Cs, Ks, True)
            stats[RHS_CALLS] += 1
        else:  # ... and so are its tensions and blocks
            el0, el1 = el1, el0
            Cs, C, Csf, Cf = C, Cs, Cf, Csf
            Ks, K, Ksf, Kf = K, Ks, Kf, Ksf
        F0, F = F, F0  # ... and its forces
        Fd0, Fd = Fd, Fd0
        t = t_end if last else t + hh
        fac = min(5.0, max(0.2, 0.9 / err ** (1.0 / 3.0))) if err > 0.0 else 5.0
        if rejected:  # no growth right after a rejection (Hairer, Norsett & Wanner II.4)
            fac = min(fac, 1.0)
            rejected = False
        if theta < 1.0:  # a step shortened to a switch: go on with the step it was cut from
            h = max(h, hh / theta)
            # after a snap, from the impact's time scale: the controller grows the step from there in a few
            # steps instead of finding it by rejections (N = 100: 650 -> 230 rejections, rtol 1e-2)
            if h_impact < math.inf:
                h_resume = max(h, h_resume) if unchecked > 0 else h  # a snap during the growth: the same target
                h = min(h, IMPACT_START * h_impact)
                unchecked = IMPACT_UNCHECKED
        elif bypass:  # back to the step the snap cut, doubling
            h = min(IMPACT_GROWTH * hh, max(h_resume, hh))
            if h >= h_resume:
                unchecked = 0
        elif last:
            h = max(h, fac * hh)
        else:
            h = fac * hh
    _store(y, r, v, D, idx)
    return t, h, REACHED


def _warm_up() -> None:
    """Load (the first time ever: compile) the scheme with the argument types a run passes.

    Done when the module is first imported (at a run's first IMEX phase,
    before its first step): the cached machine code loads in a fraction of
    a second, and the steps then all cost the same.
    """
    from types import SimpleNamespace

    from ..discretisation.kernels import layout_index

    for dim in (2, 3):
        N, p = 2, 2 * dim + 2
        idx = layout_index(SimpleNamespace(per_node=p, dim=dim, r=slice(0, dim), v=slice(dim, 2 * dim), D=2 * dim,
                                           W=2 * dim + 1, redistribution=False))
        y = np.zeros((N + 1) * p)
        y[p::p] = 1.1 * np.arange(1, N + 1)  # nodes along x, segments stretched by 10 %
        mass, h = np.ones(N + 1), np.ones(N)
        P = (idx, mass, h, 0.0, 0.0, 1.0, 2.0, np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([1.0]), 1.0,
             0.1, _kernels.SLACK)
        free = np.array([0.0, 1.0, 1.0])
        advance(y, 0.0, 1e-3, 0.0, 1e-6, np.full(y.size, 1e-9), math.inf, 10, P, idx, mass, free, np.zeros(4),
                np.full(N, -1.0))


_warm_up()
