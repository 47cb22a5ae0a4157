"""The operating system's side of the files: names, directories, a full disk, signals, ``kill -9``.

Subprocess tests run the real ``catenaria`` command (``python -m
catenaria.cli``) so that limits (``ulimit -f``) and signals act on a process
of their own.
"""

from __future__ import annotations

import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.output import check_writable, open_output, partial_path, require_finite

SAG = """\
title = "os test: damped sag between two supports"

[string]
stiffness = 2.0

[gravity]
ramp_time = 2.0

[ends.a]
kind = "fixed"
position = [0.0, 0.0]

[ends.b]
kind = "fixed"
position = [0.8, 0.0]

[mesh]
segments = 50

[damping]
drag = 2.0

[initial]
shape = "parabola"

[run]
t_end = 90.0
output_interval = 0.5
"""

# a support shaken for ever: a run that only ends when it is stopped
SHAKEN = """\
title = "os test: a support shaken for ever"

[string]
stiffness = 20.0

[ends.a]
kind = "fixed"
position = [0.0, 0.0]
motion = {type = "sine", amplitude = [0.05, 0.0], frequency = 1.0}

[ends.b]
kind = "fixed"
position = [0.6, 0.0]

[mesh]
segments = 60

[run]
t_end = 100000.0
output_interval = 1.0   # records come in bursts with quiet spells between them (the kill lands in one)
"""


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "catenaria.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture
def sag(tmp_path) -> Path:
    path = tmp_path / "sag.toml"
    path.write_text(SAG)
    return path


# ---------------------------------------------------------------------- names and directories
def test_too_long_output_name_is_bad_input(sag, tmp_path, capsys):
    out = tmp_path / ("a" * 300 + ".nc")
    assert main(["run", str(sag), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: output") and "Traceback" not in err
    assert "303 bytes long" in err and "at most 246 bytes" in err
    # the limit counts the temporary .NAME.partial: 247 bytes is refused, 246 accepted
    with pytest.raises(CaseError, match="247 bytes long"):
        check_writable(tmp_path / ("b" * 244 + ".nc"))
    assert check_writable(tmp_path / ("b" * 243 + ".nc")).name == "b" * 243 + ".nc"


def test_output_naming_a_directory_is_refused(sag, tmp_path, capsys):
    """``-o newdir/`` or ``-o existing_dir``: -o names a file; nothing is guessed or written."""
    for out in (f"{tmp_path}/newdir/", str(tmp_path)):
        assert main(["run", str(sag), "-o", out, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "is a directory; -o names the file to write, e.g." in err and "OUT.nc" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sag.toml"]  # no file named newdir
    assert main(["statics", str(sag), "-o", f"{tmp_path}/newdir/"]) == 2


# ---------------------------------------------------------------------- a full disk
def _limit_file_size(nbytes: int):
    def preexec() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return preexec


def test_full_disk_mid_run_stops_cleanly_and_keeps_a_readable_file(sag, tmp_path):
    """``ulimit -f``: exit 4 with one line, and the file holds every record flushed before."""
    whole = tmp_path / "whole.nc"
    p = _cli("run", str(sag), "-o", str(whole), "--quiet")
    assert p.wait(timeout=300) == 0, p.stderr.read()
    with open_output(whole) as ds:
        n_whole = ds.sizes["time"]
    assert n_whole == 181

    out = tmp_path / "full.nc"
    # below the whole output (~0.8 MB): before issue 20 the writer kept a 1 MiB margin, and 1.5 MB (3 * 2**19)
    # was "full" although the whole run fits in it (and now does)
    p = _cli("run", str(sag), "-o", str(out), "--quiet", preexec_fn=_limit_file_size(2**19))
    assert p.wait(timeout=300) == 4
    err = p.stderr.read()
    assert err.startswith("catenaria: error: output") and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert "no room for the next" in err and "file-size limit" in err and "keeps every output time" in err
    assert not partial_path(out).exists()
    with open_output(out, "run") as ds:
        assert ds.attrs["status"] == "failed" and "no room" in ds.attrs["status_reason"]
        n = ds.sizes["time"]
        assert 10 <= n < n_whole
        np.testing.assert_array_equal(ds["time"].values, 0.5 * np.arange(n))
        require_finite(ds.load(), out)
        with open_output(whole) as ref:  # the records it kept are the run's own
            np.testing.assert_array_equal(ds["x"].values, ref["x"].values[:n])


# ---------------------------------------------------------------------- signals
def _wait_until_loaded(p: subprocess.Popen, library: str, timeout: float = 120) -> None:
    """Wait until the child has mapped a shared library (it is importing that module)."""
    maps = Path(f"/proc/{p.pid}/maps")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        if library in maps.read_text():
            return
        time.sleep(0.002)
    raise AssertionError(f"the child never loaded {library} (exit code {p.poll()})")


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc to see what the child imports")
@pytest.mark.parametrize("library", ["_multiarray_umath", "_pydantic_core"])
def test_ctrl_c_while_importing_exits_130_without_traceback(sag, tmp_path, library):
    """SIGINT while the heavy modules load (numpy, then pydantic for the case): exit 130, one line."""
    p = _cli("run", str(sag), "-o", str(tmp_path / "out.nc"), "--quiet")
    _wait_until_loaded(p, library)
    p.send_signal(signal.SIGINT)
    code = p.wait(timeout=120)
    err = p.stderr.read()
    assert code == 130, (code, err)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.strip().splitlines()[-1].startswith("catenaria: ")


@pytest.mark.slow
def test_kill_9_leaves_a_partial_that_info_reads_and_restart_continues(tmp_path, capsys):
    """``kill -9`` mid-run: the .partial is readable to its last flush, info says so, --restart goes on."""
    case = tmp_path / "shaken.toml"
    case.write_text(SHAKEN)
    out = tmp_path / "shaken.nc"
    partial = partial_path(out)
    p = _cli("run", str(case), "-o", str(out), "--quiet")
    # kill between two flushes: a flush is a burst of writes (the file's mtime changes) after a
    # quiet spell; wait for the header and three flushes of records, then 0.2 s of quiet
    bursts, last, seen = 0, None, time.monotonic()
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (bursts >= 4 and time.monotonic() - seen > 0.2):
        time.sleep(0.005)
        try:
            mtime = partial.stat().st_mtime_ns
        except FileNotFoundError:
            continue
        if mtime != last:
            if time.monotonic() - seen > 0.1 or last is None:
                bursts += 1
            last, seen = mtime, time.monotonic()
    p.send_signal(signal.SIGKILL)
    assert p.wait(timeout=30) == -signal.SIGKILL
    assert bursts >= 4 and partial.exists() and not out.exists()

    with open_output(partial, "run") as ds:
        assert ds.attrs["status"] == "running"
        n = ds.sizes["time"]
        t = ds["time"].values
        assert n >= 10 and np.all(np.diff(t) > 0)
        np.testing.assert_allclose(t, 1.0 * np.arange(n), rtol=0, atol=1e-9)
        require_finite(ds.load(), partial)
        last_x = ds["x"].values[-1]
    assert main(["info", str(partial)]) == 0
    info = capsys.readouterr().out
    assert "running (incomplete: the writer never closed this file (the run was killed" in info
    assert f"{n} output times" in info

    cont = tmp_path / "cont.nc"
    t_end = float(t[-1]) + 0.2
    assert main(["run", str(case), "--restart", str(partial), "-o", str(cont), "--quiet",
                 "--set", f"run.t_end={t_end!r}"]) == 0
    with open_output(cont, "run") as ds:
        assert ds.attrs["status"] == "complete"
        assert float(ds["time"][0]) == float(t[-1]) and float(ds["time"][-1]) == pytest.approx(t_end)
        np.testing.assert_array_equal(ds["x"].values[0], last_x)  # it starts where the killed run stopped


def test_input_file_checks_are_made_before_heavy_work(tmp_path, capsys):
    """A directory as case file or run file: bad input, named."""
    assert main(["threshold", str(tmp_path)]) == 2
    assert "is a directory, not a file" in capsys.readouterr().err
    assert main(["info", str(tmp_path)]) == 2
    assert "is a directory, not a file" in capsys.readouterr().err

