"""The snap phase of a settle (``run.method = "settle"``): backward Euler with the snaps captured, not located.

A release from slack snaps every segment taut a few times (~2.5 N snaps on
the benchmark line of ``bench/bench_moordyn.py``), and a scheme that resolves
them -- IDA, or :mod:`.scheme`'s located switches -- takes steps in
proportion to N at a cost per step in proportion to N: its wall grows as
N^2 (measured: 2.0 over N = 400..800, ``bench_moordyn.py --anatomy``; 1.9
with the rotation terms in :mod:`.scheme`'s matrix, which lengthened its
steps between snaps 3x). A settle only needs the final state, so this
stepper does not resolve the snaps:

* implicit (backward) Euler on ``M dv/dt = F(r, v)``, ``dr/dt = v``, at the
  step :data:`CAPTURE_STEP` x the case time scale ``sqrt(l / g)`` (the same
  step for every mesh: a default means the same for a 1 m thread and a
  100 m line);
* each segment's branch of the law (slack / taut) is taken at the end of
  the step: a semismooth Newton iteration on the end velocities, with the
  branch of every segment re-read from the iterate (its elastic tension's
  sign); a segment whose branch flips back more than once keeps its last
  one for the rest of that step (the iteration would cycle; its branch is
  then re-read at the next step). A snap inside a step is an inelastic
  impact at the step's end, first order in time;
* inside the step Kelvin-Voigt acts on the mean length rate ``(L - L0) /
  h`` and the transverse lag with the step start's coefficient and
  direction (:func:`.forces.step_forces`): the step's force is a gradient
  in the positions plus a damping linear in the velocities, and the blocks
  are its exact derivatives. With the end-point forms
  (:func:`.forces.chain_forces`) the matrix missed a turning segment's
  terms, ~N^2 next to a node's mass: 5 -> 23 iterations per step from N =
  400 to 3200 on the benchmark line, 2 219 halved steps at 3200; now 2.7 ->
  6.2, 152 (``bench/bench_moordyn.py``);
* every Newton iteration is one block-tridiagonal solve of
  ``M (1 + h drag) + h L(C) + h^2 L(K)`` (:func:`.scheme.factor`,
  :func:`.scheme.solve`, the blocks of :func:`.forces.step_forces` at the
  iterate): the cost of a step is ~N, the number of steps does not depend
  on N, and the iterations per step only slowly.

The equilibria of the discrete step are the static equilibria of the chain
(``F(r, 0) = 0``), so the state it settles to is the static shape (tested
against the closed form); the trajectory it writes is first order in time
(documented in docs/guide/performance.md with its measured distance to the
resolved transient). ``D`` books the step's damping forces' work at its end
velocities (backward Euler's quadrature); the scheme's own numerical
dissipation is not in it, so the energy balance of this phase holds only to
first order.

:func:`catenaria.imex.phase.run_phase` runs this stepper from the release
until :data:`HANDOVER_QUIET` x ``sqrt(l / g)`` pass with no segment changing
branch and every segment taut at its end (checked every quarter of that,
whatever the output interval), then hands over to :mod:`.scheme` and, as
``"auto"`` does, to IDA.
"""

from __future__ import annotations

import math

import numpy as np

from ..discretisation import kernels as _kernels
from .forces import _jit, chain_forces, step_forces, step_start
from .scheme import _state, _store, factor, solve

#: the step, in units of the case time scale sqrt(l / g) (1.0e-3 s on the 100 m benchmark line); measured on
#: that line: 2.7 (N = 400) to 6.2 (N = 3200) Newton iterations per step with the anti-cycling rule and the
#: step's own damping forms, the same settled shape as the resolved run at every N
CAPTURE_STEP = 3.0e-4
#: Newton iterations per step before the step is halved
MAX_ITERATIONS = 30
#: a segment's branch may flip this many times inside one step's iteration; then it keeps its last one
MAX_FLIPS = 1
#: the Newton iteration has converged when every velocity correction is below this many velocity tolerances
NEWTON_TOLERANCE = 0.1
#: the step is halved at most this many times in a row (then the stepper gives up: IDA takes over)
MAX_HALVINGS = 20
#: the resolved scheme takes over once this long (in units of sqrt(l / g); 0.48 s on the benchmark line) has
#: passed with every segment taut and no change of branch: the snaps are over
HANDOVER_QUIET = 0.15

#: statuses of :func:`advance` (as :mod:`.scheme`'s)
REACHED, BUDGET, TOO_SMALL = 0, 1, 2
#: stats slots: steps, Newton iterations, halvings, steps in which some segment changed branch
STEPS, ITERATIONS, HALVINGS, SWITCHING = 0, 1, 2, 3


@_jit
def advance(y, t, t_end, h, rtol, atol, max_steps, P, idx, mass, free, stats, mask):
    """Step ``y`` (in place) from ``t`` to exactly ``t_end`` by backward Euler with captured snaps.

    ``h`` the step; ``mask`` each segment's branch (1 taut, 0 slack), carried
    from call to call (a negative first entry: taken from the state).
    Returns ``t, status``.
    """
    p, v0 = idx[0], idx[3]
    n, dim = mass.size, idx[1]
    N = n - 1
    r, v, D = np.empty((n, dim)), np.empty((n, dim)), np.empty(n)
    _state(y, idx, r, v, D)
    F, Fd = np.empty((n, dim)), np.empty((n, dim))
    C, K, Bk = np.zeros((N, dim, dim)), np.zeros((N, dim, dim)), np.empty((N, dim, dim))
    Dinv, Lf = np.empty((n, dim, dim)), np.zeros((n, 2, dim, dim))
    el, L0, a0, dirs = np.empty(N), np.empty(N), np.empty(N), np.empty((N, dim))
    flips, start = np.zeros(N), np.empty(N)
    r1, v1, G, dv = np.empty((n, dim)), np.empty((n, dim)), np.empty((n, dim)), np.empty((n, dim))
    drag = P[3]
    slack = P[12] != _kernels.SPRING  # a law that carries compression has one branch: nothing to switch
    if mask[0] < 0.0:
        chain_forces(r, v, mask, P, F, Fd, el, C, K, False)
        for j in range(N):
            mask[j] = 1.0 if el[j] > 0.0 or not slack else 0.0
    steps, halvings, h0 = 0, 0, h
    while t < t_end:
        if steps >= max_steps:
            _store(y, r, v, D, idx)
            return t, BUDGET
        hh = min(h, t_end - t)
        last = t + hh >= t_end
        for j in range(N):
            flips[j] = 0.0
            start[j] = mask[j]
        step_start(r, P, L0, a0, dirs)
        for i in range(n):
            for c in range(dim):
                v1[i, c] = v[i, c] if free[i] > 0.0 else 0.0
        converged = False
        for it in range(MAX_ITERATIONS):
            for i in range(n):
                for c in range(dim):
                    r1[i, c] = r[i, c] + hh * v1[i, c]
            step_forces(r1, v1, mask, P, F, Fd, el, C, K, True, L0, a0, dirs, hh)
            if slack:  # each segment on the branch of the iterate, unless it cycles
                changed = False
                for j in range(N):
                    m = 1.0 if el[j] > 0.0 else 0.0
                    if m != mask[j] and flips[j] < MAX_FLIPS + 1:
                        flips[j] += 1.0
                        if flips[j] <= MAX_FLIPS:
                            mask[j] = m
                            changed = True
                if changed:
                    step_forces(r1, v1, mask, P, F, Fd, el, C, K, True, L0, a0, dirs, hh)
            for j in range(N):
                for c in range(dim):
                    for q in range(dim):
                        Bk[j, c, q] = C[j, c, q] + hh * K[j, c, q]
            factor(Bk, mass, free, drag, hh, Dinv, Lf)
            for i in range(n):
                for c in range(dim):
                    G[i, c] = (hh * F[i, c] - mass[i] * (v1[i, c] - v[i, c])) if free[i] > 0.0 else 0.0
            solve(Bk, free, hh, Dinv, Lf, G, dv)
            stats[ITERATIONS] += 1
            worst = 0.0
            for i in range(n):
                if free[i] > 0.0:
                    for c in range(dim):
                        v1[i, c] += dv[i, c]
                        q = abs(dv[i, c]) / (atol[i * p + v0 + c] + rtol * abs(v1[i, c]))
                        if q > worst or q != q:
                            worst = q if q == q else math.inf
            if worst <= NEWTON_TOLERANCE:
                converged = True
                break
        if not converged:
            for j in range(N):
                mask[j] = start[j]
            h = 0.5 * hh
            halvings += 1
            stats[HALVINGS] += 1
            if halvings > MAX_HALVINGS:
                _store(y, r, v, D, idx)
                return t, TOO_SMALL
            continue
        halvings = 0
        h = min(h0, 2.0 * h)
        for i in range(n):  # the damping forces at the end state, for D
            for c in range(dim):
                r1[i, c] = r[i, c] + hh * v1[i, c]
        step_forces(r1, v1, mask, P, F, Fd, el, C, K, False, L0, a0, dirs, hh)
        switched = False
        for j in range(N):
            if start[j] != mask[j]:
                switched = True
        for i in range(n):
            if free[i] > 0.0:
                pw = 0.0
                for c in range(dim):
                    pw -= Fd[i, c] * v1[i, c]
                D[i] += hh * pw
            for c in range(dim):
                r[i, c] = r1[i, c]
                v[i, c] = v1[i, c]
        steps += 1
        stats[STEPS] += 1
        if switched:
            stats[SWITCHING] += 1
        t = t_end if last else t + hh
    _store(y, r, v, D, idx)
    return t, REACHED
