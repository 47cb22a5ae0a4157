"""The output schema is the one description of the files; the files use the one configuration classifier."""

from __future__ import annotations

import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from catenaria import schema
from catenaria.case import load_case
from catenaria.physics.ends import configuration, ends_from_case
from catenaria.output import RunWriter, static_dataset
from catenaria.statics import solve_static

sys.path.insert(0, str(Path(__file__).parent))
from test_output import analytic_hanging, hanging_case, make_state  # noqa: E402


def test_every_variable_is_described_once_with_cf_attributes():
    names = [v.name for v in schema.VARIABLES]
    assert len(names) == len(set(names))
    for v in schema.VARIABLES:
        assert v.units and v.long_name and set(v.kinds) <= set(schema.KINDS), v
        assert set(v.dims) <= {"s", "s_mid", "time"}
    assert [a.name for a in schema.ATTRIBUTES] == list(dict.fromkeys(a.name for a in schema.ATTRIBUTES))


@pytest.mark.parametrize("dim", [2, 3])
def test_writer_and_static_dataset_write_exactly_the_schema(dim, tmp_path):
    case = hanging_case(dim)
    n = 9
    path = tmp_path / "run.nc"
    with RunWriter(path, case, np.linspace(0, 1, n), dim) as w:
        w.append(0.0, make_state(0, n, dim))
        w.set_status("complete")
    with netCDF4.Dataset(path) as nc:
        written = {name: (tuple(var.dimensions), var.units, var.long_name) for name, var in nc.variables.items()}
    expected = {v.name: (v.file_dims("run"), v.units, v.long_name) for v in schema.variables("run", dim)}
    assert written == expected
    ds = static_dataset(analytic_hanging(case), case)
    got = {name: (tuple(var.dims), var.attrs["units"], var.attrs["long_name"]) for name, var in ds.variables.items()}
    assert got == {v.name: (v.file_dims("static"), v.units, v.long_name) for v in schema.variables("static", dim)}
    assert ("y" in got) == (dim == 3)


ENDS = {
    "fixed": {"kind": "fixed", "position": [0.0, 0.0]},
    "fixed_b": {"kind": "fixed", "position": [0.5, 0.0]},
    "free": {"kind": "free"},
    "force": {"kind": "force", "force": [0.1, 0.0]},
}


@pytest.mark.parametrize("a, b, family", [
    ("fixed", "fixed_b", "both_fixed"), ("fixed", "free", "hanging"), ("free", "fixed_b", "hanging"),
    ("fixed", "force", "end_force"), ("force", "fixed_b", "end_force"),
])
def test_files_record_the_one_classifier(a, b, family, tmp_path):
    case = load_case({"string": {"stiffness": 5.0}, "mesh": {"segments": 8},
                      "ends": {"a": ENDS[a], "b": ENDS[b]}})
    assert configuration(*ends_from_case(case)) == family
    # the statics planner and both file kinds agree with it
    sol = solve_static(case)
    assert sol.configuration == family
    assert static_dataset(sol, case).attrs["configuration"] == family
    with RunWriter(tmp_path / "run.nc", case, np.linspace(0, 1, 9), 2) as w:
        w.set_status("complete")
    with netCDF4.Dataset(tmp_path / "run.nc") as nc:
        assert nc.configuration == family
