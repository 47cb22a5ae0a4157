"""An implicit-explicit (IMEX) step for the chain: springs and gravity explicit, damping implicit.

The stiffness of the damped chain is in its damping: Kelvin-Voigt makes
every axial mode above ``2 / tau`` overdamped, with ``lambda ~ -tau omega^2``
up to ``4 SE tau / (lam h^2)``, and the transverse relaxation does the same
for the transverse modes. Those forces are linear in the velocities at
fixed positions (``f_j = C_j (v_{j+1} - v_j)``, drag ``-c m v``;
:func:`.forces.split_forces`), so an implicit treatment of them costs one
block-tridiagonal solve (``dim x dim`` blocks, O(N)), while the springs
and gravity stay explicit. With the damping implicit, the overdamped modes
are stable up to a step of ~``2 tau``, whatever the mesh: the step is set by
accuracy, not by the grid.

Scheme: ARS(2,2,2) (Ascher, Ruuth & Spiteri 1997, Appl. Numer. Math. 25,
151-167): second order, the implicit part L-stable and stiffly accurate
(``y_{n+1}`` is the last stage), so a snap -- a segment drawing taut, its
Kelvin-Voigt force switching on, a near-inelastic impact resolved in
``~1 / (tau omega^2)`` -- is stepped over as the impulse it is, not
resolved. Positions follow ``r' = v`` with the explicit tableau; the
dissipated energy ``D`` is a quadrature with the explicit weights.

Error estimate: the difference to the trapezoidal rule, ``r_n + h (v_n +
v_{n+1}) / 2`` and ``M v_n + h (F_n + F_{n+1}) / 2`` (also second order;
both exact for a constant acceleration, so free fall costs nothing), the
velocity part filtered through the step's own implicit operator
(``(M + gamma h C)^{-1}``, the Hairer-Wanner device for stiff estimates:
the stiff components a near-instant impact relaxes do not count as error),
in the max norm over positions and velocities (a snap is local: an RMS over
every unknown would dilute its error by ``sqrt(N)``); step factor
``0.9 err^(-1/3)`` within [0.2, 5], no growth right after a rejection.
"""

from __future__ import annotations

import math

import numpy as np

from .forces import _jit, split_forces

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
DELTA = 1.0 - 1.0 / (2.0 * GAMMA)

#: statuses of :func:`advance`
REACHED, BUDGET, TOO_SMALL = 0, 1, 2
#: stats slots (accumulated over calls): accepted, rejected, force evaluations, linear solves
STEPS, REJECTED, RHS_CALLS, SOLVES = 0, 1, 2, 3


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
    p00 = p01 = p11 = 0.0  # previous pivot's inverse (symmetric)
    for i in range(n):
        if free[i] > 0.0:
            m = mass[i] * (1.0 + k * drag)
            d00, d01, d11 = m, 0.0, m
            if i > 0:
                d00 += k * C[i - 1, 0, 0]
                d01 += k * C[i - 1, 0, 1]
                d11 += k * C[i - 1, 1, 1]
            if i < n - 1:
                d00 += k * C[i, 0, 0]
                d01 += k * C[i, 0, 1]
                d11 += k * C[i, 1, 1]
            if i > 0 and free[i - 1] > 0.0:
                a00, a01, a11 = -k * C[i - 1, 0, 0], -k * C[i - 1, 0, 1], -k * C[i - 1, 1, 1]
                # L = A Dinv_{i-1};  D -= L A (A symmetric)
                l00 = a00 * p00 + a01 * p01
                l01 = a00 * p01 + a01 * p11
                l10 = a01 * p00 + a11 * p01
                l11 = a01 * p01 + a11 * p11
                Lf[i, 0, 0], Lf[i, 0, 1], Lf[i, 1, 0], Lf[i, 1, 1] = l00, l01, l10, l11
                d00 -= l00 * a00 + l01 * a01
                d01 -= l00 * a01 + l01 * a11
                d11 -= l10 * a01 + l11 * a11
            else:
                Lf[i, 0, 0] = Lf[i, 0, 1] = Lf[i, 1, 0] = Lf[i, 1, 1] = 0.0
        else:
            d00, d01, d11 = 1.0, 0.0, 1.0
            Lf[i, 0, 0] = Lf[i, 0, 1] = Lf[i, 1, 0] = Lf[i, 1, 1] = 0.0
        det = d00 * d11 - d01 * d01
        p00, p01, p11 = d11 / det, -d01 / det, d00 / det
        Dinv[i, 0, 0], Dinv[i, 0, 1], Dinv[i, 1, 0], Dinv[i, 1, 1] = p00, p01, p01, p11


@_jit
def factor(C, mass, free, drag, k, Dinv, Lf):
    """Block LU of ``M (1 + k drag) + k L(C)`` (``L`` the damping Laplacian; held nodes: identity rows).

    ``Dinv[i]`` the inverted pivot blocks, ``Lf[i]`` the elimination factors
    (block Thomas), for :func:`solve`. The matrix is symmetric positive
    definite (``C_j`` are), so no pivoting is needed.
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
            # A_i = -k C_{i-1} (if both nodes free), B_{i-1} = A_i^T = A_i (C symmetric)
            if free[i] > 0.0 and free[i - 1] > 0.0:
                for c in range(dim):
                    for q in range(dim):
                        s = 0.0
                        for m in range(dim):
                            s += -k * C[i - 1, c, m] * Dinv[i - 1, m, q]
                        Lf[i, c, q] = s
                for c in range(dim):
                    for q in range(dim):
                        s = 0.0
                        for m in range(dim):
                            s += Lf[i, c, m] * (-k * C[i - 1, m, q])
                        Dp[c, q] -= s
            else:
                for c in range(dim):
                    for q in range(dim):
                        Lf[i, c, q] = 0.0
        _inv(Dp, Dinv[i], dim)


@_jit
def solve(C, free, k, Dinv, Lf, b, x):
    """``x`` from the factors of :func:`factor` and the right-hand side ``b`` (``(n, dim)``; held rows: b)."""
    n, dim = b.shape
    if dim == 2:
        w0 = w1 = 0.0
        for i in range(n):  # forward sweep, in place in x
            s0, s1 = b[i, 0], b[i, 1]
            if i > 0:
                s0 -= Lf[i, 0, 0] * w0 + Lf[i, 0, 1] * w1
                s1 -= Lf[i, 1, 0] * w0 + Lf[i, 1, 1] * w1
            x[i, 0], x[i, 1] = s0, s1
            w0, w1 = s0, s1
        x0 = x1 = 0.0
        for i in range(n - 1, -1, -1):
            t0, t1 = x[i, 0], x[i, 1]
            if i < n - 1 and free[i] > 0.0 and free[i + 1] > 0.0:
                t0 += k * (C[i, 0, 0] * x0 + C[i, 0, 1] * x1)
                t1 += k * (C[i, 1, 0] * x0 + C[i, 1, 1] * x1)
            x0 = Dinv[i, 0, 0] * t0 + Dinv[i, 0, 1] * t1
            x1 = Dinv[i, 1, 0] * t0 + Dinv[i, 1, 1] * t1
            x[i, 0], x[i, 1] = x0, x1
        return
    w = x  # forward sweep in place: x[i + 1] is only read after it was overwritten by the back sweep
    t = np.empty(3)
    for i in range(n):
        for c in range(dim):
            s = b[i, c]
            if i > 0:
                for m in range(dim):
                    s -= Lf[i, c, m] * w[i - 1, m]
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
def _damping(C, drag, mass, v, out):
    """Velocity-dependent force per node, ``f_j = C_j du_j`` and drag; returns the dissipated power per node."""
    n, dim = v.shape
    diss = np.zeros(n)
    for i in range(n):
        vv = 0.0
        for c in range(dim):
            out[i, c] = -drag * mass[i] * v[i, c]
            vv += v[i, c] * v[i, c]
        diss[i] += drag * mass[i] * vv
    for j in range(n - 1):
        pw = 0.0
        for c in range(dim):
            f = 0.0
            for q in range(dim):
                f += C[j, c, q] * (v[j + 1, q] - v[j, q])
            out[j, c] += f
            out[j + 1, c] -= f
            pw += f * (v[j + 1, c] - v[j, c])
        diss[j] += pw  # segment j booked at node j, as the chain does
    return diss


@_jit
def _store(y, r, v, D, idx):
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    for i in range(r.shape[0]):
        for c in range(dim):
            y[i * p + r0 + c] = r[i, c]
            y[i * p + v0 + c] = v[i, c]
        y[i * p + iD] = D[i]


@_jit
def advance(y, t, t_end, h, rtol, atol, hmax, max_steps, P, idx, mass, free, stats):
    """Step ``y`` (in place) from ``t`` to exactly ``t_end`` with ARS(2,2,2) and step control.

    ``h <= 0``: the first step is chosen here. Returns ``t, h_next, status``.
    """
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    n = mass.size
    N = n - 1
    r = np.empty((n, dim))
    v = np.empty((n, dim))
    D = np.empty(n)
    for i in range(n):
        for c in range(dim):
            r[i, c] = y[i * p + r0 + c]
            v[i, c] = y[i * p + v0 + c]
        D[i] = y[i * p + iD]
    C1 = np.empty((N, dim, dim))
    C2 = np.empty((N, dim, dim))
    C3 = np.empty((N, dim, dim))
    Dinv = np.empty((n, dim, dim))
    Lf = np.zeros((n, dim, dim))
    fd = np.empty((n, dim))
    r2 = np.empty((n, dim))
    v2 = np.empty((n, dim))
    r3 = np.empty((n, dim))
    v3 = np.empty((n, dim))
    b = np.empty((n, dim))
    fd2 = np.empty((n, dim))
    fd3 = np.empty((n, dim))
    est = np.empty((n, dim))
    estf = np.empty((n, dim))
    net1, net2, net3 = np.empty((n, dim)), np.empty((n, dim)), np.empty((n, dim))

    split_forces(r, P, C1, net1)
    stats[RHS_CALLS] += 1
    d1 = _damping(C1, P[3], mass, v, fd)
    if h <= 0.0:
        h = min(hmax, t_end - t, 1e-3)
    hmin = 16.0 * 2.2e-16 * max(abs(t), abs(t_end))
    attempts = 0
    rejected = False
    drag = P[3]
    while t < t_end:
        if attempts >= max_steps:
            _store(y, r, v, D, idx)
            return t, h, BUDGET
        last = t + 1.1 * h >= t_end
        hh = t_end - t if last else min(h, hmax)
        k = GAMMA * hh
        attempts += 1
        # stage 2 (c = gamma): positions explicit, velocities implicit in the damping
        for i in range(n):
            for c in range(dim):
                r2[i, c] = r[i, c] + k * v[i, c]
        split_forces(r2, P, C2, net2)
        factor(C2, mass, free, drag, k, Dinv, Lf)
        for i in range(n):
            for c in range(dim):
                b[i, c] = (mass[i] * v[i, c] + k * net1[i, c]) if free[i] > 0.0 else v[i, c]
        solve(C2, free, k, Dinv, Lf, b, v2)
        d2 = _damping(C2, drag, mass, v2, fd2)
        # stage 3 (c = 1) = the new state (stiffly accurate)
        for i in range(n):
            for c in range(dim):
                r3[i, c] = r[i, c] + hh * (DELTA * v[i, c] + (1.0 - DELTA) * v2[i, c])
        split_forces(r3, P, C3, net3)
        stats[RHS_CALLS] += 2
        factor(C3, mass, free, drag, k, Dinv, Lf)
        for i in range(n):
            for c in range(dim):
                if free[i] > 0.0:
                    b[i, c] = mass[i] * v[i, c] + hh * (DELTA * net1[i, c] + (1.0 - DELTA) * net2[i, c]
                                                        + (1.0 - GAMMA) * fd2[i, c])
                else:
                    b[i, c] = v[i, c]
        solve(C3, free, k, Dinv, Lf, b, v3)
        stats[SOLVES] += 2
        # error: the difference to the trapezoidal rule (also second order; both exact for a constant
        # acceleration), the velocity part filtered by the implicit operator
        d3 = _damping(C3, drag, mass, v3, fd3)
        err = 0.0
        for i in range(n):
            for c in range(dim):
                if free[i] > 0.0:
                    est[i, c] = mass[i] * (v3[i, c] - v[i, c]) - 0.5 * hh * (net1[i, c] + fd[i, c] + net3[i, c]
                                                                             + fd3[i, c])
                else:
                    est[i, c] = 0.0
        solve(C3, free, k, Dinv, Lf, est, estf)
        for i in range(n):
            for c in range(dim):
                er = r3[i, c] - r[i, c] - 0.5 * hh * (v[i, c] + v3[i, c])
                q = abs(er) / (atol[i * p + r0 + c] + rtol * max(abs(r[i, c]), abs(r3[i, c])))
                if q > err or q != q:
                    err = q if q == q else math.inf
                q = abs(estf[i, c]) / (atol[i * p + v0 + c] + rtol * max(abs(v[i, c]), abs(v3[i, c])))
                if q > err or q != q:
                    err = q if q == q else math.inf
        if err > 1.0:
            stats[REJECTED] += 1
            rejected = True
            h = hh * max(0.2, 0.9 / err ** (1.0 / 3.0)) if err < math.inf else 0.2 * hh
            if h < hmin:
                _store(y, r, v, D, idx)
                return t, h, TOO_SMALL
            continue
        stats[STEPS] += 1
        for i in range(n):
            D[i] += hh * (DELTA * d1[i] + (1.0 - DELTA) * d2[i])
            for c in range(dim):
                r[i, c] = r3[i, c]
                v[i, c] = v3[i, c]
                net1[i, c] = net3[i, c]
                fd[i, c] = fd3[i, c]
        d1 = d3
        for j in range(N):
            for c in range(dim):
                for q in range(dim):
                    C1[j, c, q] = C3[j, c, q]
        t = t_end if last else t + hh
        fac = min(5.0, max(0.2, 0.9 / err ** (1.0 / 3.0))) if err > 0.0 else 5.0
        if rejected:  # no growth right after a rejection (Hairer, Norsett & Wanner II.4)
            fac = min(fac, 1.0)
            rejected = False
        if last:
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

    N, p = 2, 6
    idx = layout_index(SimpleNamespace(per_node=p, dim=2, r=slice(0, 2), v=slice(2, 4), D=4, W=5,
                                       redistribution=False))
    y = np.zeros((N + 1) * p)
    y[p::p] = 1.1 * np.arange(1, N + 1)  # nodes along x, segments stretched by 10 %
    mass, h = np.ones(N + 1), np.ones(N)
    P = (idx, mass, h, 0.0, 0.0, 1.0, 2.0, np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([1.0]), 1.0,
         0.1, True)
    free = np.array([0.0, 1.0, 1.0])
    advance(y, 0.0, 1e-3, 0.0, 1e-6, np.full(y.size, 1e-9), math.inf, 10, P, idx, mass, free, np.zeros(4))


_warm_up()
