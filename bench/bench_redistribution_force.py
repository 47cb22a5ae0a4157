"""Redistribution wire with a force end from the default start: does every point of a grid settle?

Issue 20, item 7: the default straight start hung the wire down while the end force pushed up along it,
so the whole wire started in compression and IDA's step collapsed. This script runs the grid

* damping.internal: the default (internal_ratio 0.3) and the absolute values 0.1, 0.2, 0.3;
* mesh.segments N in {50, 100, 200, 400};
* SE near (1.2x) and far (5x) above the static existence threshold of each force;
* end forces in several directions (up and sideways, mostly sideways, up-left, down),

each from the default initial shape until it settles (run.stop_when_settled), and prints one line per
point (status, settle time, steps, wall time) and the count by status.

Usage::

    PYTHONPATH=src python bench/bench_redistribution_force.py [--quick] [--segments 50 100 ...]
"""

from __future__ import annotations

import argparse
import collections
import itertools
import time

FORCES = ([0.05, 0.4], [0.08, 0.35], [0.3, 0.1], [-0.2, 0.3], [0.1, -0.3])
DAMPING = (None, 0.1, 0.2, 0.3)
SEGMENTS = (50, 100, 200, 400)
SE_FACTORS = (1.2, 5.0)


def case_of(force, se_factor, segments, internal, t_end=200.0):
    from catenaria.case import load_case
    from catenaria.statics import threshold

    data = {"title": "redistribution, force end, default start",
            "string": {"model": "redistribution", "length": 1.0, "density": 1.0, "stiffness": 1.0},
            "gravity": {"g": 1.0},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "force", "force": list(force)}},
            "mesh": {"segments": segments},
            "run": {"t_end": t_end, "output_interval": 0.5, "stop_when_settled": True}}
    if internal is not None:
        data["damping"] = {"internal": internal}
    thr = float(threshold(load_case(data)))
    data["string"]["stiffness"] = se_factor * thr
    return load_case(data), thr


def run_point(force, se_factor, segments, internal):
    from catenaria.errors import CatenariaError
    from catenaria.integrate import simulate

    case, thr = case_of(force, se_factor, segments, internal)
    t0 = time.perf_counter()
    try:
        res = simulate(case, None, progress=False)
        status, detail = res.status, f"t_settle={res.settle_time if res.settle_time is not None else float('nan'):.4g}"
        steps = res.stats.get("solver_steps", 0)
    except CatenariaError as err:
        status, detail, steps = type(err).__name__, str(err)[:120], -1
    return status, detail, steps, time.perf_counter() - t0, case.string.stiffness, thr


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--segments", type=int, nargs="+", default=list(SEGMENTS))
    p.add_argument("--quick", action="store_true", help="two forces, default and 0.2 damping")
    args = p.parse_args()
    forces = FORCES[:2] if args.quick else FORCES
    damping = (None, 0.2) if args.quick else DAMPING
    counts = collections.Counter()
    for n, internal, force, k in itertools.product(args.segments, damping, forces, SE_FACTORS):
        status, detail, steps, wall, se, thr = run_point(force, k, n, internal)
        counts[status] += 1
        label = "default" if internal is None else f"{internal:g}"
        print(f"N={n:<4} internal={label:<7} force={force!s:<13} SE={se:<8.4g} ({k:g} x threshold {thr:.4g}): "
              f"{status:<9} {detail:<22} steps={steps:<7} wall={wall:.1f}s", flush=True)
    print("by status:", dict(counts))


if __name__ == "__main__":
    main()
