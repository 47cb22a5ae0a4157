#!/usr/bin/env python
"""Benchmark: what the surfaces' rows cost, side by side in one process.

Not a test: it prints a table. Per N, the median time of one residual and
of one Jacobian (compiled kernels) of the wire on a sphere
(``cases/contact/sphere_wire.toml``, both models) with its surface and of
the same chain without it (the ratio is the price of the ``nu, eta`` rows
and their blocks), and the wall time and IDA steps of the case's run.

Run::

    .venv/bin/python bench/bench_surfaces.py                  # N = 16, 64, 256; 200 calls
    .venv/bin/python bench/bench_surfaces.py --sizes 16 --calls 50
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import catenaria as cat
from catenaria.discretisation.chain import Chain
from catenaria.initial import initial_positions

CASE = Path(__file__).resolve().parents[1] / "cases" / "contact" / "sphere_wire.toml"


def _per_call(chain: Chain, y: np.ndarray, calls: int) -> tuple[float, float]:
    yp, res = np.zeros_like(y), np.zeros_like(y)
    times_r, times_j = [], []
    for _ in range(calls):
        t0 = time.perf_counter()
        chain.residual(0.0, y, yp, res)
        t1 = time.perf_counter()
        chain.jacobian_blocks(0.0, y, 10.0)
        times_r.append(t1 - t0)
        times_j.append(time.perf_counter() - t1)
    return statistics.median(times_r), statistics.median(times_j)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    print(f"{'model':>15} {'N':>5} {'res (us)':>9} {'res w/o':>8} {'ratio':>6} {'jac (us)':>9} {'jac w/o':>8} "
          f"{'ratio':>6} {'steps':>6} {'wall (s)':>8}")
    for model in ("elastic", "redistribution"):
        for N in args.sizes:
            case = cat.load_case(CASE, {"mesh.segments": N, "string.model": model})
            bare = case.model_copy(update={"surfaces": []})
            on = Chain.from_case(case, surfaces=True)
            off = Chain.from_case(bare)
            y_on, _ = on.consistent_state(0.0, *initial_positions(case, on.mesh)[:2])
            lay_on, lay_off = on.layout, off.layout
            y_off = np.zeros(lay_off.size)
            # the same state without the surface slots
            y_off.reshape(lay_off.nodes, -1)[:] = y_on.reshape(lay_on.nodes, -1)[:, :lay_off.per_node]
            r_on, j_on = _per_call(on, y_on, args.calls)
            r_off, j_off = _per_call(off, y_off, args.calls)
            t0 = time.perf_counter()
            result = cat.simulate(case, None, progress=False)
            wall = time.perf_counter() - t0
            print(f"{model:>15} {N:>5} {r_on * 1e6:9.1f} {r_off * 1e6:8.1f} {r_on / r_off:6.2f} {j_on * 1e6:9.1f} "
                  f"{j_off * 1e6:8.1f} {j_on / j_off:6.2f} {result.stats['solver_steps']:>6} {wall:8.2f}")


if __name__ == "__main__":
    main()
