"""Sweeps on a LocalCluster of worker processes: values equal single runs, failures, killed workers, resume.

Every test starts real worker processes (a few seconds each on a shared
machine), hence ``slow``; the cases are tiny (N = 20-30, a few time units).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

import catenaria
from catenaria import analysis as an
from catenaria.cli import main
from catenaria.output import open_output, static_dataset
from catenaria.sweeps.assemble import observed_orders

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow

#: a wire hanging from one end, released straight down (the redistribution events test's case)
HANGING = """\
title = "sweep test: hanging from one end"
[string]
stiffness = 2.0
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "free"
[mesh]
segments = 20
[initial]
shape = "straight"
direction = [0.0, -1.0]
[run]
t_end = 60.0
output_interval = 0.5
stop_when_settled = true
"""

#: a damped sag between two supports
SAG = """\
title = "sweep test: sag"
[string]
stiffness = 2.0
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "fixed"
position = [0.6, 0.0]
[mesh]
segments = 20
[damping]
drag = 3.0
[run]
t_end = 30.0
output_interval = 0.25
stop_when_settled = true
"""

SCALARS = ("settle_time", "final_max_distance", "distance_decay_rate", "kinetic_decay_rate", "peak_tension",
           "max_relative_balance_error", "closed_form_distance", "sag", "closed_form_sag", "force_a_x",
           "force_a_z", "force_b_magnitude", "t_final", "solver_steps")


def _single_run_values(case, path: Path) -> dict[str, object]:
    """The same figures from a plain ``simulate`` of the point in this process."""
    try:
        catenaria.simulate(case, path, progress=False)
    except catenaria.CatenariaError:
        pass  # an event stop: its file holds the run up to the event
    with open_output(path) as ds:
        ds = ds.load()
    m = an.relaxation_metrics(ds)
    f = an.end_forces(ds).isel(time=-1)
    out = {k: float(m[k]) for k in m.data_vars}
    out.update({k: float(f[k]) for k in f.data_vars})
    out["sag"] = float(an.sag(ds))
    out["t_final"] = float(ds["time"][-1])
    out["solver_steps"] = float(ds.attrs["solver_steps"])
    try:
        out["closed_form_distance"] = float(an.distance_to_static(ds, "closed_form")["max_distance"][-1])
        sol = catenaria.solve_static(case.at_time(out["t_final"]))
        out["closed_form_sag"] = float(an.sag(static_dataset(sol, case)))
    except catenaria.CatenariaError:
        pass
    out["final_z"] = ds["z"].isel(time=-1).values
    out["status"] = ds.attrs["status"]
    return out


def test_sweep_on_two_worker_processes_equals_single_runs(tmp_path, capsys):
    """Explicit points with a failing one (event): exit 3, the others settle, values as single runs."""
    (tmp_path / "base.toml").write_text(HANGING)
    spec = tmp_path / "sweep.toml"
    spec.write_text('base = "base.toml"\n'
                    '[[points]]\n"string.stiffness" = 2.0\n'
                    '[[points]]\n"string.model" = "redistribution"\n"string.stiffness" = 0.8\n'
                    '[[points]]\n"string.model" = "redistribution"\n"string.stiffness" = 0.4\n')  # < w l / 2
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "2", "--quiet"]) == 3
    captured = capsys.readouterr()
    assert "2 of 3 points ok" in captured.out and "1 point(s) failed" in captured.err
    with xr.open_dataset(out / "sweep.nc") as ds:
        ds = ds.load()
    assert ds.attrs["kind"] == "sweep" and ds.attrs["n_failed"] == 1 and ds.sizes["point"] == 3
    assert list(ds["string_model"].values) == ["elastic", "redistribution", "redistribution"]
    assert list(ds["string_stiffness"].values) == [2.0, 0.8, 0.4]
    assert list(ds["status"].values) == ["settled", "settled", "event"]
    assert "stretch" in str(ds["message"].values[2])
    base = catenaria.load_case(tmp_path / "base.toml")
    overrides = [{"string.stiffness": 2.0}, {"string.model": "redistribution", "string.stiffness": 0.8},
                 {"string.model": "redistribution", "string.stiffness": 0.4}]
    for i, ov in enumerate(overrides):
        case = base.updated(ov)
        single = _single_run_values(case, tmp_path / f"single{i}.nc")
        assert single["status"] == ds["status"].values[i]
        for key in SCALARS:
            if key in single:
                np.testing.assert_allclose(float(ds[key][i]), single[key], rtol=1e-12, atol=0, err_msg=key)
        z = single["final_z"]
        np.testing.assert_allclose(ds["final_z"].values[i, : z.size], z, rtol=1e-12, atol=1e-15)
    # physics of the settled points: the support carries the whole weight w l, the free end nothing
    for i in (0, 1):
        assert float(ds["force_a_z"][i]) == pytest.approx(1.0, rel=1e-8)
        assert float(ds["force_b_magnitude"][i]) == pytest.approx(0.0, abs=1e-8)
    # the report of the sweep file
    assert main(["report", str(out / "sweep.nc"), "-o", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "summary.md").read_text()
    assert "## Failed points" in text and "event" in text and (tmp_path / "rep" / "string_stiffness.png").is_file()


def test_a_killed_worker_is_retried_by_the_scheduler(tmp_path):
    """Kill a worker process while it runs a point: the point is rerun, every point settles."""
    (tmp_path / "base.toml").write_text(SAG)
    grid = {"string.stiffness": [1.0, 2.0, 4.0], "mesh.segments": [20, 30]}
    runs = tmp_path / "out" / "runs"
    killed: list[int] = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        pids_before = client.run(os.getpid)

        def killer() -> None:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not killed:
                busy = [w for w, tasks in client.processing().items() if tasks]
                if busy and runs.is_dir() and any(runs.glob(".*.partial")) and busy[0] in pids_before:
                    os.kill(pids_before[busy[0]], signal.SIGKILL)
                    killed.append(pids_before[busy[0]])
                time.sleep(0.02)

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        ds = catenaria.sweep(tmp_path / "base.toml", grid, tmp_path / "out", client=client)
        thread.join()
        pids_after = set(client.run(os.getpid).values())
    assert killed and killed[0] not in pids_after  # a worker really died (the nanny started a new one)
    assert ds.sizes == {"string_stiffness": 3, "mesh_segments": 2, "node": 31}
    assert (ds["status"] == "settled").all() and ds.attrs["n_failed"] == 0
    # settled sag against its closed form: the O(h^2) discretisation error, smaller on the finer mesh
    err = abs(ds["sag"] - ds["closed_form_sag"])
    assert float(err.max()) < 2e-3
    assert (err.isel(mesh_segments=1) < err.isel(mesh_segments=0)).all()
    for _, _, _, _, order in observed_orders(ds):  # the discrete chain is second order in h = l / N
        assert 1.8 < order < 2.2
    with xr.open_dataset(tmp_path / "out" / "sweep.nc") as f:
        np.testing.assert_array_equal(f["sag"].values, ds["sag"].values)


def test_interrupted_sweep_keeps_finished_points_and_resumes(tmp_path):
    """Ctrl-C (SIGINT to the process group) mid-sweep: exit 130, files kept; --resume reruns only the rest."""
    (tmp_path / "base.toml").write_text(SAG)
    spec = tmp_path / "sweep.toml"
    spec.write_text('base = "base.toml"\n[grid]\n"damping.drag" = [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "catenaria.cli", "sweep", str(spec), "-o", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = out / "runs"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None and len(list(runs.glob("*.nc"))) < 2:
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    kept = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.nc")}
    assert 2 <= len(kept) < 8 and not (out / "sweep.nc").exists()
    statuses = {}
    for name in kept:
        with netCDF4.Dataset(runs / name) as nc:
            statuses[name] = nc.getncattr("status")
    done = sorted(n for n, s in statuses.items() if s in ("complete", "settled"))
    assert len(done) >= 2
    # a point left marked interrupted must be rerun: fake one by marking a finished file so
    stale = done[0]
    with netCDF4.Dataset(runs / stale, "a") as nc:
        nc.setncattr("status", "interrupted")
    kept[stale] = (runs / stale).stat().st_mtime_ns
    assert main(["sweep", str(spec), "-o", str(out), "--quiet"]) == 2  # an earlier sweep needs --resume
    # the rest on "a cluster": a scheduler address, as for a remote one
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        assert main(["sweep", str(spec), "-o", str(out), "--quiet", "--resume",
                     "--scheduler", cluster.scheduler_address]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.nc")}
    assert len(after) == 8
    for name in done[1:]:
        assert after[name] == kept[name], f"{name} was complete and should not have been rerun"
    assert after[stale] != kept[stale]
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert (ds["status"] == "settled").all()
        # viscous drag damps every mode at rate drag / 2: the light-drag settle time falls with drag
        st = ds["settle_time"].values
        assert np.all(np.isfinite(st)) and st[0] > st[1] > st[2]
