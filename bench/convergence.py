#!/usr/bin/env python3
"""Convergence table: damped runs of the paper's configurations vs their closed forms.

For each configuration (figures 3-8 at a mid-sweep stiffness; the end-force
ones also with the paper's Fx = 0.01) and N = 50, 100, 200 (``--sizes``):
settle time, steps, wall seconds, the max node distance of the settled state
to the closed form (/ l), the same for the direct discrete static solve,
their difference, and the observed order log2(e_N / e_2N).

    .venv/bin/python bench/convergence.py            # about a minute
    .venv/bin/python bench/convergence.py --sizes 100 200 400

The hanging configurations (3, 6) are exact in the chain (closed form
quadratic in s): their errors are round-off, no order is observable.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import catenaria as cat

FIXED_A = {"kind": "fixed", "position": [0.0, 0.0]}
CONFIGS = {
    "fig3 elastic hanging": ("elastic", 1.2, {"kind": "free"}, {"shape": "straight", "direction": [1.0, -1.0]}),
    "fig4 elastic both fixed": ("elastic", 1.5, {"kind": "fixed", "position": [0.5, 0.0]}, {"shape": "parabola"}),
    "fig5 elastic end force Fx=0.1": ("elastic", 0.8, {"kind": "force", "force": [0.1, 0.4]},
                                      {"shape": "straight", "direction": [0.3, -1.0]}),
    "fig5 elastic end force Fx=0.01": ("elastic", 0.8, {"kind": "force", "force": [0.01, 0.4]},
                                       {"shape": "straight", "direction": [0.3, -1.0]}),
    "fig6 redistribution hanging": ("redistribution", 1.2, {"kind": "free"},
                                    {"shape": "straight", "direction": [1.0, -1.0]}),
    "fig7 redistribution both fixed": ("redistribution", 0.4, {"kind": "fixed", "position": [0.5, 0.0]},
                                       {"shape": "parabola"}),
    "fig8 redistribution end force Fx=0.1": ("redistribution", 0.8, {"kind": "force", "force": [0.1, 0.4]},
                                             {"shape": "straight", "direction": [0.3, -1.0]}),
    "fig4 elastic both fixed, curvature mesh": ("elastic", 1.5, {"kind": "fixed", "position": [0.5, 0.0]},
                                                {"shape": "parabola"}, "curvature"),
    "fig5 Fx=0.01, curvature mesh": ("elastic", 0.8, {"kind": "force", "force": [0.01, 0.4]},
                                     {"shape": "straight", "direction": [0.3, -1.0]}, "curvature"),
    "fig8 Fx=0.01, curvature mesh": ("redistribution", 0.8, {"kind": "force", "force": [0.01, 0.4]},
                                     {"shape": "straight", "direction": [0.3, -1.0]}, "curvature"),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    args = ap.parse_args(argv)
    print(f"command: {' '.join([sys.executable, *sys.argv])}")
    print(f"{'configuration':42s} {'N':>5s} {'settled t':>9s} {'steps':>6s} {'wall s':>7s} "
          f"{'run-closed':>11s} {'discr-closed':>12s} {'run-discr':>10s} {'order':>6s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, (model, SE, end_b, initial, *spacing) in CONFIGS.items():
            errors = []
            for N in args.sizes:
                case = cat.load_case({
                    "string": {"model": model, "stiffness": SE}, "ends": {"a": FIXED_A, "b": end_b},
                    "mesh": {"segments": N, "spacing": (spacing or ["uniform"])[0]}, "initial": initial,
                    "run": {"t_end": 300.0, "output_interval": 0.5, "stop_when_settled": True},
                })
                w = time.perf_counter()
                result = cat.simulate(case, Path(tmp) / f"{N}.nc", overwrite=True, progress=False)
                wall = time.perf_counter() - w
                ds = result.dataset()
                final = np.column_stack([ds.x.isel(time=-1).values, ds.z.isel(time=-1).values])
                exact = cat.solve_static(case).position
                direct = cat.discrete_static(case).position
                err = float(np.max(np.linalg.norm(final - exact, axis=1))) / case.string.length
                derr = float(np.max(np.linalg.norm(direct - exact, axis=1))) / case.string.length
                rd = float(np.max(np.abs(final - direct))) / case.string.length
                order = f"{np.log2(errors[-1] / err):6.3f}" if errors and err > 1e-9 else "     -"
                errors.append(err)
                settled = f"{result.settle_time:9.4g}" if result.settled else f"{'no':>9s}"
                print(f"{name:42s} {N:5d} {settled} {result.stats['solver_steps']:6d} {wall:7.2f} "
                      f"{err:11.3e} {derr:12.3e} {rd:10.2e} {order}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
