"""Command-line front end: ``catenaria statics|threshold|run|compare|info``.

Exit codes
----------
0
    Success (a run that completed or settled).
2
    Bad input: invalid case, override, path, or command-line usage.
3
    No static equilibrium, solver failure, or a run stopped by an event.
130
    Interrupted (Ctrl-C); a run's output file still holds everything
    computed up to the last completed output time.

Errors raised on purpose (:class:`catenaria.errors.CatenariaError`) are
printed as ``catenaria: error: <message>``, never as a traceback.
"""

from __future__ import annotations

import argparse
import math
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

    return load_case(args.case, overrides=list(args.set or []))


# ---------------------------------------------------------------------- commands
def cmd_statics(args: argparse.Namespace) -> int:
    """``catenaria statics``: solve the static equilibrium and write it."""
    from .output import check_writable, write_static

    case = _load(args)
    out = check_writable(args.output, args.overwrite)
    from .statics import solve_static

    sol = solve_static(case)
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

    case = _load(args)
    out = check_writable(args.output, args.overwrite)
    restart = None
    if args.restart is not None:
        restart = Path(args.restart)
        if not restart.is_file():
            raise CaseError(f"--restart {str(restart)!r}: file does not exist")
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

    with open_output(args.run) as ds:
        static = None
        if args.static == "discrete":
            from .analysis import static_limit

            static = static_limit(ds, "discrete")
        r = compare_to_static(ds, static)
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
    out = Path(args.output) if args.output else run.with_name(f"{run.stem}_report")
    summary = write_report(run, out, tolerance=args.tolerance, static=args.static, variable=args.variable,
                           s=args.s, animation=not args.no_animation, overwrite=args.overwrite)
    print(f"{args.run}: report -> {summary}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """``catenaria info``: summary of an output file."""
    from .output import dimension_of, open_output

    with open_output(args.file) as ds:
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
            rows.append(("status", f"{a.get('status', '?')}" + (f" ({reason})" if reason else "")))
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
        if a.get("notes"):
            rows.append(("notes", a["notes"]))
        rows.append(("source", a.get("source", "")))
        rows.append(("history", a.get("history", "")))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return 0


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``catenaria`` command."""
    parser = argparse.ArgumentParser(
        prog="catenaria",
        description="Hanging strings in time and at rest: elastic strings and inextensible wires.",
        epilog="exit codes: 0 ok, 2 bad input, 3 no equilibrium / solver failure / event, 130 interrupted",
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
        p.add_argument("-o", "--output", required=True, metavar="OUT.nc", help="netCDF output file")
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
             "(the difference is how far the run is from having settled)",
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
    p.set_defaults(func=cmd_report)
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
        130 interrupted.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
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
    except KeyboardInterrupt:
        print("catenaria: interrupted", file=sys.stderr)
        return 130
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
