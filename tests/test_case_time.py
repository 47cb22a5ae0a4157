"""Case.at_time: the static configuration a run settles in, and the slack/spring compression choice."""

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.discretisation.static_solve import discrete_static
from catenaria.integrate import simulate

BASE = {
    "gravity": {"g": 2.0, "ramp_time": 4.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0],
                   "motion": {"type": "table", "times": [0.0, 2.0], "values": [[0.0, 0.0], [0.1, -0.2]]}},
             "b": {"kind": "fixed", "position": [0.5, 0.0], "release_time": 3.0}},
}


def test_at_time_applies_motion_ramp_and_release():
    case = load_case(BASE)
    early = case.at_time(1.0)
    assert early.ends.a.position == pytest.approx([0.05, -0.1]) and early.ends.a.motion is None
    assert early.ends.b.kind == "fixed" and early.gravity.g == pytest.approx(0.5)
    late = case.at_time(5.0)
    assert late.ends.a.position == pytest.approx([0.1, -0.2])
    assert late.ends.b.kind == "free" and late.gravity.g == 2.0 and late.gravity.ramp_time == 0.0


def test_at_time_takes_the_force_value():
    case = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "force", "force": {"type": "ramp", "start": [0.0, 0.0],
                                                                "end": [0.2, 0.4], "t1": 2.0}}}})
    assert case.at_time(1.0).ends.b.force == pytest.approx([0.1, 0.2])
    assert case.at_time(9.0).ends.b.force == pytest.approx([0.2, 0.4])


@pytest.mark.slow
def test_slack_and_spring_settle_to_the_same_state(tmp_path):
    """Static limits carry tension everywhere, so the compression model cannot change them."""
    finals = []
    for compression in ("spring", "slack"):
        case = load_case({"string": {"stiffness": 1.5, "compression": compression}, "mesh": {"segments": 40},
                          "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                                   "b": {"kind": "fixed", "position": [0.5, 0.0]}},
                          "initial": {"shape": "parabola"},
                          "run": {"t_end": 100.0, "output_interval": 1.0, "stop_when_settled": True}})
        result = simulate(case, tmp_path / f"{compression}.nc", progress=False)
        assert result.status == "settled"
        ds = result.dataset()
        finals.append(np.column_stack([ds.x.isel(time=-1), ds.z.isel(time=-1)]))
        if compression == "slack":  # the parabola start is stress-free: slack segments existed on the way
            assert float(ds.segment_stretch.min()) < 1.0
    assert np.max(np.abs(finals[0] - finals[1])) < 1e-8
    assert np.max(np.abs(finals[1] - discrete_static(case).position)) < 1e-8


@pytest.mark.slow
def test_static_limit_of_a_run_is_on_the_runs_own_mesh(tmp_path):
    """The issue-9 example: supports_closing, curvature mesh, N = 40, stopped at t = 5.

    Rebuilding the mesh from the case frozen at t (its supports moved) gives
    nodes up to 0.044 l away from the run's; the static limit must use the
    nodes written in the file.
    """
    from pathlib import Path

    from catenaria import analysis
    from catenaria.discretisation.mesh import Mesh

    path = Path(__file__).resolve().parent.parent / "cases" / "sag" / "supports_closing.toml"
    case = load_case(path, {"mesh.spacing": "curvature", "mesh.segments": 40, "run.output_interval": 1.0})
    run = simulate(case, tmp_path / "run.nc", progress=False).dataset()
    ds = run.sel(time=slice(None, 5.0))  # the run as far as t = 5, while the supports still move
    assert float(ds.time[-1]) == 5.0
    rebuilt = Mesh.from_case(case.at_time(5.0)).s
    assert np.max(np.abs(rebuilt - ds.s.values)) > 1e-3 * case.string.length  # the trap is real
    for reference in ("discrete", "closed_form"):
        static = analysis.static_limit(ds, reference)
        assert np.array_equal(static.s, ds.s.values), reference
