"""Property tests of every input path: no traceback and no silent wrong answer.

Generated case dicts, TOML documents (valid, extreme, invalid, damaged
bytes) and ``--set`` overrides go through :func:`load_case`, the CLI,
:func:`solve_static` and short runs. The property: either a clear error of
the project's own types (:mod:`catenaria.errors`; from the CLI exit 2 or 3
and one line, no traceback) or a valid result that satisfies its own
boundary conditions (fixed ends on their supports, global force balance of
a static solution, finite states).

``make test`` runs ~200 examples in all (derandomised, deterministic);
``make fuzz`` (``CATENARIA_FUZZ=1``) runs 25 times as many over wider
magnitudes and prints the count of each outcome per input path. There a
defect (any other exception, or a result that fails its checks) is
collected instead of stopping the search, all of them are printed, and
the test fails at the end if there was one.

The issue's examples (#11) are pinned below the properties.
"""

from __future__ import annotations

import collections
import itertools
import math
import re
import traceback
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from catenaria.case import ECHO_LIMIT, load_case, parse_override, parse_toml
from catenaria.cli import main
from catenaria.errors import CaseError, CatenariaError, NoEquilibrium
from catenaria.discretisation.mesh import Mesh
from catenaria.physics.ends import end_from_spec

from test_cli_errors import CASE_TEXT
from strategies import (FUZZ, case_dicts, examples, invalid_case_dicts, overrides, sweep_documents, toml_bytes,
                        toml_documents)

#: outcome counts per input path, printed by ``make fuzz``
OUTCOMES: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
#: defects found under ``make fuzz``: (path, summary) -> (count, one example input)
DEFECTS: dict[tuple[str, str], list] = {}
#: under ``make fuzz``: messages of the solver errors (not CaseError), a few per path and type are printed
SAMPLES: dict[tuple[str, str], list[str]] = {}

SETTINGS = dict(deadline=None, derandomize=not FUZZ, database=None if not FUZZ else settings.default.database,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much, HealthCheck.function_scoped_fixture])
#: longest line an error message may have: at most MAX_CLAUSES clauses, each a field and a value echoed
#: at most ECHO_LIMIT characters, a message and at most a list of the known keys (~320 characters)
MAX_LINE = 1400


class Defect(AssertionError):
    """A result that fails its own checks."""


def _check_message(err: CatenariaError) -> None:
    message = str(err)
    if len(message.splitlines()) != 1 or len(message) > MAX_LINE:
        raise Defect(f"unclear {type(err).__name__} message ({len(message)} chars): {message[:300]!r}")


def outcome(path: str, example, fn):
    """Run ``fn``; count its outcome under ``path``. Returns its result, or None on a project error.

    Any other exception is a defect: raised at once in the test suite (so
    that hypothesis shrinks it), collected under ``make fuzz``.
    """
    try:
        try:
            result = fn()
        except CatenariaError as err:
            _check_message(err)  # an unclear message is a defect, collected below under make fuzz
            raise
    except CatenariaError as err:
        OUTCOMES[path][type(err).__name__] += 1
        if FUZZ and type(err) is not CaseError:  # the solvers' refusals are worth reading
            SAMPLES.setdefault((path, type(err).__name__), []).append(f"{str(err)[:160]} <- {str(example)[:300]}")
        return None
    except Exception as err:
        if not FUZZ:
            raise
        frame = traceback.extract_tb(err.__traceback__)[-1]
        what = re.sub(r"[-+]?\d[\d.e+-]*", "#", str(err))[:100]  # numbers vary between examples of one defect
        key = (path, f"{type(err).__name__}: {what} ({Path(frame.filename).name}:{frame.lineno})")
        entry = DEFECTS.setdefault(key, [0, example])
        entry[0] += 1
        OUTCOMES[path]["defect"] += 1
        return None
    OUTCOMES[path]["valid"] += 1
    return result


@pytest.fixture(scope="module", autouse=True)
def _report_outcomes():
    yield
    if not FUZZ:
        return
    total = sum(sum(c.values()) for c in OUTCOMES.values())
    print(f"\n\nfuzz outcomes ({total} examples):")
    for path, counts in OUTCOMES.items():
        print(f"  {path:<18} " + ", ".join(f"{k} {v}" for k, v in counts.most_common()))
    for (path, kind), messages in SAMPLES.items():
        print(f"  {path} {kind}, e.g.:")
        for message in messages[:3]:
            print(f"      {message}")
    print(f"defects: {sum(v[0] for v in DEFECTS.values())} ({len(DEFECTS)} distinct)")
    for (path, summary), (count, example) in DEFECTS.items():
        print(f"  [{path}] x{count} {summary}\n      example: {str(example)[:3000]}")


def _fail_on_defects(path: str) -> None:
    found = [k for k in DEFECTS if k[0] == path]
    assert not found, f"{len(found)} distinct defects on {path}: {found}"


# ------------------------------------------------------------------ checks of valid results
def _scale(case) -> float:
    pos = [np.abs(e.position).max() for e in (case.ends.a, case.ends.b) if e.position is not None]
    return max([case.string.length] + pos)


def _check_static(case, sol) -> None:
    """A static solution satisfies its boundary conditions and the global force balance.

    The loads it balances are worked out here from the case alone: the line's
    submerged weight, uniform fields, point masses with their buoyancy, and
    a body at an end, which is in that end's force (the force on the string).
    The balance is not checked where a load depends on the shape (a central
    or rotating field, a current's drag, a seabed's reaction).
    """
    r = np.asarray(sol.position, float)
    if not np.all(np.isfinite(r)):
        raise Defect("non-finite static positions")
    tol = 1e-8 * _scale(case)
    dim = case.dimension
    g = case.gravity.g
    rho = case.fluid.density if case.fluid is not None else 0.0
    current = case.fluid is not None and case.fluid.current is not None \
        and bool(np.any(case.fluid.current_function.value(0.0)))
    up = np.eye(dim)[-1]
    for name, node, force in (("a", 0, sol.force_a), ("b", -1, sol.force_b)):
        end = getattr(case.ends, name)
        body = -((end.mass or 0.0) - rho * (end.volume or 0.0)) * g * up  # the body's weight less its buoyancy
        dragged = current and bool(end.drag_area)
        if end.kind == "fixed" and np.max(np.abs(r[node] - np.asarray(end.position))) > tol:
            raise Defect(f"end {name} at {r[node].tolist()}, its support at {end.position} (tolerance {tol:.3g})")
        if end.kind in ("free", "force") and not dragged:
            applied = body + (end.force_function.value(0.0) if end.kind == "force" else 0.0)
            if np.max(np.abs(np.asarray(force) - applied)) > 1e-8 * max(1.0, np.max(np.abs(applied))):
                raise Defect(f"{end.kind} end {name}: force {list(force)}, applied {applied.tolist()}")
    if current or case.seabed is not None or any(f.kind != "uniform" for f in case.fields):
        return
    # the forces on the string and its loads balance: F_a + F_b + q l + sum of the point masses' weights = 0
    load = -(case.string.density - rho * case.string.area) * g * case.string.length * up
    for field in case.fields:
        load = load + np.asarray(field.force_function.value(0.0), float) * case.string.length
    for mass in case.masses:
        load = load - (mass.mass - rho * mass.volume) * g * up
    net = np.asarray(sol.force_a, float) + np.asarray(sol.force_b, float) + load
    size = np.max(np.abs(load)) + np.max(np.abs(sol.force_a)) + np.max(np.abs(sol.force_b))
    if np.max(np.abs(net)) > 1e-7 * size:
        raise Defect(f"end forces and loads do not balance: net {net.tolist()} against {size:.3g}")


def _check_run(case, result) -> None:
    """A run that returns ended normally, with finite states and its held ends on their supports."""
    if result.status not in ("complete", "settled"):
        raise Defect(f"status {result.status!r} returned instead of raised")
    ds = result.dataset()
    names = ["x", "y", "z"] if case.dimension == 3 else ["x", "z"]
    r = np.stack([ds[n].values[-1] for n in names], axis=-1)
    if not np.all(np.isfinite(r)):
        raise Defect("non-finite positions in the final state")
    t = float(ds.time.values[-1])
    for name, node in (("a", 0), ("b", -1)):
        sup = end_from_spec(getattr(case.ends, name)).active(t)
        if sup.held and np.max(np.abs(r[node] - sup.point(t)[0])) > 1e-8 * _scale(case):
            raise Defect(f"held end {name} at {r[node].tolist()}, its support at {sup.point(t)[0].tolist()}")
    if case.surfaces and not float(np.max(ds.surface_defect.values)) <= 1e-9 * case.string.length:
        raise Defect(f"a node {float(np.max(ds.surface_defect.values)):.3g} off its surface")


# ------------------------------------------------------------------ properties
# Each property is a hypothesis function called by its test, which then fails on the defects collected
# under `make fuzz` (there the search goes on past a defect, to count every outcome).
@settings(max_examples=examples(60), **SETTINGS)
@given(st.one_of(case_dicts(), invalid_case_dicts()))
def _case_dicts(data):
    def check():
        case = load_case(data)
        if load_case(parse_toml(case.to_toml(), "round trip")) != case:
            raise Defect("the case's own TOML does not load back to the same case")
        return case

    outcome("load_case(dict)", data, check)


def test_case_dicts_validate_or_say_why():
    """Any case dict gives a Case (that survives its own TOML round trip) or one CaseError."""
    _case_dicts()
    _fail_on_defects("load_case(dict)")


@settings(max_examples=examples(50), **SETTINGS)
@given(document=toml_documents())
def _toml_files(folder, document):
    path = folder / "case.toml"
    path.write_bytes(document)

    def check():
        try:
            return load_case(path)
        except CaseError as err:
            if str(path) not in str(err) and "invalid case" not in str(err):
                raise Defect(f"the message names neither the file nor a field: {str(err)[:200]}") from None
            raise

    outcome("load_case(file)", document[:300], check)


def test_toml_files_load_or_name_the_file(tmp_path):
    """Bytes of any case file load or give one CaseError naming the file."""
    _toml_files(tmp_path)
    _fail_on_defects("load_case(file)")


@settings(max_examples=examples(30), **SETTINGS)
@given(st.lists(overrides(), min_size=1, max_size=3))
def _overrides(sets):
    base = {"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
            "mesh": {"segments": 8}}
    outcome("--set", sets, lambda: load_case(base, sets))


def test_overrides_apply_or_say_why():
    """``--set`` literals of any kind apply or give one CaseError."""
    _overrides()
    _fail_on_defects("--set")


@settings(max_examples=examples(20), **SETTINGS)
@given(document=toml_documents())
def _cli_statics(folder, capsys, document):
    (folder / "case.toml").write_bytes(document)

    def check():
        capsys.readouterr()
        rc = main(["statics", str(folder / "case.toml"), "-o", str(folder / "out.nc"), "--overwrite"])
        err = capsys.readouterr().err
        if rc not in (0, 2, 3):
            raise Defect(f"exit {rc}: {err[:300]!r}")
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if rc != 0 and (len(lines) != 1 or not lines[0].startswith("catenaria: error: ")):
            raise Defect(f"exit {rc} with {len(lines)} lines on stderr: {err[:300]!r}")
        if rc != 0:  # counted as the error type its exit code stands for
            raise CaseError(lines[0]) if rc == 2 else NoEquilibrium(lines[0])
        return rc

    outcome("cli statics", document[:300], check)


def test_cli_statics_exits_2_or_3_with_one_line(tmp_path, capsys):
    """``catenaria statics`` on any case file: exit 0, or exit 2 / 3 with one line and no traceback."""
    _cli_statics(tmp_path, capsys)
    _fail_on_defects("cli statics")


@settings(max_examples=examples(40), **SETTINGS)
@given(case_dicts(dynamic=False, max_segments=40))
def _statics(data):
    from catenaria.statics import solve_static

    def check():
        case = load_case(data)
        sol = solve_static(case)
        _check_static(case, sol)
        return sol

    outcome("solve_static", data, check)


def test_statics_verified_or_no_equilibrium():
    """solve_static gives a solution on its supports in force balance, or a project error."""
    _statics()
    _fail_on_defects("solve_static")


@settings(max_examples=examples(20), **SETTINGS)
@given(case_dicts(max_segments=5))
def _runs(data):
    from catenaria.integrate import simulate

    def check():
        case = load_case(data)
        result = simulate(case, None, progress=False)
        _check_run(case, result)
        return result

    outcome("run", data, check)


@pytest.mark.slow
def test_short_runs_end_cleanly():
    """A short run at tiny N ends complete or settled with its ends on their supports, or raises a project error."""
    _runs()
    _fail_on_defects("run")


def _cli(argv: list[str], capsys) -> int:
    """``main(argv)``: exit 0, or exit 2 / 3 with one ``catenaria: error:`` line (raised as that error)."""
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    if rc not in (0, 2, 3):
        raise Defect(f"exit {rc}: {err[:300]!r}")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if rc != 0 and (len(lines) != 1 or not lines[0].startswith("catenaria: error: ")):
        raise Defect(f"exit {rc} with {len(lines)} lines on stderr: {err[:300]!r}")
    if rc != 0:
        raise CaseError(lines[0]) if rc == 2 else NoEquilibrium(lines[0])
    return rc


@settings(max_examples=examples(20), **SETTINGS)
@given(data=st.one_of(case_dicts(dynamic=False, max_segments=12), case_dicts(max_segments=8)),
       count=st.one_of(st.integers(1, 8), st.sampled_from([0, -3, 10**6]), st.integers(9, 60)))
def _cli_modes(folder, capsys, data, count):
    from catenaria.modal import open_modes

    (folder / "case.toml").write_bytes(toml_bytes(data))
    out = folder / "modes.nc"

    def check():
        rc = _cli(["modes", str(folder / "case.toml"), "-o", str(out), "--overwrite", "--count", str(count)], capsys)
        with open_modes(out) as ds:  # exit 0: the file holds the modes asked for, ordered and normalised
            f = ds["frequency"].values
            if ds.sizes["mode"] != count or not np.all(np.isfinite(f)) or np.any(np.diff(f) < -1e-9 * f.max()):
                raise Defect(f"{ds.sizes['mode']} modes for --count {count}, frequencies {f.tolist()[:8]}")
            names = [c for c in ("x", "y", "z") if f"shape_{c}" in ds]
            norm = sum((ds["node_mass"] * ds[f"shape_{c}"] ** 2).sum("s") for c in names).values
            # in a fluid the shapes are normalised with the added mass too, which the file's node masses do not
            # hold (its scaling of the frequencies is tested in closed form in test_fluid_masses)
            added = data.get("fluid", {}).get("density", 0) > 0 and data["string"].get("diameter", 0) > 0 \
                and data["string"].get("added_mass", 1.0) > 0
            if not added and not np.allclose(norm, 1.0, rtol=1e-8):
                raise Defect(f"shapes not mass-normalised: {norm.tolist()[:8]}")
        return rc

    outcome("cli modes", (count, data), check)


def test_cli_modes_exits_2_or_3_or_gives_the_modes_asked_for(tmp_path, capsys):
    """``catenaria modes`` on any case and ``--count``: the modes asked for, or one line and exit 2 / 3."""
    _cli_modes(tmp_path, capsys)
    _fail_on_defects("cli modes")


#: the base case of the sweep and derived-file properties: an elastic string between two supports, N = 8
SWEEP_BASE = CASE_TEXT


@settings(max_examples=examples(40), **SETTINGS)
@given(document=sweep_documents())
def _sweep_files(folder, capsys, document):
    from catenaria.sweeps import load_sweep
    from catenaria.sweeps.spec import DEFAULT_MAX_POINTS, ERRORS_SHOWN

    path = folder / "sweep.toml"
    path.write_bytes(document)

    def check():
        try:
            spec = load_sweep(path)
        except CaseError as err:  # the command line says the same, exit 2, before any work
            if " points are invalid (nothing was run):\n" in str(err):
                # the one multi-line message (pinned by test_sweep_spec): a head line, then one per point
                lines = str(err).splitlines()
                shown = len([ln for ln in lines[1:] if ln.startswith("  point (")])
                if shown > ERRORS_SHOWN or len(lines) > 1 + ERRORS_SHOWN * 3 + 1:
                    raise Defect(f"an error of {len(lines)} lines naming {shown} points") from None
                raise CaseError(lines[0]) from None  # counted as the refusal it is
            _cli(["sweep", str(path), "-o", str(folder / "out"), "--quiet"], capsys)
            raise Defect("load_sweep refused the file but `catenaria sweep` exited 0") from None
        expected = (math.prod(len(v) for v in spec.values.values()) if spec.layout == "grid"
                    else len({p.id for p in spec.points}))
        if len(spec.points) != expected or len({p.id for p in spec.points}) != len(spec.points):
            raise Defect(f"{len(spec.points)} points, {expected} expected, {len({p.id for p in spec.points})} ids")
        if len(spec.points) > DEFAULT_MAX_POINTS:
            raise Defect(f"{len(spec.points)} points accepted")
        if (folder / "out").exists():
            raise Defect("a refused or validated sweep wrote its output directory")
        return spec

    outcome("sweep file", document[:300], check)


def test_sweep_files_validate_or_say_why(tmp_path, capsys):
    """Any sweep file: a spec with one validated point per grid combination, or one CaseError (CLI: exit 2)."""
    (tmp_path / "base.toml").write_text(SWEEP_BASE)
    (tmp_path / "basedir").mkdir()
    _sweep_files(tmp_path, capsys)
    _fail_on_defects("sweep file")


@pytest.fixture(scope="module")
def derived(tmp_path_factory) -> dict[str, Path]:
    """A short run, its modes, and a statics sweep and a modes sweep of its case (no dask: the tasks run here)."""
    from catenaria.modal import modes, write_modes
    from catenaria.sweeps import build_spec
    from catenaria.sweeps.assemble import combine, write_dataset
    from catenaria.sweeps.task import run_point

    root = tmp_path_factory.mktemp("derived")
    (root / "case.toml").write_text(SWEEP_BASE)
    case = load_case(root / "case.toml")
    from catenaria.integrate import simulate

    simulate(case, root / "run.nc")
    write_modes(modes(case, count=3), root / "modes.nc")
    files = {"case": root / "case.toml", "run": root / "run.nc", "modes": root / "modes.nc"}
    for kind in ("statics", "modes"):
        spec = build_spec(case, {"string.stiffness": [1.0, 2.0]}, kind=kind, count=2 if kind == "modes" else None)
        (root / kind).mkdir()
        records = [run_point(p.case.to_toml(), str(root / kind / f"{p.id}.nc"), kind, True, 2) for p in spec.points]
        files[f"sweep_{kind}"] = write_dataset(combine(spec, records), root / f"sweep_{kind}.nc")
        files[f"point_{kind}"] = root / kind / f"{spec.points[0].id}.nc"
        files[f"point_{kind}_case"] = spec.points[0].case
    return files


_COPIES = itertools.count()

#: what each derived file needs (a damage to one of these must never give exit 0)
NEEDED = {
    "modes": ("frequency", "decay_rate", "damped_frequency", "damping_ratio", "node_mass", "shape_x", "shape_z",
              "x", "z", "polarisation", "symmetry"),
    "sweep_statics": ("status", "message", "id"),
    "sweep_modes": ("status", "message", "id"),
}


@st.composite
def damages(draw, names: list[str]):
    """A damage of a netCDF file: (kind, argument)."""
    kind = draw(st.sampled_from(["drop", "drop", "nan", "attr", "attr_drop", "truncate", "bytes", "rename_dim"]))
    if kind in ("drop", "nan"):
        return kind, draw(st.sampled_from(names))
    if kind == "attr":
        return kind, (draw(st.sampled_from(["kind", "case", "title", "status", "n_failed", "sweep_keys"])),
                      draw(st.one_of(st.text(max_size=30), st.sampled_from(["modes", "sweep", "run", "[x"]))))
    if kind == "attr_drop":
        return kind, draw(st.sampled_from(["kind", "case", "title", "sweep_keys", "n_failed", "mode_count"]))
    if kind == "rename_dim":
        return kind, draw(st.sampled_from(["s", "mode", "point", "string_stiffness"]))
    return kind, draw(st.floats(0.0, 1.0))


def _damage(src: Path, dst: Path, damage, needed: tuple[str, ...] = ()) -> bool:
    """Write a damaged copy; True if the damage hits what the file's readers need (``needed``: exit 0 is wrong)."""
    import xarray as xr

    kind, arg = damage
    if kind in ("truncate", "bytes"):
        data = bytearray(src.read_bytes())
        at = int(arg * (len(data) - 1))
        if kind == "truncate":
            data = data[:at]
        else:
            data[at:at + 8] = bytes((b ^ 0xA5) for b in data[at:at + 8])
        dst.write_bytes(bytes(data))
        return kind == "truncate"
    with xr.open_dataset(src, decode_times=False) as ds:
        ds = ds.load()
    harmful = False
    if kind == "drop" and arg in ds.variables:
        ds = ds.drop_vars(arg)
        harmful = arg in needed
    elif kind == "nan" and arg in ds.variables and ds[arg].dtype.kind == "f":
        ds[arg] = ds[arg].copy(data=np.full(ds[arg].shape, np.nan))
        harmful = arg in needed and arg not in ("status", "message", "id")
    elif kind == "attr":
        ds.attrs[arg[0]] = arg[1]
    elif kind == "attr_drop":
        ds.attrs.pop(arg, None)
    elif kind == "rename_dim" and arg in ds.dims:
        ds = ds.rename_dims({arg: arg + "_x"})
    ds.to_netcdf(dst)
    return harmful


@settings(max_examples=examples(12), **SETTINGS)
@given(which=st.sampled_from(["modes", "sweep_statics", "sweep_modes"]), data=st.data())
def _derived_files(folder, capsys, files, which, data):
    import xarray as xr

    with xr.open_dataset(files[which], decode_times=False) as ds:
        names = sorted(ds.variables)
    damage = data.draw(damages(names))
    bad = folder / f"{next(_COPIES)}" / f"{which}.nc"  # a new file each time: HDF5 keeps read files locked
    bad.parent.mkdir()
    harmful = _damage(files[which], bad, damage, NEEDED[which])
    report = data.draw(st.integers(0, 3)) == 0  # a report is slower: one example in four
    commands = [["info", str(bad)]]
    if report:
        out = str(folder / f"rep{data.draw(st.integers(0, 10**9))}")
        commands.append(["report", str(files["run"]), "-o", out, "--modes", str(bad), "--no-animation"]
                        if which == "modes" else ["report", str(bad), "-o", out])

    def check():
        for argv in commands:
            _cli(argv, capsys)
            if harmful:
                raise Defect(f"`catenaria {argv[0]}` exited 0 on a file damaged where it matters ({damage})")
        return True

    outcome(f"damaged {which.split('_')[0]}", (damage, report), check)


def test_damaged_modes_and_sweep_files_say_why(tmp_path, capsys, derived):
    """``info`` and ``report`` of damaged MODES and sweep files: one line and exit 2, never exit 0 on missing data."""
    _derived_files(tmp_path, capsys, derived)
    _fail_on_defects("damaged modes")
    _fail_on_defects("damaged sweep")


@settings(max_examples=examples(10), **SETTINGS)
@given(which=st.sampled_from(["statics", "modes"]), damage=damages(["x", "z", "frequency", "node_mass", "shape_x",
                                                                      "tension", "theta"]))
def _resume_points(folder, files, which, damage):
    from catenaria.sweeps.task import is_done, summarise

    src, case = files[f"point_{which}"], files[f"point_{which}_case"]
    bad = folder / f"{next(_COPIES)}" / src.name  # a new file each time: HDF5 keeps read files locked
    bad.parent.mkdir()
    _damage(src, bad, damage)

    def check():
        done = is_done(bad, case, which, 2)  # --resume skips a point only if this is True
        if done:
            record = summarise(bad, case, which, "complete", "")
            if record.attrs.get("notes"):
                raise Defect(f"--resume would skip a point whose file cannot be summarised: {record.attrs['notes']}")
        return done

    outcome("resume point", damage, check)


def test_resume_skips_only_points_whose_file_is_whole(tmp_path, derived):
    """``--resume`` on damaged point files: a point counts as done only if its file is complete and readable."""
    _resume_points(tmp_path, derived)
    _fail_on_defects("resume point")


# ------------------------------------------------------------------ the examples of issue #11
TWO_SUPPORTS = {"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
                "mesh": {"segments": 8}}


@pytest.mark.parametrize("content, fragments", [
    pytest.param(b"[mesh]\nsegments = " + b"1" * 5000 + b"\n", ["line 2", "4300 digits"], id="5000-digit-int"),
    pytest.param(b'title = "ok"\n[string]\nmodel = "\xff"\n', ["not valid UTF-8", "line 3"], id="not-utf8"),
    pytest.param(b"[initial]\ndirection = " + b"[" * 3000 + b"]" * 3000, ["nested 3000 deep", "line 2"],
                 id="deep-nesting"),
    pytest.param(b"[mesh\n", ["not valid TOML", "line 1"], id="syntax"),
])
def test_unreadable_case_file_names_file_and_line(tmp_path, content, fragments):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(CaseError) as info:
        load_case(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for fragment in fragments:
        assert fragment in message


@pytest.mark.parametrize("text, fragment", [
    ("mesh.segments=" + "1" * 5000, "4300 digits"),
    ("initial.direction=" + "[" * 3000 + "]" * 3000, "nested 3000 deep"),
    ("ends.b.position=[0.7,0", "not valid TOML"),
])
def test_unreadable_override_is_a_case_error(text, fragment):
    with pytest.raises(CaseError) as info:
        parse_override(text)
    assert fragment in str(info.value) and str(info.value).startswith("--set '")
    assert len(str(info.value)) < 300


def test_bare_word_override_is_a_string():
    assert parse_override("string.model=redistribution") == ("string.model", "redistribution")
    assert parse_override("title=a sagging string") == ("title", "a sagging string")


@pytest.mark.parametrize("ends, names", [
    ({"a": {"kind": "fixed", "position": [0, 0]}, "b": {"kind": "force", "force": [0, 0, 1]}},
     ["ends.a.position has 2 components", "ends.b.force has 3"]),
    ({"a": {"kind": "fixed", "position": [0, 0, 0]}, "b": {"kind": "fixed", "position": [0.5, 0]}},
     ["ends.a.position has 3 components", "ends.b.position has 2"]),
])
def test_mixed_dimensions_name_the_fields(ends, names):
    with pytest.raises(CaseError) as info:
        load_case({"ends": ends})
    for name in names:
        assert name in str(info.value)


def test_long_values_are_echoed_truncated():
    with pytest.raises(CaseError) as info:
        load_case({"string": {"length": "x" * 5000}, "title": ["y" * 5000], "z" * 500: 1})
    message = str(info.value)
    assert "string.length = 'xxx" in message and "..." in message
    assert "x" * (ECHO_LIMIT + 1) not in message and "y" * (ECHO_LIMIT + 1) not in message
    assert "z" * (ECHO_LIMIT + 1) not in message
    assert len(message) < 600


def _hanging(direction=None, **initial):
    ini = dict(initial)
    if direction is not None:
        ini["direction"] = direction
    return {"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "free"}},
            "mesh": {"segments": 4}, "initial": ini, "run": {"t_end": 0.2, "output_interval": 0.1}}


def test_tiny_direction_is_normalised():
    from catenaria.initial import initial_positions

    case = load_case(_hanging([1e-300, 0.0, 0.0], shape="straight"))
    r, _, _ = initial_positions(case, Mesh.from_case(case))
    np.testing.assert_allclose(r[-1], [1.0, 0.0, 0.0], rtol=0, atol=1e-15)  # l = 1 along +x
    case = load_case(_hanging([5e-324, 0.0, -5e-324], shape="straight"))
    r, _, _ = initial_positions(case, Mesh.from_case(case))
    np.testing.assert_allclose(r[-1], [math.sqrt(0.5), 0.0, -math.sqrt(0.5)], rtol=0, atol=1e-15)


def test_zero_direction_names_the_field():
    with pytest.raises(CaseError, match="initial.direction"):
        load_case(_hanging([0.0, 0.0, 0.0], shape="straight"))


@pytest.mark.parametrize("ends, shape, end_of_b", [
    ({"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}}, "straight", [0.0, -1.0]),
    ({"a": {"kind": "force", "force": [0.0, 0.1]}, "b": {"kind": "fixed", "position": [0.0, 2.0]}}, "straight",
     [0.0, 2.0]),
    ({"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.6, 0.0]}}, "parabola",
     [0.6, 0.0]),
    ({"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [1.5, 0.0]}}, "straight",
     [1.5, 0.0]),
])
def test_default_shape_fits_the_ends(ends, shape, end_of_b):
    """No initial.shape: a parabola between close supports, else straight (taut, or hanging from the fixed end)."""
    from catenaria.initial import initial_positions

    case = load_case({"ends": ends, "mesh": {"segments": 4}})
    assert case.initial.shape == shape
    r, _, _ = initial_positions(case, Mesh.from_case(case))
    np.testing.assert_allclose(r[-1], end_of_b, atol=1e-12)
    if ends["a"]["kind"] != "fixed":  # hanging from end b: end a one length below it
        np.testing.assert_allclose(r[0], [0.0, 1.0], atol=1e-12)


def test_default_shape_runs_a_forced_end():
    from catenaria.integrate import simulate

    case = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "force", "force": [0.2, 0.0]}},
                      "mesh": {"segments": 4}, "run": {"t_end": 0.2, "output_interval": 0.1}})
    assert simulate(case, None, progress=False).status == "complete"


@pytest.mark.parametrize("density", [1e12, 1e15, 1e18])
def test_consistent_theta_scales_with_w_l_over_se(density):
    """Theta of a heavy, soft wire: the acceleration constraint holds and Theta SE / (w l) is scale-free.

    Multiplying the density by k multiplies every force but the springs by k:
    the Theta solving the constraint is k times larger (Theta SE / (w l)
    invariant, to the extent that SE (lambda - 1) is negligible). Before the
    fix, density >= 1e15 gave ZeroDivisionError (a unit secant probe below round-off).
    """
    from catenaria.discretisation.chain import Chain
    from catenaria.initial import initial_positions

    case = load_case({**TWO_SUPPORTS, "string": {"model": "redistribution", "density": density, "stiffness": 1.0}})
    chain = Chain.from_case(case)
    r, v, _ = initial_positions(case, Mesh.from_case(case))
    theta = chain.consistent_theta(0.0, r, v)
    ref = load_case({**TWO_SUPPORTS, "string": {"model": "redistribution", "density": 1e9, "stiffness": 1.0}})
    theta_ref = Chain.from_case(ref).consistent_theta(0.0, r, v)
    np.testing.assert_allclose(theta / density, theta_ref / 1e9, rtol=1e-6)
    # the constraint d^2/dt^2 sum L = 0 through the accelerations: sum e_j . (a_{j+1} - a_j) = 0 at rest
    seg = chain.segments(r, v, theta)
    acc = chain.accelerations(0.0, r, v, theta)
    lddot = np.einsum("ij,ij->i", seg.e, np.diff(acc, axis=0))
    assert abs(lddot.sum()) <= 1e-8 * np.abs(lddot).sum()


def test_static_start_below_threshold_is_no_equilibrium(tmp_path, capsys):
    """A redistribution static start below its threshold: exit 3 naming the threshold (was an AssertionError)."""
    case = tmp_path / "case.toml"
    case.write_bytes(toml_bytes({**TWO_SUPPORTS, "string": {"model": "redistribution", "density": 1e12,
                                                              "stiffness": 20.0},
                                 "initial": {"shape": "static"}, "run": {"t_end": 1.0, "output_interval": 0.5}}))
    rc = main(["run", str(case), "-o", str(tmp_path / "run.nc"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 3 and "existence threshold" in err and "initial.shape = 'static'" in err
    assert len(err.strip().splitlines()) == 1


def test_band_solver_memory_is_estimated_up_front(tmp_path):
    from catenaria.integrate import check_runnable

    case = load_case(Path(__file__).resolve().parents[1] / "cases/sag/default.toml",
                     ["mesh.segments=8000", "run.linsolver=band"])
    with pytest.raises(CaseError) as info:
        check_runnable(case)
    # elastic 2-D: 6 unknowns per node, 48006 x 48006 doubles = 17.2 GiB
    assert "48006 x 48006" in str(info.value) and "17.2 GiB" in str(info.value) and "'sparse'" in str(info.value)
    check_runnable(case.updated({"run.linsolver": "sparse"}))


def test_collapsed_step_is_named_in_the_failure():
    from catenaria.errors import SolverFailure
    from catenaria.integrate import simulate

    # undamped, stiff and light: the axial wave crosses a segment in 2e-8
    case = load_case({**TWO_SUPPORTS, "string": {"stiffness": 1e9, "density": 1e-3},
                      "damping": {"internal": 0.0, "transverse": 0.0, "drag": 0.0},
                      "run": {"t_end": 1.0, "output_interval": 1.0, "max_num_steps": 300}})
    with pytest.raises(SolverFailure) as info:
        simulate(case, None, progress=False)
    assert "the step size collapsed" in str(info.value) and "axial wave" in str(info.value)


def test_unknown_key_with_control_characters_stays_one_line():
    """Found by ``make fuzz``: an unknown key holding a carriage return split the CLI's error line."""
    with pytest.raises(CaseError) as info:
        load_case({"ends": {"b": {"kind": "free", "\rx\tq": 1}}})
    assert len(str(info.value).splitlines()) == 1 and "ends.b.'\\rx\\tq': unknown key" in str(info.value)


def test_many_problems_make_one_bounded_line():
    """Found by ``make fuzz``: five unknown keys gave a 600-character line repeating the known keys."""
    data = {"ends": {"a": {"kind": "fixed", "position": [0, 0], **{f"q{i}": i for i in range(6)}}},
            "mesh": {"segments": 1}, "string": {"length": -1.0}, "run": {"t_end": "x"}, "ww": 1}
    with pytest.raises(CaseError) as info:
        load_case(data)
    message = str(info.value)
    assert len(message.splitlines()) == 1 and message.count("known keys here") <= 2
    assert "ends.a.q0, ends.a.q1, ends.a.q2 (and 3 more): unknown keys" in message
    assert message.endswith("; and 1 more")  # 5 clauses (3 values, the keys of ends.a, ww): 4 listed
