"""postprocess/paper_figures.py: figures 3-8 of the paper from static netCDF files.

The script is run once, in-process, into a temporary directory; the PNGs are
checked as images (size, validity) and the paper's statements about each
figure are checked on the netCDF data the figures are drawn from.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

SCRIPT = Path(__file__).resolve().parents[1] / "postprocess" / "paper_figures.py"
SEGMENTS = 100
SIZES = {3: (1100, 450), 4: (1100, 850), 5: (1100, 450), 6: (1100, 450), 7: (1100, 850), 8: (1100, 450)}


@pytest.fixture(scope="module")
def pf():
    spec = importlib.util.spec_from_file_location("paper_figures_script", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def outdir(pf, tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_figures")
    assert pf.main(["-o", str(out), "--segments", str(SEGMENTS)]) == 0
    return out


@pytest.fixture(scope="module")
def data(pf, outdir):
    """``{fig: {SE: Dataset}}`` for every file the script wrote (loaded, files closed)."""
    result = {}
    for fig in pf.FIGURES:
        result[fig] = {}
        for path in sorted((outdir / f"fig{fig}").glob("*.nc")):
            with xr.open_dataset(path) as ds:
                ds = ds.load()
            SE = pf.case_of(ds).string.stiffness
            assert path == pf.nc_path(outdir, fig, SE)
            result[fig][SE] = ds
    return result


def finite(sweep):
    return {SE: ds for SE, ds in sweep.items() if not math.isinf(SE)}


def test_sweeps_parsed_from_the_case_files(pf):
    assert pf.parse_sweep(pf.case_path(3)) == [0.5, 0.6, 0.8, 1.2, 2, 4, 20]
    assert pf.parse_sweep(pf.case_path(4)) == [0.5, 1, 1.5, 2, 3, 5, 10, math.inf]
    assert pf.parse_sweep(pf.case_path(7)) == [0.138, 0.2, 0.25, 0.4, math.inf]
    assert pf.parse_sweep(pf.case_path(8)) == [0.28, 0.35, 0.5, 0.8, 1.4, 2.5, math.inf]


def test_pngs_are_images_of_the_expected_size(pf, outdir):
    for fig, size in SIZES.items():
        path = outdir / f"fig{fig}.png"
        with Image.open(path) as im:
            im.verify()
        with Image.open(path) as im:
            assert im.format == "PNG" and im.size == size
            # not blank: a real plot has many colours
            assert len(im.convert("RGB").getcolors(maxcolors=1 << 20)) > 50


def test_netcdf_files_one_per_stiffness(pf, data):
    for fig in pf.FIGURES:
        assert sorted(data[fig]) == sorted(pf.parse_sweep(pf.case_path(fig)))
        for ds in data[fig].values():
            assert ds.attrs["kind"] == "static"
            assert ds.sizes["s"] == SEGMENTS + 1 and ds.sizes["s_mid"] == SEGMENTS
            assert np.all(np.isfinite(ds["stretch"])) and np.all(np.isfinite(ds["z"]))


def test_existing_outputs_are_not_overwritten(pf, outdir, capsys):
    assert pf.main(["-o", str(outdir), "--figures", "3"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_elastic_string_is_stretched_everywhere(data):
    # figs 4, 5: stretch > 1 everywhere for finite SE
    for fig in (4, 5):
        for SE, ds in finite(data[fig]).items():
            assert float(ds["stretch"].min()) > 1.0, (fig, SE)
    # fig 3: > 1 except at the free end, where the boundary condition is |r_s| = 1
    for SE, ds in data[3].items():
        st = ds["stretch"].values
        assert np.all(st[:-1] > 1.0) and st[-1] == pytest.approx(1.0, abs=1e-12), SE


def test_redistribution_wire_is_compressed_near_the_minimum(data):
    for fig in (6, 7, 8):
        for SE, ds in finite(data[fig]).items():
            st = ds["stretch"].values
            assert st.min() < 1.0 and st.min() >= 0.0 and st.max() > 1.0, (fig, SE)
            # fixed length: int |r_s| ds = l
            assert np.trapezoid(st, ds["s"].values) == pytest.approx(1.0, abs=1e-3), (fig, SE)
    # figs 7, 8: the least stretch is at the lowest point of the curve
    for fig in (7, 8):
        for SE, ds in finite(data[fig]).items():
            i_st, i_z = int(np.argmin(ds["stretch"].values)), int(np.argmin(ds["z"].values))
            assert abs(float(ds["s"][i_st] - ds["s"][i_z])) <= 0.02, (fig, SE)


def test_fig6_threshold_stretch_vanishes_at_the_free_end(data):
    st = data[6][0.5]["stretch"].values
    assert st[-1] == pytest.approx(0.0, abs=1e-12) and np.all(st[:-1] > 0)
    for ds in data[6].values():  # fixed length: the free end is always at z = -l
        assert float(ds["z"][-1]) == pytest.approx(-1.0, abs=1e-12)


def test_fig7_lowest_stiffness_nearly_touches_zero_stretch(data):
    low = float(data[7][0.138]["stretch"].min())
    assert 0.0 < low < 0.1


def test_fig8_end_moves_left_and_down_as_stiffness_decreases(data):
    ses = sorted(data[8], reverse=True)  # inf, 2.5, ..., 0.28
    x_end = [float(data[8][SE]["x"][-1]) for SE in ses]
    z_end = [float(data[8][SE]["z"][-1]) for SE in ses]
    assert np.all(np.diff(x_end) < 0) and np.all(np.diff(z_end) < 0)


def test_fig5_end_moves_right_and_down_as_stiffness_decreases(data):
    ses = sorted(data[5], reverse=True)
    x_end = [float(data[5][SE]["x"][-1]) for SE in ses]
    z_end = [float(data[5][SE]["z"][-1]) for SE in ses]
    assert np.all(np.diff(x_end) > 0) and np.all(np.diff(z_end) < 0)


def test_both_fixed_mu_solves_the_transcendental_equations(pf, data):
    """The mu stored in the files is the root drawn in the graphical panels (eq 39, eq 86-87)."""
    for fig, model in ((4, "elastic"), (7, "redistribution")):
        mus = []
        for SE, ds in sorted(data[fig].items()):
            mu = float(ds["mu"])
            assert pf.rhs_over_lhs(mu, 1.0, 1.0, SE, 0.5, model) == pytest.approx(1.0, abs=1e-8), (fig, SE)
            # the only intersection in the plotted range
            roots = pf.graphical_roots(1.0, 1.0, SE, 0.5, model, 1.6 * 15.0)
            assert len(roots) == 1 and roots[0] == pytest.approx(mu, rel=1e-8), (fig, SE, roots)
            assert float(ds["x"][-1]) == pytest.approx(0.5, abs=1e-12)
            assert float(ds["z"][-1]) == pytest.approx(0.0, abs=1e-12)
            mus.append(mu)
        # fig 4: mu decreases to the classical value as SE grows; fig 7: it increases to it
        steps = np.diff(mus)
        assert np.all(steps < 0) if fig == 4 else np.all(steps > 0)
        assert mus[-1] == pytest.approx(8.709275939861227, rel=1e-9)
