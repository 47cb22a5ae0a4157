"""The time integrator: SUNDIALS IDA (scikit-sundae) driving the chain, streamed to netCDF.

A run is a sequence of *phases* separated by the times where the problem
changes discontinuously: a release (the set of held ends changes) and the
breakpoints of the time functions (kinks of ramps and tables). Each phase
gets a fresh :class:`~catenaria.discretisation.chain.Chain` and IDA
instance, started from consistent values (the multipliers recomputed from
the acceleration-level constraint), so no step straddles a kink.

Inside a phase the solver runs in normal mode from one output time to the
next (``step(next_output, "normal", tstop=next_output)``: exact output
times, no return to Python between internal steps); the settling check runs
at the outputs, and the events (redistribution: stretch falling to zero, a
support pulling the chord past ``l``) stop IDA through its root finding.
"""

from __future__ import annotations

import io
import math
import signal
import time as _time
import warnings
from contextlib import contextmanager, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import scipy.sparse as sp
from sksundae.ida import IDA
from tqdm.auto import tqdm

from .case import Case
from .discretisation.chain import Chain
from .discretisation.layout import StateLayout
from .discretisation.mesh import Mesh
from .errors import CaseError, EventStop, SolverFailure
from .initial import initial_positions
from .physics.damping import resolve_damping
from .physics.ends import ends_from_case
from .physics.laws import law_from_case
from .physics.models import model_of
from .physics.terms import load_time_functions
from .stepping import COLLAPSED_STEP, STUCK_WINDOWS, absolute_tolerances, speed_scale, step_limit, step_note

#: a segment whose stretch falls below this has collapsed (redistribution event)
STRETCH_FLOOR = 1e-3
#: address space (bytes) that scikit-sundae's dense NEQ x NEQ band template may take: "auto" picks the
#: band solver up to it and "band" is refused above it. The template is allocated without huge pages
#: (:func:`_small_pages`), so only the pages holding the band become resident (~2 per row: 96 MB at
#: N = 3200); 4 GiB is N = 3860 for the 2-D elastic string
BAND_TEMPLATE_LIMIT = 4 * 2**30
#: without numpy's huge-page switch the whole template becomes resident: "auto" keeps it under 200 MB
BAND_RESIDENT_LIMIT = 200 * 2**20
#: the chord event fires this (relative) short of l: a wire pulled straight has unbounded tension,
#: and closer than this the rings are thrown along the wire (the stretch event would fire first)
CHORD_MARGIN = 5e-3
#: output states of the redistribution model are projected back when sum L - l exceeds this (relative)
LENGTH_TOLERANCE = 1e-11
#: step attempts between two progress notes inside one call of IDA (normal mode)
PROGRESS_STEPS = 500
#: the progress bar says "collapsed" only once the mean advance per step attempt has stayed below
#: COLLAPSED_STEP x run.output_interval for this many progress notes in a row (COLLAPSED_NOTES x
#: PROGRESS_STEPS attempts): a snap resolves in a few hundred tiny steps and is no collapse
COLLAPSED_NOTES = 4
#: output states on surfaces are projected back when a node is farther than this (relative to l) from its surface
SURFACE_TOLERANCE = 1e-11
#: the root functions of the unilateral surfaces (a node joins or leaves): a switch of the active set, no stop
SURFACE_EVENT = "surface_contact"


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

    Examples
    --------
    >>> result = cat.simulate(case, None, progress=False)  # in memory: no file is kept
    >>> result.path is None, result.status
    (True, 'settled')
    >>> bool(result.settle_time < result.t_final <= case.run.t_end)
    True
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
    damping = resolve_damping(case)
    for name in ("drag", "internal", "transverse"):
        value = getattr(damping, name)
        if not math.isfinite(value):
            raise CaseError(
                f"damping.{name}: the relative default gives {value} for this case (its scales under- or "
                f"overflow: string.stiffness / string.density = {case.string.axial_stiffness / case.string.density:.3g}); "
                f"give damping.{name} as an absolute value"
            )
    # a ramp shorter than this is a step at round-off of the time scale: its rate g/ramp_time overflows
    # what the solver can integrate (give 0 for no ramp)
    shortest = 1e-9 * run.t_end
    if 0.0 < case.gravity.ramp_time < shortest:
        raise CaseError(
            f"gravity.ramp_time = {case.gravity.ramp_time:g}: must be 0 (no ramp) or >= {shortest:g} "
            f"(1e-9 run.t_end)"
        )
    if run.method == "imex":
        why = _imex_refusal(case)
        if why:
            raise CaseError(f"run.method = 'imex': {why}; use run.method = 'auto' or 'ida'")
    if run.linsolver == "band":
        neq = StateLayout(case.mesh.segments, case.dimension, model_of(case).holds_length, len(case.surfaces)).size
        need = 8.0 * neq * neq
        if need > BAND_TEMPLATE_LIMIT:
            raise CaseError(
                f"run.linsolver = 'band' at mesh.segments = {case.mesh.segments}: scikit-sundae's band solver "
                f"keeps a dense {neq} x {neq} template, {need / 2**30:.3g} GiB of address space (limit "
                f"{BAND_TEMPLATE_LIMIT / 2**30:g} GiB); use run.linsolver = 'sparse' (O(N) memory) or 'auto'"
            )
    for name, end in (("a", case.ends.a), ("b", case.ends.b)):
        if end.release_time is not None and not (t0 < end.release_time < run.t_end):
            raise CaseError(
                f"ends.{name}.release_time = {end.release_time}: must lie inside the run, "
                f"{t0} < release_time < run.t_end = {run.t_end}"
            )


def _imex_refusal(case: Case) -> str | None:
    """Why no phase of ``case`` may run on the IMEX scheme (None: every phase can)."""
    if model_of(case).holds_length:
        return "the redistribution model is a DAE and runs on IDA"
    if case.surfaces:
        return "a string on surfaces ([[surfaces]]) is a DAE and runs on IDA"
    if case.run.kernels != "compiled":
        return "it needs run.kernels = 'compiled'"
    ends = (case.ends.a, case.ends.b)
    if case.fields or case.seabed is not None or (case.fluid is not None and case.fluid.density > 0) \
            or any(end.mass or end.volume or end.drag_area for end in ends):
        return ("fields, a fluid, bodies at the ends and a seabed are physics terms the IMEX step does not "
                "take (they run on IDA)")
    if case.gravity.ramp_time > 0:
        return "gravity.ramp_time must be 0 (a ramped gravity runs on IDA)"
    for name, end in (("a", case.ends.a), ("b", case.ends.b)):
        if end.kind == "fixed" and end.motion is not None:
            return f"ends.{name}.motion: a moving support runs on IDA"
        if end.kind not in ("fixed", "free"):
            return f"ends.{name}.kind = {end.kind!r}: only fixed (still) and free ends run on IMEX"
    return None


def _phase_boundaries(case: Case, t0: float, t_end: float) -> list[float]:
    times = {t_end}
    for end in ends_from_case(case):
        if end.release_time() is not None:
            times.add(end.release_time())
        times.update(end.breakpoints())
    if case.gravity.ramp_time > 0:
        times.add(case.gravity.ramp_time)
    for function in load_time_functions(case):  # fields, the current
        times.update(function.breakpoints())
    # a kink closer to the start than the round-off of the time scale is no phase of its own
    # (IDA cannot take a step that short: "tstop is behind current t")
    floor = t0 + 64 * np.finfo(float).eps * max(abs(t0), t_end)
    return sorted(t for t in times if floor < t <= t_end)


def _forcing_quiet_after(case: Case) -> float:
    """Time after which nothing external changes (inf for periodic motions)."""
    last = case.gravity.ramp_time
    for spec in (case.ends.a, case.ends.b):
        for f in (spec.motion, spec.force_function):
            if f is None:
                continue
            if f.type == "sine":
                return math.inf
            last = max([last] + f.breakpoints())
        if spec.release_time is not None:
            last = max(last, spec.release_time)
    for f in load_time_functions(case):
        if f.type == "sine":
            return math.inf
        last = max([last] + f.breakpoints())
    return last


class _Solver:
    """One IDA instance for one phase, with the Jacobian scattered into IDA's template."""

    def __init__(self, chain: Chain, case: Case, t: float) -> None:
        self.chain = chain
        lay = chain.layout
        rows, cols = chain._rows, chain._cols
        self._rows, self._cols = rows, cols
        atol = absolute_tolerances(case, chain)
        algebraic: list[int] = []
        if chain.redistribution:
            for k in (lay.sigma, lay.rho, lay.theta, lay.mu):
                algebraic += list(np.arange(lay.nodes) * lay.per_node + k)
        for k in lay.surface_slots:  # nu, eta of every surface
            algebraic += list(np.arange(lay.nodes) * lay.per_node + k)
        for node, held in zip(chain.end_nodes, chain.held):
            if held:
                algebraic += list(node * lay.per_node + lay.r.start + np.arange(2 * chain.dim))
        options = dict(
            rtol=case.run.rtol,
            atol=atol,
            algebraic_idx=sorted(int(i) for i in algebraic) or None,
            max_num_steps=step_limit(case),
            max_step=case.run.max_step,
            max_nonlin_iters=8,
            jacfn=self._jacobian,
        )
        # scikit-sundae exposes no step count: a step (or a retried one) is a new time at which IDA
        # evaluates the residual, so count those (step attempts, failed ones included)
        self.steps, last_t = 0, [math.nan]
        #: the furthest time IDA has evaluated the residual at, and its value at the previous note
        #: (IDA's trial times go back after a failed step: a difference of two of them is no progress)
        reached = [t, t]

        #: called every PROGRESS_STEPS step attempts with (t reached, mean advance per attempt >= 0):
        #: a long call between two outputs still says how small its steps are (and Ctrl-C is
        #: handled in these callbacks)
        self.on_steps = None

        self.interrupts: _Interrupts | None = None
        self._template = self._flat = None

        def resfn(t, y, yp, res):
            if self.interrupts is not None:
                self.interrupts.check()
            if t != last_t[0]:
                if t > reached[0]:
                    reached[0] = t
                if self.steps % PROGRESS_STEPS == PROGRESS_STEPS - 1 and self.on_steps is not None:
                    self.on_steps(reached[0], (reached[0] - reached[1]) / PROGRESS_STEPS)
                    reached[1] = reached[0]
                last_t[0] = t
                self.steps += 1
            chain.residual(t, y, yp, res)

        kind = case.run.linsolver
        if kind == "auto":
            kind = "band" if band_fits(lay.size) else "sparse"
        self.linsolver = kind
        # where each Jacobian entry (Chain.jacobian_values order) sits in the matrix IDA hands to jacfn
        if kind == "band":
            lband, uband = lay.bandwidth()
            options.update(linsolver="band", lband=lband, uband=uband)
            # scikit-sundae's band template is a dense (n, n) C-ordered array: flat index row * n + col
            positions = rows.astype(np.int64) * lay.size + cols
        else:
            ones = np.ones(rows.size)
            pattern = sp.csc_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=(lay.size,) * 2)
            order = pattern.data.astype(np.int64) - 1  # CSC slot m holds pattern entry order[m]
            positions = np.empty_like(order)
            positions[order] = np.arange(order.size, dtype=np.int64)
            options.update(linsolver="sparse", sparsity=sp.csc_matrix((ones, (rows, cols)), shape=(lay.size,) * 2))
        self._plan = chain.scatter_plan(positions)
        events = self._events(case)
        if events is not None:
            options.update(eventsfn=events, num_events=len(events.names))
            self.event_names = events.names
            self.contact = events.contact
        else:
            self.event_names = []
            self.contact = []
        with warnings.catch_warnings():
            # with 'sparse', scikit-sundae warns that its own sparse FD Jacobian is unused: we give jacfn
            warnings.filterwarnings("ignore", message="Custom sparse Jacobian approximation")
            self.ida = IDA(resfn, **options)

    def _jacobian(self, t, y, yp, res, cj, JJ) -> None:
        if JJ is not self._template:  # scikit-sundae hands the same array every call: view it flat once
            flat = JJ.reshape(-1)
            if not np.shares_memory(flat, JJ):
                raise RuntimeError("the solver's Jacobian template is not contiguous")
            self._template, self._flat = JJ, flat
        self.chain.jacobian_into(t, y, cj, self._flat, self._plan, yp)

    def _events(self, case: Case):
        chain = self.chain
        contact = chain.surfaces.event_nodes() if chain.surfaces is not None else []
        if not chain.redistribution and not contact:
            return None
        lay = chain.layout
        both = all(chain.held) and chain.redistribution
        sa, sb = chain.ends
        first = (1 + both) if chain.redistribution else 0  # the surfaces' root functions follow

        def eventsfn(t, y, yp, ev):
            if chain.redistribution:
                ev[0] = chain.min_stretch(y) - STRETCH_FLOOR
            if both:
                ev[1] = chain.length * (1 - CHORD_MARGIN) - np.linalg.norm(sb.point(t)[0] - sa.point(t)[0])
            if contact:
                chain.surfaces.events(lay, y, ev[first:])

        eventsfn.names = (["stretch_collapse"] if chain.redistribution else []) \
            + (["chord_exceeds_length"] if both else []) + [SURFACE_EVENT] * len(contact)
        #: (node, surface) of the surfaces' root functions, in the order of the flags
        eventsfn.contact = contact
        eventsfn.terminal = [True] * len(eventsfn.names)
        eventsfn.direction = [-1] * len(eventsfn.names)
        return eventsfn


    def start(self, t: float, y: np.ndarray, yp: np.ndarray) -> None:
        """First ``init_step``: where scikit-sundae allocates its Jacobian template (without huge pages)."""
        try:
            with _small_pages():
                self.ida.init_step(t, y, yp)
        except MemoryError as err:
            n = self.chain.layout.size
            raise SolverFailure(
                f"could not allocate scikit-sundae's {self.linsolver} Jacobian template ({n} x {n}, "
                f"{8 * n * n / 2**30:.3g} GiB of address space): set run.linsolver = 'sparse'") from err


def _huge_page_switch():
    """numpy's switch for ``madvise(MADV_HUGEPAGE)`` on large allocations, or None (private numpy API)."""
    for module in ("numpy._core.multiarray", "numpy.core.multiarray"):
        try:
            return getattr(__import__(module, fromlist=["_"]), "_set_madvise_hugepage")
        except (ImportError, AttributeError):
            continue
    return None


_HUGE_PAGE_SWITCH = _huge_page_switch()


@contextmanager
def _small_pages() -> Iterator[None]:
    """Large numpy allocations inside get ordinary 4 KB pages, not transparent huge pages.

    numpy asks the kernel for 2 MB pages on every allocation above 4 MB.
    scikit-sundae's band template is a dense NEQ x NEQ array of which only
    the band is ever written: with huge pages each 2 MB of it that holds a
    band entry becomes resident, i.e. all of it (181 MB at N = 800), with 4
    KB pages ~2 pages per row (26 MB at N = 800, 96 MB at N = 3200).
    """
    switch = _HUGE_PAGE_SWITCH
    if switch is None:
        yield
        return
    previous = switch(False)
    try:
        yield
    finally:
        switch(previous)


def band_fits(neq: int) -> bool:
    """Whether ``linsolver = "auto"`` takes the band solver for ``neq`` unknowns (see :data:`BAND_TEMPLATE_LIMIT`)."""
    limit = BAND_TEMPLATE_LIMIT if _HUGE_PAGE_SWITCH is not None else BAND_RESIDENT_LIMIT
    return 8.0 * neq * neq <= limit


class _Interrupts:
    """SIGINT / SIGTERM during a run, turned into a :class:`KeyboardInterrupt` at a safe point.

    A signal that raised at once could land inside a compiled kernel or in
    scikit-sundae's C loop (IDA steps many times per call in normal mode),
    where it surfaces as a ``SystemError``. The handler only records it;
    :meth:`check`, called from the residual callback and between calls of
    IDA, raises it from plain Python, so the run stops within one residual
    evaluation and its file is closed as interrupted.
    """

    def __init__(self) -> None:
        self.pending: int | None = None

    def _handler(self, signum, frame) -> None:
        self.pending = signum

    def check(self) -> None:
        if self.pending is not None:
            signum, self.pending = self.pending, None
            raise KeyboardInterrupt(f"signal {signum}")

    @contextmanager
    def installed(self) -> Iterator["_Interrupts"]:
        names = ("SIGINT", "SIGTERM")
        try:
            previous = {n: signal.signal(getattr(signal, n), self._handler) for n in names}
        except ValueError:  # not in the main thread: the caller's own handling applies
            yield self
            return
        try:
            yield self
        finally:
            for n, h in previous.items():
                signal.signal(getattr(signal, n), h)
            self.check()  # a signal that came after the last check still stops the run


def _settle_scales(case: Case, mesh: Mesh) -> tuple[float, float, float, float]:
    """Reference speed and acceleration of the settling test, and the two floors of the latter.

    The acceleration test never asks for less than the larger of two floors:

    * round-off: a position is known to ``eps |r|`` (absolute), so a
      segment's strain to ``eps |r| / h`` and its tension to
      ``SE eps |r| / h``; on a node of mass ``lam h`` that is an acceleration
      ``SE eps |r| / (lam h^2)``, ten times that. The returned coefficient
      ``10 eps SE / (lam h^2)`` is multiplied by the state's largest
      coordinate at each check: a line far from the origin is no more
      settled than the same line near it (measured: the stiff benchmark
      line at N = 3200, at rest to 2e-13 m/s, kept a residual of 3.4e-5;
      ``|r|`` = 80 m makes the floor 1.8e-4, the former ``|r|``-free one was
      2.2e-6, and the run never said it had settled);
    * the solver's own tolerance: IDA accepts a Newton iterate once its
      velocity correction is below its velocity tolerance ``atol_v``, so a
      state at rest can carry a residual force per unit mass up to
      ~ ``cj atol_v`` with ``cj ~ 1 / step``, and steps between two settle
      checks reach the output interval (measured: 1.6e-6 on the stiff
      benchmark line at N = 800, where ``atol_v / interval = 2.1e-6``, and
      this floor was what kept N >= 800 from ever settling); ten times
      ``atol_v / interval``. A real unbalanced force of that size is still
      caught: it would move the nodes faster than the speed test allows
      within the dwell.

    Returns
    -------
    v_ref, a_ref, roundoff_per_length, solver_floor
    """
    s = case.string
    stiffness = law_from_case(case).stiffness
    acc = case.gravity.g + stiffness / (s.density * s.length)
    h = float(np.min(mesh.h))
    roundoff = 10 * np.finfo(float).eps * stiffness / (s.density * h * h)
    atol_v = case.run.atol * speed_scale(case)
    interval = min(case.run.output_interval, case.run.max_step or math.inf)
    return math.sqrt(acc * s.length), acc, roundoff, 10 * atol_v / interval


def simulate(
    case: Case,
    path: str | Path | None,
    *,
    overwrite: bool = False,
    progress: bool = False,
    restart: str | Path | None = None,
) -> RunResult:
    """Run a case in time with IDA and stream the output to netCDF.

    Parameters
    ----------
    case : Case
        The validated case (``string.stiffness`` must be finite).
    path : path-like or None
        Output netCDF file (written as a temporary file, moved into place at
        the end whatever the outcome). ``None``: keep the output in memory
        only (``result.dataset()``, the dataset :func:`open_output` would
        read from the file; for notebooks and sweeps of small runs); if the
        run raises, what it computed is saved to a temporary file whose
        path is noted on the exception.
    overwrite : bool
        Allow replacing an existing ``path``.
    progress : bool, default False
        Show a tqdm progress bar on stderr (only if the run lasts more than a
        second). Off unless asked: a library call is quiet (the command line
        asks for it unless ``--quiet``).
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

    Examples
    --------
    >>> case = cat.load_case("cases/sag/default.toml", {"mesh.segments": 10, "run.t_end": 20.0})
    >>> result = cat.simulate(case, "sag.nc", progress=False)
    >>> result.status, result.settled
    ('settled', True)
    >>> ds = result.dataset()
    >>> ds.sizes["s"], ds.x.attrs["units"]
    (11, 'm')
    """
    if path is None:
        return _simulate_in_memory(case, progress=progress, restart=restart)
    return _Run(case, restart).execute(path, overwrite=overwrite, progress=progress)


class SettleTracker:
    """Steady-state detection: the run has settled when, for ``settle_dwell`` in a row,
    every node is slower than ``tol * v_ref`` and the largest net force per unit mass
    on a free node is below ``tol * a_ref`` (or the round-off floor of that test),
    and nothing external changes any more.
    """

    def __init__(self, case: Case, mesh: Mesh) -> None:
        self.tol, self.dwell = case.run.settle_tolerance, case.run.settle_dwell
        self.v_ref, self.a_ref, self.roundoff, self.solver_floor = _settle_scales(case, mesh)
        self.quiet_after = _forcing_quiet_after(case)
        self.start: float | None = None

    def update(self, chain: Chain, t: float, y: np.ndarray) -> bool:
        """Record the state at ``t``; True once the criteria have held for the dwell time."""
        if t < self.quiet_after:
            return False
        B = chain.layout.blocks(y)
        vmax = float(np.max(np.abs(B[:, chain.layout.v])))
        floor = max(self.roundoff * float(np.max(np.abs(B[:, chain.layout.r]))), self.solver_floor)
        quiet = vmax <= self.tol * self.v_ref and chain.static_residual(t, y) <= max(self.tol * self.a_ref, floor)
        if not quiet:
            self.start = None
        elif self.start is None:
            self.start = t
        return self.start is not None and t - self.start >= self.dwell


class _Run:
    """One call of :func:`simulate`: the phases, the stepping loop and the bookkeeping."""

    def __init__(self, case: Case, restart: str | Path | None) -> None:
        from .output import read_last_state

        self.case = case
        self.t0, self.D, self.W = 0.0, 0.0, 0.0
        if restart is not None:
            state = read_last_state(restart, case, what="--restart")
            self.t0 = float(state["time"])
            self.r = np.asarray(state["position"], float)
            self.v = np.asarray(state["velocity"], float)
            self.D, self.W = float(state["dissipated"]), float(state["work"])
            self.notes = [f"restarted from {restart} at t = {self.t0:.12g}"]
        # the release window is a property of the case (0 < release_time < t_end): a restart
        # after a release continues with that end free, it is not a release outside the run
        check_runnable(case)
        self.mesh = Mesh.from_case(case)
        if restart is None:
            self.r, self.v, self.notes = initial_positions(case, self.mesh)
        if self.t0 >= case.run.t_end:
            raise CaseError(f"run.t_end = {case.run.t_end}: must be later than the restart time {self.t0}")
        self.stats = dict(solver_steps=0, solver_residual_calls=0, solver_jacobian_calls=0, solver_phases=0,
                          solver_projections=0, solver_surface_switches=0, solver_wall_time=0.0, solver_last_step=0.0)
        self.settle = SettleTracker(case, self.mesh)
        self.interrupts = _Interrupts()
        self.chains: list[Chain] = []
        self.status, self.message, self.events = "complete", "", []
        #: (method, from, to) of every stretch of the run, in order (the ``method`` attribute of the file)
        self.spans: list[list] = []
        self.t = self.t0
        self.written = -math.inf
        self.next_out = self.t0

    # ------------------------------------------------------------ output
    def _emit(self, chain: Chain, y: np.ndarray) -> None:
        self.writer.append(self.t, chain.diagnostics(self.t, y))
        self.written = self.t
        self.next_out = self.t0 + (round((self.t - self.t0) / self.case.run.output_interval) + 1) \
            * self.case.run.output_interval

    def _record(self) -> None:
        st = self.stats
        st["solver_residual_calls"] = sum(c.n_residual_calls for c in self.chains)
        st["solver_jacobian_calls"] = sum(c.n_jacobian_calls for c in self.chains)
        st["solver_wall_time"] = _time.perf_counter() - self.wall0
        settled = self.status == "settled"
        methods = list(dict.fromkeys(m for m, _, _ in self.spans)) or ["ida"]
        st["solver_method_spans"] = "; ".join(f"{m} {a:.6g}..{self.t if b is None else b:.6g}"
                                              for m, a, b in self.spans)
        self.writer.set_attrs(**st, method="+".join(methods), settled=int(settled), events="; ".join(self.events),
                              settle_time=self.settle.start if settled else float("nan"))

    # ----------------------------------------------------------- running
    def execute(self, path: str | Path | None, *, overwrite: bool, progress: bool) -> RunResult:
        """Run, writing to ``path`` (None: keep the output in memory, :class:`~.output.MemoryRunWriter`)."""
        from .output import MemoryRunWriter, RunWriter

        case = self.case
        self.writer = (MemoryRunWriter(case, self.mesh.s, case.dimension) if path is None
                       else RunWriter(path, case, self.mesh.s, case.dimension, overwrite=overwrite))
        self.wall0 = _time.perf_counter()
        with self.writer, self.interrupts.installed():
            if self.notes:
                self.writer.set_attrs(notes="; ".join(self.notes))
            self.bar = tqdm(total=case.run.t_end, initial=self.t0, disable=not progress, delay=1.0, unit="t",
                            bar_format="{l_bar}{bar}| t={n:.3g}/{total:.3g} [{elapsed}<{remaining}{postfix}]")
            try:
                self._phases()
            except BaseException as err:
                if isinstance(err, EventStop):
                    self.writer.set_status("event", self.message)
                self._record()
                raise
            finally:
                self.bar.close()
            self._record()
            self.writer.set_status(self.status, self.message)
        st = self.status
        return RunResult(None if path is None else Path(self.writer.path), st, self.message, st == "settled",
                         self.settle.start if st == "settled" else None, self.t, self.stats,
                         _loaded=self.writer.dataset() if path is None else None)

    def _phases(self) -> None:
        y = None
        for phase_end in _phase_boundaries(self.case, self.t0, self.case.run.t_end):
            chain = Chain.from_case(self.case, self.mesh, self.t, surfaces=True)
            if y is not None:  # carry the state over; the multipliers are recomputed
                B, lay = chain.layout.blocks(y), chain.layout
                self.r, self.v = B[:, lay.r].copy(), B[:, lay.v].copy()
                self.D, self.W = float(np.sum(B[:, lay.D])), float(np.sum(B[:, lay.W]))
            y, yp = chain.consistent_state(self.t, self.r, self.v, self.D, self.W)
            if self.written == -math.inf:
                self._emit(chain, y)
            self.stats["solver_phases"] += 1
            if self._imex(chain, phase_end):
                from .imex.phase import run_phase

                y, needs_ida = run_phase(self, chain, y, phase_end, switch=self.case.run.method in ("auto", "settle"),
                                         capture=self.case.run.method == "settle")
                if not needs_ida:
                    if self.status == "settled":
                        break
                    continue
                B, lay = chain.layout.blocks(y), chain.layout
                y, yp = chain.consistent_state(self.t, B[:, lay.r], B[:, lay.v], float(np.sum(B[:, lay.D])),
                                               float(np.sum(B[:, lay.W])))
            self.spans.append(["ida", self.t, None])  # closed in _record if the phase raises
            y = self._phase(chain, y, yp, phase_end)
            self.spans[-1][2] = self.t
            if self.status == "settled":
                break
        if self.written < self.t:  # the last state is always on file
            self._emit(chain, y)
        if self.status == "complete":
            self.message = f"reached t_end = {self.case.run.t_end:g}"

    def _imex(self, chain: Chain, phase_end: float) -> bool:
        """Whether this phase starts on the IMEX scheme (``run.method``, :mod:`catenaria.imex`)."""
        if self.case.run.method == "ida":
            return False
        from .imex.forces import unsupported

        return unsupported(chain, self.case.gravity, self.t, phase_end) is None

    def _phase(self, chain: Chain, y: np.ndarray, yp: np.ndarray, phase_end: float) -> np.ndarray:
        """Step one phase to its end (or to an event / settling); returns the last state.

        IDA runs in normal mode from one output time to the next (``tstop`` at
        the output, so no step passes it and the output is exact, not
        interpolated); events stop it through its root finding; IDA's own
        ``max_num_steps`` per call is a checkpoint of the step limit's rule
        (:func:`step_limit`: the run fails only if stuck); settling is
        checked at the outputs.
        """
        run, st = self.case.run, self.stats
        solver = _Solver(chain, self.case, self.t)
        collapsed = [0]  # progress notes in a row whose mean advance per attempt was below the collapse rule

        def on_steps(t: float, mean: float) -> None:
            collapsed[0] = collapsed[0] + 1 if mean < COLLAPSED_STEP * run.output_interval else 0
            self.bar.set_postfix_str(_progress_note(self.case, chain, mean, collapsed[0] >= COLLAPSED_NOTES))

        solver.on_steps = on_steps
        solver.interrupts = self.interrupts
        self.chains.append(chain)
        solver.start(self.t, y, yp)
        window_start = self.t  # time at the start of the current window of max_num_steps attempts
        while self.t < phase_end * (1 - 1e-14) - 1e-300:
            target = min(self.next_out, phase_end)
            before = solver.steps
            with redirect_stdout(io.StringIO()) as sundials:  # scikit-sundae prints SUNDIALS errors to stdout
                res = solver.ida.step(target, method="normal", tstop=target)
            self.interrupts.check()  # a signal during the call: stop here, not with a solver failure
            steps = solver.steps - before
            st["solver_steps"] += steps
            span = float(res.t - self.t)
            if steps:
                st["solver_last_step"] = span / steps  # mean of this call (IDA's own h is not exposed)
            if not res.success:
                said = " ".join(sundials.getvalue().split())
                if res.status == -1:  # IDA_TOO_MUCH_WORK: a window of max_num_steps attempts ended
                    advance = float(res.t) - window_start
                    remaining = run.t_end - float(res.t)
                    if advance > 0 and remaining <= STUCK_WINDOWS * advance:  # moving on: a checkpoint only
                        self.bar.update(span)
                        self.t, y, window_start = float(res.t), res.y, float(res.t)
                        continue
                    pace = (f"it advanced {advance:.3g} in the last {step_limit(self.case)} step attempts "
                            f"(run.max_num_steps), so the remaining {remaining:.6g} would take more than "
                            f"{STUCK_WINDOWS} x run.max_num_steps steps")
                    raise SolverFailure(
                        f"IDA could not reach the next output time {target:.6g}, it is stuck: {pace} (at t = {res.t:.6g}, last "
                        f"step {st['solver_last_step']:.3g} (mean of the window); steps {st['solver_steps']}; "
                        f"{step_note(self.case, chain, st['solver_last_step'])}); "
                        "the output holds the run up to the last completed output time"
                    )
                raise SolverFailure(
                    f"IDA failed at t = {res.t:.6g} (status {res.status}: {res.message}{'; ' + said if said else ''}); "
                    f"steps {st['solver_steps']}, last step {st['solver_last_step']:.3g}; "
                    "the output holds the run up to the last completed output time"
                )
            self.bar.update(span)
            self.t, y, window_start = float(res.t), res.y, float(res.t)
            switched = False
            if res.status == 2:  # IDA_ROOT_RETURN
                # i_events: one row of IDAGetRootInfo flags per occurrence; the last row is this one
                flags = np.atleast_2d(res.i_events)[-1]
                hit = [name for name, f in zip(solver.event_names, flags) if f != 0]
                if hit and all(name == SURFACE_EVENT for name in hit):
                    y, yp = self._switch_contacts(chain, solver, flags, y)
                    switched = True
            if res.status == 2 and not switched:
                self.status = "event"
                self.message = _event_message(self.case, chain, self.t, y, hit)
                self.events.append(self.message)
                self._emit(chain, y)
                raise EventStop(self.message)
            if self.t >= self.next_out - 1e-12 * max(1.0, abs(self.next_out)):
                if chain.surfaces is not None and chain.surface_defect(y) > SURFACE_TOLERANCE * chain.mesh.length:
                    # IDA holds g = 0 to its Newton tolerance: back onto the surfaces (and the length)
                    y, yp = chain.project(self.t, y)
                    solver.ida.init_step(self.t, y, yp)
                    st["solver_projections"] += 1
                elif chain.redistribution and abs(chain.length_defect(y)) > LENGTH_TOLERANCE * chain.length:
                    # IDA holds sum L = l only to its Newton tolerance (~1e-9 l);
                    # put the output state back on the constraint and restart there
                    y, yp = chain.project(self.t, y)
                    solver.ida.init_step(self.t, y, yp)
                    st["solver_projections"] += 1
                self._emit(chain, y)
                self.bar.set_postfix_str(f"steps={st['solver_steps']}", refresh=False)
            if run.stop_when_settled and self.settle.update(chain, self.t, y):
                self.status = "settled"
                self.message = f"settled at t = {self.settle.start:.6g} (criteria held for {self.settle.dwell:g})"
                break
        return y

    def _switch_contacts(self, chain: Chain, solver: "_Solver", flags, y: np.ndarray):
        """A node reached a unilateral surface or would pull on it: switch its rows and restart IDA there.

        A node that reaches the surface joins (its normal velocity is removed:
        an inelastic contact, the kinetic energy booked as dissipated); a held
        node whose reaction falls through zero leaves. The consistent start
        then lets any node that would now pull leave too.
        """
        rows = chain.surfaces
        offset = len(solver.event_names) - len(solver.contact)
        left = np.zeros_like(rows.active)
        for (node, k), f in zip(solver.contact, flags[offset:]):
            if f != 0:
                left[node, k] = rows.active[node, k]
                rows.active[node, k] = not rows.active[node, k]
        B, lay = chain.layout.blocks(y), chain.layout
        # join=True: a node that reached the surface at the same instant as the one that fired joins too
        y, yp = chain.consistent_state(self.t, B[:, lay.r], B[:, lay.v], float(np.sum(B[:, lay.D])),
                                       float(np.sum(B[:, lay.W])), join=True, keep_off=left)
        solver.ida.init_step(self.t, y, yp)
        self.stats["solver_surface_switches"] = self.stats.get("solver_surface_switches", 0) + 1
        return y, yp


def _simulate_in_memory(case: Case, *, progress: bool, restart: str | Path | None) -> RunResult:
    """``simulate(case, None)``: the output kept in memory; a run that raises saves it to a temporary file."""
    import tempfile

    run = _Run(case, restart)
    try:
        return run.execute(None, overwrite=False, progress=progress)
    except BaseException as err:
        if getattr(run, "writer", None) is not None and hasattr(err, "add_note"):
            path = Path(tempfile.mkdtemp(prefix="catenaria-")) / "run.nc"
            try:
                run.writer.save(path)
            except Exception as save_err:  # noqa: BLE001 - never hide the run's own error behind this one
                err.add_note(f"saving the output up to the stop to {path} failed ({save_err})")
            else:
                err.add_note(f"the output up to the stop is in {path}")
        raise


def _event_message(case: Case, chain: Chain, t: float, y: np.ndarray, names: list[str]) -> str:
    lay = chain.layout
    r = lay.blocks(y)[:, lay.r]
    L = np.linalg.norm(np.diff(r, axis=0), axis=1)
    if "stretch_collapse" in names:
        j = int(np.argmin(L / chain.h))
        s_mid = 0.5 * (chain.s[j] + chain.s[j + 1])
        try:
            from .statics import threshold

            thr = f"{threshold(case):.6g}"
        except Exception as err:  # the threshold is advice; never hide the event for it
            thr = f"unavailable ({err})"
        message = (
            f"stretch fell to {L[j] / chain.h[j]:.3g} at s = {s_mid:.6g}, t = {t:.6g}: the wire's masses "
            f"collapse (string.stiffness = {chain.stiffness:g}; static existence threshold SE = {thr})"
        )
        if all(chain.held):
            sa, sb = chain.ends
            chord = float(np.linalg.norm(sb.point(t)[0] - sa.point(t)[0]))
            if chord > 0.98 * chain.length:
                message += (f"; the supports have pulled the chord to {chord:.6g}, close to "
                            f"string.length = {chain.length:g}")
        return message
    sa, sb = chain.ends
    chord = float(np.linalg.norm(sb.point(t)[0] - sa.point(t)[0]))
    return (
        f"t = {t:.6g}: the supports pull the chord to {chord:.6g}, within {CHORD_MARGIN:g} (relative) of "
        f"string.length = {chain.length:g}; the inextensible wire cannot follow (run stopped)"
    )


def _progress_note(case: Case, chain: Chain, mean: float, collapsed: bool) -> str:
    """The progress bar's note: the mean advance per step attempt (never negative), "collapsed" by the rule.

    "collapsed" only once the mean advance has stayed below
    ``COLLAPSED_STEP x run.output_interval`` for :data:`COLLAPSED_NOTES`
    notes in a row; IDA's own step sizes (trial values, negative after a
    failed step) are never shown.
    """
    if not collapsed:
        return f"mean step {mean:.2g}"
    wave = float(np.min(chain.h)) * math.sqrt(case.string.density / chain.stiffness)
    return f"mean step {mean:.2g}: collapsed (axial wave time {wave:.2g})"
