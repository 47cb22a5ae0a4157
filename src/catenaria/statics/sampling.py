"""Where a case is sampled: the node coordinates ``s`` of its mesh.

``mesh.spacing = "uniform"``: ``N`` equal segments.

``mesh.spacing = "tension"`` equidistributes ``(T_max / T)^(1/2)``: the
same number of nodes per local transverse wavelength (refined towards a
free end, where the tension vanishes; for modal analysis of hanging
strings: the hanging chain's fifth mode is 2.4e-4 off at N = 200 instead
of 2.0e-3).

``mesh.spacing = "curvature"`` places the nodes by equidistributing the
density ``rho(s) = (1 + (l |dtheta/ds|)^2)^(1/3)`` of the static shape the
run settles in (``theta`` the tangent angle of the closed form, sampled
finely): node spacing shrinks like ``kappa^(-2/3)`` in tight bends, so a
bend of radius 0.01 l (the paper's end force Fx = 0.01) gets tens of
segments instead of two. The map from a uniform parameter is smooth, so the
chain stays second order in ``1/N``.

This lives with the statics (it is a property of the static shape); the
:class:`~catenaria.discretisation.mesh.Mesh` of a run is built from it once.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..case import Case
from ..errors import CaseError, CatenariaError
from .solution import StaticSolution

#: samples of the static shape used to build a curvature mesh
SAMPLES = 4000


def node_coordinates(case: Case, solve_static: Callable[..., StaticSolution]) -> np.ndarray:
    """Unstretched arc length of the ``N + 1`` nodes of the case's mesh.

    ``solve_static(case, s)`` gives the static shape a curvature mesh is
    refined on (passed in: the solver samples on these nodes itself).
    """
    N, l = case.mesh.segments, case.string.length
    if case.mesh.spacing == "uniform":
        return np.linspace(0.0, l, N + 1)
    return _refined_nodes(case.at_time(case.run.t_end), solve_static)


def _refined_nodes(case: Case, solve_static: Callable[..., StaticSolution]) -> np.ndarray:
    """Nodes that equidistribute a density of the case's static shape (``mesh.spacing``)."""
    N, l, spacing = case.mesh.segments, case.string.length, case.mesh.spacing
    fine = case.updated({"mesh.spacing": "uniform", "mesh.segments": SAMPLES})
    try:
        shape = solve_static(fine, np.linspace(0.0, l, SAMPLES + 1))
    except CatenariaError as err:
        raise CaseError(
            f"mesh.spacing = {spacing!r} refines the mesh on the static shape of the case, which "
            f"failed ({err}); use mesh.spacing = 'uniform'"
        ) from None
    rho = _curvature_density(shape, l) if spacing == "curvature" else _tension_density(shape)
    cum = np.concatenate([[0.0], np.cumsum(rho * np.diff(shape.s))])
    s = np.interp(np.linspace(0.0, cum[-1], N + 1), cum, shape.s)
    s[0], s[-1] = 0.0, l
    return s


def _curvature_density(shape: StaticSolution, l: float) -> np.ndarray:
    """``(1 + (l kappa)^2)^(1/3)`` per fine segment: node spacing ~ kappa^(-2/3) in tight bends."""
    d = np.diff(shape.position, axis=0)
    t = d / np.linalg.norm(d, axis=1)[:, None]
    # turning angle between consecutive fine segments, per unit s
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", t[1:], t[:-1]), -1.0, 1.0)) / (l / SAMPLES)
    kappa = np.concatenate([[turn[0]], 0.5 * (turn[1:] + turn[:-1]), [turn[-1]]])
    return (1.0 + (l * kappa) ** 2) ** (1.0 / 3.0)


def _tension_density(shape: StaticSolution) -> np.ndarray:
    """``(T_max / T)^(1/2)`` per fine segment: a fixed number of nodes per local transverse wavelength.

    The transverse wave speed is ``sqrt(T / lam)``, so at a given frequency
    the wavelength shrinks like ``sqrt(T)`` where the tension falls (towards
    a free end, where it vanishes). For the hanging chain the density is
    ``(l - s)^(-1/2)``, integrable, and the map from a uniform parameter is
    the polynomial ``s = l (1 - (1 - xi)^2)``: the chain stays second order.
    """
    T = np.abs(np.asarray(shape.segment_tension, float))
    top = float(np.max(T))
    return np.sqrt(top / np.maximum(T, 1e-12 * top))
