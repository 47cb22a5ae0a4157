"""The chain's physics for the `imex` step: the only adapter between the kernels and :mod:`.scheme`.

:func:`chain_forces` evaluates the chain's string law (the kernels'
:func:`~catenaria.discretisation.kernels.law_point`) and the segment forces
of :meth:`Chain.residual` in one pass, each segment on a branch of the law
the scheme holds fixed within a step, and the blocks of the force Jacobian
the linearly implicit step needs (damping ``C_j``, stiffness ``K_j``). The
step never sees the kernels' internals; a change of the kernels'
signatures touches :func:`rhs_parameters` and :func:`chain_forces` only.

What an explicit phase can take (:func:`unsupported`): the elastic string
(the redistribution model is a DAE: it stays on IDA), compiled kernels,
ends that are still supports or free, constant gravity and the linear
drag (the fused terms of the core kernel; point masses only add to the node
masses it reads), no surfaces (their rows are algebraic), and no other physics term: a field, a fluid's loads or
added mass, a body's drag or a seabed run on IDA, which assembles every term.
"""

from __future__ import annotations

import math

import numpy as np

from ..discretisation import kernels as _kernels
from ..jit import MAXDIM
from ..jit import jit as _jit
from ..physics.ends import Forced


def unsupported(chain, gravity, t0: float, t1: float) -> str | None:
    """Why the IMEX scheme cannot take this phase of ``chain`` on ``[t0, t1]`` (None: it can)."""
    if chain.redistribution:
        return "the redistribution model is a DAE (length constraint)"
    if chain.surfaces is not None:
        return "a string on surfaces is a DAE (a constraint per node)"
    if chain.kernels != "compiled":
        return "run.kernels = 'numpy'"
    if chain._extra or chain._segment_terms or chain.inertia is not None or chain.end_bodies:
        names = sorted({term.name for term in (*chain._extra, *chain._segment_terms)}
                       | ({"added mass"} if chain.inertia is not None else set())
                       | ({"end body"} if chain.end_bodies else set()))
        return f"physics terms beyond gravity and drag ({', '.join(names)})"
    for end in chain.ends:
        if end.held and end.moves:
            return "a support moves"
        if not end.held and not (isinstance(end, Forced) and end.force is None):
            return f"a {end.kind} end"
    if gravity.ramp_time > 0 and t0 < gravity.ramp_time:
        return "gravity is ramped"
    return None


def rhs_parameters(chain, gravity, t: float) -> tuple:
    """Everything :func:`chain_forces` needs, as one tuple (built once per phase)."""
    table = chain._ktable
    drag, tau_t = chain._kdamp
    return (chain._kidx, chain._kmass, chain._kh, drag, tau_t, float(gravity.value(t)), float(chain.length),
            table[0], table[1], table[2], table[3], table[4], table[5])


@_jit
def _branch(elastic, slope, visc, rate, L, hj, tau_t, on, mode):
    """One segment on its branch: ``fe, fa, a, kv, ks, kg, switch``.

    The axial force ``fe + fa`` (``fe`` the stored share, ``fa`` the
    dissipating one), the transverse lag ``a``, the blocks' coefficients
    (``C = kv e e^T + a (I - e e^T)``; ``K``'s axial ``ks`` and the geometric
    ``kg`` of :func:`step_forces`, :func:`_rotation_stiffness` for the rest)
    and the function whose sign change switches the branch. ``on``: the
    taut (pulling) branch. A tension-only law (``"slack"``): the elastic
    tension switches; off, no force. The continuous tension-only law: the
    total tension ``T_el + c lam'`` switches; on, it is that total
    (extrapolated), off it is zero (the stored share cancelled by the
    dissipating one, whose power is ``-T_el^+ lam'``), the lag
    ``tau_t T_el^+`` on both.
    """
    kv = visc / hj
    if mode == _kernels.TENSION_ONLY:
        stored = max(elastic, 0.0)
        total = elastic + kv * rate
        a = tau_t * stored / L
        if on:
            return stored, total - stored, a, kv, slope / hj, stored / L, total
        return stored, -stored, a, 0.0, 0.0, 0.0, total
    if on:
        return elastic, kv * rate, tau_t * max(elastic, 0.0) / L, kv, slope / hj, max(elastic, 0.0) / L, elastic
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, elastic


@_jit
def _rotation_stiffness(axial, a, kv, rate, L):
    """The transverse coefficients of the stiffness block ``K = df / dd`` of ``f = axial e + a P u``: ``kp, ke``.

    ``d`` the segment's vector (length ``L``, direction ``e``, ``P = I - e
    e^T``), ``u`` its velocity difference, ``rate = e . u``, ``axial`` the
    axial force (elastic and Kelvin-Voigt ``kv rate``), ``a`` the transverse
    lag. With ``w = P u`` the block is ``ks e e^T + kp P + ke e w^T`` (``ks``
    the axial slope), ``kp = (axial - a rate) / L``, ``ke = (kv - a) / L``:
    the terms of a turning segment, whose Kelvin-Voigt force turns with it.
    Next to a node's mass they grow as N^2 (``kv = SE tau / h``); the W-method
    step whose matrix left them out (``kp = T_el^+ / L``, ``ke = 0``) made an
    error of that size at the edge of the taut region, and its step between
    two snaps stayed ~1e-3 s at N = 100 (3e-3 s with them; equal error:
    N = 100 / 200 / 400 take 2.1 / 1.3 / 1.2x fewer attempts, measured).
    Left out, as the W-method allows: the lag coefficient's derivative in
    the length, ``(tau_t ks - a) / L w e^T``; with it the error at equal
    rtol was 5-12x larger (N = 400, rtol 1e-4: 2.6e-5 against 2.1e-6 l).
    """
    return (axial - a * rate) / L, (kv - a) / L


@_jit
def _step_branch(fe, fa, a, kv, ks, kg, L, on, mode, a0, hs):
    """:func:`_branch`'s output for :func:`step_forces`: Kelvin-Voigt a function of the length, the lag frozen.

    ``fa`` was evaluated at the mean rate ``(L - L0) / hs``: its force
    depends on the positions only, so its derivative is a stiffness (``kv /
    hs`` axially, the total axial force ``fe + fa`` geometrically; clamped
    at zero, which keeps the step's matrix positive definite), not a
    damping; the lag coefficient is the step start's ``a0``.
    """
    if kv != 0.0:
        ks += kv / hs
        kg = max(fe + fa, 0.0) / L
        kv = 0.0
    a = a0 if on or mode == _kernels.TENSION_ONLY else 0.0
    return fa, a, kv, ks, kg


@_jit
def _chain_forces2(r, v, mask, P, F, Fd, el, C, K, jac, L0, a0, dirs, hs):
    """:func:`chain_forces` (``hs = 0``) or :func:`step_forces` in 2-D, in scalars (the common case; ~2.4x
    faster than the general loops)."""
    mass, h, drag, tau_t, g = P[1], P[2], P[3], P[4], P[5]
    st, tt, sl, stiff, visc, mode = P[7], P[8], P[9], P[10], P[11], P[12]
    n = r.shape[0]
    for i in range(n):
        m = drag * mass[i]
        Fd[i, 0], Fd[i, 1] = -m * v[i, 0], -m * v[i, 1]
        F[i, 0], F[i, 1] = Fd[i, 0], Fd[i, 1] - mass[i] * g
    for j in range(n - 1):
        d0, d1 = r[j + 1, 0] - r[j, 0], r[j + 1, 1] - r[j, 1]
        L = math.sqrt(d0 * d0 + d1 * d1)
        elastic, slope, vs = _kernels.law_point(L / h[j], 0.0, 0.0, st, tt, sl, stiff, visc, _kernels.SPRING)[1:4]
        if mask[j] <= 0.0 and mode != _kernels.TENSION_ONLY:  # off: no force, the switch is the elastic tension
            el[j] = elastic  # (_branch's off branch; a release is mostly slack segments)
            if jac:
                C[j, 0, 0] = C[j, 0, 1] = C[j, 1, 0] = C[j, 1, 1] = 0.0
                K[j, 0, 0] = K[j, 0, 1] = K[j, 1, 0] = K[j, 1, 1] = 0.0
            continue
        e0, e1 = d0 / L, d1 / L
        u0, u1 = v[j + 1, 0] - v[j, 0], v[j + 1, 1] - v[j, 1]
        rate = e0 * u0 + e1 * u1
        kv_rate = rate if hs == 0.0 else (L - L0[j]) / hs
        fe, fa, a, kv, ks, kg, el[j] = _branch(elastic, slope, vs, kv_rate, L, h[j], tau_t, mask[j] > 0.0, mode)
        if hs != 0.0:
            fa, a, kv, ks, kg = _step_branch(fe, fa, a, kv, ks, kg, L, mask[j] > 0.0, mode, a0[j], hs)
        if mask[j] > 0.0 or mode == _kernels.TENSION_ONLY:
            if hs == 0.0:
                fd0 = fa * e0 + a * (u0 - rate * e0)
                fd1 = fa * e1 + a * (u1 - rate * e1)
            else:  # the lag across the step start's direction
                p0, p1 = dirs[j, 0], dirs[j, 1]
                lag = p0 * u0 + p1 * u1
                fd0 = fa * e0 + a * (u0 - lag * p0)
                fd1 = fa * e1 + a * (u1 - lag * p1)
            f0, f1 = fe * e0 + fd0, fe * e1 + fd1
            F[j, 0] += f0
            F[j, 1] += f1
            F[j + 1, 0] -= f0
            F[j + 1, 1] -= f1
            Fd[j, 0] += fd0
            Fd[j, 1] += fd1
            Fd[j + 1, 0] -= fd0
            Fd[j + 1, 1] -= fd1
            if jac:
                e00, e01, e11 = e0 * e0, e0 * e1, e1 * e1
                if hs == 0.0:
                    C[j, 0, 0], C[j, 1, 1] = kv * e00 + a * (1.0 - e00), kv * e11 + a * (1.0 - e11)
                    C[j, 0, 1] = C[j, 1, 0] = (kv - a) * e01
                    kp, ke = _rotation_stiffness(fe + fa, a, kv, rate, L)
                    w0, w1 = u0 - rate * e0, u1 - rate * e1
                    K[j, 0, 0] = ks * e00 + kp * (1.0 - e00) + ke * e0 * w0
                    K[j, 1, 1] = ks * e11 + kp * (1.0 - e11) + ke * e1 * w1
                    K[j, 0, 1] = (ks - kp) * e01 + ke * e0 * w1
                    K[j, 1, 0] = (ks - kp) * e01 + ke * e1 * w0
                else:  # kv = 0 (_step_branch)
                    p0, p1 = dirs[j, 0], dirs[j, 1]
                    C[j, 0, 0], C[j, 1, 1] = a * (1.0 - p0 * p0), a * (1.0 - p1 * p1)
                    C[j, 0, 1] = C[j, 1, 0] = -a * p0 * p1
                    K[j, 0, 0], K[j, 1, 1] = ks * e00 + kg * (1.0 - e00), ks * e11 + kg * (1.0 - e11)
                    K[j, 0, 1] = K[j, 1, 0] = (ks - kg) * e01


#: :func:`chain_forces`'s step-start arrays (unread: it evaluates at the end point)
_NO_STEP, _NO_DIRS = np.zeros(0), np.zeros((0, 0))


@_jit
def chain_forces(r, v, mask, P, F, Fd, el, C, K, jac):
    """The chain's forces at positions ``r`` and velocities ``v`` (``(n, dim)``), each segment in a given mode.

    ``mask[j] = 1``: segment ``j`` on the law's taut branch (its elastic
    tension, extrapolated below zero strain, and Kelvin-Voigt on), ``0``: on
    the slack branch (no force; only for a law with ``compression =
    "slack"``, whose segments the scheme switches: a law that carries
    compression is one branch, all ones). The scheme holds the mode of every segment
    fixed within a step and switches it where the elastic tension crosses
    zero (:data:`el` returns it per segment), so that the forces are smooth
    inside a step. ``compression = "tension_only"`` switches where its total
    tension ``T_el + c lam'`` crosses zero (``el`` returns that): on, the
    total (extrapolated); off, no axial force; the transverse lag on both
    (:func:`_branch`). With ``mask`` equal to the law's own state (``el > 0``)
    these are the forces of :meth:`Chain.residual` (tested).

    Fills ``F`` with the net force per node (springs, damping, drag and
    gravity; the held nodes' rows as for free ones), ``Fd`` with its
    damping part (Kelvin-Voigt, transverse lag and drag: the part whose work
    is dissipated) and, if ``jac``, the segment blocks ``C[j] = df_j / d(du_j)``
    (``visc / h e e^T + a (I - e e^T)``, ``a`` the transverse lag) and
    ``K[j] = df_j / d(d_j)``: the axial stiffness ``slope / h e e^T`` and the
    terms of the segment's rotation, ``kp (I - e e^T) + ke e (P u)^T``
    (:func:`_rotation_stiffness`; not symmetric), without the lag
    coefficient's derivative, which the W-method's order allows.
    """
    _forces(r, v, mask, P, F, Fd, el, C, K, jac, _NO_STEP, _NO_STEP, _NO_DIRS, 0.0)


@_jit
def step_start(r, P, L0, a0, dirs):
    """Each segment's length ``L0``, lag coefficient ``a0`` and direction ``dirs`` at a step's start.

    For :func:`step_forces`: ``a0 = tau_t T_el^+ / L0``, the transverse
    lag's coefficient on the taut branch (and on both branches of
    ``"tension_only"``) at the start, ``dirs[j]`` the unit vector along
    segment ``j``.
    """
    h, tau_t = P[2], P[4]
    st, tt, sl, stiff, visc = P[7], P[8], P[9], P[10], P[11]
    n, dim = r.shape
    for j in range(n - 1):
        LL = 0.0
        for c in range(dim):
            LL += (r[j + 1, c] - r[j, c]) ** 2
        L0[j] = math.sqrt(LL)
        for c in range(dim):
            dirs[j, c] = (r[j + 1, c] - r[j, c]) / L0[j]
        elastic = _kernels.law_point(L0[j] / h[j], 0.0, 0.0, st, tt, sl, stiff, visc, _kernels.SPRING)[1]
        a0[j] = tau_t * max(elastic, 0.0) / L0[j]


@_jit
def step_forces(r, v, mask, P, F, Fd, el, C, K, jac, L0, a0, dirs, hs):
    """:func:`chain_forces` at the end of a backward Euler step of length ``hs`` (:mod:`.capture`).

    Two terms are taken as the step sees them, not at the end point:
    Kelvin-Voigt acts on the mean length rate over the step, ``(L - L0) /
    hs``, instead of the end rate ``e . (v_j+1 - v_j)`` (equal to first
    order; the end rate of a segment that turns by ``dtheta`` in the step
    reads the chord's shortening ``L dtheta^2 / (2 hs)`` as a rate), and the
    transverse lag acts with the step start's coefficient ``a0`` across the
    step start's direction ``dirs`` (:func:`step_start`) instead of ``tau_t
    T_el^+ / L`` across the end direction.
    Both make the step's force a gradient in the segment's vector plus a
    damping that does not depend on the positions, so the blocks ``C``,
    ``K`` are its exact derivatives (symmetric; :func:`_step_branch`):
    with the end-point forms the Newton matrix missed the terms ``kv e
    (P u)^T / L`` and ``tau_t EA / (h L) P u e^T`` (``P`` the transverse
    projector), which are small next to the axial stiffness but grow as
    N^2 next to a node's mass (measured: the capture's Newton iterations per
    step 5 -> 23 from N = 400 to 3200 with them). At rest both forms are
    zero: the equilibria are the same.
    """
    _forces(r, v, mask, P, F, Fd, el, C, K, jac, L0, a0, dirs, hs)


@_jit
def _forces(r, v, mask, P, F, Fd, el, C, K, jac, L0, a0, dirs, hs):
    mass, h, drag, tau_t, g = P[1], P[2], P[3], P[4], P[5]
    st, tt, sl, stiff, visc, mode = P[7], P[8], P[9], P[10], P[11], P[12]
    n, dim = r.shape
    if dim == 2:
        _chain_forces2(r, v, mask, P, F, Fd, el, C, K, jac, L0, a0, dirs, hs)
        return
    e = np.empty(MAXDIM)
    du = np.empty(MAXDIM)
    for i in range(n):
        for c in range(dim):
            Fd[i, c] = -drag * mass[i] * v[i, c]
            F[i, c] = Fd[i, c]
        F[i, dim - 1] -= mass[i] * g
    for j in range(n - 1):
        LL = 0.0
        rate = 0.0
        for c in range(dim):
            e[c] = r[j + 1, c] - r[j, c]
            du[c] = v[j + 1, c] - v[j, c]
            LL += e[c] * e[c]
        L = math.sqrt(LL)
        for c in range(dim):
            e[c] /= L
            rate += e[c] * du[c]
        elastic, slope, vs = _kernels.law_point(L / h[j], 0.0, 0.0, st, tt, sl, stiff, visc, _kernels.SPRING)[1:4]
        kv_rate = rate if hs == 0.0 else (L - L0[j]) / hs
        fe, fa, a, kv, ks, kg, el[j] = _branch(elastic, slope, vs, kv_rate, L, h[j], tau_t, mask[j] > 0.0, mode)
        if hs != 0.0:
            fa, a, kv, ks, kg = _step_branch(fe, fa, a, kv, ks, kg, L, mask[j] > 0.0, mode, a0[j], hs)
        if mask[j] > 0.0 or mode == _kernels.TENSION_ONLY:
            lag = rate
            if hs != 0.0:  # the lag across the step start's direction
                lag = 0.0
                for c in range(dim):
                    lag += dirs[j, c] * du[c]
            for c in range(dim):
                fd = fa * e[c] + a * (du[c] - lag * (e[c] if hs == 0.0 else dirs[j, c]))
                f = fe * e[c] + fd
                F[j, c] += f
                F[j + 1, c] -= f
                Fd[j, c] += fd
                Fd[j + 1, c] -= fd
            if jac:
                if hs == 0.0:
                    kp, ke = _rotation_stiffness(fe + fa, a, kv, rate, L)
                for c in range(dim):
                    for q in range(dim):
                        ee = e[c] * e[q]
                        eye = (1.0 if c == q else 0.0) - ee
                        if hs == 0.0:
                            C[j, c, q] = kv * ee + a * eye
                            K[j, c, q] = ks * ee + kp * eye + ke * e[c] * (du[q] - rate * e[q])
                        else:  # kv = 0 (_step_branch); the lag across the start's direction
                            C[j, c, q] = a * ((1.0 if c == q else 0.0) - dirs[j, c] * dirs[j, q])
                            K[j, c, q] = ks * ee + kg * eye
        elif jac:
            for c in range(dim):
                for q in range(dim):
                    C[j, c, q] = 0.0
                    K[j, c, q] = 0.0
