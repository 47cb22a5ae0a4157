"""Settling fires at large N on a stiff line (issue #10): the benchmark mooring line at N = 1600.

Before the settle test's acceleration floor followed the solver's own
tolerance, N >= 800 on this line never settled (the residual force IDA
leaves at rest, ~ atol_v / step, sat above the fixed threshold). The run
starts from the discrete equilibrium swung by 1 cm (lean: no slack
segments) and must stop as settled, at rest, onto the closed form at the
discretisation's O(h^2) level.
"""

import math

import numpy as np
import pytest

import catenaria as cat

L, CHORD, W, G, EA = 100.0, 80.0, 500.0, 9.81, 5e7


@pytest.mark.slow
def test_stiff_mooring_line_settles_at_n_1600():
    N = 1600
    case = cat.load_case({
        "string": {"length": L, "density": W / G, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": G},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [CHORD, 0.0]}},
        "mesh": {"segments": N},
        # the discrete equilibrium swung by 1 cm in its first mode: a relaxation over three decades that
        # keeps every segment taut (strain change ~ 2e-4 < the static strain ~ 5e-4); the slack start's
        # snap-taut transient is the benchmark's business, not this test's
        "initial": {"shape": "static", "perturbation": {"amplitude": [0.0, 0.01], "mode": 1}},
        "run": {"t_end": 300.0, "output_interval": 0.15 * math.sqrt(L / G), "stop_when_settled": True},
    })
    result = cat.simulate(case, None, progress=False)
    assert result.status == "settled", result.message
    ds = result.dataset()
    exact = cat.solve_static(case).position
    final = np.column_stack([ds.x.values[-1], ds.z.values[-1]])
    # O(h^2): 3.5e-6 l at N = 200 (h = 0.5 m) gives 5.5e-8 l at N = 1600
    assert np.max(np.linalg.norm(final - exact, axis=1)) / L <= 1e-7
    # at rest: every node slower than 1e-7 sqrt(g l)
    assert float(np.max(np.hypot(ds.vx.values[-1], ds.vz.values[-1]))) <= 1e-7 * math.sqrt(G * L)


@pytest.mark.parametrize("shift", [0.0, 1e5])
def test_settling_is_translation_invariant(shift):
    """The same line 100 km from the origin settles too, onto the same (shifted) shape.

    Positions there carry round-off eps |r| ~ 2e-11 m, so the segments'
    strains, hence the residual force at rest, are |r| / h times noisier than
    near the origin; a settle floor blind to |r| let this run go to t_end at
    rest (the same happened to the line at N = 3200 near the origin, where
    |r| / h = 2560).
    """
    case = cat.load_case({
        "string": {"length": L, "density": W / G, "stiffness": EA, "compression": "slack"},
        "gravity": {"g": G},
        "ends": {"a": {"kind": "fixed", "position": [shift, 0.0]},
                 "b": {"kind": "fixed", "position": [shift + CHORD, 0.0]}},
        "mesh": {"segments": 100},
        "initial": {"shape": "static", "perturbation": {"amplitude": [0.0, 0.01], "mode": 1}},
        "run": {"t_end": 200.0, "output_interval": 0.15 * math.sqrt(L / G), "stop_when_settled": True},
    })
    result = cat.simulate(case, None, progress=False)
    assert result.status == "settled", result.message
    ds = result.dataset()
    final = np.column_stack([ds.x.values[-1], ds.z.values[-1]])
    # O(h^2) at N = 100: 1.4e-5 l from the closed form, wherever the line hangs
    assert np.max(np.linalg.norm(final - cat.solve_static(case).position, axis=1)) / L <= 2e-5
