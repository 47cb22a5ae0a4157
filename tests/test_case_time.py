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
