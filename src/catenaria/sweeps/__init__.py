"""Parameter sweeps on dask.distributed: one task per point, one dataset out, resumable.

``catenaria sweep SWEEP.toml -o DIR`` and :func:`sweep` validate every
point first (:mod:`.spec`), submit one task per point to a
``distributed.Client`` (a :class:`distributed.LocalCluster` of worker
processes by default, or any scheduler address), each task writing
``DIR/runs/<id>.nc`` and returning a small summary (:mod:`.task`), then
stack the summaries into ``DIR/sweep.nc`` and write ``DIR/summary.md``
and the metric figures (:mod:`.assemble`).

Fault tolerance is the scheduler's: a task whose worker dies is run again
on another worker (up to ``distributed.scheduler.allowed-failures``
times). A point that fails is a status, not an exception. Ctrl-C cancels
the tasks; the files of finished points stay, and ``resume=True``
(``--resume``) skips every point whose file is complete for the same case
and reruns the others.

Workers must see ``DIR`` at the same path (a shared file system) and have
catenaria installed.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import uuid
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import xarray as xr

from ..case import Case
from ..errors import CaseError
from .assemble import OK_STATUSES, combine, is_sweep_file, write_dataset, write_sweep_report
from .spec import SweepSpec, build_spec, load_sweep, point_id
from .task import is_done, run_point

__all__ = ["SweepSpec", "build_spec", "is_sweep_file", "load_sweep", "point_id", "run_sweep", "sweep",
           "write_sweep_report"]


def _prepare(out_dir: Path, resume: bool) -> Path:
    if out_dir.exists() and not out_dir.is_dir():
        raise CaseError(f"sweep output {str(out_dir)!r} is a file; give a directory")
    runs = out_dir / "runs"
    if not resume and ((out_dir / "sweep.nc").exists() or (runs.is_dir() and any(runs.glob("*.nc")))):
        raise CaseError(f"sweep output {str(out_dir)!r} holds an earlier sweep; pass --resume "
                        "(resume=True) to continue it, or choose another directory")
    from ..paths import make_directory

    return make_directory(runs, "sweep output")


def _local_client(workers: int | None):
    """A LocalCluster of single-threaded worker processes (the solver holds the GIL) and its client."""
    from distributed import Client, LocalCluster

    from .plugin import IgnoreInterrupt

    n = workers or os.cpu_count() or 1
    # a free port for the scheduler's HTTP server (several sweeps may share a machine; 8787 may be taken)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    client.register_plugin(IgnoreInterrupt())
    return client, cluster


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    client: Any = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = False,
    echo: Callable[[str], None] | None = None,
) -> xr.Dataset:
    """Run a validated sweep and write ``sweep.nc``, ``summary.md`` and the figures.

    Parameters
    ----------
    spec : SweepSpec
        From :func:`load_sweep` or :func:`build_spec`.
    out_dir : path-like
        The sweep directory (``runs/`` is made inside).
    client : distributed.Client, optional
        Run on this client (left open). Default: connect to ``scheduler``,
        or start a LocalCluster of ``workers`` processes (closed at the end).
    scheduler : str, optional
        Address of a running scheduler, e.g. ``tcp://10.0.0.5:8786``.
    workers : int, optional
        Worker processes of the LocalCluster (default: the CPU count).
    resume : bool
        Continue an earlier sweep in ``out_dir``: points whose file is
        complete (same case; status complete or settled) are not rerun.
    progress : bool
        A progress bar over the points.
    echo : callable, optional
        Where to print the dashboard address (default: not printed).

    Returns
    -------
    xarray.Dataset
        The combined dataset (also in ``out_dir/sweep.nc``).

    Raises
    ------
    CaseError
        ``out_dir`` holds an earlier sweep and ``resume`` is false.
    KeyboardInterrupt
        Ctrl-C: the tasks are cancelled, finished points stay on disk.
    """
    from distributed import Client, as_completed
    from tqdm.auto import tqdm

    from ..paths import check_directory

    out_dir = check_directory(out_dir, "sweep output").resolve()  # never '' for the current directory
    runs = _prepare(out_dir, resume)
    paths = [runs / f"{p.id}.nc" for p in spec.points]
    todo = [not (resume and is_done(path, p.case, spec.kind, spec.count)) for p, path in zip(spec.points, paths)]
    owned = []
    if client is None:
        if scheduler is not None:
            try:
                client = Client(scheduler)
            except (OSError, TimeoutError, ValueError, TypeError) as err:
                raise CaseError(f"--scheduler {scheduler!r}: cannot connect to a dask scheduler there "
                                f"({type(err).__name__}: {err})") from None
            owned = [client]
        else:
            client, cluster = _local_client(workers)
            owned = [client, cluster]
    records: list[xr.Dataset | None] = [None] * len(spec.points)
    counts = {"ok": 0, "failed": 0}
    try:
        link = getattr(client, "dashboard_link", None)
        if echo is not None and link and (scheduler is not None or importlib.util.find_spec("bokeh")):
            echo(f"dask dashboard: {link}")
        tag = uuid.uuid4().hex[:8]
        futures = {
            client.submit(run_point, p.case.to_toml(), str(path), spec.kind, rerun, spec.count,
                          key=f"catenaria-point-{p.id}-{tag}", pure=False): i
            for i, (p, path, rerun) in enumerate(zip(spec.points, paths, todo))
        }
        bar = tqdm(total=len(futures), unit="point", disable=not progress, smoothing=0,
                   desc=f"sweep ({sum(todo)} to run)")
        try:
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    rec = fut.result()
                except Exception as err:  # e.g. KilledWorker: the scheduler gave up on the point
                    rec = xr.Dataset({"status": xr.DataArray("failed"),
                                      "message": xr.DataArray(f"{type(err).__name__}: {err}")})
                records[i] = rec
                counts["ok" if str(rec["status"].values) in OK_STATUSES else "failed"] += 1
                # tasks assigned to a worker beyond its threads are queued there, not running
                threads = client.nthreads()
                running = sum(min(len(v), threads.get(w, 1)) for w, v in client.processing().items())
                bar.set_postfix(finished=counts["ok"], failed=counts["failed"], running=running, refresh=False)
                bar.update()
        except BaseException:
            client.cancel(list(futures))
            raise
        finally:
            bar.close()
    finally:
        for obj in owned:
            obj.close()
    ds = combine(spec, records)  # type: ignore[arg-type]
    write_dataset(ds, out_dir / "sweep.nc")
    write_sweep_report(ds, out_dir, overwrite=True)  # the sweep owns its directory's report
    return ds


def sweep(
    base: str | Path | Mapping[str, Any] | Case,
    grid: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    client: Any = None,
    *,
    kind: str = "run",
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    title: str | None = None,
    count: int | None = None,
) -> xr.Dataset:
    """Run a parameter sweep, one dask task per point; returns the combined dataset.

    Parameters
    ----------
    base : path, mapping or Case
        The base case.
    grid : mapping or sequence of mappings
        ``{"string.stiffness": [0.5, 1, 2], ...}`` (cartesian product; a
        vector-valued key takes a list of vectors) or a list of override
        sets ``[{"string.stiffness": 0.5}, ...]`` (explicit points).
    out_dir : path-like
        Sweep directory: ``runs/<id>.nc``, ``sweep.nc``, ``summary.md``, figures.
    client : distributed.Client, optional
        Use this client (e.g. of a cluster); default a LocalCluster of
        ``workers`` processes, or the scheduler at ``scheduler``.
    kind : {"run", "statics", "modes"}
        Dynamic runs, closed-form statics, or the lowest natural modes
        (:func:`catenaria.modes`; ``runs/<id>.nc`` are modes files).
    resume : bool
        Continue an earlier sweep in ``out_dir`` (complete points are kept).
    workers, scheduler, progress
        See :func:`run_sweep`.
    title : str, optional
        Default: the base case's title.
    count : int, optional
        Modes per point, ``kind = "modes"`` only (default 6).

    Returns
    -------
    xarray.Dataset
        Swept keys as dimensions (or ``point``), per point status, metrics,
        solver statistics and final shape (``kind = "modes"``: frequencies
        and decay rates over ``mode``); see :mod:`catenaria.sweeps.assemble`.

    Raises
    ------
    CaseError
        An invalid point (nothing is run), or ``out_dir`` holds an earlier sweep.

    Examples
    --------
    >>> sw = cat.sweep(case, {"string.stiffness": [1.0, 2.0]}, "stiffness", kind="statics", workers=1)
    >>> list(sw.status.values), sw.sag.dims
    (['complete', 'complete'], ('string_stiffness',))
    >>> bool(sw.sag[0] > sw.sag[1])  # the softer string sags deeper
    True
    """
    spec = build_spec(base, grid, kind=kind, title=title, count=count)
    return run_sweep(spec, out_dir, client, scheduler=scheduler, workers=workers, resume=resume,
                     progress=progress)
