#!/usr/bin/env python3
"""Many runs at once: vary one case parameter, open the runs as one dataset, plot the relaxation.

Runs (or takes existing) run files that differ in one parameter, opens them
together along a new dimension ``case`` whose coordinate is the varied
parameter (``xarray.open_mfdataset(..., combine="nested", concat_dim="case")``
with a ``preprocess`` that reads the value from each file's ``case``
attribute), computes the relaxation metrics of every case
(:func:`catenaria.analysis.relaxation_metrics`) and plots settle time,
decay rate and final distance to static against the parameter::

    python postprocess/sweep.py                      # 4 stiffnesses, N = 50, a few seconds
    python postprocess/sweep.py --param damping.drag --values 0.5 1 2 4
    python postprocess/sweep.py --case cases/sag/default.toml --set mesh.segments=40
    python postprocess/sweep.py --runs out/a.nc out/b.nc --param string.stiffness

Writes ``OUT/sweep.png``, ``OUT/sweep_paper.png`` (every settled state over
its closed form) and ``OUT/sweep_metrics.nc`` (the metrics over ``case``)
next to the run files.

``open_mfdataset`` needs dask; without it the same preprocess is applied
to each file and the datasets are joined with ``xarray.concat`` (identical
result, loaded eagerly).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

from catenaria.analysis import relaxation_metrics
from catenaria.case import load_case
from catenaria.errors import CaseError, CatenariaError
from catenaria.figures import paper_panels, save
from catenaria.integrate import simulate
from catenaria.output import case_of, open_output

#: the default sweep: the settling sag of the analysis tests on a finer mesh
DEFAULT_CASE: dict[str, Any] = {
    "title": "sag sweep",
    "string": {"stiffness": 2.0},
    "mesh": {"segments": 50},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
    "initial": {"shape": "parabola"},
    "run": {"t_end": 40.0, "output_interval": 0.1, "stop_when_settled": True},
}
DEFAULT_PARAM = "string.stiffness"
DEFAULT_VALUES = (1.5, 3.0, 6.0, 12.0)

#: units of the parameters one is likely to sweep (the case file holds bare numbers)
PARAM_UNITS = {
    "string.stiffness": "N", "string.length": "m", "string.density": "kg m-1", "gravity.g": "m s-2",
    "damping.drag": "s-1", "damping.internal": "s", "damping.transverse": "N s", "mesh.segments": "1",
}


def parameter_of(ds: xr.Dataset, param: str) -> float:
    """The value of the dotted case key ``param`` recorded in a file's ``case`` attribute."""
    node: Any = case_of(ds).to_dict()
    for part in param.split("."):
        if not isinstance(node, dict) or part not in node:
            raise CaseError(f"--param {param!r}: the case has no such key")
        node = node[part]
    try:
        return float(node)
    except (TypeError, ValueError):
        raise CaseError(f"--param {param!r}: value {node!r} is not a number") from None


def make_preprocess(param: str):
    """A ``preprocess`` for open_mfdataset giving each file its ``case`` coordinate.

    The per-file global attributes that differ between runs (the case text,
    status, the solver's settle time) become coordinates along ``case``,
    since concatenation keeps only one set of global attributes.
    """
    def preprocess(ds: xr.Dataset) -> xr.Dataset:
        value = parameter_of(ds, param)
        ds = ds.expand_dims(case=[value])
        ds["case"].attrs.update(long_name=param, units=PARAM_UNITS.get(param, ""))
        return ds.assign_coords(
            case_text=("case", [str(ds.attrs["case"])], {"long_name": "resolved case (TOML)"}),
            status=("case", [str(ds.attrs.get("status", ""))], {"long_name": "run status"}),
            solver_settle_time=("case", [float(ds.attrs.get("settle_time", math.nan))],
                                {"units": "s", "long_name": "settle time by the solver's criterion"}),
        )
    return preprocess


def open_sweep(paths: Sequence[Path], param: str) -> xr.Dataset:
    """The run files as one dataset along ``case`` (the varied parameter), sorted by it.

    Runs that stop at different times are joined on the union of their
    output times; a run's missing times are NaN.
    """
    pre = make_preprocess(param)
    opts = dict(combine="nested", concat_dim="case", join="outer", data_vars="all", coords="different",
                compat="equals", combine_attrs="drop_conflicts")
    if importlib.util.find_spec("dask") is not None:  # open_mfdataset's chunk manager
        ds = xr.open_mfdataset([str(p) for p in paths], preprocess=pre, engine="netcdf4",
                               decode_times=False, **opts)
    else:
        parts = []
        for p in paths:
            with open_output(p) as one:
                parts.append(pre(one.load()))
        ds = xr.concat(parts, dim="case", **{k: v for k, v in opts.items() if k not in ("combine", "concat_dim")})
    return ds.sortby("case")


def case_run(sweep: xr.Dataset, i: int) -> xr.Dataset:
    """Case ``i`` of a sweep as a stand-alone run dataset (its own times and attributes)."""
    one = sweep.isel(case=i).dropna("time", how="all", subset=["kinetic"]).load()
    attrs = dict(sweep.attrs)
    attrs.update(kind="run", case=str(one["case_text"].values), status=str(one["status"].values),
                 settle_time=float(one["solver_settle_time"]))
    return one.drop_vars(["case", "case_text", "status", "solver_settle_time"]).assign_attrs(attrs)


def sweep_metrics(sweep: xr.Dataset, tolerance: float | None = None) -> xr.Dataset:
    """:func:`relaxation_metrics` of every case, along ``case``."""
    rows = [relaxation_metrics(case_run(sweep, i), tolerance=tolerance) for i in range(sweep.sizes["case"])]
    out = xr.concat(rows, dim=sweep["case"].drop_vars(["case_text", "status", "solver_settle_time"]),
                    combine_attrs="drop_conflicts")
    out["solver_settle_time"] = sweep["solver_settle_time"].reset_coords(drop=True)
    return out


def plot_sweep(metrics: xr.Dataset, path: Path) -> Path:
    """Settle time, decay rates and final distance against the varied parameter."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    p = metrics["case"]
    xl = f"{p.attrs.get('long_name', 'parameter')} [{p.attrs.get('units', '')}]"
    fig = Figure(figsize=(13.0, 4.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    a1, a2, a3 = fig.subplots(1, 3)
    a1.plot(p, metrics["settle_time"], "o-",
            label=f"distance < {metrics.attrs.get('tolerance', float('nan')):.2g} m")
    a1.plot(p, metrics["solver_settle_time"], "s--", label="solver criterion")
    a1.set_ylabel("settle time [s]")
    a1.set_title("settle time", fontsize="medium")
    a1.legend(fontsize="small")
    a2.errorbar(p, metrics["distance_decay_rate"], yerr=metrics["distance_decay_rate_uncertainty"],
                fmt="o-", capsize=3, label="distance to static")
    a2.errorbar(p, metrics["kinetic_decay_rate"] / 2, yerr=metrics["kinetic_decay_rate_uncertainty"] / 2,
                fmt="s--", capsize=3, label="kinetic energy / 2")
    a2.set_ylabel(f"decay rate [{metrics['distance_decay_rate'].attrs.get('units', '')}]")
    a2.set_title("exponential decay rate (± 1 s.e.)", fontsize="medium")
    a2.legend(fontsize="small")
    a3.semilogy(p, metrics["final_max_distance"], "o-", label="max")
    a3.semilogy(p, metrics["final_rms_distance"], "s--", label="RMS")
    a3.set_ylabel("final distance to the discrete static limit [m]")
    a3.set_title("final distance to static", fontsize="medium")
    a3.legend(fontsize="small")
    values = np.asarray(p, float)
    log_x = values.size > 1 and np.all(values > 0) and values.max() / values.min() >= 4
    for ax in (a1, a2, a3):
        if log_x:  # sweeps usually double the parameter: equal steps on a log axis
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # the default minor labels collide
        ax.set_xticks(values, [f"{v:g}" for v in values])
        ax.set_xlabel(xl)
        ax.grid(alpha=0.3, which="both")
    fig.savefig(path, dpi=100)
    return path


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of this script."""
    p = argparse.ArgumentParser(description="Run (or take) runs varying one parameter; plot their relaxation.")
    p.add_argument("--case", metavar="CASE.toml", help="base case (default: a small settling sag, N = 50)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override of the base case")
    p.add_argument("--param", default=DEFAULT_PARAM, help=f"dotted case key to vary (default {DEFAULT_PARAM})")
    p.add_argument("--values", type=float, nargs="+", default=list(DEFAULT_VALUES),
                   help=f"values of the parameter (default {' '.join(map(str, DEFAULT_VALUES))})")
    p.add_argument("--runs", nargs="+", metavar="RUN.nc", help="take these run files instead of running")
    p.add_argument("-o", "--output", default="out/sweep", metavar="DIR", help="directory (default out/sweep)")
    p.add_argument("--reuse", action="store_true", help="keep run files that already exist instead of rerunning")
    p.add_argument("--overwrite", action="store_true", help="replace existing run files and figures")
    p.add_argument("--tolerance", type=float, help="settle tolerance on the distance to static, m (default 1e-6 l)")
    return p


def run_sweep(args: argparse.Namespace) -> tuple[Path, Path]:
    """Do the sweep described by parsed arguments; returns (figure, metrics file)."""
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    if args.runs:
        paths = [Path(p) for p in args.runs]
    else:
        base = load_case(args.case or DEFAULT_CASE, overrides=list(args.set))
        paths = []
        for value in args.values:
            v: Any = int(value) if args.param == "mesh.segments" else value
            case = base.updated({args.param: v})
            path = out / f"{args.param.replace('.', '_')}_{value:g}.nc"
            if not (args.reuse and path.exists()):
                result = simulate(case, path, overwrite=args.overwrite, progress=False)
                print(f"{args.param} = {value:g}: {result.status}, {result.message} -> {path}")
            paths.append(path)
    sweep = open_sweep(paths, args.param)
    metrics = sweep_metrics(sweep, args.tolerance)
    fig_path = out / "sweep.png"
    paper_path = out / "sweep_paper.png"
    nc_path = out / "sweep_metrics.nc"
    for path in (fig_path, paper_path, nc_path):
        if path.exists() and not args.overwrite:
            raise CaseError(f"{str(path)!r} already exists; pass --overwrite to replace it")
    plot_sweep(metrics, fig_path)
    # the settled states of every case over their closed forms, in one set of panels
    runs = [case_run(sweep, i) for i in range(sweep.sizes["case"])]
    labels = [f"{args.param} = {float(v):g}" for v in sweep["case"].values]
    save(paper_panels(runs, labels), paper_path)
    metrics.to_netcdf(nc_path)
    sweep.close()
    return fig_path, nc_path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        fig_path, nc_path = run_sweep(args)
    except CatenariaError as err:
        print(f"sweep: error: {err}", file=sys.stderr)
        return err.exit_code
    with xr.open_dataset(nc_path) as m:
        for i in range(m.sizes["case"]):
            r = m.isel(case=i)
            print(f"{args.param} = {float(r['case']):g}: settle {float(r['settle_time']):.4g} s, "
                  f"decay {float(r['distance_decay_rate']):.4g} ± {float(r['distance_decay_rate_uncertainty']):.2g} s-1, "
                  f"final distance {float(r['final_max_distance']):.3e} m")
    print(f"-> {fig_path}, {fig_path.with_name('sweep_paper.png')}, {nc_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
