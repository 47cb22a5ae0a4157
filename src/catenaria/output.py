"""CF-conforming netCDF output: static files and streamed run files.

Two kinds of file share one layout (see ``docs/architecture.md``):

* **static** files hold one equilibrium (:func:`write_static`), built with
  xarray (:func:`static_dataset`);
* **run** files hold a time history, streamed record by record with
  :class:`RunWriter`, built directly on :class:`netCDF4.Dataset` so memory
  does not grow with run length.

Every variable and coordinate carries ``units`` and ``long_name``; the global
attribute ``case`` holds the full resolved case as TOML text, so every file
says exactly how it was made and can be rerun (:func:`read_last_state`).

Safety rules
------------
* An existing output file is never silently overwritten: :class:`CaseError`
  unless ``overwrite=True`` (checked before any work).
* Files are written under a temporary name in the destination directory
  (``.NAME.partial``) and moved into place with :func:`os.replace` when
  closed, whatever the run status, so an interrupted or failed run still
  leaves the final path readable with everything up to the last completed
  output time.
"""

from __future__ import annotations

import contextvars
import datetime as _dt
import math
import os
import signal
import threading
import time as _time
from pathlib import Path
from typing import Any, Mapping

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import netCDF4
import numpy as np
import xarray as xr

from .case import Case
from .errors import CaseError
from .statics.solution import StaticSolution

CONVENTIONS = "CF-1.10"

#: Allowed values of the ``status`` global attribute of run files.
STATUSES = ("running", "complete", "settled", "interrupted", "failed", "event")

#: ``units`` and ``long_name`` of every variable and coordinate of the layout.
VARIABLE_ATTRS: dict[str, dict[str, str]] = {
    "s": {"units": "m", "long_name": "unstretched arc length at the nodes"},
    "s_mid": {"units": "m", "long_name": "unstretched arc length at the segment midpoints"},
    "time": {"units": "s", "long_name": "time", "standard_name": "time"},
    "x": {"units": "m", "long_name": "node position, x component (horizontal)"},
    "y": {"units": "m", "long_name": "node position, y component (horizontal)"},
    "z": {"units": "m", "long_name": "node position, z component (vertical, up)"},
    "vx": {"units": "m s-1", "long_name": "node velocity, x component"},
    "vy": {"units": "m s-1", "long_name": "node velocity, y component"},
    "vz": {"units": "m s-1", "long_name": "node velocity, z component"},
    "stretch": {"units": "1", "long_name": "stretch |r_s| at the nodes"},
    "tension": {"units": "N", "long_name": "effective tension SE (|r_s| - 1 - Theta) at the nodes"},
    "segment_stretch": {"units": "1", "long_name": "segment stretch (segment length / rest length)"},
    "segment_tension": {"units": "N", "long_name": "segment tension"},
    "theta": {"units": "1", "long_name": "uniform multiplier Theta (0 for the elastic string)"},
    "mu": {"units": "m-1", "long_name": "catenary parameter mu (both-ends-fixed family; NaN otherwise)"},
    "kinetic": {"units": "J", "long_name": "kinetic energy"},
    "elastic": {"units": "J", "long_name": "elastic (strain) energy"},
    "gravitational": {"units": "J", "long_name": "gravitational potential energy"},
    "dissipated": {"units": "J", "long_name": "energy dissipated by damping since the start"},
    "work": {"units": "J", "long_name": "work done on the string by supports and end forces since the start"},
    "length_error": {"units": "m", "long_name": "total length error sum(L) - l"},
    "gravity": {"units": "m s-2", "long_name": "gravitational acceleration g(t)"},
}
for _end, _where in (("a", "s = 0"), ("b", "s = l")):
    for _c in ("x", "y", "z"):
        VARIABLE_ATTRS[f"force_{_end}_{_c}"] = {
            "units": "N",
            "long_name": f"force on the string at end {_end} ({_where}), {_c} component",
        }
del _end, _where, _c

_SCALAR_KEYS = ("theta", "length_error", "gravity", "kinetic", "elastic",
                "gravitational", "dissipated", "work")
_NODE_KEYS = ("stretch", "tension")
_SEGMENT_KEYS = ("segment_stretch", "segment_tension")

_command_line: contextvars.ContextVar[str | None] = contextvars.ContextVar(
    "catenaria_command_line", default=None
)


# ---------------------------------------------------------------------- helpers
def components(dimension: int) -> tuple[str, ...]:
    """Names of the vector components: ``("x", "z")`` or ``("x", "y", "z")``.

    Parameters
    ----------
    dimension : int
        2 (planar, ``(x, z)``) or 3 (``(x, y, z)``).
    """
    if dimension == 2:
        return ("x", "z")
    if dimension == 3:
        return ("x", "y", "z")
    raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")


def set_command_line(text: str | None) -> None:
    """Record the command line written into the ``history`` attribute of new files.

    The CLI calls this once; library use leaves it unset and files say
    ``written by catenaria``.
    """
    _command_line.set(text)


def _history() -> str:
    stamp = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    command = _command_line.get() or "written by catenaria"
    return f"{stamp}: {command}"


def configuration_of(case: Case) -> str:
    """The configuration family of a case (:func:`catenaria.physics.ends.configuration`)."""
    from .physics.ends import configuration, ends_from_case

    return configuration(*ends_from_case(case))


def _global_attrs(case: Case, *, kind: str, configuration: str, method: str) -> dict[str, Any]:
    from . import __version__

    return {
        "Conventions": CONVENTIONS,
        "title": case.title,
        "source": f"catenaria {__version__}",
        "history": _history(),
        "case": case.to_toml(),
        "model": case.string.model,
        "configuration": configuration,
        "method": method,
        "kind": kind,
    }


def partial_path(path: str | os.PathLike[str]) -> Path:
    """The temporary name a file is written under before it is moved to ``path``."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial")


def check_writable(path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Check, before any work, that an output may be written to ``path``.

    Parameters
    ----------
    path : path-like
        The output file.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    CaseError
        ``path`` exists and ``overwrite`` is false, is a directory, or its
        directory does not exist.
    """
    path = Path(path)
    if path.is_dir():
        raise CaseError(f"output {str(path)!r} is a directory; give a file name such as OUT.nc")
    if path.exists() and not overwrite:
        raise CaseError(
            f"output file {str(path)!r} already exists; refusing to overwrite it "
            "(pass --overwrite / overwrite=True to replace it)"
        )
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise CaseError(f"output {str(path)!r}: directory {str(parent)!r} does not exist")
    return path


def _finalize(tmp: Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as err:
        raise CaseError(
            f"could not move {str(tmp)!r} to {str(path)!r} ({err.strerror}); the data is in {str(tmp)!r}"
        ) from None


def _attr_value(name: str, value: Any) -> Any:
    """Convert a Python value into something netCDF can store as an attribute."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (str, int, float, np.integer, np.floating)):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.asarray(value, dtype=object).ravel()) if isinstance(value, np.ndarray) else list(value)
        if all(isinstance(v, str) for v in items):
            return "\n".join(items)
        return np.asarray(items, dtype=float)
    raise TypeError(f"attribute {name!r}: cannot store a value of type {type(value).__name__}")


# ---------------------------------------------------------------------- statics
def static_dataset(solution: StaticSolution, case: Case) -> xr.Dataset:
    """A static equilibrium as a CF-conforming :class:`xarray.Dataset`.

    Parameters
    ----------
    solution : StaticSolution
        The equilibrium (closed form or discrete).
    case : Case
        The case it solves; recorded in full in the ``case`` attribute.

    Returns
    -------
    xarray.Dataset
        Coordinates ``s`` and ``s_mid``; variables ``x``, (``y``,) ``z``,
        ``stretch``, ``tension``, ``segment_stretch``, ``segment_tension``,
        scalars ``theta``, ``mu``, ``force_a_*``, ``force_b_*``; global
        attributes with ``kind = "static"``.
    """
    s = np.asarray(solution.s, dtype=float)
    n_nodes = s.shape[0]
    position = np.asarray(solution.position, dtype=float)
    dim = position.shape[1] if position.ndim == 2 else -1
    names = components(dim)
    if position.shape != (n_nodes, dim):
        raise ValueError(f"position has shape {position.shape}, expected ({n_nodes}, 2 or 3)")

    def attrs(name: str) -> dict[str, str]:
        return dict(VARIABLE_ATTRS[name])

    data_vars: dict[str, Any] = {}
    for k, c in enumerate(names):
        data_vars[c] = ("s", position[:, k], attrs(c))
    for key in _NODE_KEYS:
        data_vars[key] = ("s", np.asarray(getattr(solution, key), dtype=float), attrs(key))
    for key in _SEGMENT_KEYS:
        data_vars[key] = ("s_mid", np.asarray(getattr(solution, key), dtype=float), attrs(key))
    data_vars["theta"] = ((), float(solution.theta), attrs("theta"))
    data_vars["mu"] = ((), float(solution.mu), attrs("mu"))
    for end in ("a", "b"):
        force = np.asarray(getattr(solution, f"force_{end}"), dtype=float).reshape(-1)
        if force.shape != (dim,):
            raise ValueError(f"force_{end} has shape {force.shape}, expected ({dim},)")
        for k, c in enumerate(names):
            data_vars[f"force_{end}_{c}"] = ((), float(force[k]), attrs(f"force_{end}_{c}"))

    coords = {
        "s": ("s", s, attrs("s")),
        "s_mid": ("s_mid", np.asarray(solution.s_mid, dtype=float), attrs("s_mid")),
    }
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs = _global_attrs(
        case, kind="static", configuration=solution.configuration, method=solution.method
    )
    return ds


def write_static(
    solution: StaticSolution,
    case: Case,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
) -> Path:
    """Write a static equilibrium to a netCDF file.

    Parameters
    ----------
    solution : StaticSolution
        The equilibrium.
    case : Case
        The case it solves.
    path : path-like
        Output file (netCDF4).
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    CaseError
        The file exists (and ``overwrite`` is false) or cannot be written.
    """
    path = check_writable(path, overwrite)
    ds = static_dataset(solution, case)
    encoding = {name: {"_FillValue": None} for name in ds.coords}
    tmp = partial_path(path)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise CaseError(f"cannot write output {str(path)!r}: {err}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _finalize(tmp, path)
    return path


# ---------------------------------------------------------------------- runs
class _DeferSignals:
    """Hold back Ctrl-C (and a Python-level SIGTERM handler) while one record is written.

    Keeps every record whole: an interrupt never leaves a half-written
    output time. A signal that arrives meanwhile is delivered, to the
    handler that was installed before, as soon as the record is complete.
    Only signals whose current handler is a Python callable are deferred
    (the default SIGINT handler raises :class:`KeyboardInterrupt`); only
    effective in the main thread, where Python delivers signals.
    """

    SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM") if hasattr(signal, name))

    def __enter__(self) -> "_DeferSignals":
        self.received: list[tuple[int, Any]] = []
        self.old: dict[int, Any] = {}
        if threading.current_thread() is not threading.main_thread():
            return self
        for signum in self.SIGNALS:
            old = signal.getsignal(signum)
            if callable(old):
                try:
                    signal.signal(signum, self._handler)
                except (ValueError, OSError):  # pragma: no cover - exotic embedding
                    continue
                self.old[signum] = old
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        self.received.append((signum, frame))

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        for signum, old in self.old.items():
            signal.signal(signum, old)
        for signum, frame in self.received:
            self.old[signum](signum, frame)  # default_int_handler raises KeyboardInterrupt
        return False


class RunWriter:
    """Stream a dynamic run to a CF netCDF file, one output time at a time.

    Built directly on :class:`netCDF4.Dataset` with an unlimited ``time``
    dimension: nothing is accumulated in Python, so memory does not grow
    with run length. The file is written as ``.NAME.partial`` next to the
    destination and moved into place by :meth:`close` whatever the status.

    Parameters
    ----------
    path : path-like
        Destination file.
    case : Case
        The resolved case (recorded in the ``case`` attribute).
    s : array_like, shape (N+1,)
        Unstretched arc length at the nodes.
    dimension : {2, 3}
        Number of vector components, ``(x, z)`` or ``(x, y, z)``.
    overwrite : bool, default False
        Replace an existing file at ``path`` (only when :meth:`close` moves
        the new file into place); otherwise an existing file is a
        :class:`CaseError` raised here, before any work.
    sync_every : int, default 10
        Flush to disk every this many appends ...
    sync_seconds : float, default 5.0
        ... and whenever this much wall time has passed since the last flush.
    method : str, default "ida"
        Recorded in the ``method`` attribute.

    Examples
    --------
    >>> with RunWriter("out.nc", case, s, 2) as w:  # doctest: +SKIP
    ...     for t, state in run():
    ...         w.append(t, state)
    ...     w.set_status("complete")
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        case: Case,
        s: np.ndarray,
        dimension: int,
        overwrite: bool = False,
        *,
        sync_every: int = 10,
        sync_seconds: float = 5.0,
        method: str = "ida",
    ) -> None:
        self.path = check_writable(path, overwrite)
        self.tmp_path = partial_path(self.path)
        self.dimension = int(dimension)
        self.components = components(self.dimension)
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 2:
            raise ValueError(f"s must be a 1-D array of at least 2 node positions, got shape {s.shape}")
        self.n_nodes = s.size
        self.sync_every = max(1, int(sync_every))
        self.sync_seconds = float(sync_seconds)
        self.status = "running"
        self._count = 0
        self._written = 0
        self._pending: list[dict[str, Any]] = []
        self._since_sync = 0
        self._last_time = -math.inf
        self._closed = False

        self.tmp_path.unlink(missing_ok=True)  # a stale leftover of a killed run
        try:
            self._nc = netCDF4.Dataset(self.tmp_path, mode="w", format="NETCDF4")
        except OSError as err:
            raise CaseError(f"cannot create output {str(self.path)!r}: {err}") from None
        try:
            self._define(case, s, method)
        except BaseException:
            self._nc.close()
            self.tmp_path.unlink(missing_ok=True)
            raise
        # the netCDF variable handles (fixed size: one per variable of the layout)
        self._vars = {name: var for name, var in self._nc.variables.items()}
        for var in self._vars.values():
            var.set_auto_maskandscale(False)  # plain float64 arrays in, no masked-array detour
        self._nc.sync()
        self._last_sync = _time.monotonic()

    # ------------------------------------------------------------ definition
    def _define(self, case: Case, s: np.ndarray, method: str) -> None:
        nc = self._nc
        n = self.n_nodes
        nc.createDimension("time", None)
        nc.createDimension("s", n)
        nc.createDimension("s_mid", n - 1)

        def var(name: str, dims: tuple[str, ...], chunks: tuple[int, ...] | None, coord: bool = False) -> Any:
            v = nc.createVariable(
                name, "f8", dims, fill_value=False if coord else np.nan, chunksizes=chunks
            )
            v.setncatts(VARIABLE_ATTRS[name])
            return v

        var("s", ("s",), None, coord=True)[:] = s
        var("s_mid", ("s_mid",), None, coord=True)[:] = 0.5 * (s[1:] + s[:-1])
        var("time", ("time",), (512,), coord=True)
        # about 1 MB per chunk, at most 64 output times
        ct = int(min(64, max(1, 2**20 // (8 * n))))
        for c in self.components:
            var(c, ("time", "s"), (ct, n))
        for c in self.components:
            var(f"v{c}", ("time", "s"), (ct, n))
        for key in _NODE_KEYS:
            var(key, ("time", "s"), (ct, n))
        for key in _SEGMENT_KEYS:
            var(key, ("time", "s_mid"), (ct, n - 1))
        for key in _SCALAR_KEYS:
            var(key, ("time",), (512,))
        for end in ("a", "b"):
            for c in self.components:
                var(f"force_{end}_{c}", ("time",), (512,))

        attrs = _global_attrs(case, kind="run", configuration=configuration_of(case), method=method)
        attrs.update(status="running", status_reason="", settled=0, settle_time=math.nan, events="")
        nc.setncatts(attrs)

    # ------------------------------------------------------------ writing
    @property
    def count(self) -> int:
        """Number of output times written so far."""
        return self._count

    def _check_state(self, t: float, state: Mapping[str, Any]) -> dict[str, Any]:
        n, dim = self.n_nodes, self.dimension
        required = ("position", "velocity", *_NODE_KEYS, *_SEGMENT_KEYS, *_SCALAR_KEYS, "force_a", "force_b")
        missing = [k for k in required if k not in state]
        if missing:
            raise ValueError(f"RunWriter.append: state is missing {', '.join(missing)}")
        shapes = {"position": (n, dim), "velocity": (n, dim), "stretch": (n,), "tension": (n,),
                  "segment_stretch": (n - 1,), "segment_tension": (n - 1,),
                  "force_a": (dim,), "force_b": (dim,)}
        out: dict[str, Any] = {}
        for key, shape in shapes.items():
            arr = np.asarray(state[key], dtype=float)
            if arr.shape != shape:
                raise ValueError(f"RunWriter.append: {key} has shape {arr.shape}, expected {shape}")
            out[key] = arr
        for key in _SCALAR_KEYS:
            out[key] = float(state[key])
        t = float(t)
        if not math.isfinite(t) or t <= self._last_time:
            raise ValueError(
                f"RunWriter.append: time {t!r} must be finite and after the previous {self._last_time!r}"
            )
        out["time"] = t
        return out

    def append(self, t: float, state: Mapping[str, Any]) -> None:
        """Write one output time.

        Parameters
        ----------
        t : float
            Time; strictly increasing from append to append.
        state : mapping
            ``position``, ``velocity`` (N+1, dim); ``stretch``, ``tension``
            (N+1); ``segment_stretch``, ``segment_tension`` (N); floats
            ``theta``, ``length_error``, ``gravity``, ``kinetic``,
            ``elastic``, ``gravitational``, ``dissipated``, ``work``;
            ``force_a``, ``force_b`` (dim). Other keys are ignored.

        Notes
        -----
        The whole state is checked before anything is written, and Ctrl-C is
        held back until the record is complete, so a record is never half
        written. The file is flushed every ``sync_every`` appends and
        whenever ``sync_seconds`` of wall time have passed since the last
        flush.
        """
        if self._closed:
            raise RuntimeError("RunWriter.append: the writer is closed")
        rec = self._check_state(t, state)
        # Records are buffered (at most sync_every of them) and written as one slab per
        # variable: a netCDF write per variable per record costs ~10 ms at N = 200.
        self._pending.append(rec)
        self._count += 1
        self._last_time = rec["time"]
        if len(self._pending) >= self.sync_every or _time.monotonic() - self._last_sync >= self.sync_seconds:
            self.sync()

    def _write_pending(self) -> None:
        if not self._pending:
            return
        recs, v = self._pending, self._vars
        i0 = self._written
        i1 = i0 + len(recs)
        with _DeferSignals():
            pos = np.stack([r["position"] for r in recs])
            vel = np.stack([r["velocity"] for r in recs])
            fa = np.stack([r["force_a"] for r in recs])
            fb = np.stack([r["force_b"] for r in recs])
            for k, c in enumerate(self.components):
                v[c][i0:i1, :] = pos[:, :, k]
                v[f"v{c}"][i0:i1, :] = vel[:, :, k]
                v[f"force_a_{c}"][i0:i1] = fa[:, k]
                v[f"force_b_{c}"][i0:i1] = fb[:, k]
            for key in (*_NODE_KEYS, *_SEGMENT_KEYS):
                v[key][i0:i1, :] = np.stack([r[key] for r in recs])
            for key in _SCALAR_KEYS:
                v[key][i0:i1] = np.array([r[key] for r in recs])
            v["time"][i0:i1] = np.array([r["time"] for r in recs])  # last: the records are complete
            self._written = i1
            self._pending = []

    def sync(self) -> None:
        """Write the buffered records and flush everything to disk."""
        if not self._closed:
            self._write_pending()
            self._nc.sync()
            self._since_sync = 0
            self._last_sync = _time.monotonic()

    def set_status(self, status: str, reason: str = "") -> None:
        """Set the ``status`` and ``status_reason`` global attributes.

        Parameters
        ----------
        status : {"running", "complete", "settled", "interrupted", "failed", "event"}
        reason : str
            Free text, e.g. the exception message or the event name.
        """
        if status not in STATUSES:
            raise ValueError(f"status must be one of {', '.join(STATUSES)}; got {status!r}")
        if self._closed:
            raise RuntimeError("RunWriter.set_status: the writer is closed")
        self.status = status
        self._nc.setncatts({"status": status, "status_reason": str(reason)})
        self.sync()

    def set_attrs(self, **attrs: Any) -> None:
        """Set global attributes (solver statistics, ``settled``, ``settle_time``, ``events``, ...).

        Booleans are stored as 0/1, ``None`` as an empty string, lists of
        strings as newline-separated text, other sequences as float arrays.
        """
        if self._closed:
            raise RuntimeError("RunWriter.set_attrs: the writer is closed")
        reserved = {"status", "status_reason", "kind", "case", "Conventions"}
        bad = reserved & attrs.keys()
        if bad:
            raise ValueError(f"set_attrs: {', '.join(sorted(bad))} cannot be set this way")
        self._nc.setncatts({k: _attr_value(k, v) for k, v in attrs.items()})

    def close(self) -> Path:
        """Flush, close and move the file into place (idempotent).

        A run still marked ``running`` is recorded as ``interrupted``.

        Returns
        -------
        Path
            The final path.
        """
        if self._closed:
            return self.path
        try:
            if self.status == "running":
                self.set_status("interrupted", "the writer was closed before the run reported an end status")
        finally:
            try:
                self._write_pending()
            finally:
                self._closed = True
                self._nc.close()
            _finalize(self.tmp_path, self.path)
        return self.path

    # ------------------------------------------------------------ context manager
    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, exc_type: Any, exc: BaseException | None, tb: Any) -> bool:
        if exc is not None and not self._closed:
            from .errors import EventStop

            if isinstance(exc, KeyboardInterrupt):
                status, reason = "interrupted", str(exc) or "interrupted by the user (KeyboardInterrupt)"
            elif isinstance(exc, EventStop):
                status, reason = "event", str(exc)
            else:
                status, reason = "failed", str(exc) or type(exc).__name__
            try:
                self.set_status(status, reason)
            finally:
                self.close()
            return False
        self.close()
        return False

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"RunWriter({str(self.path)!r}, {self._count} times, status={self.status!r}, {state})"


# ---------------------------------------------------------------------- reading
def open_output(path: str | os.PathLike[str]) -> xr.Dataset:
    """Open a catenaria netCDF output (static or run) with xarray.

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    xarray.Dataset
        Lazily loaded; close it (or use ``with``) when done. Times are plain
        seconds (no datetime decoding).

    Raises
    ------
    CaseError
        The file is missing, is not netCDF, or is not a catenaria output.
    """
    path = Path(path)
    if not path.exists():
        raise CaseError(f"output file {str(path)!r} does not exist")
    if path.is_dir():
        raise CaseError(f"output file {str(path)!r} is a directory")
    try:
        ds = xr.open_dataset(path, engine="netcdf4", decode_times=False, decode_timedelta=False)
    except Exception as err:  # netCDF4 raises OSError, xarray ValueError
        raise CaseError(f"output file {str(path)!r} is not a readable netCDF file ({err})") from None
    if ds.attrs.get("kind") not in ("static", "run") or "case" not in ds.attrs or "s" not in ds.coords:
        ds.close()
        raise CaseError(
            f"output file {str(path)!r} is not a catenaria output (no 'kind'/'case' attributes or 's' coordinate)"
        )
    return ds


def dimension_of(ds: xr.Dataset) -> int:
    """Number of vector components in an output dataset (3 if it has ``y``)."""
    return 3 if "y" in ds.variables else 2


def read_last_state(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The last completed state of an output, for restarts and ``initial.shape = "file"``.

    Parameters
    ----------
    path : path-like
        A run file (last output time) or a static file (the equilibrium, at
        rest, time 0).

    Returns
    -------
    dict
        ``position`` and ``velocity`` (N+1, dim) arrays, ``s`` (N+1),
        floats ``theta``, ``time``, ``dissipated``, ``work``, strings
        ``case`` (TOML text of the case that produced the file), ``kind``
        and ``status``.

    Raises
    ------
    CaseError
        Not a catenaria file, or a run file without any output time.
    """
    with open_output(path) as ds:
        names = components(dimension_of(ds))
        kind = ds.attrs["kind"]
        if kind == "run":
            if ds.sizes.get("time", 0) == 0:
                raise CaseError(f"output file {str(path)!r} holds no output time yet")
            last = ds.isel(time=-1).load()
            position = np.column_stack([last[c].values for c in names])
            velocity = np.column_stack([last[f"v{c}"].values for c in names])
            t = float(last["time"])
            dissipated, work = float(last["dissipated"]), float(last["work"])
        else:
            last = ds.load()
            position = np.column_stack([last[c].values for c in names])
            velocity = np.zeros_like(position)
            t, dissipated, work = 0.0, 0.0, 0.0
        if not np.all(np.isfinite(position)):
            raise CaseError(f"output file {str(path)!r}: the last state holds non-finite positions")
        return {
            "position": position,
            "velocity": velocity,
            "s": np.asarray(ds["s"].values, dtype=float),
            "theta": float(last["theta"]),
            "time": t,
            "dissipated": dissipated,
            "work": work,
            "case": str(ds.attrs["case"]),
            "kind": kind,
            "status": str(ds.attrs.get("status", "")),
        }


def case_of(ds: xr.Dataset) -> Case:
    """The :class:`Case` recorded in an output's ``case`` attribute."""
    from .case import load_case

    try:
        data = tomllib.loads(str(ds.attrs["case"]))
    except (KeyError, tomllib.TOMLDecodeError) as err:
        raise CaseError(f"the output's 'case' attribute is missing or not TOML ({err})") from None
    return load_case(data)


__all__ = [
    "CONVENTIONS",
    "STATUSES",
    "VARIABLE_ATTRS",
    "RunWriter",
    "case_of",
    "check_writable",
    "components",
    "configuration_of",
    "dimension_of",
    "open_output",
    "partial_path",
    "read_last_state",
    "set_command_line",
    "static_dataset",
    "write_static",
]
