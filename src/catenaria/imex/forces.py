"""The chain's physics for the implicit-explicit step: the only adapter between the kernels and :mod:`.scheme`.

:func:`chain_split` evaluates the chain's compiled kernels (segment
kinematics and the node rows of :meth:`Chain.residual`) at the positions of
a state with zero velocities: that is the net force of the springs and
gravity, and the segments' damping blocks ``C_j`` that make the
velocity-dependent forces (Kelvin-Voigt, transverse lag; drag) linear in
the velocities. The step never sees the kernels' internals; a change of
the kernels' signatures touches :func:`rhs_parameters` and
:func:`chain_split` only.

What an explicit phase can take (:func:`unsupported`): the elastic string
(the redistribution model is a DAE: it stays on IDA), compiled kernels,
ends that are still supports or free, constant gravity and the linear
drag (the fused terms of the core kernel; point masses only add to the node
masses it reads), no surfaces (their rows are algebraic), and no other physics term: a field, a fluid's loads or
added mass, a body's drag or a seabed run on IDA, which assembles every term.
"""

from __future__ import annotations

import numpy as np

from ..discretisation import kernels as _kernels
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
    """Everything :func:`chain_split` needs, as one tuple (built once per phase)."""
    n = chain.layout.size
    table = chain._ktable
    drag, tau_t = chain._kdamp
    return (chain._kidx, chain._kmass, chain._kh, drag, tau_t, float(gravity.value(t)), float(chain.length),
            table[0], table[1], table[2], table[3], table[4], table[5], np.zeros(n), np.empty(n))


@_jit
def chain_split(y, P, C):
    """The chain's forces split for an implicit-explicit step: at the positions of ``y`` with zero velocities.

    Returns the net force per node ``F_E`` (springs and gravity: every force
    that does not depend on the velocities; the held nodes' rows as for free
    ones) and fills ``C[j] = df_j / d(du_j)`` (``Kelvin-Voigt visc / h e e^T``
    plus the transverse lag ``a (I - e e^T)``), so that the velocity-dependent
    forces are ``f_j = C_j (v_{j+1} - v_j)`` and drag ``-c m v``: linear in
    the velocities at fixed positions, the stiff part the step treats
    implicitly. ``y``'s velocities must be zero.
    """
    idx, mass, h, drag, tau_t, g, length, st, tt, sl, stiff, visc, slack, zero, res = P
    e, perp, sc = _kernels.segment_kinematics(y, idx, h, tau_t, st, tt, sl, stiff, visc, slack)
    net = _kernels.node_residual(y, zero, res, idx, mass, h, drag, g, 0.0, e, perp, sc)
    N, dim = e.shape
    for j in range(N):
        kv = sc[6, j] / h[j]
        a = sc[4, j]
        for c in range(dim):
            for q in range(dim):
                ee = e[j, c] * e[j, q]
                C[j, c, q] = kv * ee + a * ((1.0 if c == q else 0.0) - ee)
    return net
