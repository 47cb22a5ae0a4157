"""Appendix A in dynamics: the hanging redistribution wire keeps its masses ordered iff SE > w l / 2."""

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.errors import EventStop
from catenaria.integrate import simulate


def _vertical(SE, N=40):
    return load_case({
        "string": {"model": "redistribution", "stiffness": SE},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}},
        "mesh": {"segments": N}, "initial": {"shape": "straight", "direction": [0.0, -1.0]},
        "run": {"t_end": 60.0, "output_interval": 0.5, "stop_when_settled": True},
    })


@pytest.mark.slow
def test_above_threshold_masses_stay_ordered(tmp_path):
    case = _vertical(0.6)  # w l / 2 = 0.5
    result = simulate(case, tmp_path / "above.nc", progress=False)
    assert result.status == "settled"
    ds = xr.open_dataset(result.path)
    dz = ds.z.diff("s")
    assert float(dz.max()) < 0  # every node stays below its predecessor at every output
    assert float(ds.segment_stretch.min()) > 0
    assert float(np.abs(ds.length_error).max()) <= 1e-10


@pytest.mark.slow
def test_below_threshold_the_run_stops_on_the_stretch_event(tmp_path):
    case = _vertical(0.4)
    with pytest.raises(EventStop) as info:
        simulate(case, tmp_path / "below.nc", progress=False)
    msg = str(info.value)
    assert "stretch" in msg and "string.stiffness = 0.4" in msg and "threshold SE = 0.5" in msg
    ds = xr.open_dataset(tmp_path / "below.nc")
    assert ds.attrs["status"] == "event" and "stretch" in ds.attrs["status_reason"]
    # the last state on file is the event state: one segment (near the free end) collapsed
    assert float(ds.segment_stretch.isel(time=-1).min()) < 2e-3
    assert ds.time.size > 2
