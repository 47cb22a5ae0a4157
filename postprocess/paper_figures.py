#!/usr/bin/env python3
"""Figures 3-8 of Giordano, "generalized catenaries", from catenaria's static netCDF files.

For every figure the stiffness sweep is read from the comment line
``#   string.stiffness = 0.5, 0.6, ...`` of ``cases/paper/figN.toml`` (the one
source of truth), each stiffness is solved with the closed forms
(:func:`catenaria.statics.solve_static`) and written as a static netCDF file
(:func:`catenaria.output.write_static`); the figures are then drawn **from
those files**, re-opened with xarray, never from the solver objects::

    python postprocess/paper_figures.py                  # -> out/paper_figures/
    python postprocess/paper_figures.py -o /tmp/figs --segments 400 --overwrite

Layout of OUTDIR::

    fig3/fig3_SE_0.5.nc ... fig8/fig8_SE_inf.nc     one static file per stiffness
    fig3.png ... fig8.png                           the figures

Panels (as in the paper's captions):

* figs 3, 6 (hanging): ``z(s)`` and the stretch ``|dz/ds|`` against ``s``;
* figs 4, 7 (both ends fixed): the graphical solution of the transcendental
  equation for ``mu`` (eq 39, resp. eq 86 with ``Theta(mu)`` of eq 87),
  ``x(s)`` and ``z(s)``, the shape ``(x, z)``, the stretch against ``s``;
* figs 5, 8 (end force): the shape ``(x, z)`` and the stretch against ``s``.

Finite stiffnesses are coloured lines; ``SE = inf`` (the inextensible
catenary) is the black dashed line.

The graphical solution is drawn as the ratio of the two sides of the
equation, ``sinh(...)/(mu l/2)``, against ``mu``, so that the roots are its
intersections with the horizontal black line at 1 (the paper's "intersection
between the curves and the horizontal black line"). Filled markers are the
``mu`` stored in the netCDF files (the solver's root); every other
intersection in the plotted range would be drawn as an open marker (none
occurs for the paper's parameters). In eq 86 ``1 + Theta(mu)`` can vanish;
there the right-hand side jumps between -inf and +inf, which is no root, and
the curve is broken.

Existing output files are not overwritten unless ``--overwrite`` is given
(checked before any work). Exit codes: 0 ok, 2 bad input, 3 no equilibrium.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import xarray as xr
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from scipy.optimize import brentq

from catenaria.case import Case, load_case
from catenaria.errors import CaseError, CatenariaError
from catenaria.output import case_of, check_writable, open_output, write_static
from catenaria.statics import solve_static

REPO = Path(__file__).resolve().parents[1]
CASES = REPO / "cases" / "paper"
FIGURES = (3, 4, 5, 6, 7, 8)
DEFAULT_OUT = "out/paper_figures"

#: PNG resolution and figure sizes (inches); PNG size = size * DPI pixels exactly
DPI = 100
SIZE_TWO_PANELS = (11.0, 4.5)
SIZE_FOUR_PANELS = (11.0, 8.5)
# fixed margins (constrained layout would double the drawing time)
_MARGINS_TWO = dict(left=0.065, right=0.985, bottom=0.11, top=0.8, wspace=0.18)
_MARGINS_FOUR = dict(left=0.07, right=0.985, bottom=0.06, top=0.89, wspace=0.2, hspace=0.24)

_SWEEP_LINE = re.compile(r"^#\s*string\.stiffness\s*=\s*(.+?)\s*$")


# ----------------------------------------------------------------- the sweep
def case_path(fig: int, cases: Path = CASES) -> Path:
    return cases / f"fig{fig}.toml"


def parse_sweep(path: str | Path) -> list[float]:
    """Stiffnesses of the comment line ``#   string.stiffness = a, b, ..., inf`` of a case file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise CaseError(f"cannot read case file {str(path)!r}: {err.strerror}") from None
    for line in text.splitlines():
        m = _SWEEP_LINE.match(line)
        if m:
            try:
                values = [float(v) for v in m.group(1).split(",")]
            except ValueError:
                raise CaseError(f"{str(path)!r}: cannot parse the stiffness sweep {m.group(1)!r}") from None
            if not values or any(not v > 0 for v in values):
                raise CaseError(f"{str(path)!r}: the stiffness sweep must be positive numbers or inf")
            return values
    raise CaseError(f"{str(path)!r} has no comment line '#   string.stiffness = a, b, ...' (the sweep)")


def se_text(SE: float) -> str:
    return "inf" if math.isinf(SE) else f"{SE:g}"


def nc_path(out: Path, fig: int, SE: float) -> Path:
    return out / f"fig{fig}" / f"fig{fig}_SE_{se_text(SE)}.nc"


def png_path(out: Path, fig: int) -> Path:
    return out / f"fig{fig}.png"


# ----------------------------------------------- the transcendental equations
def theta_eq87(mu: np.ndarray, l: float, w: float, SE: float) -> np.ndarray:
    """``Theta(mu) = -(w/(SE mu^2 l)) (a sqrt(1 + a^2) + asinh a)``, ``a = mu l/2`` (eq 87)."""
    mu = np.asarray(mu, dtype=float)
    if math.isinf(SE):
        return np.zeros_like(mu)
    a = 0.5 * mu * l
    return -(w / (SE * mu * mu * l)) * (a * np.sqrt(1.0 + a * a) + np.arcsinh(a))


def sinh_argument(mu: np.ndarray, l: float, w: float, SE: float, d: float, model: str) -> np.ndarray:
    """Argument of the sinh in eq 39 (elastic) or eq 86 (redistribution)."""
    mu = np.asarray(mu, dtype=float)
    k = 0.0 if math.isinf(SE) else w * l / SE
    if model == "redistribution":
        return (mu * d - k) / (2.0 * (1.0 + theta_eq87(mu, l, w, SE)))
    return 0.5 * (mu * d - k)


def rhs_over_lhs(mu: np.ndarray, l: float, w: float, SE: float, d: float, model: str) -> np.ndarray:
    """``sinh(argument)/(mu l/2)``: equal to 1 at a root of eq 39 / eq 86 (+inf on overflow)."""
    mu = np.asarray(mu, dtype=float)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return np.sinh(sinh_argument(mu, l, w, SE, d, model)) / (0.5 * mu * l)


def graphical_roots(l: float, w: float, SE: float, d: float, model: str,
                    mu_max: float, n: int = 4000) -> list[float]:
    """Every intersection of ``rhs_over_lhs`` with 1 on ``(0, mu_max]``, refined by Brent's method.

    Sign changes across a zero of ``1 + Theta(mu)`` (eq 86: the right-hand
    side jumps between -inf and +inf there) are not roots and are skipped.
    """
    mu = np.linspace(mu_max / n, mu_max, n)
    f = rhs_over_lhs(mu, l, w, SE, d, model) - 1.0
    c = 1.0 + theta_eq87(mu, l, w, SE) if model == "redistribution" else np.ones_like(mu)
    roots = []
    for i in np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1])):
        if np.sign(c[i]) != np.sign(c[i + 1]) or not (np.isfinite(f[i]) and np.isfinite(f[i + 1])):
            continue
        roots.append(brentq(lambda m: float(rhs_over_lhs(m, l, w, SE, d, model)) - 1.0,
                            mu[i], mu[i + 1], xtol=1e-14, rtol=1e-14))
    return roots


# ------------------------------------------------------------ solve and write
def solve_and_write(out: Path, fig: int, segments: int | None, overwrite: bool) -> list[Path]:
    """Solve every stiffness of a figure's sweep and write one static netCDF file each."""
    src = case_path(fig)
    overrides: dict[str, object] = {}
    if segments is not None:
        overrides["mesh.segments"] = segments
    base = load_case(src, overrides)
    paths = []
    (out / f"fig{fig}").mkdir(parents=True, exist_ok=True)
    for SE in parse_sweep(src):
        case = base.updated({"string.stiffness": SE})
        paths.append(write_static(solve_static(case), case, nc_path(out, fig, SE), overwrite=overwrite))
    return paths


class Member(NamedTuple):
    """One stiffness of a sweep, read back from its netCDF file."""

    SE: float
    ds: xr.Dataset
    case: Case

    @property
    def inextensible(self) -> bool:
        return math.isinf(self.SE)


def open_sweep(paths: Sequence[Path]) -> list[Member]:
    """Open the static files of a sweep (loaded, files closed), sorted by stiffness."""
    members = []
    for path in paths:
        with open_output(path) as ds:
            ds = ds.load()
        case = case_of(ds)
        members.append(Member(SE=case.string.stiffness, ds=ds, case=case))
    return sorted(members, key=lambda m: m.SE)


# ------------------------------------------------------------------- drawing
def _styles(members: Sequence[Member]) -> list[dict]:
    """Line style per member: a colour map over the finite stiffnesses, black dashed for inf."""
    finite = [m for m in members if not m.inextensible]
    cmap = colormaps["viridis"]
    n = max(len(finite) - 1, 1)
    out = []
    k = 0
    for m in members:
        if m.inextensible:
            out.append(dict(color="black", ls="--", lw=1.6, label="SE = ∞ (inextensible)", zorder=5))
        else:
            out.append(dict(color=cmap(0.92 * k / n), ls="-", lw=1.4, label=f"SE = {m.SE:g}"))
            k += 1
    return out


def _param_text(case: Case) -> str:
    l, w = case.string.length, case.weight_per_length
    parts = [f"l = {l:g}", f"w = λg = {w:g}"]
    b = case.ends.b
    if b.kind == "fixed":
        d = np.asarray(b.position, dtype=float) - np.asarray(case.ends.a.position, dtype=float)
        parts.append(f"d = {d[0]:g}")
    elif b.kind == "force":
        F = np.asarray(b.force_function.value(0.0), dtype=float)
        parts.append(f"(Fx, Fz) = ({F[0]:g}, {F[-1]:g})")
    return ", ".join(parts)


_MODEL_TEXT = {"elastic": "elastic string", "redistribution": "inextensible wire with mass redistribution"}
_CONFIG_TEXT = {"hanging": "hanging from one end", "both_fixed": "both ends fixed",
                "end_force": "one end fixed, force applied at the other"}


def _suptitle(fig_no: int, members: Sequence[Member]) -> str:
    ds, case = members[0].ds, members[0].case
    ses = ", ".join("∞" if m.inextensible else f"{m.SE:g}" for m in members)
    return (f"Fig. {fig_no}: {_MODEL_TEXT[ds.attrs['model']]}, {_CONFIG_TEXT[ds.attrs['configuration']]}\n"
            f"{_param_text(case)}, SE = {ses} (arbitrary units)")


def _stretch_panel(ax, members, styles, model: str, hanging: bool) -> None:
    for m, st in zip(members, styles):
        ax.plot(m.ds["s"], m.ds["stretch"], **st)
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    if model == "redistribution":
        ax.axhline(0.0, color="0.6", lw=0.8, ls=":")
        ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.set_xlabel("s (unstretched arc length)")
    ax.set_ylabel("stretch |∂z/∂s|" if hanging else "stretch |∂r/∂s|")
    kind = "elongation and compression" if model == "redistribution" else "elongation"
    ax.set_title(f"stretch ({kind})")
    ax.grid(alpha=0.3)


def _shape_panel(ax, members, styles, equal: bool) -> None:
    for m, st in zip(members, styles):
        ax.plot(m.ds["x"], m.ds["z"], **st)
    ax.plot([0.0], [0.0], "ks", ms=5)
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title("shape in the (x, z) plane")
    if equal:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def _graphical_panel(ax, members, styles, model: str) -> list[str]:
    """Ratio of the two sides of eq 39 / eq 86 against mu; roots where it crosses 1."""
    case = members[0].case
    l, w = case.string.length, case.weight_per_length
    d = float(case.ends.b.position[0] - case.ends.a.position[0])
    mus = [float(m.ds["mu"]) for m in members]
    mu_max = 1.6 * max(mus)
    grid = np.linspace(mu_max / 2000, mu_max, 2000)
    warnings = []
    for m, st, mu_sol in zip(members, styles, mus):
        r = rhs_over_lhs(grid, l, w, m.SE, d, model)
        if model == "redistribution":  # break the curve where 1 + Theta(mu) changes sign
            c = 1.0 + theta_eq87(grid, l, w, m.SE)
            r[1:][np.sign(c[1:]) != np.sign(c[:-1])] = np.nan
        ax.plot(grid, r, **{**st, "label": None})
        residual = float(rhs_over_lhs(mu_sol, l, w, m.SE, d, model)) - 1.0
        if not abs(residual) < 1e-6:
            warnings.append(f"SE = {se_text(m.SE)}: mu = {mu_sol:.10g} from the file leaves "
                            f"sinh(...)/(mu l/2) - 1 = {residual:.3g}")
        ax.plot([mu_sol], [1.0], "o", color=st["color"], ms=6, mec="black", mew=0.6, zorder=6)
        for root in graphical_roots(l, w, m.SE, d, model, mu_max):
            if abs(root - mu_sol) > 1e-6 * mu_sol:
                ax.plot([root], [1.0], "o", mfc="none", mec=st["color"], ms=9, mew=1.5, zorder=6)
                warnings.append(f"SE = {se_text(m.SE)}: another intersection at mu = {root:.6g}")
    ax.axhline(1.0, color="black", lw=1.0)
    ax.set_ylim(-1.0, 3.0)
    ax.set_xlim(0.0, mu_max)
    ax.set_xlabel("μ")
    if model == "redistribution":
        ax.set_ylabel("sinh[(μd − λgl/SE) / (2(1+Θ(μ)))] / (μl/2)")
        ax.set_title("graphical solution of eq (86), Θ(μ) from eq (87)")
    else:
        ax.set_ylabel("sinh(μd/2 − λgl/(2SE)) / (μl/2)")
        ax.set_title("graphical solution of eq (39)")
    ax.grid(alpha=0.3)
    ax.legend(handles=[Line2D([], [], color="black", lw=1.0, label="1 (roots: intersections)"),
                       Line2D([], [], ls="none", marker="o", color="0.5", mec="black",
                              label="μ of the solution (netCDF)")],
              fontsize=8, loc="upper left")
    return warnings


def _xz_of_s_panel(ax, members, styles) -> None:
    for m, st in zip(members, styles):
        ax.plot(m.ds["s"], m.ds["x"], **st)
        ax.plot(m.ds["s"], m.ds["z"], **{**st, "label": None})
    ax.text(0.03, 0.95, "x(s)", transform=ax.transAxes, va="top")
    ax.text(0.03, 0.05, "z(s)", transform=ax.transAxes, va="bottom")
    ax.set_xlabel("s (unstretched arc length)")
    ax.set_ylabel("x(s) (upper curves), z(s) (lower curves)")
    ax.set_title("parametrization x(s), z(s)")
    ax.grid(alpha=0.3)


def draw_figure(fig_no: int, members: Sequence[Member]) -> tuple[Figure, list[str]]:
    """The paper's figure ``fig_no`` from the opened static files of its sweep."""
    ds0 = members[0].ds
    model, configuration = ds0.attrs["model"], ds0.attrs["configuration"]
    styles = _styles(members)
    warnings: list[str] = []
    if configuration == "both_fixed":
        fig = Figure(figsize=SIZE_FOUR_PANELS, dpi=DPI)
        axs = fig.subplots(2, 2, gridspec_kw=_MARGINS_FOUR)
        warnings += _graphical_panel(axs[0, 0], members, styles, model)
        _xz_of_s_panel(axs[0, 1], members, styles)
        _shape_panel(axs[1, 0], members, styles, equal=True)
        _stretch_panel(axs[1, 1], members, styles, model, hanging=False)
        legend_ax, legend_loc = axs[1, 1], "upper center"
    else:
        fig = Figure(figsize=SIZE_TWO_PANELS, dpi=DPI)
        left, right = fig.subplots(1, 2, gridspec_kw=_MARGINS_TWO)
        if configuration == "hanging":
            for m, st in zip(members, styles):
                left.plot(m.ds["s"], m.ds["z"], **st)
            left.set_xlabel("s (unstretched arc length)")
            left.set_ylabel("z(s)")
            left.set_title("parametrization z = z(s)")
            left.grid(alpha=0.3)
        else:
            _shape_panel(left, members, styles, equal=False)
        _stretch_panel(right, members, styles, model, hanging=configuration == "hanging")
        # end force: the shapes fill the left panel, the stretch panel is empty at the top middle
        legend_ax, legend_loc = (left, "upper right") if configuration == "hanging" else (right, "upper center")
    legend_ax.legend(fontsize=8, loc=legend_loc)
    fig.suptitle(_suptitle(fig_no, members))
    FigureCanvasAgg(fig)
    return fig, warnings


# ---------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", default=DEFAULT_OUT, metavar="OUTDIR",
                   help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--segments", type=int, metavar="N",
                   help="mesh segments of every static file (default: the case files' mesh.segments)")
    p.add_argument("--figures", type=int, nargs="+", default=list(FIGURES), choices=FIGURES,
                   metavar="K", help="figures to make (default 3 4 5 6 7 8)")
    p.add_argument("--overwrite", action="store_true", help="replace existing netCDF and PNG files")
    return p


def run(args: argparse.Namespace) -> list[Path]:
    out = Path(args.output)
    if args.segments is not None and args.segments < 1:
        raise CaseError(f"--segments must be >= 1, got {args.segments}")
    # every output is checked before any work
    out.mkdir(parents=True, exist_ok=True)
    for fig_no in args.figures:
        for SE in parse_sweep(case_path(fig_no)):
            nc = nc_path(out, fig_no, SE)
            if nc.parent.is_dir():
                check_writable(nc, args.overwrite)
        check_writable(png_path(out, fig_no), args.overwrite)
    pngs = []
    for fig_no in args.figures:
        t0 = time.perf_counter()
        paths = solve_and_write(out, fig_no, args.segments, args.overwrite)
        members = open_sweep(paths)
        fig, warnings = draw_figure(fig_no, members)
        png = png_path(out, fig_no)
        fig.savefig(png, dpi=DPI, format="png")
        pngs.append(png)
        for w in warnings:
            print(f"fig{fig_no}: warning: {w}", file=sys.stderr)
        lows = ", ".join(f"{se_text(m.SE)}: {float(m.ds['stretch'].min()):.4g}" for m in members)
        print(f"fig{fig_no}: {len(paths)} files in {paths[0].parent}, {png} "
              f"({time.perf_counter() - t0:.2f} s); min stretch by SE: {lows}")
    return pngs


def main(argv: Sequence[str] | None = None) -> int:
    """Run the script; returns the exit code (0 ok, 2 bad input, 3 no equilibrium)."""
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    try:
        run(args)
    except CatenariaError as err:
        print(f"paper_figures: error: {err}", file=sys.stderr)
        return err.exit_code
    print(f"done in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
