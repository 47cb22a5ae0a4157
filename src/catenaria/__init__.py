"""catenaria: hanging strings, cables and soft filaments in time and at rest.

Public API
----------
load_case, Case         validated case from a TOML file or a mapping, with overrides
solve_static, threshold closed-form statics of the paper (and beyond), existence threshold
StaticSolution          what every static solver returns
discrete_static         equilibrium of the discrete chain (Newton)
simulate, RunResult     dynamic run with SUNDIALS IDA, streamed to netCDF
open_output             open a catenaria netCDF file as an xarray.Dataset
write_report            figures and a Markdown summary of a run
modes, write_modes      natural modes of the chain about its static state (MODES.nc)
sweep                   a parameter sweep on dask.distributed, one xarray.Dataset out

The heavy parts (scipy, xarray, SUNDIALS) are imported on first use, so
``import catenaria`` and the command line start quickly.
"""

import os

# scikit-sundae's sparse solver (SuperLU_MT, OpenMP) leaves an OpenMP thread spinning at 100 % CPU
# between factorisations even with one solver thread: on a 2-core machine, two runs (a sweep with
# two workers) then share the cores with two spinning threads and each runs ~2x slower (measured
# N = 800, sparse: 19.1 s against 9.5 s). Passive waiting costs nothing here; a user's own setting
# wins. Read by libgomp when it loads, i.e. on the first import of scikit-sundae.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("catenaria")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

from .errors import CaseError, CatenariaError, EventStop, NoEquilibrium, OutputError, SolverFailure

_LAZY = {
    # numpy and pydantic too: `import catenaria` (hence the command line) imports almost nothing,
    # so Ctrl-C at any time reaches the CLI's handler instead of an import traceback
    "Case": ".case",
    "load_case": ".case",
    "solve_static": ".statics",
    "threshold": ".statics",
    "StaticSolution": ".statics.solution",
    "discrete_static": ".discretisation.static_solve",
    "simulate": ".integrate",
    "RunResult": ".integrate",
    "open_output": ".output",
    "write_report": ".report",
    "modes": ".modal",
    "write_modes": ".modal",
    "sweep": ".sweeps",
}


#: the modules whose functions return datasets: the first use of one registers ``ds.catenaria``
#: (:mod:`catenaria.accessor`), the package's front over analysis and figures, without the I/O
#: layer importing back up to it
_DATASETS = {".integrate", ".output", ".modal", ".sweeps", ".report"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        if _LAZY[name] in _DATASETS:
            import_module(".accessor", __name__)
        value = getattr(import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'catenaria' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "__version__",
    "CaseError",
    "CatenariaError",
    "EventStop",
    "NoEquilibrium",
    "OutputError",
    "SolverFailure",
    *_LAZY,
]
