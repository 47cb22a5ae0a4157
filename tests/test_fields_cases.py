"""The cases of cases/fields/ settle onto their statics; bad input exits 2, no equilibrium exits 3 with the run kept."""

from pathlib import Path

import numpy as np
import pytest
import tomli_w
import xarray as xr

import catenaria as cat
from catenaria.cli import main
from catenaria.compare import compare_to_static

FIELDS = Path(__file__).resolve().parent.parent / "cases" / "fields"


@pytest.mark.slow
@pytest.mark.parametrize("name,static,tol", [
    ("central", "closed_form", 1e-8),        # no closed form: compare's reference is the discrete solve
    ("mooring_current", "discrete", 1e-6),
    ("buoyant_riser", "discrete", 1e-6),
])
def test_field_cases_settle_onto_their_statics(name, static, tol, tmp_path, capsys):
    out = tmp_path / f"{name}.nc"
    assert main(["run", str(FIELDS / f"{name}.toml"), "-o", str(out), "--quiet"]) == 0
    with cat.open_output(out) as ds:
        assert ds.attrs["status"] == "settled"
        cmp = compare_to_static(ds, static)
        length = cat.load_case(FIELDS / f"{name}.toml").string.length
        assert cmp["max_distance"] <= tol * length
        assert cmp["method"] == "discrete"


@pytest.mark.slow
def test_the_buoyant_riser_settles_onto_the_upside_down_catenary(tmp_path, capsys):
    out = tmp_path / "riser.nc"
    assert main(["run", str(FIELDS / "buoyant_riser.toml"), "-o", str(out), "--quiet",
                 "--set", "mesh.segments=30"]) == 0
    with cat.open_output(out) as ds:
        cmp = compare_to_static(ds, "closed_form")
        assert cmp["method"] == "closed_form"
        z = ds.z.isel(time=-1).values
        assert z.max() > 40.5 and z.min() >= 0.0  # it floats: arched above its top connection, never below the anchor
    # the discretisation error of N = 30, a quarter of it at N = 60 (second order)
    out2 = tmp_path / "riser60.nc"
    assert main(["run", str(FIELDS / "buoyant_riser.toml"), "-o", str(out2), "--quiet"]) == 0
    with cat.open_output(out2) as ds:
        fine = compare_to_static(ds, "closed_form")["max_distance"]
    assert cmp["max_distance"] / fine == pytest.approx(4.0, rel=0.1)


def test_statics_command_in_a_central_field_is_the_discrete_solve(tmp_path, capsys):
    out = tmp_path / "s.nc"
    assert main(["statics", str(FIELDS / "central.toml"), "-o", str(out)]) == 0
    assert "discrete" in capsys.readouterr().out
    with cat.open_output(out) as ds:
        assert ds.attrs["method"] == "discrete"


@pytest.mark.parametrize("override,field", [
    ("fields=[{kind='wind'}]", "fields.0.kind"),
    ("fields=[{kind='rotation', axis=[0, 0, 0], omega=1.0}]", "axis"),
    ("fields=[{kind='uniform', force=[1.0, 2.0, 3.0]}]", "fields[0].force"),
    ("ends.a.mass=1.0", "ends.a"),
    ("masses=[{s=2.0, mass=1.0}]", "masses[0].s"),
    ("string.diameter=-0.1", "string.diameter"),
    ("fluid={density=-1.0}", "fluid.density"),
])
def test_bad_field_input_exits_2_with_one_line(override, field, tmp_path, capsys):
    rc = main(["statics", str(FIELDS / "central.toml"), "-o", str(tmp_path / "x.nc"), "--set", override])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and field in err and "Traceback" not in err


def test_a_buoy_the_wire_cannot_hold_exits_3_and_keeps_the_run(tmp_path, capsys):
    """A redistribution wire below the threshold of its buoy's pull has no equilibrium: statics say so, a run
    stops at the collapse with exit 3 and its file on disk."""
    data = {"string": {"model": "redistribution", "stiffness": 2.0, "density": 0.5}, "gravity": {"g": 9.81},
            "fluid": {"density": 1000.0},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free", "volume": 0.01, "mass": 1.0}},
            "initial": {"shape": "straight", "direction": [0.3, 1.0]}, "mesh": {"segments": 20},
            "run": {"t_end": 30.0, "output_interval": 0.5}}
    path = tmp_path / "buoy.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["statics", str(path), "-o", str(tmp_path / "s.nc")]) == 3
    assert "threshold" in capsys.readouterr().err
    out = tmp_path / "run.nc"
    assert main(["run", str(path), "-o", str(out), "--quiet"]) == 3
    assert "collapse" in capsys.readouterr().err
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "event" and ds.sizes["time"] >= 1


def test_report_and_info_of_a_run_in_a_central_field(tmp_path, capsys):
    out = tmp_path / "c.nc"
    assert main(["run", str(FIELDS / "central.toml"), "-o", str(out), "--quiet", "--set", "mesh.segments=12",
                 "--set", "run.t_end=2.0", "--set", "run.output_interval=0.5"]) == 0
    assert main(["info", str(out)]) == 0
    assert main(["compare", str(out)]) == 0
    assert "discrete" in capsys.readouterr().out
    assert main(["report", str(out), "-o", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep").is_dir() and any((tmp_path / "rep").glob("*.md"))


def test_a_redistribution_wire_in_a_central_field_starts_from_its_discrete_statics(tmp_path):
    """initial.shape = 'static' without a closed form: the discrete equilibrium, and the run stays there."""
    case = cat.load_case(FIELDS / "central.toml", {
        "string.model": "redistribution", "mesh.segments": 16, "initial.shape": "static",
        "run.t_end": 1.0, "run.output_interval": 0.5, "run.stop_when_settled": False})
    ds = xr.open_dataset(cat.simulate(case, tmp_path / "r.nc", progress=False).path)
    drift = float(np.max(np.abs(ds.z - ds.z.isel(time=0))))
    assert drift < 1e-8
