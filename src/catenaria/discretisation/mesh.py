"""The mesh in the unstretched arc length ``s``: nodes, rest lengths and node masses.

A :class:`Mesh` is built once per run (:meth:`Mesh.from_case`) and handed
to the chain, the statics sampling, the initial shapes and the writer;
analysis rebuilds it from the ``s`` coordinate of a file
(:meth:`Mesh.from_nodes`), so a run and its static limit always share
their nodes.

The node placement (uniform, or refined where the static shape bends) is
:func:`catenaria.statics.sampling.node_coordinates`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..case import Case
from ..errors import CaseError
from ..physics.masses import mass_positions
from ..statics import solve_static
from ..statics.sampling import node_coordinates


@dataclass(frozen=True, eq=False)
class Mesh:
    """Nodes of the discrete chain and the masses they carry.

    Parameters
    ----------
    s : ndarray, shape (N+1,)
        Unstretched arc length of the nodes, from 0 to ``l``, increasing.
    density : float
        Line density ``lam`` (mass per unstretched length).
    """

    s: np.ndarray
    density: float

    def __post_init__(self) -> None:
        s = np.array(self.s, dtype=float)
        if s.ndim != 1 or s.size < 3 or s[0] != 0.0 or np.any(np.diff(s) <= 0.0):
            raise CaseError("mesh: the nodes must start at s = 0 and increase strictly (at least 2 segments)")
        s.setflags(write=False)
        object.__setattr__(self, "s", s)

    @classmethod
    def from_case(cls, case: Case) -> "Mesh":
        """The mesh of a case: uniform, or refined on its static shape (``mesh.spacing``); a node at every point mass."""
        return cls(nodes_at(node_coordinates(case, solve_static), mass_positions(case)), case.string.density)

    @classmethod
    def from_nodes(cls, s: np.ndarray, density: float) -> "Mesh":
        """The mesh of given node coordinates (e.g. the ``s`` coordinate of an output file)."""
        return cls(np.asarray(s, float), density)

    @property
    def segments(self) -> int:
        return self.s.size - 1

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @cached_property
    def h(self) -> np.ndarray:
        """Rest lengths of the segments."""
        return np.diff(self.s)

    @cached_property
    def mass(self) -> np.ndarray:
        """Node masses ``lam (h_{i-1} + h_i) / 2`` (half a segment at the ends)."""
        m = np.zeros(self.s.size)
        m[:-1] += 0.5 * self.density * self.h
        m[1:] += 0.5 * self.density * self.h
        return m

    @property
    def fractions(self) -> np.ndarray:
        """``s / l`` of the nodes."""
        return self.s / self.length


def nodes_at(s: np.ndarray, targets: list[float]) -> np.ndarray:
    """``s`` with its nearest node moved onto every target (a point mass): same count, still increasing.

    The nearest node lies within half a spacing of its target, so moving it
    keeps the order; two targets claiming one node are an error (refine the mesh).
    """
    s = np.array(s, dtype=float)
    claimed: dict[int, float] = {}
    last = s.size - 1
    for target in targets:
        k = int(np.argmin(np.abs(s - target)))
        if k in (0, last) and target != s[k]:
            # the end nodes stay at s = 0 and l: a mass near an end goes to the nearest interior node
            k = 1 if k == 0 else last - 1
        if k in claimed and claimed[k] != target:
            raise CaseError(
                f"masses: s = {claimed[k]:g} and s = {target:g} are closer than the mesh spacing; "
                "raise mesh.segments so that each mass has a node of its own")
        claimed[k] = target
        s[k] = target
    return s
