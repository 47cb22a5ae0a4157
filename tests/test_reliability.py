"""Regression tests of issue 20: each numbered defect, reproduced as the issue found it.

Every test here failed on the main branch the issue was filed against
(d732939) and passes now; the numbers in the names are the issue's.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria as cat
from catenaria.case import load_case
from catenaria.cli import main
from catenaria.discretisation.chain import Chain
from catenaria.initial import initial_positions
from catenaria.errors import CaseError
from catenaria.paths import check_writable, input_file

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "cases" / "sag" / "default.toml"
TWO = {"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}}}


def _one_line_error(capsys, *fragments: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("catenaria: error: ") and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


@pytest.fixture
def small_case(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(DEFAULT.read_text().replace("segments = 200", "segments = 10").replace("t_end = 100.0",
                                                                                           "t_end = 2.0"))
    return path


# ---------------------------------------------------------------------- 1, 2: paths
def test_1_nul_byte_in_initial_file_is_a_case_error(tmp_path, capsys):
    case = tmp_path / "nul.toml"
    case.write_text('[initial]\nshape = "file"\nfile = "run\\u0000.nc"\n[ends.a]\nkind = "fixed"\n'
                    'position = [0, 0]\n[ends.b]\nkind = "fixed"\nposition = [0.8, 0]\n')
    assert main(["run", str(case), "-o", str(tmp_path / "x.nc"), "--quiet"]) == 2
    _one_line_error(capsys, "initial.file", "NUL byte")
    with pytest.raises(CaseError, match="NUL byte"):
        input_file("a\x00b.nc", "case file")


@pytest.mark.parametrize("command", ["statics", "run", "modes"])
def test_2_empty_output_is_refused(small_case, tmp_path, capsys, command):
    assert main([command, str(small_case), "-o", "", "--quiet"] if command == "run"
                else [command, str(small_case), "-o", ""]) == 2
    _one_line_error(capsys, "output ''", "empty")
    for name in (".", ".."):
        with pytest.raises(CaseError, match="is a directory"):
            check_writable(name)


# ---------------------------------------------------------------------- 3: a file-size limit
def test_3_every_output_time_that_fits_is_written(tmp_path, monkeypatch):
    """A file-size limit of 600 kB: the writer fills it with whole output times and then stops cleanly."""
    import catenaria.output as output
    from catenaria.discretisation.mesh import Mesh
    from catenaria.errors import OutputError

    limit = 600_000
    monkeypatch.setattr(output, "_room", lambda directory, size: float(limit - size))
    case = load_case({**TWO, "mesh": {"segments": 50}})
    chain = Chain.from_case(case)
    r, v, _ = initial_positions(case, Mesh.from_case(case))
    y, _ = chain.consistent_state(0.0, r, v)
    state = chain.diagnostics(0.0, y)
    path = tmp_path / "run.nc"
    written = 0
    with pytest.raises(OutputError, match="no room for the next"):
        with output.RunWriter(path, case, Mesh.from_case(case).s, 2) as w:
            for k in range(1000):
                w.append(float(k), state)
                written = k + 1
    size = path.stat().st_size
    assert size <= limit  # the estimate holds: the limit was never crossed
    with output.open_output(path, "run") as ds:
        n = ds.sizes["time"]
        np.testing.assert_array_equal(ds["time"].values, np.arange(n, dtype=float))
        assert ds.attrs["status"] == "failed"
    # one output time holds 12 node fields of 51 values and ~20 scalars: ~5 kB; at least half the room is data
    per_time = 8 * (12 * 51 + 20)
    assert n * per_time >= 0.5 * limit and n < written


# ---------------------------------------------------------------------- 4: a tabulated law
def test_4_report_of_a_tabulated_law(tmp_path):
    case = load_case(ROOT / "cases" / "sag" / "tabulated_rope.toml",
                     ["mesh.segments=10", "run.t_end=2.0", "run.stop_when_settled=false"])
    run = tmp_path / "rope.nc"
    cat.simulate(case, run)
    summary = cat.write_report(run, tmp_path / "report", animation=False)
    text = summary.read_text()
    assert "tabulated law (4 points, EA up to 14.3)" in text  # slopes 6, 10, 14.3 of the table


# ---------------------------------------------------------------------- 5: the demo's modal comparison
@pytest.mark.slow
def test_5_demo_report_shows_no_comparison_of_strongly_damped_modes(tmp_path):
    """The demo case (overdamped drag): modes 2 and 3 have damping ratios 0.6 and 0.36; no frequency is 'measured'."""
    case = load_case(DEFAULT, ["mesh.segments=40"])
    run = tmp_path / "demo.nc"
    cat.simulate(case, run)
    text = cat.write_report(run, tmp_path / "report", animation=False).read_text()
    modes = text[text.index("## Modes"):]
    assert "No modal comparison:" in modes and "| mode | predicted f" not in modes
    ratios = cat.modes(case, count=3).damping_ratio.values
    assert ratios[1] > 0.2 and ratios[2] > 0.2  # the prediction's own damping ratios
    assert "too strongly damped" in modes and f"damping ratio {ratios[1]:.3g}" in modes


def test_5_overdamped_mode_is_named_as_such(tmp_path):
    from catenaria.report import _ringing

    modes = xr.Dataset({"damping_ratio": ("mode", [1.0]), "damped_frequency": ("mode", [0.0]),
                        "decay_rate": ("mode", [3.0])}, coords={"mode": [1]})
    run = xr.Dataset(coords={"time": np.arange(0, 10.0, 0.1)})
    assert "overdamped" in _ringing(run, modes, 1, 0.0)


# ---------------------------------------------------------------------- 6: the step limit
def test_6_a_run_that_progresses_is_not_stopped_by_the_step_limit():
    """Output once at the end and a step window of 50: the run takes many windows and still completes."""
    case = load_case(DEFAULT, ["mesh.segments=10", "run.t_end=5.0", "run.output_interval=5.0",
                               "run.max_num_steps=50", "run.stop_when_settled=false"])
    result = cat.simulate(case, None)
    assert result.status == "complete" and result.stats["solver_steps"] > 3 * 50


def test_6_the_rule_is_in_the_docs():
    text = (ROOT / "docs" / "formulation.md").read_text()
    assert "The step limit stops a solver that is stuck, not one that progresses." in text


# ---------------------------------------------------------------------- 7: redistribution with a force end
def _forced_wire(se: float, force: list[float], segments: int, internal: float | None = None) -> cat.Case:
    data = {"string": {"model": "redistribution", "length": 1.0, "density": 1.0, "stiffness": se},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "force", "force": force}},
            "mesh": {"segments": segments},
            "run": {"t_end": 200.0, "output_interval": 0.5, "stop_when_settled": True}}
    if internal is not None:
        data["damping"] = {"internal": internal}
    return load_case(data)


def test_7_default_start_of_a_forced_wire_runs_along_the_force():
    """The tangent of every static state at a force end is parallel to its force: the start is taut there."""
    from catenaria.discretisation.mesh import Mesh

    case = _forced_wire(0.8, [0.05, 0.4], 20)
    assert case.initial.shape == "straight"
    np.testing.assert_allclose(case.initial.direction, np.array([0.05, 0.4]) / math.hypot(0.05, 0.4))
    chain = Chain.from_case(case)
    r, v, _ = initial_positions(case, Mesh.from_case(case))
    y, _ = chain.consistent_state(0.0, r, v)
    tension = chain.diagnostics(0.0, y)["segment_tension"]
    assert np.all(tension > 0)  # was -0.4 in every segment: the whole wire started in compression
    # T e = F at the forced end, up to the weight of its node (mass lam h / 2, which accelerates at the start)
    assert abs(tension[-1] - math.hypot(0.05, 0.4)) <= 0.5 * (1.0 / 20) * 1.0


@pytest.mark.slow
@pytest.mark.parametrize("se_factor, force, segments, internal", [
    (None, [0.05, 0.4], 200, None),     # the case: SE = 0.8, default damping
    (1.2, [0.05, 0.4], 400, 0.2),       # near the threshold, finest mesh, the damping that stalled
    (5.0, [-0.2, 0.3], 100, 0.3),       # far above it, the damping that exited 3, force up and back
    (1.2, [0.3, 0.1], 50, 0.1),         # mostly sideways, light damping
], ids=["issue", "near-N400", "far-up-left", "sideways-N50"])
def test_7_forced_wire_settles_to_its_static_state(se_factor, force, segments, internal):
    """The grid's representatives (bench/bench_redistribution_force.py runs all 160 points)."""
    from catenaria.statics import solve_static, threshold

    case = _forced_wire(0.8, force, segments, internal)
    if se_factor is not None:
        case = case.updated({"string.stiffness": se_factor * float(threshold(case))})
    result = cat.simulate(case, None)
    assert result.status == "settled"
    ds = result.dataset()
    # the independent truth: the closed-form static state of the same wire
    static = solve_static(case)
    r = np.stack([ds["x"].values[-1], ds["z"].values[-1]], axis=-1)
    assert np.max(np.abs(r - np.asarray(static.position))) < 2e-3 * case.string.length


# ---------------------------------------------------------------------- 8: the progress bar
class _Bar:
    notes: list[str] = []

    def __init__(self, *args, **kwargs):
        self.disabled = kwargs.get("disable", False)

    def set_postfix_str(self, text, refresh=True):
        _Bar.notes.append(text)

    def update(self, n):
        pass

    def close(self):
        pass


def test_8_progress_notes_are_never_negative_nor_collapsed_in_a_healthy_run(monkeypatch):
    """A slack cable snapping taut: IDA retries steps (its trial times go back), the run is healthy."""
    import catenaria.integrate as integrate

    _Bar.notes = []
    monkeypatch.setattr(integrate, "tqdm", _Bar)
    monkeypatch.setattr(integrate, "PROGRESS_STEPS", 25)
    case = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "fixed", "position": [0.5, 0.0]}},
                      "string": {"compression": "slack", "stiffness": 200.0}, "mesh": {"segments": 100},
                      "initial": {"shape": "parabola"},
                      # IDA's retried trial steps are what the notes must not show (IMEX would take the snaps)
                      "run": {"t_end": 2.0, "output_interval": 0.5, "method": "ida"}})
    assert cat.simulate(case, None, progress=True).status == "complete"
    step_notes = [n for n in _Bar.notes if "step" in n and not n.startswith("steps=")]
    assert step_notes  # the notes were made
    assert not any("step -" in n for n in step_notes)
    assert not any("collapsed" in n for n in step_notes)


def test_8_the_api_is_quiet_unless_asked(monkeypatch, capfd):
    import catenaria.integrate as integrate

    real = integrate.tqdm
    monkeypatch.setattr(integrate, "tqdm", lambda *a, **k: real(*a, **{**k, "delay": 0.0, "mininterval": 0.0}))
    case = load_case(DEFAULT, ["mesh.segments=10", "run.t_end=1.0"])
    cat.simulate(case, None)
    assert capfd.readouterr().err == ""
    cat.simulate(case, None, progress=True)
    assert "t=1/1" in capfd.readouterr().err


# ---------------------------------------------------------------------- 9: catenaria modes
def test_9_small_redistribution_chain_has_its_modes(tmp_path, capsys):
    from catenaria.modal import linearise

    assert main(["modes", str(DEFAULT), "-o", str(tmp_path / "m.nc"), "--set", "string.model=redistribution",
                 "--set", "mesh.segments=8", "--count", "3"]) == 0
    case = load_case(DEFAULT, ["string.model=redistribution", "mesh.segments=8", "gravity.ramp_time=0"])
    ds = cat.modes(case, count=3)
    # the Rayleigh quotient of each mass-normalised shape on the linearised chain is its omega^2,
    # and each shape keeps the length: b^T phi = 0
    lin = linearise(case)
    for k in range(3):
        phi = np.column_stack([ds.shape_x.values[k], ds.shape_z.values[k]])[lin.free].ravel()
        local = (np.kron(np.eye(lin.free.size), lin.frame).T @ phi)
        omega2 = float(local @ (lin.stiffness @ local))
        assert math.isclose(omega2, float(ds.angular_frequency[k]) ** 2, rel_tol=1e-8)
        assert abs(float(lin.constraint @ local)) <= 1e-10 * np.linalg.norm(lin.constraint)


def test_9_heavily_damped_force_end_has_its_modes(tmp_path):
    case = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "force", "force": [0.05, 0.4]}},
                      "mesh": {"segments": 20}, "damping": {"transverse_ratio": 1e3}})
    ds = cat.modes(case, count=6)
    assert np.all(np.isfinite(ds.decay_rate.values)) and np.all(ds.decay_rate.values > 0)


def test_9_a_tensionless_line_has_no_modes_and_says_why(tmp_path, capsys):
    case = tmp_path / "slack.toml"
    case.write_text('[ends.a]\nkind = "fixed"\nposition = [0, 0]\n[ends.b]\nkind = "fixed"\nposition = [0.8, 0]\n'
                    '[mesh]\nsegments = 50\n[damping]\ninternal = 0.0\n')
    assert main(["modes", str(case), "-o", str(tmp_path / "m.nc"), "--set", "gravity.g=0"]) == 2
    _one_line_error(capsys, "no restoring force")


def test_9_mode_start_beyond_the_chain_names_initial_mode():
    case = load_case(DEFAULT, ["mesh.segments=10", "gravity.ramp_time=0", "initial.shape=static",
                               "initial.mode={number = 1000, amplitude = 0.01}"])
    with pytest.raises(CaseError, match=r"initial.mode.number = 1000: this chain has 18 modes"):
        cat.simulate(case, None)


# ---------------------------------------------------------------------- 10: report --modes, damaged files
@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("small_run")
    case = load_case(DEFAULT, ["mesh.segments=10", "run.t_end=2.0"])
    cat.simulate(case, folder / "run.nc")
    cat.write_modes(cat.modes(case, count=3), folder / "modes.nc")
    return folder, case


@pytest.mark.parametrize("damage, fragment", [
    (lambda ds: ds.drop_vars("shape_x"), "missing shape_x"),
    (lambda ds: ds.drop_vars("node_mass"), "missing node_mass"),
])
def test_10_damaged_modes_file_is_refused_and_leaves_nothing(small_run, tmp_path, capsys, damage, fragment):
    folder, _ = small_run
    with xr.open_dataset(folder / "modes.nc") as ds:
        damage(ds.load()).to_netcdf(tmp_path / "bad.nc")
    out = tmp_path / "report"
    assert main(["report", str(folder / "run.nc"), "-o", str(out), "--modes", str(tmp_path / "bad.nc")]) == 2
    _one_line_error(capsys, fragment)
    assert not out.exists()
    assert main(["info", str(tmp_path / "bad.nc")]) == 2
    _one_line_error(capsys, fragment)


@pytest.mark.parametrize("overrides, fragment", [
    (["ends.a.position=[0, 0, 0]", "ends.b.position=[0.8, 0, 0]"], "3-D modes for a 2-D run"),
    (["string.stiffness=3.0"], "[string]"),
])
def test_10_modes_of_another_case_are_refused(small_run, tmp_path, capsys, overrides, fragment):
    folder, case = small_run
    other = load_case(DEFAULT, ["mesh.segments=10", "run.t_end=2.0", *overrides])
    cat.write_modes(cat.modes(other, count=3), tmp_path / "other.nc")
    out = tmp_path / "report"
    assert main(["report", str(folder / "run.nc"), "-o", str(out), "--modes", str(tmp_path / "other.nc")]) == 2
    _one_line_error(capsys, fragment)
    assert not out.exists()


def test_10_sweep_file_without_status(tmp_path, capsys):
    ds = xr.Dataset({"message": ("point", ["", ""]), "id": ("point", ["a", "b"])},
                    attrs={"kind": "sweep", "title": "t"})
    ds.to_netcdf(tmp_path / "sweep.nc")
    assert main(["info", str(tmp_path / "sweep.nc")]) == 2
    _one_line_error(capsys, "missing status")
    assert main(["report", str(tmp_path / "sweep.nc"), "-o", str(tmp_path / "rep")]) == 2
    _one_line_error(capsys, "missing status")
    assert not (tmp_path / "rep").exists()


# ---------------------------------------------------------------------- 11: sweep files
@pytest.fixture
def sweep_dir(tmp_path):
    (tmp_path / "base.toml").write_text(DEFAULT.read_text())
    return tmp_path


@pytest.mark.parametrize("content, fragment", [
    (b'base = "base.toml"\ntitle = "\xff"\n', "not valid UTF-8"),
    (b'base = "base.toml"\nmax_points = ' + b"1" * 5000 + b"\n", "4300 digits"),
    (b'base = "base.toml"\nx = ' + b"[" * 3000 + b"]" * 3000 + b"\n", "nested 3000 deep"),
    (b'base = "' + b"x" * 300 + b'"\n[grid]\n"string.stiffness" = [1.0]\n', "File name too long"),
])
def test_11_unreadable_sweep_files(sweep_dir, capsys, content, fragment):
    path = sweep_dir / "sweep.toml"
    path.write_bytes(content)
    assert main(["sweep", str(path), "-o", str(sweep_dir / "out"), "--quiet"]) == 2
    _one_line_error(capsys, fragment)


def test_11_a_fifo_as_sweep_file_is_refused_at_once(sweep_dir):
    fifo = sweep_dir / "fifo.toml"
    os.mkfifo(fifo)
    # in a child: on the old main the read blocks for ever
    p = subprocess.run([sys.executable, "-m", "catenaria.cli", "sweep", str(fifo), "-o", str(sweep_dir / "o")],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert p.returncode == 2 and "FIFO" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("output, fragment", [
    ("", "the path is empty"),
    ("x" * 300, "File name too long"),
    ("/proc/catenaria-no-such-dir/out", "cannot be created"),
])
def test_11_sweep_outputs_that_cannot_be_written(sweep_dir, capsys, monkeypatch, output, fragment):
    path = sweep_dir / "sweep.toml"
    path.write_text('base = "base.toml"\n[grid]\n"string.stiffness" = [1.0]\n')
    monkeypatch.chdir(sweep_dir)  # -o '' would have meant this directory
    assert main(["sweep", str(path), "-o", output, "--quiet"]) == 2
    _one_line_error(capsys, fragment)
    assert sorted(p.name for p in sweep_dir.iterdir()) == ["base.toml", "sweep.toml"]


def test_11_huge_grid_is_refused_before_any_point_is_built(sweep_dir, monkeypatch):
    from catenaria.case import Case
    from catenaria.sweeps import load_sweep

    built = []
    real = Case.updated
    monkeypatch.setattr(Case, "updated", lambda self, *a, **k: built.append(1) or real(self, *a, **k))
    values = ", ".join(str(1.0 + i) for i in range(100))
    path = sweep_dir / "sweep.toml"
    path.write_text(f'base = "base.toml"\n[grid]\n"string.stiffness" = [{values}]\n"damping.drag" = [{values}]\n'
                    f'"run.t_end" = [{values}]\n')
    with pytest.raises(CaseError, match=r"100 x 100 x 100 = 1000000 points, more than max_points = 10000"):
        load_sweep(path)
    assert not built
    few = ", ".join(str(1.0 + i) for i in range(30))
    path.write_text(f'base = "base.toml"\n[grid]\n"string.stiffness" = [{values}]\n"run.t_endd" = [{few}]\n')
    with pytest.raises(CaseError) as info:  # 3000 bad points: the first few named, the others counted
        load_sweep(path)
    message = str(info.value)
    assert "3000 of 3000 points are invalid" in message and "... and 2995 more invalid point(s)" in message
    assert len(message) < 3000


# ---------------------------------------------------------------------- found by the fuzz of this issue
def test_coincident_supports_start_from_a_hanging_loop():
    """Supports at one point, odd N: the default parabola folded back with two coincident nodes and IDA failed at t = 0."""
    case = load_case({"ends": {"a": {"kind": "fixed", "position": [4.9, 4.9]},
                               "b": {"kind": "fixed", "position": [4.9, 4.9]}},
                      "mesh": {"segments": 5}, "run": {"t_end": 0.3, "output_interval": 0.1}})
    from catenaria.discretisation.mesh import Mesh

    r, _, _ = initial_positions(case, Mesh.from_case(case))
    np.testing.assert_allclose(np.linalg.norm(np.diff(r, axis=0), axis=1), 0.2, rtol=1e-12)  # l / N each
    assert cat.simulate(case, None).status == "complete"
    with pytest.raises(CaseError, match="initial.shape = 'straight': segment 0 of the start has length 0"):
        cat.simulate(case.updated({"initial.shape": "straight"}), None)


def test_modes_are_numbered_by_frequency_on_a_stiff_3d_chain():
    """The degenerate-pair rule used a tolerance relative to the largest omega^2: on a stiff chain it put all
    in-plane modes first (6395, 12354, 6395, 12354 Hz ...)."""
    case = load_case({"string": {"length": 1.0, "stiffness": 1.1e18}, "gravity": {"g": 1.27e9},
                      "ends": {"a": {"kind": "free"}, "b": {"kind": "fixed", "position": [6.0, 0.0, 0.0]}},
                      "mesh": {"segments": 2}})
    f = cat.modes(case, count=6).frequency.values
    assert np.all(np.diff(f) >= -1e-9 * f[1:])


def test_out_of_plane_family_keeps_all_its_modes_with_the_length_constraint():
    """A redistribution wire on a spring end in 3-D: round-off in the out-of-plane constraint column cost a
    mode (ValueError: cannot reshape) when every mode was asked for."""
    from catenaria.modal import degrees_of_freedom

    case = load_case({"string": {"model": "redistribution", "density": 0.447, "stiffness": 44.7},
                      "ends": {"a": {"kind": "fixed", "position": [-1.0, 1.0, 0.0]},
                               "b": {"kind": "spring", "position": [-2.0, 0.0, -1.0], "stiffness": 0.447,
                                     "damping": 0.447}},
                      "mesh": {"segments": 5}})
    count = degrees_of_freedom(case)
    ds = cat.modes(case, count=count)
    assert ds.sizes["mode"] == count == 14
    assert list(ds.polarisation.values).count("out-of-plane") == 5  # one per free node


def test_modes_file_damaged_in_its_attributes_is_bad_input(small_run, tmp_path, capsys):
    """Bytes flipped inside the HDF5 attribute heap: netCDF4 raised AttributeError from `info`."""
    folder, _ = small_run
    data = bytearray((folder / "modes.nc").read_bytes())
    hits = 0
    for fraction in np.linspace(0.05, 0.95, 19):
        at = int(fraction * (len(data) - 1))
        bad = bytearray(data)
        bad[at:at + 8] = bytes(b ^ 0xA5 for b in bad[at:at + 8])
        path = tmp_path / f"flip{at}.nc"
        path.write_bytes(bytes(bad))
        rc = main(["info", str(path)])
        err = capsys.readouterr().err
        assert rc in (0, 2) and "Traceback" not in err, err
        hits += rc == 2
    assert hits  # some of the flips hit what the reader needs


@pytest.mark.parametrize("damage, fragment", [
    (lambda ds: ds.rename_dims({"string_stiffness": "other"}), "its attributes say"),
    (lambda ds: ds.drop_vars("frequency"), "missing frequency"),
])
def test_damaged_modes_sweep_is_bad_input_in_report(tmp_path, capsys, damage, fragment):
    from catenaria.sweeps import build_spec
    from catenaria.sweeps.assemble import combine, write_dataset
    from catenaria.sweeps.task import run_point

    case = load_case(DEFAULT, ["mesh.segments=8"])
    spec = build_spec(case, {"string.stiffness": [1.0, 2.0]}, kind="modes", count=2)
    records = [run_point(p.case.to_toml(), str(tmp_path / f"{p.id}.nc"), "modes", True, 2) for p in spec.points]
    ds = combine(spec, records)
    write_dataset(damage(ds), tmp_path / "sweep.nc")
    assert main(["report", str(tmp_path / "sweep.nc"), "-o", str(tmp_path / "rep")]) == 2
    _one_line_error(capsys, fragment)
    assert not (tmp_path / "rep").exists()


@pytest.mark.parametrize("scale", [1.0, 7.06e6])
def test_parabola_start_with_the_chord_equal_to_the_length_is_the_straight_line(scale):
    """A chord equal to the length to round-off has no sag floating point resolves (fuzz: a 7000 km line, N = 2).

    Before, the sag's root bracket failed (scipy's brentq: no sign change, or no convergence), a bare traceback.
    """
    from catenaria.discretisation.shapes import parabola

    a = np.array([scale, 0.4 * scale])
    b = a + np.array([0.0, scale])
    length = float(np.linalg.norm(b - a)) * (1 + 1e-15)
    fractions = np.linspace(0.0, 1.0, 3)
    r = parabola(a, b, length, fractions)
    assert np.allclose(r, a + np.outer(fractions, b - a), rtol=0, atol=1e-12 * scale)


def test_singular_statics_on_a_surface_is_no_equilibrium_not_a_solver_traceback():
    """Fuzz-found (round 5): slack segments off gravity on a cylinder make the bordered Newton matrix singular.

    SuperLU raised ``RuntimeError: failed to factorize matrix`` from deep inside the static solve (and
    ``catenaria modes`` printed it as a traceback); a singular Newton matrix is no Newton step: the solve
    stops and says there is no equilibrium from that start (``NoEquilibrium``, exit 3), like every other
    failed static solve.
    """
    case = cat.load_case({
        "string": {"model": "elastic", "stiffness": 2.7e-05, "compression": "slack"},
        "gravity": {"g": 0.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]},
                 "b": {"kind": "spring", "position": [-1.0, 0.0, -1.0], "stiffness": 1.0, "mass": 1.0}},
        "mesh": {"segments": 7},
        "surfaces": [{"kind": "cylinder", "point": [0.7071067811865474, -0.7071067811865477, 0.0],
                      "axis": [0.7071067811865475, 0.7071067811865475, 0.0], "radius": 1.0}],
    })
    with pytest.raises(cat.NoEquilibrium, match="did not converge"):
        cat.discrete_static(case)
