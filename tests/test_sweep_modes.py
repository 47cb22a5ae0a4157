"""Sweeps of kind = "modes": per point a modes file, frequencies over ``mode`` in sweep.nc, resume, validation.

Physics against independent truths:

* taut string (g = 0, both ends fixed, stretch s): transverse
  f_n = sqrt(T / lam_s) / (2 L_s) * (2N/pi) sin(n pi / 2N) with T = SE (s - 1),
  lam_s = lam / s, L_s = s L (the chain's exact dispersion), and a drag c
  decays every mode at c / 2;
* hanging chain (one end fixed, the other free): towards the inextensible
  limit the frequencies approach (alpha_n / 2) sqrt(g / L) (alpha_n the zeros
  of J0) up to the second-order discretisation error, and the elastic
  correction falls like 1 / SE.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.special import jn_zeros

import catenaria
from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.modal import open_modes
from catenaria.sweeps import load_sweep, run_sweep

distributed = pytest.importorskip("distributed")

TAUT = """\
title = "taut string"
[string]
stiffness = 50.0
[gravity]
g = 0.0
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "fixed"
position = [1.01, 0.0]
[mesh]
segments = 20
[damping]
drag = 0.3
internal = 0.0
transverse = 0.0
"""

HANGING = """\
title = "hanging chain"
[ends.a]
kind = "fixed"
position = [0.0, 0.0]
[ends.b]
kind = "free"
[damping]
drag = 0.0
internal = 0.0
transverse = 0.0
"""


def _client():
    return distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=":0")


def _dispersion(N: int, n: np.ndarray) -> np.ndarray:
    return 2 * N / np.pi * np.sin(n * np.pi / (2 * N))


def test_taut_string_modes_sweep_on_a_users_client(tmp_path):
    base = tmp_path / "taut.toml"
    base.write_text(TAUT)
    stiffness = [20.0, 50.0, 200.0]
    with _client() as client:
        ds = catenaria.sweep(base, {"string.stiffness": stiffness}, tmp_path / "out", client=client,
                             kind="modes", count=4)
        assert client.status == "running"  # a user's client is left open
    assert (ds["status"] == "complete").all() and ds.attrs["n_failed"] == 0 and ds.attrs["sweep_kind"] == "modes"
    assert ds["frequency"].dims == ("string_stiffness", "mode") and list(ds["mode"].values) == [1, 2, 3, 4]
    # closed form of the discrete taut string: the four lowest are transverse (longitudinal ~ pi sqrt(SE))
    N, s, n = 20, 1.01, np.arange(1, 5)
    for i, SE in enumerate(stiffness):
        T = SE * (s - 1.0)
        f = math.sqrt(T / (1.0 / s)) / (2 * s) * _dispersion(N, n)
        np.testing.assert_allclose(ds["frequency"].values[i], f, rtol=1e-9)
        np.testing.assert_allclose(ds["decay_rate"].values[i], 0.15, rtol=1e-9)  # drag c = 0.3: c / 2
        np.testing.assert_allclose(ds["damped_frequency"].values[i],
                                   np.sqrt((2 * np.pi * f) ** 2 - 0.15**2) / (2 * np.pi), rtol=1e-9)
    # each point is catenaria.modes of its own case (an independent single call), and its file a modes file
    for i, SE in enumerate(stiffness):
        single = catenaria.modes(catenaria.load_case(base, {"string.stiffness": SE}), count=4)
        for name in ("frequency", "damped_frequency", "decay_rate"):
            np.testing.assert_allclose(ds[name].values[i], single[name].values, rtol=1e-13, atol=0)
        with open_modes(tmp_path / "out" / "runs" / f"{ds['id'].values[i]}.nc") as f:
            np.testing.assert_array_equal(f["frequency"].values, ds["frequency"].values[i])
    with xr.open_dataset(tmp_path / "out" / "sweep.nc") as f:
        assert f.attrs["kind"] == "sweep" and f.attrs["mode_count"] == 4
        np.testing.assert_array_equal(f["frequency"].values, ds["frequency"].values)
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "## undamped frequency" in summary and "## amplitude decay rate" in summary and "| mode 4 |" in summary
    assert f"| 50 | {ds['frequency'].values[1, 0]:.6g} |" in summary
    assert (tmp_path / "out" / "frequencies_string_stiffness.png").is_file()
    assert main(["report", str(tmp_path / "out" / "sweep.nc"), "-o", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "frequencies_string_stiffness.png").is_file()


def test_hanging_chain_modes_sweep_approaches_the_bessel_frequencies(tmp_path):
    """A grid over SE x N from a sweep file: the inextensible limit and second-order convergence."""
    (tmp_path / "hanging.toml").write_text(HANGING)
    path = tmp_path / "sweep.toml"
    path.write_text('base = "hanging.toml"\nkind = "modes"\ncount = 4\n[grid]\n'
                    '"string.stiffness" = [1e3, 1e4, 1e5]\n"mesh.segments" = [40, 80]\n')
    spec = load_sweep(path)
    assert spec.count == 4
    with _client() as client:
        ds = run_sweep(spec, tmp_path / "out", client)
    w = 2 * np.pi * ds["frequency"].transpose("string_stiffness", "mesh_segments", "mode").values
    bessel = jn_zeros(0, 4) / 2.0  # g = L = 1
    # elastic correction ~ w l / SE: a tenfold stiffer chain moves the frequencies ten times less
    d1, d2 = w[1] - w[0], w[2] - w[1]
    np.testing.assert_allclose(d2 / d1, 0.1, rtol=0.05)
    # SE = 1e5: within the second-order discretisation error, which Richardson's step removes
    w40, w80 = w[2, 0], w[2, 1]
    assert np.all(np.abs(w80 / bessel - 1) < 1e-2) and np.all(np.abs(w80 - bessel) < np.abs(w40 - bessel) / 3.5)
    np.testing.assert_allclose((4 * w80 - w40) / 3, bessel, rtol=5e-5)
    # one figure per swept dimension and value of the other
    for name in ("frequencies_string_stiffness_0", "frequencies_string_stiffness_1",
                 "frequencies_mesh_segments_0", "frequencies_mesh_segments_2"):
        assert (tmp_path / "out" / f"{name}.png").is_file()


def test_resume_skips_complete_modes_files_and_reruns_the_rest(tmp_path):
    base = tmp_path / "taut.toml"
    base.write_text(TAUT)
    grid = {"string.stiffness": [20.0, 50.0, 200.0]}
    out = tmp_path / "out"
    with _client() as client:
        first = catenaria.sweep(base, grid, out, client=client, kind="modes", count=3)
        files = [out / "runs" / f"{i}.nc" for i in first["id"].values]
        stamps = [f.stat().st_mtime_ns for f in files]
        files[1].write_bytes(files[1].read_bytes()[:100])  # a writer killed mid-file
        again = catenaria.sweep(base, grid, out, client=client, kind="modes", count=3, resume=True)
        assert files[0].stat().st_mtime_ns == stamps[0] and files[2].stat().st_mtime_ns == stamps[2]
        assert files[1].stat().st_mtime_ns != stamps[1]
        np.testing.assert_array_equal(again["frequency"].values, first["frequency"].values)
        # another count is another result: every point is recomputed
        more = catenaria.sweep(base, grid, out, client=client, kind="modes", count=5, resume=True)
        assert all(f.stat().st_mtime_ns != s for f, s in zip(files, stamps))
    assert more.sizes["mode"] == 5 and (more["status"] == "complete").all()
    np.testing.assert_allclose(more["frequency"].values[:, :3], first["frequency"].values, rtol=1e-12)


def test_a_failing_point_fails_alone(tmp_path, monkeypatch):
    """A point whose modes raise (here: no equilibrium, injected) is recorded failed; the others run."""
    from catenaria import modal
    from catenaria.errors import NoEquilibrium

    real = modal.modes

    def modes(case, count=6, **kw):
        if case.string.stiffness == 50.0:
            raise NoEquilibrium("discrete static solve did not converge (injected)")
        return real(case, count, **kw)

    monkeypatch.setattr(modal, "modes", modes)  # the threaded client runs the tasks in this process
    base = tmp_path / "taut.toml"
    base.write_text(TAUT)
    with _client() as client:
        ds = catenaria.sweep(base, {"string.stiffness": [20.0, 50.0]}, tmp_path / "out", client=client,
                             kind="modes", count=2)
    assert list(ds["status"].values) == ["complete", "failed"] and ds.attrs["n_failed"] == 1
    assert "injected" in ds["message"].values[1] and np.isnan(ds["frequency"].values[1]).all()
    assert np.isfinite(ds["frequency"].values[0]).all()
    assert not (tmp_path / "out" / "runs" / f"{ds['id'].values[1]}.nc").exists()
    assert "## Failed points" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.parametrize("line, match", [
    ("count = 0", r"count = 0: must be a positive integer"),
    ('count = "6"', r"count = '6': must be a positive integer"),
    ("count = true", r"count = True: must be a positive integer"),
    ("count = 2.5", r"count = 2.5: must be a positive integer"),
    ("count = 39", r"count = 39 exceeds the 38 degrees of freedom .* allowed 1..38"),
])
def test_bad_count_is_rejected_before_anything_runs(tmp_path, line, match):
    (tmp_path / "taut.toml").write_text(TAUT)
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "taut.toml"\nkind = "modes"\n{line}\n[grid]\n"string.stiffness" = [20.0, 50.0]\n')
    with pytest.raises(CaseError, match=match):
        load_sweep(path)


def test_count_belongs_to_modes_sweeps_only(tmp_path):
    (tmp_path / "taut.toml").write_text(TAUT)
    path = tmp_path / "sweep.toml"
    path.write_text('base = "taut.toml"\nkind = "statics"\ncount = 4\n[grid]\n"string.stiffness" = [20.0, 50.0]\n')
    with pytest.raises(CaseError, match=r"count = 4: only a kind = \"modes\" sweep takes a count"):
        load_sweep(path)
    path.write_text('base = "taut.toml"\nkind = "modes"\n[grid]\n"string.stiffness" = [20.0, 50.0]\n')
    assert load_sweep(path).count == 6  # the default


def test_the_modes_case_file_validates():
    spec = load_sweep(Path(__file__).resolve().parents[1] / "cases" / "sweeps" / "modes_stiffness.toml")
    assert spec.kind == "modes" and spec.count == 6 and spec.keys == ("string.stiffness",)
    assert all(p.case.mesh.segments == 40 for p in spec.points)
