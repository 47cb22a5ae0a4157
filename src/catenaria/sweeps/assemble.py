"""One dataset out of a sweep's point records, and its summary and figures.

Layout of ``sweep.nc`` (``kind = "sweep"``):

* a grid sweep has one dimension per swept key (the dotted key with
  ``.`` -> ``_``, attribute ``sweep_key`` holds the key); a scalar-valued
  key is its own coordinate, a vector- or table-valued key gets an index
  coordinate ``0 .. n-1`` and its values as the variable ``<dim>_value``;
* an explicit list of points has one dimension ``point``, with every key
  that any point sets as a variable along it (the point's resolved value);
* per point: ``id``, ``status``, ``message``, ``case`` (resolved TOML),
  the metrics of :mod:`catenaria.analysis` (settle time, distance to the
  discrete static limit and to the closed form, decay rates, end forces,
  peak tension, sag), the solver statistics ``solver_*``, and the final
  shape ``final_s``, ``final_x``, ``final_z`` (``final_y``),
  ``final_tension`` along ``node`` (NaN past a smaller mesh's last node);
* a ``kind = "modes"`` sweep holds instead, per point, ``frequency``,
  ``damped_frequency`` and ``decay_rate`` over ``mode`` (1..count).

:func:`write_sweep_report` turns such a file (or dataset) into
``summary.md`` and one figure per swept key (every metric against it, or
for modes the frequencies, :func:`catenaria.figures.frequency_sweep`);
``catenaria report DIR/sweep.nc`` calls it.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

from ..errors import CaseError
from ..output import _global_attrs, check_writable, partial_path
from ..physics.ends import configuration, ends_from_case
from .spec import SweepSpec

#: units of the case keys one is likely to sweep (the case file holds bare numbers)
PARAM_UNITS = {
    "string.stiffness": "N", "string.length": "m", "string.density": "kg m-1", "gravity.g": "m s-2",
    "damping.drag": "s-1", "damping.internal": "s", "damping.transverse": "s", "mesh.segments": "1",
}

#: summary columns and figure panels: variable, heading, log scale
METRICS = (
    ("settle_time", "settle time", False),
    ("final_max_distance", "distance to static limit", True),
    ("closed_form_distance", "distance to closed form", True),
    ("sag", "sag", False),
    ("closed_form_sag", "closed-form sag", False),
    ("peak_tension", "peak tension", False),
    ("force_a_magnitude", "|force at a|", False),
    ("force_b_magnitude", "|force at b|", False),
    ("solver_steps", "solver steps", False),
    ("solver_wall_time", "wall time", False),
)
OK_STATUSES = ("complete", "settled")
#: the tables of a modes sweep's summary, one column per mode
MODE_TABLES = ("frequency", "damped_frequency", "decay_rate")


def dim_name(key: str) -> str:
    """The dataset dimension of a swept dotted key (``string.stiffness`` -> ``string_stiffness``)."""
    return key.replace(".", "_")


def _lookup(data: dict[str, Any], key: str) -> Any:
    node: Any = data
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _key_variables(key: str, values: list[Any], dim: str) -> tuple[np.ndarray, dict[str, Any]]:
    """Coordinate values of a swept key along ``dim``, and extra variables for non-scalar values."""
    attrs = {"long_name": key, "sweep_key": key, "units": PARAM_UNITS.get(key, "")}
    if not attrs["units"]:
        del attrs["units"]
    if all(_is_number(v) for v in values):
        dtype = float if any(isinstance(v, float) for v in values) else np.int64
        return np.asarray(values, dtype=dtype), attrs
    if all(isinstance(v, (str, bool)) for v in values):
        return np.asarray([str(v) for v in values], dtype=object), attrs
    extra: dict[str, Any] = {}
    if all(isinstance(v, list) and v and all(_is_number(c) for c in v) for v in values) \
            and len({len(v) for v in values}) == 1:
        extra[f"{dim}_value"] = ((dim, f"{dim}_component"), np.asarray(values, dtype=float),
                                 {"long_name": f"value of {key}", "sweep_key": key})
    else:
        extra[f"{dim}_value"] = ((dim,), np.asarray([json.dumps(v) for v in values], dtype=object),
                                 {"long_name": f"value of {key} (JSON)", "sweep_key": key})
    attrs = {"long_name": f"index of the value of {key}", "sweep_key": key}
    return np.arange(len(values)), {**attrs, "_extra": extra}


def combine(spec: SweepSpec, records: Sequence[xr.Dataset]) -> xr.Dataset:
    """Stack the point records (:func:`catenaria.sweeps.task.summarise`) into one CF dataset.

    Parameters
    ----------
    spec : SweepSpec
    records : sequence of xarray.Dataset
        One per point, in the order of ``spec.points``.

    Returns
    -------
    xarray.Dataset
        ``kind = "sweep"``; see the module docstring.
    """
    coords: dict[str, Any] = {}
    data_vars: dict[str, Any] = {}
    if spec.layout == "grid":
        dims = tuple(dim_name(k) for k in spec.keys)
        shape = tuple(len(spec.values[k]) for k in spec.keys)
        for key, dim in zip(spec.keys, dims):
            values, attrs = _key_variables(key, spec.values[key], dim)
            data_vars.update(attrs.pop("_extra", {}))
            coords[dim] = (dim, values, attrs)
    else:
        dims, shape = ("point",), (len(spec.points),)
        coords["point"] = ("point", np.arange(len(spec.points)), {"long_name": "point index"})
        resolved = [p.case.to_dict() for p in spec.points]
        for key in spec.keys:
            dim = dim_name(key)
            values, attrs = _key_variables(key, [_lookup(d, key) for d in resolved], "point")
            extra = attrs.pop("_extra", {})
            if extra:  # vectors: the values themselves along point
                (dims_v, arr, a), = extra.values()
                data_vars[dim] = (tuple(d.replace("point_component", f"{dim}_component") for d in dims_v), arr,
                                  {**a, "long_name": key})
            else:
                coords[dim] = ("point", values, attrs)
    # a record's 1-d variables run along "node" (final shape) or "mode"; shorter ones are NaN-padded
    sizes = {d: max((r.sizes.get(d, 0) for r in records), default=0) for d in ("node", "mode")}
    names: dict[str, xr.DataArray] = {}
    for r in records:
        for name, da in r.data_vars.items():
            names.setdefault(name, da)
    for name, first in names.items():
        is_str = first.dtype.kind in "OUS"
        along = first.dims  # () or ("node",) or ("mode",)
        full = shape + tuple(sizes[d] for d in along)
        arr = np.full(full, "", dtype=object) if is_str else np.full(full, np.nan)
        for p, r in zip(spec.points, records):
            if name in r:
                v = r[name].values
                if along:
                    arr[p.index + (slice(0, v.size),)] = v
                else:
                    arr[p.index] = str(v) if is_str else float(v)
        data_vars[name] = (dims + along, arr, dict(first.attrs))
    if sizes["mode"]:
        coords["mode"] = ("mode", np.arange(1, sizes["mode"] + 1), {
            "long_name": "mode number (by increasing undamped frequency)", "units": "1"})
    ids = np.full(shape, "", dtype=object)
    cases = np.full(shape, "", dtype=object)
    notes = np.full(shape, "", dtype=object)
    for p, r in zip(spec.points, records):
        ids[p.index], cases[p.index], notes[p.index] = p.id, p.case.to_toml(), r.attrs.get("notes", "")
    data_vars["id"] = (dims, ids, {"long_name": "point id (its run file is runs/<id>.nc)"})
    data_vars["case"] = (dims, cases, {"long_name": "resolved case of the point (TOML)"})
    data_vars["notes"] = (dims, notes, {"long_name": "why a metric of the point is missing"})
    ds = xr.Dataset(data_vars, coords=coords)
    status = np.asarray(ds["status"].values, dtype=str).ravel()
    ds.attrs = _global_attrs(spec.base, kind="sweep", configuration=configuration(*ends_from_case(spec.base)), method=spec.kind)
    if spec.kind == "modes":
        ds.attrs["mode_count"] = spec.count
    ds.attrs.update(title=spec.title, sweep_kind=spec.kind, sweep_layout=spec.layout,
                    sweep_keys="\n".join(spec.keys), sweep_dims="\n".join(dims), n_points=len(spec.points),
                    n_failed=int(sum(s not in OK_STATUSES for s in status)))
    return ds


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write the sweep dataset atomically (temporary name, then moved into place)."""
    path = Path(path)
    tmp = partial_path(path)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------- report
def _dims(ds: xr.Dataset) -> list[str]:
    return [d for d in str(ds.attrs.get("sweep_dims", "")).split("\n") if d]


def _value_text(ds: xr.Dataset, dim: str, i: int) -> str:
    if f"{dim}_value" in ds:
        v = ds[f"{dim}_value"].isel({dim: i}).values
        return str(v) if v.dtype.kind in "OUS" else "[" + ", ".join(f"{x:g}" for x in np.ravel(v)) + "]"
    v = ds[dim].values[i]
    return f"{v:g}" if isinstance(v, (float, np.floating, int, np.integer)) else str(v)


def _fmt(v: Any, fmt: str = ".4g") -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "n/a" if not math.isfinite(f) else format(f, fmt)


def _rows(ds: xr.Dataset) -> list[tuple[tuple[int, ...], list[str]]]:
    """Every point as (index, the text of its swept values), in grid order."""
    dims = _dims(ds)
    shape = ds["status"].shape
    rows = []
    for idx in np.ndindex(*shape):
        if ds.attrs.get("sweep_layout") == "points":
            texts = []
            for key in str(ds.attrs.get("sweep_keys", "")).split("\n"):
                v = ds[dim_name(key)].values[idx[0]]
                texts.append(_fmt(v, "g") if np.ndim(v) == 0 else "[" + ", ".join(f"{x:g}" for x in v) + "]")
        else:
            texts = [_value_text(ds, d, i) for d, i in zip(dims, idx)]
        rows.append((idx, texts))
    return rows


def observed_orders(ds: xr.Dataset, variable: str = "closed_form_distance",
                    dim: str = "mesh_segments") -> list[tuple[str, list[float], list[float], list[float], float]]:
    """Observed convergence order of ``variable`` along ``dim`` (N), for every combination of the other dims.

    Returns
    -------
    list of (label, N, error, pairwise orders, least-squares order)
        Order ``p`` from ``error ~ N^-p``: pairwise
        ``-log(e2/e1) / log(N2/N1)`` and the slope of a log-log fit.
    """
    if dim not in ds.dims or variable not in ds or ds.sizes[dim] < 2:
        return []
    da = ds[variable]
    others = [d for d in da.dims if d != dim]
    out = []
    stacked = da.transpose(*others, dim).values.reshape(-1, ds.sizes[dim])
    n = np.asarray(ds[dim].values, dtype=float)
    for k, idx in enumerate(np.ndindex(*[ds.sizes[d] for d in others])):
        e = stacked[k]
        ok = np.isfinite(e) & (e > 0)
        label = ", ".join(f"{d} = {_value_text(ds, d, i)}" for d, i in zip(others, idx)) or "all"
        pairs = [-math.log(e[i + 1] / e[i]) / math.log(n[i + 1] / n[i]) if ok[i] and ok[i + 1] else math.nan
                 for i in range(n.size - 1)]
        fit = -np.polyfit(np.log(n[ok]), np.log(e[ok]), 1)[0] if ok.sum() >= 2 else math.nan
        out.append((label, list(n), list(e), pairs, float(fit)))
    return out


def summary_text(ds: xr.Dataset, figures: dict[str, Path]) -> str:
    """The Markdown summary of a sweep dataset."""
    a = ds.attrs
    keys = [k for k in str(a.get("sweep_keys", "")).split("\n") if k]
    status = np.asarray(ds["status"].values, dtype=str).ravel()
    counts = {s: int((status == s).sum()) for s in dict.fromkeys(status)}
    lines = [f"# Sweep: {a.get('title', '')}", "", "| | |", "| --- | --- |",
             f"| kind | {a.get('sweep_kind', '')} (base case: {a.get('configuration', '')}) |",
             f"| swept | {' x '.join(f'{k} ({ds.sizes[dim_name(k)]})' if dim_name(k) in ds.dims else k for k in keys)} |",
             f"| points | {status.size}: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + " |",
             f"| history | {a.get('history', '')} |", ""]
    cols = [(m, h) for m, h, _ in METRICS if m in ds]
    lines += ["## Points", "",
              "| " + " | ".join([*keys, "status", *(f"{h} [{ds[m].attrs.get('units', '')}]" for m, h in cols)]) + " |",
              "|" + " --- |" * (len(keys) + 1 + len(cols))]
    for idx, texts in _rows(ds):
        cells = [*texts, str(ds["status"].values[idx])] + [_fmt(ds[m].values[idx]) for m, _ in cols]
        lines.append("| " + " | ".join(cells) + " |")
    if "mode" in ds.dims:
        for name in MODE_TABLES:
            if name not in ds or (name == "decay_rate" and not np.any(np.asarray(ds[name].values) > 0)):
                continue  # undamped: no decay table (and the damped frequencies equal the undamped)
            lines += ["", f"## {ds[name].attrs.get('long_name', name)} [{ds[name].attrs.get('units', '')}]", "",
                      "| " + " | ".join([*keys, *(f"mode {int(m)}" for m in ds["mode"].values)]) + " |",
                      "|" + " --- |" * (len(keys) + ds.sizes["mode"])]
            for idx, texts in _rows(ds):
                lines.append("| " + " | ".join([*texts, *(_fmt(v, ".6g") for v in ds[name].values[idx])]) + " |")
    failed = [(texts, idx) for idx, texts in _rows(ds) if str(ds["status"].values[idx]) not in OK_STATUSES]
    if failed:
        lines += ["", "## Failed points", ""]
        for texts, idx in failed:
            lines.append(f"- `{ds['id'].values[idx]}` ({', '.join(texts)}): {ds['status'].values[idx]}: "
                         f"{ds['message'].values[idx]}")
    orders = observed_orders(ds)
    if orders:
        lines += ["", "## Convergence in N", "",
                  "Largest node distance of the final state to the closed-form static, `e ~ N^-p`:", "",
                  "| | N | distance [m] | observed order p |", "| --- | --- | --- | --- |"]
        for label, n, e, pairs, fit in orders:
            for i in range(len(n)):
                p = _fmt(pairs[i - 1], ".3f") if i else ""
                lines.append(f"| {label if i == 0 else ''} | {n[i]:g} | {_fmt(e[i], '.3e')} | {p} |")
            lines.append(f"| {label}: least-squares order | | | **{_fmt(fit, '.3f')}** |")
    if figures:
        lines += ["", "## Figures", ""]
        for name, path in figures.items():
            lines += [f"![{name}]({path.name})", ""]
    return "\n".join(lines)


def _axis_values(ds: xr.Dataset, dim: str) -> tuple[np.ndarray, list[str] | None]:
    v = ds[dim].values
    if f"{dim}_value" in ds or v.dtype.kind in "OUS" or not np.isfinite(v).all():  # e.g. stiffness inf
        return np.arange(v.size, dtype=float), [_value_text(ds, dim, i) for i in range(v.size)]
    return v.astype(float), None


def _plot_axes(ds: xr.Dataset) -> list[tuple[str, np.ndarray, list[str] | None, list[tuple[str, dict[str, int]]]]]:
    """The x axes of a sweep's figures: per swept dimension its values, tick labels and series.

    A series is one combination of the other dimensions (its label and
    ``isel`` selection); an explicit list of points has one series, and only
    its numeric scalar keys make an axis.
    """
    out = []
    if ds.attrs.get("sweep_layout") == "points":
        for dim in (dim_name(k) for k in str(ds.attrs.get("sweep_keys", "")).split("\n") if k):
            if dim in ds.coords and ds[dim].dtype.kind in "fiu":
                x = ds[dim].values.astype(float)
                out.append((dim, np.where(np.isfinite(x), x, np.nan), None, [("", {})]))  # no place for inf
        return out
    for dim in _dims(ds):
        x, ticks = _axis_values(ds, dim)
        others = [d for d in ds["status"].dims if d != dim]
        series = [(", ".join(f"{d} = {_value_text(ds, d, i)}" for d, i in zip(others, idx)), dict(zip(others, idx)))
                  for idx in np.ndindex(*[ds.sizes[d] for d in others])]
        out.append((dim, x, ticks, series))
    return out


def _x_axis(ax: Any, x: np.ndarray, ticks: list[str] | None) -> None:
    """Tick labels for non-numeric values; a log axis for a parameter spanning a factor 4 or more."""
    from matplotlib.ticker import NullFormatter

    if ticks is not None:
        ax.set_xticks(x, ticks, rotation=20, fontsize="small")
    elif x.size > 1 and np.all(x > 0) and np.nanmax(x) / np.nanmin(x) >= 4:
        ax.set_xscale("log")  # sweeps usually double a parameter: equal steps on a log axis
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(x[np.isfinite(x)], [f"{v:g}" for v in x[np.isfinite(x)]], fontsize="small")


def metric_figures(ds: xr.Dataset, out_dir: Path, overwrite: bool) -> dict[str, Path]:
    """One PNG per swept dimension: every metric against it (one line per combination of the others)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    from ..figures import save

    metrics = [(m, h, log) for m, h, log in METRICS if m != "closed_form_sag"  # drawn dashed over "sag"
               and m in ds and np.isfinite(np.asarray(ds[m].values, float)).any()]
    if not metrics:
        return {}
    layout_points = ds.attrs.get("sweep_layout") == "points"
    paths = {}
    for dim, x, ticks, series in _plot_axes(ds):
        path = check_writable(out_dir / f"{dim}.png", overwrite)
        cols = 3 if len(metrics) > 4 else len(metrics)
        rows = math.ceil(len(metrics) / cols)
        # fixed margins: a layout engine measures every tick label of every panel (seconds per figure)
        fig = Figure(figsize=(4.2 * cols, 3.2 * rows), dpi=100)
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.5 / (3.2 * rows), top=1 - 0.8 / (3.2 * rows),
                            wspace=0.3, hspace=0.6)
        FigureCanvasAgg(fig)
        axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
        for ax, (m, heading, log) in zip(axes, metrics):
            for label, sel in series:
                y = ds[m].isel(sel).values
                ok = np.isfinite(y)
                line, = ax.plot(x[ok], y[ok], "o" if layout_points else "o-", label=label or None)
                if m == "sag" and "closed_form_sag" in ds:  # the closed form under each line
                    yc = ds["closed_form_sag"].isel(sel).values
                    okc = np.isfinite(yc)
                    ax.plot(x[okc], yc[okc], "x" if layout_points else "x--", color=line.get_color(), lw=1)
            if m == "sag" and "closed_form_sag" in ds:
                heading = "sag (x dashed: closed form)"
            finite = ds[m].values[np.isfinite(ds[m].values)]
            if log and np.all(finite > 0):
                ax.set_yscale("log")
                if finite.max() / finite.min() >= 10:  # whole decades labelled: the minor labels would collide
                    ax.yaxis.set_minor_formatter(NullFormatter())
            _x_axis(ax, x, ticks)
            unit = ds[m].attrs.get("units", "")
            ax.set_title(f"{heading}" + (f" [{unit}]" if unit else ""), fontsize="medium")
            xl = ds[dim].attrs.get("sweep_key", dim)
            xu = ds[dim].attrs.get("units", "")
            ax.set_xlabel(f"{xl} [{xu}]" if xu else xl)
            ax.grid(alpha=0.3, which="both")
        if 1 < len(series) <= 8:
            axes[0].legend(fontsize="x-small")
        for ax in axes[len(metrics):]:
            ax.set_visible(False)
        fig.suptitle(f"{ds.attrs.get('title', '')}: metrics against {ds[dim].attrs.get('sweep_key', dim)}")
        paths[dim] = save(fig, path)
    return paths


def frequency_figures(ds: xr.Dataset, out_dir: Path, overwrite: bool) -> dict[str, Path]:
    """A modes sweep: frequencies (and decay rates) against each swept dimension.

    One :func:`catenaria.figures.frequency_sweep` per swept dimension and
    combination of the other dimensions (``frequencies_<dim>[_<k>].png``).
    """
    from ..figures import frequency_sweep, save

    along_points = ds.attrs.get("sweep_layout") == "points"
    paths = {}
    for dim, x, ticks, series in _plot_axes(ds):
        along = "point" if along_points else dim
        key = ds[dim].attrs.get("sweep_key", dim)
        for k, (label, sel) in enumerate(series):
            sub = ds.isel(sel)
            points = [sub.isel({along: i}) for i in range(sub.sizes[along])]
            points[0] = points[0].assign_attrs(title=ds.attrs.get("title", "") + (f" ({label})" if label else ""))
            fig = frequency_sweep(points, x, key, n=ds.sizes["mode"], units=ds[dim].attrs.get("units", ""))
            _x_axis(fig.axes[0], x, ticks)
            name = f"frequencies_{dim}" + (f"_{k}" if len(series) > 1 else "")
            paths[name] = save(fig, check_writable(out_dir / f"{name}.png", overwrite))
    return paths


def is_sweep_file(path: str | Path) -> bool:
    """Whether ``path`` is a netCDF file written by a sweep (``kind = "sweep"``)."""
    try:
        with xr.open_dataset(path, engine="netcdf4", decode_times=False) as ds:
            return ds.attrs.get("kind") == "sweep"
    except Exception:  # not netCDF: the caller's own checks report it
        return False


#: the per-point variables every sweep dataset holds (over the swept dimensions)
SWEEP_VARIABLES = ("status", "message", "id")


def check_sweep(ds: xr.Dataset, where: str = "sweep") -> None:
    """Check that a sweep dataset holds its per-point variables, all over the same dimensions.

    Raises
    ------
    CaseError
        A variable is missing or its dimensions differ from ``status``'s.
    """
    missing = [v for v in SWEEP_VARIABLES if v not in ds.variables]
    if missing:
        raise CaseError(f"{where} is damaged or incomplete: missing {', '.join(missing)} (every sweep.nc has "
                        f"{', '.join(SWEEP_VARIABLES)} per point)")
    dims = ds["status"].dims
    wrong = [f"{v} over {ds[v].dims}" for v in SWEEP_VARIABLES[1:] if ds[v].dims != dims]
    if wrong or not dims:
        raise CaseError(f"{where} is damaged: {', '.join(wrong) or 'status has no dimension'} "
                        f"(expected every per-point variable over {dims})")
    swept = tuple(_dims(ds))
    layout = ds.attrs.get("sweep_layout")
    if swept != dims or layout not in ("grid", "points"):
        raise CaseError(f"{where} is damaged: its attributes say {layout!r} over {swept}, its status is over {dims}")
    keys = [k for k in str(ds.attrs.get("sweep_keys", "")).split("\n") if k]
    # the swept values: one variable per key over the points, or one coordinate per grid dimension
    needed = {dim_name(k): dims[0] for k in keys} if layout == "points" else {d: d for d in dims}
    for name, first in needed.items():
        if name not in ds.variables or ds[name].dims[:1] != (first,):
            raise CaseError(f"{where} is damaged: the swept values {name!r} are missing or not over {first!r}")
    if "mode" in ds.dims:  # a modes sweep: its tables and figures read the mode variables of every point
        missing = [v for v in MODE_TABLES if v not in ds.variables]
        wrong = [f"{v} over {ds[v].dims}" for v in MODE_TABLES if v in ds.variables
                 and ds[v].dims != (*dims, "mode")]
        if missing or wrong:
            raise CaseError(f"{where} is damaged: " + ", ".join([f"missing {v}" for v in missing] + wrong)
                            + f" (a modes sweep holds {', '.join(MODE_TABLES)} over {(*dims, 'mode')})")


def write_sweep_report(sweep: str | Path | xr.Dataset, out_dir: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``summary.md`` and the metric figures of a sweep.

    Parameters
    ----------
    sweep : path-like or xarray.Dataset
        ``sweep.nc`` or the dataset :func:`catenaria.sweep` returned.
    out_dir : path-like
        Directory (created if missing).
    overwrite : bool
        Replace existing files; otherwise an existing one is an error.

    Returns
    -------
    Path
        The summary.
    """
    from ..paths import make_directory

    if isinstance(sweep, xr.Dataset):
        ds = sweep
    else:
        try:
            with xr.open_dataset(sweep, engine="netcdf4", decode_times=False) as f:
                ds = f.load()
        except Exception as err:  # noqa: BLE001 - netCDF4 raises OSError, RuntimeError, AttributeError; xarray ValueError
            raise CaseError(f"sweep file {str(sweep)!r} is not a readable netCDF file ({err})") from None
        if ds.attrs.get("kind") != "sweep":
            raise CaseError(f"{str(sweep)!r} is not a sweep file (kind = {ds.attrs.get('kind')!r})")
    check_sweep(ds, f"sweep file {str(sweep)!r}" if not isinstance(sweep, xr.Dataset) else "sweep")
    out_dir = make_directory(out_dir, "report directory")  # after the input: a damaged file leaves nothing
    summary = check_writable(out_dir / "summary.md", overwrite)
    figures = frequency_figures(ds, out_dir, overwrite) if "mode" in ds.dims else metric_figures(ds, out_dir, overwrite)
    summary.write_text(summary_text(ds, figures) + "\n", encoding="utf-8")
    return summary


__all__ = ["PARAM_UNITS", "combine", "dim_name", "frequency_figures", "is_sweep_file", "observed_orders", "summary_text",
           "write_dataset", "write_sweep_report"]
