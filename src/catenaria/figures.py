"""Figures of run files: shapes, fields, energies, distance to static, paper panels, animation.

Every function builds a :class:`matplotlib.figure.Figure` directly (no
``pyplot``: no global figure registry, no GUI backend, safe in threads
and on machines without a display) rendered by the Agg canvas, and
:func:`save` writes it as PNG at :data:`DPI`, so a figure of size
``SIZES[name]`` inches is exactly ``SIZES[name] * DPI`` pixels (no
``bbox_inches="tight"``, which would make the size depend on the labels).

Axis labels carry the ``units`` attribute of the plotted variables. Shapes
of 3-D runs are drawn in two views, ``(x, z)`` and ``(y, z)``.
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

__all__ = ["DPI", "SIZES", "save", "shape_snapshots", "static_shape", "field_maps", "energy_figure",
           "distance_figure", "paper_panels", "animate", "mode_shapes", "frequency_sweep"]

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
    "modes": (11.0, 4.5),
    "frequency_sweep": (7.0, 4.5),
    "static": (11.0, 4.5),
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


def _views(ds: xr.Dataset) -> list[tuple[str, int]]:
    """Horizontal axis (name, column of the position) of each shape panel: (x, z), plus (y, z) in 3-D.

    A 3-D run often moves out of its plane (a sideways swing), which the
    (x, z) view alone would not show.
    """
    return [("x", 0), ("y", 1)] if "y" in ds.variables else [("x", 0)]


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG at :data:`DPI` and return the path.

    Examples
    --------
    >>> fig = figures.energy_figure(ds)
    >>> path = figures.save(fig, "energy.png")
    >>> from PIL import Image
    >>> Image.open(path).size == tuple(int(v * figures.DPI) for v in figures.SIZES["energy"])
    True
    """
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _distance_or_none(ds: xr.Dataset, static: StaticSolution | None) -> np.ndarray | None:
    if static is None or ds.sizes.get("time", 0) < 2:
        return None
    return an.distance_to_static(ds, static)["max_distance"].values


def _active_end(ds: xr.Dataset, dist: np.ndarray | None, fraction: float) -> float:
    """Time after which the distance to static stays below ``fraction`` of its largest value."""
    t = ds["time"].values
    if dist is None:
        return float(t[-1])
    big = np.nonzero(dist >= fraction * np.nanmax(dist))[0]
    return float(t[min(big[-1] + 1, t.size - 1)]) if big.size else float(t[-1])


def _snapshot_indices(ds: xr.Dataset, dist: np.ndarray | None, n: int) -> np.ndarray:
    """Indices of about ``n`` snapshot times that look evenly spread.

    A relaxation is exponential: snapshots evenly spaced in time would lie
    on top of the static shape after the first few. Here the k-th snapshot
    is the first time the distance to static falls below
    ``max * 0.01**(k / (n - 1))``: evenly spaced in log distance, down to
    1 % (where the shapes can no longer be told apart). Without a static
    reference the times are evenly spaced.
    """
    t = ds["time"].values
    if dist is None or not np.nanmax(dist) > 0:
        return np.unique(np.linspace(0, t.size - 1, n).round().astype(int))
    top = np.nanmax(dist)
    first_big = int(np.nanargmax(dist))
    idx = [0]
    for level in top * 0.01 ** (np.arange(1, n) / (n - 1)):
        below = np.nonzero(dist[first_big:] < level)[0]
        if below.size:
            idx.append(first_big + int(below[0]))
    return np.unique(idx)


def shape_snapshots(ds: xr.Dataset, static: str | StaticSolution | None = "discrete", n: int = 9) -> Figure:
    """Node positions at ``n`` times coloured by time, with the static limit dashed.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.
    static : {"discrete", "closed_form"}, StaticSolution or None
        Reference drawn dashed (see :func:`catenaria.analysis.static_limit`).
    n : int
        Largest number of snapshots, spread over the part of the run that
        visibly moves (evenly in log distance to static, down to 1 %).

    Examples
    --------
    >>> fig = figures.shape_snapshots(ds, n=5)
    >>> fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()
    ('x [m]', 'z [m]')
    """
    sol, why = _try_static(ds, static)
    fig = _figure("shapes")
    views = _views(ds)
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    idx = _snapshot_indices(ds, _distance_or_none(ds, sol), n)
    t = ds["time"].values
    norm = colors.Normalize(float(t[idx[0]]), float(t[idx[-1]]) if idx.size > 1 else float(t[idx[0]]) + 1)
    cmap = cm.viridis
    for ax, (h, k) in zip(axes, views):
        for i in idx:
            ax.plot(ds[h].values[i], ds["z"].values[i], color=cmap(norm(t[i])), lw=1.4)
        if sol is not None:
            ax.plot(sol.position[:, k], sol.position[:, -1], "k--", lw=1.6, label=f"static limit ({sol.method})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(_label(ds[h], h))
        ax.set_ylabel(_label(ds["z"], "z"))
        ax.grid(alpha=0.3)
        ax.set_title(f"({h}, z) view" if len(views) > 1 else "", fontsize="medium")
    if sol is not None:
        axes[0].legend(loc="best", fontsize="small")
    else:
        axes[0].text(0.02, 0.02, f"no static limit: {why}"[:90], transform=axes[0].transAxes, fontsize="small")
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=list(axes), label=_label(ds["time"], "time"))
    fig.suptitle(f"{_title(ds)}: shapes", fontsize="medium")
    return fig


def static_shape(ds: xr.Dataset) -> Figure:
    """A static equilibrium (a static file): its shape, and its tension and stretch along ``s``.

    Parameters
    ----------
    ds : xarray.Dataset
        A static file (``catenaria statics``, :func:`catenaria.output.static_dataset`).

    Examples
    --------
    >>> from catenaria.output import static_dataset
    >>> fig = figures.static_shape(static_dataset(cat.solve_static(case), case))
    >>> fig.axes[1].get_xlabel()
    's [m]'
    """
    fig = _figure("static")
    views = _views(ds)
    axes = fig.subplots(1, len(views) + 1, squeeze=False)[0]
    for ax, (h, _) in zip(axes, views):
        ax.plot(ds[h].values, ds["z"].values, "k-", lw=1.6)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(_label(ds[h], h))
        ax.set_ylabel(_label(ds["z"], "z"))
        ax.grid(alpha=0.3)
        ax.set_title(f"shape, ({h}, z) view", fontsize="medium")
    ax = axes[-1]
    ax.plot(ds["s"].values, ds["tension"].values, "C0-", label="tension")
    ax.set_xlabel(_label(ds["s"], "s"))
    ax.set_ylabel(_label(ds["tension"], "tension"), color="C0")
    twin = ax.twinx()
    twin.plot(ds["s"].values, ds["stretch"].values, "C1--", label="stretch")
    twin.set_ylabel(_label(ds["stretch"], "stretch |r_s|"), color="C1")
    ax.grid(alpha=0.3)
    ax.set_title("tension (solid) and stretch (dashed)", fontsize="medium")
    fig.suptitle(f"{_title(ds)}: {ds.attrs.get('configuration', '')} static ({ds.attrs.get('method', '')})",
                 fontsize="medium")
    return fig


def field_maps(ds: xr.Dataset, static: str | StaticSolution | None = "discrete") -> Figure:
    """Stretch and tension over ``(s, t)`` as heat maps.

    When the run settles early, only its moving part is drawn (until the
    distance to static stays below 0.1 % of its largest value), so the
    colours are not spent on a long static tail; the title says so.

    Examples
    --------
    >>> fig = figures.field_maps(ds)
    >>> [ax.get_xlabel() for ax in fig.axes[:2]], fig.axes[0].get_ylabel()
    (['s [m]', 's [m]'], 'time [s]')
    """
    sol, _ = _try_static(ds, static)
    t = ds["time"].values
    t_stop = _active_end(ds, _distance_or_none(ds, sol), 1e-3)
    part = ds.sel(time=slice(None, t_stop)) if t_stop < 0.6 * t[-1] else ds
    fig = _figure("fields")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, key, text, cmap in ((axes[0], "stretch", "stretch", "viridis"),
                                (axes[1], "tension", "tension", "magma")):
        da = part[key]
        mesh = ax.pcolormesh(part["s"].values, part["time"].values, da.values, shading="nearest", cmap=cmap,
                             rasterized=True)
        fig.colorbar(mesh, ax=ax, label=_label(da, text))
        ax.set_xlabel(_label(ds["s"], "s"))
        ax.set_title(str(da.attrs.get("long_name", text)), fontsize="medium")
    axes[0].set_ylabel(_label(ds["time"], "time"))
    note = "" if part is ds else f"; t <= {t_stop:.3g} shown (then within 0.1 % of static until {t[-1]:.3g})"
    fig.suptitle(_title(ds) + note, fontsize="medium")
    return fig


def energy_figure(ds: xr.Dataset) -> Figure:
    """Energy budget over time (linear) and kinetic energy and balance error (log).

    Examples
    --------
    >>> fig = figures.energy_figure(ds)
    >>> fig.axes[0].get_title()
    'energy budget'
    """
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
    # below the axes: the zero line (K, W and the total) runs through any legend inside
    ax1.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=3)
    ax1.grid(alpha=0.3)

    def positive(v: np.ndarray) -> np.ndarray:
        v = np.abs(np.asarray(v, float))
        return np.where(v > 0, v, np.nan)  # log axes: zeros are left out, not drawn at -inf

    ax2.semilogy(t, positive(eb["kinetic"]), label="kinetic K")
    ax2.semilogy(t, positive(eb["balance_error"]), "k", lw=0.8, label="|balance error|")
    _overlay_decay_fit(ax2, eb["kinetic"])
    ax2.set_xlabel(_label(ds["time"], "time"))
    ax2.set_ylabel(_label(eb["kinetic"], "energy"))
    ax2.set_title(f"log scale; max |balance error| / scale = {eb.attrs['max_relative_balance_error']:.2g}",
                  fontsize="medium")
    ax2.legend(fontsize="small")
    ax2.grid(alpha=0.3, which="both")
    fig.suptitle(_title(ds), fontsize="medium")
    return fig


def _overlay_decay_fit(ax, series: xr.DataArray) -> None:
    """Draw the fitted exponential envelope of ``series`` (nothing when it cannot be fitted)."""
    try:
        fit = an.decay_rate(series)
    except ValueError:
        return
    tf = np.array([fit.attrs["t_start"], fit.attrs["t_end"]])
    ax.semilogy(tf, float(fit["amplitude"]) * np.exp(-float(fit["rate"]) * tf), "r--",
                label=f"fit: rate {float(fit['rate']):.4g} ± {float(fit['rate_uncertainty']):.2g} "
                      f"{fit['rate'].attrs['units']}")


def distance_figure(ds: xr.Dataset, static: str | StaticSolution = "discrete",
                    tolerance: float | None = None) -> Figure:
    """Distance to the static limit over time (log scale), with the decay fit and the settle time.

    The closed-form distance (what ``catenaria compare`` reports) is drawn
    too when the reference is the discrete one: it levels off at the
    discretisation error.

    Examples
    --------
    >>> fig = figures.distance_figure(ds)
    >>> fig.axes[0].get_yscale()
    'log'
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
    _overlay_decay_fit(ax, dist["max_distance"])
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

    Examples
    --------
    >>> fig = figures.paper_panels([ds])
    >>> len(fig.axes)
    3
    """
    fig = _figure("paper")
    axes = fig.subplots(1, 3)
    colours = cm.tab10.colors
    for k, ds in enumerate(runs):
        case = case_of(ds)
        label = labels[k] if labels is not None else f"{case.title}, {case.string.stiffness_label}"
        c = colours[k % len(colours)]
        sol, _ = _try_static(ds, "closed_form")
        suffix = ""
        if sol is None:
            sol, _ = _try_static(ds, "discrete")
            suffix = " (line: discrete static)"
        last = ds.isel(time=-1)
        s = ds["s"].values
        step = max(1, (s.size - 1) // 20)  # about 20 markers: the line under them stays visible
        mk = dict(ls="none", marker="o", ms=4, mfc="none", color=c)
        t_last = float(last["time"])
        if sol is not None:
            axes[0].plot(sol.position[:, 0], sol.position[:, -1], "-", color=c, lw=1.2)
            axes[1].plot(sol.s, sol.tension, "-", color=c, lw=1.2)
            axes[2].plot(sol.s, sol.stretch, "-", color=c, lw=1.2)
        # one legend entry per run: its colour, with a marker and a line
        axes[0].plot(last["x"].values[::step], last["z"].values[::step], "-", marker="o", ms=4, mfc="none",
                     color=c, lw=0, label=f"{label}, t = {t_last:.3g}{suffix}")
        axes[1].plot(s[::step], last["tension"].values[::step], **mk)
        axes[2].plot(s[::step], last["stretch"].values[::step], **mk)
    ref = runs[0]
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_xlabel(_label(ref["x"], "x"))
    axes[0].set_ylabel(_label(ref["z"], "z"))
    axes[0].set_title("(a) shape; lines: closed form, circles: run (last time)", fontsize="medium")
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

    Notes
    -----
    :class:`matplotlib.animation.PillowWriter` redraws the whole figure
    (axes, ticks, layout) for every frame, about 0.3 s a frame here. The
    frames are instead blitted: the still parts are drawn once, and each
    frame restores that background and draws only the string and the time
    label; the frames are then written by Pillow's GIF encoder with the
    same settings PillowWriter uses (``save_all``, ``duration = 1000 / fps``,
    ``loop = 0``).

    Examples
    --------
    >>> figures.animate(ds, "sag.gif", max_frames=5).name
    'sag.gif'
    """
    from PIL import Image

    path = Path(path)
    sol, _ = _try_static(ds, static)
    t = ds["time"].values
    idx = np.unique(np.linspace(0, t.size - 1, min(max_frames, t.size)).round().astype(int))
    z = ds["z"].values
    views = _views(ds)
    fig = Figure(figsize=SIZES["animation"], dpi=ANIMATION_DPI, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    lines = []
    zs = [np.nanmin(z), np.nanmax(z)]
    if sol is not None:
        zs += [sol.position[:, -1].min(), sol.position[:, -1].max()]
    for ax, (h, k) in zip(axes, views):
        hv = ds[h].values
        hs = [np.nanmin(hv), np.nanmax(hv)]
        if sol is not None:
            ax.plot(sol.position[:, k], sol.position[:, -1], "k--", lw=1.2,
                    label=f"static limit ({sol.method})" if k == 0 else None)
            hs += [sol.position[:, k].min(), sol.position[:, k].max()]
        (line,) = ax.plot([], [], "o-", color="C0", ms=2.5, lw=1.4, label="run" if k == 0 else None)
        lines.append((line, hv))
        span = max(max(hs) - min(hs), max(zs) - min(zs), 1e-12)
        pad = 0.05 * span
        mid = 0.5 * (max(hs) + min(hs))
        # equal scales in every view: the same span on both axes
        ax.set_xlim(mid - 0.5 * span - pad, mid + 0.5 * span + pad) if len(views) > 1 else \
            ax.set_xlim(min(hs) - pad, max(hs) + pad)
        ax.set_ylim(min(zs) - pad, max(zs) + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(_label(ds[h], h))
        ax.set_ylabel(_label(ds["z"], "z"))
        ax.grid(alpha=0.3)
    fig.suptitle(_title(ds), fontsize="medium")
    # outside the axes: a legend inside would hide part of the moving string
    fig.legend(loc="outside lower center", ncols=2, fontsize="small")
    clock = axes[0].text(0.02, 0.04, "", transform=axes[0].transAxes, fontsize="small")
    canvas.draw()
    fig.set_layout_engine("none")  # freeze the layout: frames must not move the axes
    for line, _ in lines:
        line.set_animated(True)
    clock.set_animated(True)
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for i in idx:
        canvas.restore_region(background)
        for (line, hv), ax in zip(lines, axes):
            line.set_data(hv[i], z[i])
            ax.draw_artist(line)
        clock.set_text(f"t = {t[i]:.3f} {ds['time'].attrs.get('units', '')}")
        axes[0].draw_artist(clock)
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    # one palette for every frame (the picture is a few line colours on white):
    # per-frame adaptive quantisation would take most of the time
    palette = frames[-1].quantize(colors=64, method=Image.Quantize.FASTOCTREE)
    frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(round(1000 / fps)), loop=0, optimize=False)
    return path


def mode_shapes(modes: xr.Dataset | None, n: int = 6, *, scale: float = 0.1, note: str = "") -> Figure:
    """The static state and the first ``n`` mode shapes drawn on it.

    Parameters
    ----------
    modes : xarray.Dataset or None
        The result of :func:`catenaria.modes` (or a MODES.nc file); None
        draws an empty panel with ``note`` (why there are no modes).
    n : int
        Number of modes drawn.
    scale : float
        Largest drawn displacement as a fraction of the static state's extent.

    Examples
    --------
    >>> fig = figures.mode_shapes(cat.modes(case, count=3), n=3)
    >>> len(fig.axes[0].get_lines())  # the static state and 3 modes
    4
    """
    fig = _figure("modes")
    if modes is None:
        ax = fig.subplots()
        ax.set_axis_off()
        ax.text(0.02, 0.5, f"no modes: {note}"[:120], transform=ax.transAxes, fontsize="small")
        return fig
    views = _views(modes)
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    names = [c for c in ("x", "y", "z") if c in modes.variables]
    static = np.column_stack([modes[c].values for c in names])
    extent = float(np.max(np.ptp(static, axis=0))) or 1.0
    numbers = modes["mode"].values[:n]
    colours = cm.tab10(np.arange(numbers.size) % 10)
    for ax, (h, _) in zip(axes, views):
        ax.plot(modes[h].values, modes["z"].values, "k-", lw=2.0, label="static state")
        for colour, k in zip(colours, numbers):
            m = modes.sel(mode=k)
            phi = np.column_stack([m[f"shape_{c}"].values for c in names])
            amp = scale * extent / max(float(np.max(np.linalg.norm(phi, axis=1))), 1e-300)
            label = (f"mode {int(k)}: {float(m.frequency):.4g} Hz, {str(m.polarisation.values)}"
                     + (f", {m.symmetry.values}" if str(m.symmetry.values) != "none" else ""))
            ax.plot(modes[h].values + amp * m[f"shape_{h}"].values, modes["z"].values + amp * m["shape_z"].values,
                    color=colour, lw=1.2, label=label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(_label(modes[h], h))
        ax.set_ylabel(_label(modes["z"], "z"))
        ax.grid(alpha=0.3)
        ax.set_title(f"({h}, z) view" if len(views) > 1 else "", fontsize="medium")
    axes[-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize="small")
    fig.suptitle(f"{_title(modes)}: mode shapes (largest displacement {scale:g} x extent)", fontsize="medium")
    return fig


def frequency_sweep(modes: Sequence[xr.Dataset], values: Sequence[float], parameter: str, *,
                    n: int = 6, units: str = "") -> Figure:
    """Undamped frequencies (lines) and decay rates (dashed, right axis) of modes 1..n against a swept parameter.

    Parameters
    ----------
    modes : sequence of xarray.Dataset
        :func:`catenaria.modes` of each case of the sweep.
    values : sequence of float
        The parameter value of each case.
    parameter : str
        Its name (axis label), e.g. ``"string.stiffness"``.

    Examples
    --------
    >>> values = [1.0, 2.0, 4.0]
    >>> modes = [cat.modes(case.updated({"string.stiffness": v}), count=2) for v in values]
    >>> fig = figures.frequency_sweep(modes, values, "string.stiffness", n=2)
    >>> fig.axes[0].get_xlabel()
    'string.stiffness'
    """
    fig = _figure("frequency_sweep")
    ax = fig.subplots()
    twin = ax.twinx()
    x = np.asarray(values, float)
    order = np.argsort(x)
    count = min(n, min(m.sizes["mode"] for m in modes))
    for k in range(count):
        f = np.array([float(m.frequency.isel(mode=k)) for m in modes])[order]
        d = np.array([float(m.decay_rate.isel(mode=k)) for m in modes])[order]
        (line,) = ax.plot(x[order], f, "o-", ms=3, label=f"mode {k + 1}")
        twin.plot(x[order], d, "--", color=line.get_color(), lw=0.8)
    ax.set_xlabel(f"{parameter} [{units}]" if units else parameter)
    ax.set_ylabel(_label(modes[0]["frequency"], "undamped frequency"))
    twin.set_ylabel(_label(modes[0]["decay_rate"], "decay rate (dashed)"))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.suptitle(f"{modes[0].attrs.get('title', '')}: modes against {parameter}", fontsize="medium")
    return fig
