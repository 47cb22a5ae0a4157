"""Command-line front end: ``catenaria statics|threshold|run|compare|info|report|modes|sweep|schema``.

Exit codes
----------
0
    Success (a run that completed or settled).
2
    Bad input: invalid case, override, path, or command-line usage.
3
    No static equilibrium, solver failure, or a run stopped by an event.
4
    The output could not be written (disk full, file-size limit); the file
    keeps everything flushed before.
130
    Interrupted (Ctrl-C); a run's output file still holds everything
    computed up to the last completed output time.

Errors raised on purpose (:class:`catenaria.errors.CatenariaError`) are
printed as ``catenaria: error: <message>``, never as a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from pathlib import Path
from typing import Any, Sequence

from .errors import CaseError, CatenariaError, NoEquilibrium

#: Exit code of each run status reported by ``simulate``.
RUN_STATUS_EXIT = {"complete": 0, "settled": 0, "interrupted": 130, "failed": 3, "event": 3}


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _vec(values: Any) -> str:
    return "[" + ", ".join(f"{float(v):.6g}" for v in values) + "]"


def _load(args: argparse.Namespace):
    from .case import load_case
    from .paths import input_file

    return load_case(input_file(args.case, "case file"), overrides=list(args.set or []))


# ---------------------------------------------------------------------- commands
def cmd_statics(args: argparse.Namespace) -> int:
    """``catenaria statics``: solve the static equilibrium and write it."""
    from .output import check_writable, write_static

    case = _load(args)
    out = check_writable(args.output, args.overwrite)
    from .errors import NoClosedForm
    from .statics import solve_static

    try:
        sol = solve_static(case)
    except NoClosedForm:  # a central or rotating field: the discrete chain's equilibrium
        from .discretisation.static_solve import discrete_static

        sol = discrete_static(case)
    write_static(sol, case, out, overwrite=args.overwrite)
    tension = [float(t) for t in sol.tension]
    print(
        f"{case.title}: {sol.configuration} static ({sol.method}, N = {len(sol.s) - 1}), "
        f"Theta = {float(sol.theta):.6g}, max tension = {max(tension):.6g}, "
        f"force at a = {_vec(sol.force_a)}, force at b = {_vec(sol.force_b)} -> {out}"
    )
    return 0


def cmd_threshold(args: argparse.Namespace) -> int:
    """``catenaria threshold``: smallest stiffness with a smooth equilibrium."""
    case = _load(args)
    from .statics import threshold

    value = float(threshold(case))
    half_weight = case.weight_per_length * case.string.length / 2
    print(f"threshold SE = {value:.6g} (w l / 2 = {half_weight:.6g} for hanging)")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """``catenaria run``: integrate in time, streaming to netCDF."""
    from .output import check_writable
    from .paths import input_file

    case = _load(args)
    out = check_writable(args.output, args.overwrite)
    restart = None
    if args.restart is not None:
        restart = input_file(args.restart, "--restart")
    from .integrate import simulate

    result = simulate(case, out, overwrite=args.overwrite, progress=not args.quiet, restart=restart)
    status = str(getattr(result, "status", "complete"))
    message = str(getattr(result, "message", "") or "")
    path = getattr(result, "path", out)
    line = f"{status}: {message} -> {path}" if message else f"{status} -> {path}"
    print(line, file=sys.stdout if RUN_STATUS_EXIT.get(status, 0) == 0 else sys.stderr)
    return RUN_STATUS_EXIT.get(status, 0)


def cmd_compare(args: argparse.Namespace) -> int:
    """``catenaria compare``: final run state vs its static limit."""
    from .compare import compare_to_static
    from .output import open_output

    with open_output(args.run, "run", what="run file") as ds:
        r = compare_to_static(ds, args.static)
    names = ",".join(r["components"])
    print(
        f"{args.run}: t = {r['time']:.6g} (status {r['status'] or '?'}) vs static limit "
        f"({r['configuration']}, {r['method']})"
    )
    print(f"  node distance     max {r['max_distance']:.3e}   RMS {r['rms_distance']:.3e}")
    print(f"  stretch           max |difference| {r['max_stretch_difference']:.3e}")
    print(f"  tension           max |difference| {r['max_tension_difference']:.3e}")
    for end in ("a", "b"):
        print(
            f"  force at {end} ({names})  run - static = {_vec(r[f'force_{end}_difference'])}"
            f"   |.| = {r[f'force_{end}_difference_norm']:.3e}"
        )
    print(
        f"  Theta             run {r['theta_run']:.6g}   static {r['theta_static']:.6g}"
        f"   difference {r['theta_difference']:.3e}"
    )
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``catenaria report``: figures and a Markdown summary of a run."""
    from .report import write_report

    run = Path(args.run)
    out = args.output if args.output is not None else run.with_name(f"{run.stem}_report")  # "" is refused
    summary = write_report(run, out, tolerance=args.tolerance, static=args.static, variable=args.variable,
                           s=args.s, animation=not args.no_animation, overwrite=args.overwrite,
                           modes=args.modes)
    print(f"{args.run}: report -> {summary}")
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    """``catenaria modes``: natural modes about the static state, written to MODES.nc."""
    from .output import check_writable

    case = _load(args)
    out = check_writable(args.output, args.overwrite)
    from .modal import modes, write_modes

    ds = modes(case, count=args.count)
    write_modes(ds, out, overwrite=args.overwrite)
    print(f"{case.title}: {ds.sizes['mode']} modes ({case.string.model}, N = {ds.sizes['s'] - 1}) -> {out}")
    print(f"{'mode':>4}  {'polarisation':<12}  {'symmetry':<13}  {'f (Hz)':>11}  {'decay (s-1)':>11}  "
          f"{'f damped (Hz)':>13}")
    for k in range(ds.sizes["mode"]):
        m = ds.isel(mode=k)
        print(f"{int(m.mode):>4}  {str(m.polarisation.values):<12}  {str(m.symmetry.values):<13}  "
              f"{float(m.frequency):>11.6g}  {float(m.decay_rate):>11.6g}  {float(m.damped_frequency):>13.6g}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``catenaria sweep``: every point of a parameter grid as one dask task, one dataset out."""
    from .sweeps import load_sweep, run_sweep

    if args.workers is not None and args.scheduler is not None:
        raise CaseError("--workers sizes the local cluster; a --scheduler has its own workers (give one of them)")
    if args.workers is not None and args.workers < 1:
        raise CaseError(f"--workers {args.workers}: must be >= 1")
    from .paths import check_directory

    out = check_directory(args.output, "sweep output")  # before the points are built
    spec = load_sweep(args.sweep, overrides=list(args.set or []))
    print(f"{args.sweep}: {len(spec.points)} points ({spec.kind}) -> {out}")
    try:
        ds = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                       progress=not args.quiet, echo=print)
    except KeyboardInterrupt:
        done = len(list((out / "runs").glob("*.nc")))
        print(f"catenaria: sweep interrupted; {done} point file(s) kept in {out / 'runs'}, "
              "continue with --resume", file=sys.stderr)
        return 130
    failed = int(ds.attrs["n_failed"])
    print(f"{len(spec.points) - failed} of {len(spec.points)} points ok -> {out / 'sweep.nc'}, {out / 'summary.md'}")
    if failed:
        print(f"{failed} point(s) failed (see {out / 'summary.md'})", file=sys.stderr)
    return 3 if failed else 0


def cmd_schema(args: argparse.Namespace) -> int:
    """``catenaria schema``: the JSON Schema of a case file (from the pydantic models)."""
    import json

    from .case_schema import json_schema

    text = json.dumps(json_schema(), indent=2) + "\n"
    if args.output is None:
        sys.stdout.write(text)
        return 0
    from .errors import OutputError
    from .paths import check_writable

    out = check_writable(args.output, args.overwrite)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as err:
        raise OutputError(f"{str(out)!r}: the schema could not be written ({err.strerror})") from None
    print(f"case-file JSON Schema -> {out}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """``catenaria info``: summary of an output file."""
    from .output import dimension_of, open_output

    if _print_derived_info(args.file):
        return 0
    with open_output(args.file, what="file") as ds:
        a = ds.attrs
        rows: list[tuple[str, Any]] = [
            ("file", args.file),
            ("title", a.get("title", "")),
            ("kind", a.get("kind", "")),
            ("model", a.get("model", "")),
            ("configuration", a.get("configuration", "")),
            ("method", a.get("method", "")),
            ("segments N", ds.sizes.get("s", 1) - 1),
            ("components", "(x, y, z)" if dimension_of(ds) == 3 else "(x, z)"),
        ]
        if a.get("kind") == "run":
            reason = a.get("status_reason", "")
            status = str(a["status"])
            if status == "running":  # only a writer that never reached close() leaves this
                reason = ("incomplete: the writer never closed this file (the run was killed, or is still "
                          "going); it holds every output time up to its last flush; continue with "
                          f"`catenaria run CASE.toml --restart {args.file} -o NEW.nc`")
            rows.append(("status", status + (f" ({reason})" if reason else "")))
            if a.get("incomplete_records"):
                rows.append(("incomplete", f"{int(a['incomplete_records'])} unfinished output time(s) at the "
                                           "end were left out"))
            settled = int(a.get("settled", 0))
            settle_time = float(a.get("settle_time", math.nan))
            rows.append(("settled", f"yes, at t = {settle_time:.6g}" if settled else "no"))
            events = str(a.get("events", "")).strip()
            rows.append(("events", events.replace("\n", "; ") if events else "none"))
            n = ds.sizes.get("time", 0)
            if n:
                t = ds["time"].values
                rows.append(("time", f"{n} output times, t = {float(t[0]):.6g} .. {float(t[-1]):.6g}"))
            else:
                rows.append(("time", "no output time"))
            for key in sorted(k for k in a if k.startswith("solver_")):
                rows.append((key, _fmt(a[key])))
        else:
            rows.append(("Theta", _fmt(float(ds["theta"]))))
            rows.append(("mu", _fmt(float(ds["mu"]))))
            for end in ("a", "b"):
                comps = [c for c in ("x", "y", "z") if f"force_{end}_{c}" in ds]
                rows.append((f"force at {end}", _vec(float(ds[f"force_{end}_{c}"]) for c in comps)))
        if "touchdown_s" in ds:  # a seabed (format version 2): the last output time of a run
            last = {k: float(ds[k].isel(time=-1) if "time" in ds[k].dims else ds[k])
                    for k in ("touchdown_s", "grounded_length")} if ds.sizes.get("time", 1) else {}
            if last and math.isfinite(last["touchdown_s"]):
                rows.append(("touchdown", f"s = {_fmt(last['touchdown_s'])} m, length on the seabed "
                                          f"{_fmt(last['grounded_length'])} m"))
        if "surface_defect" in ds and ds.sizes.get("time", 0):  # surfaces (format version 3): the last output
            defect = float(ds["surface_defect"].isel(time=-1))
            if math.isfinite(defect):
                reaction = ds["normal_reaction"].isel(time=-1).values
                rows.append(("surfaces", f"{int((reaction != 0).sum())} nodes with a reaction, largest normal reaction "
                                         f"{_fmt(float(abs(reaction).max()))} N per node, largest |g| "
                                         f"{_fmt(defect)} m"))
        if a.get("notes"):
            rows.append(("notes", a["notes"]))
        rows.append(("source", a.get("source", "")))
        rows.append(("history", a.get("history", "")))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return 0


def _print_derived_info(path: str) -> bool:
    """``catenaria info`` of a modes file or a sweep file (True), or nothing to do here (False)."""
    import xarray as xr

    from .paths import input_file

    try:
        with xr.open_dataset(input_file(path, "file"), engine="netcdf4", decode_times=False) as ds:
            kind = ds.attrs.get("kind")
            if kind == "modes":
                from .modal import open_modes

                ds = open_modes(path)
                rows = [("file", path), ("title", ds.attrs.get("title", "")), ("kind", "modes"),
                        ("model", ds.attrs.get("model", "")), ("segments N", ds.sizes["s"] - 1),
                        ("modes", ds.sizes["mode"])]
                rows += [(f"mode {int(m.mode)}", f"{float(m.frequency):.6g} Hz, decay {float(m.decay_rate):.6g} s-1, "
                          f"{m.polarisation.values}, {m.symmetry.values}") for m in (ds.isel(mode=k) for k in range(ds.sizes["mode"]))]
            elif kind == "sweep":
                from .sweeps.assemble import check_sweep

                check_sweep(ds, f"sweep file {path!r}")
                rows = [("file", path), ("title", ds.attrs.get("title", "")), ("kind", "sweep"),
                        ("method", ds.attrs.get("method", "")), ("points", ds.sizes.get("point", ds["status"].size)),
                        ("failed", int(ds.attrs.get("n_failed", 0))),
                        ("swept", ", ".join(d for d in ds["status"].dims))]
            else:
                return False
    except CaseError:  # a modes or sweep file that is damaged: say so (CaseError is a ValueError too)
        raise
    except Exception:  # noqa: BLE001 - not netCDF, or damaged (netCDF4 raises OSError, RuntimeError,
        return False  # AttributeError, ...): open_output says what is wrong
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return True


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``catenaria`` command."""
    parser = argparse.ArgumentParser(
        prog="catenaria",
        description="Hanging strings in time and at rest: elastic strings and inextensible wires.",
        epilog="exit codes: 0 ok, 2 bad input, 3 no equilibrium / solver failure / event, "
               "4 output not written (disk full), 130 interrupted",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"catenaria {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def add_case(p: argparse.ArgumentParser) -> None:
        p.add_argument("case", metavar="CASE.toml", help="case file (TOML)")
        p.add_argument(
            "--set", action="append", default=[], metavar="KEY=VALUE",
            help="override a case value, e.g. --set mesh.segments=100 --set string.model=redistribution "
                 "(value is a TOML literal; repeatable; recorded in the output)",
        )

    def add_output(p: argparse.ArgumentParser) -> None:
        p.add_argument("-o", "--output", required=True, metavar="OUT.nc",
                       help="netCDF output file (a file name: a directory such as out/ is refused)")
        p.add_argument("--overwrite", action="store_true", help="replace OUT.nc if it exists")

    p = sub.add_parser("statics", help="solve the static equilibrium and write it to netCDF",
                       description="Solve the static equilibrium of a case and write it to netCDF.")
    add_case(p)
    add_output(p)
    p.set_defaults(func=cmd_statics)

    p = sub.add_parser("threshold", help="smallest stiffness SE with a smooth equilibrium",
                       description="Print the smallest stiffness SE for which the redistribution "
                                   "model has a smooth static equilibrium, for the case's geometry.")
    add_case(p)
    p.set_defaults(func=cmd_threshold)

    p = sub.add_parser("run", help="simulate in time (SUNDIALS IDA), streaming to netCDF",
                       description="Simulate a case in time and stream the output to netCDF. "
                                   "Ctrl-C stops the run and keeps everything computed so far.")
    add_case(p)
    add_output(p)
    p.add_argument("--restart", metavar="OLD.nc", help="continue from the last state of a previous run file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="final state of a run vs its static limit",
                       description="Compare the last output time of a run with the static equilibrium "
                                   "of the run's own case (same mesh).")
    p.add_argument("run", metavar="RUN.nc", help="run output file")
    p.add_argument(
        "--static", choices=["closed_form", "discrete"], default="closed_form",
        help="the static limit: the closed form sampled at the nodes (default; the difference of a "
             "settled run is the O(h^2) discretisation error) or the discrete chain's own equilibrium "
             "(the difference is how far the run is from having settled). compare defaults to the closed "
             "form because it checks a run against the paper's solution; `catenaria report` defaults to "
             "discrete because it measures the relaxation, which only the discrete equilibrium shows to "
             "solver tolerance. Closed forms cover gravity and uniform fields (a tilted gravity); in a "
             "central or rotating field ([[fields]]) there is none and closed_form means the discrete "
             "Newton solve of the same chain",
    )
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("info", help="summary of a netCDF output",
                       description="Summarise a catenaria netCDF output (static or run).")
    p.add_argument("file", metavar="OUT.nc", help="netCDF output file")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("report", help="figures and a Markdown summary of a run",
                       description="Write the relaxation report of a run file: shapes, (s, t) maps, energies, "
                                   "distance to static, closed-form panels, an animation and summary.md.")
    p.add_argument("run", metavar="RUN.nc", help="run output file")
    p.add_argument("-o", "--output", metavar="DIR", help="report directory (default: RUN_report next to RUN.nc)")
    p.add_argument("--overwrite", action="store_true", help="replace existing report files")
    p.add_argument("--tolerance", type=float, metavar="TOL",
                   help="settle tolerance on the largest node distance to static, m (default 1e-6 l)")
    p.add_argument("--static", choices=("discrete", "closed_form"), default="discrete",
                   help="static reference: the discrete chain's equilibrium (default) or the closed form")
    p.add_argument("--variable", metavar="NAME",
                   help="node variable of the frequency fit, e.g. z (default: the component that moves most)")
    p.add_argument("--s", type=float, nargs="+", metavar="S",
                   help="arc length(s) of the node(s) of the frequency fit (default: the node that moves most)")
    p.add_argument("--no-animation", action="store_true", help="skip animation.gif")
    p.add_argument("--modes", metavar="MODES.nc",
                   help="natural modes (catenaria modes) to compare the run with (default: computed for the run's case)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("modes", help="natural frequencies, decay rates and mode shapes about the static state",
                       description="Linearise the case's discrete chain about its static equilibrium (same mesh) "
                                   "and write its lowest modes to netCDF: frequencies, decay rates with the "
                                   "case's damping, polarisation, symmetry, mass-normalised shapes.")
    add_case(p)
    add_output(p)
    p.add_argument("--count", type=int, default=6, metavar="K", help="number of modes, lowest first (default 6)")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("sweep", help="run a parameter grid on dask.distributed, one dataset out",
                       description="Run every point of a sweep file (a [grid] of dotted case keys or [[points]] "
                                   "override sets) as one dask.distributed task; write DIR/runs/<id>.nc per "
                                   "point, DIR/sweep.nc, DIR/summary.md and figures. Exit 3 if a point failed.")
    p.add_argument("sweep", metavar="SWEEP.toml", help="sweep file (TOML: base, kind, [grid] or [[points]])")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="sweep directory")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of the local cluster (default: CPUs)")
    p.add_argument("--resume", action="store_true", help="continue a sweep in DIR: complete points are not rerun")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value of the base case for every point (TOML literal; repeatable)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("schema", help="print the JSON Schema of a case file",
                       description="Print the JSON Schema of a case file, generated from the case models: "
                                   "for validators and editors (a `#:schema case.schema.json` line at the top "
                                   "of a TOML file gives completion and hover help in taplo / Even Better TOML).")
    p.add_argument("-o", "--output", metavar="FILE.json", help="write the schema to a file instead of stdout")
    p.add_argument("--overwrite", action="store_true", help="replace FILE.json if it exists")
    p.set_defaults(func=cmd_schema)
    return parser


def _error(message: str) -> None:
    print(f"catenaria: error: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 ok, 2 bad input, 3 no equilibrium / solver failure / event,
        4 output not written, 130 interrupted.
    """
    try:
        return _main(list(sys.argv[1:] if argv is None else argv))
    except KeyboardInterrupt:  # at any moment, also while the heavy modules are imported
        print("catenaria: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `catenaria info RUN.nc | head`: the reader left, nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _main(argv: list[str]) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)

    from .output import set_command_line

    set_command_line(shlex.join(["catenaria", *argv]))
    try:
        return int(args.func(args))
    except NoEquilibrium as exc:
        message = str(exc)
        if exc.threshold is not None and "threshold" not in message.lower():
            message += f" (threshold: a smooth equilibrium needs SE >= {exc.threshold:.6g})"
        _error(message)
        return exc.exit_code
    except CatenariaError as exc:
        _error(str(exc))
        return exc.exit_code
    finally:
        set_command_line(None)


if __name__ == "__main__":
    raise SystemExit(main())
