"""Point masses: clump weights and buoys at the ends that are not held and along the line (``[[masses]]``).

A point mass adds its mass to its node (inertia, and weight through the
chain's gravity, which acts on the node masses), its displaced volume to the
node's buoyancy and its drag area to the node's drag in a ``[fluid]``
(:mod:`catenaria.physics.fluid`). The mesh has a node at every mass
(:meth:`catenaria.discretisation.mesh.Mesh.from_case`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import CaseError


@dataclass(frozen=True)
class PointMasses:
    """Per node: point mass (kg), displaced volume (m3), drag area ``C_d A`` (m2)."""

    mass: np.ndarray
    volume: np.ndarray
    drag_area: np.ndarray

    @property
    def any(self) -> bool:
        return bool(np.any(self.mass) or np.any(self.volume) or np.any(self.drag_area))


def mass_positions(case) -> list[float]:
    """Arc lengths that must be nodes of the mesh (the ``[[masses]]``)."""
    return [float(spec.s) for spec in case.masses]


def point_masses(case, s: np.ndarray) -> PointMasses:
    """The point masses of a case on the nodes ``s`` (each ``[[masses]]`` entry must sit on a node)."""
    n = s.size
    out = PointMasses(np.zeros(n), np.zeros(n), np.zeros(n))
    l = case.string.length
    entries = [(0, case.ends.a), (n - 1, case.ends.b)]
    for node, spec in entries:
        for key in ("mass", "volume", "drag_area"):
            value = getattr(spec, key, None)
            if value:
                getattr(out, key)[node] += value
    for k, spec in enumerate(case.masses):
        node = int(np.argmin(np.abs(s - spec.s)))
        if abs(s[node] - spec.s) > 1e-12 * l:
            raise CaseError(f"masses[{k}].s = {spec.s:g}: the mesh has no node there (nearest s = {s[node]:.12g})")
        out.mass[node] += spec.mass
        out.volume[node] += spec.volume
        out.drag_area[node] += spec.drag_area
    return out


def end_body_terms(case, bodies: PointMasses) -> list:
    """The loads on the bodies at the two end nodes (weight, buoyancy, drag) as terms.

    Not part of the equations (the node terms already act on the bodies):
    the end force a run writes is the force on the string at its end, which
    for an end carrying a body includes the body's pull, as in statics (the
    end-force family with ``F - (M - rho_f V) g e_z``).
    """
    from .fluid import PointDrag
    from .terms import Gravity

    n = bodies.mass.size
    ends = np.zeros(n)
    ends[[0, n - 1]] = 1.0
    terms = []
    if np.any(bodies.mass * ends):
        terms.append(Gravity(bodies.mass * ends, case.gravity))
    fluid = case.fluid
    if fluid is not None and fluid.density > 0.0:
        if np.any(bodies.volume * ends):
            terms.append(Gravity(-fluid.density * bodies.volume * ends, case.gravity))
        if np.any(bodies.drag_area * ends):
            terms.append(PointDrag(0.5 * fluid.density * bodies.drag_area * ends, fluid.current_function,
                                   case.dimension))
    return terms
