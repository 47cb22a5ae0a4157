"""The scenario cases of ``cases/``: every case runs through the CLI, the damped ones settle
to the static shape of their final configuration, and the folded chain falls faster than g."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria as cat
from catenaria.cli import main

CASES_DIR = Path(__file__).resolve().parent.parent / "cases"
ALL_CASES = sorted(p for p in CASES_DIR.glob("*/*.toml") if p.parent.name != "sweeps")  # sweeps/: sweep files
SHORT = 0.2  # simulated time of the smoke runs (past every release)


def _case_id(path: Path) -> str:
    return f"{path.parent.name}/{path.stem}"


def _short_t_end(case: cat.Case) -> float:
    releases = [e.release_time for e in (case.ends.a, case.ends.b) if e.release_time is not None]
    return max([SHORT] + [t + SHORT for t in releases])


def test_the_scenario_cases_exist():
    names = {_case_id(p) for p in ALL_CASES}
    for name in ("release/catenary_release", "release/straight_release", "release/folded_chain",
                 "release/redistribution_release", "sag/default", "sag/gravity_ramp",
                 "sag/supports_closing", "sag/force_step"):
        assert name in names, name


@pytest.mark.parametrize("path", ALL_CASES, ids=_case_id)
def test_every_case_runs_through_the_cli(path, tmp_path, capsys):
    if path.parent.name in ("release", "sag"):  # the scenario cases say what they are in one line
        lines = path.read_text().splitlines()
        assert lines[0].startswith("# ") and len(lines[0]) > 20, f"{path}: no one-line description at the top"
        assert not lines[1].startswith("#"), f"{path}: the description is one line"
    case = cat.load_case(path)
    t_end = _short_t_end(case)
    out = tmp_path / "out.nc"
    rc = main(["run", str(path), "-o", str(out), "--quiet",
               "--set", f"run.t_end={t_end!r}", "--set", f"run.output_interval={t_end / 4!r}"])
    assert rc == 0, capsys.readouterr().err
    with xr.open_dataset(out) as ds:
        assert {"time", "x", "z"} <= set(ds.variables)
        assert ds.attrs["kind"] == "run" and ds.attrs["status"] in ("complete", "settled")
        assert ds.sizes["s"] == case.mesh.segments + 1
        assert ds.sizes["time"] >= 2 and float(ds.time[0]) == 0.0
        assert float(ds.time[-1]) == pytest.approx(t_end, rel=1e-12)
        assert np.all(np.isfinite(ds.x.values)) and np.all(np.isfinite(ds.z.values))


def _final_positions(ds: xr.Dataset) -> np.ndarray:
    return np.column_stack([ds.x.isel(time=-1).values, ds.z.isel(time=-1).values])


@pytest.mark.slow
def test_sag_default_settles_to_the_statics(tmp_path):
    """The default demo, as is (N = 200): settled state vs the closed form on its own case."""
    case = cat.load_case(CASES_DIR / "sag" / "default.toml")
    result = cat.simulate(case, tmp_path / "sag.nc", progress=False)
    assert result.status == "settled" and result.settled
    static = cat.solve_static(case)
    ds = result.dataset()
    dist = np.linalg.norm(_final_positions(ds) - static.position, axis=1).max()
    assert dist <= 1e-4 * case.string.length  # the O(h^2) discretisation error (measured 4.8e-6)
    assert float(np.abs(ds.vx.isel(time=-1)).max()) < 1e-6


def _final_configuration(name: str, case: cat.Case) -> cat.Case:
    """The case whose static shape the scenario settles to."""
    if name == "supports_closing":
        b = case.ends.b
        end = np.asarray(b.position) + b.motion.value(case.run.t_end)
        return case.updated({"ends.b.position": end.tolist(), "ends.b.motion": None})
    if name == "force_step":
        return case.updated({"ends.b.force": case.ends.b.force_function.value(case.run.t_end).tolist()})
    if name.endswith("release"):
        return case.updated({"ends.b": {"kind": "free"}})
    return case  # gravity_ramp: solve_static takes the full g


SETTLING = {  # name: (folder, mesh.segments for the test, tolerance on the node distance / l)
    "gravity_ramp": ("sag", 50, 3e-4),
    "supports_closing": ("sag", 50, 3e-4),
    "force_step": ("sag", 50, 3e-4),
    "catenary_release": ("release", 50, 1e-6),
    "straight_release": ("release", 50, 1e-6),
    "redistribution_release": ("release", 50, 1e-6),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SETTLING))
def test_scenario_settles_to_its_final_static_shape(name, tmp_path):
    folder, segments, tol = SETTLING[name]
    case = cat.load_case(CASES_DIR / folder / f"{name}.toml", {"mesh.segments": segments})
    assert case.run.stop_when_settled
    result = cat.simulate(case, None, progress=False)
    assert result.status == "settled", result.message
    ds = result.dataset()
    static = cat.solve_static(_final_configuration(name, case))
    # Case.at_time, used by `catenaria compare`, gives the same configuration as this hand-built one
    frozen = cat.solve_static(case.at_time(float(ds.time[-1])))
    assert np.max(np.abs(frozen.position - static.position)) < 1e-12
    dist = np.linalg.norm(_final_positions(ds) - static.position, axis=1).max()
    print(f"{name}: settled at t = {result.settle_time:.4g}, distance to the static shape {dist:.2e} l")
    assert dist <= tol * case.string.length, dist
    if name.endswith("release"):
        # the released end carries no force and swung down from its support
        released = ds.time > case.ends.b.release_time
        assert float(np.abs(ds.force_b_z.where(released, drop=True)).max()) == 0.0
        assert float(ds.z.isel(s=-1).min()) < -0.8 * case.string.length
    if case.string.model == "redistribution":
        assert float(np.abs(ds.length_error).max()) <= 1e-9 * case.string.length


@pytest.mark.slow
def test_folded_chain_free_end_falls_faster_than_g(tmp_path):
    """Both ends at one support, end b let go: its downward acceleration exceeds g.

    The acceleration is the finite difference of the free end's vz over the
    output interval (0.01); the fall lasts until the free end is lowest.
    """
    case = cat.load_case(CASES_DIR / "release" / "folded_chain.toml", {"run.t_end": 1.7})
    assert case.ends.a.position == case.ends.b.position
    g, l, t_r = case.gravity.g, case.string.length, case.ends.b.release_time
    result = cat.simulate(case, tmp_path / "fold.nc", progress=False)
    ds = result.dataset()
    t = ds.time.values
    vz, z = ds.vz.isel(s=-1).values, ds.z.isel(s=-1).values
    dt = float(t[1] - t[0])
    assert dt <= 0.01 + 1e-12
    i_r, i_low = int(np.searchsorted(t, t_r)), int(np.argmin(z))
    assert z[i_low] < -0.9 * l  # the free end fell (almost) the whole length
    fall_time = t[i_low] - t_r
    # downward acceleration between consecutive outputs, inside the fall
    a = -np.diff(vz[i_r:i_low + 1]) / np.diff(t[i_r:i_low + 1])
    above = float(np.sum(a > 1.2 * g) * dt)
    print(f"fall time {fall_time:.3f} (free fall {np.sqrt(2 * l / g):.3f}); a > 1.2 g for {above:.2f}; "
          f"a > g for {np.sum(a > g) * dt:.2f}; peak {a.max() / g:.1f} g")
    assert fall_time < 0.95 * np.sqrt(2 * l / g)  # sooner than a body in free fall
    assert above >= 0.3  # a measurable part of a ~1.3 fall (measured 0.56)
    assert np.sum(a > g) * dt >= 0.6 * fall_time  # and above g for most of it (measured 1.22 of 1.26)
    assert a.max() > 3 * g
    # the free end is ahead of free fall in the second half of the fall
    late = (t > t_r + 0.6 * fall_time) & (np.arange(t.size) <= i_low)
    assert np.all(z[late] < -0.5 * g * (t[late] - t_r) ** 2)
