"""Error paths of ``catenaria run`` with the real modules, in-process through ``cli.main``.

Complements ``tests/test_cli.py`` (whose bad-input table already has
``mesh.segments = 1`` and a redistribution chord longer than ``l``, with
stand-in statics/integrate): here each bad-input class of a *run* gives its
message and exit code 2 before anything is written, a solver failure gives
exit 3 with its time and statistics and a readable file, and an existing
output is never replaced without ``--overwrite``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from catenaria.cli import main
from catenaria.output import open_output, partial_path

CASE_TEXT = """\
title = "cli error paths: elastic string between two supports"

[string]
stiffness = 2.0

[ends.a]
kind = "fixed"
position = [0.0, 0.0]

[ends.b]
kind = "fixed"
position = [0.5, 0.0]

[mesh]
segments = 8

[run]
t_end = 2.0
output_interval = 0.5
"""


@pytest.fixture
def case_file(tmp_path) -> Path:
    path = tmp_path / "case.toml"
    path.write_text(CASE_TEXT)
    return path


def _run(case_file: Path, out: Path, *sets: str, extra: tuple[str, ...] = ()) -> int:
    argv = ["run", str(case_file), "-o", str(out), "--quiet", *extra]
    for s in sets:
        argv += ["--set", s]
    return main(argv)


BAD_RUNS = [
    pytest.param(["ends.b.kind=hinged"], ["ends.b.kind = 'hinged'", "'fixed', 'free', 'force' or 'spring'"],
                 id="unknown-support-kind"),
    pytest.param(['ends.a.motion={type="table", times=[0, 2, 1], values=[[0, 0], [0.1, 0], [0.2, 0]]}'],
                 ["ends.a.motion", "times", "strictly increasing", "times[1] = 2.0 >= times[2] = 1.0"],
                 id="non-increasing-time-table"),
    pytest.param(["damping.drag=-1"], ["damping.drag = -1", "greater than or equal to 0"], id="negative-damping"),
    pytest.param(["damping.internal=-0.1"], ["damping.internal = -0.1"], id="negative-internal-damping"),
    pytest.param(["ends.b.release_time=5"], ["ends.b.release_time = 5", "inside the run", "run.t_end = 2"],
                 id="release-after-the-run"),
    pytest.param(["ends.b.release_time=0"], ["ends.b.release_time = 0", "inside the run"],
                 id="release-at-the-start"),
    pytest.param(["string.stiffness=inf"], ["string.stiffness = inf", "finite stiffness", "catenaria statics"],
                 id="infinite-stiffness-in-a-run"),
    pytest.param(["string.model=redistribution", "initial.shape=straight"],
                 ["initial.shape = 'straight'", "chord between the supports is 0.5",
                  "cannot be built (rejected)"],
                 id="straight-redistribution-wire-chord-below-l"),
]


@pytest.mark.parametrize("sets, needles", BAD_RUNS)
def test_bad_run_input_exits_2_with_its_message(sets, needles, case_file, tmp_path, capsys):
    out = tmp_path / "out.nc"
    assert _run(case_file, out, *sets) == 2
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: ") and "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists() and not partial_path(out).exists()  # rejected before any work


@pytest.fixture
def elastic_run(case_file, tmp_path) -> Path:
    """A short elastic run: its last state is stretched (sum L != l)."""
    old = tmp_path / "elastic.nc"
    assert _run(case_file, old, "run.t_end=0.5", "run.output_interval=0.25") == 0
    return old


def test_initial_file_whose_length_is_wrong_is_rejected(elastic_run, case_file, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "redis.nc"
    assert _run(case_file, out, "string.model=redistribution", "initial.shape=file",
                f"initial.file={str(elastic_run)!r}") == 2
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: initial.file")
    assert "differs from string.length" in err and "rejected" in err
    assert not out.exists()


def test_initial_file_with_another_mesh_is_rejected(elastic_run, case_file, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "other.nc"
    assert _run(case_file, out, "mesh.segments=12", "initial.shape=file", f"initial.file={str(elastic_run)!r}") == 2
    err = capsys.readouterr().err
    assert "initial.file" in err and "9 nodes" in err and "13 nodes" in err and "rejected" in err
    assert not out.exists()


def test_solver_failure_exits_3_with_time_and_statistics(case_file, tmp_path, capsys):
    """A support shaken far too fast for the step budget: IDA gives up, the file stays readable."""
    out = tmp_path / "fast.nc"
    rc = _run(case_file, out, "mesh.segments=10",
              'ends.a.motion={type="sine", amplitude=[0.2, 0.2], frequency=5e3}',
              "run.t_end=10.0", "run.output_interval=0.001", "run.max_num_steps=50")
    assert rc == 3
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: IDA") and "Traceback" not in err
    assert "t = " in err and "steps" in err and "last step" in err  # where and with what statistics
    assert out.exists() and not partial_path(out).exists()
    with open_output(out) as ds:
        assert ds.attrs["status"] == "failed" and "IDA" in ds.attrs["status_reason"]
        assert ds.sizes["time"] >= 1 and int(ds.attrs["solver_steps"]) > 0
        assert float(ds.attrs["solver_wall_time"]) > 0


def test_existing_output_is_kept_unless_overwrite(case_file, tmp_path, capsys):
    out = tmp_path / "run.nc"
    out.write_bytes(b"an earlier result")
    assert _run(case_file, out, "run.t_end=0.5", "run.output_interval=0.25") == 2
    err = capsys.readouterr().err
    assert "already exists" in err and "--overwrite" in err
    assert out.read_bytes() == b"an earlier result"  # untouched
    assert _run(case_file, out, "run.t_end=0.5", "run.output_interval=0.25", extra=("--overwrite",)) == 0
    with open_output(out) as ds:
        assert ds.attrs["status"] == "complete" and float(ds.time[-1]) == 0.5
    # a finished run file is just as protected
    assert _run(case_file, out, "run.t_end=1.0", "run.output_interval=0.25") == 2
    with open_output(out) as ds:
        assert float(ds.time[-1]) == 0.5
