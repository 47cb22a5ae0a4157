"""catenaria: hanging strings, cables and soft filaments in time and at rest.

Public API
----------
load_case, Case        validated case from a TOML file or a mapping, with overrides
solve_static, threshold closed-form statics of the paper (and beyond), existence threshold
discrete_static         equilibrium of the discrete chain (Newton)
simulate, RunResult     dynamic run with SUNDIALS IDA, streamed to netCDF
open_output             open a catenaria netCDF file as an xarray.Dataset
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("catenaria")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

from .case import Case, load_case
from .discretisation.static_solve import discrete_static
from .errors import CaseError, CatenariaError, EventStop, NoEquilibrium, SolverFailure
from .integrate import RunResult, simulate
from .output import open_output
from .statics import StaticSolution, solve_static, threshold

__all__ = [
    "__version__",
    "Case",
    "load_case",
    "solve_static",
    "threshold",
    "StaticSolution",
    "discrete_static",
    "simulate",
    "RunResult",
    "open_output",
    "CaseError",
    "CatenariaError",
    "EventStop",
    "NoEquilibrium",
    "SolverFailure",
]
