#!/usr/bin/env python3
"""Vary one case parameter, plot the relaxation against it (a one-key :func:`catenaria.sweep`).

Runs the points with :func:`catenaria.sweep` (a dask LocalCluster; the
run files, ``sweep.nc`` and ``summary.md`` land in ``OUT``), then plots
settle time, decay rate and final distance to static against the
parameter, and every settled state over its closed form::

    python postprocess/sweep.py                      # 4 stiffnesses, N = 50, a few seconds
    python postprocess/sweep.py --param damping.drag --values 0.5 1 2 4
    python postprocess/sweep.py --case cases/sag/default.toml --set mesh.segments=40

Writes ``OUT/sweep.png``, ``OUT/sweep_paper.png`` (every settled state over
its closed form) and ``OUT/sweep_metrics.nc`` (the metrics over ``case``)
next to the sweep's own outputs. For grids of several keys, explicit
points, clusters and resuming use ``catenaria sweep`` itself.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

import catenaria
from catenaria.case import load_case
from catenaria.errors import CatenariaError
from catenaria.figures import paper_panels, save
from catenaria.output import check_writable, open_output
from catenaria.sweeps.assemble import dim_name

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

#: the relaxation figures of the sweep dataset this script plots and keeps
METRICS = ("settle_time", "solver_settle_time", "final_max_distance", "final_rms_distance",
           "distance_decay_rate", "distance_decay_rate_uncertainty", "kinetic_decay_rate",
           "kinetic_decay_rate_uncertainty", "frequency", "frequency_uncertainty", "peak_tension", "status")


def sweep_metrics(sweep: xr.Dataset, param: str) -> xr.Dataset:
    """The relaxation figures of a one-key sweep dataset, along ``case`` (the parameter)."""
    dim = dim_name(param)
    out = sweep[[m for m in METRICS if m in sweep]].rename({dim: "case"})
    out["case"].attrs.update(long_name=param)
    out.attrs = {"tolerance": sweep["settle_time"].attrs.get("tolerance", math.nan), "param": param}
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
    p = argparse.ArgumentParser(description="Run runs varying one parameter; plot their relaxation.")
    p.add_argument("--case", metavar="CASE.toml", help="base case (default: a small settling sag, N = 50)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override of the base case")
    p.add_argument("--param", default=DEFAULT_PARAM, help=f"dotted case key to vary (default {DEFAULT_PARAM})")
    p.add_argument("--values", type=float, nargs="+", default=list(DEFAULT_VALUES),
                   help=f"values of the parameter (default {' '.join(map(str, DEFAULT_VALUES))})")
    p.add_argument("-o", "--output", default="out/sweep", metavar="DIR", help="directory (default out/sweep)")
    p.add_argument("--reuse", action="store_true", help="continue an earlier sweep in DIR (its complete runs are kept)")
    p.add_argument("--overwrite", action="store_true", help="replace this script's figures and metrics file")
    p.add_argument("--workers", type=int, help="worker processes (default: CPUs)")
    return p


def run_sweep(args: argparse.Namespace) -> tuple[Path, Path]:
    """Do the sweep described by parsed arguments; returns (figure, metrics file)."""
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    fig_path, paper_path, nc_path = out / "sweep.png", out / "sweep_paper.png", out / "sweep_metrics.nc"
    for path in (fig_path, paper_path, nc_path):
        check_writable(path, args.overwrite)
    base = load_case(args.case or DEFAULT_CASE, overrides=list(args.set))
    values = [int(v) if args.param == "mesh.segments" else v for v in args.values]
    sweep = catenaria.sweep(base, {args.param: values}, out, resume=args.reuse, workers=args.workers)
    metrics = sweep_metrics(sweep, args.param)
    plot_sweep(metrics, fig_path)
    # the settled states of every case over their closed forms, in one set of panels
    runs = []
    for pid in sweep["id"].values:
        with open_output(out / "runs" / f"{pid}.nc") as ds:
            runs.append(ds.load())
    labels = [f"{args.param} = {float(v):g}" for v in metrics["case"].values]
    save(paper_panels(runs, labels), paper_path)
    metrics.to_netcdf(nc_path)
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
            print(f"{args.param} = {float(r['case']):g}: {r['status'].values}, settle {float(r['settle_time']):.4g} s, "
                  f"decay {float(r['distance_decay_rate']):.4g} ± {float(r['distance_decay_rate_uncertainty']):.2g} s-1, "
                  f"final distance {float(r['final_max_distance']):.3e} m")
    print(f"-> {fig_path}, {fig_path.with_name('sweep_paper.png')}, {nc_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
