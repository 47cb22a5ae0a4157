"""``catenaria run CASE --restart OLD.nc -o NEW.nc``: a split run continues exactly.

The restart takes positions, velocities, time and the accumulated
dissipated / work energies from the last record of OLD.nc and recomputes the
multipliers; time is absolute, so time functions keep their phase.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import tomli_w
import xarray as xr

import catenaria as cat
from catenaria.cli import main

SPLIT = 1.5  # an output time (output_interval 0.1)
T_END = 3.0
AMPLITUDE, FREQUENCY = [0.03, 0.02], 0.7


def _case_data(model: str, release: float | None = None) -> dict:
    b = {"kind": "fixed", "position": [0.7, 0.0]}
    if release is not None:
        b["release_time"] = release
    return {
        "title": f"restart test ({model})",
        "string": {"model": model, "stiffness": 5.0},
        "gravity": {"g": 1.0, "ramp_time": 0.5},
        "mesh": {"segments": 20},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0],
                       "motion": {"type": "sine", "amplitude": AMPLITUDE, "frequency": FREQUENCY}},
                 "b": b},
        "initial": {"shape": "parabola"},
        "run": {"t_end": T_END, "output_interval": 0.1, "rtol": 1e-10, "atol": 1e-12},
    }


STATE = ("x", "z", "vx", "vz")


def _max_state_difference(a: xr.Dataset, b: xr.Dataset) -> float:
    return max(float(np.abs(a[k].values - b[k].values).max()) for k in STATE)


def _split_run_through_the_cli(tmp_path, data):
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    full, first, second = tmp_path / "full.nc", tmp_path / "first.nc", tmp_path / "second.nc"
    assert main(["run", str(path), "-o", str(full), "--quiet"]) == 0
    assert main(["run", str(path), "-o", str(first), "--quiet", "--set", f"run.t_end={SPLIT}"]) == 0
    assert main(["run", str(path), "--restart", str(first), "-o", str(second), "--quiet"]) == 0
    return [_load(p) for p in (full, first, second)]


def _load(path):
    with cat.open_output(path) as ds:
        return ds.load()


@pytest.mark.slow
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_split_and_restarted_run_equals_the_uninterrupted_run(model, tmp_path):
    full, first, second = _split_run_through_the_cli(tmp_path, _case_data(model))
    assert "restarted from" in second.attrs["notes"] and second.attrs["status"] == "complete"
    # the restart starts from the last record of the first part, exactly
    assert float(second.time[0]) == SPLIT == float(first.time[-1])
    assert _max_state_difference(second.isel(time=0), first.isel(time=-1)) <= 1e-15  # round-off
    for key in ("dissipated", "work"):
        assert float(second[key][0]) == float(first[key][-1])
    # same output times, same trajectory, same final state
    after = full.sel(time=slice(SPLIT - 1e-9, None))
    np.testing.assert_allclose(second.time.values, after.time.values, rtol=0, atol=1e-12)
    diff_final = _max_state_difference(second.isel(time=-1), full.isel(time=-1))
    diff_all = _max_state_difference(second, after)
    energies = max(abs(float(second[k][-1] - full[k][-1])) for k in ("dissipated", "work", "kinetic"))
    print(f"{model}: final state {diff_final:.2e}, whole continuation {diff_all:.2e}, energies {energies:.2e}")
    assert diff_final <= 1e-8 and diff_all <= 1e-8
    assert energies <= 1e-8
    assert float(full.dissipated[-1]) > 0.01 and abs(float(full.work[-1])) > 1e-3  # not trivially zero
    if model == "redistribution":
        assert abs(float(second.theta[-1] - full.theta[-1])) <= 1e-7  # recomputed multiplier
        assert float(np.abs(second.length_error).max()) <= 1e-10
    # the support motion keeps its phase: absolute time continues
    t = second.time.values
    np.testing.assert_allclose(second.x.isel(s=0).values, AMPLITUDE[0] * np.sin(2 * math.pi * FREQUENCY * t),
                               rtol=0, atol=1e-12)


@pytest.mark.slow
def test_restart_after_a_release_keeps_the_end_free(tmp_path):
    """Split after end b was let go: the restart is not 'a release outside the run'."""
    full, first, second = _split_run_through_the_cli(tmp_path, _case_data("elastic", release=1.0))
    assert float(second.time[0]) == SPLIT
    assert np.all(second.force_b_x.values == 0.0) and np.all(second.force_b_z.values == 0.0)
    diff = _max_state_difference(second.isel(time=-1), full.isel(time=-1))
    print(f"after a release: final state {diff:.2e}")
    assert diff <= 1e-8


def test_restart_from_an_incompatible_file_is_rejected(tmp_path, capsys):
    data = _case_data("elastic")
    data["run"].update(t_end=0.2, output_interval=0.1, rtol=1e-6)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    old = tmp_path / "old.nc"
    assert main(["run", str(path), "-o", str(old), "--quiet"]) == 0
    capsys.readouterr()
    # another mesh
    assert main(["run", str(path), "--restart", str(old), "-o", str(tmp_path / "a.nc"), "--quiet",
                 "--set", "mesh.segments=10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("catenaria: error: --restart") and "21 nodes" in err and "11 nodes" in err
    # nothing left to run: the file already reached t_end
    assert main(["run", str(path), "--restart", str(old), "-o", str(tmp_path / "b.nc"), "--quiet"]) == 2
    assert "must be later than the restart time 0.2" in capsys.readouterr().err
    assert not (tmp_path / "a.nc").exists() and not (tmp_path / "b.nc").exists()


@pytest.mark.slow
def test_a_run_stopped_by_ctrl_c_continues_with_restart(tmp_path, capsys):
    """SIGINT mid-run: exit 130, a readable file marked interrupted, and --restart carries on exactly."""
    import os
    import signal
    import threading

    data = _case_data("elastic")
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    long, cont, ref = tmp_path / "long.nc", tmp_path / "cont.nc", tmp_path / "ref.nc"
    from catenaria.output import partial_path

    done = threading.Event()

    def ctrl_c_once_running():  # once the run is writing, and well before its end
        while not done.is_set() and not partial_path(long).exists():
            done.wait(0.01)
        if not done.wait(0.5):
            os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=ctrl_c_once_running)
    thread.start()
    try:
        rc = main(["run", str(path), "-o", str(long), "--quiet", "--set", "run.t_end=10000.0"])
    finally:
        done.set()
        thread.join()
    assert rc == 130
    assert "interrupted" in capsys.readouterr().err
    with cat.open_output(long) as ds:
        assert ds.attrs["status"] == "interrupted"
        t_stop = float(ds.time[-1])
    assert t_stop >= 0.1
    t_end = round(t_stop + 1.0, 10)
    assert main(["run", str(path), "--restart", str(long), "-o", str(cont), "--quiet",
                 "--set", f"run.t_end={t_end!r}"]) == 0
    assert main(["run", str(path), "-o", str(ref), "--quiet", "--set", f"run.t_end={t_end!r}"]) == 0
    with cat.open_output(cont) as a, cat.open_output(ref) as b:
        assert float(a.time[0]) == t_stop and float(a.time[-1]) == float(b.time[-1]) == t_end
        diff = _max_state_difference(a.isel(time=-1), b.isel(time=-1))
    print(f"interrupted at t = {t_stop:g}, continued to {t_end:g}: final state {diff:.2e}")
    assert diff <= 1e-8
