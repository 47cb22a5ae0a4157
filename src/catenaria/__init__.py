"""catenaria: hanging strings, cables and soft filaments in time and at rest."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("catenaria")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

from .case import Case, load_case
from .errors import CaseError, CatenariaError, EventStop, NoEquilibrium, SolverFailure

__all__ = [
    "__version__",
    "Case",
    "load_case",
    "CaseError",
    "CatenariaError",
    "EventStop",
    "NoEquilibrium",
    "SolverFailure",
]
