#!/usr/bin/env python3
"""Relaxation report of one run file: figures and a Markdown summary.

A thin command line over :func:`catenaria.report.write_report`::

    python postprocess/relaxation_report.py out/demo.nc -o out/demo_report
    python postprocess/relaxation_report.py out/demo.nc --tolerance 1e-8 --no-animation --overwrite

Exit codes as ``catenaria``: 0 ok, 2 bad input, 3 no equilibrium.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from catenaria.errors import CatenariaError
from catenaria.report import write_report


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of this script."""
    p = argparse.ArgumentParser(description="Write the relaxation report (figures + summary.md) of a run file.")
    p.add_argument("run", metavar="RUN.nc", help="catenaria run output")
    p.add_argument("-o", "--output", metavar="DIR", help="report directory (default: RUN_report next to RUN.nc)")
    p.add_argument("--tolerance", type=float, metavar="TOL",
                   help="settle tolerance on the largest node distance to static, m (default 1e-6 l)")
    p.add_argument("--static", choices=("discrete", "closed_form"), default="discrete",
                   help="static reference: the discrete chain's equilibrium (default) or the closed form")
    p.add_argument("--variable", help="node variable of the frequency fit (default: the component that moves most)")
    p.add_argument("--s", type=float, nargs="+", metavar="S",
                   help="arc length(s) of the node(s) of the frequency fit (default: the node that moves most)")
    p.add_argument("--no-animation", action="store_true", help="skip animation.gif")
    p.add_argument("--overwrite", action="store_true", help="replace existing report files")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the script; returns the exit code."""
    args = build_parser().parse_args(argv)
    run = Path(args.run)
    out = Path(args.output) if args.output else run.with_name(f"{run.stem}_report")
    try:
        summary = write_report(run, out, tolerance=args.tolerance, static=args.static, variable=args.variable,
                               s=args.s, animation=not args.no_animation, overwrite=args.overwrite)
    except CatenariaError as err:
        print(f"relaxation_report: error: {err}", file=sys.stderr)
        return err.exit_code
    print(f"report of {run} -> {summary}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
