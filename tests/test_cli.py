"""The command line: help, bad input (exit 2, no traceback), commands, exit codes."""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
import tomllib
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from catenaria.case import load_case
from catenaria.cli import main
from catenaria.compare import compare_to_static
from catenaria.errors import EventStop, NoEquilibrium, SolverFailure
from catenaria.output import RunWriter, open_output, write_static

sys.path.insert(0, str(Path(__file__).parent))
from test_output import analytic_hanging, make_state  # noqa: E402

CASE_TEXT = """\
title = "cli test: elastic string hanging from one end"

[string]
length = 1.0
density = 1.0
stiffness = 2.0

[ends.a]
kind = "fixed"
position = [0.0, 0.0]

[ends.b]
kind = "free"

[mesh]
segments = 8

[initial]
shape = "straight"
direction = [1.0, 0.0]

[run]
t_end = 2.0
output_interval = 0.5
"""


@pytest.fixture
def case_file(tmp_path) -> Path:
    path = tmp_path / "case.toml"
    path.write_text(CASE_TEXT)
    return path


def real_module_has(module: str, name: str) -> bool:
    try:
        return hasattr(importlib.import_module(module), name)
    except ImportError:
        return False


@pytest.fixture
def fake_statics(monkeypatch):
    """A stand-in for catenaria.statics: the analytic hanging string, a fixed threshold."""
    mod = types.ModuleType("catenaria.statics")
    mod.calls = []

    def solve_static(case, s=None):
        mod.calls.append(case)
        return analytic_hanging(case)

    def threshold(case):
        return 0.1373

    mod.solve_static = solve_static
    mod.threshold = threshold
    monkeypatch.setitem(sys.modules, "catenaria.statics", mod)
    return mod


@dataclass
class FakeResult:
    status: str
    path: Path
    message: str


@pytest.fixture
def fake_integrate(monkeypatch):
    mod = types.ModuleType("catenaria.integrate")
    mod.calls = []
    mod.outcome = "complete"

    def simulate(case, path, *, overwrite=False, progress=True, restart=None):
        mod.calls.append(dict(case=case, path=path, overwrite=overwrite, progress=progress, restart=restart))
        if isinstance(mod.outcome, BaseException):
            raise mod.outcome
        return FakeResult(mod.outcome, Path(path), f"fake run: {mod.outcome}")

    mod.simulate = simulate
    monkeypatch.setitem(sys.modules, "catenaria.integrate", mod)
    return mod


# ---------------------------------------------------------------------- help
@pytest.mark.parametrize("command", ["statics", "threshold", "run", "compare", "info"])
def test_help_of_each_subcommand(command, capsys):
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: catenaria {command}")
    if command in ("statics", "threshold", "run"):
        assert "--set" in out
    if command in ("statics", "run"):
        assert "--overwrite" in out and "-o" in out
    if command == "run":
        assert "--restart" in out and "--quiet" in out


def test_top_level_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("statics", "threshold", "run", "compare", "info"):
        assert command in out


def test_usage_errors_exit_2(case_file, capsys):
    assert main([]) == 2
    assert main(["statics", str(case_file)]) == 2  # -o is required
    assert main(["bogus"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err


# ---------------------------------------------------------------------- bad input
BAD_INPUTS = [
    (["--set", "string.length=-1"], "string.length"),
    (["--set", "string.density=0"], "string.density"),
    (["--set", "string.stiffness=0"], "string.stiffness"),
    (["--set", "mesh.segments=1"], "mesh.segments"),
    (["--set", "string.length=nan"], "string.length"),
    (["--set", "string.lenght=2"], "known keys here: model, length, density, stiffness"),
    (["--set", "mesh.segments=many"], "mesh.segments"),
    (["--set", "string.density=[1, 2]"], "string.density"),
    (
        ["--set", "string.model=redistribution", "--set", "ends.b.kind=fixed",
         "--set", "ends.b.position=[2.0, 0.0]"],
        "chord",
    ),
    (["--set", "string.length"], "expected dotted.key=value"),
    (["--set", "=3"], "missing key"),
]


@pytest.mark.parametrize("command", ["statics", "threshold", "run"])
@pytest.mark.parametrize("extra, needle", BAD_INPUTS)
def test_bad_input_exits_2_naming_the_field(command, extra, needle, case_file, tmp_path, capsys,
                                           fake_statics, fake_integrate):
    argv = [command, str(case_file), *extra]
    if command != "threshold":
        argv += ["-o", str(tmp_path / "out.nc")]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert captured.err.startswith("catenaria: error: ")
    assert needle in captured.err
    assert len(captured.err.strip().splitlines()) <= 3
    assert not fake_statics.calls and not fake_integrate.calls  # rejected before any work
    assert not (tmp_path / "out.nc").exists()


def test_missing_case_file(tmp_path, capsys):
    assert main(["threshold", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err
    assert "nope.toml" in err and "cannot be read" in err and "Traceback" not in err


def test_malformed_case_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[string\nlength = 1\n")
    assert main(["threshold", str(bad)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["compare", "info"])
def test_missing_or_foreign_output_file(command, tmp_path, case_file, capsys):
    assert main([command, str(tmp_path / "missing.nc")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main([command, str(case_file)]) == 2
    err = capsys.readouterr().err
    assert "not a readable netCDF" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--set", "string.length=nan"], "string.length"),
        (["--set", "string.lenght=2"], "known keys here"),
        (["--set", "mesh.segments=1"], "mesh.segments"),
    ],
)
def test_bad_input_in_a_real_subprocess(extra, needle, case_file, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "catenaria.cli", "statics", str(case_file), "-o", str(tmp_path / "o.nc"), *extra],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("catenaria: error: ")
    assert needle in proc.stderr


def test_missing_file_in_a_real_subprocess(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "catenaria.cli", "info", str(tmp_path / "missing.nc")],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "missing.nc" in proc.stderr


def test_help_in_a_real_subprocess():
    proc = subprocess.run([sys.executable, "-m", "catenaria.cli", "run", "--help"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: catenaria run")


# ---------------------------------------------------------------------- statics / threshold (fake statics)
def test_statics_writes_the_overridden_case(case_file, tmp_path, capsys, fake_statics):
    out = tmp_path / "static.nc"
    rc = main(["statics", str(case_file), "-o", str(out), "--set", "mesh.segments=12",
               "--set", "title='overridden'"])
    assert rc == 0, capsys.readouterr().err
    line = capsys.readouterr().out.strip()
    assert len(line.splitlines()) == 1 and str(out) in line and "hanging" in line
    with open_output(out) as ds:
        assert ds.attrs["kind"] == "static"
        assert ds.sizes["s"] == 13
        case = load_case(tomllib.loads(ds.attrs["case"]))
        assert "catenaria statics" in ds.attrs["history"]
        assert "mesh.segments=12" in ds.attrs["history"]
    assert case.mesh.segments == 12 and case.title == "overridden"
    assert fake_statics.calls[0] == case


def test_statics_refuses_to_overwrite_before_solving(case_file, tmp_path, capsys, fake_statics):
    out = tmp_path / "static.nc"
    out.write_bytes(b"keep me")
    assert main(["statics", str(case_file), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--overwrite" in err and str(out) in err
    assert out.read_bytes() == b"keep me"
    assert not fake_statics.calls
    assert main(["statics", str(case_file), "-o", str(out), "--overwrite"]) == 0
    with open_output(out) as ds:
        assert ds.attrs["kind"] == "static"


def test_threshold_prints_the_number(case_file, capsys, fake_statics):
    assert main(["threshold", str(case_file)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("threshold SE = 0.1373")
    assert "w l / 2 = 0.5" in out


def test_no_equilibrium_exits_3_with_threshold(case_file, tmp_path, capsys, fake_statics):
    def no_eq(case):
        raise NoEquilibrium("no smooth equilibrium for SE = 0.05", threshold=0.1373)

    fake_statics.solve_static = no_eq
    assert main(["statics", str(case_file), "-o", str(tmp_path / "o.nc")]) == 3
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: no smooth equilibrium")
    assert "0.1373" in err and "Traceback" not in err
    assert not (tmp_path / "o.nc").exists()


# ---------------------------------------------------------------------- run (fake integrate)
@pytest.mark.parametrize(
    "outcome, code",
    [
        ("complete", 0),
        ("settled", 0),
        ("interrupted", 130),
        ("failed", 3),
        ("event", 3),
        (SolverFailure("IDA failed at t = 1"), 3),
        (EventStop("stretch collapsed at s = 0.5"), 3),
        (KeyboardInterrupt(), 130),
    ],
)
def test_run_exit_codes(outcome, code, case_file, tmp_path, capsys, fake_integrate):
    fake_integrate.outcome = outcome
    out = tmp_path / "run.nc"
    assert main(["run", str(case_file), "-o", str(out), "--quiet", "--set", "damping.drag=3"]) == code
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    call = fake_integrate.calls[0]
    assert call["case"].damping.drag == 3.0
    assert call["progress"] is False and call["overwrite"] is False and call["restart"] is None
    assert Path(call["path"]) == out
    if isinstance(outcome, Exception):
        assert captured.err.startswith("catenaria: error: ") and str(outcome) in captured.err


def test_run_passes_restart_and_overwrite(case_file, tmp_path, fake_integrate):
    old = tmp_path / "old.nc"
    old.write_bytes(b"x")
    out = tmp_path / "run.nc"
    out.write_bytes(b"x")
    assert main(["run", str(case_file), "-o", str(out), "--overwrite", "--restart", str(old)]) == 0
    call = fake_integrate.calls[0]
    assert call["overwrite"] is True and call["progress"] is True and Path(call["restart"]) == old


def test_run_checks_paths_before_simulating(case_file, tmp_path, capsys, fake_integrate):
    out = tmp_path / "run.nc"
    out.write_bytes(b"x")
    assert main(["run", str(case_file), "-o", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["run", str(case_file), "-o", str(tmp_path / "new.nc"), "--restart",
                 str(tmp_path / "missing.nc")]) == 2
    assert "missing.nc" in capsys.readouterr().err
    assert main(["run", str(case_file), "-o", str(tmp_path / "no" / "dir.nc")]) == 2
    assert not fake_integrate.calls


# ---------------------------------------------------------------------- compare / info
def write_fake_run(path: Path, case_file: Path, offset: float = 0.0, status: str = "settled"):
    """A run file whose last state is the analytic equilibrium shifted by ``offset`` in x."""
    case = load_case(case_file)
    sol = analytic_hanging(case)
    n = case.mesh.segments + 1
    with RunWriter(path, case, sol.s, 2) as w:
        w.append(0.0, make_state(0, n, 2))
        last = {
            "position": sol.position + np.array([offset, 0.0]),
            "velocity": np.zeros((n, 2)),
            "stretch": sol.stretch, "tension": sol.tension,
            "segment_stretch": sol.segment_stretch, "segment_tension": sol.segment_tension,
            "theta": 0.0, "length_error": 0.0, "gravity": 1.0, "kinetic": 0.0, "elastic": 0.1,
            "gravitational": -0.5, "dissipated": 0.4, "work": 0.0,
            "force_a": sol.force_a + np.array([0.0, 1e-3]), "force_b": sol.force_b,
        }
        w.append(10.0, last)
        w.set_attrs(solver_steps=321, solver_wall_time=0.25, settled=status == "settled",
                    settle_time=9.5, events="")
        w.set_status(status, "settled at t = 9.5")
    return case, sol


def test_compare_to_static_values(case_file, tmp_path, fake_statics):
    path = tmp_path / "run.nc"
    write_fake_run(path, case_file, offset=2e-3)
    with open_output(path) as ds:
        r = compare_to_static(ds)
    assert r["time"] == 10.0
    assert r["max_distance"] == pytest.approx(2e-3)
    assert r["rms_distance"] == pytest.approx(2e-3)
    assert r["max_stretch_difference"] == 0.0
    np.testing.assert_allclose(r["force_a_difference"], [0.0, 1e-3], atol=1e-15)
    assert r["force_b_difference_norm"] == 0.0
    assert r["theta_difference"] == 0.0


def test_compare_command(case_file, tmp_path, capsys, fake_statics):
    path = tmp_path / "run.nc"
    write_fake_run(path, case_file, offset=2e-3)
    assert main(["compare", str(path)]) == 0
    out = capsys.readouterr().out
    assert "node distance" in out and "2.000e-03" in out
    assert "Theta" in out and "force at a" in out
    assert len(fake_statics.calls) == 1 and fake_statics.calls[0].mesh.segments == 8


def test_compare_rejects_static_file(case_file, tmp_path, capsys):
    case = load_case(case_file)
    write_static(analytic_hanging(case), case, tmp_path / "s.nc")
    assert main(["compare", str(tmp_path / "s.nc")]) == 2
    assert "run file" in capsys.readouterr().err


def test_info_on_run_and_static(case_file, tmp_path, capsys):
    run = tmp_path / "run.nc"
    case, sol = write_fake_run(run, case_file)
    assert main(["info", str(run)]) == 0
    out = capsys.readouterr().out
    for needle in ("cli test", "kind", "run", "elastic", "hanging", "segments N", "8", "settled",
                   "9.5", "solver_steps", "321", "2 output times", "t = 0 .. 10"):
        assert needle in out, needle
    write_static(sol, case, tmp_path / "s.nc")
    assert main(["info", str(tmp_path / "s.nc")]) == 0
    out = capsys.readouterr().out
    assert "static" in out and "Theta" in out and "closed_form" in out


# ---------------------------------------------------------------------- the real modules
needs_statics = pytest.mark.skipif(
    not real_module_has("catenaria.statics", "solve_static"), reason="catenaria.statics not written yet"
)
needs_integrate = pytest.mark.skipif(
    not real_module_has("catenaria.integrate", "simulate"), reason="catenaria.integrate not written yet"
)


@needs_statics
def test_real_statics_hanging_elastic(case_file, tmp_path, capsys):
    out = tmp_path / "static.nc"
    assert main(["statics", str(case_file), "-o", str(out)]) == 0, capsys.readouterr().err
    with open_output(out) as ds:
        # hanging straight down: z(l) = -(l + w l^2 / (2 SE)) = -(1 + 1/4)
        assert float(ds["z"][-1]) == pytest.approx(-1.25, rel=1e-3)
        assert np.max(np.abs(ds["x"].values)) < 1e-9
        assert float(ds["force_a_z"]) == pytest.approx(1.0, rel=1e-6)


@needs_statics
def test_real_threshold(tmp_path, capsys):
    case = tmp_path / "redis.toml"
    case.write_text(
        'title = "redistribution between fixed ends"\n'
        '[string]\nmodel = "redistribution"\nstiffness = 1.0\n'
        '[ends.a]\nkind = "fixed"\nposition = [0.0, 0.0]\n'
        '[ends.b]\nkind = "fixed"\nposition = [0.7, 0.0]\n'
        '[mesh]\nsegments = 20\n'
    )
    assert main(["threshold", str(case)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert out.startswith("threshold SE = ")
    value = float(out.split("=")[1].split()[0])
    assert math.isfinite(value) and value > 0


@needs_integrate
@needs_statics
def test_real_run_then_compare_and_info(case_file, tmp_path, capsys):
    out = tmp_path / "run.nc"
    rc = main(["run", str(case_file), "-o", str(out), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    with open_output(out) as ds:
        assert ds.attrs["kind"] == "run" and ds.attrs["status"] in ("complete", "settled")
        assert ds.sizes["time"] >= 2
    assert main(["compare", str(out)]) == 0
    assert main(["info", str(out)]) == 0
    assert main(["run", str(case_file), "-o", str(out), "--quiet"]) == 2  # no silent overwrite


@needs_integrate
@pytest.mark.slow
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_real_run_interrupted_keeps_the_output(signame, case_file, tmp_path):
    """Ctrl-C (or SIGTERM) during a run: exit 130, no traceback, a readable file marked interrupted."""
    import signal
    import time

    from catenaria.output import partial_path, read_last_state

    out = tmp_path / "long.nc"
    proc = subprocess.Popen(
        [sys.executable, "-m", "catenaria.cli", "run", str(case_file), "-o", str(out), "--quiet",
         "--set", "run.t_end=1e7", "--set", "run.output_interval=0.05", "--set", "mesh.segments=20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # not ignored, even under nohup/&
    )
    try:
        deadline = time.monotonic() + 60
        while not partial_path(out).exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert out.exists() and not partial_path(out).exists()
    with open_output(out) as ds:
        assert ds.attrs["status"] == "interrupted"
        n = ds.sizes["time"]
        assert n >= 2
        assert np.all(np.isfinite(ds["x"].values)) and np.all(np.isfinite(ds["kinetic"].values))
    last = read_last_state(out)
    assert last["time"] > 0
