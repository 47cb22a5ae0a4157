"""Sweep files: validation before anything runs, stable point ids, the dataset layout, statics sweeps."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria
from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.statics import solve_static
from catenaria.sweeps import load_sweep, point_id, write_sweep_report
from catenaria.sweeps.assemble import combine, observed_orders

BASE = """\
title = "sweep test base"
[string]
stiffness = 2.0
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "fixed"
position = [0.5, 0.0]
[mesh]
segments = 20
[run]
t_end = 20.0
"""


def write(tmp_path: Path, body: str, name: str = "sweep.toml") -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / name
    path.write_text(body)
    return path


def test_point_ids_are_stable_and_distinct():
    a = point_id({"string.stiffness": 0.5, "mesh.segments": 40})
    assert a == point_id({"mesh.segments": 40, "string.stiffness": 0.5})  # order does not matter
    assert a != point_id({"string.stiffness": 0.5, "mesh.segments": 41})
    assert a != point_id({"string.stiffness": 0.5})
    assert a.startswith("segments-40_stiffness-0.5-")
    assert "/" not in point_id({"ends.b.position": [0.4, 0.0]})


def test_grid_is_the_cartesian_product_in_order(tmp_path):
    spec = load_sweep(write(tmp_path, 'base = "base.toml"\n[set]\n"mesh.segments" = 24\n[grid]\n'
                                      '"string.stiffness" = [1.0, 2.0, 4.0]\n"damping.drag" = [1.0, 3.0]\n'),
                      overrides=["run.t_end=5"])
    assert spec.layout == "grid" and spec.kind == "run"
    assert spec.keys == ("string.stiffness", "damping.drag")
    assert [p.index for p in spec.points] == [(i, j) for i in range(3) for j in range(2)]
    p = spec.points[3]  # stiffness 2, drag 3
    assert p.overrides == {"string.stiffness": 2.0, "damping.drag": 3.0}
    assert (p.case.string.stiffness, p.case.damping.drag) == (2.0, 3.0)
    assert p.case.mesh.segments == 24 and p.case.run.t_end == 5.0  # [set] and --set reach every point
    assert len({q.id for q in spec.points}) == 6


def test_explicit_points(tmp_path):
    spec = load_sweep(write(tmp_path, 'base = "base.toml"\n[[points]]\n"string.stiffness" = 1.0\n'
                                      '[[points]]\n"mesh.segments" = 30\n"string.model" = "redistribution"\n'))
    assert spec.layout == "points" and spec.keys == ("string.stiffness", "mesh.segments", "string.model")
    assert [p.index for p in spec.points] == [(0,), (1,)]
    assert spec.points[1].case.string.model == "redistribution" and spec.points[1].case.string.stiffness == 2.0


@pytest.mark.parametrize("body, match", [
    ('base = "base.toml"\ngrid = {}\n', r"\[grid\] is empty"),
    ('base = "base.toml"\n', "nothing to sweep"),
    ('base = "missing.toml"\n[grid]\n"string.stiffness" = [1.0]\n', r"base = 'missing.toml'.*does not exist"),
    ('bass = "base.toml"\n', r"unknown key 'bass'; known keys: title, base, kind, set, grid, points"),
    ('base = "base.toml"\nkind = "static"\n[grid]\n"string.stiffness" = [1.0]\n', r"kind = 'static'.*'run', 'statics'"),
    ('base = "base.toml"\n[grid]\n"string.stiffness" = 1.0\n', "must be a non-empty list"),
    ('base = "base.toml"\n[grid]\n"string.stiffness" = [1.0, 1.0]\n', "must not repeat"),
    ('base = "base.toml"\n[grid]\n"string.stiffness" = [1.0]\n[[points]]\n"mesh.segments" = 3\n', "not both"),
    ('base = "base.toml"\npoints = []\n', "non-empty list"),
    ('base = "base.toml"\n[grid]\n"mesh.segmnts" = [10]\n', r"segmnts: unknown key; known keys here: segments"),
    ('base = "base.toml"\n[grid]\n"string.stiffness" = [1.0, -1.0, 0.0]\n',
     r"2 of 3 points are invalid \(nothing was run\):\n  point \(string.stiffness = -1.0\).*\n(?:.*\n)?  point "
     r"\(string.stiffness = 0.0\)"),
    ('base = "base.toml"\n[grid]\n"run.output_interval" = [50.0]\n', r"output_interval = 50.0: must be <= run.t_end"),
    ('base = "base.toml"\n[grid]\n"string.stiffness" = [1.0]\n[grid.x]\n', "must be a non-empty list"),
    ('base = "base.toml"\n[grid\n', "not valid TOML"),
])
def test_bad_sweep_files_are_rejected_with_the_field(tmp_path, body, match):
    with pytest.raises(CaseError, match=match):
        load_sweep(write(tmp_path, body))


def test_cli_bad_point_exits_2_before_anything_runs(tmp_path, capsys):
    path = write(tmp_path, 'base = "base.toml"\n[grid]\n"string.stiffness" = [1.0, -2.0]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "catenaria: error:" in err and "string.stiffness = -2.0" in err and "Traceback" not in err
    assert not out.exists()  # nothing ran, nothing was written
    assert main(["sweep", str(path), "-o", str(out), "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert main(["sweep", str(path), "-o", str(out), "--workers", "0"]) == 2
    assert main(["sweep", str(tmp_path / "nope.toml"), "-o", str(out)]) == 2
    ok = write(tmp_path, 'base = "base.toml"\n[grid]\n"string.stiffness" = [1.0]\n', "ok.toml")
    assert main(["sweep", str(ok), "-o", str(out), "--scheduler", "no-port"]) == 2
    assert "--scheduler 'no-port': cannot connect" in capsys.readouterr().err


def test_an_earlier_sweep_is_not_overwritten_without_resume(tmp_path, capsys):
    path = write(tmp_path, 'base = "base.toml"\n[grid]\n"string.stiffness" = [1.0]\n')
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "old.nc").write_bytes(b"")
    assert main(["sweep", str(path), "-o", str(out), "--quiet"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_layout_of_grid_with_vector_and_string_keys(tmp_path):
    """A vector key gets an index coordinate with the vectors as data; strings are coordinates."""
    spec = load_sweep(write(tmp_path, 'base = "base.toml"\n[grid]\n"ends.b.position" = [[0.4, 0.0], [0.5, -0.1]]\n'
                                      '"string.model" = ["elastic", "redistribution"]\n"mesh.segments" = [10, 20, 40]\n'))
    records = []
    for p in spec.points:  # synthetic records: a known error ~ N^-2 and a final shape per mesh
        n = p.case.mesh.segments
        records.append(xr.Dataset({
            "status": xr.DataArray("settled"), "message": xr.DataArray(""),
            "closed_form_distance": xr.DataArray(3.0 * n**-2.0, attrs={"units": "m"}),
            "final_s": xr.DataArray(np.linspace(0, 1, n + 1), dims="node"),
        }))
    ds = combine(spec, records)
    assert ds["closed_form_distance"].dims == ("ends_b_position", "string_model", "mesh_segments")
    assert list(ds["ends_b_position"].values) == [0, 1]
    np.testing.assert_array_equal(ds["ends_b_position_value"].values, [[0.4, 0.0], [0.5, -0.1]])
    assert list(ds["string_model"].values) == ["elastic", "redistribution"]
    assert ds["mesh_segments"].attrs["sweep_key"] == "mesh.segments"
    assert ds.sizes["node"] == 41 and np.isnan(ds["final_s"].values[0, 0, 0, 11:]).all()
    for _, n, e, pairs, fit in observed_orders(ds):
        assert n == [10, 20, 40] and pairs == pytest.approx([2.0, 2.0], abs=1e-12) and fit == pytest.approx(2.0)
    summary = write_sweep_report(ds, tmp_path / "rep").read_text()
    assert "observed order" in summary and "**2.000**" in summary and "[0.5, -0.1]" in summary
    assert (tmp_path / "rep" / "mesh_segments.png").is_file()


def test_statics_sweep_in_a_threaded_client_balances_the_weight(tmp_path):
    """kind = "statics" with a user's client: end forces carry the weight, horizontal forces cancel."""
    distributed = pytest.importorskip("distributed")
    base = tmp_path / "base.toml"
    base.write_text(BASE)
    grid = {"ends.b.position": [[0.4, 0.0], [0.7, -0.2]], "string.stiffness": [1.0, 4.0, math.inf]}
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=":0") as client:
        ds = catenaria.sweep(base, grid, tmp_path / "out", client=client, kind="statics")
        assert client.status == "running"  # a user's client is left open
    assert (ds["status"] == "complete").all() and ds.attrs["n_failed"] == 0
    w_l = 1.0 * 1.0 * 1.0  # lam g l
    np.testing.assert_allclose(ds["force_a_z"] + ds["force_b_z"], w_l, rtol=1e-9)
    np.testing.assert_allclose(ds["force_a_x"] + ds["force_b_x"], 0.0, atol=1e-9)
    # the point is the closed form of its case: same sag, same end force
    case = catenaria.load_case(base, {"ends.b.position": [0.7, -0.2], "string.stiffness": 4.0})
    sol = solve_static(case)
    one = ds.isel(ends_b_position=1, string_stiffness=1)
    assert float(one["force_b_x"]) == pytest.approx(float(sol.force_b[0]), rel=1e-14)
    assert float(one["sag"]) == pytest.approx(min(0.0, -0.2) - float(sol.position[:, 1].min()), rel=1e-14)
    with xr.open_dataset(tmp_path / "out" / "sweep.nc") as f:
        assert f.attrs["kind"] == "sweep" and f.attrs["sweep_kind"] == "statics"
        np.testing.assert_array_equal(f["sag"].values, ds["sag"].values)
    assert main(["report", str(tmp_path / "out" / "sweep.nc"), "-o", str(tmp_path / "rep")]) == 0
    assert "ends.b.position" in (tmp_path / "rep" / "summary.md").read_text()


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "cases" / "sweeps").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_the_sweep_cases_validate(path):
    spec = load_sweep(path)
    assert len(spec.points) >= 4 and spec.keys
    assert len({p.id for p in spec.points}) == len(spec.points)
