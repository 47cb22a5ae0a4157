#!/usr/bin/env python
"""Benchmark: one residual and one Jacobian call, numpy reference vs compiled kernels; compile/cache cost.

Not a test: it asserts nothing, it prints tables.

Part 1  median CPU microseconds of one ``Chain.residual`` and one
        ``Chain.jacobian_values`` call, numpy vs compiled, side by side in one
        process, on the same state, for the elastic and the redistribution
        model (both ends fixed, the case of ``bench_settle.py``) and a spring
        end with a tension table.
Part 2  first-call cost in fresh processes: import (numba, and the kernels'
        load or compile at import), the first residual and the first
        Jacobian, with an empty numba cache (compiles) and then with the
        cache that run wrote (loads). ``NUMBA_CACHE_DIR`` points to a
        temporary directory so the package's own cache is not touched.

Run::

    .venv/bin/python bench/bench_kernels.py                 # N = 200, 800, 3200
    .venv/bin/python bench/bench_kernels.py --sizes 100 400 --no-fresh
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from catenaria.case import load_case
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain

SIZES = (200, 800, 3200)


def make_case(N: int, variant: str, kern: str):
    ends = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}}
    string = {"model": "elastic", "stiffness": 2.0}
    if variant == "redistribution":
        string = {"model": "redistribution", "stiffness": 0.4}
    if variant == "spring+table":
        string = {"model": "elastic", "stiffness": {"table": [[0.0, 0.0], [0.1, 0.15], [0.3, 0.65], [1.0, 3.45]]},
                  "compression": "slack"}
        ends["b"] = {"kind": "spring", "position": [0.5, 0.0], "stiffness": 3.0, "damping": 0.4}
    return load_case({"string": string, "ends": ends, "mesh": {"segments": N}, "run": {"kernels": kern}})


def state(chain: Chain):
    """A sagging, moving state (some segments slack, all rows non-trivial)."""
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 1.0, chain.N + 1)
    r = np.c_[0.5 * s, -0.35 * s * (1 - s)] + 1e-3 * rng.normal(size=(chain.N + 1, 2))
    v = 0.05 * rng.normal(size=r.shape)
    y = chain.layout.pack(r, v, theta=0.01, mu=1e-4)
    return y, rng.normal(size=y.size)


def median_us(fn, batches: int = 15, target: float = 0.01) -> float:
    """Median over batches of the mean process-CPU time of one call (shared machine: not wall)."""
    clock = time.process_time
    fn()
    t0, n = clock(), 0
    while clock() - t0 < 0.005:
        fn()
        n += 1
    reps = max(1, int(target / ((clock() - t0) / n)))
    out = []
    for _ in range(batches):
        t0 = clock()
        for _ in range(reps):
            fn()
        out.append((clock() - t0) / reps)
    return 1e6 * statistics.median(out)


def part1(sizes) -> None:
    print("--- one call, median CPU us (15 batches of ~10 ms), same state, same process " + "-" * 20)
    print(f"{'variant':>15} {'N':>5} {'res numpy':>10} {'res comp':>9} {'ratio':>6} "
          f"{'jac numpy':>10} {'jac comp':>9} {'ratio':>6}")
    for variant in ("elastic", "redistribution", "spring+table"):
        for N in sizes:
            row = {}
            for kern in ("numpy", "compiled"):
                chain = Chain.from_case(make_case(N, variant, kern))
                y, yp = state(chain)
                res = np.empty_like(y)
                row[kern] = (median_us(lambda: chain.residual(0.5, y, yp, res)),
                             median_us(lambda: chain.jacobian_values(0.5, y, 1e3)))
            (rn, jn), (rc, jc) = row["numpy"], row["compiled"]
            print(f"{variant:>15} {N:>5} {rn:>10.1f} {rc:>9.1f} {rn / rc:>6.1f} {jn:>10.1f} {jc:>9.1f} {jn / jc:>6.1f}")
    print()


FRESH = r"""
import json, sys, time, warnings
if sys.argv[3] == "none":  # numba made unimportable: the numpy fallback
    sys.modules["numba"] = None
    warnings.simplefilter("ignore")
t0 = time.perf_counter()
import numpy as np
from catenaria.case import load_case
from catenaria.discretisation.chain import Chain
t1 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
from bench_kernels import make_case, state
chain = Chain.from_case(make_case(200, sys.argv[2], "compiled"))
assert chain.kernels == ("numpy" if sys.argv[3] == "none" else "compiled")
y, yp = state(chain)
res = np.empty_like(y)
t2 = time.perf_counter()
chain.residual(0.5, y, yp, res)
t3 = time.perf_counter()
chain.jacobian_values(0.5, y, 1e3)
t4 = time.perf_counter()
print(json.dumps(dict(imports=t1 - t0, residual=t3 - t2, jacobian=t4 - t3)))
"""


def part2() -> None:
    print("--- first call in a fresh process (wall), N = 200 " + "-" * 47)
    print(f"{'variant':>15} {'cache':>6} {'imports s':>9} {'1st res ms':>10} {'1st jac ms':>10}")
    here = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for variant in ("elastic", "redistribution"):
            for label in ("none", "empty", "warm", "warm"):
                out = subprocess.run([sys.executable, "-c", FRESH, here, variant, label], env=env,
                                     capture_output=True, text=True, check=True)
                m = json.loads(out.stdout.strip().splitlines()[-1])
                print(f"{variant:>15} {label:>6} {m['imports']:>9.3f} {1e3 * m['residual']:>10.2f} "
                      f"{1e3 * m['jacobian']:>10.2f}")
    print("  cache 'none': numba not importable, the chain falls back to numpy (the baseline import time)")
    print("  imports = numpy, catenaria.case and .chain, which imports numba and loads every kernel (compiling")
    print("  them if the cache is empty); all chains share one signature, so the second variant's 'empty' row")
    print("  already finds the cache the first wrote")
    print()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-process compile/cache part")
    args = ap.parse_args(argv)
    if not kernels.AVAILABLE:
        print("numba is not installed: nothing to compare")
        return 1
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    import numba
    print(f"bench_kernels: numba {numba.__version__}, numpy {np.__version__}, load avg {load}")
    print(f"command: {' '.join([os.path.relpath(sys.executable), *sys.argv])}")
    print()
    part1(sorted(args.sizes))
    if not args.no_fresh:
        part2()
    return 0


if __name__ == "__main__":
    sys.exit(main())
