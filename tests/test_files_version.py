"""File format version: old files (no version attribute) and files of a newer writer still open everywhere."""

import dataclasses

import netCDF4
import pytest
import tomli_w

from catenaria import schema
from catenaria.cli import main
from catenaria.output import open_output


def _case(tmp_path):
    data = {"string": {"stiffness": 20.0}, "mesh": {"segments": 8},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.6, 0.0]}},
            "run": {"t_end": 0.4, "output_interval": 0.2}}
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("version")
    case = _case(tmp)
    run, static = tmp / "run.nc", tmp / "static.nc"
    assert main(["run", str(case), "-o", str(run), "--quiet"]) == 0
    assert main(["statics", str(case), "-o", str(static)]) == 0
    return case, run, static


def _copy(src, dst, edit):
    dst.write_bytes(src.read_bytes())
    with netCDF4.Dataset(dst, "a") as nc:
        edit(nc)
    return dst


def _strip_version(nc):
    nc.delncattr("format_version")


def _newer_writer(nc):
    nc.setncattr("format_version", schema.FORMAT_VERSION + 1)
    v = nc.createVariable("seabed_contact", "f8", ("time", "s") if "time" in nc.dimensions else ("s",))
    v[:] = 0.0


def test_writers_stamp_the_format_version(written):
    _, run, static = written
    for path in (run, static):
        with open_output(path) as ds:
            assert int(ds.attrs["format_version"]) == schema.FORMAT_VERSION


@pytest.mark.parametrize("edit", [_strip_version, _newer_writer], ids=["old-file", "newer-writer"])
def test_every_reader_opens_it(written, tmp_path, capsys, edit):
    case, run, static = written
    run2 = _copy(run, tmp_path / "run.nc", edit)
    static2 = _copy(static, tmp_path / "static.nc", edit)
    assert main(["info", str(run2)]) == 0
    assert main(["info", str(static2)]) == 0
    assert main(["compare", str(run2)]) == 0
    assert main(["report", str(run2), "-o", str(tmp_path / "report")]) == 0
    assert main(["run", str(case), "--restart", str(run2), "-o", str(tmp_path / "more.nc"), "--quiet",
                 "--set", "run.t_end=0.6"]) == 0
    assert main(["run", str(case), "-o", str(tmp_path / "from_file.nc"), "--quiet",
                 "--set", "initial.shape=file", "--set", f"initial.file='{static2}'"]) == 0
    capsys.readouterr()


def test_a_variable_added_later_is_not_required_of_older_files(written, tmp_path, monkeypatch, capsys):
    """A layout version that adds a variable: files of the previous version open, files of the new one need it."""
    _, run, _ = written
    later = schema.FORMAT_VERSION + 1
    added = dataclasses.replace(schema.BY_NAME["kinetic"], name="future_energy", key="future_energy", since=later)
    monkeypatch.setattr(schema, "VARIABLES", schema.VARIABLES + (added,))
    assert main(["info", str(run)]) == 0  # this file is of the previous version
    claims = _copy(run, tmp_path / "claims.nc", lambda nc: nc.setncattr("format_version", later))
    assert main(["info", str(claims)]) == 2  # it claims the new version but lacks the new variable
    assert "future_energy" in capsys.readouterr().err
