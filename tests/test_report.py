"""write_report: every figure and the summary, at the expected pixel sizes."""

import numpy as np
import pytest
from PIL import Image

from catenaria.case import load_case
from catenaria.errors import CaseError
from catenaria.figures import ANIMATION_DPI, DPI, SIZES
from catenaria.integrate import simulate
from catenaria.report import REPORT_FILES, write_report

SHORT = {"string": {"stiffness": 2.0}, "mesh": {"segments": 20},
         "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
         "initial": {"shape": "parabola"}, "title": "short sag",
         "run": {"t_end": 40, "output_interval": 0.1, "stop_when_settled": True}}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    result = simulate(load_case(SHORT), root / "run.nc", progress=False)
    assert result.status == "settled"
    out = root / "out"
    out.mkdir()
    (out / "summary.md").write_text("stale")  # replaced: overwrite=True
    summary = write_report(result.path, out, overwrite=True)
    return result.path, summary


def test_every_file_is_written(report):
    _, summary = report
    assert summary.name == "summary.md"
    for name in REPORT_FILES.values():
        path = summary.parent / name
        assert path.is_file() and path.stat().st_size > 1000, name


def test_pngs_are_images_of_the_expected_size(report):
    _, summary = report
    for role in ("shapes", "fields", "energy", "distance", "paper"):
        w, h = SIZES[role]
        with Image.open(summary.parent / REPORT_FILES[role]) as im:
            assert im.format == "PNG"
            assert im.size == (round(w * DPI), round(h * DPI)), role
            # not a blank canvas: a plot has many distinct colours
            assert len(im.convert("RGB").getcolors(maxcolors=1 << 16) or range(1 << 16)) > 50, role


def test_animation_is_small(report):
    _, summary = report
    w, h = SIZES["animation"]
    with Image.open(summary.parent / REPORT_FILES["animation"]) as im:
        assert im.format == "GIF"
        assert im.size == (round(w * ANIMATION_DPI), round(h * ANIMATION_DPI))
        assert 2 <= im.n_frames <= 100
    assert (summary.parent / REPORT_FILES["animation"]).stat().st_size < 2_000_000


def test_summary_says_what_the_run_did(report):
    run, summary = report
    text = summary.read_text()
    assert "# Relaxation report: short sag" in text
    for needle in ("| segments N | 20 |", "settled", "| steps |", "distance to the discrete static limit",
                   "distance to the closed form", "decay rate of the kinetic energy", "dominant frequency",
                   "energy balance error", "peak tension", "![shapes](shapes.png)"):
        assert needle in text, needle
    assert "n/a" not in text.split("## Figures")[0]


def test_existing_report_is_not_overwritten(report):
    run, summary = report
    assert summary.read_text() != "stale"
    before = {p.name: p.stat().st_mtime_ns for p in summary.parent.iterdir()}
    with pytest.raises(CaseError, match="already exists"):
        write_report(run, summary.parent)
    # refused before anything was written
    assert {p.name: p.stat().st_mtime_ns for p in summary.parent.iterdir()} == before


def test_report_refuses_a_static_file(tmp_path):
    from catenaria.output import write_static
    from catenaria.statics import solve_static

    case = load_case(SHORT)
    path = write_static(solve_static(case), case, tmp_path / "static.nc")
    with pytest.raises(CaseError, match="run file"):
        write_report(path, tmp_path / "out")


def test_sweep_script_opens_runs_along_case(tmp_path):
    import importlib.util
    from pathlib import Path

    import xarray as xr

    script = Path(__file__).resolve().parents[1] / "postprocess" / "sweep.py"
    spec = importlib.util.spec_from_file_location("sweep_script", script)
    sweep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sweep)
    code = sweep.main(["-o", str(tmp_path), "--values", "2", "4", "--set", "mesh.segments=16"])
    assert code == 0
    with xr.open_dataset(tmp_path / "sweep_metrics.nc") as m:
        assert list(m["case"].values) == [2.0, 4.0]
        assert m["case"].attrs["long_name"] == "string.stiffness"
        assert m["settle_time"].attrs["units"] == "s"
        assert np.all(m["final_max_distance"] < 1e-8) and np.all(m["distance_decay_rate"] > 0)
    with Image.open(tmp_path / "sweep.png") as im:
        assert im.size == (1300, 420)


def test_relaxation_report_script_wires_the_options(report, capsys):
    import importlib.util
    from pathlib import Path

    run, summary = report
    script = Path(__file__).resolve().parents[1] / "postprocess" / "relaxation_report.py"
    spec = importlib.util.spec_from_file_location("relaxation_report_script", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    # an existing report: refused with the CLI's bad-input code, before any work
    assert mod.main([str(run), "-o", str(summary.parent), "--tolerance", "1e-8", "--no-animation"]) == 2
    assert "already exists" in capsys.readouterr().err
