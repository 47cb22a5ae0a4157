#!/usr/bin/env python3
"""Relaxation report of one run file: figures and a Markdown summary.

A thin command line over :func:`catenaria.report.write_report` (the same
options as ``catenaria report``)::

    python postprocess/relaxation_report.py out/demo.nc -o out/demo_report
    python postprocess/relaxation_report.py out/demo.nc --tolerance 1e-8 --no-animation --overwrite

Exit codes as ``catenaria``: 0 ok, 2 bad input, 3 no equilibrium.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from catenaria.errors import CatenariaError
from catenaria.report import add_arguments, report_from_args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the script; returns the exit code."""
    parser = argparse.ArgumentParser(
        description="Write the relaxation report (figures + summary.md) of a catenaria run file.")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        summary = report_from_args(args)
    except CatenariaError as err:
        print(f"relaxation_report: error: {err}", file=sys.stderr)
        return err.exit_code
    print(f"report of {args.run} -> {summary}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
