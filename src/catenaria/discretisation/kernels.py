"""Compiled (numba) kernels for the O(N) parts of :meth:`Chain.residual` and :meth:`Chain.jacobian_blocks`.

The numpy code in :mod:`.chain` is the reference; these kernels compute the
same expressions segment by segment in one pass, without the temporaries
(the tests compare the two to 1e-12). They land on the seams of the chain:

* :func:`law_point` -- the one law kernel: a piecewise-linear strain-tension
  table extrapolated linearly on both sides, the compression mode and the viscous
  coefficient (:meth:`StringLaw.kernel_table`; a :class:`LinearLaw` is the
  two-point table ``[(0, 0), (1, SE)]``, bit for bit);
* :func:`segment_kinematics` -- lengths, directions, rates and tensions of
  every segment (:meth:`Chain.segments`);
* :func:`node_residual` / :func:`node_jacobian` -- the ``r, v, D, W`` rows of
  every node as if no end were held or loaded (the end conditions, O(1),
  stay in Python on top, :meth:`Chain._end_rows`);
* :func:`constraint_residual` / :func:`constraint_jacobian` -- the rows of
  the length constraint (:class:`~.constraint.LengthConstraint`), compiled
  too since they are O(N) and cheap;
* :func:`outputs` -- the energies, sums and node values a run writes at
  every output (:meth:`Chain.diagnostics`).

:func:`residual` and :func:`jacobian` chain them in one compiled call
(a call from Python into numba costs microseconds; calls inside are free).

``@njit(cache=True)``: the machine code is cached in ``__pycache__`` next to
this file (or numba's user cache when that is read-only), so only the very
first process compiles (~20 s). Importing this module loads every kernel
(:func:`_warm_up`, ~0.5 s from the cache): a run's first residual is then
as fast as its others. Without numba, :data:`AVAILABLE` is false and the
chain falls back to numpy.

Layout indices are passed as one int array ``idx`` (:func:`layout_index`):
``p, dim, r, v, D, W, sigma, rho, theta, mu`` (offsets inside a node block,
``-1`` when absent) and whether the length constraint is active.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..jit import AVAILABLE, MAXDIM
from ..jit import jit as _jit

_noted = False


def resolve(kernels: str) -> str:
    """The kernels a chain can run: ``"compiled"`` falls back to ``"numpy"`` without numba (noted once)."""
    global _noted
    if kernels not in ("compiled", "numpy"):
        raise ValueError(f"kernels must be 'compiled' or 'numpy', got {kernels!r}")
    if kernels == "compiled" and not AVAILABLE:
        if not _noted:
            warnings.warn("numba is not installed: the chain uses the numpy kernels "
                          "(pip install numba for the compiled ones)", RuntimeWarning, stacklevel=3)
            _noted = True
        return "numpy"
    return kernels


def layout_index(layout) -> np.ndarray:
    """The int array of layout offsets the kernels read (see the module docstring)."""
    red = layout.redistribution
    return np.array([
        layout.per_node, layout.dim, layout.r.start, layout.v.start, layout.D, layout.W,
        layout.sigma if red else -1, layout.rho if red else -1,
        layout.theta if red else -1, layout.mu if red else -1, int(red),
    ], dtype=np.int64)


#: :class:`~catenaria.physics.laws.Compression` as the kernels see it (compile-time constants)
SPRING, SLACK, TENSION_ONLY = 0, 1, 2


@_jit
def _interval(strain, strain_tab):
    """The law table's interval of ``strain``: ``searchsorted(side="right") - 1`` clipped to the table."""
    k = 0
    last = strain_tab.size - 2
    while k < last and strain_tab[k + 1] <= strain:
        k += 1
    return k


@_jit
def law_point(stretch, stretch_rate, theta, strain_tab, tension_tab, slopes, stiffness, viscous, mode):
    """One segment's law, the fields of :class:`~catenaria.physics.laws.LawState` in their order.

    ``(tension, elastic, slope, viscous, theta_coefficient, taut,
    elastic_slope, q, dq/dlam, dq/dlam')``.

    The same arithmetic as :meth:`StringLaw.evaluate` (table interval by
    ``searchsorted(side="right") - 1`` clipped to the table; ``mode`` the
    law's :class:`~catenaria.physics.laws.Compression`; ``q`` the dissipated
    power per unit rest length).
    """
    strain = stretch - 1.0
    k = _interval(strain, strain_tab)
    slope = slopes[k]
    elastic = tension_tab[k] + slope * (strain - strain_tab[k]) - stiffness * theta
    theta_coef = -stiffness
    visc = viscous
    taut = elastic > 0.0
    if mode == SLACK and not taut:
        elastic = 0.0
        slope = 0.0
        visc = 0.0
        theta_coef = 0.0
    if mode != TENSION_ONLY:
        return (elastic + visc * stretch_rate, elastic, slope, visc, theta_coef, taut, slope,
                visc * stretch_rate * stretch_rate, 0.0, 2 * visc * stretch_rate)
    total = elastic + visc * stretch_rate
    pulls = total > 0.0
    stored = elastic if taut else 0.0
    elastic_slope = slope if taut else 0.0
    tension = total if pulls else 0.0
    rc = visc if pulls else 0.0
    if pulls == taut:  # both pull (c lam'^2, without the cancellation of (T - T_el) lam') or neither
        q, q_stretch, q_rate = rc * stretch_rate * stretch_rate, 0.0, 2 * rc * stretch_rate
    elif pulls:  # the spring compressed, lengthening fast: T lam'
        q, q_stretch, q_rate = (tension - stored) * stretch_rate, slope * stretch_rate, total + visc * stretch_rate
    else:  # the spring stretched, shortening fast: -T_el lam'
        q, q_stretch, q_rate = (tension - stored) * stretch_rate, -elastic_slope * stretch_rate, -stored
    return (tension, stored, slope if pulls else 0.0, rc, theta_coef if pulls else 0.0, taut, elastic_slope,
            q, q_stretch, q_rate)


@_jit
def segment_kinematics(y, idx, h, tau_t, strain_tab, tension_tab, slopes, stiffness, viscous, mode):
    """Per segment: ``e, perp (N, dim)`` and ``sc (14, N)``.

    ``sc`` rows: ``L, rate, tension, slope, lag, taut, viscous, theta_coef,
    |perp|^2, elastic_slope, q, dq/dlam, dq/dlam', elastic`` (``q`` the law's
    dissipated power per unit rest length, ``elastic`` the stored tension
    without the viscous part, :func:`law_point`).
    """
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    th = idx[8]
    N = h.size
    e = np.empty((N, dim))
    perp = np.empty((N, dim))
    sc = np.empty((14, N))
    d = np.empty(dim)
    du = np.empty(dim)
    for j in range(N):
        a, b = j * p, (j + 1) * p
        LL = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            d[c] = y[b + r0 + c] - y[a + r0 + c]
            du[c] = y[b + v0 + c] - y[a + v0 + c]
            LL += d[c] * d[c]
        L = math.sqrt(LL)
        rate = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            e[j, c] = d[c] / L
            rate += e[j, c] * du[c]
        pp = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            perp[j, c] = du[c] - rate * e[j, c]
            pp += perp[j, c] * perp[j, c]
        theta = y[a + th] if th >= 0 else 0.0
        T, el, slope, visc, tc, taut, es, q, q_lam, q_rate = law_point(L / h[j], rate / h[j], theta, strain_tab,
                                                                      tension_tab, slopes, stiffness, viscous, mode)
        sc[0, j] = L
        sc[1, j] = rate
        sc[2, j] = T
        sc[3, j] = slope
        sc[4, j] = tau_t * (el if taut else 0.0) / L
        sc[5, j] = 1.0 if taut else 0.0
        sc[6, j] = visc
        sc[7, j] = tc
        sc[8, j] = pp
        sc[9, j] = es
        sc[10, j] = q
        sc[11, j] = q_lam
        sc[12, j] = q_rate
        sc[13, j] = el
    return e, perp, sc


@_jit
def internal_forces(e, perp, sc):
    """Net segment force on every node, ``f_i - f_{i-1}`` with ``f_j = T_j e_j + lag_j perp_j``."""
    N, dim = e.shape
    F = np.zeros((N + 1, dim))
    for j in range(N):
        for c in range(MAXDIM):
            if c == dim:
                break
            f = sc[2, j] * e[j, c] + sc[4, j] * perp[j, c]
            F[j, c] += f
            F[j + 1, c] -= f
    return F


@_jit
def net_force(y, idx, mass, drag, g, F):
    """``F + ext`` per node: internal forces, drag and gravity (no end loads)."""
    p, dim, v0 = idx[0], idx[1], idx[3]
    net = np.empty_like(F)
    for i in range(F.shape[0]):
        for c in range(MAXDIM):
            if c == dim:
                break
            net[i, c] = F[i, c] - drag * mass[i] * y[i * p + v0 + c]
        net[i, dim - 1] -= mass[i] * g
    return net


@_jit
def outputs(y, idx, mass, h, g, sc, strain_tab, tension_tab, slopes, mode):
    """What :meth:`Chain.diagnostics` computes from a state besides its forces, in one pass.

    ``sc`` is :func:`segment_kinematics`'. Returns the stretch per segment,
    the node values ``(2, N+1)`` of the stretch and of the stored tension
    ``sc[13]`` (the arithmetic of :func:`~catenaria.discretisation.chain.to_nodes`)
    and ``(kinetic energy, sum m g z over the node masses, elastic energy,
    sum D, sum W, sum L)``. The elastic energy is
    :meth:`StringLaw.energy_density` of the law's table (zero below the
    rest length in a slack or tension-only law). Same per-node and
    per-segment terms as the numpy path; the sums run in node order,
    where numpy sums pairwise (round-off).
    """
    p, dim, r0, v0, iD, iW = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    n = mass.size
    N = n - 1
    kinetic = potential = dissipated = work = 0.0
    for i in range(n):
        a = i * p
        vv = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            vv += y[a + v0 + c] * y[a + v0 + c]
        kinetic += mass[i] * vv
        potential += mass[i] * (g * y[a + r0 + dim - 1])
        dissipated += y[a + iD]
        work += y[a + iW]
    energy = np.empty(strain_tab.size)  # the stored energy at the table's points: trapezoids of its tension
    energy[0] = 0.0
    for k in range(1, strain_tab.size):
        energy[k] = energy[k - 1] + 0.5 * (tension_tab[k] + tension_tab[k - 1]) * (strain_tab[k] - strain_tab[k - 1])
    stretch = np.empty(N)
    elastic = length = 0.0
    for j in range(N):
        stretch[j] = sc[0, j] / h[j]
        strain = stretch[j] - 1.0
        if mode == SPRING or strain >= 0.0:
            k = _interval(strain, strain_tab)
            de = strain - strain_tab[k]
            elastic += h[j] * (energy[k] + tension_tab[k] * de + 0.5 * slopes[k] * de * de)
        length += sc[0, j]
    nodes = np.empty((2, n))
    for row in range(2):
        q = stretch if row == 0 else sc[13]
        for i in range(1, N):
            nodes[row, i] = (q[i - 1] * h[i] + q[i] * h[i - 1]) / (h[i] + h[i - 1])
        nodes[row, 0] = q[0] - (q[1] - q[0]) * h[0] / (h[0] + h[1])
        nodes[row, N] = q[N - 1] + (q[N - 1] - q[N - 2]) * h[N - 1] / (h[N - 1] + h[N - 2])
    return stretch, nodes, (0.5 * kinetic, potential, elastic, dissipated, work, length)


@_jit
def node_residual(y, yp, res, idx, mass, h, drag, g, grate, e, perp, sc):
    """``r, v, D, W`` rows of every node, no end held or loaded; returns the net force ``F + ext`` per node."""
    p, dim, r0, v0, iD, iW, imu = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5], idx[9]
    N = h.size
    F = internal_forces(e, perp, sc)
    diss = np.zeros(N + 1)
    for j in range(N):
        diss[j] += h[j] * sc[10, j] + sc[4, j] * sc[8, j]
    net = np.empty((N + 1, dim))
    for i in range(N + 1):
        a = i * p
        m = mass[i]
        mu = y[a + imu] if imu >= 0 else 0.0
        vv = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            vc = y[a + v0 + c]
            vv += vc * vc
            ext = -drag * m * vc
            if c == dim - 1:
                ext -= m * g
            net[i, c] = F[i, c] + ext
            res[a + v0 + c] = m * yp[a + v0 + c] - F[i, c] - ext
            rr = yp[a + r0 + c] - vc
            if imu >= 0:  # GGL term -mu_i (e_{i-1} - e_i)
                G = 0.0
                if i > 0:
                    G += e[i - 1, c]
                if i < N:
                    G -= e[i, c]
                rr -= mu * G
            res[a + r0 + c] = rr
        res[a + iD] = yp[a + iD] - (drag * m * vv + diss[i])
        res[a + iW] = yp[a + iW] - grate * m * y[a + r0 + dim - 1]
    return net


@_jit
def constraint_residual(y, res, idx, length, sc):
    """Rows of the length constraint: running sums, multiplier copies, ``sigma_N = l``, ``rho_N = 0``."""
    p, isig, irho, ith, imu = idx[0], idx[6], idx[7], idx[8], idx[9]
    N = sc.shape[1]
    res[isig] = y[isig]
    res[irho] = y[irho]
    for i in range(1, N + 1):
        a, b = i * p, (i - 1) * p
        res[a + isig] = y[a + isig] - y[b + isig] - sc[0, i - 1]
        res[a + irho] = y[a + irho] - y[b + irho] - sc[1, i - 1]
    for i in range(N):
        a, b = i * p, (i + 1) * p
        res[a + ith] = y[a + ith] - y[b + ith]
        res[a + imu] = y[a + imu] - y[b + imu]
    res[N * p + ith] = y[N * p + irho]
    res[N * p + imu] = y[N * p + isig] - length


@_jit
def residual(y, yp, res, idx, mass, h, drag, tau_t, g, grate, length,
             strain_tab, tension_tab, slopes, stiffness, viscous, mode):
    """The residual of every node as if no end were held or loaded (+ the constraint rows).

    Returns the net force ``F + ext`` per node (the held ends' reactions need it).
    """
    e, perp, sc = segment_kinematics(y, idx, h, tau_t, strain_tab, tension_tab, slopes, stiffness, viscous, mode)
    net = node_residual(y, yp, res, idx, mass, h, drag, g, grate, e, perp, sc)
    if idx[10]:
        constraint_residual(y, res, idx, length, sc)
    return net


@_jit
def node_jacobian(J, y, idx, mass, h, drag, tau_t, grate, cj, e, perp, sc):
    """Blocks of the ``r, v, D, W`` rows (no end held or loaded); returns the segment blocks ``K, C``.

    ``K = df_j/dd_j`` and ``C = df_j/d(du_j)`` as in :meth:`Chain.jacobian_blocks`.
    """
    p, dim, r0, v0, iD, iW = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    N = h.size
    K = np.empty((N, dim, dim))
    C = np.empty((N, dim, dim))
    for j in range(N):
        L, rate, T, slope, a, taut, visc = sc[0, j], sc[1, j], sc[2, j], sc[3, j], sc[4, j], sc[5, j], sc[6, j]
        hj = h[j]
        da_dL = (tau_t * (sc[9, j] / hj if taut > 0.0 else 0.0) - a) / L
        for c in range(MAXDIM):
            if c == dim:
                break
            for q in range(MAXDIM):
                if q == dim:
                    break
                ee = e[j, c] * e[j, q]
                Pm = (1.0 if c == q else 0.0) - ee
                k = (slope / hj) * ee + (visc / (hj * L)) * e[j, c] * perp[j, q] + (T / L) * Pm
                k += perp[j, c] * (da_dL * e[j, q]) - (a / L) * (rate * Pm + e[j, c] * perp[j, q])
                K[j, c, q] = k
                C[j, c, q] = (visc / hj) * ee + a * Pm
        for c in range(MAXDIM):
            if c == dim:
                break
            for q in range(MAXDIM):
                if q == dim:
                    break
                k, cc = K[j, c, q], C[j, c, q]
                J[j, 2, v0 + c, r0 + q] -= k
                J[j, 1, v0 + c, r0 + q] += k
                J[j + 1, 1, v0 + c, r0 + q] += k
                J[j + 1, 0, v0 + c, r0 + q] -= k
                J[j, 2, v0 + c, v0 + q] -= cc
                J[j, 1, v0 + c, v0 + q] += cc
                J[j + 1, 1, v0 + c, v0 + q] += cc
                J[j + 1, 0, v0 + c, v0 + q] -= cc
        # dissipation of segment j (booked at node j): the law's h q(L / h, rate / h) and the transverse lag
        kv = sc[12, j]  # d(h q)/d rate
        q_len = sc[11, j]  # d(h q)/dL
        pp = sc[8, j]
        for c in range(MAXDIM):
            if c == dim:
                break
            w = kv * e[j, c] + 2 * a * perp[j, c]
            J[j, 1, iD, v0 + c] += w
            J[j, 2, iD, v0 + c] -= w
            dd = (kv / L) * perp[j, c] + (pp * da_dL + q_len) * e[j, c] - (2 * a * rate / L) * perp[j, c]
            J[j, 2, iD, r0 + c] -= dd
            J[j, 1, iD, r0 + c] += dd
    for i in range(N + 1):
        m = mass[i]
        a = i * p
        for c in range(MAXDIM):
            if c == dim:
                break
            J[i, 1, v0 + c, v0 + c] += (cj + drag) * m
            J[i, 1, r0 + c, r0 + c] += cj
            J[i, 1, r0 + c, v0 + c] -= 1.0
            J[i, 1, iD, v0 + c] -= 2 * drag * m * y[a + v0 + c]
        J[i, 1, iD, iD] = cj
        J[i, 1, iW, iW] = cj
        J[i, 1, iW, r0 + dim - 1] -= grate * m
    return K, C


@_jit
def constraint_jacobian(J, y, idx, tau_t, e, perp, sc):
    """Blocks of the length constraint (:meth:`LengthConstraint.jacobian`); returns ``g_theta = -df/dTheta``."""
    p, dim, r0, v0, iD = idx[0], idx[1], idx[2], idx[3], idx[4]
    isig, irho, ith, imu = idx[6], idx[7], idx[8], idx[9]
    N = sc.shape[1]
    gth = np.empty((N, dim))
    for j in range(N):
        L, taut, tc = sc[0, j], sc[5, j], sc[7, j]
        mu_l, mu_r = y[j * p + imu], y[(j + 1) * p + imu]
        pp = sc[8, j]
        for c in range(MAXDIM):
            if c == dim:
                break
            gc = -tc * (e[j, c] + (tau_t * taut / L) * perp[j, c])
            gth[j, c] = gc
            J[j, 1, v0 + c, ith] += gc
            J[j + 1, 0, v0 + c, ith] -= gc
            for q in range(MAXDIM):
                if q == dim:
                    break
                Q = ((1.0 if c == q else 0.0) - e[j, c] * e[j, q]) / L
                J[j, 1, r0 + c, r0 + q] -= mu_l * Q
                J[j + 1, 1, r0 + c, r0 + q] -= mu_r * Q
                J[j, 2, r0 + c, r0 + q] += mu_l * Q
                J[j + 1, 0, r0 + c, r0 + q] += mu_r * Q
            # d(sum L)/dr_i = e_{i-1} - e_i in the position rows' mu column
            J[j, 1, r0 + c, imu] += e[j, c]
            J[j + 1, 1, r0 + c, imu] -= e[j, c]
            J[j + 1, 1, isig, r0 + c] = -e[j, c]
            J[j + 1, 0, isig, r0 + c] = e[j, c]
            J[j + 1, 1, irho, r0 + c] = -perp[j, c] / L
            J[j + 1, 0, irho, r0 + c] = perp[j, c] / L
            J[j + 1, 1, irho, v0 + c] = -e[j, c]
            J[j + 1, 0, irho, v0 + c] = e[j, c]
        J[j, 1, iD, ith] -= tau_t * taut * tc * pp / L
    for i in range(N + 1):
        J[i, 1, isig, isig] = 1.0
        J[i, 1, irho, irho] = 1.0
        if i > 0:
            J[i, 0, isig, isig] = -1.0
            J[i, 0, irho, irho] = -1.0
        if i < N:
            J[i, 1, ith, ith] = 1.0
            J[i, 2, ith, ith] = -1.0
            J[i, 1, imu, imu] = 1.0
            J[i, 2, imu, imu] = -1.0
    J[N, 1, ith, irho] = 1.0
    J[N, 1, imu, isig] = 1.0
    return gth


@_jit
def jacobian(y, idx, mass, h, drag, tau_t, g, grate, cj, strain_tab, tension_tab, slopes, stiffness, viscous, mode):
    """``dF/dy + cj dF/dy'`` blocks ``(N+1, 3, p, p)`` as if no end were held or loaded.

    Returns ``J, K, C, net, g_theta`` (the end conditions' rows need the
    segment blocks, the net force per node and ``-df/dTheta``).
    """
    p, dim = idx[0], idx[1]
    N = h.size
    e, perp, sc = segment_kinematics(y, idx, h, tau_t, strain_tab, tension_tab, slopes, stiffness, viscous, mode)
    J = np.zeros((N + 1, 3, p, p))
    K, C = node_jacobian(J, y, idx, mass, h, drag, tau_t, grate, cj, e, perp, sc)
    if idx[10]:
        gth = constraint_jacobian(J, y, idx, tau_t, e, perp, sc)
    else:
        gth = np.zeros((N, dim))
    net = net_force(y, idx, mass, drag, g, internal_forces(e, perp, sc))
    return J, K, C, net, gth


@_jit
def held_rows(y, res, net, idx, mass, nodes, P, PV, PA, wrows):
    """Rows of the held ends (:meth:`Chain._end_rows`): ``r = p``, ``v = p'`` and the reaction's power.

    ``P, PV, PA`` (one row per held node) the supports' position, velocity
    and acceleration; the power ``(m p'' - F - ext) . v`` is taken off the W
    row ``wrows[k]``.
    """
    p, dim, r0, v0 = idx[0], idx[1], idx[2], idx[3]
    for k in range(nodes.size):
        i = nodes[k]
        a = i * p
        power = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            res[a + r0 + c] = y[a + r0 + c] - P[k, c]
            res[a + v0 + c] = y[a + v0 + c] - PV[k, c]
            power += (mass[i] * PA[k, c] - net[i, c]) * y[a + v0 + c]
        res[wrows[k]] -= power


@_jit
def min_stretch(y, idx, h):
    """``min_j |r_{j+1} - r_j| / h_j`` (the redistribution model's collapse event)."""
    p, dim, r0 = idx[0], idx[1], idx[2]
    lowest = math.inf
    for j in range(h.size):
        LL = 0.0
        for c in range(MAXDIM):
            if c == dim:
                break
            d = y[(j + 1) * p + r0 + c] - y[j * p + r0 + c]
            LL += d * d
        lowest = min(lowest, math.sqrt(LL) / h[j])
    return lowest


@_jit
def scatter(src, src_index, dst, dst_index):
    """``dst[dst_index[k]] = src[src_index[k]]``: Jacobian blocks into the solver's matrix in one pass.

    Fancy indexing does the same through two temporaries; at N = 800 it
    cost 0.4 ms per Jacobian, as much as the Jacobian kernel itself.
    """
    for k in range(src_index.size):
        dst[dst_index[k]] = src[src_index[k]]


@_jit
def held_node_jacobian(J, node, vn, pa, idx, mass, drag, K, C, net, gth, ext_r, ext_v):
    """Rows of a held node (:meth:`Chain._held_node_jacobian`): ``r = p, v = p'`` and the reaction power.

    ``vn`` the node's velocity, ``pa`` the support's acceleration (the end
    condition is evaluated in Python; only the row assembly is compiled);
    ``ext_r, ext_v`` the node's blocks ``dF/dr, dF/dv`` of the terms outside
    the core kernel (fields).
    """
    p, dim, r0, v0, iW, ith = idx[0], idx[1], idx[2], idx[3], idx[5], idx[8]
    N = K.shape[0]
    for k in range(3):
        for c in range(MAXDIM):
            if c == dim:
                break
            for b in range(p):
                J[node, k, r0 + c, b] = 0.0
                J[node, k, v0 + c, b] = 0.0
    for c in range(MAXDIM):
        if c == dim:
            break
        J[node, 1, r0 + c, r0 + c] = 1.0
        J[node, 1, v0 + c, v0 + c] = 1.0
    m = mass[node]
    # W' - R.v with R = m p'' - F - ext: d(R.v) = R dv + v^T dR; dR/dy = the velocity rows' blocks
    jr = np.zeros((3, p))
    for c in range(MAXDIM):
        if c == dim:
            break
        jr[1, v0 + c] -= m * pa[c] - net[node, c]
    dR_dr = np.zeros((3, dim, dim))
    dR_dv = np.zeros((3, dim, dim))
    for c in range(MAXDIM):
        if c == dim:
            break
        for q in range(MAXDIM):
            if q == dim:
                break
            if node < N:  # segment `node` to the right
                dR_dr[2, c, q] -= K[node, c, q]
                dR_dr[1, c, q] += K[node, c, q]
                dR_dv[2, c, q] -= C[node, c, q]
                dR_dv[1, c, q] += C[node, c, q]
            if node > 0:  # segment node-1 to the left
                dR_dr[1, c, q] += K[node - 1, c, q]
                dR_dr[0, c, q] -= K[node - 1, c, q]
                dR_dv[1, c, q] += C[node - 1, c, q]
                dR_dv[0, c, q] -= C[node - 1, c, q]
        dR_dv[1, c, c] += drag * m
        for q in range(MAXDIM):
            if q == dim:
                break
            for k in range(3):
                dR_dr[k, c, q] -= ext_r[k, c, q]
                dR_dv[k, c, q] -= ext_v[k, c, q]
    for k in range(3):
        for q in range(MAXDIM):
            if q == dim:
                break
            sr = 0.0
            sv = 0.0
            for c in range(MAXDIM):
                if c == dim:
                    break
                sr += vn[c] * dR_dr[k, c, q]
                sv += vn[c] * dR_dv[k, c, q]
            jr[k, r0 + q] -= sr
            jr[k, v0 + q] -= sv
    if ith >= 0:
        if node < N:
            jr[1, ith] -= np.dot(gth[node], vn)
        if node > 0:
            jr[0, ith] += np.dot(gth[node - 1], vn)
    # booked on the W row of node min(node, N-1); node N has no right neighbour (block 2 is zero)
    row = min(node, N - 1)
    shift = node - row
    for k in range(3 - shift):
        for b in range(p):
            J[row, k + shift, iW, b] += jr[k, b]


def _warm_up() -> None:
    """Load (the first time ever: compile) every kernel with the argument types the chain passes.

    Done at import, before a run opens its output file: the first call of a
    numba function in a process costs ~0.5 s even from the cache, which a
    run should not spend after its output has appeared.
    """
    N, p = 2, 6
    from types import SimpleNamespace
    idx = layout_index(SimpleNamespace(per_node=p, dim=2, r=slice(0, 2), v=slice(2, 4), D=4, W=5,
                                       redistribution=False))
    y = np.zeros((N + 1) * p)
    y[p::p] = np.arange(1, N + 1)  # nodes along x: segments of length 1
    mass, h = np.ones(N + 1), np.ones(N)
    table = (np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([1.0]), 1.0, 0.0, SPRING)
    residual(y, y.copy(), np.empty_like(y), idx, mass, h, 0.0, 0.0, 1.0, 0.0, math.nan, *table)
    J, K, C, net, gth = jacobian(y, idx, mass, h, 0.0, 0.0, 1.0, 0.0, 1.0, *table)
    held_node_jacobian(J, 0, np.zeros(2), np.zeros(2), idx, mass, 0.0, K, C, net, gth, np.zeros((3, 2, 2)),
                       np.zeros((3, 2, 2)))
    scatter(J.ravel(), np.arange(2, dtype=np.int64), np.zeros(2), np.arange(2, dtype=np.int64))
    min_stretch(y, idx, h)
    outputs(y, idx, mass, h, 1.0, segment_kinematics(y, idx, h, 0.0, *table)[2], table[0], table[1], table[2], table[5])
    held_rows(y, np.empty_like(y), net, idx, mass, np.zeros(1, dtype=np.int64), np.zeros((1, 2)), np.zeros((1, 2)),
              np.zeros((1, 2)), np.zeros(1, dtype=np.int64))


if AVAILABLE:
    _warm_up()
