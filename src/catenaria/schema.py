"""The output schema: every variable and global attribute of catenaria's netCDF files, once.

Two kinds of file share one layout (``docs/architecture.md``): **static**
files (one equilibrium) and **run** files (a time history). Everything that
writes or reads them iterates over :data:`VARIABLES` and :data:`ATTRIBUTES`:
the run writer (:class:`catenaria.output.RunWriter`), the static dataset
(:func:`catenaria.output.static_dataset`), the restart reader
(:func:`catenaria.output.read_last_state`) and the file validator
(:func:`catenaria.output.validate`). Adding an output variable is one entry
here plus the value it is filled from (a key of the chain's diagnostics or
an attribute of :class:`~catenaria.statics.solution.StaticSolution`).

Time
----
The ``time`` coordinate of run files has ``units = "seconds SINCE
1970-01-01 00:00:00"``: CF (section 4.4) wants a time coordinate in
``<unit> since <epoch>`` form, and UDUNITS, which CF defers to, reads the
keyword case-insensitively (so do cftime and the IOOS compliance checker).
xarray's decoder only looks for a lower-case ``since``, so
``xarray.open_dataset`` keeps plain float seconds of simulated time, which
is what every reader of these files computes with. The epoch carries no
meaning (``t = 0`` is the start of the first run of a restart chain).
``tests/test_files_cf.py`` pins both facts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterator

from .physics.models import MODELS

#: CF version declared in the ``Conventions`` attribute (and checked by the tests).
CONVENTIONS = "CF-1.10"

#: Units of the ``time`` coordinate (see the module docstring for the upper-case ``SINCE``).
TIME_UNITS = "seconds SINCE 1970-01-01 00:00:00"

#: The two kinds of file.
KINDS = ("static", "run")

#: Allowed values of the ``status`` global attribute of run files.
STATUSES = ("running", "complete", "settled", "interrupted", "failed", "event")

COMPONENTS = ("x", "y", "z")

#: Version of the file layout, written as the ``format_version`` global attribute. A file
#: without it is version 1 (written before the attribute existed). A variable added to the
#: layout carries the version that introduced it (``Variable.since``): readers require of a
#: file only the variables of its own version, and ignore variables they do not know, so
#: old files keep opening and files of a newer writer open too.
FORMAT_VERSION = 3


@dataclass(frozen=True)
class Variable:
    """One variable or coordinate of the layout.

    Attributes
    ----------
    name : str
        netCDF name.
    dims : tuple of str
        Dimensions of one record (``()``, ``("s",)`` or ``("s_mid",)``);
        run files put ``time`` first for every non-coordinate variable.
    units, long_name : str
        CF attributes.
    standard_name : str or None
        CF standard name, where the CF table has one.
    kinds : tuple of str
        Which file kinds carry it (``"static"``, ``"run"``).
    key : str
        Where the value comes from: the key of a run record (the chain's
        diagnostics) and the attribute of a ``StaticSolution``.
    component : int or None
        Index into the last axis of ``key``'s value for vector components
        (0, 1, 2 for x, y, z); ``y`` is only present in 3-D files.
    coordinate : bool
        A coordinate variable (no fill value, no ``time`` dimension).
    nan_ok : bool
        NaN is a legitimate value (``mu`` outside the both-ends-fixed family).
    restart : bool
        Read back by :func:`catenaria.output.read_last_state` (zero when a file predates it).
    since : int
        The :data:`FORMAT_VERSION` that added it (files of older versions lack it).
    """

    name: str
    dims: tuple[str, ...]
    units: str
    long_name: str
    standard_name: str | None = None
    kinds: tuple[str, ...] = KINDS
    key: str = ""
    component: int | None = None
    coordinate: bool = False
    nan_ok: bool = False
    restart: bool = False
    since: int = 1

    def attrs(self) -> dict[str, str]:
        """The CF attributes written with the variable."""
        out = {"units": self.units, "long_name": self.long_name}
        if self.standard_name:
            out["standard_name"] = self.standard_name
        return out

    def file_dims(self, kind: str) -> tuple[str, ...]:
        """Dimensions of the variable in a file of ``kind``."""
        if kind == "run" and not self.coordinate:
            return ("time", *self.dims)
        return self.dims

    def index(self, dimension: int) -> int:
        """Index of this component in a state vector of ``dimension`` components (z is last)."""
        if self.component is None:
            raise ValueError(f"{self.name} is not a vector component")
        return self.component if dimension == 3 else {0: 0, 2: 1}[self.component]

    def in_dimension(self, dimension: int) -> bool:
        """Whether a file with ``dimension`` components (2 or 3) carries it."""
        return not (dimension == 2 and self.component == 1)


def _vector(name: str, dims: tuple[str, ...], units: str, long_name: str, key: str, **kw: Any) -> list[Variable]:
    return [Variable(name.format(c=c), dims, units, long_name.format(c=c, what=what), key=key, component=k, **kw)
            for k, (c, what) in enumerate(zip(COMPONENTS, ("horizontal", "horizontal", "vertical, up")))]


_END = {"a": "s = 0", "b": "s = l"}

#: Every variable and coordinate of the layout, in file order.
VARIABLES: tuple[Variable, ...] = (
    Variable("s", ("s",), "m", "unstretched arc length at the nodes", key="s", coordinate=True, restart=True),
    Variable("s_mid", ("s_mid",), "m", "unstretched arc length at the segment midpoints", key="s_mid",
             coordinate=True),
    Variable("time", ("time",), TIME_UNITS, "time", "time", kinds=("run",), key="time", coordinate=True,
             restart=True),
    *_vector("{c}", ("s",), "m", "node position, {c} component ({what})", "position", restart=True),
    *_vector("v{c}", ("s",), "m s-1", "node velocity, {c} component", "velocity", kinds=("run",), restart=True),
    Variable("stretch", ("s",), "1", "stretch |r_s| at the nodes", key="stretch"),
    Variable("tension", ("s",), "N", "effective tension SE (|r_s| - 1 - Theta) at the nodes", key="tension"),
    Variable("segment_stretch", ("s_mid",), "1", "segment stretch (segment length / rest length)",
             key="segment_stretch"),
    Variable("segment_tension", ("s_mid",), "N", "segment tension", key="segment_tension"),
    Variable("theta", (), "1", "uniform multiplier Theta (0 for the elastic string)", key="theta", restart=True),
    Variable("mu", (), "m-1", "catenary parameter mu (both-ends-fixed family; NaN otherwise)",
             kinds=("static",), key="mu", nan_ok=True),
    Variable("length_error", (), "m", "total length error sum(L) - l", kinds=("run",), key="length_error"),
    Variable("gravity", (), "m s-2", "gravitational acceleration g(t)", kinds=("run",), key="gravity"),
    Variable("kinetic", (), "J", "kinetic energy", kinds=("run",), key="kinetic"),
    Variable("elastic", (), "J", "elastic (strain) energy", kinds=("run",), key="elastic"),
    Variable("gravitational", (), "J", "gravitational potential energy", kinds=("run",), key="gravitational"),
    Variable("dissipated", (), "J", "energy dissipated by damping since the start", kinds=("run",),
             key="dissipated", restart=True),
    Variable("work", (), "J", "work done on the string by supports and end forces since the start",
             kinds=("run",), key="work", restart=True),
    Variable("grounded_length", (), "m", "unstretched length of line resting on the seabed (NaN without one)",
             key="grounded_length", nan_ok=True, since=2),
    Variable("touchdown_s", (), "m",
             "arc length of the touchdown point: the end of the grounded part that runs from an end on the "
             "seabed (the farthest node in contact if no end is; NaN without a seabed or contact)",
             key="touchdown_s", nan_ok=True, since=2),
    Variable("normal_reaction", ("s",), "N",
             "normal reaction of the surfaces on each node, N per node (not per metre): sum over surfaces of "
             "nu |grad g|, positive pushing out along grad g (NaN without surfaces)",
             key="normal_reaction", nan_ok=True, since=3),
    Variable("surface_defect", (), "m",
             "largest |g| over the nodes the surfaces hold: the constraint defect (NaN without surfaces)",
             key="surface_defect", nan_ok=True, since=3),
    *(v for end, where in _END.items() for v in _vector(
        f"force_{end}_{{c}}", (), "N", f"force on the string at end {end} ({where}), {{c}} component",
        f"force_{end}")),
)

BY_NAME: dict[str, Variable] = {v.name: v for v in VARIABLES}


def variables(kind: str, dimension: int | None = None, version: int | None = None) -> Iterator[Variable]:
    """The variables a file of ``kind`` (with ``dimension`` components, of format ``version``, if given) carries."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    for v in VARIABLES:
        if (kind in v.kinds and (dimension is None or v.in_dimension(dimension))
                and (version is None or v.since <= version)):
            yield v


def file_version(attrs: dict[str, Any]) -> int:
    """The layout version of a file from its global attributes (1 without ``format_version``)."""
    try:
        return int(attrs.get("format_version", 1))
    except (TypeError, ValueError):
        return 1


# ---------------------------------------------------------------------- global attributes
def _is_text(value: Any) -> bool:
    return isinstance(value, str)


def _is_flag(value: Any) -> bool:
    try:
        return not isinstance(value, str) and float(value) in (0.0, 1.0)
    except (TypeError, ValueError):
        return False


def _is_number(value: Any) -> bool:
    if isinstance(value, (str, bytes)):
        return False
    try:
        float(value)
    except (TypeError, ValueError):
        return False
    return True


@dataclass(frozen=True)
class Attribute:
    """One global attribute: which kinds carry it and what a valid value is."""

    name: str
    meaning: str
    kinds: tuple[str, ...] = KINDS
    check: Callable[[Any], bool] = _is_text
    expected: str = "text"


def _one_of(values: tuple[str, ...]) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, str) and v in values


#: The global attributes every reader may rely on (solver statistics ``solver_*`` and
#: ``notes`` are informative and optional).
ATTRIBUTES: tuple[Attribute, ...] = (
    Attribute("Conventions", "CF version"),
    Attribute("title", "case title"),
    Attribute("source", "catenaria version"),
    Attribute("history", "when and by which command the file was written"),
    Attribute("case", "the full resolved case as TOML text"),
    Attribute("kind", "file kind", check=_one_of(KINDS), expected="one of " + ", ".join(KINDS)),
    Attribute("model", "string model", check=_one_of(tuple(MODELS)),
              expected="'elastic' or 'redistribution'"),
    Attribute("configuration", "configuration family (catenaria.physics.ends.configuration)"),
    Attribute("method", "how the state was computed (run files: the integrators that ran, in order: "
              "'ida', 'imex' or 'imex+ida'; solver_method_spans gives their time spans)"),
    Attribute("status", "how the run ended", kinds=("run",), check=_one_of(STATUSES),
              expected="one of " + ", ".join(STATUSES)),
    Attribute("status_reason", "why the run ended", kinds=("run",)),
    Attribute("settled", "1 if the run settled, else 0", kinds=("run",), check=_is_flag, expected="0 or 1"),
    Attribute("settle_time", "time the run settled (NaN if not)", kinds=("run",), check=_is_number,
              expected="a number (NaN if not settled)"),
    Attribute("events", "physical events met during the run", kinds=("run",)),
)


def attributes(kind: str) -> Iterator[Attribute]:
    """The global attributes a file of ``kind`` carries."""
    return (a for a in ATTRIBUTES if kind in a.kinds)


__all__ = [
    "ATTRIBUTES",
    "Attribute",
    "BY_NAME",
    "CONVENTIONS",
    "FORMAT_VERSION",
    "KINDS",
    "STATUSES",
    "TIME_UNITS",
    "VARIABLES",
    "Variable",
    "attributes",
    "file_version",
    "variables",
]
