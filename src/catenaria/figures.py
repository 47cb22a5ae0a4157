"""Figures of run files: shapes, fields, energies, distance to static, paper panels, animation.

Every function builds a :class:`matplotlib.figure.Figure` directly (no
``pyplot``: no global figure registry, no GUI backend, safe in threads
and on machines without a display) rendered by the Agg canvas, and
:func:`save` writes it as PNG at :data:`DPI`, so a figure of size
``SIZES[name]`` inches is exactly ``SIZES[name] * DPI`` pixels (no
``bbox_inches="tight"``, which would make the size depend on the labels).

Axis labels carry the ``units`` attribute of the plotted variables. 3-D
runs are drawn in their ``(x, z)`` projection.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import analysis as an
from .errors import CatenariaError
from .output import case_of
from .statics.solution import StaticSolution

__all__ = ["DPI", "SIZES", "save", "shape_snapshots", "field_maps", "energy_figure",
           "distance_figure", "paper_panels", "animate"]

#: resolution of the PNG files (pixels per inch)
DPI = 100
#: figure sizes in inches, by figure name (PNG size = SIZES * DPI pixels)
SIZES: dict[str, tuple[float, float]] = {
    "shapes": (7.0, 4.5),
    "fields": (11.0, 4.5),
    "energy": (11.0, 4.5),
    "distance": (7.0, 4.5),
    "paper": (13.0, 4.5),
    "animation": (6.0, 4.0),
}
#: resolution of the GIF frames: small files, still readable
ANIMATION_DPI = 80

_STATIC_ERRORS = (CatenariaError, ValueError, ArithmeticError, NotImplementedError)


def _figure(name: str, **kw) -> Figure:
    fig = Figure(figsize=SIZES[name], dpi=DPI, layout="constrained", **kw)
    FigureCanvasAgg(fig)
    return fig


def _label(da: xr.DataArray, text: str) -> str:
    units = da.attrs.get("units", "")
    return f"{text} [{units}]" if units else text


def _title(ds: xr.Dataset) -> str:
    n = ds.sizes.get("s", 1) - 1
    return f"{ds.attrs.get('title', '')} ({ds.attrs.get('model', '')}, N = {n})"


def _try_static(ds: xr.Dataset, static: str | StaticSolution | None) -> tuple[StaticSolution | None, str]:
    """The static reference, or None and the reason (a figure is still drawn without it)."""
    if static is None:
        return None, "no static reference requested"
    try:
        return an.static_limit(ds, static), ""
    except _STATIC_ERRORS as err:
        return None, str(err)


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG at :data:`DPI` and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _active_times(ds: xr.Dataset, static: StaticSolution | None, n: int) -> np.ndarray:
    """Indices of ``n`` snapshot times spread over the visibly moving part of the run.

    A relaxation is exponential: evenly spaced times over the whole run would
    draw most snapshots on top of the static shape. The moving part ends
    where the distance to static falls below 1 % of its largest value.
    """
    t = ds["time"].values
    t_stop = t[-1]
    if static is not None and t.size > 1:
        d = an.distance_to_static(ds, static)["max_distance"].values
        big = np.nonzero(d >= 0.01 * np.nanmax(d))[0]
        if big.size:
            t_stop = t[min(big[-1] + 1, t.size - 1)]
    targets = np.linspace(t[0], t_stop, n)
    idx = np.unique(np.searchsorted(t, targets).clip(0, t.size - 1))
    return idx


def shape_snapshots(ds: xr.Dataset, static: str | StaticSolution | None = "discrete", n: int = 9) -> Figure:
    """Node positions at ``n`` times coloured by time, with the static limit dashed.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.
    static : {"discrete", "closed_form"}, StaticSolution or None
        Reference drawn dashed (see :func:`catenaria.analysis.static_limit`).
    n : int
        Number of snapshots, spread over the part of the run that visibly moves.
    """
    sol, why = _try_static(ds, static)
    fig = _figure("shapes")
    ax = fig.add_subplot()
    idx = _active_times(ds, sol, n)
    t = ds["time"].values
    norm = colors.Normalize(float(t[idx[0]]), float(t[idx[-1]]) if idx.size > 1 else float(t[idx[0]]) + 1)
    cmap = cm.viridis
    for i in idx:
        ax.plot(ds["x"].values[i], ds["z"].values[i], color=cmap(norm(t[i])), lw=1.4)
    if sol is not None:
        ax.plot(sol.position[:, 0], sol.position[:, -1], "k--", lw=1.6, label=f"static limit ({sol.method})")
        ax.legend(loc="best", fontsize="small")
    else:
        ax.text(0.02, 0.02, f"no static limit: {why}"[:90], transform=ax.transAxes, fontsize="small")
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label=_label(ds["time"], "time"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_label(ds["x"], "x"))
    ax.set_ylabel(_label(ds["z"], "z"))
    proj = " (x, z) projection" if "y" in ds.variables else ""
    ax.set_title(f"{_title(ds)}: shapes{proj}", fontsize="medium")
    ax.grid(alpha=0.3)
    return fig


def field_maps(ds: xr.Dataset) -> Figure:
    """Stretch and tension over ``(s, t)`` as heat maps."""
    fig = _figure("fields")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, key, text, cmap in ((axes[0], "stretch", "stretch", "viridis"),
                                (axes[1], "tension", "tension", "magma")):
        da = ds[key]
        mesh = ax.pcolormesh(ds["s"].values, ds["time"].values, da.values, shading="nearest", cmap=cmap,
                             rasterized=True)
        fig.colorbar(mesh, ax=ax, label=_label(da, text))
        ax.set_xlabel(_label(ds["s"], "s"))
        ax.set_title(f"{text} {da.attrs.get('long_name', '')}"[:60], fontsize="medium")
    axes[0].set_ylabel(_label(ds["time"], "time"))
    fig.suptitle(_title(ds), fontsize="medium")
    return fig


def energy_figure(ds: xr.Dataset) -> Figure:
    """Energy budget over time (linear) and kinetic energy and balance error (log)."""
    eb = an.energy_budget(ds)
    t = ds["time"].values
    fig = _figure("energy")
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(t, eb["kinetic"], label="kinetic K")
    ax1.plot(t, eb["elastic"], label="elastic E")
    ax1.plot(t, eb["gravitational"] - eb["gravitational"][0], label="gravitational G - G(0)")
    ax1.plot(t, eb["dissipated"], label="dissipated D")
    ax1.plot(t, eb["work"], label="work W")
    ax1.plot(t, eb["total"] - eb["total"][0], "k--", label="K+E+G+D-W - total(0)")
    ax1.set_xlabel(_label(ds["time"], "time"))
    ax1.set_ylabel(_label(eb["kinetic"], "energy"))
    ax1.set_title("energy budget", fontsize="medium")
    ax1.legend(fontsize="small")
    ax1.grid(alpha=0.3)

    def positive(v: np.ndarray) -> np.ndarray:
        v = np.abs(np.asarray(v, float))
        return np.where(v > 0, v, np.nan)  # log axes: zeros are left out, not drawn at -inf

    ax2.semilogy(t, positive(eb["kinetic"]), label="kinetic K")
    ax2.semilogy(t, positive(eb["balance_error"]), "k", lw=0.8, label="|balance error|")
    try:
        fit = an.decay_rate(eb["kinetic"])
        tf = np.array([fit.attrs["t_start"], fit.attrs["t_end"]])
        ax2.semilogy(tf, float(fit["amplitude"]) * np.exp(-float(fit["rate"]) * tf), "r--",
                     label=f"fit: rate {float(fit['rate']):.4g} ± {float(fit['rate_uncertainty']):.2g} "
                           f"{fit['rate'].attrs['units']}")
    except ValueError:
        pass
    ax2.set_xlabel(_label(ds["time"], "time"))
    ax2.set_ylabel(_label(eb["kinetic"], "energy"))
    ax2.set_title(f"log scale; max |balance error| / scale = {eb.attrs['max_relative_balance_error']:.2g}",
                  fontsize="medium")
    ax2.legend(fontsize="small")
    ax2.grid(alpha=0.3, which="both")
    fig.suptitle(_title(ds), fontsize="medium")
    return fig


def distance_figure(ds: xr.Dataset, static: str | StaticSolution = "discrete",
                    tolerance: float | None = None) -> Figure:
    """Distance to the static limit over time (log scale), with the decay fit and the settle time.

    The closed-form distance (what ``catenaria compare`` reports) is drawn
    too when the reference is the discrete one: it levels off at the
    discretisation error.
    """
    fig = _figure("distance")
    ax = fig.add_subplot()
    t = ds["time"].values
    sol, why = _try_static(ds, static)
    if sol is None:
        ax.text(0.5, 0.5, f"no static limit:\n{why}"[:200], ha="center", va="center", transform=ax.transAxes,
                wrap=True)
        ax.set_axis_off()
        return fig
    dist = an.distance_to_static(ds, sol)
    ax.semilogy(t, dist["max_distance"].where(dist["max_distance"] > 0), label="max node distance")
    ax.semilogy(t, dist["rms_distance"].where(dist["rms_distance"] > 0), label="RMS node distance")
    try:
        fit = an.decay_rate(dist["max_distance"])
        tf = np.array([fit.attrs["t_start"], fit.attrs["t_end"]])
        ax.semilogy(tf, float(fit["amplitude"]) * np.exp(-float(fit["rate"]) * tf), "r--",
                    label=f"fit: rate {float(fit['rate']):.4g} ± {float(fit['rate_uncertainty']):.2g} "
                          f"{fit['rate'].attrs['units']}")
    except ValueError:
        pass
    if sol.method == "discrete":
        closed, _ = _try_static(ds, "closed_form")
        if closed is not None:
            dc = an.distance_to_static(ds, closed)["max_distance"]
            ax.semilogy(t, dc.where(dc > 0), color="0.6", lw=1, label="max distance to the closed form")
    tol = an.DEFAULT_SETTLE_RTOL * case_of(ds).string.length if tolerance is None else tolerance
    ts = float(an.settle_time(dist["max_distance"], tol))
    ax.axhline(tol, color="k", ls=":", lw=1)
    if math.isfinite(ts):
        ax.axvline(ts, color="k", ls=":", lw=1, label=f"settle time {ts:.4g} (tol {tol:.2g} m)")
    ax.set_xlabel(_label(ds["time"], "time"))
    ax.set_ylabel(_label(dist["max_distance"], "distance to static"))
    ax.set_title(f"{_title(ds)}: distance to the {sol.method} static limit", fontsize="medium")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, which="both")
    return fig


def paper_panels(runs: Sequence[xr.Dataset], labels: Sequence[str] | None = None) -> Figure:
    """Settled dynamic states (markers) over the closed-form statics (lines), paper style.

    Three panels: (a) shape, (b) tension along ``s``, (c) stretch along ``s``.
    Where a case has no closed form the discrete equilibrium is drawn
    (and said so in the legend).

    Parameters
    ----------
    runs : sequence of xarray.Dataset
        Run files; the last output time of each is drawn.
    labels : sequence of str, optional
        Legend entries; default ``title, SE = ...``.
    """
    fig = _figure("paper")
    axes = fig.subplots(1, 3)
    colours = cm.tab10.colors
    for k, ds in enumerate(runs):
        case = case_of(ds)
        label = labels[k] if labels is not None else f"{case.title}, SE = {case.string.stiffness:g}"
        c = colours[k % len(colours)]
        sol, _ = _try_static(ds, "closed_form")
        kind = "closed form"
        if sol is None:
            sol, _ = _try_static(ds, "discrete")
            kind = "discrete static"
        last = ds.isel(time=-1)
        s = ds["s"].values
        step = max(1, (s.size - 1) // 20)  # about 20 markers: the line under them stays visible
        mk = dict(ls="none", marker="o", ms=4, mfc="none", color=c)
        if sol is not None:
            axes[0].plot(sol.position[:, 0], sol.position[:, -1], "-", color=c, lw=1.2, label=f"{label}: {kind}")
            axes[1].plot(sol.s, sol.tension, "-", color=c, lw=1.2)
            axes[2].plot(sol.s, sol.stretch, "-", color=c, lw=1.2)
        t_last = float(last["time"])
        axes[0].plot(last["x"].values[::step], last["z"].values[::step], **mk, label=f"{label}: run, t = {t_last:.3g}")
        axes[1].plot(s[::step], last["tension"].values[::step], **mk)
        axes[2].plot(s[::step], last["stretch"].values[::step], **mk)
    ref = runs[0]
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_xlabel(_label(ref["x"], "x"))
    axes[0].set_ylabel(_label(ref["z"], "z"))
    axes[0].set_title("(a) shape", fontsize="medium")
    axes[0].legend(fontsize="x-small")
    axes[1].set_xlabel(_label(ref["s"], "s"))
    axes[1].set_ylabel(_label(ref["tension"], "tension"))
    axes[1].set_title("(b) tension", fontsize="medium")
    axes[2].set_xlabel(_label(ref["s"], "s"))
    axes[2].set_ylabel(_label(ref["stretch"], "stretch |r_s|"))
    axes[2].set_title("(c) stretch", fontsize="medium")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig


def animate(ds: xr.Dataset, path: str | Path, static: str | StaticSolution | None = "discrete",
            max_frames: int = 100, fps: int = 15) -> Path:
    """A GIF of the run: the string at (at most) ``max_frames`` output times, the static limit dashed.

    Frames are spread evenly over the output times (the first and last
    always included) so the file stays small whatever the run length.
    """
    from matplotlib.animation import PillowWriter

    path = Path(path)
    sol, _ = _try_static(ds, static)
    t = ds["time"].values
    idx = np.unique(np.linspace(0, t.size - 1, min(max_frames, t.size)).round().astype(int))
    x, z = ds["x"].values, ds["z"].values
    fig = _figure("animation")
    ax = fig.add_subplot()
    xs = [np.nanmin(x), np.nanmax(x)]
    zs = [np.nanmin(z), np.nanmax(z)]
    if sol is not None:
        ax.plot(sol.position[:, 0], sol.position[:, -1], "k--", lw=1.2, label="static limit")
        xs += [sol.position[:, 0].min(), sol.position[:, 0].max()]
        zs += [sol.position[:, -1].min(), sol.position[:, -1].max()]
        ax.legend(loc="upper right", fontsize="small")
    pad = 0.05 * max(max(xs) - min(xs), max(zs) - min(zs), 1e-12)
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(zs) - pad, max(zs) + pad)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_label(ds["x"], "x"))
    ax.set_ylabel(_label(ds["z"], "z"))
    ax.grid(alpha=0.3)
    (line,) = ax.plot([], [], "o-", color="C0", ms=2.5, lw=1.4)
    label = ax.set_title("", fontsize="medium")
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi=ANIMATION_DPI):
        for i in idx:
            line.set_data(x[i], z[i])
            label.set_text(f"{_title(ds)}   t = {t[i]:.3f}")
            writer.grab_frame()
    return path
