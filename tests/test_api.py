"""The Python API as a notebook user meets it: load, override, run, get a Dataset, compare with statics."""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria as cat

SAG = Path(__file__).resolve().parent.parent / "cases" / "sag" / "default.toml"


@pytest.fixture
def private_tmpdir(tmp_path, monkeypatch):
    """Temporary files of ``simulate(case, None)`` go here, so the test can see them."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path


def test_public_names():
    for name in ("load_case", "Case", "simulate", "RunResult", "open_output", "solve_static",
                 "discrete_static", "threshold", "StaticSolution", "CaseError", "SolverFailure",
                 "EventStop", "NoEquilibrium", "CatenariaError", "__version__"):
        assert name in cat.__all__ and hasattr(cat, name), name


def test_load_override_and_update_a_case():
    case = cat.load_case(SAG, {"mesh.segments": 40})
    assert isinstance(case, cat.Case) and case.mesh.segments == 40
    assert cat.load_case(SAG, ["mesh.segments=40"]) == case  # CLI --set syntax
    stiffer = case.updated({"string.stiffness": 4.0, "run.t_end": 5.0})
    assert stiffer.string.stiffness == 4.0 and stiffer.run.t_end == 5.0
    assert case.string.stiffness == 2.0  # the original is untouched
    same = cat.load_case(case.to_dict())  # a case from a mapping
    assert same == case
    with pytest.raises(cat.CaseError, match="damping.drag"):
        case.updated({"damping.drag": -1.0})


def test_run_in_memory_and_compare_with_statics(private_tmpdir):
    case = cat.load_case(SAG, {"mesh.segments": 40})
    result = cat.simulate(case, None, progress=False)
    assert isinstance(result, cat.RunResult)
    assert result.status == "settled" and result.settled and result.path is None
    assert result.t_final > result.settle_time > 2.0  # after the gravity ramp
    assert result.stats["solver_steps"] > 0
    ds = result.dataset()
    assert isinstance(ds, xr.Dataset) and result.dataset() is ds
    assert {"time", "x", "z", "vx", "vz", "tension", "kinetic"} <= set(ds.variables)
    assert ds.attrs["status"] == "settled" and float(ds.time[-1]) == pytest.approx(result.t_final)
    assert cat.load_case(tomllib.loads(ds.attrs["case"])) == case  # the file says how it was made
    assert list(private_tmpdir.iterdir()) == []  # no temporary file left behind
    # statics with the same case object: closed form and discrete chain
    static = cat.solve_static(case)
    discrete = cat.discrete_static(case, t=result.t_final)  # loads at t (gravity is ramped from 0)
    final = np.column_stack([ds.x.isel(time=-1), ds.z.isel(time=-1)])
    assert np.abs(final - discrete.position).max() < 1e-8  # the chain's own equilibrium
    assert np.abs(final - static.position).max() < 5e-4  # O(h^2) from the closed form (N = 40)
    assert float(ds.force_a_z.isel(time=-1)) == pytest.approx(float(static.force_a[-1]), rel=1e-3)


def test_run_to_a_file_and_open_it_lazily(tmp_path):
    case = cat.load_case(SAG, {"mesh.segments": 20, "run.t_end": 1.0, "run.stop_when_settled": False})
    result = cat.simulate(case, tmp_path / "run.nc", progress=False)
    assert result.path == tmp_path / "run.nc" and result.status == "complete"
    with cat.open_output(result.path) as ds:
        assert ds.sizes["time"] == 3 and ds.attrs["kind"] == "run"
        z_end = float(ds.z.isel(time=-1, s=10))
    assert z_end < 0
    loaded = result.dataset()
    assert float(loaded.z.isel(time=-1, s=10)) == z_end
    with pytest.raises(cat.CaseError, match="already exists"):
        cat.simulate(case, tmp_path / "run.nc", progress=False)
    assert cat.simulate(case, tmp_path / "run.nc", overwrite=True, progress=False).status == "complete"


def test_in_memory_run_that_fails_keeps_its_file_and_says_where(private_tmpdir):
    case = cat.load_case({
        "mesh": {"segments": 10},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0],
                       "motion": {"type": "sine", "amplitude": [0.2, 0.2], "frequency": 5e3}},
                 "b": {"kind": "fixed", "position": [0.5, 0.0]}},
        "run": {"t_end": 10.0, "output_interval": 0.001, "max_num_steps": 50},
    })
    with pytest.raises(cat.SolverFailure, match="IDA") as info:
        cat.simulate(case, None, progress=False)
    notes = getattr(info.value, "__notes__", [])
    assert notes and "the output up to the stop is in" in notes[0]
    kept = Path(notes[0].rsplit(" ", 1)[-1])
    assert kept.is_file() and private_tmpdir in kept.parents
    with cat.open_output(kept) as ds:
        assert ds.attrs["status"] == "failed"


def test_invalid_case_in_memory_leaves_nothing(private_tmpdir):
    case = cat.load_case({"string": {"stiffness": "inf"},
                          "ends": {"b": {"kind": "fixed", "position": [0.5, 0.0]}}})
    with pytest.raises(cat.CaseError, match="finite stiffness"):
        cat.simulate(case, None, progress=False)
    assert list(private_tmpdir.iterdir()) == []


@pytest.fixture
def eager_bar(monkeypatch):
    """The progress bar without its one-second delay (so a short run shows it)."""
    import catenaria.integrate as integrate

    calls = []
    real = integrate.tqdm

    def bar(*args, **kwargs):
        calls.append(dict(kwargs))
        kwargs["delay"] = 0.0
        kwargs["mininterval"] = 0.0
        return real(*args, **kwargs)

    monkeypatch.setattr(integrate, "tqdm", bar)
    return calls


def test_progress_bar_shows_time_steps_and_eta(eager_bar, capsys):
    case = cat.load_case(SAG, {"mesh.segments": 20, "run.t_end": 2.0, "run.stop_when_settled": False})
    cat.simulate(case, None, progress=True)
    err = capsys.readouterr().err
    assert eager_bar[0]["delay"] == 1.0 and eager_bar[0]["disable"] is False  # only runs longer than 1 s
    assert "t=2/2" in err and "steps=" in err and "<" in err  # simulated time, steps, elapsed<remaining


def test_quiet_cli_run_has_no_progress_bar(eager_bar, tmp_path, capsys):
    from catenaria.cli import main

    out = tmp_path / "q.nc"
    assert main(["run", str(SAG), "-o", str(out), "--quiet", "--set", "mesh.segments=20",
                 "--set", "run.t_end=1.0", "--set", "run.stop_when_settled=false"]) == 0
    captured = capsys.readouterr()
    assert eager_bar[0]["disable"] is True
    assert "steps=" not in captured.err and "steps=" not in captured.out
    assert captured.out.startswith("complete: reached t_end = 1")
