"""netCDF output: static files round trip, streamed run files, reading back."""

from __future__ import annotations

import math
import os
import signal
import threading
import tomllib
import tracemalloc

import netCDF4
import numpy as np
import pytest
import xarray as xr

import catenaria
from catenaria.case import load_case
from catenaria.errors import CaseError, EventStop
from catenaria.output import (
    RunWriter,
    open_output,
    partial_path,
    read_last_state,
    static_dataset,
    write_static,
)
from catenaria.statics.solution import StaticSolution

N = 8


def hanging_case(dim: int = 2, **overrides):
    zero = [0.0] * dim
    data = {
        "title": "elastic string hanging from one end",
        "string": {"length": 1.0, "density": 1.0, "stiffness": 2.0},
        "gravity": {"g": 1.0},
        "ends": {"a": {"kind": "fixed", "position": zero}, "b": {"kind": "free"}},
        "mesh": {"segments": N},
    }
    return load_case(data, overrides=overrides or None)


def analytic_hanging(case) -> StaticSolution:
    """Elastic string hanging straight down from end a: T = w (l - s), |r_s| = 1 + T / SE."""
    l, w, se = case.string.length, case.weight_per_length, case.string.stiffness
    dim = case.dimension
    n = case.mesh.segments
    s = np.linspace(0.0, l, n + 1)
    s_mid = 0.5 * (s[1:] + s[:-1])
    tension = w * (l - s)
    z = -(s + w * (l * s - s**2 / 2) / se)
    position = np.zeros((n + 1, dim))
    position[:, -1] = z
    seg_len = np.abs(np.diff(z))
    force_a = np.zeros(dim)
    force_a[-1] = w * l
    return StaticSolution(
        s=s,
        position=position,
        stretch=1 + tension / se,
        tension=tension,
        segment_stretch=seg_len / np.diff(s),
        segment_tension=w * (l - s_mid),
        theta=0.0,
        mu=math.nan,
        force_a=force_a,
        force_b=np.zeros(dim),
        configuration="hanging",
        method="closed_form",
    )


def make_state(i: int, n_nodes: int, dim: int) -> dict:
    rng = np.random.default_rng(i)
    return {
        "position": rng.normal(size=(n_nodes, dim)),
        "velocity": rng.normal(size=(n_nodes, dim)),
        "stretch": rng.normal(size=n_nodes),
        "tension": rng.normal(size=n_nodes),
        "segment_stretch": rng.normal(size=n_nodes - 1),
        "segment_tension": rng.normal(size=n_nodes - 1),
        "theta": 0.01 * i,
        "length_error": 1e-9 * i,
        "gravity": 1.0,
        "kinetic": 1.0 / (i + 1),
        "elastic": 2.0 + i,
        "gravitational": -3.0 - i,
        "dissipated": 0.5 * i,
        "work": 0.25 * i,
        "force_a": rng.normal(size=dim),
        "force_b": rng.normal(size=dim),
    }


def assert_cf_attrs(ds: xr.Dataset) -> None:
    for name, var in ds.variables.items():
        assert var.attrs.get("units"), f"{name} has no units"
        assert var.attrs.get("long_name"), f"{name} has no long_name"
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.attrs["source"] == f"catenaria {catenaria.__version__}"
    for key in ("title", "history", "case", "model", "configuration", "method", "kind"):
        assert key in ds.attrs, key


# ---------------------------------------------------------------------- statics
@pytest.mark.parametrize("dim", [2, 3])
def test_static_round_trip(tmp_path, dim):
    case = hanging_case(dim)
    sol = analytic_hanging(case)
    path = write_static(sol, case, tmp_path / "static.nc")
    assert path == tmp_path / "static.nc"
    assert sorted(os.listdir(tmp_path)) == ["static.nc"]  # no partial file left behind

    with xr.open_dataset(path) as ds:
        names = ("x", "z") if dim == 2 else ("x", "y", "z")
        assert ("y" in ds) == (dim == 3)
        np.testing.assert_array_equal(ds["s"].values, sol.s)
        np.testing.assert_array_equal(ds["s_mid"].values, sol.s_mid)
        for k, c in enumerate(names):
            assert ds[c].dims == ("s",)
            np.testing.assert_array_equal(ds[c].values, sol.position[:, k])
            assert float(ds[f"force_a_{c}"]) == sol.force_a[k]
            assert float(ds[f"force_b_{c}"]) == sol.force_b[k]
        for key in ("stretch", "tension"):
            assert ds[key].dims == ("s",)
            np.testing.assert_array_equal(ds[key].values, getattr(sol, key))
        for key in ("segment_stretch", "segment_tension"):
            assert ds[key].dims == ("s_mid",)
            np.testing.assert_array_equal(ds[key].values, getattr(sol, key))
        assert float(ds["theta"]) == 0.0
        assert math.isnan(float(ds["mu"]))
        assert ds["tension"].attrs["units"] == "N"
        assert ds["x"].attrs["units"] == "m"
        assert ds["stretch"].attrs["units"] == "1"
        assert_cf_attrs(ds)
        assert ds.attrs["kind"] == "static"
        assert ds.attrs["title"] == case.title
        assert ds.attrs["model"] == "elastic"
        assert ds.attrs["configuration"] == "hanging"
        assert ds.attrs["method"] == "closed_form"
        assert "written by catenaria" in ds.attrs["history"]
        back = load_case(tomllib.loads(ds.attrs["case"]))
    assert back == case


def test_static_round_trip_inextensible_case(tmp_path):
    """An infinite stiffness must survive the TOML text in the file."""
    case = hanging_case(**{"string.model": "redistribution", "string.stiffness": "inf"})
    sol = analytic_hanging(hanging_case())
    write_static(sol, case, tmp_path / "s.nc")
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        back = load_case(tomllib.loads(ds.attrs["case"]))
        assert ds.attrs["model"] == "redistribution"
    assert back == case and math.isinf(back.string.stiffness)


def test_static_dataset_in_memory():
    case = hanging_case()
    ds = static_dataset(analytic_hanging(case), case)
    assert set(ds.dims) == {"s", "s_mid"}
    assert ds.sizes["s"] == N + 1 and ds.sizes["s_mid"] == N
    assert_cf_attrs(ds)


def test_coordinates_have_no_fill_value(tmp_path):
    case = hanging_case()
    write_static(analytic_hanging(case), case, tmp_path / "s.nc")
    with netCDF4.Dataset(tmp_path / "s.nc") as nc:
        for name in ("s", "s_mid"):
            assert "_FillValue" not in nc[name].ncattrs()


def test_write_static_refuses_to_overwrite(tmp_path):
    case = hanging_case()
    sol = analytic_hanging(case)
    path = tmp_path / "s.nc"
    path.write_bytes(b"precious")
    with pytest.raises(CaseError, match="--overwrite") as err:
        write_static(sol, case, path)
    assert str(path) in str(err.value)
    assert path.read_bytes() == b"precious"
    write_static(sol, case, path, overwrite=True)
    with open_output(path) as ds:
        assert ds.attrs["kind"] == "static"


def test_write_static_missing_directory(tmp_path):
    case = hanging_case()
    with pytest.raises(CaseError, match="does not exist"):
        write_static(analytic_hanging(case), case, tmp_path / "nope" / "s.nc")


# ---------------------------------------------------------------------- runs
def write_run(path, n_times=5, dim=2, case=None, **kwargs):
    case = case or hanging_case(dim)
    s = np.linspace(0, case.string.length, case.mesh.segments + 1)
    states = []
    with RunWriter(path, case, s, dim, **kwargs) as w:
        for i in range(n_times):
            states.append(make_state(i, s.size, dim))
            w.append(0.5 * i, states[-1])
        w.set_status("complete", "reached t_end")
    return case, s, states


@pytest.mark.parametrize("dim", [2, 3])
def test_run_writer_content(tmp_path, dim):
    path = tmp_path / "run.nc"
    case, s, states = write_run(path, 5, dim)
    names = ("x", "z") if dim == 2 else ("x", "y", "z")
    with open_output(path) as ds:
        assert ds.sizes["time"] == 5
        np.testing.assert_array_equal(ds["time"].values, 0.5 * np.arange(5))
        np.testing.assert_array_equal(ds["s"].values, s)
        np.testing.assert_allclose(ds["s_mid"].values, 0.5 * (s[1:] + s[:-1]))
        for i, st in enumerate(states):
            for k, c in enumerate(names):
                np.testing.assert_array_equal(ds[c].values[i], st["position"][:, k])
                np.testing.assert_array_equal(ds[f"v{c}"].values[i], st["velocity"][:, k])
                assert ds[f"force_a_{c}"].values[i] == st["force_a"][k]
                assert ds[f"force_b_{c}"].values[i] == st["force_b"][k]
            for key in ("stretch", "tension", "segment_stretch", "segment_tension"):
                np.testing.assert_array_equal(ds[key].values[i], st[key])
            for key in ("theta", "length_error", "gravity", "kinetic", "elastic",
                        "gravitational", "dissipated", "work"):
                assert ds[key].values[i] == st[key], key
        assert ds["x"].dims == ("time", "s")
        assert ds["segment_tension"].dims == ("time", "s_mid")
        assert ds["kinetic"].dims == ("time",)
        assert ds["kinetic"].attrs["units"] == "J"
        assert ds["vx"].attrs["units"] == "m s-1"
        assert ds["gravity"].attrs["units"] == "m s-2"
        assert ds["time"].attrs["units"] == "s"
        assert_cf_attrs(ds)
        assert ds.attrs["kind"] == "run"
        assert ds.attrs["status"] == "complete"
        assert ds.attrs["status_reason"] == "reached t_end"
        assert ds.attrs["method"] == "ida"
        assert ds.attrs["configuration"] == "hanging"
        assert load_case(tomllib.loads(ds.attrs["case"])) == case
    with netCDF4.Dataset(path) as nc:
        assert nc.dimensions["time"].isunlimited()


def test_run_writer_temporary_name_then_move(tmp_path):
    path = tmp_path / "run.nc"
    case = hanging_case()
    s = np.linspace(0, 1, N + 1)
    w = RunWriter(path, case, s, 2)
    assert partial_path(path) == tmp_path / ".run.nc.partial"
    w.append(0.0, make_state(0, N + 1, 2))
    assert not path.exists()
    assert partial_path(path).exists()
    w.set_status("complete")
    assert w.close() == path
    assert path.exists() and not partial_path(path).exists()
    assert w.close() == path  # idempotent


def test_run_writer_refuses_to_overwrite(tmp_path):
    path = tmp_path / "run.nc"
    path.write_bytes(b"old run")
    case = hanging_case()
    s = np.linspace(0, 1, N + 1)
    with pytest.raises(CaseError, match="--overwrite") as err:
        RunWriter(path, case, s, 2)
    assert str(path) in str(err.value)
    assert path.read_bytes() == b"old run"
    assert not partial_path(path).exists()

    w = RunWriter(path, case, s, 2, overwrite=True)
    w.append(0.0, make_state(0, N + 1, 2))
    assert path.read_bytes() == b"old run"  # untouched until the new file is complete
    w.set_status("complete")
    w.close()
    with open_output(path) as ds:
        assert ds.sizes["time"] == 1


def test_keyboard_interrupt_leaves_readable_file(tmp_path):
    path = tmp_path / "run.nc"
    case = hanging_case()
    s = np.linspace(0, 1, N + 1)
    states = [make_state(i, N + 1, 2) for i in range(3)]
    with pytest.raises(KeyboardInterrupt):
        with RunWriter(path, case, s, 2) as w:
            for i, st in enumerate(states):
                w.append(float(i), st)
            raise KeyboardInterrupt
    assert path.exists() and not partial_path(path).exists()
    with open_output(path) as ds:
        assert ds.attrs["status"] == "interrupted"
        assert ds.sizes["time"] == 3
        np.testing.assert_array_equal(ds["z"].values[2], states[2]["position"][:, 1])
    last = read_last_state(path)
    assert last["time"] == 2.0
    np.testing.assert_array_equal(last["position"], states[2]["position"])
    np.testing.assert_array_equal(last["velocity"], states[2]["velocity"])
    assert last["dissipated"] == states[2]["dissipated"]
    assert last["work"] == states[2]["work"]
    assert last["theta"] == states[2]["theta"]
    assert load_case(tomllib.loads(last["case"])) == case


@pytest.mark.parametrize(
    "exc, status",
    [(RuntimeError("Newton failed at t = 3"), "failed"), (EventStop("stretch reached 0"), "event")],
)
def test_exception_marks_status(tmp_path, exc, status):
    path = tmp_path / "run.nc"
    s = np.linspace(0, 1, N + 1)
    with pytest.raises(type(exc)):
        with RunWriter(path, hanging_case(), s, 2) as w:
            w.append(0.0, make_state(0, N + 1, 2))
            raise exc
    with open_output(path) as ds:
        assert ds.attrs["status"] == status
        assert ds.attrs["status_reason"] == str(exc)
        assert ds.sizes["time"] == 1


def test_sigint_during_append_keeps_the_record_whole(tmp_path):
    """Ctrl-C arriving mid-write is delivered only once the buffered records are complete on disk."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals are only delivered to the main thread")
    path = tmp_path / "run.nc"
    s = np.linspace(0, 1, N + 1)
    w = RunWriter(path, hanging_case(), s, 2)
    w.append(0.0, make_state(0, N + 1, 2))

    real = w._vars

    class Interrupting(dict):
        def __getitem__(self, key):
            if key == "stretch":
                os.kill(os.getpid(), signal.SIGINT)
            return dict.__getitem__(self, key)

    w._vars = Interrupting(real)
    w.append(1.0, make_state(1, N + 1, 2))  # buffered: records are written as slabs at sync
    with pytest.raises(KeyboardInterrupt):
        w.sync()
    w._vars = real
    assert w.count == 2
    w.close()
    with open_output(path) as ds:
        assert ds.sizes["time"] == 2
        assert ds["time"].values[1] == 1.0
        assert np.all(np.isfinite(ds["kinetic"].values))
        assert np.all(np.isfinite(ds["stretch"].values))


def test_close_without_status_is_interrupted(tmp_path):
    path = tmp_path / "run.nc"
    w = RunWriter(path, hanging_case(), np.linspace(0, 1, N + 1), 2)
    w.close()
    with open_output(path) as ds:
        assert ds.attrs["status"] == "interrupted"
        assert ds.sizes["time"] == 0
    with pytest.raises(CaseError, match="no output time"):
        read_last_state(path)


def test_set_attrs_and_status(tmp_path):
    path = tmp_path / "run.nc"
    w = RunWriter(path, hanging_case(), np.linspace(0, 1, N + 1), 2)
    with pytest.raises(ValueError, match="status must be one of"):
        w.set_status("finished")
    with pytest.raises(ValueError):
        w.set_attrs(case="x")
    w.set_attrs(solver_steps=1234, solver_residual_calls=5000, solver_jacobian_calls=40,
                solver_wall_time=1.5, solver_last_step=0.01, settled=True, settle_time=42.0,
                events=["release of b at t = 3", "stretch floor"])
    w.set_status("settled", "settled at t = 42")
    w.close()
    with open_output(path) as ds:
        a = ds.attrs
        assert a["solver_steps"] == 1234
        assert a["solver_wall_time"] == 1.5
        assert a["settled"] == 1
        assert a["settle_time"] == 42.0
        assert a["events"] == "release of b at t = 3\nstretch floor"
        assert a["status"] == "settled"


def test_append_validates_before_writing(tmp_path):
    path = tmp_path / "run.nc"
    w = RunWriter(path, hanging_case(), np.linspace(0, 1, N + 1), 2)
    w.append(0.0, make_state(0, N + 1, 2))
    bad = make_state(1, N + 1, 2)
    bad["segment_tension"] = np.zeros(N + 1)
    with pytest.raises(ValueError, match="segment_tension"):
        w.append(1.0, bad)
    missing = make_state(1, N + 1, 2)
    del missing["work"]
    with pytest.raises(ValueError, match="work"):
        w.append(1.0, missing)
    with pytest.raises(ValueError, match="after the previous"):
        w.append(0.0, make_state(1, N + 1, 2))
    assert w.count == 1
    w.close()
    with open_output(path) as ds:
        assert ds.sizes["time"] == 1
    with pytest.raises(RuntimeError):
        w.append(2.0, make_state(2, N + 1, 2))


def test_flush_policy(tmp_path):
    s = np.linspace(0, 1, N + 1)
    w = RunWriter(tmp_path / "a.nc", hanging_case(), s, 2, sync_every=3, sync_seconds=1e9)
    calls = []
    real_sync = w.sync
    w.sync = lambda: (calls.append(w.count), real_sync())
    for i in range(7):
        w.append(float(i), make_state(i, N + 1, 2))
    assert calls == [3, 6]
    w.close()

    w = RunWriter(tmp_path / "b.nc", hanging_case(), s, 2, sync_every=1000, sync_seconds=0.0)
    calls = []
    real_sync = w.sync
    w.sync = lambda: (calls.append(w.count), real_sync())
    for i in range(4):
        w.append(float(i), make_state(i, N + 1, 2))
    assert calls == [1, 2, 3, 4]  # wall-time rule: every append when the interval has passed
    w.close()


def test_memory_does_not_grow_with_run_length(tmp_path):
    n_nodes, n_times = 2001, 100
    case = hanging_case(**{"mesh.segments": n_nodes - 1})
    s = np.linspace(0, 1, n_nodes)
    path = tmp_path / "big.nc"
    w = RunWriter(path, case, s, 2, sync_every=20)
    state = make_state(0, n_nodes, 2)
    w.append(0.0, state)
    w.sync()

    def footprint():
        return {name: (len(v) if hasattr(v, "__len__") else None) for name, v in vars(w).items()}

    before_fp = footprint()
    size0 = os.path.getsize(partial_path(path))
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    peak_pending = 0
    for i in range(1, n_times):
        fresh = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in state.items()}
        w.append(float(i), fresh)
        del fresh
        peak_pending = max(peak_pending, len(w._pending))
    assert peak_pending < 20  # the write buffer is bounded by sync_every
    w.sync()
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    size1 = os.path.getsize(partial_path(path))
    data_bytes = n_times * 9 * n_nodes * 8  # about 14 MB went to disk
    assert size1 - size0 > 0.5 * data_bytes
    assert after - before < 2_000_000, f"Python memory grew by {after - before} bytes"
    assert footprint() == before_fp  # the writer holds no growing containers
    w.set_status("complete")
    w.close()
    with open_output(path) as ds:
        assert ds.sizes["time"] == n_times


# ---------------------------------------------------------------------- reading
def test_read_last_state_of_static_file(tmp_path):
    case = hanging_case()
    sol = analytic_hanging(case)
    write_static(sol, case, tmp_path / "s.nc")
    last = read_last_state(tmp_path / "s.nc")
    np.testing.assert_array_equal(last["position"], sol.position)
    np.testing.assert_array_equal(last["velocity"], np.zeros_like(sol.position))
    assert last["time"] == 0.0 and last["kind"] == "static"
    assert load_case(tomllib.loads(last["case"])) == case


def test_open_output_errors(tmp_path):
    with pytest.raises(CaseError, match="does not exist"):
        open_output(tmp_path / "missing.nc")
    (tmp_path / "text.nc").write_text("not netcdf")
    with pytest.raises(CaseError, match="not a readable netCDF"):
        open_output(tmp_path / "text.nc")
    xr.Dataset({"a": ("n", np.arange(3.0))}).to_netcdf(tmp_path / "other.nc")
    with pytest.raises(CaseError, match="not a catenaria output"):
        open_output(tmp_path / "other.nc")
    with pytest.raises(CaseError, match="not a catenaria output"):
        read_last_state(tmp_path / "other.nc")
