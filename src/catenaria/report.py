"""A relaxation report of one run: figures and a short Markdown summary.

:func:`write_report` reads a run file and writes into a directory

* ``shapes.png``: shapes coloured by time, static limit dashed;
* ``fields.png``: stretch and tension over ``(s, t)``;
* ``energy.png``: energy budget and balance error;
* ``distance.png``: distance to static (log scale), decay fit, settle time;
* ``paper.png``: the final state over the closed-form statics;
* ``animation.gif``: the run, at most 100 frames;
* ``modes.png``: the natural mode shapes about the static state (from
  ``modes=`` / ``--modes MODES.nc``, or computed for the run's case);
* ``summary.md``: case, solver statistics, settling, distance to static,
  decay rates, frequency, energy balance, peak tension, end forces, and
  the modes the run excites: measured (damped-sinusoid fit of the modal
  coordinate) against predicted frequency and decay rate.

Like every output of catenaria, existing report files are not replaced
unless ``overwrite=True``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr

from . import analysis as an
from . import figures as fg
from .physics.damping import resolve_damping
from .errors import CaseError, CatenariaError
from .output import case_of, check_writable, components, dimension_of, open_output, require_finite
from .statics.solution import StaticSolution

__all__ = ["REPORT_FILES", "write_report"]

#: the files :func:`write_report` writes, by role
REPORT_FILES = {
    "shapes": "shapes.png",
    "fields": "fields.png",
    "energy": "energy.png",
    "distance": "distance.png",
    "paper": "paper.png",
    "animation": "animation.gif",
    "modes": "modes.png",
    "summary": "summary.md",
}

#: modes computed for a report when none are given, and the share of the largest
#: modal amplitude above which a mode counts as excited (and is fitted)
REPORT_MODES = 6
EXCITED_SHARE = 0.05
#: a measured frequency is compared with the prediction only for a mode that is lightly damped (predicted
#: damping ratio at most MAX_DAMPING_RATIO: its amplitude falls by at most exp(-2 pi 0.2 / sqrt(1 - 0.2^2))
#: = 0.28 per period, so a damped-sinusoid fit can tell the frequency from the decay; at 0.36 it is 0.09,
#: at 0.6 0.009) and shows at least MIN_PERIODS periods while it rings freely: after the forcing has ended
#: and before it has decayed by VISIBLE_DECAY (a thousandth of its amplitude)
MAX_DAMPING_RATIO = 0.2
MIN_PERIODS = 1.0
VISIBLE_DECAY = 1e-3
#: and only if the output samples the period at least this many times (Nyquist: 2)
MIN_SAMPLES_PER_PERIOD = 4.0


def _num(value: float, fmt: str = ".4g") -> str:
    value = float(value)
    return "n/a" if not math.isfinite(value) else format(value, fmt)


def _pm(value: xr.DataArray, err: xr.DataArray) -> str:
    v, e = float(value), float(err)
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.5g} ± {e:.2g} {value.attrs.get('units', '')}".rstrip()


def _closed_form_distance(ds: xr.Dataset) -> tuple[xr.Dataset | None, str]:
    """Distance to the closed form (what ``catenaria compare`` prints), or the reason there is none."""
    try:
        sol = an.static_limit(ds, "closed_form")
        if sol.method == "discrete":  # no closed form (a surface, a central field): compare prints the line above
            return None, "no closed form for this case; `catenaria compare` uses the discrete static limit above"
        return an.distance_to_static(ds, sol), ""
    except (CatenariaError, ValueError, ArithmeticError, NotImplementedError) as err:
        return None, str(err)


def _ringing(ds: xr.Dataset, modes: xr.Dataset, k: int, quiet: float) -> str:
    """Why mode ``k`` cannot be measured in the run ("" if it can): overdamped, too few periods, too coarse."""
    m = modes.sel(mode=k)
    ratio, f, decay = float(m.damping_ratio), float(m.damped_frequency), float(m.decay_rate)
    if not ratio < 1.0 or not f > 0:
        return (f"mode {k}: overdamped (predicted damping ratio {ratio:.3g} >= 1): its coordinate decays "
                "without oscillating, there is no frequency to measure")
    if ratio > MAX_DAMPING_RATIO:
        per_period = math.exp(-2 * math.pi * ratio / math.sqrt(1 - ratio * ratio))
        return (f"mode {k}: too strongly damped to measure its frequency (predicted damping ratio {ratio:.3g} > "
                f"{MAX_DAMPING_RATIO:g}: its amplitude falls to {per_period:.2g} of itself in one period)")
    t = ds["time"].values
    if not math.isfinite(quiet):
        return f"mode {k}: the forcing is periodic (a sine), so the modal coordinates are driven, not ringing freely"
    free = float(t[-1]) - max(float(t[0]), quiet)
    visible = math.log(1.0 / VISIBLE_DECAY) / decay if decay > 0 else math.inf
    periods = f * min(free, visible)
    if periods < MIN_PERIODS:
        limit = (f"it decays a thousandfold within {visible:.3g} s" if visible < free
                 else f"the run rings freely for {max(free, 0):.3g} s after the forcing ends")
        return (f"mode {k}: only {periods:.2g} periods observable at the predicted {f:.4g} Hz ({limit}; a "
                f"comparison needs {MIN_PERIODS:g})")
    interval = float(np.median(np.diff(t))) if t.size > 1 else math.inf
    if f * interval > 1.0 / MIN_SAMPLES_PER_PERIOD:
        return (f"mode {k}: the output interval {interval:.3g} s samples its period {1 / f:.3g} s fewer than "
                f"{MIN_SAMPLES_PER_PERIOD:g} times")
    return ""


def _modal_comparison(ds: xr.Dataset, modes: xr.Dataset) -> tuple[xr.Dataset | None, str]:
    """Measured against predicted frequency and decay of the excited modes that ring, or why there is none.

    A mode is compared only if it rings long enough to be measured
    (:func:`_ringing`: predicted damping ratio at most
    :data:`MAX_DAMPING_RATIO`, at least :data:`MIN_PERIODS` period after the
    forcing ends and before it has decayed, sampled finely enough); the fit
    then starts where the forcing ends. Otherwise the summary says why not, instead of presenting a fit of
    a non-oscillating coordinate as a measured frequency.
    """
    from .integrate import _forcing_quiet_after

    try:
        q = np.abs(an.modal_amplitudes(ds, modes)).max("time")
    except CatenariaError as err:
        return None, str(err)
    excited = [int(k) for k in q["mode"].values if float(q.sel(mode=k)) >= EXCITED_SHARE * float(q.max())]
    quiet = _forcing_quiet_after(case_of(ds))
    fits, notes = [], []
    for k in excited:
        why = _ringing(ds, modes, k, quiet)
        if why:
            notes.append(why)
            continue
        start = quiet if quiet > float(ds["time"].values[0]) else None
        try:
            fits.append(an.modal_fit(ds, modes, k, start=start))
        except ValueError as err:
            notes.append(f"mode {k}: {err}")
    if not fits:
        return None, "; ".join(notes) or "no mode is excited"
    return xr.concat(fits, dim="mode"), "; ".join(notes)


def _modal_lines(modal: xr.Dataset | None, note: str) -> list[str]:
    lines = ["", "## Modes", ""]
    if modal is None:
        return lines + [f"No modal comparison: {note}."]
    lines += [
        "| mode | predicted f (Hz) | measured f (Hz) | error | predicted decay (s-1) | measured decay (s-1) "
        "| error | fit residual |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k in modal["mode"].values:
        m = modal.sel(mode=k)
        lines.append(
            f"| {int(k)} | {_num(m.predicted_frequency, '.6g')} | {_num(m.measured_frequency, '.6g')} "
            f"| {_num(m.frequency_error, '.2e')} | {_num(m.predicted_decay_rate, '.6g')} "
            f"| {_num(m.measured_decay_rate, '.6g')} | {_num(m.decay_rate_error, '.2e')} "
            f"| {_num(m.relative_residual, '.2e')} |")
    lines += ["", "Modes whose modal coordinate reaches 5 % of the largest one are fitted (damped sinusoid); "
              "the prediction is the damped eigenvalue of the chain linearised about its static state "
              "(`catenaria modes`). A mode is compared only if it is lightly damped (predicted damping ratio "
              f"at most {MAX_DAMPING_RATIO:g}) and rings for at least {MIN_PERIODS:g} period after the forcing "
              "ends and before it has decayed a thousandfold, sampled at least 4 times a period; the fit "
              "starts where the forcing ends. A large fit residual means the coordinate is not a single decaying oscillation (nonlinear motion), "
              "and the comparison does not apply."]
    if note:
        lines += ["", f"Notes: {note}"]
    return lines


def _summary(ds: xr.Dataset, run_path: Path, metrics: xr.Dataset, files: dict[str, Path],
             variable: str | None, modal: xr.Dataset | None = None, modal_note: str = "") -> str:
    a = ds.attrs
    case = case_of(ds)
    damping = resolve_damping(case)  # the effective values (relative keys scaled to the case)
    names = components(dimension_of(ds))
    t = ds["time"].values
    n = ds.sizes.get("s", 1) - 1
    lines = [f"# Relaxation report: {a.get('title', '')}", ""]
    status = str(a.get("status", "?"))
    reason = str(a.get("status_reason", ""))
    settled = bool(int(a.get("settled", 0)))
    file_settle = float(a.get("settle_time", math.nan))
    lines += [
        "| | |", "| --- | --- |",
        f"| run file | `{run_path}` |",
        f"| model | {a.get('model', '')} ({case.string.stiffness_label}, l = {case.string.length:g}, "
        f"lam = {case.string.density:g}, g = {case.gravity.g:g}) |",
        f"| configuration | {a.get('configuration', '')}, {len(names)}-D ({', '.join(names)}) |",
        f"| segments N | {n} |",
        f"| damping | drag {damping.drag:g}, internal {damping.internal:g}, "
        f"transverse {damping.transverse:g} |",
        f"| status | {status}" + (f" ({reason})" if reason else "") + " |",
        "| settled (solver criterion) | " + (f"yes, at t = {file_settle:.6g} s" if settled else "no") + " |",
        f"| output | {t.size} times, t = {t[0]:.6g} .. {t[-1]:.6g} s |",
        "",
        "## Solver",
        "",
        "| statistic | value |",
        "| --- | --- |",
    ]
    for key in sorted(k for k in a if k.startswith("solver_")):
        v = a[key]
        lines.append(f"| {key[len('solver_'):]} | {_num(v, '.6g') if isinstance(v, (float, np.floating)) else v} |")

    tol = float(metrics.attrs["tolerance"])
    ref = metrics.attrs.get("static_method", "discrete")
    closed, why = _closed_form_distance(ds)
    if closed is not None:
        closed_text = (f"max {float(closed['max_distance'][-1]):.3e} m, RMS {float(closed['rms_distance'][-1]):.3e} m"
                       " (what `catenaria compare` prints; it differs from the line above by the discretisation error)")
    else:
        closed_text = f"n/a ({why})"
    freq_node = metrics["frequency"].attrs.get("node_s", math.nan)
    variable = metrics["frequency"].attrs.get("variable", variable or "z")
    settle = float(metrics["settle_time"])
    settle_text = f"{settle:.5g} s" if math.isfinite(settle) else "not within the run"
    pk = metrics["peak_tension"]
    lines += [
        "",
        "## Relaxation",
        "",
        "| quantity | value |",
        "| --- | --- |",
        f"| distance to the {ref} static limit, final | max {_num(metrics['final_max_distance'], '.3e')} m, "
        f"RMS {_num(metrics['final_rms_distance'], '.3e')} m |",
        f"| distance to the closed form, final | {closed_text} |",
        f"| settle time (max distance < {tol:.3g} m for good) | {settle_text} |",
        f"| decay rate of the distance to static | {_pm(metrics['distance_decay_rate'], metrics['distance_decay_rate_uncertainty'])} |",
        f"| decay rate of the kinetic energy | {_pm(metrics['kinetic_decay_rate'], metrics['kinetic_decay_rate_uncertainty'])} |",
        f"| dominant frequency ({variable} at s = {_num(freq_node)} m) | "
        f"{_pm(metrics['frequency'], metrics['frequency_uncertainty'])} |",
        f"| energy balance error, max / energy scale | {_num(metrics['max_relative_balance_error'], '.2e')} |",
        f"| peak tension | {_num(pk, '.5g')} N at s = {_num(pk.attrs['peak_s'])} m, "
        f"t = {_num(pk.attrs['peak_time'])} s |",
    ]
    forces = an.end_forces(ds).isel(time=-1)
    for end in ("a", "b"):
        vec = ", ".join(f"{float(forces[f'force_{end}_{c}']):.5g}" for c in names)
        lines.append(f"| force on the string at end {end}, final | ({vec}) N, "
                     f"magnitude {float(forces[f'force_{end}_magnitude']):.5g} N |")
    if "touchdown_s" in ds and ds.sizes.get("time", 0) and math.isfinite(float(ds.touchdown_s.isel(time=-1))):
        lines.append(f"| touchdown point, final | s = {float(ds.touchdown_s.isel(time=-1)):.5g} m, "
                     f"length on the seabed {float(ds.grounded_length.isel(time=-1)):.5g} m |")
    notes = str(metrics.attrs.get("notes", ""))
    if notes:
        lines += ["", f"Notes: {notes}"]
    lines += _modal_lines(modal, modal_note)
    lines += [
        "",
        "Decay rates are log-linear least-squares fits on the envelope (peaks) of the decaying part; "
        "the kinetic energy decays at twice the amplitude rate. Uncertainties are one standard error "
        "of the fit.",
        "",
        "## Figures",
        "",
    ]
    for role in ("shapes", "fields", "energy", "distance", "paper", "animation", "modes"):
        if role in files:
            lines.append(f"![{role}]({files[role].name})")
            lines.append("")
    return "\n".join(lines)


def _check_modes_belong(ds: xr.Dataset, modes: xr.Dataset, where: str) -> None:
    """Refuse modes of another case: another dimension, mesh, model or physics than the run's."""
    from .modal import check_modes

    run_dim, modes_dim = dimension_of(ds), check_modes(modes, where)
    if run_dim != modes_dim:
        raise CaseError(f"{where}: {modes_dim}-D modes for a {run_dim}-D run; compute the modes of the run's own case "
                        "(catenaria modes CASE.toml -o MODES.nc)")
    if modes.sizes["s"] != ds.sizes["s"]:
        raise CaseError(f"{where}: modes on {modes.sizes['s'] - 1} segments for a run on {ds.sizes['s'] - 1}; "
                        "compute the modes of the run's own case")
    if "case" not in modes.attrs:
        return  # modes built in memory without their case: the mesh and dimension are all there is to check
    try:
        mine, theirs = case_of(ds), case_of(modes)
    except CatenariaError as err:
        raise CaseError(f"{where}: its case cannot be read ({err})") from None
    differ = [name for name in ("string", "gravity", "ends", "mesh", "damping")
              if getattr(mine, name) != getattr(theirs, name)]
    if differ:
        raise CaseError(f"{where}: the modes belong to another case ({', '.join(f'[{d}]' for d in differ)} "
                        "differ from the run's); compute the modes of the run's own case")


def write_report(run_path: str | Path, out_dir: str | Path, *, tolerance: float | None = None,
                 static: str | StaticSolution = "discrete", variable: str | None = None,
                 s: float | Sequence[float] | None = None, animation: bool = True,
                 overwrite: bool = False, modes: str | Path | xr.Dataset | None = None) -> Path:
    """Write the figures and the Markdown summary of a run.

    Parameters
    ----------
    run_path : path-like
        A run file.
    out_dir : path-like
        Directory for the report (created if missing).
    tolerance : float, optional
        Settle tolerance on the largest node distance to static (m);
        default ``1e-6 l``.
    static : {"discrete", "closed_form"} or StaticSolution
        Reference of the distance to static (see
        :func:`catenaria.analysis.static_limit`).
    variable, s
        Node variable and node(s) of the frequency fit (default: the
        position component and node that move most).
    animation : bool
        Write ``animation.gif`` (the slowest part of the report).
    overwrite : bool
        Replace existing report files; otherwise an existing one is an error,
        raised before anything is written.
    modes : path-like or xarray.Dataset, optional
        The run's natural modes (a MODES.nc file or :func:`catenaria.modes`);
        by default they are computed for the run's case.

    Returns
    -------
    Path
        The summary (``summary.md``).

    Raises
    ------
    CaseError
        Not a run file, no output time, or a report file exists.

    Examples
    --------
    >>> cat.simulate(case, "sag.nc", overwrite=True, progress=False).status
    'settled'
    >>> summary = cat.write_report("sag.nc", "sag_report", animation=False)
    >>> summary.name, sorted(p.name for p in summary.parent.glob("*.png"))[:2]
    ('summary.md', ['distance.png', 'energy.png'])
    """
    from .paths import check_directory, input_file, make_directory

    run_path = Path(run_path)
    out_dir = check_directory(out_dir, "report directory")
    from .sweeps import is_sweep_file, write_sweep_report

    if is_sweep_file(input_file(run_path, "run file")):  # a sweep's sweep.nc: its summary and metric figures
        return write_sweep_report(run_path, out_dir, overwrite=overwrite)

    # the input first: a damaged or foreign file creates no report directory
    with open_output(run_path, "run", what="run file") as ds:
        ds = ds.load()
    an.require_run(ds, "report")
    require_finite(ds, run_path, "run file")  # every figure reads every record
    # the modes before any file or directory: a MODES file that is damaged or belongs to another case leaves nothing
    modal_note, mds = "", None
    try:
        if modes is None:
            from .modal import modes as compute_modes

            mds = compute_modes(case_of(ds), count=min(REPORT_MODES, ds.sizes["s"] - 2))
        elif isinstance(modes, xr.Dataset):
            from .modal import check_modes

            check_modes(modes, "modes")
            mds = modes
        else:
            from .modal import open_modes

            with open_modes(modes) as f:
                mds = f.load()
    except CatenariaError as err:
        if modes is not None:
            raise
        modal_note = f"the modes could not be computed ({err})"
    if modes is not None:
        _check_modes_belong(ds, mds, "the modes given" if isinstance(modes, xr.Dataset) else f"--modes {str(modes)!r}")
    make_directory(out_dir, "report directory")
    roles = [r for r in REPORT_FILES if animation or r != "animation"]
    paths = {r: check_writable(out_dir / REPORT_FILES[r], overwrite) for r in roles}
    try:  # solved once here, not once per figure
        static = an.static_limit(ds, static)
    except CatenariaError:
        pass  # every figure and the summary then say there is no static limit
    metrics = an.relaxation_metrics(ds, tolerance=tolerance, static=static, variable=variable, s=s)
    tol = float(metrics.attrs["tolerance"])
    builders = {
        "shapes": lambda: fg.shape_snapshots(ds, static),
        "fields": lambda: fg.field_maps(ds, static),
        "energy": lambda: fg.energy_figure(ds),
        "distance": lambda: fg.distance_figure(ds, static, tol),
        "paper": lambda: fg.paper_panels([ds]),
    }
    written: dict[str, Path] = {}
    for role, build in builders.items():
        written[role] = fg.save(build(), paths[role])
    if animation:
        written["animation"] = fg.animate(ds, paths["animation"], static)
    modal = None
    if mds is not None:
        modal, modal_note = _modal_comparison(ds, mds)
    written["modes"] = fg.save(fg.mode_shapes(mds, note=modal_note), paths["modes"])
    summary = paths["summary"]
    summary.write_text(_summary(ds, run_path, metrics, written, variable, modal, modal_note) + "\n",
                       encoding="utf-8")
    return summary
