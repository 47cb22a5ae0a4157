"""Cost of ``catenaria.modes`` versus N (prints a table; asserts nothing).

    .venv/bin/python bench/bench_modes.py                 # N = 200..3200, count = 10
    .venv/bin/python bench/bench_modes.py --sizes 400 1600 --count 6 --repeats 5

Per N, in one process after a warm-up call: the hanging chain (one end
fixed, SE = 1e3, default damping) in 2-D and 3-D for both models, wall and
CPU time of ``modes()`` (median over repeats), with and without damping
(the damped solve adds one complex shift-invert per mode), and the split
into the static solve + linearisation and the eigen-solves. The time
exponent in N is the least-squares slope of log time against log N.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import catenaria as cat
from catenaria import modal

UNDAMPED = {"drag": 0.0, "internal": 0.0, "transverse": 0.0}


def case(N: int, dim: int, model: str, damped: bool) -> cat.Case:
    data = {
        "string": {"model": model, "stiffness": 1e3},
        "ends": {"a": {"kind": "fixed", "position": [0.0] * dim}, "b": {"kind": "free"}},
        "mesh": {"segments": N},
    }
    if not damped:
        data["damping"] = UNDAMPED
    return cat.load_case(data)


def timed(fn, repeats: int) -> tuple[float, float]:
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[200, 400, 800, 1600, 3200])
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    modal.modes(case(50, 2, "elastic", True), count=4)  # warm-up (imports, ARPACK)
    print(f"{'model':<15} {'dim':>3} {'damped':>6} {'N':>6} {'wall s':>8} {'cpu s':>8} {'linearise s':>11}")
    for model in ("elastic", "redistribution"):
        for dim in (2, 3):
            for damped in (False, True):
                walls = []
                for N in args.sizes:
                    c = case(N, dim, model, damped)
                    wall, cpu = timed(lambda: modal.modes(c, count=args.count), args.repeats)
                    lin, _ = timed(lambda: modal.linearise(c), 1)
                    walls.append(wall)
                    print(f"{model:<15} {dim:>3} {str(damped):>6} {N:>6} {wall:>8.3f} {cpu:>8.3f} {lin:>11.3f}")
                if len(args.sizes) > 1:
                    slope = np.polyfit(np.log(args.sizes), np.log(walls), 1)[0]
                    print(f"{'':<15} time ~ N^{slope:.2f}")


if __name__ == "__main__":
    main()
