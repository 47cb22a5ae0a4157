"""Compare the final state of a run with its static limit.

The static limit is :func:`catenaria.statics.solve_static` applied to the
run's own case (read back from the file's ``case`` attribute), on the same
mesh.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from .errors import CaseError
from .output import case_of, components, dimension_of


def compare_to_static(ds: xr.Dataset, static: Any = None) -> dict[str, Any]:
    """Differences between the last output time of a run and its static equilibrium.

    Parameters
    ----------
    ds : xarray.Dataset
        A catenaria run file (``kind = "run"``), e.g. from
        :func:`catenaria.output.open_output`.
    static : StaticSolution, optional
        The equilibrium to compare with; by default
        ``solve_static(case)`` for the case recorded in ``ds``.

    Returns
    -------
    dict
        ``time`` (last output time), ``status``, ``max_distance`` and
        ``rms_distance`` (node distance run vs static), ``max_stretch_difference``,
        ``max_tension_difference``, ``force_a_difference`` and
        ``force_b_difference`` (run - static, arrays of dim components),
        ``force_a_difference_norm``, ``force_b_difference_norm``,
        ``theta_difference`` (run - static), ``theta_run``, ``theta_static``,
        ``configuration`` and ``method`` of the static solution, and
        ``components`` (the component names).

    Raises
    ------
    CaseError
        ``ds`` is not a run file or holds no output time.
    NoEquilibrium
        The case has no smooth static equilibrium (from ``solve_static``).
    """
    if ds.attrs.get("kind") != "run":
        raise CaseError(f"compare needs a run file (kind = 'run'); this file has kind = {ds.attrs.get('kind')!r}")
    if ds.sizes.get("time", 0) == 0:
        raise CaseError("compare: the run file holds no output time")
    names = components(dimension_of(ds))
    if static is None:
        from .analysis import static_limit

        # the configuration the run settles in: releases, moved supports and final forces applied
        static = static_limit(ds, "closed_form")

    last = ds.isel(time=-1).load()
    s = np.asarray(ds["s"].values, dtype=float)
    position = np.column_stack([last[c].values for c in names])
    stretch = np.asarray(last["stretch"].values, dtype=float)
    tension = np.asarray(last["tension"].values, dtype=float)

    s_static = np.asarray(static.s, dtype=float)
    pos_static = np.asarray(static.position, dtype=float)
    str_static = np.asarray(static.stretch, dtype=float)
    ten_static = np.asarray(static.tension, dtype=float)
    if pos_static.shape[1] != len(names):
        raise CaseError(
            f"compare: the static solution has {pos_static.shape[1]} components, the run {len(names)}"
        )
    if s_static.shape != s.shape or not np.allclose(s_static, s, rtol=0, atol=1e-12 * max(1.0, s[-1])):
        # a different mesh: interpolate the static solution onto the run's nodes
        pos_static = np.column_stack([np.interp(s, s_static, pos_static[:, k]) for k in range(len(names))])
        str_static = np.interp(s, s_static, str_static)
        ten_static = np.interp(s, s_static, ten_static)

    distance = np.linalg.norm(position - pos_static, axis=1)
    force_a = np.array([float(last[f"force_a_{c}"]) for c in names])
    force_b = np.array([float(last[f"force_b_{c}"]) for c in names])
    dfa = force_a - np.asarray(static.force_a, dtype=float)
    dfb = force_b - np.asarray(static.force_b, dtype=float)
    theta_run = float(last["theta"])
    theta_static = float(static.theta)
    return {
        "time": float(last["time"]),
        "status": str(ds.attrs.get("status", "")),
        "components": names,
        "max_distance": float(np.max(distance)),
        "rms_distance": float(np.sqrt(np.mean(distance**2))),
        "max_stretch_difference": float(np.max(np.abs(stretch - str_static))),
        "max_tension_difference": float(np.max(np.abs(tension - ten_static))),
        "force_a_difference": dfa,
        "force_b_difference": dfb,
        "force_a_difference_norm": float(np.linalg.norm(dfa)),
        "force_b_difference_norm": float(np.linalg.norm(dfb)),
        "theta_run": theta_run,
        "theta_static": theta_static,
        "theta_difference": theta_run - theta_static,
        "configuration": str(getattr(static, "configuration", "")),
        "method": str(getattr(static, "method", "")),
    }


__all__ = ["compare_to_static"]
