#!/usr/bin/env python3
"""Wall time of a sweep on 1 and on 2 local worker processes, run alternately; prints the speed-up.

    python bench/bench_sweep.py                                   # cases/sweeps/settle_drag.toml (24 points)
    python bench/bench_sweep.py --sweep cases/sweeps/sag_stiffness.toml --repeat 3

Each repetition is a fresh ``catenaria sweep`` process (cluster start, worker
imports, the points, the combined dataset and figures: what a user waits for),
so the ratio includes the fixed costs; the per-point solver wall time summed
from ``sweep.nc`` is printed too.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import xarray as xr

ROOT = Path(__file__).resolve().parents[1]


def one(sweep: Path, workers: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, "-m", "catenaria.cli", "sweep", str(sweep), "-o", str(out),
               "--workers", str(workers), "--quiet"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        with xr.open_dataset(out / "sweep.nc") as ds:
            solver = float(ds["solver_wall_time"].sum())
    return wall, solver


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sweep", type=Path, default=ROOT / "cases" / "sweeps" / "settle_drag.toml")
    p.add_argument("--repeat", type=int, default=1)
    args = p.parse_args()
    walls: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(args.repeat):
        for w in (1, 2):
            wall, solver = one(args.sweep, w)
            walls[w].append(wall)
            print(f"workers = {w}: wall {wall:.2f} s (solver wall summed over points {solver:.2f} s)", flush=True)
    m1, m2 = statistics.median(walls[1]), statistics.median(walls[2])
    print(f"median wall: 1 worker {m1:.2f} s, 2 workers {m2:.2f} s, speed-up {m1 / m2:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
