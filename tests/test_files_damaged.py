"""Damaged, edited and foreign output files through every command that reads one.

``info``, ``compare``, ``report``, ``run --restart`` and ``initial.shape =
"file"`` all open files through :func:`catenaria.output.open_output`, which
checks them against :mod:`catenaria.schema`. Each damage must give exit 2
and one line ``catenaria: error: ...`` naming what is wrong, never a
traceback, never ``nan`` with exit 0. The pristine files pass every command
(so each failure below is caused by its damage).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from catenaria import schema
from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.output import open_output, read_last_state, validate

sys.path.insert(0, str(Path(__file__).parent))
from test_cli_errors import CASE_TEXT  # noqa: E402  (an elastic string between two supports, N = 8)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A case, a short elastic run of it and its static file (written once for the module)."""
    root = tmp_path_factory.mktemp("files")
    case = root / "case.toml"
    case.write_text(CASE_TEXT.replace("t_end = 2.0", "t_end = 0.5").replace("output_interval = 0.5",
                                                                               "output_interval = 0.25"))
    run, static = root / "run.nc", root / "static.nc"
    assert main(["run", str(case), "-o", str(run), "--quiet"]) == 0
    assert main(["statics", str(case), "-o", str(static)]) == 0
    return {"case": case, "run": run, "static": static}


def _copy(src: Path, dst_dir: Path, name: str) -> Path:
    dst = dst_dir / name
    shutil.copyfile(src, dst)
    return dst


def _set_attrs(path: Path, **attrs) -> None:
    with netCDF4.Dataset(path, "a") as nc:
        nc.setncatts(attrs)


def _without(src: Path, dst: Path, *names: str) -> Path:
    with xr.open_dataset(src, decode_times=False) as ds:
        ds.load().drop_vars(list(names)).to_netcdf(dst)
    return dst


def _nan_last(path: Path, *names: str) -> None:
    with netCDF4.Dataset(path, "a") as nc:
        for name in names:
            nc[name][-1, ...] = np.nan


def _commands(files: dict[str, Path], path: Path, tmp_path: Path) -> dict[str, list[str]]:
    case = str(files["case"])
    return {
        "info": ["info", str(path)],
        "compare": ["compare", str(path)],
        "compare-discrete": ["compare", str(path), "--static", "discrete"],
        "report": ["report", str(path), "-o", str(tmp_path / "rep"), "--no-animation"],
        "restart": ["run", case, "--restart", str(path), "-o", str(tmp_path / "re.nc"), "--quiet",
                    "--set", "run.t_end=1.0"],
        "initial-file": ["run", case, "-o", str(tmp_path / "ini.nc"), "--quiet", "--set", "initial.shape='file'",
                         "--set", f"initial.file={str(path)!r}"],
    }


def _assert_one_line_error(code: int, err: str, needles: list[str]) -> None:
    assert code == 2, err
    assert err.startswith("catenaria: error: ") and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, (needle, err)


def test_pristine_files_pass_every_reader(files, tmp_path, capsys):
    for name, argv in _commands(files, files["run"], tmp_path).items():
        assert main(argv) == 0, (name, capsys.readouterr().err)
    out = capsys.readouterr().out
    assert "nan" not in out.lower()
    assert main(["info", str(files["static"])]) == 0
    assert main(["run", str(files["case"]), "-o", str(tmp_path / "s.nc"), "--quiet", "--set",
                 "initial.shape='file'", "--set", f"initial.file={str(files['static'])!r}"]) == 0


ALL = ["info", "compare", "compare-discrete", "report", "restart", "initial-file"]

# (name, how the copy is damaged, commands that must reject it, words the message must contain)
DAMAGES = [
    ("x-removed", lambda p: _without(p, p.with_name("x.nc"), "x"), ALL,
     ["damaged", "missing variable(s) x"]),
    ("z-removed", lambda p: _without(p, p.with_name("z.nc"), "z"), ALL,
     ["missing variable(s) z"]),
    ("vx-and-work-removed", lambda p: _without(p, p.with_name("v.nc"), "vx", "work"), ["info", "restart"],
     ["missing variable(s) vx, work"]),
    ("settled-yes", lambda p: _set_attrs(p, settled="yes"), ["info", "compare", "report", "restart"],
     ["attribute settled = 'yes'", "expected 0 or 1"]),
    ("settle-time-soon", lambda p: _set_attrs(p, settle_time="soon"), ["info", "compare", "report", "restart"],
     ["attribute settle_time = 'soon'", "a number"]),
    ("kind-static-on-a-run", lambda p: _set_attrs(p, kind="static"),
     ["info", "compare", "report", "restart", "initial-file"],
     ["attribute kind = 'static'", "layout of a run file", "run-file variable(s) time, vx"]),
    ("status-finished", lambda p: _set_attrs(p, status="finished"), ["info", "compare", "restart"],
     ["attribute status = 'finished'", "complete"]),
    ("model-unknown", lambda p: _set_attrs(p, model="rubber"), ["info", "restart"],
     ["attribute model = 'rubber'"]),
    ("nan-position", lambda p: _nan_last(p, "x"), ["compare", "compare-discrete", "report", "restart",
                                                   "initial-file"],
     ["non-finite", "x"]),
    ("nan-velocity", lambda p: _nan_last(p, "vz"), ["report", "restart", "initial-file"],
     ["non-finite", "vz"]),
    ("nan-tension", lambda p: _nan_last(p, "tension"), ["compare", "report"], ["non-finite", "tension"]),
]


@pytest.mark.parametrize("name, damage, commands, needles", DAMAGES, ids=[d[0] for d in DAMAGES])
def test_damaged_run_file_is_one_line_bad_input(name, damage, commands, needles, files, tmp_path, capsys):
    path = _copy(files["run"], tmp_path, "run.nc")
    made = damage(path)
    path = made if isinstance(made, Path) else path
    table = _commands(files, path, tmp_path)
    for command in commands:
        code = main(table[command])
        _assert_one_line_error(code, capsys.readouterr().err, needles)
    assert not (tmp_path / "rep").exists()  # a report of a damaged file writes nothing
    assert not (tmp_path / "re.nc").exists() and not (tmp_path / "ini.nc").exists()


def test_static_file_where_a_run_is_needed(files, tmp_path, capsys):
    table = _commands(files, files["static"], tmp_path)
    for command in ("compare", "compare-discrete", "report"):
        _assert_one_line_error(main(table[command]), capsys.readouterr().err,
                               ["static file", "needs a run file (kind = 'run')"])


def test_edited_static_file(files, tmp_path, capsys):
    path = _copy(files["static"], tmp_path, "st.nc")
    _set_attrs(path, kind="run")
    _assert_one_line_error(main(["info", str(path)]), capsys.readouterr().err,
                           ["attribute kind = 'run'", "layout of a static file", "static-file variable(s) mu",
                            "attribute 'status' is missing"])
    path = _without(files["static"], tmp_path / "st2.nc", "tension")
    _assert_one_line_error(main(["info", str(path)]), capsys.readouterr().err, ["missing variable(s) tension"])


def test_truncated_and_foreign_files(files, tmp_path, capsys):
    data = files["run"].read_bytes()
    cut = tmp_path / "cut.nc"
    cut.write_bytes(data[: len(data) // 2])
    for argv in (["info", str(cut)], ["compare", str(cut)]):
        _assert_one_line_error(main(argv), capsys.readouterr().err, ["not a readable netCDF file"])
    empty = tmp_path / "empty.nc"
    empty.write_bytes(b"")
    _assert_one_line_error(main(["info", str(empty)]), capsys.readouterr().err, ["not a readable netCDF file"])
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"s": ("s", np.arange(3.0))}, attrs={"kind": "run", "case": "x"}).to_netcdf(foreign)
    _assert_one_line_error(main(["info", str(foreign)]), capsys.readouterr().err, ["damaged", "missing"])


def test_elastic_file_restarted_into_the_redistribution_model_is_bad_input(files, tmp_path, capsys):
    """The elastic state is stretched: the wire cannot start from it; exit 2, not a solver failure."""
    out = tmp_path / "re.nc"
    code = main(["run", str(files["case"]), "--restart", str(files["run"]), "-o", str(out), "--quiet",
                 "--set", "string.model='redistribution'", "--set", "run.t_end=1.0"])
    _assert_one_line_error(code, capsys.readouterr().err,
                           ["--restart", "differs from string.length", "from the elastic model"])
    assert not out.exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
def test_fifo_as_input_is_refused_up_front(files, tmp_path, capsys):
    """Opening a FIFO blocks until a writer comes: every reader refuses non-regular files first."""
    fifo = tmp_path / "pipe.nc"
    os.mkfifo(fifo)
    for argv in (["info", str(fifo)], ["compare", str(fifo)], ["threshold", str(fifo)],
                 ["run", str(files["case"]), "--restart", str(fifo), "-o", str(tmp_path / "o.nc"), "--quiet"]):
        _assert_one_line_error(main(argv), capsys.readouterr().err, ["FIFO", "regular file"])


def test_validator_iterates_the_schema(files):
    """Every schema variable of a kind is required: dropping any one of them is reported by name."""
    for kind in schema.KINDS:
        with xr.open_dataset(files[kind], decode_times=False) as ds:
            ds = ds.load()
        assert validate(ds, files[kind]) == kind
        for var in schema.variables(kind, 2):
            if var.coordinate and var.name == "s":
                continue  # without s it is no catenaria file at all (a separate message)
            with pytest.raises(CaseError, match=rf"missing variable\(s\) {var.name}\b"):
                validate(ds.drop_vars(var.name), files[kind])


def test_restart_reader_returns_the_schema_variables(files):
    state = read_last_state(files["run"])
    with open_output(files["run"]) as ds:
        last = ds.isel(time=-1)
        np.testing.assert_array_equal(state["position"][:, 1], last["z"].values)
        np.testing.assert_array_equal(state["velocity"][:, 0], last["vx"].values)
        assert state["time"] == float(last["time"]) == 0.5
        assert state["work"] == float(last["work"])
    assert state["model"] == "elastic" and state["kind"] == "run"
