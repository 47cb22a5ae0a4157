#!/usr/bin/env python
"""Benchmark: the mooring line on the seabed (cases/contact/mooring_moving_fairlead.toml) against N.

Not a test: it prints a table. Per N: IDA steps, median wall time of
``simulate`` over the repeats (one process, after a warm-up), the settle
time, and the settled state's distance to the closed-form catenary on the
seabed at the final fairlead (max over nodes) with the touchdown point's
error (the discrete touchdown is a node: within a segment length h).

Run::

    .venv/bin/python bench/bench_seabed.py                 # N = 50, 100, 200, 400; 3 repeats
    .venv/bin/python bench/bench_seabed.py --sizes 50 100 --repeats 1
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import catenaria as cat

CASE = Path(__file__).resolve().parents[1] / "cases" / "contact" / "mooring_moving_fairlead.toml"


def run(N: int) -> tuple[float, dict]:
    case = cat.load_case(CASE, {"mesh.segments": N})
    t0 = time.perf_counter()
    result = cat.simulate(case, None, progress=False)
    wall = time.perf_counter() - t0
    ds = result.dataset()
    final = cat.solve_static(case.at_time(float(ds.time[-1])), ds.s.values)
    r = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
    return wall, {
        "steps": int(ds.attrs["solver_steps"]),
        "settled": float(ds.attrs["settle_time"]) if int(ds.attrs["settled"]) else float("nan"),
        "distance": float(np.max(np.linalg.norm(r - final.position, axis=1))),
        "touchdown_error": float(ds.touchdown_s.isel(time=-1)) - final.extra["touchdown_s"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200, 400])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    run(args.sizes[0])  # warm-up: kernels loaded, caches filled
    print(f"mooring line on the seabed, fairlead pulled 6 m out ({CASE.name}); medians of {args.repeats}")
    print(f"{'N':>6} {'steps':>7} {'wall s':>8} {'settle t':>9} {'max dist m':>11} {'touchdown err m':>16} {'h m':>6}")
    walls = []
    for N in args.sizes:
        times, info = [], {}
        for _ in range(args.repeats):
            wall, info = run(N)
            times.append(wall)
        walls.append(statistics.median(times))
        print(f"{N:>6} {info['steps']:>7} {walls[-1]:>8.3f} {info['settled']:>9.4g} {info['distance']:>11.3e} "
              f"{info['touchdown_error']:>16.3f} {100.0 / N:>6.3f}")
    if len(args.sizes) > 1:
        slope = np.polyfit(np.log(args.sizes), np.log(walls), 1)[0]
        print(f"wall ~ N^{slope:.2f} (least squares over N)")


if __name__ == "__main__":
    main()
