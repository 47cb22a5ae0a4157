"""The chain's physics for the implicit-explicit step: the only adapter between the kernels and :mod:`.scheme`.

:func:`split_forces` evaluates the chain's string law (the kernels'
:func:`~catenaria.discretisation.kernels.law_point`) and the segment forces
of :meth:`Chain.residual` at positions with zero velocities: that is the
net force of the springs and gravity, and the segments' damping blocks
``C_j`` that make the velocity-dependent forces (Kelvin-Voigt, transverse
lag; drag) linear in the velocities. The step never sees the kernels'
internals; a change of the kernels' signatures touches
:func:`rhs_parameters` and :func:`split_forces` only.

What an explicit phase can take (:func:`unsupported`): the elastic string
(the redistribution model is a DAE: it stays on IDA), compiled kernels,
ends that are still supports or free, constant gravity and the linear
drag (the fused terms of the core kernel; point masses only add to the node
masses it reads), and no other physics term: a field, a fluid's loads or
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
    """Everything :func:`split_forces` needs, as one tuple (built once per phase)."""
    table = chain._ktable
    drag, tau_t = chain._kdamp
    return (chain._kidx, chain._kmass, chain._kh, drag, tau_t, float(gravity.value(t)), float(chain.length),
            table[0], table[1], table[2], table[3], table[4], table[5])


@_jit
def split_forces(r, P, C, net):
    """The chain's forces split for an implicit-explicit step, at the positions ``r`` (``(n, dim)``).

    Fills ``net`` with the net force per node at zero velocities (springs
    and gravity: every force that does not depend on the velocities; the
    held nodes' rows as for free ones) and ``C[j] = df_j / d(du_j)``
    (``Kelvin-Voigt visc / h e e^T`` plus the transverse lag
    ``a (I - e e^T)``), so that the velocity-dependent forces are
    ``f_j = C_j (v_{j+1} - v_j)`` and drag ``-c m v``: linear in the
    velocities at fixed positions, the stiff part the step treats
    implicitly. Returns ``net``.

    The same law (:func:`~catenaria.discretisation.kernels.law_point`) and
    the same expressions as :func:`~catenaria.discretisation.kernels.segment_kinematics`
    and :func:`~catenaria.discretisation.kernels.node_residual` at zero
    velocities, in one pass without the rates, the transverse parts and the
    ``D``, ``W`` rows that vanish there (tested against :meth:`Chain.residual`):
    1.4x faster steps than evaluating those kernels on a full state vector.
    """
    mass, h, tau_t, g = P[1], P[2], P[4], P[5]
    st, tt, sl, stiff, visc, slack = P[7], P[8], P[9], P[10], P[11], P[12]
    n, dim = r.shape
    e = np.empty(MAXDIM)
    for i in range(n):
        for c in range(dim):
            net[i, c] = 0.0
        net[i, dim - 1] = -mass[i] * g
    for j in range(n - 1):
        LL = 0.0
        for c in range(dim):
            e[c] = r[j + 1, c] - r[j, c]
            LL += e[c] * e[c]
        L = math.sqrt(LL)
        for c in range(dim):
            e[c] /= L
        _, el, _, vs, _, taut = _kernels.law_point(L / h[j], 0.0, 0.0, st, tt, sl, stiff, visc, slack)
        kv = vs / h[j]
        a = tau_t * (el if taut else 0.0) / L
        for c in range(dim):
            f = el * e[c]
            net[j, c] += f
            net[j + 1, c] -= f
            for q in range(dim):
                ee = e[c] * e[q]
                C[j, c, q] = kv * ee + a * ((1.0 if c == q else 0.0) - ee)
    return net
