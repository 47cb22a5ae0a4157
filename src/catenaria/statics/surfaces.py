"""Closed-form statics on a surface: the catenary of a frictionless plane.

On a plane with unit normal ``n`` the reaction of a frictionless surface is
normal, so the balance along the plane is the free string's under the
in-plane part ``q_t = q - (q.n) n`` of the uniform load ``q`` (gravity,
buoyancy and uniform fields per unit rest length): with both held ends on
the plane the string is the catenary in the plane under the tilted gravity
``q_t``, and the plane carries ``-(q.n)`` per unit rest length (positive:
pushing). It is solved as the case without the surface and with the uniform
field ``-(q.n) n`` that cancels the normal load — the tilted-gravity closed
form of :func:`catenaria.statics.solve.solve_static` — and checked to lie
on the plane.

A unilateral plane (``side = "outside"``) holds the string where the load
presses it on (``q.n <= 0``); where the load lifts it off (``q.n > 0``) the
string hangs free, the closed form without the plane, accepted when no node
lies inside. Everything else — a sphere, a cylinder, a quadric, several
surfaces, point masses, end loads with a normal part, a string partly lifted
off — has no closed form (:class:`~catenaria.errors.NoClosedForm`): the
discrete chain's bordered Newton solve
(:func:`~catenaria.discretisation.static_solve.discrete_static`) is the
statics. Friction is not in the statics (statically indeterminate at rest);
the frictionless equilibrium is one of the admissible ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..case import Case, case_from_dict
from ..errors import CaseError, NoClosedForm
from ..physics.surfaces import ON_SURFACE, reaction_outputs, surfaces_from_case
from .solution import StaticSolution

_DISCRETE = "; the static state is the discrete chain's equilibrium on the surface (Newton on the bordered system)"


def uniform_load(case: Case) -> np.ndarray:
    """``q``: the uniform load per unit rest length (gravity, buoyancy, uniform fields) at ``t = 0``."""
    fluid, spec = case.fluid, case.string
    rho = 0.0 if fluid is None else fluid.density
    q = np.zeros(case.dimension)
    q[-1] = -(spec.density - rho * spec.area) * case.gravity.g
    for field in case.fields:
        if field.kind == "uniform":
            q = q + np.asarray(field.force_function.value(0.0), float)
    return q


def plane_case(case: Case) -> tuple[Case, np.ndarray, float]:
    """The case without its plane, with the field that cancels the normal load; the unit normal and ``q.n``.

    Raises
    ------
    NoClosedForm
        Not a single plane, or a point mass, or a non-uniform field.
    """
    kinds = sorted({spec.kind for spec in case.surfaces} - {"plane"})
    if kinds:
        raise NoClosedForm(f"surfaces: a string on a {' or '.join(kinds)} has no closed-form statics" + _DISCRETE)
    if len(case.surfaces) > 1:
        raise NoClosedForm(f"surfaces: a string on {len(case.surfaces)} planes has no closed-form statics" + _DISCRETE)
    if case.masses:
        raise NoClosedForm("masses: a point mass along a line on a surface is not solved in closed form" + _DISCRETE)
    (surface,) = surfaces_from_case(case)
    n = surface.b  # the plane's unit normal (g = n.r + c)
    q = uniform_load(case)
    qn = float(q @ n)
    data = case.to_dict()
    data.pop("surfaces")
    data.pop("initial", None)  # a start is not part of statics
    press_on = case.surfaces[0].side == "both" or qn <= 0.0
    if press_on and qn != 0.0:
        data["fields"] = data.get("fields", []) + [{"kind": "uniform", "force": [float(x) for x in -qn * n]}]
    return case_from_dict(data), n, qn if press_on else 0.0


def solve_on_surfaces(case: Case, s: np.ndarray, solve: Callable[[Case, np.ndarray], StaticSolution]) -> StaticSolution:
    """The closed form of a string on a frictionless plane (see the module docstring).

    ``solve`` is :func:`~catenaria.statics.solve.solve_static` (the planar
    case is solved by it). The solution's ``surface_reaction`` is the node
    reaction of the discrete chain on the same nodes: ``-(q.n)`` times each
    free node's share of the rest length.

    Raises
    ------
    NoClosedForm
        No closed form (the discrete solve decides).
    """
    planar, n, qn = plane_case(case)
    try:
        sol = solve(planar, s)
    except NoClosedForm:
        raise
    except CaseError as err:  # e.g. a slack string on a horizontal plane: no in-plane load, no shape
        raise CaseError(f"surfaces[0]: the string on the plane is the free string under the in-plane part of its "
                        f"load, and that one is not solvable: {err}") from None
    (surface,) = surfaces_from_case(case)
    l = case.string.length
    offset = surface.value(sol.position)
    lifted = case.surfaces[0].side == "outside" and qn == 0.0
    if lifted and not np.min(offset) >= -ON_SURFACE * l:
        raise NoClosedForm(f"surfaces[0]: the free string would pass {-np.min(offset):.3g} m inside the plane "
                           "(side = 'outside'): it lies partly on it" + _DISCRETE)
    if not lifted and not np.max(np.abs(offset)) <= ON_SURFACE * l:
        raise NoClosedForm(f"surfaces[0]: the in-plane catenary leaves the plane by {np.max(np.abs(offset)):.3g} m "
                           "(an end load or a support off the plane)" + _DISCRETE)
    s = np.asarray(sol.s, float)
    share = np.zeros_like(s)
    share[:-1] += 0.5 * np.diff(s)
    share[1:] += 0.5 * np.diff(s)
    from ..physics.ends import ends_from_case

    for node, end in zip((0, -1), ends_from_case(case)):
        if end.held:
            share[node] = 0.0
    reaction = (-qn * share)[:, None]
    contact = (share > 0)[:, None] & (not lifted)
    return replace(sol, surface_reaction=reaction, extra=dict(sol.extra, surface_normal=n, surface_contact=contact,
                                                              **reaction_outputs((surface,), sol.position, reaction,
                                                                                 contact)))
