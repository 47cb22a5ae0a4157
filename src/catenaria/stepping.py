"""Step control shared by the two integrators (IDA in :mod:`catenaria.integrate`, the one-step scheme of
:mod:`catenaria.imex`): absolute tolerances, the step limit and the note on a collapsing step.

Both read the same definitions so that a run's tolerances mean the same thing whichever scheme takes a phase.
"""

from __future__ import annotations

import math

import numpy as np

from .case import Case
from .physics.laws import law_from_case

#: a step below this share of run.output_interval counts as collapsed (:func:`step_note`, the progress bar)
COLLAPSED_STEP = 1e-6
#: the step limit's rule (:func:`step_limit`): IDA checks in every run.max_num_steps step attempts; the
#: run fails there only if, at the pace of that window, reaching t_end would take more than this many
#: windows (stuck: the step collapsed for good). A run that resolves many snaps but moves on continues
STUCK_WINDOWS = 1000
#: atol on the multipliers: keeps them out of IDA's error test (no IDASetSuppressAlg in scikit-sundae)
MULTIPLIER_ATOL = 1e6


def step_limit(case: Case) -> int:
    """The window of the step limit: ``run.max_num_steps``, by default ``max(100000, 100 N)``.

    The limit stops a solver that is stuck, not one that progresses: IDA
    checks in after every ``step_limit`` step attempts without reaching the
    next output (its ``max_num_steps`` per call), and the run fails there
    only if, at the pace of that window, the rest of the run would take more
    than :data:`STUCK_WINDOWS` windows (the step collapsed for good);
    otherwise it goes on. The rule does not depend on how often output is
    written. A release from slack costs steps in proportion to the
    segments' slack -> taut snaps, so a healthy run's steps grow with N
    (~9000 per output interval at N = 200 on the benchmark line of
    ``bench/bench_moordyn.py``); hence the default grows with N too.
    """
    return case.run.max_num_steps or max(100_000, 100 * case.mesh.segments)


def absolute_tolerances(case: Case, chain) -> np.ndarray:
    """Absolute tolerance of every unknown (IDA's and the IMEX scheme's): ``run.atol`` times its scale.

    Positions scale with ``l``, velocities with :func:`speed_scale`, energies
    with ``m`` times its square; the redistribution multipliers are kept out of
    the error test (:data:`MULTIPLIER_ATOL`).
    """
    lay = chain.layout
    scale_v = speed_scale(case)
    atol = np.empty((lay.nodes, lay.per_node))
    a = case.run.atol
    atol[:, lay.r] = a * case.string.length
    atol[:, lay.v] = a * scale_v
    atol[:, [lay.D, lay.W]] = a * case.string.mass * scale_v**2
    if chain.redistribution:
        atol[:, [lay.sigma]] = a * case.string.length
        atol[:, [lay.rho]] = a * scale_v
        atol[:, [lay.theta, lay.mu]] = MULTIPLIER_ATOL
    atol[:, lay.surface_slots] = MULTIPLIER_ATOL  # nu, eta: out of the error test as the length's multipliers
    return atol.ravel()


def speed_scale(case: Case) -> float:
    """The velocity scale of IDA's absolute tolerances, ``sqrt(g l + SE / lam)``."""
    return math.sqrt(max(case.gravity.g * case.string.length, 1e-300)
                     + law_from_case(case).stiffness / case.string.density)


def step_note(case: Case, chain, step: float) -> str:
    """Why a run is slow: its step size against the output interval and the chain's fastest time scale."""
    interval = case.run.output_interval
    wave = float(np.min(chain.h)) * math.sqrt(case.string.density / chain.stiffness)
    if step >= COLLAPSED_STEP * interval:
        return f"step {step:.2g}"
    return (f"the step size collapsed to {step:.2g} = {step / interval:.1g} x run.output_interval (the axial "
            f"wave crosses a segment in {wave:.2g}; IDA resolves time scales the damping does not remove: "
            "raise damping.internal, lower string.stiffness or mesh.segments, or loosen run.rtol)")
