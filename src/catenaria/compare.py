"""Compare the final state of a run with its static limit: a view of :mod:`catenaria.analysis`.

The numbers are the last output time of
:func:`catenaria.analysis.distance_to_static` (the one implementation of
the distance to static), plus the run's and the static end forces and Theta
for printing. The reference is :func:`catenaria.analysis.static_limit`'s;
``catenaria compare`` defaults to the closed form (the paper's solution:
what a user checks a run against), ``catenaria report`` to the discrete
chain's equilibrium (whether the run has settled); both commands take
``--static`` to choose, and their help says why the defaults differ.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from .errors import NoEquilibrium
from .output import components, dimension_of, require_finite

#: The reference ``catenaria compare`` uses unless told otherwise (see the module docstring).
DEFAULT_STATIC = "closed_form"


def compare_to_static(ds: xr.Dataset, static: Any = DEFAULT_STATIC) -> dict[str, Any]:
    """Differences between the last output time of a run and its static equilibrium.

    Parameters
    ----------
    ds : xarray.Dataset
        A catenaria run file (``kind = "run"``), e.g. from
        :func:`catenaria.output.open_output`.
    static : {"closed_form", "discrete"}, StaticSolution or None
        The equilibrium to compare with (see
        :func:`catenaria.analysis.static_limit`); by default the closed form
        ``solve_static`` of the case recorded in ``ds`` at its last time.

    Returns
    -------
    dict
        ``time`` (last output time), ``status``, the last-time values of
        every variable of :func:`~catenaria.analysis.distance_to_static`
        (``max_distance``, ``rms_distance``, ``max_stretch_difference``,
        ``max_tension_difference``, ``force_a_difference_norm``,
        ``force_b_difference_norm``, ``theta_difference``), the arrays
        ``force_a_difference`` and ``force_b_difference`` (run - static, one
        entry per component), ``theta_run``, ``theta_static``,
        ``configuration`` and ``method`` of the static solution, and
        ``components`` (the component names).

    Raises
    ------
    CaseError
        ``ds`` is not a run file, holds no output time, or its last record
        holds non-finite values.
    NoEquilibrium
        The case has no smooth static equilibrium, or the static solution
        is not finite.
    """
    from . import analysis as an

    an.require_run(ds, "compare")
    if static is None:
        static = DEFAULT_STATIC
    last = ds.isel(time=-1)
    require_finite(last, ds.encoding.get("source", "run"), "run file")
    sol = an.static_limit(ds, static)
    dist = an.distance_to_static(ds.isel(time=[-1]), sol).isel(time=-1)
    names = components(dimension_of(ds))
    out: dict[str, Any] = {
        "time": float(last["time"]),
        "status": str(ds.attrs.get("status", "")),
        "components": names,
        "theta_run": float(last["theta"]),
        "theta_static": float(sol.theta),
        "configuration": str(sol.configuration),
        "method": str(sol.method),
    }
    for key in dist.data_vars:
        if key != "distance":
            out[key] = float(dist[key])
    for end in ("a", "b"):
        run_force = np.array([float(last[f"force_{end}_{c}"]) for c in names])
        out[f"force_{end}_difference"] = run_force - np.asarray(getattr(sol, f"force_{end}"), float).reshape(-1)
    bad = [k for k, v in out.items() if isinstance(v, float) and not np.isfinite(v)]
    if bad:
        raise NoEquilibrium(f"compare: the static limit ({sol.method}) gives non-finite {', '.join(bad)}")
    return out


__all__ = ["DEFAULT_STATIC", "compare_to_static"]
