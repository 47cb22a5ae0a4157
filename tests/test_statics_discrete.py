"""The continuum statics of spring ends and tabulated laws against the discrete chain's equilibrium.

The discrete equilibrium (:func:`catenaria.discretisation.static_solve.discrete_static`,
the state a damped run settles in) is independent code (the chain's
residual and Jacobian); it must converge to the statics at second order in
``1/N``.
"""

from __future__ import annotations

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.statics import solve_static

ROPE = {"table": [[0.0, 0.0], [0.02, 0.1], [0.05, 0.6], [0.08, 1.6]]}


def make(stiffness, model="elastic", b=None, N=20):
    return load_case({
        "string": {"model": model, "stiffness": stiffness, "length": 1.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": b},
        "mesh": {"segments": N},
    })


@pytest.mark.parametrize("stiffness, model, b", [
    (ROPE, "elastic", {"kind": "fixed", "position": [0.7, 0.2]}),
    (ROPE, "elastic", {"kind": "spring", "position": [0.8, -0.1], "stiffness": 3.0}),
    (ROPE, "elastic", {"kind": "force", "force": [0.3, 0.4]}),
    (2.0, "elastic", {"kind": "spring", "position": [0.6, 0.1], "stiffness": 5.0}),
    (0.4, "redistribution", {"kind": "spring", "position": [0.6, 0.1], "stiffness": 5.0}),
])
def test_discrete_equilibrium_converges_to_the_statics_at_second_order(stiffness, model, b):
    errs, force_errs = [], []
    for N in (10, 20, 40):
        c = make(stiffness, model, b, N)
        ref = solve_static(c)
        disc = discrete_static(c)
        np.testing.assert_array_equal(disc.s, ref.s)
        errs.append(np.abs(disc.position - ref.position).max())
        force_errs.append(np.abs(disc.force_b - ref.force_b).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8), (errs, orders)
    assert errs[-1] < 2e-3
    assert force_errs[-1] < 5e-3
