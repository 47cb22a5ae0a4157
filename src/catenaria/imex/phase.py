"""The ``imex`` scheme inside a run: one phase (or its wave-dominated start) stepped by :mod:`.scheme`.

:func:`run_phase` is what :class:`catenaria.integrate._Run` calls for a
phase the scheme can take (:func:`.forces.unsupported`). It steps from
output to output with :func:`.scheme.advance` (compiled; Python only at the
outputs and every :data:`CALL_WORK` node-steps, for signals and the progress
bar), writes the outputs and checks settling there, exactly as the IDA loop
does.

``run.method = "auto"`` hands the rest of the phase to IDA at the first
output where the motion has become settle-dominated:

* the line is nearly at rest: every node slower than :data:`SWITCH_QUIET`
  times the velocity tolerance ``atol_v`` (a one-step scheme at its
  tolerance keeps the nodes moving at ~``atol_v``, above the settle test's
  speed threshold, while IDA's Newton iteration drives them to rest: the
  unit hanging chain at N = 100 kept speeds ~1e-9 to t = 200 and never said
  it had settled), or
* the step collapsed: IDA takes over from the last accepted state (with
  ``"imex"`` the run fails with the advice of IDA's collapsed-step message).

(The explicit-spring scheme this replaced also switched once its mean step
reached a quarter of the springs' stability step while a segment was taut;
the linearly implicit step has no such limit, and that rule handed the
smooth end of the benchmark release to IDA: N = 100, rtol 1e-3, t = 2.8 s,
0.57-0.73 s of wall instead of ~0.25 s, same error, measured.)

Unlike LSODA this does not switch back inside the phase (a release starts
a new phase, which starts on this scheme again).

``run.method = "settle"`` starts the phase on :mod:`.capture` instead
(backward Euler, the snaps captured at the steps' ends, not located: a
number of steps independent of N) and goes on with the scheme above, as
``"auto"``, once :data:`.capture.HANDOVER_QUIET` x ``sqrt(l / g)`` have
passed with no segment changing branch and every segment taut (a line still
falling slack has not snapped yet); the rule does not depend on the output
interval.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SolverFailure
from ..stepping import absolute_tolerances, step_limit, step_note
from ..physics.damping import case_time_scale
from . import capture as _capture
from . import scheme
from .forces import rhs_parameters

#: "auto" switches to IDA once every node is slower than this many velocity tolerances
SWITCH_QUIET = 1000.0
#: node-steps per compiled call between two looks from Python (signals, progress bar): ~0.1 s
CALL_WORK = 500_000


class ImexStepper:
    """The one-step scheme on one chain: the compiled forces, tolerances, counters and the segments' branches."""

    def __init__(self, chain, case, t: float, atol: np.ndarray) -> None:
        self.P = rhs_parameters(chain, case.gravity, t)
        self.idx, self.mass = chain._kidx, chain._kmass
        self.free = np.ascontiguousarray(chain.free_nodes, dtype=float)
        self.rtol = float(case.run.rtol)
        self.atol = np.ascontiguousarray(atol, dtype=float)
        self.hmax = case.run.max_step if case.run.max_step > 0 else math.inf
        self.h = 0.0
        self.stats = np.zeros(4)
        self.mask = np.full(chain.N, -1.0)  # each segment's branch of the law, carried from call to call

    def advance(self, y: np.ndarray, t: float, target: float, max_steps: int) -> tuple[float, int]:
        """Step ``y`` in place towards ``target``; returns ``(t, status)`` (:data:`scheme.REACHED`, ...)."""
        t, self.h, status = scheme.advance(y, t, target, self.h, self.rtol, self.atol, self.hmax, max_steps,
                                         self.P, self.idx, self.mass, self.free, self.stats, self.mask)
        return t, status


def run_phase(run, chain, y: np.ndarray, phase_end: float, switch: bool,
              capture: bool = False) -> tuple[np.ndarray, bool]:
    """Step one phase of ``run`` (a :class:`catenaria.integrate._Run`) with the ``imex`` scheme.

    Returns the last state and whether the phase still needs IDA from
    ``run.t`` on (``switch`` allowed and the motion became stiff-dominated).
    ``capture``: start on :mod:`.capture` until :data:`.capture.HANDOVER_QUIET`
    x ``sqrt(l / g)`` pass with every segment taut and no change of branch
    (``run.method = "settle"``).
    """
    case, st = run.case, run.stats
    stepper = ImexStepper(chain, case, run.t, absolute_tolerances(case, chain))
    y = np.array(y, dtype=float)
    speeds = chain.layout.blocks(y)[:, chain.layout.v]  # a view: the steps write y in place
    limit = step_limit(case)
    atol_v = float(np.min(chain.layout.blocks(stepper.atol)[:, chain.layout.v]))
    call_steps = max(100, CALL_WORK // chain.N)
    t_start = run.t
    for key in ("solver_imex_steps", "solver_imex_rejected", "solver_imex_force_calls", "solver_imex_switches"):
        st.setdefault(key, 0)
    needs_ida = False
    cstats = np.zeros(4)
    capture_step = _capture.CAPTURE_STEP * case_time_scale(case)
    quiet_span = _capture.HANDOVER_QUIET * case_time_scale(case)
    quiet_since = run.t  # the end of the last stretch of capture steps in which a segment changed branch
    if capture:
        for key in ("solver_capture_steps", "solver_capture_iterations", "solver_capture_halvings"):
            st.setdefault(key, 0)
    try:
        while run.t < phase_end * (1 - 1e-14) - 1e-300:
            target = min(run.next_out, phase_end)
            before, interval_start = stepper.stats.copy(), run.t
            while capture and run.t < target:
                t0, switching = run.t, cstats[_capture.SWITCHING]
                run.t, status = _capture.advance(y, run.t, min(target, run.t + 0.25 * quiet_span), capture_step,
                                                 stepper.rtol, stepper.atol, int(call_steps), stepper.P, stepper.idx,
                                                 stepper.mass, stepper.free, cstats, stepper.mask)
                run.interrupts.check()
                run.bar.update(run.t - t0)
                if cstats[_capture.SWITCHING] != switching or not np.all(stepper.mask > 0.0):
                    quiet_since = run.t
                # the Newton iteration failed, or the snaps are over: the located scheme goes on from here
                if status == _capture.TOO_SMALL or run.t - quiet_since >= quiet_span * (1 - 1e-9):
                    capture = False
                    run.spans.append(("capture", t_start, run.t))
                    t_start = run.t
            while run.t < target:
                done = stepper.stats[scheme.STEPS] + stepper.stats[scheme.REJECTED] - before[scheme.STEPS] \
                    - before[scheme.REJECTED]
                failure = None
                if done >= limit:
                    failure = (f"the IMEX scheme could not reach the next output time {target:.6g} in "
                               f"run.max_num_steps = {limit} steps (at t = {run.t:.6g}, step {stepper.h:.3g}")
                else:
                    t0 = run.t
                    run.t, status = stepper.advance(y, run.t, target, int(min(call_steps, limit - done)))
                    run.interrupts.check()
                    run.bar.update(run.t - t0)
                    if status == scheme.TOO_SMALL:
                        failure = f"the IMEX scheme's step fell to {stepper.h:.3g} at t = {run.t:.6g}"
                if failure:
                    if switch:  # IDA takes over from the last accepted state
                        return y, True
                    raise SolverFailure(
                        f"{failure} ({step_note(case, chain, stepper.h)}); the output holds the run up to the "
                        "last completed output time")
            steps = stepper.stats[scheme.STEPS] - before[scheme.STEPS]
            if steps:
                st["solver_last_step"] = (run.t - interval_start) / steps
            if run.t >= run.next_out - 1e-12 * max(1.0, abs(run.next_out)):
                run._emit(chain, y)
            if case.run.stop_when_settled and run.settle.update(chain, run.t, y):
                run.status = "settled"
                run.message = f"settled at t = {run.settle.start:.6g} (criteria held for {run.settle.dwell:g})"
                break
            quiet = switch and float(np.abs(speeds).max()) <= SWITCH_QUIET * atol_v
            if quiet and run.t < phase_end:
                needs_ida = True
                break
    finally:
        if cstats[_capture.STEPS]:
            st["solver_steps"] += int(cstats[_capture.STEPS])
            st["solver_capture_steps"] += int(cstats[_capture.STEPS])
            st["solver_capture_iterations"] += int(cstats[_capture.ITERATIONS])
            st["solver_capture_halvings"] += int(cstats[_capture.HALVINGS])
            if capture:  # still capturing when the phase ended
                run.spans.append(("capture", t_start, run.t))
                t_start = run.t
        s = stepper.stats
        st["solver_steps"] += int(s[scheme.STEPS] + s[scheme.REJECTED])
        st["solver_imex_steps"] += int(s[scheme.STEPS])
        st["solver_imex_rejected"] += int(s[scheme.REJECTED])
        st["solver_imex_force_calls"] += int(s[scheme.RHS_CALLS])
        st["solver_imex_switches"] += int(s[scheme.SWITCHES])
        if not cstats[_capture.STEPS] or run.t > t_start:
            run.spans.append(("imex", t_start, run.t))
    return y, needs_ida
