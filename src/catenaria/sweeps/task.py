"""What one worker does for one point: run it (unless it is done) and summarise its file.

:func:`run_point` is the task shipped to dask.distributed; it takes only
plain data (the case as TOML text, paths as strings), so any worker with
catenaria installed and the output directory mounted can run it. It never
raises for a point that fails (solver failure, event stop, no equilibrium,
anything else): the failure is the point's status and message, so the
other points go on. The summary is small (scalars and the final shape),
whatever the run's length.
"""

from __future__ import annotations

import math
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .. import analysis as an
from ..case import Case, load_case
from ..errors import CatenariaError, EventStop
from ..output import components, dimension_of, open_output, static_dataset

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: one point at a time per process: HDF5 (under netCDF4) is not thread-safe, and a worker
#: with several threads would otherwise write two files at once and crash
_PROCESS_LOCK = threading.Lock()

#: run statuses whose file a resumed sweep keeps; the others (interrupted, failed, event) are rerun
DONE_STATUSES = ("complete", "settled")
#: what a ``kind = "modes"`` point keeps of its modes file, over ``mode``
MODE_VARIABLES = ("frequency", "damped_frequency", "decay_rate")


def is_done(path: str | Path, case: Case, kind: str, count: int = 6) -> bool:
    """Whether ``path`` holds a finished result of exactly this case (so a resume may skip it).

    A modes file must also hold ``count`` modes.
    """
    path = Path(path)
    if not path.is_file():
        return False
    if kind == "modes":
        from ..modal import open_modes

        try:
            with open_modes(path) as ds:
                return str(ds.attrs.get("case", "")) == case.to_toml() and ds.sizes["mode"] == count
        except CatenariaError:  # not a modes file (e.g. truncated by a killed writer)
            return False
    try:
        with open_output(path) as ds:
            same = str(ds.attrs.get("case", "")) == case.to_toml()
            if kind == "statics":
                return same and ds.attrs.get("kind") == "static"
            return same and ds.attrs.get("kind") == "run" and ds.attrs.get("status") in DONE_STATUSES
    except CatenariaError:  # not a catenaria file (e.g. truncated by a killed writer)
        return False


def _scalar(da: xr.DataArray) -> xr.DataArray:
    """A 0-d copy without coordinates (sweeps stack these)."""
    return xr.DataArray(float(da), attrs=dict(da.attrs))


def _final_shape(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    """Final node positions and tension over ``node`` (meshes of different sizes stack with NaN padding)."""
    last = ds.isel(time=-1) if "time" in ds.dims else ds
    out = {"final_s": xr.DataArray(ds["s"].values, dims="node",
                                   attrs={"units": "m", "long_name": "unstretched arc length of the node"})}
    for name in (*components(dimension_of(ds)), "tension"):
        attrs = dict(ds[name].attrs)
        attrs["long_name"] = f"final {attrs.get('long_name', name)}"
        out[f"final_{name}"] = xr.DataArray(last[name].values, dims="node", attrs=attrs)
    return out


def _run_summary(ds: xr.Dataset, case: Case) -> tuple[dict[str, xr.DataArray], list[str]]:
    values: dict[str, xr.DataArray] = {}
    notes: list[str] = []
    if ds.sizes.get("time", 0) == 0:
        return values, ["no output time"]
    metrics = an.relaxation_metrics(ds)
    for name in metrics.data_vars:
        values[name] = _scalar(metrics[name])
    if metrics.attrs.get("notes"):
        notes.append(str(metrics.attrs["notes"]))
    values["solver_settle_time"] = xr.DataArray(float(ds.attrs.get("settle_time", math.nan)), attrs={
        "units": "s", "long_name": "settle time by the solver's criterion"})
    values["t_final"] = xr.DataArray(float(ds["time"][-1]), attrs={"units": "s", "long_name": "last output time"})
    forces = an.end_forces(ds).isel(time=-1)
    for name in forces.data_vars:
        values[name] = _scalar(forces[name])
    values["sag"] = _scalar(an.sag(ds))
    try:
        closed = an.static_limit(ds, "closed_form")
        cf = an.distance_to_static(ds, closed)
        values["closed_form_distance"] = _scalar(cf["max_distance"].isel(time=-1)).assign_attrs(
            long_name="largest node distance of the final state to the closed-form static")
        values["closed_form_sag"] = _scalar(an.sag(static_dataset(closed, case))).assign_attrs(
            long_name="sag of the closed-form static")
    except (CatenariaError, ValueError, ArithmeticError, NotImplementedError) as err:
        notes.append(f"no closed form: {err}")
    for key, v in ds.attrs.items():
        if key.startswith("solver_") and isinstance(v, (int, float, np.integer, np.floating)):
            values[key] = xr.DataArray(float(v), attrs={"units": "s" if key.endswith(("time", "step")) else "1",
                                                        "long_name": f"solver statistic {key[7:]}"})
    return values, notes


def _static_summary(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    values = {"sag": _scalar(an.sag(ds))}  # the file is the closed form: no separate closed-form figures
    # the file is the closed form itself: its peak tension is the largest nodal one
    values["peak_tension"] = _scalar(ds["tension"].max()).assign_attrs(long_name="peak nodal tension")
    names = components(dimension_of(ds))
    for end in ("a", "b"):
        for c in names:
            values[f"force_{end}_{c}"] = _scalar(ds[f"force_{end}_{c}"])
        values[f"force_{end}_magnitude"] = xr.DataArray(
            math.sqrt(sum(float(ds[f"force_{end}_{c}"]) ** 2 for c in names)),
            attrs={"units": "N", "long_name": f"magnitude of the force on the string at end {end}"})
    values["theta"] = _scalar(ds["theta"])
    return values


def _modes_summary(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    """Undamped and damped frequencies and decay rates over ``mode`` (no coordinate: sweeps stack these)."""
    return {name: xr.DataArray(ds[name].values, dims="mode", attrs=dict(ds[name].attrs))
            for name in MODE_VARIABLES}


def summarise(path: str | Path, case: Case, kind: str, status: str, message: str) -> xr.Dataset:
    """The per-point record of a sweep: status, metrics, solver statistics, final shape (or the modes).

    Parameters
    ----------
    path : path-like
        The point's file (may be missing: a statics point without equilibrium).
    case : Case
    kind : {"run", "statics", "modes"}
    status, message : str
        Used when there is no file; a run file's own status wins.

    Returns
    -------
    xarray.Dataset
        0-d variables (metrics; strings ``status``, ``message``) and
        ``node`` variables (final shape), or for ``kind = "modes"``
        the :data:`MODE_VARIABLES` over ``mode``; attribute ``notes``.
    """
    values: dict[str, xr.DataArray] = {}
    notes: list[str] = []
    path = Path(path)
    if path.is_file():
        try:
            if kind == "modes":  # no final shape: the modes file holds the static state itself
                from ..modal import open_modes

                with open_modes(path) as ds:
                    values = _modes_summary(ds.load())
            else:
                with open_output(path) as ds:
                    ds = ds.load()
                if kind == "run":
                    status = str(ds.attrs.get("status", status))
                    message = str(ds.attrs.get("status_reason", message))
                    values, notes = _run_summary(ds, case)
                else:
                    values = _static_summary(ds)
                if kind == "statics" or ds.sizes.get("time", 0):
                    values.update(_final_shape(ds))
        except Exception as err:  # a summary problem must not lose the point
            notes.append(f"summary failed: {type(err).__name__}: {err}")
    out = xr.Dataset(values)
    out["status"] = xr.DataArray(status, attrs={"long_name": "point status"})
    out["message"] = xr.DataArray(message, attrs={"long_name": "status message"})
    out.attrs["notes"] = "; ".join(notes)
    return out


def run_point(case_toml: str, path: str, kind: str, rerun: bool, count: int = 6) -> xr.Dataset:
    """The dask task of one point: compute it (if ``rerun``), then :func:`summarise` its file.

    Parameters
    ----------
    case_toml : str
        The point's resolved case as TOML text.
    path : str
        Its output file (the directory must exist on the worker).
    kind : {"run", "statics", "modes"}
    rerun : bool
        False for a point a resumed sweep found done: only summarised.
    count : int
        Modes of a ``kind = "modes"`` point.

    Returns
    -------
    xarray.Dataset
        See :func:`summarise`.
    """
    with _PROCESS_LOCK:
        return _run_point(case_toml, path, kind, rerun, count)


def _run_point(case_toml: str, path: str, kind: str, rerun: bool, count: int) -> xr.Dataset:
    case = load_case(tomllib.loads(case_toml))
    status, message = ("missing", "no run file") if kind == "run" else ("complete", "")
    if rerun:
        Path(path).unlink(missing_ok=True)  # a stale result must not stand in for this point
        try:
            if kind == "run":
                from ..integrate import simulate

                result = simulate(case, path, overwrite=True, progress=False)
                status, message = result.status, result.message
            elif kind == "modes":
                from ..modal import modes, write_modes

                write_modes(modes(case, count=count), path, overwrite=True)
            else:
                from ..errors import NoClosedForm
                from ..output import write_static
                from ..statics import solve_static

                try:
                    static = solve_static(case)
                except NoClosedForm:  # a central or rotating field: the discrete chain's equilibrium
                    from ..discretisation.static_solve import discrete_static

                    static = discrete_static(case)
                write_static(static, case, path, overwrite=True)
        except CatenariaError as err:  # solver failure, event stop, no equilibrium
            status, message = ("event" if isinstance(err, EventStop) else "failed"), str(err)
        except Exception as err:  # anything else fails this point only
            status, message = "failed", f"{type(err).__name__}: {err}"
    return summarise(path, case, kind, status, message)


__all__ = ["DONE_STATUSES", "MODE_VARIABLES", "is_done", "run_point", "summarise"]
