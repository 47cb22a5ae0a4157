"""``simulate(case, None)`` keeps its output in memory: the same dataset as the file of the same run.

The independent truth is the file itself: the same case run to a netCDF
file through :class:`~catenaria.output.RunWriter` and read back with
:func:`~catenaria.open_output` must give an identical dataset (values,
dimensions, coordinates, variable and global attributes with their types),
on cases that reach every writer path: 2-D and 3-D, IDA and the one-step
scheme, the redistribution model, a seabed, fields and fluid loads,
surfaces, a run stopped by an event.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria as cat

CASES = Path(__file__).resolve().parent.parent / "cases"

#: attributes that differ between two runs of one case by design (wall clock)
CLOCK = ("history", "solver_wall_time")

RUNS = {
    "sag (2-D, IDA, settles)": ("sag/default.toml", {"mesh.segments": 12, "run.t_end": 12.0}),
    "release (one-step scheme)": ("release/straight_release.toml", {"mesh.segments": 12, "run.t_end": 0.5}),
    "redistribution": ("release/redistribution_release.toml", {"mesh.segments": 10, "run.t_end": 1.5}),
    "seabed": ("contact/sloped_seabed.toml", {"mesh.segments": 12, "run.t_end": 1.0}),
    "fields (3-D current)": ("fields/mooring_current.toml", {"mesh.segments": 10, "run.t_end": 1.0}),
    "surfaces (drum)": ("contact/drum_chain.toml", {"mesh.segments": 12, "run.t_end": 0.5}),
}


def _without_clock(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    out.attrs = {k: v for k, v in ds.attrs.items() if k not in CLOCK}
    return out


@pytest.mark.parametrize("name", list(RUNS))
def test_in_memory_dataset_equals_the_file_read_back(name, tmp_path):
    path, overrides = RUNS[name]
    case = cat.load_case(CASES / path, {**overrides, "run.output_interval": 0.1})
    memory = cat.simulate(case, None)
    on_file = cat.simulate(case, tmp_path / "run.nc")
    assert memory.path is None and memory.status == on_file.status
    with cat.open_output(on_file.path) as ds:
        expected = ds.load()
    got = memory.dataset()
    assert expected.sizes["time"] >= 2
    xr.testing.assert_identical(_without_clock(got), _without_clock(expected))
    # attribute types as netCDF gives them back (int64, float64, str, float arrays)
    for key, value in expected.attrs.items():
        assert type(got.attrs[key]) is type(value), key
    for var in expected.variables:
        assert got[var].dtype == expected[var].dtype, var


def test_in_memory_event_stop_keeps_the_output_on_disk(tmp_path, monkeypatch):
    """A run stopped by an event raises EventStop; in memory its records are saved and readable."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    # below the existence threshold w l / 2 = 0.5 the hanging wire's masses collapse (appendix A)
    case = cat.load_case({
        "string": {"model": "redistribution", "stiffness": 0.4},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}},
        "mesh": {"segments": 12}, "initial": {"shape": "straight", "direction": [0.0, -1.0]},
        "run": {"t_end": 60.0, "output_interval": 0.5},
    })
    with pytest.raises(cat.EventStop) as info:
        cat.simulate(case, None)
    note = next(n for n in info.value.__notes__ if "the output up to the stop is in" in n)
    kept = Path(note.rsplit(" ", 1)[-1])
    with pytest.raises(cat.EventStop):
        cat.simulate(case, tmp_path / "file.nc")
    with cat.open_output(kept) as saved, cat.open_output(tmp_path / "file.nc") as direct:
        assert saved.attrs["status"] == direct.attrs["status"] == "event"
        assert saved.sizes["time"] == direct.sizes["time"] >= 2
        np.testing.assert_array_equal(saved.x.values, direct.x.values)
        np.testing.assert_array_equal(saved.time.values, direct.time.values)
