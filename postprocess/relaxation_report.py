#!/usr/bin/env python3
"""Relaxation report of one run file: figures and a Markdown summary.

The same as ``catenaria report`` (this script only forwards to it)::

    python postprocess/relaxation_report.py out/demo.nc -o out/demo_report
    python postprocess/relaxation_report.py out/demo.nc --tolerance 1e-8 --no-animation --overwrite

Exit codes as ``catenaria``: 0 ok, 2 bad input, 3 no equilibrium.
"""

from __future__ import annotations

import sys
from typing import Sequence

from catenaria.cli import main as catenaria_main


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``catenaria report`` with these arguments; returns the exit code."""
    return catenaria_main(["report", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
