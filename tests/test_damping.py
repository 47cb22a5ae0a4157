"""Damping defaults scale with the case: a 1 m thread and a 100 m line with the same dimensionless
groups move identically in scaled units; absolute keys are used as given; both at once is an error."""

from __future__ import annotations

import math

import numpy as np
import pytest

import catenaria as cat
from catenaria.physics.damping import resolve_damping


def _line(length: float, g: float, density: float, stiffness_ratio: float, N: int = 20, **damping) -> cat.Case:
    """Both ends fixed at the same height, chord 0.5 l, SE = stiffness_ratio * w l."""
    T = math.sqrt(length / g)
    return cat.load_case({
        "string": {"length": length, "density": density, "stiffness": stiffness_ratio * density * g * length},
        "gravity": {"g": g},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                 "b": {"kind": "fixed", "position": [0.5 * length, 0.0]}},
        "mesh": {"segments": N},
        "damping": damping,
        "initial": {"shape": "parabola"},
        "run": {"t_end": 6.0 * T, "output_interval": 0.5 * T},
    })


def test_default_damping_is_the_same_for_a_thread_and_a_mooring_line():
    thread = _line(1.0, 1.0, 1.0, 2.0)
    mooring = _line(100.0, 9.81, 500.0 / 9.81, 2.0)
    runs = [cat.simulate(c, None, progress=False).dataset() for c in (thread, mooring)]
    scaled = [(ds.x.values / c.string.length, ds.z.values / c.string.length) for ds, c in zip(runs, (thread, mooring))]
    assert runs[0].sizes["time"] == runs[1].sizes["time"] == 13
    # in units of l and sqrt(l / g) the two runs are one dimensionless problem (to the solver's tolerance)
    assert np.max(np.abs(scaled[0][0] - scaled[1][0])) < 1e-5
    assert np.max(np.abs(scaled[0][1] - scaled[1][1])) < 1e-5
    # and it is a damped motion, not a trivial one: the line moved by more than that
    assert np.max(np.abs(scaled[0][1][-1] - scaled[0][1][0])) > 1e-2


def test_relative_keys_resolve_to_the_case_scales():
    case = _line(100.0, 9.81, 50.0, 2.0, drag_rate=1.5, internal_ratio=0.5, transverse_ratio=0.1)
    d = resolve_damping(case)
    T = math.sqrt(100.0 / 9.81)
    omega_1 = math.pi * math.sqrt(case.string.stiffness / 50.0) / 100.0  # lowest axial mode, fixed ends
    assert d.drag == pytest.approx(1.5 / T, rel=1e-14)
    assert d.internal * omega_1 / 2 == pytest.approx(0.5, rel=1e-14)  # damping ratio of that mode
    assert d.transverse == pytest.approx(0.1 * T, rel=1e-14)


def test_absolute_keys_are_used_as_given():
    d = resolve_damping(_line(100.0, 9.81, 50.0, 2.0, drag=0.7, internal=0.3, transverse=0.1))
    assert (d.drag, d.internal, d.transverse) == (0.7, 0.3, 0.1)


@pytest.mark.parametrize("absolute, relative", [("drag", "drag_rate"), ("internal", "internal_ratio"),
                                                ("transverse", "transverse_ratio")])
def test_absolute_and_relative_together_is_an_error(absolute, relative):
    with pytest.raises(cat.CaseError, match=f"damping: give either '{absolute}'.*'{relative}'.*not both"):
        _line(1.0, 1.0, 1.0, 2.0, **{absolute: 0.1, relative: 0.1})


def test_negative_relative_key_names_the_field():
    with pytest.raises(cat.CaseError, match="damping.drag_rate = -1"):
        _line(1.0, 1.0, 1.0, 2.0, drag_rate=-1.0)
