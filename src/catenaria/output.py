"""CF-conforming netCDF output: static files and streamed run files.

Two kinds of file share one layout, defined once in :mod:`catenaria.schema`
(see also ``docs/architecture.md``):

* **static** files hold one equilibrium (:func:`write_static`), built with
  xarray (:func:`static_dataset`);
* **run** files hold a time history, streamed record by record with
  :class:`RunWriter`, built directly on :class:`netCDF4.Dataset` so memory
  does not grow with run length.

Every variable and coordinate carries ``units`` and ``long_name``; the global
attribute ``case`` holds the full resolved case as TOML text, so every file
says exactly how it was made and can be rerun (:func:`read_last_state`).
Every reader goes through :func:`open_output`, which checks the file against
the schema (:func:`validate`) and says what is missing or damaged.

Safety rules
------------
* An existing output file is never silently overwritten: :class:`CaseError`
  unless ``overwrite=True`` (checked before any work).
* Files are written under a temporary name in the destination directory
  (``.NAME.partial``) and moved into place with :func:`os.replace` when
  closed, whatever the run status, so an interrupted or failed run still
  leaves the final path readable with everything up to the last completed
  output time. A run killed outright (``kill -9``) leaves the ``.partial``,
  readable up to its last flush: records are buffered and written as one
  slab per variable followed at once by a flush, so the file on disk is
  consistent between flushes.
* Before each flush the writer checks that the records fit (free disk
  space and the process's file-size limit, ``ulimit -f``); if they do not,
  it stops with :class:`OutputError` and the file keeps everything flushed
  before.
"""

from __future__ import annotations

import contextvars
import datetime as _dt
import math
import os
import resource
import shutil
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

from . import schema
from .case import Case
from .physics.ends import configuration, ends_from_case
from .physics.models import MODELS, model_of
from .errors import CaseError, OutputError
from .paths import PARTIAL_SUFFIX, check_writable, input_file, partial_path
from .schema import CONVENTIONS, STATUSES
from .statics.solution import StaticSolution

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
        "format_version": schema.FORMAT_VERSION,
    }


def _run_attrs(case: Case, method: str) -> dict[str, Any]:
    """The global attributes a run output starts with (``status = "running"``)."""
    attrs = _global_attrs(case, kind="run", configuration=configuration(*ends_from_case(case)), method=method)
    attrs.update(status="running", status_reason="", settled=0, settle_time=math.nan, events="")
    return attrs


def _finalize(tmp: Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as err:
        raise OutputError(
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


def _stacked(recs: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Each key's values of run records (all checked to their shapes) as one array, time first."""
    # np.array of the list: the same values as np.stack, ~2x (arrays) to 10x (scalars) faster
    return {key: np.array([r[key] for r in recs]) for key in recs[0] if key != "time"}


def _record_value(var: schema.Variable, value: Any, dimension: int) -> np.ndarray:
    """The part of a state value (a run record or a StaticSolution attribute) that ``var`` stores."""
    arr = np.asarray(value, dtype=float)
    return arr[..., var.index(dimension)] if var.component is not None else arr


# ---------------------------------------------------------------------- statics
def _static_value(solution: Any, var: schema.Variable) -> Any:
    """A static variable's value: the solution's attribute, else its ``extra`` entry, else NaN where that is allowed."""
    if hasattr(solution, var.key):
        return getattr(solution, var.key)
    if var.key in solution.extra or not var.nan_ok:
        return solution.extra[var.key]
    return math.nan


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
        The static variables of :mod:`catenaria.schema` (coordinates ``s``
        and ``s_mid``; ``x``, (``y``,) ``z``, ``stretch``, ``tension``,
        ``segment_stretch``, ``segment_tension``, scalars ``theta``, ``mu``,
        ``force_a_*``, ``force_b_*``); global attributes with
        ``kind = "static"``.
    """
    n_nodes = np.asarray(solution.s).shape[0]
    position = np.asarray(solution.position, dtype=float)
    dim = position.shape[1] if position.ndim == 2 else -1
    components(dim)  # 2 or 3
    sizes = {"s": n_nodes, "s_mid": n_nodes - 1}
    data_vars: dict[str, Any] = {}
    coords: dict[str, Any] = {}
    for var in schema.variables("static", dim):
        raw = np.asarray(_static_value(solution, var), dtype=float)
        expected = tuple(sizes[d] for d in var.dims) + ((dim,) if var.component is not None else ())
        if var.component is not None and not var.dims:
            raw = raw.reshape(-1)  # an end force, whatever its array shape
        if var.nan_ok and raw.shape == () and np.isnan(raw):  # a per-node variable no solver of this case gives
            raw = np.full(expected, np.nan)
        if raw.shape != expected:
            raise ValueError(f"{var.key} has shape {raw.shape}, expected {expected}")
        value = _record_value(var, raw, dim)
        entry = (var.dims, value if var.dims else float(value), var.attrs())
        (coords if var.coordinate else data_vars)[var.name] = entry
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
    except (OSError, RuntimeError) as err:  # netCDF4 reports HDF5 write failures as RuntimeError
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write output {str(path)!r}: {err}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _finalize(tmp, path)
    return path


def _room(directory: Path, current_size: int) -> float:
    """Bytes that may still be added to a file of ``current_size`` in ``directory``.

    The smaller of the free disk space (for an unprivileged user) and what
    the file-size limit of the process (``ulimit -f``) leaves.
    """
    room = float(shutil.disk_usage(directory).free)
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY:
        room = min(room, float(soft - current_size))
    return room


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
    The variables are those of :mod:`catenaria.schema` for run files.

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
    sync_every : int, optional
        Flush to disk every this many appends (default: the output times of
        one chunk of the node fields, at most 64; the buffer stays within
        about 1 MB per variable) ...
    sync_seconds : float, default 1.0
        ... and whenever this much wall time has passed since the last flush
        (what a ``kill -9`` can lose).
    method : str, default "ida"
        Recorded in the ``method`` attribute.

    Examples
    --------
    >>> with RunWriter("out.nc", case, s, 2) as w:  # doctest: +SKIP
    ...     for t, state in run():
    ...         w.append(t, state)
    ...     w.set_status("complete")
    """

    #: bytes kept free beyond the estimate of a flush (HDF5 metadata, attributes, chunk index growth)
    ROOM_MARGIN = 2**16
    #: the output times of one chunk are capped so that a chunk of every variable takes at most this
    #: share of the room there is when the file is created: under a tight file-size limit (or on a
    #: nearly full disk) the room is used in small allocations and no output time that fits is lost
    ROOM_SHARE_PER_CHUNK = 1 / 16

    def __init__(
        self,
        path: str | os.PathLike[str],
        case: Case,
        s: np.ndarray,
        dimension: int,
        overwrite: bool = False,
        *,
        sync_every: int | None = None,
        sync_seconds: float = 1.0,
        method: str = "ida",
    ) -> None:
        self.path = check_writable(path, overwrite)
        self.tmp_path = partial_path(self.path)
        s = self._start(s, dimension)
        self.sync_every = 1 if sync_every is None else max(1, int(sync_every))  # None: set by _define
        self.sync_seconds = float(sync_seconds)

        self.tmp_path.unlink(missing_ok=True)  # a stale leftover of a killed run
        try:
            self._nc = netCDF4.Dataset(self.tmp_path, mode="w", format="NETCDF4")
        except OSError as err:
            raise OutputError(f"cannot create output {str(self.path)!r}: {err}") from None
        try:
            self._define(case, s, method, sync_every_chunk=sync_every is None)
            # the netCDF variable handles (fixed size: one per variable of the layout)
            self._vars = {name: var for name, var in self._nc.variables.items()}
            for var in self._vars.values():
                var.set_auto_maskandscale(False)  # plain float64 arrays in, no masked-array detour
            self._nc.sync()
        except (OSError, RuntimeError) as err:  # a full disk while writing the header
            self._abandon()
            raise OutputError(f"cannot create output {str(self.path)!r}: {err}") from None
        except BaseException:
            self._abandon()
            raise
        self._last_sync = _time.monotonic()

    def _start(self, s: Any, dimension: int) -> np.ndarray:
        """The bookkeeping every writer shares (the file and the memory one); returns ``s`` checked."""
        self.dimension = int(dimension)
        self.components = components(self.dimension)
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 2:
            raise ValueError(f"s must be a 1-D array of at least 2 node positions, got shape {s.shape}")
        self.n_nodes = s.size
        self.status = "running"
        self._count = 0
        self._written = 0
        self._pending: list[dict[str, Any]] = []
        self._last_time = -math.inf
        self._closed = False
        self._broken: str | None = None  # why the file can take no more data
        self._synced_time = self._written_time = math.nan
        self._schema = [v for v in schema.variables("run", self.dimension)]
        self._sizes = {"s": self.n_nodes, "s_mid": self.n_nodes - 1}
        # what a record holds, worked out once rather than at every append: per state key (schema order)
        # its shape, and the shape of the NaN it defaults to if it may be missing (a NaN-able variable
        # no producer gives: a seabed's touchdown without a seabed), else None
        shapes: dict[str, tuple[int, ...]] = {}
        defaults: dict[str, tuple[int, ...]] = {}
        for v in self._schema:
            if v.coordinate:
                continue
            dims = tuple(self._sizes[d] for d in v.dims)
            shapes.setdefault(v.key, dims + ((self.dimension,) if v.component is not None else ()))
            if v.nan_ok and (not v.dims or v.component is None):
                defaults[v.key] = dims
        self._record_keys = [(key, shape, defaults.get(key)) for key, shape in shapes.items()]
        return s

    def _abandon(self) -> None:
        try:
            self._nc.close()
        except Exception:  # noqa: BLE001 - the file is being removed anyway
            pass
        self.tmp_path.unlink(missing_ok=True)

    # ------------------------------------------------------------ definition
    def _define(self, case: Case, s: np.ndarray, method: str, sync_every_chunk: bool = False) -> None:
        nc = self._nc
        n = self.n_nodes
        nc.createDimension("time", None)
        nc.createDimension("s", n)
        nc.createDimension("s_mid", n - 1)
        # about 1 MB per chunk, at most 64 output times (node fields) or 512 (time series); fewer when
        # the first chunk of every variable would take more than ROOM_SHARE_PER_CHUNK of the room
        ct, cs = int(min(64, max(1, 2**20 // (8 * n)))), 512
        node_bytes = sum(8 * math.prod(self._sizes[d] for d in v.dims) for v in self._schema
                         if not v.coordinate and v.dims)
        series = 1 + sum(1 for v in self._schema if not v.coordinate and not v.dims)  # and time itself
        try:
            room = self.ROOM_SHARE_PER_CHUNK * (_room(self.tmp_path.parent, self.tmp_path.stat().st_size)
                                                - self.ROOM_MARGIN)
        except OSError:
            room = math.inf
        if ct * node_bytes + 8 * cs * series > room:
            scale = max(room, 0.0) / (ct * node_bytes + 8 * cs * series)
            ct, cs = max(1, int(ct * scale)), max(1, int(cs * scale))
        self._chunks: dict[str, int] = {}  # records per chunk, for the room estimate
        for v in self._schema:
            dims = v.file_dims("run")
            if v.coordinate:
                chunks = (cs,) if dims == ("time",) else None
                fill: Any = False
            else:
                chunks = (ct, *(self._sizes[d] for d in v.dims)) if v.dims else (cs,)
                fill = np.nan
            var = nc.createVariable(v.name, "f8", dims, fill_value=fill, chunksizes=chunks)
            var.setncatts(v.attrs())
            if "time" in dims:
                self._chunks[v.name] = chunks[0] if chunks else 1
        if sync_every_chunk:
            # whole chunks at a flush: a flush costs a netCDF write per variable and rewrites the
            # chunks it touches (10 records a flush: ~25 % of a 4 s release's wall at N = 100)
            self.sync_every = ct
        nc["s"][:] = s
        nc["s_mid"][:] = 0.5 * (s[1:] + s[:-1])
        nc.setncatts(_run_attrs(case, method))

    # ------------------------------------------------------------ writing
    @property
    def count(self) -> int:
        """Number of output times written so far."""
        return self._count

    #: a state value as a record's array (:class:`MemoryRunWriter`: a copy)
    _record_array = staticmethod(np.asarray)

    def _check_state(self, t: float, state: Mapping[str, Any]) -> dict[str, Any]:
        missing = [key for key, _, default in self._record_keys if default is None and key not in state]
        if missing:
            raise ValueError(f"RunWriter.append: state is missing {', '.join(missing)}")
        out: dict[str, Any] = {}
        for key, shape, default in self._record_keys:
            if key not in state:  # a variable that may be NaN is NaN where no producer gives it
                arr = np.full(default, math.nan)
            elif not shape and isinstance(state[key], float):  # a float is its own record (no array: a dozen a record)
                out[key] = state[key]
                continue
            else:
                arr = self._record_array(state[key], dtype=float)
            if arr.shape != shape:
                raise ValueError(f"RunWriter.append: {key} has shape {arr.shape}, expected {shape}")
            out[key] = arr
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
            One value per ``key`` of the run variables of
            :mod:`catenaria.schema`: ``position``, ``velocity`` (N+1, dim);
            ``stretch``, ``tension`` (N+1); ``segment_stretch``,
            ``segment_tension`` (N); floats ``theta``, ``length_error``,
            ``gravity``, ``kinetic``, ``elastic``, ``gravitational``,
            ``dissipated``, ``work``; ``force_a``, ``force_b`` (dim). Other
            keys are ignored.

        Raises
        ------
        OutputError
            The records do not fit on the disk (or under the file-size
            limit); the file keeps everything flushed before.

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
        if self._broken:
            raise OutputError(self._broken)
        rec = self._check_state(t, state)
        # Records are buffered (at most sync_every of them) and written as one slab per
        # variable: a netCDF write per variable per record costs ~10 ms at N = 200.
        self._pending.append(rec)
        self._count += 1
        self._last_time = rec["time"]
        if len(self._pending) >= self.sync_every or _time.monotonic() - self._last_sync >= self.sync_seconds:
            self.sync()

    def _bytes_needed(self, i0: int, i1: int) -> int:
        """Bytes the records ``i0:i1`` add: HDF5 allocates a whole chunk at its first record."""
        total = 0
        for v in self._schema:
            per_chunk = self._chunks.get(v.name)
            if per_chunk is None:
                continue
            new_chunks = -(-i1 // per_chunk) - (-(-i0 // per_chunk))
            total += new_chunks * per_chunk * 8 * math.prod(self._sizes.get(d, 1) for d in v.dims)
        return total

    def _fail(self, reason: str, damaged: bool = False) -> None:
        """Stop taking data: drop the unwritten records and raise :class:`OutputError`.

        ``damaged``: the library failed in the middle of a write, so the file on disk
        may be unreadable (the room check before each flush exists to avoid this).
        """
        dropped = len(self._pending)
        self._count -= dropped
        self._pending = []
        synced = f"t = {self._synced_time:.6g}" if math.isfinite(self._synced_time) else "none yet"
        keeps = ("the file may be damaged after its last flush" if damaged
                 else "the file keeps every output time flushed before")
        self._broken = (
            f"output {str(self.path)!r}: {reason}; {keeps} (last flushed: {synced})"
            + (f"; {dropped} later output time(s) were not written" if dropped else "")
        )
        raise OutputError(self._broken)

    def _write_pending(self) -> None:
        if not self._pending or self._broken:
            return
        recs = self._pending
        i0 = self._written
        need = self._bytes_needed(i0, i0 + len(recs)) + self.ROOM_MARGIN
        try:
            room = _room(self.tmp_path.parent, self.tmp_path.stat().st_size)
        except OSError:
            room = math.inf
        if need <= room:
            self._write_records(recs, i0, rest=[])
            return
        # write the output times that fit (a chunk is allocated whole by its first record), drop the rest
        fits = max((k for k in range(len(recs)) if self._bytes_needed(i0, i0 + k) + self.ROOM_MARGIN <= room),
                   default=0)
        if fits:
            self._write_records(recs[:fits], i0, rest=recs[fits:])
            try:
                self._nc.sync()
                self._synced_time = self._written_time
            except (OSError, RuntimeError) as err:
                self._fail(f"flushing failed ({err})", damaged=True)
        next_one = self._bytes_needed(self._written, self._written + 1) + self.ROOM_MARGIN
        left = room - self._bytes_needed(i0, self._written)
        self._fail(f"no room for the next {len(recs) - fits} output time(s) ({next_one / 2**20:.2f} MiB needed "
                   f"for the next one, {max(left, 0) / 2**20:.2f} MiB left on the disk or under the file-size limit)")

    def _write_records(self, recs: list[dict[str, Any]], i0: int, rest: list[dict[str, Any]]) -> None:
        """Write ``recs`` as the records ``i0 ..`` (one slab per variable); the caller checked the room.

        ``rest`` is what stays pending, set with the records (a Ctrl-C held back until the end of
        the write is raised after it, and the records must not be written twice).
        """
        v = self._vars
        i1 = i0 + len(recs)
        stacked = _stacked(recs)
        try:
            with _DeferSignals():
                for var in self._schema:
                    if not var.coordinate:
                        v[var.name][i0:i1, ...] = _record_value(var, stacked[var.key], self.dimension)
                v["time"][i0:i1] = np.array([r["time"] for r in recs])  # last: the records are complete
                self._written = i1
                self._written_time = recs[-1]["time"]
                self._pending = rest
        except (OSError, RuntimeError) as err:  # netCDF4 reports HDF5 write failures as RuntimeError
            self._pending = recs
            self._fail(f"writing failed ({err})", damaged=True)

    def sync(self) -> None:
        """Write the buffered records and flush everything to disk."""
        if not self._closed and not self._broken:
            self._write_pending()
            try:
                self._nc.sync()
            except (OSError, RuntimeError) as err:
                self._fail(f"flushing failed ({err})", damaged=True)
            self._synced_time = self._written_time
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
        self._set({"status": status, "status_reason": str(reason)})
        self.sync()

    def _set(self, attrs: dict[str, Any]) -> None:
        try:
            self._nc.setncatts(attrs)
        except (OSError, RuntimeError) as err:
            if not self._broken:
                self._fail(f"writing attributes failed ({err})")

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
        self._set({k: _attr_value(k, v) for k, v in attrs.items()})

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
                try:
                    self._nc.close()
                except (OSError, RuntimeError) as err:
                    if not self._broken:
                        raise OutputError(f"output {str(self.path)!r}: closing failed ({err}); "
                                          f"the data is in {str(self.tmp_path)!r}") from None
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


def _as_read(value: Any) -> Any:
    """A global attribute as netCDF4 reads it back (what :func:`open_output` gives)."""
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        return value.astype(float) if value.size != 1 else np.float64(value.ravel()[0])
    if isinstance(value, (int, np.integer)):
        return np.int64(value)
    return np.float64(value)


class MemoryRunWriter(RunWriter):
    """A :class:`RunWriter` that keeps its records in memory: ``simulate(case, None)``.

    Takes the same records and attributes, checked the same way, and at the
    end gives the :class:`xarray.Dataset` that :func:`open_output` reads from
    a :class:`RunWriter`'s file of the same run (tested): a run kept in
    memory skips the file's header, flushes and read-back (~25 ms of a
    0.2 s release at N = 100). :meth:`save` writes the records to a file
    through a :class:`RunWriter` (an in-memory run that raises keeps its
    output that way).

    Parameters
    ----------
    case : Case
    s : array_like, shape (N+1,)
    dimension : {2, 3}
    method : str, default "ida"
    """

    def __init__(self, case: Case, s: Any, dimension: int, *, method: str = "ida") -> None:
        self.path = None
        self.case = case
        self.s = self._start(s, dimension)
        self.sync_every = self.sync_seconds = math.inf  # nothing to flush
        self._last_sync = _time.monotonic()
        self._attrs = _run_attrs(case, method)

    # the records are kept for the whole run: copies, so that no caller's array can change them later
    _record_array = staticmethod(np.array)

    def sync(self) -> None:
        """Nothing to flush: the records stay in memory."""

    def _set(self, attrs: dict[str, Any]) -> None:
        self._attrs.update(attrs)

    def close(self) -> None:
        """Mark the writer closed (a run still ``running`` is recorded as ``interrupted``; idempotent)."""
        if not self._closed and self.status == "running":
            self.set_status("interrupted", "the writer was closed before the run reported an end status")
        self._closed = True

    def dataset(self) -> xr.Dataset:
        """The records and attributes as :func:`open_output` reads them from the file of the same run."""
        recs, dim = self._pending, self.dimension
        time_var = schema.BY_NAME["time"]
        coords = {
            "s": ("s", self.s, schema.BY_NAME["s"].attrs()),
            "s_mid": ("s_mid", 0.5 * (self.s[1:] + self.s[:-1]), schema.BY_NAME["s_mid"].attrs()),
            "time": ("time", np.array([r["time"] for r in recs], dtype=float), {**time_var.attrs(), "units": "s"}),
        }
        stacked = _stacked(recs) if recs else {key: np.empty((0, *shape)) for key, shape, _ in self._record_keys}
        data = {var.name: (var.file_dims("run"), _record_value(var, stacked[var.key], dim), var.attrs())
                for var in self._schema if not var.coordinate}
        return xr.Dataset(data, coords, {k: _as_read(v) for k, v in self._attrs.items()})

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the records and attributes to a run file at ``path`` (through :class:`RunWriter`)."""
        attrs = dict(self._attrs)
        with RunWriter(path, self.case, self.s, self.dimension, method=str(attrs["method"])) as w:
            for rec in self._pending:
                w.append(rec["time"], rec)
            w.set_attrs(**{k: v for k, v in attrs.items()
                           if k not in {"status", "status_reason", "kind", "case", "Conventions"}})
            w.set_status(self.status, str(attrs["status_reason"]))
        return w.path


# ---------------------------------------------------------------------- reading
def _describe(kind: str, path: Path) -> str:
    return f"{kind} file {str(path)!r}"


def _names(names: list[str], at_most: int = 5) -> str:
    """``a, b, c`` or ``a, b, c and 4 more``: a message stays one readable line."""
    if len(names) <= at_most:
        return ", ".join(names)
    return f"{', '.join(names[:at_most])} and {len(names) - at_most} more"


def validate(ds: xr.Dataset, path: str | os.PathLike[str], kind: str | None = None) -> str:
    """Check that a dataset is a complete catenaria output of the right kind.

    Iterates over :mod:`catenaria.schema`: every variable the kind carries
    must be present with its dimensions, every global attribute with a valid
    value, and the file must not carry the variables of the other kind.

    Parameters
    ----------
    ds : xarray.Dataset
        Opened with ``decode_times=False``.
    path : path-like
        For the messages.
    kind : {"static", "run"}, optional
        The kind the caller needs; any kind if omitted.

    Returns
    -------
    str
        The file's kind.

    Raises
    ------
    CaseError
        One line naming everything that is missing or wrong.
    """
    path = Path(path)
    attrs = ds.attrs
    if attrs.get("kind") not in schema.KINDS or "case" not in attrs or "s" not in ds.variables:
        raise CaseError(
            f"output file {str(path)!r} is not a catenaria output (no 'kind'/'case' attributes or 's' coordinate)"
        )
    found = str(attrs["kind"])
    problems: list[str] = []
    for a in schema.attributes(found):
        if a.name not in attrs:
            problems.append(f"attribute {a.name!r} is missing")
        elif not a.check(attrs[a.name]):
            shown = repr(attrs[a.name])
            problems.append(f"attribute {a.name} = {shown[:40]} (expected {a.expected})")
    # the layout says which kind the file really is: only run files have a time dimension
    layout = "run" if "time" in ds.dims else "static"
    if layout != found:
        other_only = [v.name for v in schema.variables(layout) if found not in v.kinds and v.name in ds.variables]
        problems.append(
            f"attribute kind = {found!r}, but it has the layout of a {layout} file "
            + ("(a 'time' dimension" if layout == "run" else "(no 'time' dimension")
            + (f"; {layout}-file variable(s) {_names(other_only)})" if other_only else ")")
        )
    dimension = 3 if "y" in ds.variables else 2
    missing, wrong = [], []
    # only the variables of the file's own layout version; variables this reader does not know are ignored
    for v in schema.variables(layout, dimension, schema.file_version(attrs)):
        if v.name not in ds.variables:
            missing.append(v.name)
        elif tuple(ds[v.name].dims) != v.file_dims(layout):
            wrong.append(f"{v.name} has dims {tuple(ds[v.name].dims)}, expected {v.file_dims(layout)}")
        elif not np.issubdtype(ds[v.name].dtype, np.floating):
            wrong.append(f"{v.name} has type {ds[v.name].dtype}, expected floating point")
    if missing:
        problems.append("missing variable(s) " + _names(missing))
    problems.extend(wrong[:3] + ([f"{len(wrong) - 3} more variables with wrong dimensions or type"]
                                 if len(wrong) > 3 else []))
    if problems:
        raise CaseError(f"output file {str(path)!r} (kind = {found!r}) is damaged: " + "; ".join(problems))
    if kind is not None and found != kind:
        raise CaseError(f"{_describe(found, path)}: this command needs a {kind} file (kind = {kind!r})")
    return found


def open_output(path: str | os.PathLike[str], kind: str | None = None, *, what: str = "output file") -> xr.Dataset:
    """Open a catenaria netCDF output (static or run) with xarray, checked against the schema.

    Parameters
    ----------
    path : path-like
        The file.
    kind : {"static", "run"}, optional
        The kind the caller needs (any if omitted).
    what : str
        How the file was given, for the messages (``"--restart"``, ...).

    Returns
    -------
    xarray.Dataset
        Lazily loaded; close it (or use ``with``) when done. Times are plain
        seconds: the ``time`` coordinate is not decoded to dates and its
        ``units`` attribute reads ``"s"`` (the file stores the CF form, see
        :mod:`catenaria.schema`). A run file whose last records were never
        completed (a killed writer leaves NaN times) is cut to its
        complete records.

    Raises
    ------
    CaseError
        The file is missing, not a regular file, not netCDF, not a
        catenaria output, damaged (see :func:`validate`) or of another kind.

    Examples
    --------
    >>> cat.simulate(case, "sag.nc", overwrite=True, progress=False).status
    'settled'
    >>> with cat.open_output("sag.nc") as ds:
    ...     print(ds.attrs["kind"], ds.sizes["s"], ds.tension.attrs["units"])
    run 11 N
    """
    path = input_file(path, what)
    try:
        ds = xr.open_dataset(path, engine="netcdf4", decode_times=False, decode_timedelta=False)
    except Exception as err:  # netCDF4 raises OSError, xarray ValueError
        hint = ""
        if path.name.endswith(PARTIAL_SUFFIX):  # HDF5 locks a file while a writer has it open
            hint = "; if a run is still writing it, wait for that run to end or stop it"
        raise CaseError(f"{what} {str(path)!r} is not a readable netCDF file ({err}){hint}") from None
    try:
        validate(ds, path, kind)
        if "time" in ds.coords:
            t = np.asarray(ds["time"].values, dtype=float)
            good = np.isfinite(t)
            n = int(np.argmin(good)) if not good.all() else t.size  # complete records come first
            if n < t.size:
                ds = ds.isel(time=slice(0, n))
                ds.attrs["incomplete_records"] = t.size - n
            if n > 1 and not np.all(np.diff(t[:n]) > 0):
                raise CaseError(f"{what} {str(path)!r} is damaged: its times do not increase")
            ds["time"].attrs["units"] = "s"
    except BaseException:
        ds.close()
        raise
    return ds


def dimension_of(ds: xr.Dataset) -> int:
    """Number of vector components in an output dataset (3 if it has ``y``)."""
    return 3 if "y" in ds.variables else 2


def require_finite(ds: xr.Dataset, path: str | os.PathLike[str], what: str = "output file",
                   names: Any = None) -> None:
    """Check that the data of ``ds`` (e.g. one record) holds no NaN or infinity.

    Parameters
    ----------
    ds : xarray.Dataset
        An output, or a part of one (``ds.isel(time=-1)``).
    path : path-like
        For the message.
    what : str
        How the file was given.
    names : iterable of str, optional
        The variables to check (default: every schema variable in ``ds``
        that may not be NaN).

    Raises
    ------
    CaseError
        Naming the variables with non-finite values.
    """
    if names is None:
        names = [v.name for v in schema.VARIABLES if v.name in ds.variables and not v.nan_ok]
    bad = [n for n in names if not np.all(np.isfinite(np.asarray(ds[n].values, dtype=float)))]
    if bad:
        raise CaseError(f"{what} {str(path)!r} is damaged: non-finite (NaN or infinite) values in "
                        + _names(bad))


def read_last_state(path: str | os.PathLike[str], case: Case | None = None, *,
                    what: str = "output file") -> dict[str, Any]:
    """The last completed state of an output, for restarts and ``initial.shape = "file"``.

    Parameters
    ----------
    path : path-like
        A run file (last output time) or a static file (the equilibrium, at
        rest, time 0).
    case : Case, optional
        The case that will start from this state: the state must have its
        number of nodes and components and, for the redistribution model,
        its wire length (an elastic file is stretched, so it is refused
        here as bad input rather than failing in the solver).
    what : str
        How the file was given (``"--restart"``, ``"initial.file"``), for
        the messages.

    Returns
    -------
    dict
        One entry per ``restart`` variable of :mod:`catenaria.schema`
        (``position`` and ``velocity`` (N+1, dim) arrays, ``s`` (N+1),
        floats ``theta``, ``time``, ``dissipated``, ``work``; a static file
        gives zero velocity, time and energies), and strings ``case`` (TOML
        text of the case that produced the file), ``kind``, ``model`` and
        ``status``.

    Raises
    ------
    CaseError
        Not a catenaria file, damaged, a run file without any output time,
        non-finite values in the last state, or a state that does not fit
        ``case``.
    """
    with open_output(path, what=what) as ds:
        dim = dimension_of(ds)
        kind = ds.attrs["kind"]
        if kind == "run":
            if ds.sizes.get("time", 0) == 0:
                raise CaseError(f"{what} {str(path)!r} holds no output time yet")
            last = ds.isel(time=-1).load()
        else:
            last = ds.load()
        wanted = [v for v in schema.VARIABLES if v.restart and v.in_dimension(dim)]
        require_finite(last, path, what, [v.name for v in wanted if v.name in last.variables])
        out: dict[str, Any] = {}
        for v in wanted:
            if v.name in last.variables:
                value = np.asarray(last[v.name].values, dtype=float)
            else:  # a static file: at rest, at time 0, nothing dissipated or done yet
                value = np.zeros(ds.sizes["s"]) if v.dims == ("s",) else np.zeros(())
            if v.component is not None:
                out.setdefault(v.key, [None] * dim)[v.index(dim)] = value
            else:
                out[v.key] = value if value.ndim else float(value)
        for key in ("position", "velocity"):
            out[key] = np.column_stack(out[key])
        out.update(case=str(ds.attrs["case"]), kind=kind, model=str(ds.attrs["model"]),
                   status=str(ds.attrs.get("status", "")))
    if case is not None:
        _check_fits(out, case, path, what)
    return out


def _check_fits(state: dict[str, Any], case: Case, path: str | os.PathLike[str], what: str) -> None:
    r = state["position"]
    nodes, dim = case.mesh.segments + 1, case.dimension
    if r.shape != (nodes, dim):
        raise CaseError(
            f"{what} {str(path)!r}: its state has {r.shape[0]} nodes in {r.shape[1]} dimensions; the case "
            f"needs mesh.segments + 1 = {nodes} nodes in {dim} (mesh.segments = {nodes - 1}); rejected"
        )
    if model_of(case).holds_length:
        l = case.string.length
        from .discretisation.shapes import polyline_length

        length = polyline_length(r)
        if abs(length - l) > 1e-9 * l:
            source = f" (the file is from the {state['model']} model)" if not MODELS[state["model"]].holds_length else ""
            raise CaseError(
                f"{what} {str(path)!r}: its length {length:.12g} differs from string.length = {l:.12g} by "
                f"{length - l:.3g}{source}; the redistribution wire keeps its length, so this state cannot "
                "start it (rejected)"
            )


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
    "PARTIAL_SUFFIX",
    "STATUSES",
    "RunWriter",
    "case_of",
    "check_writable",
    "components",
    "dimension_of",
    "open_output",
    "partial_path",
    "read_last_state",
    "require_finite",
    "set_command_line",
    "static_dataset",
    "validate",
    "write_static",
]
