"""The time integrator: SUNDIALS IDA (scikit-sundae) driving the chain, streamed to netCDF.

A run is a sequence of *phases* separated by the times where the problem
changes discontinuously: a release (the set of held ends changes) and the
breakpoints of the time functions (kinks of ramps and tables). Each phase
gets a fresh :class:`~catenaria.discretisation.chain.Chain` and IDA
instance, started from consistent values (the multipliers recomputed from
the acceleration-level constraint), so no step straddles a kink.

Inside a phase the solver is advanced one internal step at a time
(``step(..., "onestep", tstop=next_output)``), which gives exact output
times, our own step counts, the settling check after every step, and the
events (redistribution: stretch falling to zero, a support pulling the
chord past ``l``) through IDA's root finding.
"""

from __future__ import annotations

import math
import signal
import time as _time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import scipy.sparse as sp
from sksundae.ida import IDA
from tqdm.auto import tqdm

from .case import Case
from .discretisation.chain import Chain
from .errors import CaseError, EventStop, SolverFailure
from .initial import initial_positions
from .supports import Support

#: a segment whose stretch falls below this has collapsed (redistribution event)
STRETCH_FLOOR = 1e-3
#: linsolver = "auto" uses the band solver up to this many unknowns (its dense template is NEQ^2 doubles)
BAND_LIMIT = 5000
#: the chord event fires this (relative) short of l: a wire pulled straight has unbounded tension
CHORD_MARGIN = 1e-4
#: output states of the redistribution model are projected back when sum L - l exceeds this (relative)
LENGTH_TOLERANCE = 1e-11
#: atol on the multipliers: keeps them out of IDA's error test (no IDASetSuppressAlg in scikit-sundae)
MULTIPLIER_ATOL = 1e6


@dataclass
class RunResult:
    """What :func:`simulate` returns.

    Attributes
    ----------
    path : Path or None
        The netCDF output (None for ``simulate(case, None)``: the output was
        read into memory and its temporary file removed).
    status : str
        ``"complete"``, ``"settled"``, ``"event"``, ``"failed"`` or ``"interrupted"``.
    message : str
        One line for humans.
    settled : bool
    settle_time : float or None
    t_final : float
    stats : dict
        Solver statistics (also stored in the file).
    """

    path: Path
    status: str
    message: str
    settled: bool = False
    settle_time: float | None = None
    t_final: float = 0.0
    stats: dict = field(default_factory=dict)
    _loaded: object = field(default=None, repr=False, compare=False)

    def dataset(self):
        """The output as an :class:`xarray.Dataset` (loaded into memory)."""
        if self._loaded is not None:
            return self._loaded
        from .output import open_output

        with open_output(self.path) as ds:
            return ds.load()


def check_runnable(case: Case, t0: float = 0.0) -> None:
    """Reject cases a dynamic run cannot take, with the field and the allowed range."""
    if case.string.inextensible:
        raise CaseError(
            "string.stiffness = inf: a dynamic run needs a finite stiffness (0 < SE < inf); "
            "use `catenaria statics` for the inextensible limit"
        )
    run = case.run
    if run.output_interval > run.t_end:
        raise CaseError(
            f"run.output_interval = {run.output_interval}: must be <= run.t_end = {run.t_end}"
        )
    for name, end in (("a", case.ends.a), ("b", case.ends.b)):
        if end.release_time is not None and not (t0 < end.release_time < run.t_end):
            raise CaseError(
                f"ends.{name}.release_time = {end.release_time}: must lie inside the run, "
                f"{t0} < release_time < run.t_end = {run.t_end}"
            )


def _phase_boundaries(case: Case, t0: float, t_end: float) -> list[float]:
    times = {t_end}
    for spec in (case.ends.a, case.ends.b):
        sup = Support.from_spec(spec)
        if sup.release_time is not None:
            times.add(sup.release_time)
        times.update(sup.breakpoints())
    if case.gravity.ramp_time > 0:
        times.add(case.gravity.ramp_time)
    return sorted(t for t in times if t0 < t <= t_end)


def _forcing_quiet_after(case: Case) -> float:
    """Time after which nothing external changes (inf for periodic motions)."""
    last = case.gravity.ramp_time
    for spec in (case.ends.a, case.ends.b):
        for f in (spec.motion, Support.from_spec(spec).force):
            if f is None:
                continue
            if f.type == "sine":
                return math.inf
            last = max([last] + f.breakpoints())
        if spec.release_time is not None:
            last = max(last, spec.release_time)
    return last


class _Solver:
    """One IDA instance for one phase, with the Jacobian scattered into IDA's template."""

    def __init__(self, chain: Chain, case: Case, t: float) -> None:
        self.chain = chain
        lay = chain.layout
        rows, cols = chain._rows, chain._cols
        self._rows, self._cols = rows, cols
        scale_v = math.sqrt(max(case.gravity.g * case.string.length, 1e-300) + chain.stiffness / case.string.density)
        atol = np.empty((lay.nodes, lay.per_node))
        a = case.run.atol
        atol[:, lay.r] = a * case.string.length
        atol[:, lay.v] = a * scale_v
        atol[:, [lay.D, lay.W]] = a * case.string.mass * scale_v**2
        algebraic: list[int] = []
        if chain.redistribution:
            atol[:, [lay.sigma]] = a * case.string.length
            atol[:, [lay.rho]] = a * scale_v
            atol[:, [lay.theta, lay.mu]] = MULTIPLIER_ATOL
            for k in (lay.sigma, lay.rho, lay.theta, lay.mu):
                algebraic += list(np.arange(lay.nodes) * lay.per_node + k)
        for node, held in zip(chain.end_nodes, chain.held):
            if held:
                algebraic += list(node * lay.per_node + lay.r.start + np.arange(2 * chain.dim))
        options = dict(
            rtol=case.run.rtol,
            atol=atol.ravel(),
            algebraic_idx=sorted(int(i) for i in algebraic) or None,
            max_num_steps=case.run.max_num_steps,
            max_step=case.run.max_step,
            max_nonlin_iters=8,
            jacfn=self._jacobian,
        )
        kind = case.run.linsolver
        if kind == "auto":
            kind = "band" if lay.size <= BAND_LIMIT else "sparse"
        self.linsolver = kind
        if kind == "band":
            lband, uband = lay.bandwidth()
            options.update(linsolver="band", lband=lband, uband=uband)
            self._scatter = self._scatter_band
        else:
            ones = np.ones(rows.size)
            pattern = sp.csc_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=(lay.size,) * 2)
            self._perm = pattern.data.astype(np.int64) - 1
            options.update(linsolver="sparse", sparsity=sp.csc_matrix((ones, (rows, cols)), shape=(lay.size,) * 2))
            self._scatter = self._scatter_sparse
        events = self._events(case)
        if events is not None:
            options.update(eventsfn=events, num_events=len(events.names))
            self.event_names = events.names
        else:
            self.event_names = []
        with warnings.catch_warnings():
            # with 'sparse', scikit-sundae warns that its own sparse FD Jacobian is unused: we give jacfn
            warnings.filterwarnings("ignore", message="Custom sparse Jacobian approximation")
            self.ida = IDA(chain.residual, **options)

    def _jacobian(self, t, y, yp, res, cj, JJ) -> None:
        self._scatter(self.chain.jacobian_values(t, y, cj), JJ)

    def _scatter_band(self, vals, JJ) -> None:
        JJ[self._rows, self._cols] = vals

    def _scatter_sparse(self, vals, JJ) -> None:
        JJ[:] = vals[self._perm]

    def _events(self, case: Case):
        chain = self.chain
        if not chain.redistribution:
            return None
        lay = chain.layout
        both = all(chain.held)
        sa, sb = chain.supports

        def eventsfn(t, y, yp, ev):
            r = lay.blocks(y)[:, lay.r]
            L = np.sqrt(np.sum(np.diff(r, axis=0) ** 2, axis=1))
            ev[0] = np.min(L) / chain.h - STRETCH_FLOOR
            if both:
                ev[1] = chain.length * (1 - CHORD_MARGIN) - np.linalg.norm(sb.point(t)[0] - sa.point(t)[0])

        eventsfn.names = ["stretch_collapse"] + (["chord_exceeds_length"] if both else [])
        eventsfn.terminal = [True] * len(eventsfn.names)
        eventsfn.direction = [-1] * len(eventsfn.names)
        return eventsfn


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into KeyboardInterrupt so a terminated run closes its file."""

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not in the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _settle_scales(case: Case) -> tuple[float, float, float]:
    """Reference speed and acceleration of the settling test, and the round-off floor of the latter.

    The net nodal force of an exact discrete equilibrium evaluated in floating
    point is not zero: spring forces ~ SE cancel to ~ SE eps on nodes of mass
    lam h, i.e. an acceleration ~ SE eps / (lam h^2) (measured: 1.5e-10 at
    N = 400 for SE = 2). The acceleration test never asks for less than ten times that.
    """
    s = case.string
    acc = case.gravity.g + s.stiffness / (s.density * s.length)
    h = s.length / case.mesh.segments
    floor = 10 * np.finfo(float).eps * s.stiffness / (s.density * h * h)
    return math.sqrt(acc * s.length), acc, floor


def simulate(
    case: Case,
    path: str | Path | None,
    *,
    overwrite: bool = False,
    progress: bool = True,
    restart: str | Path | None = None,
) -> RunResult:
    """Run a case in time with IDA and stream the output to netCDF.

    Parameters
    ----------
    case : Case
        The validated case (``string.stiffness`` must be finite).
    path : path-like or None
        Output netCDF file (written as a temporary file, moved into place at
        the end whatever the outcome). ``None``: run into a temporary file
        and keep the output in memory only (``result.dataset()``; for
        notebooks); if the run raises, the temporary file is kept and its
        path is noted on the exception.
    overwrite : bool
        Allow replacing an existing ``path``.
    progress : bool
        Show a tqdm progress bar (only if the run lasts more than a second).
    restart : path-like, optional
        Continue from the last state of this earlier output (time,
        positions, velocities, accumulated energies); the multipliers are
        recomputed consistently.

    Returns
    -------
    RunResult

    Raises
    ------
    CaseError
        The case cannot be run (nothing is written).
    EventStop
        A physical event stopped the run; the file holds everything up to it.
    SolverFailure
        IDA failed; the file holds everything up to the last output.
    """
    from .output import RunWriter, read_last_state

    if path is None:
        return _simulate_in_memory(case, progress=progress, restart=restart)
    t0, D0, W0 = 0.0, 0.0, 0.0
    if restart is not None:
        state = read_last_state(restart)
        t0 = float(state["time"])
        r = np.asarray(state["position"], float)
        v = np.asarray(state["velocity"], float)
        D0, W0 = float(state["dissipated"]), float(state["work"])
        notes = [f"restarted from {restart} at t = {t0:.12g}"]
        if r.shape != (case.mesh.segments + 1, case.dimension):
            raise CaseError(
                f"--restart {restart}: its state has {r.shape[0]} nodes in {r.shape[1]} dimensions; "
                f"the case needs mesh.segments + 1 = {case.mesh.segments + 1} nodes in {case.dimension}"
            )
    # the release window is a property of the case (0 < release_time < t_end): a restart
    # after a release continues with that end free, it is not a release outside the run
    check_runnable(case)
    if restart is None:
        r, v, notes = initial_positions(case)
    run = case.run
    t_end = run.t_end
    if t0 >= t_end:
        raise CaseError(f"run.t_end = {t_end}: must be later than the restart time {t0}")
    s_nodes = np.linspace(0.0, case.string.length, case.mesh.segments + 1)
    boundaries = _phase_boundaries(case, t0, t_end)
    quiet_after = _forcing_quiet_after(case)
    v_ref, a_ref, a_floor = _settle_scales(case)
    tol, dwell = run.settle_tolerance, run.settle_dwell
    supports = (Support.from_spec(case.ends.a), Support.from_spec(case.ends.b))

    stats = dict(solver_steps=0, solver_residual_calls=0, solver_jacobian_calls=0,
                 solver_phases=0, solver_projections=0, solver_wall_time=0.0, solver_last_step=0.0)
    status, message = "complete", ""
    settle_start: float | None = None
    settle_time: float | None = None
    events: list[str] = []
    wall0 = _time.perf_counter()
    chains: list[Chain] = []

    written = [-math.inf]  # time of the last output written

    def emit(chain: Chain, t: float, y: np.ndarray) -> None:
        writer.append(t, chain.diagnostics(t, y))
        written[0] = t

    def count_calls() -> None:
        stats["solver_residual_calls"] = sum(c.n_residual_calls for c in chains)
        stats["solver_jacobian_calls"] = sum(c.n_jacobian_calls for c in chains)
        stats["solver_wall_time"] = _time.perf_counter() - wall0

    writer = RunWriter(path, case, s_nodes, case.dimension, overwrite=overwrite)
    with writer, _sigterm_as_interrupt():
        if notes:
            writer.set_attrs(notes="; ".join(notes))
        bar = tqdm(total=t_end, initial=t0, disable=not progress, delay=1.0, unit="t",  # absolute t on restarts
                   bar_format="{l_bar}{bar}| t={n:.3g}/{total:.3g} [{elapsed}<{remaining}{postfix}]")
        t = t0
        steps_since_output = 0
        next_out = t0
        chain = None
        y = None
        try:
            for phase_end in boundaries:
                held = (supports[0].held(t), supports[1].held(t))
                chain = Chain(case, held)
                if y is not None:
                    lay_old = chain.layout
                    Bold = lay_old.blocks(y)
                    r, v = Bold[:, lay_old.r].copy(), Bold[:, lay_old.v].copy()
                    D0, W0 = float(np.sum(Bold[:, lay_old.D])), float(np.sum(Bold[:, lay_old.W]))
                y, yp = chain.consistent_state(t, r, v, D0, W0)
                if written[0] == -math.inf:
                    emit(chain, t, y)
                    next_out = t0 + run.output_interval
                solver = _Solver(chain, case, t)
                chains.append(chain)
                solver.ida.init_step(t, y, yp)
                stats["solver_phases"] += 1
                while t < phase_end * (1 - 1e-14) - 1e-300:
                    target = min(next_out, phase_end)
                    res = solver.ida.step(target, method="onestep", tstop=target)
                    stats["solver_steps"] += 1
                    steps_since_output += 1
                    if steps_since_output > run.max_num_steps:
                        raise SolverFailure(
                            f"IDA could not reach the next output time {target:.6g} in run.max_num_steps = "
                            f"{run.max_num_steps} steps (at t = {res.t:.6g}, last step {float(res.t - t):.3g}; "
                            f"steps {stats['solver_steps']}); the output holds the run up to the last "
                            "completed output time"
                        )
                    if not res.success:
                        raise SolverFailure(
                            f"IDA failed at t = {res.t:.6g} (status {res.status}: {res.message}); "
                            f"steps {stats['solver_steps']}, last step {stats['solver_last_step']:.3g}; "
                            "the output holds the run up to the last completed output time"
                        )
                    stats["solver_last_step"] = float(res.t - t)
                    bar.update(float(res.t - t))
                    t, y = float(res.t), res.y
                    if res.status == 2:  # IDA_ROOT_RETURN
                        # i_events: one row of IDAGetRootInfo flags per occurrence; the last row is this one
                        flags = np.atleast_2d(res.i_events)[-1]
                        hit = [name for name, f in zip(solver.event_names, flags) if f != 0]
                        status = "event"
                        message = _event_message(case, chain, t, y, hit)
                        events.append(message)
                        emit(chain, t, y)
                        raise EventStop(message)
                    if t >= next_out - 1e-12 * max(1.0, abs(next_out)):
                        steps_since_output = 0
                        if chain.redistribution and abs(chain.length_defect(y)) > LENGTH_TOLERANCE * chain.length:
                            # IDA holds sum L = l only to its Newton tolerance (~1e-9 l);
                            # put the output state back on the constraint and restart there
                            y, yp = chain.project(t, y)
                            solver.ida.init_step(t, y, yp)
                            stats["solver_projections"] += 1
                        emit(chain, t, y)
                        next_out = t0 + (round((t - t0) / run.output_interval) + 1) * run.output_interval
                        bar.set_postfix_str(f"steps={stats['solver_steps']}", refresh=False)
                    if run.stop_when_settled and t >= quiet_after:
                        B = chain.layout.blocks(y)
                        vmax = float(np.max(np.abs(B[:, chain.layout.v])))
                        quiet = vmax <= tol * v_ref and chain.static_residual(t, y) <= max(tol * a_ref, a_floor)
                        if not quiet:
                            settle_start = None
                        elif settle_start is None:
                            settle_start = t
                        elif t - settle_start >= dwell:
                            settle_time = settle_start
                            status = "settled"
                            message = f"settled at t = {settle_start:.6g} (criteria held for {dwell:g})"
                            break
                if status == "settled":
                    break
            # the last state is always on file
            if chain is not None and written[0] < t:
                emit(chain, t, y)
            if status == "complete":
                message = f"reached t_end = {t_end:g}"
        except BaseException as err:
            count_calls()
            writer.set_attrs(**stats, settled=0, events="; ".join(events))
            if isinstance(err, EventStop):
                writer.set_status("event", message)
            bar.close()
            raise
        finally:
            bar.close()
        count_calls()
        writer.set_attrs(**stats, settled=int(status == "settled"),
                         settle_time=settle_time if settle_time is not None else float("nan"),
                         events="; ".join(events))
        writer.set_status(status, message)
    return RunResult(Path(writer.path), status, message, status == "settled", settle_time, t, stats)


def _simulate_in_memory(case: Case, *, progress: bool, restart: str | Path | None) -> RunResult:
    """``simulate(case, None)``: run into a temporary file, return the output loaded in memory."""
    import shutil
    import tempfile

    tmpdir = Path(tempfile.mkdtemp(prefix="catenaria-"))
    try:
        result = simulate(case, tmpdir / "run.nc", progress=progress, restart=restart)
    except BaseException as err:
        if (tmpdir / "run.nc").exists() and hasattr(err, "add_note"):
            err.add_note(f"the output up to the stop is in {tmpdir / 'run.nc'}")
        else:
            shutil.rmtree(tmpdir, ignore_errors=True)
        raise
    result._loaded = result.dataset()
    result.path = None
    shutil.rmtree(tmpdir, ignore_errors=True)
    return result


def _event_message(case: Case, chain: Chain, t: float, y: np.ndarray, names: list[str]) -> str:
    lay = chain.layout
    r = lay.blocks(y)[:, lay.r]
    L = np.linalg.norm(np.diff(r, axis=0), axis=1)
    if "stretch_collapse" in names:
        j = int(np.argmin(L))
        s_mid = (j + 0.5) * chain.h
        try:
            from .statics import threshold

            thr = f"{threshold(case):.6g}"
        except Exception as err:  # the threshold is advice; never hide the event for it
            thr = f"unavailable ({err})"
        return (
            f"stretch fell to {L[j] / chain.h:.3g} at s = {s_mid:.6g}, t = {t:.6g}: the wire's masses "
            f"collapse (string.stiffness = {chain.stiffness:g}; static existence threshold SE = {thr})"
        )
    sa, sb = chain.supports
    chord = float(np.linalg.norm(sb.point(t)[0] - sa.point(t)[0]))
    return (
        f"t = {t:.6g}: the supports pull the chord to {chord:.6g}, within {CHORD_MARGIN:g} of "
        f"string.length = {chain.length:g}; the inextensible wire cannot follow (run stopped)"
    )
