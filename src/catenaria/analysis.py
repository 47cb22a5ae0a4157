"""Analysis of run files: distance to the static limit, relaxation, energy budget, forces.

Every function takes an :class:`xarray.Dataset` in the output layout of
``docs/architecture.md`` (a run file opened with
:func:`catenaria.output.open_output`, or a :class:`xarray.DataArray` cut
from one) and returns xarray objects whose variables carry ``units`` and
``long_name``, so results can be plotted, concatenated over a sweep and
written back to netCDF without losing what they mean.

Static limit
------------
The reference equilibrium is, by default, :func:`discrete_static` of the
run's own case (read from the file's ``case`` attribute) on the run's own
mesh: the exact equilibrium of the same discrete chain the integrator
solves, so a settled run approaches it to solver tolerance and the
distance decays exponentially all the way down. ``static="closed_form"``
uses :func:`catenaria.statics.solve_static`, the reference of
``catenaria compare`` (:func:`catenaria.compare.compare_to_static`);
that distance levels off at the discretisation error ``O(h^2)``.

Fits
----
``decay_rate`` is a log-linear least-squares fit ``log q = log A - rate t``
on the envelope of ``q`` (its local maxima, refined by a parabola through
the three samples around each one), from the envelope's maximum onwards
(the *decaying part*). ``fit_damped_sinusoid`` takes the spectrum peak
(Hann window, zero padding, parabolic refinement) as the starting guess
of a nonlinear least-squares fit of
``exp(-gamma tau) (a cos 2 pi f tau + b sin 2 pi f tau) + c``.
Uncertainties are standard (one sigma) errors from the residual scatter
of the fit; they measure how well the model fits the samples, not the
solver error.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import xarray as xr
from scipy import optimize, signal, stats

from .discretisation.mesh import Mesh
from .discretisation.static_solve import discrete_static
from .errors import CaseError, NoClosedForm
from .output import case_of, components, dimension_of, static_dataset
from .schema import TIME_UNITS
from .statics.solution import StaticSolution

__all__ = [
    "static_limit",
    "distance_to_static",
    "settle_time",
    "decay_rate",
    "fit_damped_sinusoid",
    "oscillation_frequency",
    "energy_budget",
    "end_forces",
    "peak_tension",
    "sag",
    "relaxation_metrics",
    "modal_amplitudes",
    "modal_fit",
]

ENERGY_TERMS = ("kinetic", "elastic", "gravitational", "dissipated", "work")

#: default settle tolerance of the distance to static, relative to the string length
DEFAULT_SETTLE_RTOL = 1e-6


# ---------------------------------------------------------------------- helpers
def _da(values: Any, dims: Sequence[str] | str = (), coords: Any = None, *, units: str, long_name: str,
        **attrs: Any) -> xr.DataArray:
    return xr.DataArray(values, dims=dims, coords=coords, attrs={"units": units, "long_name": long_name, **attrs})


def require_run(ds: xr.Dataset, what: str) -> None:
    if ds.attrs.get("kind") != "run":
        raise CaseError(f"{what} needs a run file (kind = 'run'); this one has kind = {ds.attrs.get('kind')!r}")
    if ds.sizes.get("time", 0) == 0:
        raise CaseError(f"{what}: the run file holds no output time")


def _time_units(da: xr.DataArray | xr.Dataset) -> str:
    units = str(da["time"].attrs.get("units", "s")) if "time" in da.coords else "s"
    return "s" if units == TIME_UNITS else units  # the CF form on disk is plain seconds of simulated time


def _window(da: xr.DataArray, start: float | None, end: float | None) -> xr.DataArray:
    """Restrict to ``start <= time <= end`` and drop missing samples (sweeps pad with NaN)."""
    t = da["time"]
    keep = np.isfinite(da.values)
    if start is not None:
        keep &= t.values >= start
    if end is not None:
        keep &= t.values <= end
    return da.isel(time=np.nonzero(keep)[0])


# ---------------------------------------------------------------------- static limit
def static_limit(ds: xr.Dataset, static: str | StaticSolution = "discrete") -> StaticSolution:
    """The static equilibrium a run is compared with.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file (its ``case`` attribute defines the case and mesh).
    static : {"discrete", "closed_form"} or StaticSolution
        ``"discrete"``: :func:`~catenaria.discretisation.static_solve.discrete_static`
        of the run's case with supports and loads at the last output time
        (the equilibrium of the same discrete chain); ``"closed_form"``:
        :func:`~catenaria.statics.solve_static` (what ``catenaria compare``
        uses); a :class:`StaticSolution` is returned as it is.

    Returns
    -------
    StaticSolution

    Raises
    ------
    NoEquilibrium
        The case has no static equilibrium.

    Examples
    --------
    ``ds`` is a run of ``case`` (see the top of the API reference):

    >>> analysis.static_limit(ds).method, analysis.static_limit(ds, "closed_form").method
    ('discrete', 'closed_form')
    """
    if isinstance(static, StaticSolution):
        return static
    case = case_of(ds)
    t = float(ds["time"].values[-1]) if ds.sizes.get("time", 0) else 0.0
    # the run's own nodes: a mesh rebuilt from the case could differ (curvature meshes)
    mesh = Mesh.from_nodes(ds["s"].values, case.string.density)
    if static == "discrete":
        return discrete_static(case, t=t, mesh=mesh)
    if static == "closed_form":
        from .statics import solve_static  # looked up at call time (tests stand in for the statics)

        try:
            return solve_static(case.at_time(t), mesh.s)
        except NoClosedForm:  # a central or rotating field: the discrete chain's equilibrium is the statics
            return discrete_static(case, t=t, mesh=mesh)
    raise ValueError(f"static must be 'discrete', 'closed_form' or a StaticSolution, got {static!r}")


def _static_on_nodes(ds: xr.Dataset, sol: StaticSolution) -> xr.Dataset:
    """The static solution as a dataset on the run's node coordinate ``s``.

    On the same mesh the values are used as they are (so the final-state
    distance equals :func:`catenaria.compare.compare_to_static` to the last
    bit); on another mesh they are interpolated linearly, as ``compare`` does.
    """
    st = static_dataset(sol, case_of(ds))
    s = ds["s"].values
    s_static = st["s"].values
    if s_static.shape == s.shape and np.allclose(s_static, s, rtol=0, atol=1e-12 * max(1.0, s[-1])):
        return st.assign_coords(s=ds["s"], s_mid=ds["s_mid"])
    return st.drop_dims("s_mid").interp(s=ds["s"].values).assign_coords(s=ds["s"])


def distance_to_static(ds: xr.Dataset, static: str | StaticSolution = "discrete") -> xr.Dataset:
    """Distance of every output time of a run to its static limit.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.
    static : {"discrete", "closed_form"} or StaticSolution
        The reference, see :func:`static_limit`.

    Returns
    -------
    xarray.Dataset
        Over ``time``: ``distance`` (time, s) node distance ``|r - r_static|``;
        ``max_distance``, ``rms_distance``; ``max_stretch_difference``,
        ``max_tension_difference`` (largest ``|run - static|`` over the
        nodes); ``force_a_difference_norm``, ``force_b_difference_norm``
        (``|F_run - F_static|``); ``theta_difference`` (run - static). The
        names match the keys of :func:`catenaria.compare.compare_to_static`,
        whose values (for the same reference) are this dataset's last time.
        Attribute ``static_method`` says which reference was used.

    Examples
    --------
    >>> dist = analysis.distance_to_static(ds)
    >>> dist["max_distance"].dims, dist["max_distance"].attrs["units"]
    (('time',), 'm')
    >>> bool(dist["max_distance"][-1] < 1e-9 * case.string.length)  # settled: at the discrete equilibrium
    True
    >>> closed = analysis.distance_to_static(ds, "closed_form")  # levels off at the O(h^2) discretisation error
    >>> bool(1e-5 < closed["max_distance"][-1] < 1e-2)
    True
    """
    require_run(ds, "distance_to_static")
    sol = static_limit(ds, static)
    names = components(dimension_of(ds))
    if sol.position.shape[1] != len(names):
        raise CaseError(f"the static solution has {sol.position.shape[1]} components, the run {len(names)}")
    st = _static_on_nodes(ds, sol)
    sq = sum((ds[c] - st[c]) ** 2 for c in names)
    dist = np.sqrt(sq)
    out = xr.Dataset(coords={"time": ds["time"], "s": ds["s"]})
    out["distance"] = dist.assign_attrs(units="m", long_name="node distance to the static limit")
    out["max_distance"] = dist.max("s").assign_attrs(units="m", long_name="largest node distance to the static limit")
    out["rms_distance"] = np.sqrt((dist**2).mean("s")).assign_attrs(
        units="m", long_name="RMS node distance to the static limit")
    out["max_stretch_difference"] = abs(ds["stretch"] - st["stretch"]).max("s").assign_attrs(
        units="1", long_name="largest |stretch - static stretch| over the nodes")
    out["max_tension_difference"] = abs(ds["tension"] - st["tension"]).max("s").assign_attrs(
        units=ds["tension"].attrs.get("units", "N"), long_name="largest |tension - static tension| over the nodes")
    for end in ("a", "b"):
        d2 = sum((ds[f"force_{end}_{c}"] - st[f"force_{end}_{c}"]) ** 2 for c in names)
        out[f"force_{end}_difference_norm"] = np.sqrt(d2).assign_attrs(
            units="N", long_name=f"|force on the string at end {end} - static force|")
    out["theta_difference"] = (ds["theta"] - float(sol.theta)).assign_attrs(
        units="1", long_name="Theta - static Theta")
    out.attrs.update(static_method=str(sol.method), static_configuration=str(sol.configuration))
    return out


# ---------------------------------------------------------------------- relaxation
def settle_time(series: xr.DataArray, tol: float) -> xr.DataArray:
    """First time after which ``series`` stays below ``tol``.

    Parameters
    ----------
    series : xarray.DataArray
        A non-negative quantity over ``time`` (e.g. ``max_distance``).
    tol : float
        Tolerance, in the units of ``series``.

    Returns
    -------
    xarray.DataArray
        0-d, in the units of ``time``: the crossing of ``tol`` after the
        last sample at or above it, interpolated between the two samples
        (log-linearly, as the decay is exponential); the first time if the
        series is always below; NaN if the last sample is not below
        ``tol`` (not settled within the run).

    Examples
    --------
    >>> dist = analysis.distance_to_static(ds)["max_distance"]
    >>> t = analysis.settle_time(dist, 1e-6)
    >>> t.attrs["units"], bool(0 < t < ds.time[-1])
    ('s', True)
    >>> bool((dist.sel(time=slice(float(t), None)) < 1e-6).all())
    True
    """
    da = _window(series, None, None)
    t, y = da["time"].values.astype(float), np.asarray(da.values, float)
    units = _time_units(series)
    if t.size == 0:
        raise ValueError("settle_time: the series has no finite sample")
    above = np.nonzero(y >= tol)[0]
    if above.size == 0:
        value = t[0]
    elif above[-1] == y.size - 1:
        value = math.nan
    else:
        k = above[-1]
        y0, y1 = y[k], y[k + 1]
        if y0 > 0 and y1 > 0:  # log-linear crossing of tol between samples k and k+1
            frac = math.log(y0 / tol) / math.log(y0 / y1)
        else:
            frac = (y0 - tol) / (y0 - y1)
        value = t[k] + frac * (t[k + 1] - t[k])
    name = series.attrs.get("long_name", series.name or "series")
    return _da(value, units=units, long_name=f"settle time of {name} to {tol:.3g}",
               tolerance=float(tol), tolerance_units=str(series.attrs.get("units", "")))


def _refined_peaks(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The envelope of a positive series: its main local maxima, refined by a parabola in ``log y``.

    Minor maxima (a bump next to a near-zero, a double dip where two modes
    cross) are not on the envelope: peaks whose prominence in ``log y`` is
    below a third of the median prominence are left out. Sampled maxima
    miss the true peak by up to ``1 - cos(pi dt / T)``; a parabola through
    the three samples around each maximum (in log space, where an
    exponentially modulated peak is nearly parabolic) removes most of that
    bias, which would otherwise scatter the log-linear fit.
    """
    with np.errstate(divide="ignore"):
        ly = np.where(y > 0, np.log(np.where(y > 0, y, 1.0)), -np.inf)
    finite = np.isfinite(ly)
    if finite.any():
        ly = np.where(finite, ly, ly[finite].min() - 50.0)  # zeros: deep minima, not NaN
    idx, props = signal.find_peaks(ly, prominence=0.0)
    if idx.size:
        prom = props["prominences"]
        idx = idx[prom >= np.median(prom) / 3]
    idx = idx[(idx > 0) & (idx < y.size - 1)]
    tp, yp = t[idx].astype(float), y[idx].astype(float)
    ok = (y[idx - 1] > 0) & (y[idx + 1] > 0)
    for j in np.nonzero(ok)[0]:
        i = idx[j]
        l0, l1, l2 = np.log(y[i - 1]), np.log(y[i]), np.log(y[i + 1])
        denom = l0 - 2 * l1 + l2
        dt = 0.5 * (t[i + 1] - t[i - 1])
        if denom < 0:
            delta = 0.5 * (l0 - l2) / denom  # in samples, within (-1/2, 1/2) for a true maximum
            if abs(delta) <= 0.5:
                tp[j] = t[i] + delta * dt
                yp[j] = math.exp(l1 - 0.25 * (l0 - l2) * delta)
    return tp, yp


def decay_rate(series: xr.DataArray, *, start: float | None = None, end: float | None = None,
               floor: float | None = None, min_peaks: int = 3) -> xr.Dataset:
    """Exponential decay rate of a relaxing quantity, ``q ~ A exp(-rate t)``.

    Parameters
    ----------
    series : xarray.DataArray
        Over ``time``: kinetic energy, a distance to static, a displacement
        (its absolute value is used).
    start, end : float, optional
        Fit window (times); by default from the envelope's maximum to the end.
    floor : float, optional
        Envelope values at or below this (units of ``series``) are left out:
        use it to cut a noise floor. Zeros are always left out.
    min_peaks : int
        With fewer envelope peaks than this in the window (a monotone,
        overdamped decay) every sample of the window is fitted instead.

    Returns
    -------
    xarray.Dataset
        Scalars ``rate`` and ``rate_uncertainty`` (units ``s-1``, one
        standard error of the slope), ``amplitude`` (``A``, units of
        ``series``); over ``fit_time`` the fitted ``envelope`` points.
        Attributes ``method`` (``"peaks"`` or ``"samples"``), ``n_points``,
        ``t_start``, ``t_end``. A kinetic energy decays at twice the rate of
        the amplitude.

    Raises
    ------
    ValueError
        Fewer than 3 usable points.

    Examples
    --------
    The envelope of ``exp(-0.5 t) |cos(2 pi t)|`` decays at 0.5 s-1:

    >>> t = np.linspace(0.0, 10.0, 401)
    >>> q = xr.DataArray(np.exp(-0.5 * t) * np.abs(np.cos(2 * np.pi * t)), coords={"time": t}, dims="time",
    ...                  attrs={"units": "m", "long_name": "amplitude"})
    >>> fit = analysis.decay_rate(q)
    >>> round(float(fit.rate), 3), fit.rate.attrs["units"], fit.attrs["method"]
    (0.5, 's-1', 'peaks')
    """
    da = _window(series, start, end)
    t = da["time"].values.astype(float)
    y = np.abs(np.asarray(da.values, float))
    tp, yp = _refined_peaks(t, y)
    method = "peaks"
    if tp.size >= min_peaks and start is None:
        # the decaying part starts at the largest peak (a run released from
        # rest first gains kinetic energy); a signal that does not decay may
        # peak anywhere, and is then fitted whole
        k = int(np.argmax(yp))
        if tp.size - k >= min_peaks:
            tp, yp = tp[k:], yp[k:]
    if tp.size < min_peaks:
        method = "samples"
        tp, yp = t, y
        if start is None and y.size:
            k = int(np.argmax(y))
            tp, yp = tp[k:], yp[k:]
    keep = yp > (floor if floor is not None else 0.0)
    tp, yp = tp[keep], yp[keep]
    if tp.size < 3:
        raise ValueError(f"decay_rate: only {tp.size} usable points in the fit window (need 3)")
    fit = stats.linregress(tp, np.log(yp))
    units = str(series.attrs.get("units", "1"))
    tu = _time_units(series)
    inv = f"{tu}-1"
    name = series.attrs.get("long_name", series.name or "series")
    out = xr.Dataset(
        {
            "rate": _da(-fit.slope, units=inv, long_name=f"exponential decay rate of {name}"),
            "rate_uncertainty": _da(fit.stderr, units=inv,
                                    long_name=f"standard uncertainty of the decay rate of {name}"),
            "amplitude": _da(math.exp(fit.intercept), units=units, long_name=f"fitted amplitude at t = 0 of {name}"),
            "envelope": _da(yp, "fit_time", {"fit_time": _da(tp, "fit_time", units=tu, long_name="time of fit point")},
                            units=units, long_name=f"envelope of {name} used in the fit"),
        },
        attrs={"method": method, "n_points": int(tp.size), "t_start": float(tp[0]), "t_end": float(tp[-1])},
    )
    return out


def _spectral_peak(t: np.ndarray, x: np.ndarray) -> float:
    """Frequency of the largest spectrum peak (Hann window, zero padded, parabolic refinement).

    Only true local maxima above one cycle per window count: below that the
    spectrum holds the trend of a decaying signal, not an oscillation.
    """
    dt = float(np.median(np.diff(t)))
    n = x.size
    xd = signal.detrend(x, type="linear")
    nfft = 16 * 2 ** int(math.ceil(math.log2(n)))
    spec = np.abs(np.fft.rfft(xd * np.hanning(n), nfft))
    f = np.fft.rfftfreq(nfft, dt)
    lo = int(np.searchsorted(f, 1.0 / (n * dt)))
    peaks, _ = signal.find_peaks(spec)
    peaks = peaks[peaks >= lo]
    if peaks.size == 0:
        raise ValueError("fit_damped_sinusoid: the spectrum has no peak (no oscillation in the window)")
    k = int(peaks[np.argmax(spec[peaks])])
    if min(spec[k - 1], spec[k], spec[k + 1]) > 0:
        a, b, c = np.log(spec[k - 1 : k + 2])
        denom = a - 2 * b + c
        if denom < 0:  # k is a strict maximum, so the vertex lies within half a bin
            return float(f[k] + 0.5 * (a - c) / denom * (f[1] - f[0]))
    return float(f[k])


def fit_damped_sinusoid(series: xr.DataArray, *, start: float | None = None,
                        end: float | None = None) -> xr.Dataset:
    """Frequency and damping of an oscillating quantity by a damped-sinusoid fit.

    The model is ``exp(-gamma tau) (a cos 2 pi f tau + b sin 2 pi f tau) + c``
    with ``tau = t - t_start``. ``f`` starts at the spectrum peak, ``gamma``
    at zero, and ``a, b, c`` at their linear least-squares values for that
    ``f``; then all five are fitted (:func:`scipy.optimize.curve_fit`).

    Parameters
    ----------
    series : xarray.DataArray
        A quantity over ``time`` (e.g. ``ds.z.sel(s=0.5)``).
    start, end : float, optional
        Fit window (times).

    Returns
    -------
    xarray.Dataset
        Scalars ``frequency``, ``frequency_uncertainty`` (``Hz``),
        ``damping_rate``, ``damping_rate_uncertainty`` (``s-1``, of the
        amplitude), ``amplitude`` and ``offset`` (units of ``series``),
        ``spectral_frequency`` (the spectrum peak, ``Hz``) and
        ``relative_residual`` (RMS residual / amplitude).

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 501)
    >>> x = xr.DataArray(0.3 + 0.1 * np.exp(-0.2 * t) * np.cos(2 * np.pi * 0.7 * t), coords={"time": t},
    ...                  dims="time", attrs={"units": "m"})
    >>> fit = analysis.fit_damped_sinusoid(x)
    >>> [round(float(fit[k]), 6) for k in ("frequency", "damping_rate", "amplitude", "offset")]
    [0.7, 0.2, 0.1, 0.3]
    """
    da = _window(series, start, end)
    t = da["time"].values.astype(float)
    x = np.asarray(da.values, float)
    if t.size < 8:
        raise ValueError(f"fit_damped_sinusoid: {t.size} samples in the window (need at least 8)")
    f0 = _spectral_peak(t, x)
    tau = t - t[0]
    scale = float(np.max(np.abs(x - x.mean()))) or 1.0
    xn = (x - x.mean()) / scale  # fit a normalised series: curve_fit's default steps assume O(1) values

    def model(tau, f, gamma, a, b, c):
        ph = 2 * np.pi * f * tau
        return np.exp(-gamma * tau) * (a * np.cos(ph) + b * np.sin(ph)) + c

    def start_from(gamma0: float) -> list[float]:
        # a, b, c by linear least squares for the spectral f and this gamma
        ph = 2 * np.pi * f0 * tau
        env = np.exp(-gamma0 * tau)
        A = np.column_stack([env * np.cos(ph), env * np.sin(ph), np.ones_like(tau)])
        (a0, b0, c0), *_ = np.linalg.lstsq(A, xn, rcond=None)
        return [f0, gamma0, a0, b0, c0]

    # undamped and "decays over the window" starts: a strongly damped signal
    # can trap the fit started at gamma = 0 in a poor local minimum
    best = None
    for gamma0 in (0.0, 3.0 / max(tau[-1], 1e-300)):
        try:
            p, cov = optimize.curve_fit(model, tau, xn, p0=start_from(gamma0), maxfev=20000)
        except RuntimeError:
            continue
        cost = float(np.sum((xn - model(tau, *p)) ** 2))
        if best is None or cost < best[0]:
            best = (cost, p, cov)
    if best is None:
        raise ValueError("fit_damped_sinusoid: the damped-sinusoid fit did not converge")
    _, p, cov = best
    err = np.sqrt(np.clip(np.diag(cov), 0, np.inf)) if np.all(np.isfinite(cov)) else np.full(5, np.nan)
    f, gamma = abs(p[0]), p[1]
    resid = xn - model(tau, *p)
    amp = math.hypot(p[2], p[3])
    units = str(series.attrs.get("units", "1"))
    tu = _time_units(series)
    name = series.attrs.get("long_name", series.name or "series")
    hz = "Hz" if tu == "s" else f"{tu}-1"
    return xr.Dataset(
        {
            "frequency": _da(f, units=hz, long_name=f"oscillation frequency of {name}"),
            "frequency_uncertainty": _da(err[0], units=hz, long_name="standard uncertainty of the frequency"),
            "damping_rate": _da(gamma, units=f"{tu}-1", long_name=f"amplitude decay rate of {name}"),
            "damping_rate_uncertainty": _da(err[1], units=f"{tu}-1",
                                            long_name="standard uncertainty of the damping rate"),
            "amplitude": _da(amp * scale, units=units, long_name=f"oscillation amplitude at t = {t[0]:.6g}"),
            "offset": _da(p[4] * scale + x.mean(), units=units, long_name="value the oscillation decays to"),
            "spectral_frequency": _da(f0, units=hz, long_name="frequency of the spectrum peak"),
            "relative_residual": _da(float(np.sqrt(np.mean(resid**2))) / max(amp, 1e-300), units="1",
                                     long_name="RMS fit residual / amplitude"),
        },
        attrs={"t_start": float(t[0]), "t_end": float(t[-1]), "n_points": int(t.size)},
    )


def oscillation_frequency(ds: xr.Dataset, variable: str | None = None, s: float | Sequence[float] | None = None, *,
                          start: float | None = None, end: float | None = None) -> xr.Dataset:
    """Dominant oscillation frequency of chosen nodes of a run.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.
    variable : str, optional
        The node variable to analyse (``"x"``, ``"z"``, ``"y"``, ``"vz"``, ...);
        by default the position component that varies most over the window
        (``y`` for an out-of-plane swing).
    s : float or sequence of float, optional
        Arc length(s) of the nodes (the nearest nodes are taken); by default
        the node whose ``variable`` varies most over the window.
    start, end : float, optional
        Fit window (times).

    Returns
    -------
    xarray.Dataset
        The variables of :func:`fit_damped_sinusoid`, over the dimension ``s``
        of the chosen nodes; attribute ``variable``.

    Examples
    --------
    ``ringing`` is a hanging chain started along its first natural mode (see the
    top of the API reference); it swings at that mode's damped frequency:

    >>> f = analysis.oscillation_frequency(ringing, "x")
    >>> predicted = float(cat.modes(ring, count=1).damped_frequency[0])
    >>> bool(abs(float(f.frequency[0]) / predicted - 1) < 1e-3)
    True
    """
    require_run(ds, "oscillation_frequency")
    times = _window(ds["time"], start, end)["time"].values
    if variable is None:
        spreads = {c: float(ds[c].sel(time=times).std("time").max()) for c in components(dimension_of(ds))}
        variable = max(spreads, key=spreads.get)
    da = ds[variable]
    if s is None:
        spread = da.sel(time=times).std("time")
        nodes = [float(ds["s"].values[int(spread.argmax("s"))])]
    else:
        nodes = [float(v) for v in np.atleast_1d(s)]
    fits = [fit_damped_sinusoid(da.sel(s=v, method="nearest"), start=start, end=end) for v in nodes]
    out = xr.concat(fits, dim=ds["s"].sel(s=nodes, method="nearest"))
    out.attrs["variable"] = variable
    return out


# ---------------------------------------------------------------------- energy and forces
def energy_budget(ds: xr.Dataset) -> xr.Dataset:
    """The energy terms of a run, their total and the balance error.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.

    Returns
    -------
    xarray.Dataset
        Over ``time``: ``kinetic``, ``elastic``, ``gravitational``,
        ``dissipated``, ``work`` (J, as on file); ``total`` =
        K + E + G + D - W (constant for an exact integration);
        ``balance_error`` = total - total(t0) (J) and
        ``relative_balance_error`` = balance_error / energy scale. The energy
        scale (attribute ``energy_scale``, J) is the largest of
        ``|K|, |E|, |G - G(t0)|, |D|, |W|`` over the run: every term the
        error could hide in, independent of the arbitrary zero of G.
        Attribute ``max_relative_balance_error``.

    Examples
    --------
    >>> eb = analysis.energy_budget(ds)
    >>> list(eb.data_vars)[:5]
    ['kinetic', 'elastic', 'gravitational', 'dissipated', 'work']
    >>> bool(eb.attrs["max_relative_balance_error"] < 1e-4)
    True
    """
    require_run(ds, "energy_budget")
    out = xr.Dataset({k: ds[k] for k in ENERGY_TERMS})
    total = ds["kinetic"] + ds["elastic"] + ds["gravitational"] + ds["dissipated"] - ds["work"]
    out["total"] = total.assign_attrs(units="J", long_name="total energy K + E + G + D - W")
    err = total - total.isel(time=0)
    out["balance_error"] = err.assign_attrs(units="J", long_name="energy balance error total - total(t0)")
    G = ds["gravitational"] - ds["gravitational"].isel(time=0)
    terms = [abs(ds["kinetic"]), abs(ds["elastic"]), abs(G), abs(ds["dissipated"]), abs(ds["work"])]
    scale = float(max(float(v.max()) for v in terms))
    rel = err / scale if scale > 0 else err * 0.0
    out["relative_balance_error"] = rel.assign_attrs(units="1", long_name="energy balance error / energy scale")
    out.attrs.update(energy_scale=scale, max_relative_balance_error=float(abs(rel).max()))
    return out


def end_forces(ds: xr.Dataset) -> xr.Dataset:
    """Forces on the string at both ends over time, with their magnitudes.

    Returns
    -------
    xarray.Dataset
        ``force_a_<c>``, ``force_b_<c>`` (N, as on file) and
        ``force_a_magnitude``, ``force_b_magnitude`` (N).

    Examples
    --------
    At rest the two supports carry the weight ``w l`` (= 1 here) between them:

    >>> f = analysis.end_forces(ds).isel(time=-1)
    >>> round(float(f.force_a_z + f.force_b_z), 6), f.force_a_magnitude.attrs["units"]
    (1.0, 'N')
    """
    require_run(ds, "end_forces")
    names = components(dimension_of(ds))
    out = xr.Dataset()
    for end in ("a", "b"):
        for c in names:
            out[f"force_{end}_{c}"] = ds[f"force_{end}_{c}"]
        mag = np.sqrt(sum(ds[f"force_{end}_{c}"] ** 2 for c in names))
        where = "s = 0" if end == "a" else "s = l"
        out[f"force_{end}_magnitude"] = mag.assign_attrs(
            units="N", long_name=f"magnitude of the force on the string at end {end} ({where})")
    return out


def peak_tension(ds: xr.Dataset) -> xr.DataArray:
    """Largest nodal tension of a run, with where (``s``) and when (``time``).

    Returns
    -------
    xarray.DataArray
        0-d, units of ``tension``, with scalar coordinates ``s`` and ``time``
        of the peak.

    Examples
    --------
    >>> peak = analysis.peak_tension(ds)
    >>> peak.attrs["units"], bool(peak >= ds.tension.isel(time=-1).max())
    ('N', True)
    """
    require_run(ds, "peak_tension")
    ten = ds["tension"]
    idx = ten.fillna(-np.inf).argmax(dim=["time", "s"])
    return ten.isel(idx).load().assign_attrs(long_name="peak nodal tension")


def sag(ds: xr.Dataset) -> xr.DataArray:
    """Depth of the lowest node below the lower end, ``min(z_a, z_b) - min_s z``.

    Works on run files (the last output time) and static files alike.

    Returns
    -------
    xarray.DataArray
        0-d, in m.

    Examples
    --------
    The settled run sags as deep as its closed-form static shape, to the
    discretisation error:

    >>> from catenaria.output import static_dataset
    >>> static = static_dataset(cat.solve_static(case), case)
    >>> bool(abs(analysis.sag(ds) - analysis.sag(static)) < 5e-3 * case.string.length)  # N = 10
    True
    """
    z = ds["z"].isel(time=-1, drop=True) if "time" in ds["z"].dims else ds["z"]
    depth = np.minimum(z.isel(s=0, drop=True), z.isel(s=-1, drop=True)) - z.min("s")
    return depth.assign_attrs(units="m", long_name="sag: depth of the lowest node below the lower end")


def relaxation_metrics(ds: xr.Dataset, *, tolerance: float | None = None,
                       static: str | StaticSolution = "discrete", variable: str | None = None,
                       s: float | Sequence[float] | None = None) -> xr.Dataset:
    """The scalar relaxation figures of one run, for reports and sweeps.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file.
    tolerance : float, optional
        Settle tolerance on the largest node distance to static (m);
        default ``1e-6 l``.
    static : {"discrete", "closed_form"} or StaticSolution
        Reference of the distance (see :func:`static_limit`).
    variable, s
        Node variable and node(s) of the frequency fit
        (see :func:`oscillation_frequency`); the first node is reported.

    Returns
    -------
    xarray.Dataset
        Scalars: ``settle_time``; ``final_max_distance``, ``final_rms_distance``;
        ``kinetic_decay_rate`` (+ ``_uncertainty``), ``distance_decay_rate``
        (+ ``_uncertainty``); ``frequency`` (+ ``_uncertainty``);
        ``max_relative_balance_error``; ``peak_tension``. A figure that cannot
        be had (no static equilibrium, no oscillation: an overdamped creep
        with fitted damping rate >= 2 pi f) is NaN and its reason is in the
        attribute ``notes``.

    Examples
    --------
    >>> m = analysis.relaxation_metrics(ds)
    >>> m.settle_time.attrs["units"], bool(m.settle_time < ds.time[-1])
    ('s', True)
    >>> bool(m.distance_decay_rate > 0)
    True
    """
    from .errors import CatenariaError

    require_run(ds, "relaxation_metrics")
    case = case_of(ds)
    tol = DEFAULT_SETTLE_RTOL * case.string.length if tolerance is None else float(tolerance)
    tu = _time_units(ds)
    nan = math.nan
    notes: list[str] = []
    out = xr.Dataset()
    try:
        dist = distance_to_static(ds, static)
        out["settle_time"] = settle_time(dist["max_distance"], tol)
        out["final_max_distance"] = dist["max_distance"].isel(time=-1, drop=True)
        out["final_rms_distance"] = dist["rms_distance"].isel(time=-1, drop=True)
        out.attrs["static_method"] = dist.attrs["static_method"]
    except CatenariaError as err:
        notes.append(f"no static limit: {err}")
        dist = None
        out["settle_time"] = _da(nan, units=tu, long_name="settle time of the distance to static", tolerance=tol)
        out["final_max_distance"] = _da(nan, units="m", long_name="largest node distance to the static limit")
        out["final_rms_distance"] = _da(nan, units="m", long_name="RMS node distance to the static limit")

    def rate(key: str, series: xr.DataArray | None) -> None:
        try:
            if series is None:
                raise ValueError("no series")
            fit = decay_rate(series)
            out[f"{key}_decay_rate"] = fit["rate"]
            out[f"{key}_decay_rate_uncertainty"] = fit["rate_uncertainty"]
        except ValueError as err:
            notes.append(f"{key} decay rate: {err}")
            out[f"{key}_decay_rate"] = _da(nan, units=f"{tu}-1", long_name=f"decay rate of {key}")
            out[f"{key}_decay_rate_uncertainty"] = _da(nan, units=f"{tu}-1", long_name="standard uncertainty")

    rate("kinetic", ds["kinetic"])
    rate("distance", None if dist is None else dist["max_distance"])
    try:
        fr = oscillation_frequency(ds, variable, s).isel(s=0)
        f, gamma = float(fr["frequency"]), float(fr["damping_rate"])
        if gamma >= 2 * math.pi * f:
            # the amplitude falls by e^(2 pi) or more in one "period": an
            # overdamped creep, whose fitted frequency means nothing
            raise ValueError(f"no oscillation (overdamped: fitted damping rate {gamma:.3g} s-1 >= 2 pi f = "
                             f"{2 * math.pi * f:.3g} s-1)")
        out["frequency"] = fr["frequency"].drop_vars("s")
        out["frequency_uncertainty"] = fr["frequency_uncertainty"].drop_vars("s")
        out["frequency"].attrs.update(node_s=float(fr["s"]), variable=str(fr.attrs["variable"]))
    except ValueError as err:
        notes.append(f"frequency: {err}")
        out["frequency"] = _da(nan, units="Hz", long_name="oscillation frequency")
        out["frequency_uncertainty"] = _da(nan, units="Hz", long_name="standard uncertainty of the frequency")
    eb = energy_budget(ds)
    out["max_relative_balance_error"] = _da(eb.attrs["max_relative_balance_error"], units="1",
                                            long_name="largest |energy balance error| / energy scale")
    pk = peak_tension(ds)
    out["peak_tension"] = pk.drop_vars(["s", "time"]).assign_attrs(peak_s=float(pk["s"]), peak_time=float(pk["time"]))
    out.attrs.update(tolerance=tol, notes="; ".join(notes))
    return out


# ---------------------------------------------------------------------- modes
def modal_amplitudes(ds: xr.Dataset, modes: xr.Dataset, *, velocity: bool = False) -> xr.DataArray:
    """Modal coordinates of a run: its displacement from the modes' static state projected on the shapes.

    ``q_k(t) = phi_k^T M (r(t) - r_static)`` with the mass-normalised shapes
    ``phi_k`` and node masses ``M`` of ``modes`` (:func:`catenaria.modes`), so
    that a run started along mode ``k`` has ``q_k = a / max|phi_k|`` and
    every other ``q`` zero to first order.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file on the same mesh as ``modes``.
    modes : xarray.Dataset
        The modes (:func:`catenaria.modes` or a MODES.nc file).
    velocity : bool
        Project the node velocities instead (``q_k'``).

    Returns
    -------
    xarray.DataArray
        Over ``(time, mode)``, units ``kg1/2 m`` (``kg1/2 m s-1``).

    Examples
    --------
    A run started along mode 1 moves along mode 1 only (to first order):

    >>> modes = cat.modes(ring, count=3)
    >>> q = analysis.modal_amplitudes(ringing, modes)
    >>> q.dims, q.attrs["units"]
    (('time', 'mode'), 'kg1/2 m')
    >>> int(abs(q).max("time").argmax("mode")) + 1
    1
    """
    from .modal import check_modes

    require_run(ds, "modal_amplitudes")
    names = components(dimension_of(ds))
    if check_modes(modes, "modal_amplitudes: the modes") != len(names):  # x and z exist in both: no silent mix
        raise CaseError(f"modal_amplitudes: {5 - len(names)}-D modes for a {len(names)}-D run; compute the modes "
                        "of the run's own case")
    if ds.sizes["s"] != modes.sizes["s"] or not np.allclose(ds["s"].values, modes["s"].values, rtol=0,
                                                                atol=1e-12 * float(ds["s"].values[-1])):
        raise CaseError(f"modal_amplitudes: the run has {ds.sizes['s']} nodes, the modes {modes.sizes['s']}; "
                        "compute the modes of the run's own case (same mesh.segments and spacing)")
    m = modes["node_mass"].values
    total = 0.0
    for c in names:
        if velocity:
            u = ds[f"v{c}"].values
        else:
            u = ds[c].values - modes[c].values[None, :]
        total = total + (u * m[None, :]) @ modes[f"shape_{c}"].values.T
    what = "velocity" if velocity else "displacement"
    return _da(total, ("time", "mode"), {"time": ds["time"], "mode": modes["mode"]},
               units="kg1/2 m s-1" if velocity else "kg1/2 m",
               long_name=f"modal coordinate: {what} from the static state projected on the mass-normalised shape")


def modal_fit(ds: xr.Dataset, modes: xr.Dataset, mode: int | Sequence[int] | None = None, *,
              start: float | None = None, end: float | None = None) -> xr.Dataset:
    """Measured frequency and decay of modal coordinates against the predicted ones.

    Each modal coordinate (:func:`modal_amplitudes`) is fitted by
    :func:`fit_damped_sinusoid`; the prediction is the modes' damped
    frequency and decay rate.

    Parameters
    ----------
    mode : int or sequence of int, optional
        Mode numbers; default the mode with the largest amplitude in the run.
    start, end : float, optional
        Fit window (times).

    Returns
    -------
    xarray.Dataset
        Over ``mode``: ``measured_frequency``, ``predicted_frequency`` (Hz),
        ``measured_decay_rate``, ``predicted_decay_rate`` (s-1), their
        uncertainties and relative errors, ``amplitude`` (of the modal coordinate).

    Examples
    --------
    >>> fit = analysis.modal_fit(ringing, cat.modes(ring, count=3), 1)
    >>> bool(abs(fit.frequency_error.sel(mode=1)) < 1e-3), bool(abs(fit.decay_rate_error.sel(mode=1)) < 1e-2)
    (True, True)
    """
    q = modal_amplitudes(ds, modes)
    if mode is None:
        numbers = [int(q["mode"].values[int(np.argmax(np.abs(q.values).max(axis=0)))])]
    else:
        numbers = [int(k) for k in np.atleast_1d(mode)]
    missing = [k for k in numbers if k not in modes["mode"].values]
    if missing:
        raise CaseError(f"modal_fit: mode(s) {missing} not among the modes given (1..{modes.sizes['mode']})")
    fits = [fit_damped_sinusoid(q.sel(mode=k).assign_attrs(long_name=f"modal coordinate {k}"), start=start, end=end)
            for k in numbers]
    fit = xr.concat(fits, dim=modes["mode"].sel(mode=numbers))
    sel = modes.sel(mode=numbers)
    out = xr.Dataset()
    out["measured_frequency"] = fit["frequency"]
    out["measured_frequency_uncertainty"] = fit["frequency_uncertainty"]
    out["predicted_frequency"] = sel["damped_frequency"]
    out["measured_decay_rate"] = fit["damping_rate"]
    out["measured_decay_rate_uncertainty"] = fit["damping_rate_uncertainty"]
    out["predicted_decay_rate"] = sel["decay_rate"]
    out["frequency_error"] = _da(fit["frequency"].values / sel["damped_frequency"].values - 1, "mode",
                                 {"mode": out["mode"]}, units="1", long_name="measured / predicted frequency - 1")
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = fit["damping_rate"].values / sel["decay_rate"].values - 1
    out["decay_rate_error"] = _da(rel, "mode", {"mode": out["mode"]}, units="1",
                                  long_name="measured / predicted decay rate - 1")
    out["amplitude"] = fit["amplitude"]
    out["relative_residual"] = fit["relative_residual"]
    return out
