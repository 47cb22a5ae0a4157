"""Initial shapes of a run: straight, parabola of the right length, static, from a file.

Every shape is built on the run's mesh (``N + 1`` nodes at rest) and, for
the redistribution model, with a discrete length ``sum L_j`` equal to ``l``
to round-off: a shape that cannot satisfy it is rejected (straight between
supports closer than ``l``), one that can is rescaled and the rescaling is
reported in the run's notes.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .case import Case
from .discretisation.mesh import Mesh
from .discretisation.shapes import parabola, polyline_length, straight, unit
from .discretisation.static_solve import discrete_static
from .errors import CaseError
from .physics.ends import ends_from_case
from .physics.models import model_of


def _rescale_free(r: np.ndarray, length: float) -> np.ndarray:
    """Scale a shape about its first node so that its polygon length is ``length``."""
    return r[0] + (r - r[0]) * (length / polyline_length(r))


def _rescale_between(r: np.ndarray, length: float, fractions: np.ndarray) -> np.ndarray:
    """Scale the deviation from the chord so that the polygon length is ``length``."""
    chord_pts = straight(r[0], r[-1], fractions)
    dev = r - chord_pts
    f = lambda k: polyline_length(chord_pts + k * dev) - length  # noqa: E731
    excess = f(0.0)
    if excess > 1e-9 * length:
        raise CaseError(f"initial shape: the ends are {length + excess:.6g} apart, farther than the wire's "
                        f"string.length = {length:.6g}")
    if excess >= 0.0:  # the ends as far apart as the wire is long (to round-off): only the straight chord has
        return chord_pts  # that length, whatever the perturbation
    hi = 1.0
    while f(hi) < 0:
        hi *= 2.0
        if hi > 1e6:
            raise CaseError("initial shape: cannot be rescaled to the wire length string.length")
    return chord_pts + brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-15) * dev


def initial_positions(case: Case, mesh: Mesh, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Initial node positions and velocities for a run, and notes on what was done.

    Parameters
    ----------
    case : Case
    mesh : Mesh
        The run's mesh (the shape is built on its nodes).
    t0 : float
        Start time (where moving supports are).

    Returns
    -------
    r, v : ndarray, shape (N+1, dim)
    notes : list of str
        Human-readable remarks (e.g. a rescaling), stored in the output.
    """
    N, l, dim = case.mesh.segments, case.string.length, case.dimension
    nodes = N + 1
    fractions = mesh.fractions
    redis = model_of(case).holds_length
    sa, sb = ends_from_case(case)
    # a spring end starts at its anchor (spring unstretched), like a support
    both = sa.anchored and sb.anchored
    notes: list[str] = []
    shape = case.initial.shape
    v = np.zeros((nodes, dim))
    if shape == "file":
        from .output import read_last_state

        state = read_last_state(case.initial.file, case, what="initial.file")
        r = np.asarray(state["position"], float)
        v = np.asarray(state["velocity"], float)
        return r, v, notes
    if shape == "static":
        if redis:
            _check_static_exists(case)
        r = discrete_static(case, mesh=mesh).position.copy()
        notes.append("initial shape: discrete static equilibrium")
        displaced = False
        if case.initial.mode is not None or case.initial.velocity_mode is not None:
            r, v = _along_modes(case, r, v, notes)
            displaced = case.initial.mode is not None
        return _perturbed(case, mesh, r, both, sa.anchored, notes, displaced), v, notes
    a = sa.point(t0)[0] if sa.anchored else None
    b = sb.point(t0)[0] if sb.anchored else None
    if shape == "parabola":
        if not both:
            raise CaseError(
                "initial.shape = 'parabola' needs both ends fixed (or on spring anchors); with a free or forced end use "
                "shape = 'straight' (with initial.direction) or 'static'"
            )
        r = parabola(a, b, l, fractions)
    else:  # straight
        if both:
            chord = float(np.linalg.norm(b - a))
            if redis and abs(chord - l) > 1e-12 * l:
                raise CaseError(
                    f"initial.shape = 'straight': the chord between the supports is {chord:.6g}, but the "
                    f"redistribution wire has length string.length = {l:.6g}; a straight wire cannot be "
                    "built (rejected): use shape = 'parabola' or 'static'"
                )
            r = straight(a, b, fractions)
        else:
            direction = case.initial.direction
            d = _direction(direction) if direction is not None else np.eye(dim)[0]
            if a is not None:
                r = straight(a, a + l * d, fractions)
            else:
                r = straight(b - l * d, b, fractions)
    r = _perturbed(case, mesh, r, both, sa.anchored, notes)
    _check_segments(case, r)
    return r, v, notes


def _check_segments(case: Case, r: np.ndarray) -> None:
    """A start with a segment of (near) zero length has no direction there: the chain cannot start from it."""
    lengths = np.linalg.norm(np.diff(r, axis=0), axis=1)
    floor = 1e-12 * case.string.length / case.mesh.segments
    if not np.all(lengths > floor):
        j = int(np.argmin(np.where(np.isfinite(lengths), lengths, -1.0)))
        raise CaseError(
            f"initial.shape = {case.initial.shape!r}: segment {j} of the start has length {lengths[j]:.3g} "
            "(its nodes coincide, e.g. a straight shape between supports at the same point); give another "
            "initial.shape or move the supports apart")


def _direction(direction: list[float]) -> np.ndarray:
    """``initial.direction`` normalised; a zero or non-finite vector names the field."""
    d = np.asarray(direction, float)
    big = float(np.max(np.abs(d)))
    if not (big > 0 and math.isfinite(big)):
        raise CaseError(f"initial.direction = {direction}: must be a nonzero, finite vector (it is normalised)")
    return unit(d)


def _check_static_exists(case: Case) -> None:
    """A redistribution wire below its existence threshold has no static state to start from.

    The discrete Newton would otherwise start from a degenerate closed-form
    "solution" (coincident nodes) and end in a NaN Jacobian; the threshold
    decides existence up front.
    """
    from .errors import NoClosedForm, NoEquilibrium
    from .statics import solve_static, threshold

    advice = "start from shape = 'parabola' or 'straight' instead"
    try:
        thr = float(threshold(case))
    except NoClosedForm:  # no closed form, no threshold: the discrete Newton solve decides existence
        return
    if case.string.stiffness < thr:
        raise NoEquilibrium(
            f"initial.shape = 'static': string.stiffness = {case.string.stiffness:.6g} is below the static "
            f"existence threshold SE = {thr:.6g} of this redistribution wire; {advice}", thr)
    try:
        solve_static(case)
    except NoClosedForm:  # a field or a seabed: the discrete solve decides
        return
    except NoEquilibrium as err:
        raise NoEquilibrium(f"initial.shape = 'static': {err}; {advice}", err.threshold) from None


def _along_modes(case: Case, r: np.ndarray, v: np.ndarray, notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """``initial.mode`` / ``initial.velocity_mode``: the static shape displaced / set moving along natural modes."""
    from .modal import degrees_of_freedom, mode_shape, modes

    if case.gravity.ramp_time > 0:
        raise CaseError(
            "initial.mode / initial.velocity_mode: the modes belong to the static state under full gravity, "
            f"but gravity.ramp_time = {case.gravity.ramp_time:g}; set gravity.ramp_time = 0"
        )
    starts = {k: getattr(case.initial, k) for k in ("mode", "velocity_mode") if getattr(case.initial, k) is not None}
    limit = degrees_of_freedom(case)
    for key, spec in starts.items():
        if spec.number > limit:
            raise CaseError(f"initial.{key}.number = {spec.number}: this chain has {limit} modes "
                            f"(mesh.segments = {case.mesh.segments}); allowed 1..{limit}")
    ds = modes(case, count=max(spec.number for spec in starts.values()))
    for key, spec in starts.items():
        shape = mode_shape(ds, spec.number)  # largest node displacement 1
        f = float(ds.frequency.sel(mode=spec.number))
        if key == "mode":
            r = r + spec.amplitude * shape
            notes.append(f"initial shape: static + {spec.amplitude:g} m along mode {spec.number} ({f:.6g} Hz)")
        else:
            v = v + spec.amplitude * shape
            notes.append(f"initial velocity: {spec.amplitude:g} m/s along mode {spec.number} ({f:.6g} Hz)")
    return r, v


def _perturbed(case: Case, mesh: Mesh, r: np.ndarray, both: bool, a_fixed: bool, notes: list[str],
               displaced: bool = False) -> np.ndarray:
    """Add the case's perturbation; rescale to the wire length for the redistribution model.

    ``displaced``: ``r`` already carries a displacement (a mode start) whose
    second-order length change the redistribution model must undo too.
    """
    pert = case.initial.perturbation
    l = case.string.length
    fractions = mesh.fractions
    redis = model_of(case).holds_length
    if pert is not None or displaced:
        s = fractions
        if pert is not None:
            r = r + np.outer(np.sin(pert.mode * math.pi * s), np.asarray(pert.amplitude, float))
        if redis:
            before = polyline_length(r)
            r = _rescale_between(r, l, fractions) if both else (
                _rescale_free(r, l) if a_fixed else _rescale_free(r[::-1], l)[::-1]
            )
            notes.append(
                f"initial shape rescaled: the perturbed shape had length {before:.12g}, "
                f"rescaled to string.length = {l:.12g}"
            )
    return r
