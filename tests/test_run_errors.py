"""Runs that cannot start, fail, or stop on an event: clear errors, data kept on disk."""

import math

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.errors import CaseError, EventStop, SolverFailure
from catenaria.integrate import CHORD_MARGIN, simulate

BOTH = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}}


def test_infinite_stiffness_is_rejected_for_runs(tmp_path):
    case = load_case({"string": {"stiffness": "inf"}, "ends": BOTH})
    with pytest.raises(CaseError, match=r"string.stiffness = inf.*finite.*statics"):
        simulate(case, tmp_path / "x.nc", progress=False)
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize("release", [-1.0, 0.0, 200.0])
def test_release_time_outside_the_run(tmp_path, release):
    case = load_case({"ends": {"a": BOTH["a"], "b": {**BOTH["b"], "release_time": release}},
                      "run": {"t_end": 10.0}})
    with pytest.raises(CaseError, match=r"ends.b.release_time.*inside the run"):
        simulate(case, tmp_path / "x.nc", progress=False)


def test_straight_redistribution_wire_shorter_chord_is_rejected(tmp_path):
    case = load_case({"string": {"model": "redistribution"}, "ends": BOTH, "initial": {"shape": "straight"}})
    with pytest.raises(CaseError, match=r"initial.shape = 'straight'.*cannot be built \(rejected\)"):
        simulate(case, tmp_path / "x.nc", progress=False)


def test_perturbed_redistribution_shape_is_rescaled_and_says_so(tmp_path):
    case = load_case({"string": {"model": "redistribution", "stiffness": 0.5}, "ends": BOTH, "mesh": {"segments": 20},
                      "initial": {"shape": "parabola", "perturbation": {"amplitude": [0.0, 0.05]}},
                      "run": {"t_end": 0.5, "output_interval": 0.25}})
    result = simulate(case, tmp_path / "x.nc", progress=False)
    ds = xr.open_dataset(result.path)
    assert "rescaled" in ds.attrs["notes"]
    assert abs(float(ds.length_error[0])) < 1e-12


def test_perturbed_redistribution_wire_as_long_as_its_chord_starts_on_the_chord():
    """A wire exactly as long as the distance of its ends has one shape, the chord: a perturbation cannot be kept.

    The ends one above the other (a spring end: the chord of two fixed ends is
    checked with the case), so that the taut wire hangs along its chord.
    (Found by `make fuzz`: the rescaling searched for a root that the
    round-off of the chord's length had moved below zero.)
    """
    chord = 15.848931924611133  # the fuzz case's ends: their distance rounds to just above their chord
    x, za, zb = -chord, 104.63923296780995, 88.79030104319881
    case = load_case({"string": {"model": "redistribution", "length": chord},
                      "ends": {"a": {"kind": "spring", "position": [x, 0.0, za], "stiffness": 1.0},
                               "b": {"kind": "fixed", "position": [x, 0.0, zb]}},
                      "mesh": {"segments": 3}, "initial": {"perturbation": {"amplitude": [-0.13, 0.0, 0.0]}},
                      "run": {"t_end": 0.5, "output_interval": 0.25}})
    ds = simulate(case, None).dataset()
    assert np.allclose(ds.x.values[0], x, atol=1e-12 * chord)
    assert np.allclose(ds.y.values[0], 0.0, atol=1e-12 * chord)
    assert abs(float(ds.length_error[0])) < 1e-12 * chord


def test_file_shape_with_wrong_length_is_rejected(tmp_path):
    src = load_case({"string": {"stiffness": 1.0}, "ends": BOTH, "mesh": {"segments": 10},
                     "run": {"t_end": 0.5, "output_interval": 0.25}})
    old = simulate(src, tmp_path / "old.nc", progress=False).path  # an elastic run: stretched, length != l
    case = load_case({"string": {"model": "redistribution", "stiffness": 1.0}, "ends": BOTH, "mesh": {"segments": 10},
                      "initial": {"shape": "file", "file": str(old)}})
    with pytest.raises(CaseError, match=r"initial.file.*differs from string.length.*rejected"):
        simulate(case, tmp_path / "x.nc", progress=False)


@pytest.mark.slow
def test_support_pulling_the_chord_past_l_stops_the_run(tmp_path):
    case = load_case({
        "string": {"model": "redistribution", "stiffness": 1.0}, "mesh": {"segments": 20},
        "ends": {"a": BOTH["a"], "b": {**BOTH["b"], "motion": {"type": "ramp", "start": [0.0, 0.0], "end": [1.0, 0.0], "t1": 4.0}}},
        "run": {"t_end": 10.0, "output_interval": 0.1},
    })
    with pytest.raises(EventStop, match=r"chord.*string.length"):
        simulate(case, tmp_path / "pull.nc", progress=False)
    ds = xr.open_dataset(tmp_path / "pull.nc")
    assert ds.attrs["status"] == "event"
    # stopped where the chord reached l (1 - CHORD_MARGIN); b moves from x = 0.5 at speed 0.25
    chord = 1.0 - CHORD_MARGIN
    assert math.isclose(float(ds.time[-1]), (chord - 0.5) / 0.25, abs_tol=1e-6)
    assert math.isclose(float(ds.x.isel(s=-1, time=-1)), chord, abs_tol=1e-7)
    assert float(np.abs(ds.length_error).max()) <= 1e-10


def test_support_too_fast_for_the_solver_fails_cleanly(tmp_path):
    case = load_case({
        "mesh": {"segments": 10}, "ends": {"a": {**BOTH["a"], "motion": {"type": "sine", "amplitude": [0.2, 0.2], "frequency": 5e3}},
                                            "b": BOTH["b"]},
        "run": {"t_end": 10.0, "output_interval": 1.0, "max_num_steps": 200},
    })
    with pytest.raises(SolverFailure, match=r"IDA could not reach the next output time .* steps"):
        simulate(case, tmp_path / "fast.nc", progress=False)
    ds = xr.open_dataset(tmp_path / "fast.nc")
    assert ds.attrs["status"] == "failed" and "max_num_steps" in ds.attrs["status_reason"]
    assert ds.time.size >= 1 and int(ds.attrs["solver_steps"]) > 0


def test_a_kink_at_round_off_of_the_start_is_no_phase_and_a_tiny_gravity_ramp_is_refused():
    """Found by fuzzing: a ramp starting at t0 = 1e-240 made IDA fail ("tstop is behind current t")."""
    import catenaria as cat
    from catenaria.errors import CaseError

    base = {"mesh": {"segments": 8}, "run": {"t_end": 0.5, "output_interval": 0.25},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                     "b": {"kind": "force", "force": {"type": "ramp", "start": [0.0, 0.0], "end": [0.1, 0.2],
                                                     "t0": 1e-240, "t1": 0.2}}}}
    result = cat.simulate(cat.load_case(base), None, progress=False)
    assert result.status == "complete" and result.t_final == 0.5
    with pytest.raises(CaseError, match="gravity.ramp_time"):
        cat.simulate(cat.load_case({**base, "gravity": {"ramp_time": 1e-240}}), None, progress=False)


def test_step_limit_default_grows_with_the_mesh_and_a_given_limit_wins():
    """A release from slack takes steps in proportion to N: the default limit per output must too."""
    from catenaria.stepping import step_limit

    assert step_limit(load_case({"mesh": {"segments": 40}})) == 100_000
    assert step_limit(load_case({"mesh": {"segments": 3200}, "run": {"linsolver": "sparse"}})) == 320_000
    assert step_limit(load_case({"mesh": {"segments": 3200}, "run": {"max_num_steps": 500}})) == 500


def test_band_template_is_allocated_without_huge_pages_and_the_switch_is_restored():
    """Only the band of scikit-sundae's dense NEQ x NEQ template may become resident (see _small_pages)."""
    from catenaria.integrate import _huge_page_switch, _small_pages

    switch = _huge_page_switch()
    assert switch is not None  # numpy >= 1.20 has it; without it "auto" falls back to a resident limit
    before = switch(True)
    try:
        with _small_pages():
            assert switch(False) is False  # off inside (switch returns the previous setting)
        assert switch(True) is True  # restored on the way out
    finally:
        switch(before)


def test_auto_linear_solver_switches_at_the_template_address_space_limit():
    from catenaria.integrate import BAND_TEMPLATE_LIMIT, band_fits

    largest = int((BAND_TEMPLATE_LIMIT / 8) ** 0.5)
    assert band_fits(largest) and not band_fits(largest + 1)
    # the 2-D elastic string has 6 unknowns per node: band up to N = 3860
    assert band_fits(6 * 3861) and not band_fits(6 * 3862)


def test_a_template_that_cannot_be_allocated_is_a_solver_failure_naming_the_way_out(monkeypatch):
    from catenaria.discretisation.chain import Chain
    from catenaria.integrate import _Solver

    case = load_case({"mesh": {"segments": 8}})
    chain = Chain.from_case(case)
    solver = _Solver(chain, case, 0.0)

    def no_memory(*args):
        raise MemoryError

    monkeypatch.setattr(solver, "ida", type("Fake", (), {"init_step": staticmethod(no_memory)})())
    with pytest.raises(SolverFailure, match="run.linsolver = 'sparse'"):
        solver.start(0.0, np.zeros(chain.layout.size), np.zeros(chain.layout.size))
