"""Polygon shapes through given node fractions: straight segments and parabolas of a given length.

Shared by the initial shapes (:mod:`catenaria.initial`) and the start of
the discrete static solve (:mod:`.static_solve`).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ..errors import CaseError


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|``, scaled by its largest component first: the squared norm of a tiny vector
    (``[1e-300, 0, 0]``) underflows to 0 and of a huge one overflows, the direction does not."""
    w = v / np.max(np.abs(v))
    return w / np.linalg.norm(w)


def _down(dim: int) -> np.ndarray:
    g = np.zeros(dim)
    g[-1] = -1.0
    return g


def polyline_length(r: np.ndarray) -> float:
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
    return unit(perp)


def parabola(a: np.ndarray, b: np.ndarray, length: float, fractions: np.ndarray) -> np.ndarray:
    """Nodes of a parabola from ``a`` to ``b`` with polygon length ``length``.

    ``fractions`` are the nodes' ``s / l``. The nodes sit at those fractions of
    the arc length along the parabola (on a uniform mesh every
    segment has the same length), and the sag is solved so that the
    polygon, not the smooth curve, has the requested length. Between
    coincident points the parabola degenerates: a hanging circle is returned.
    """
    chord = np.linalg.norm(b - a)
    if chord >= length:
        raise CaseError(
            f"initial.shape = 'parabola': the chord {chord:.6g} is not shorter than the string "
            f"length {length:.6g}; use shape = 'straight'"
        )
    perp = _sag_direction(a, b)
    if chord <= 1e-12 * length:
        # coincident supports: the parabola folds back on itself, and with an odd number of segments
        # the two nodes either side of the fold coincide (a zero-length segment, no direction); hang a
        # loop instead, a circle through the support whose polygon has the length
        side = np.zeros(a.size)
        side[0] = 1.0
        theta = 2 * np.pi * np.asarray(fractions)
        loop = np.outer(np.sin(theta), side) + np.outer(1 - np.cos(theta), perp)
        r = a + loop * (length / polyline_length(loop))
        r[0], r[-1] = a, b
        return r
    if length - chord <= 1e-12 * length:
        # the chord is the length to round-off: the parabola's sag is below what floating point resolves
        # on the polyline (its length equation has no sign change to bracket), and the straight line is it
        return straight(a, b, fractions)
    n_dense = max(64 * len(fractions), 4096)
    xi = np.linspace(0.0, 1.0, n_dense)

    def nodes_for(sag: float) -> np.ndarray:
        curve = a + np.outer(xi, b - a) + np.outer(4 * sag * xi * (1 - xi), perp)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
        target = arc[-1] * np.asarray(fractions)
        return np.column_stack([np.interp(target, arc, curve[:, k]) for k in range(a.size)])

    hi = max(length, 1e-3)
    sag = brentq(lambda q: polyline_length(nodes_for(q)) - length, 0.0, hi, xtol=1e-15 * hi, rtol=1e-15)
    r = nodes_for(sag)
    r[0], r[-1] = a, b
    return r


def straight(start: np.ndarray, end: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Nodes at ``fractions`` (``s / l``) of the segment from ``start`` to ``end``."""
    return start + np.outer(fractions, end - start)
