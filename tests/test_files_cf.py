"""CF conformance of both file kinds, checked by the IOOS compliance checker at the declared version.

And the representation of time that makes it possible: the ``time``
coordinate is CF (``seconds SINCE 1970-01-01 00:00:00``, read
case-insensitively by UDUNITS, cftime and the checker) while
``xarray.open_dataset`` still gives float seconds of simulated time.
"""

from __future__ import annotations

import json

import cftime
import netCDF4
import numpy as np
import pytest
import xarray as xr

from catenaria import schema
from catenaria.case import load_case
from catenaria.integrate import simulate
from catenaria.output import RunWriter, open_output, write_static
from catenaria.statics import solve_static

from compliance_checker.runner import CheckSuite, ComplianceChecker  # the `test` extra

# the checker registers its deprecated SOS plugins when it loads them; not ours to fix
pytestmark = pytest.mark.filterwarnings("ignore:The ioos_sos checker is deprecated:DeprecationWarning")

CF = "cf:" + schema.CONVENTIONS.removeprefix("CF-")


def _case(dim: int):
    a, b = ([0.0, 0.0], [0.5, 0.0]) if dim == 2 else ([0.0, 0.0, 0.0], [0.5, 0.1, 0.0])
    return load_case({"title": f"cf check, {dim}-D", "string": {"stiffness": 2.0}, "mesh": {"segments": 10},
                      "ends": {"a": {"kind": "fixed", "position": a}, "b": {"kind": "fixed", "position": b}},
                      "run": {"t_end": 0.2, "output_interval": 0.1}})


def _cf_report(path, tmp_path) -> dict:
    CheckSuite.load_all_available_checkers()
    report = tmp_path / f"{path.stem}_cf.json"
    ComplianceChecker.run_checker(str(path), [CF], 0, "normal", output_filename=str(report), output_format="json")
    return json.loads(report.read_text())[CF]


def _problems(result: dict) -> list[str]:
    return [f"{c['name']}: {m}" for level in ("high_priorities", "medium_priorities", "low_priorities")
            for c in result[level] for m in c["msgs"]]


@pytest.mark.parametrize("dim", [2, 3])
def test_static_and_run_files_are_cf_clean(dim, tmp_path):
    case = _case(dim)
    static = write_static(solve_static(case), case, tmp_path / f"static{dim}.nc")
    run = simulate(case, tmp_path / f"run{dim}.nc", progress=False).path
    for path in (static, run):
        result = _cf_report(path, tmp_path)
        assert result["cc_spec_version"] == schema.CONVENTIONS.removeprefix("CF-")
        assert (result["high_count"], result["medium_count"], result["low_count"]) == (0, 0, 0), _problems(result)
        assert result["scored_points"] == result["possible_points"] > 0
    # the run file has the time coordinate the checker looks at (so the check above covered it)
    assert "§4.4 Time Coordinate" in {c["name"] for c in _cf_report(run, tmp_path)["high_priorities"]}


def test_the_checker_sees_the_old_time_units_as_errors(tmp_path):
    """The check can fail: the former ``units = "s"`` on ``time`` is two CF errors."""
    path = tmp_path / "old.nc"
    case = _case(2)
    with RunWriter(path, case, np.linspace(0, 0.5, 11), 2) as w:
        w.set_status("complete")
    with netCDF4.Dataset(path, "a") as nc:
        nc["time"].units = "s"
    result = _cf_report(path, tmp_path)
    assert result["high_count"] == 2
    assert any("since" in p for p in _problems(result))


def test_time_reads_as_float_seconds_everywhere(tmp_path):
    case = _case(2)
    run = simulate(case, tmp_path / "run.nc", progress=False).path
    with xr.open_dataset(run) as ds:  # plain xarray: no date decoding of simulated time
        assert ds["time"].dtype == np.float64
        np.testing.assert_allclose(ds["time"].values, [0.0, 0.1, 0.2], rtol=0, atol=1e-12)
        assert ds["time"].attrs["units"] == schema.TIME_UNITS
    with open_output(run) as ds:  # catenaria's reader says plain seconds
        assert ds["time"].dtype == np.float64 and ds["time"].attrs["units"] == "s"
    # what date-aware tools make of it: seconds after the (meaningless) epoch
    dates = cftime.num2date([0.0, 0.1], schema.TIME_UNITS)
    assert (dates[1] - dates[0]).total_seconds() == pytest.approx(0.1)
