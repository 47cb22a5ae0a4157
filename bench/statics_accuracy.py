#!/usr/bin/env python
"""Accuracy of the statics (not a test, not timed: it prints tables of errors).

Part 1  the quadrature solver (a one-segment strain-tension table, i.e. the
        linear law by another route) against the closed forms: max
        difference of the positions over every configuration of
        ``tests/test_statics_general.py`` and three stiffnesses.
Part 2  a spring end of growing stiffness ``k`` against the fixed end: max
        position difference and the rate between decades (1/k: ratio 10).
Part 3  scale invariance: cases scaled by ``lam`` in length and ``mu`` in
        force (1e-6 .. 1e8 each), max relative difference of the scaled-back
        solution from the unit case, over every configuration and model.
Part 4  the example of issue 11 (redistribution, l = 1e8, d = l/2, N = 2).

Run::

    .venv/bin/python bench/statics_accuracy.py
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_statics_general import CONFIGURATIONS, law_case  # noqa: E402
from test_statics_scaling import ISSUE_CASE_DICT, scaled_case  # noqa: E402
from test_statics_spring import fixed_case, spring_case  # noqa: E402

from catenaria.case import load_case  # noqa: E402
from catenaria.errors import CatenariaError  # noqa: E402
from catenaria.statics import solve_static  # noqa: E402


def part1() -> None:
    worst = 0.0
    for SE, config in itertools.product((0.4, 3.0, 200.0), CONFIGURATIONS):
        ref = solve_static(law_case(SE, **config))
        sol = solve_static(law_case({"table": [[0.0, 0.0], [0.5, 0.5 * SE]]}, **config))
        worst = max(worst, float(np.abs(sol.position - ref.position).max()))
    print(f"part 1: quadrature vs closed forms, {3 * len(CONFIGURATIONS)} cases: max |dr| = {worst:.2e} l")


def part2() -> None:
    print("part 2: spring of stiffness k (units w) vs the fixed end")
    for model, SE, anchor in (("elastic", 2.0, (0.5, 0.1)), ("elastic", math.inf, (0.5, 0.1)),
                              ("redistribution", 0.4, (0.5, 0.0))):
        fixed = solve_static(fixed_case(model, SE, anchor))
        errs = [float(np.abs(solve_static(spring_case(model, SE, anchor, k)).position - fixed.position).max())
                for k in (1e3, 1e4, 1e5, 1e6)]
        rates = [f"{a / b:.4f}" for a, b in zip(errs, errs[1:])]
        print(f"  {model:14s} SE = {SE:<5g} errors {', '.join(f'{e:.3e}' for e in errs)}  ratios {rates}")


def part3() -> None:
    scales = [10.0 ** p for p in (-6, -3, 0, 3, 8)]
    geometry = {"hanging": (0.0, 0.0, 0.0), "end_force": (0.3, 0.1, 0.4), "both_fixed": (0.5, 0.2, 0.1),
                "spring": (0.6, 0.1, -0.2)}
    worst, count = 0.0, 0
    for kind, model, dim in itertools.product(geometry, ("elastic", "redistribution", "table"), (2, 3)):
        ref = solve_static(scaled_case(kind, model, 0.8, geometry[kind], 1.0, 1.0, dim))
        f_ref = 1.0 + np.abs(ref.force_b).max()
        for lam, mu in itertools.product(scales, scales):
            sol = solve_static(scaled_case(kind, model, 0.8, geometry[kind], lam, mu, dim))
            err = max(float(np.abs(sol.position / lam - ref.position).max()) / max(1.0, np.abs(ref.position).max()),
                      float(np.abs(sol.force_b / mu - ref.force_b).max()) / f_ref,
                      float(np.abs(sol.tension / mu - ref.tension).max()) / f_ref)
            worst, count = max(worst, err), count + 1
    print(f"part 3: scale invariance, {count} scaled cases (lam, mu in 1e-6..1e8): max relative error {worst:.2e}")


def part4() -> None:
    try:
        sol = solve_static(load_case(ISSUE_CASE_DICT))
        print(f"part 4: issue example: end b at {sol.position[-1]}")
    except CatenariaError as err:
        print(f"part 4: issue example: {type(err).__name__} (exit {err.exit_code}): {err}")


if __name__ == "__main__":
    part1()
    part2()
    part3()
    part4()
