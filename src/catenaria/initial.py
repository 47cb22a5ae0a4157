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
from .errors import CaseError
from .discretisation.mesh import mesh_nodes
from .supports import Support


def _unit(v: np.ndarray, field: str = "vector") -> np.ndarray:
    """``v / |v|``, scaled by its largest component first so that tiny or huge vectors
    (``[1e-300, 0, 0]``, whose squared norm underflows) still give their direction."""
    big = float(np.max(np.abs(v))) if v.size else 0.0
    if not (big > 0 and math.isfinite(big)):
        raise CaseError(f"{field} = {list(map(float, v))}: must be a nonzero, finite vector (it is normalised)")
    w = v / big
    return w / np.linalg.norm(w)


def _down(dim: int) -> np.ndarray:
    g = np.zeros(dim)
    g[-1] = -1.0
    return g


def _polyline_length(r: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))


def _sag_direction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to the chord, in the vertical plane, pointing down."""
    down = _down(a.size)
    chord = b - a
    n = np.linalg.norm(chord)
    if n == 0:
        return down
    c = chord / n
    perp = down - (down @ c) * c
    if np.linalg.norm(perp) < 1e-12:  # vertical chord: sag sideways along x
        perp = np.zeros(a.size)
        perp[0] = 1.0
    return _unit(perp)


def parabola(a: np.ndarray, b: np.ndarray, length: float, fractions: np.ndarray) -> np.ndarray:
    """Nodes of a parabola from ``a`` to ``b`` with polygon length ``length``.

    ``fractions`` are the nodes' ``s / l``. The nodes sit at those fractions of
    the arc length along the parabola (on a uniform mesh every
    segment has the same length), and the sag is solved so that the
    polygon, not the smooth curve, has the requested length.
    """
    chord = np.linalg.norm(b - a)
    if chord >= length:
        raise CaseError(
            f"initial.shape = 'parabola': the chord {chord:.6g} is not shorter than the string "
            f"length {length:.6g}; use shape = 'straight'"
        )
    n_dense = max(64 * len(fractions), 4096)
    xi = np.linspace(0.0, 1.0, n_dense)
    perp = _sag_direction(a, b)

    def nodes_for(sag: float) -> np.ndarray:
        curve = a + np.outer(xi, b - a) + np.outer(4 * sag * xi * (1 - xi), perp)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
        target = arc[-1] * np.asarray(fractions)
        return np.column_stack([np.interp(target, arc, curve[:, k]) for k in range(a.size)])

    hi = max(length, 1e-3)
    sag = brentq(lambda q: _polyline_length(nodes_for(q)) - length, 0.0, hi, xtol=1e-15, rtol=1e-15)
    r = nodes_for(sag)
    r[0], r[-1] = a, b
    return r


def straight(start: np.ndarray, end: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Nodes at ``fractions`` (``s / l``) of the segment from ``start`` to ``end``."""
    return start + np.outer(fractions, end - start)


def _rescale_free(r: np.ndarray, length: float) -> np.ndarray:
    """Scale a shape about its first node so that its polygon length is ``length``."""
    return r[0] + (r - r[0]) * (length / _polyline_length(r))


def _rescale_between(r: np.ndarray, length: float, fractions: np.ndarray) -> np.ndarray:
    """Scale the deviation from the chord so that the polygon length is ``length``."""
    chord_pts = straight(r[0], r[-1], fractions)
    dev = r - chord_pts
    f = lambda k: _polyline_length(chord_pts + k * dev) - length  # noqa: E731
    hi = 1.0
    while f(hi) < 0:
        hi *= 2.0
        if hi > 1e6:
            raise CaseError("initial shape: cannot be rescaled to the wire length string.length")
    return chord_pts + brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-15) * dev


def initial_positions(case: Case, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Initial node positions and velocities for a run, and notes on what was done.

    Returns
    -------
    r, v : ndarray, shape (N+1, dim)
    notes : list of str
        Human-readable remarks (e.g. a rescaling), stored in the output.
    """
    N, l, dim = case.mesh.segments, case.string.length, case.dimension
    nodes = N + 1
    fractions = mesh_nodes(case) / l
    redis = case.string.model == "redistribution"
    sa, sb = Support.from_spec(case.ends.a), Support.from_spec(case.ends.b)
    both = sa.kind == "fixed" and sb.kind == "fixed"
    notes: list[str] = []
    shape = case.initial.shape
    v = np.zeros((nodes, dim))
    if shape == "file":
        from .output import read_last_state

        state = read_last_state(case.initial.file)
        r = np.asarray(state["position"], float)
        if r.shape != (nodes, dim):
            raise CaseError(
                f"initial.file = {case.initial.file!r}: its last state has {r.shape[0]} nodes in "
                f"{r.shape[1]} dimensions, this case needs {nodes} nodes in {dim} (mesh.segments = {N}); rejected"
            )
        v = np.asarray(state["velocity"], float)
        if redis:
            err = _polyline_length(r) - l
            if abs(err) > 1e-9 * l:
                raise CaseError(
                    f"initial.file = {case.initial.file!r}: its length {_polyline_length(r):.12g} differs from "
                    f"string.length = {l:.12g} by {err:.3g}; rejected (a restart must keep the wire length)"
                )
        return r, v, notes
    if shape == "static":
        from .discretisation.static_solve import discrete_static

        if redis:
            _check_static_exists(case)

        r = discrete_static(case).position.copy()
        notes.append("initial shape: discrete static equilibrium")
        return _perturbed(case, r, both, sa.kind == "fixed", notes), v, notes
    a = sa.point(t0)[0] if sa.kind == "fixed" else None
    b = sb.point(t0)[0] if sb.kind == "fixed" else None
    if shape == "parabola":
        if not both:
            raise CaseError(
                "initial.shape = 'parabola' needs both ends fixed; with a free or forced end use "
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
            d = _unit(np.asarray(direction, float), "initial.direction") if direction is not None else np.eye(dim)[0]
            if a is not None:
                r = straight(a, a + l * d, fractions)
            else:
                r = straight(b - l * d, b, fractions)
    return _perturbed(case, r, both, sa.kind == "fixed", notes), v, notes


def _check_static_exists(case: Case) -> None:
    """A redistribution wire below its existence threshold has no static state to start from.

    The discrete Newton would otherwise start from a fallback guess and
    wander into coincident nodes; the closed-form statics decide existence.
    """
    from .errors import NoEquilibrium
    from .statics import solve_static, threshold

    advice = "start from shape = 'parabola' or 'straight' instead"
    thr = float(threshold(case))
    if case.string.stiffness < thr:
        raise NoEquilibrium(
            f"initial.shape = 'static': string.stiffness = {case.string.stiffness:.6g} is below the static "
            f"existence threshold SE = {thr:.6g} of this redistribution wire; {advice}", thr)
    try:
        solve_static(case)
    except NoEquilibrium as err:
        raise NoEquilibrium(f"initial.shape = 'static': {err}; {advice}", err.threshold) from None


def _perturbed(case: Case, r: np.ndarray, both: bool, a_fixed: bool, notes: list[str]) -> np.ndarray:
    """Add the case's perturbation; rescale to the wire length for the redistribution model."""
    pert = case.initial.perturbation
    l = case.string.length
    fractions = mesh_nodes(case) / l
    redis = case.string.model == "redistribution"
    if pert is not None:
        s = fractions
        r = r + np.outer(np.sin(pert.mode * math.pi * s), np.asarray(pert.amplitude, float))
        if redis:
            before = _polyline_length(r)
            r = _rescale_between(r, l, fractions) if both else (
                _rescale_free(r, l) if a_fixed else _rescale_free(r[::-1], l)[::-1]
            )
            notes.append(
                f"initial shape rescaled: the perturbed shape had length {before:.12g}, "
                f"rescaled to string.length = {l:.12g}"
            )
    return r
