"""The validated case: TOML in, TOML out, dotted overrides.

A case file is data. It is parsed with :mod:`tomllib`, validated with
pydantic (every field typed and range-checked, unknown keys rejected with
the list of known ones), and never evaluated as code. Every error message
names the field, the value given and what is allowed.

Positions, forces and motions with 2 components describe planar motion in
``(x, z)``; with 3 components, motion in ``(x, y, z)``. Gravity acts along
``-z`` (the last component).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Union

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import CaseError
from .timefunctions import Constant, FiniteFloat, TimeFunction, Vector, constant

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


class StringSpec(_Section):
    """``[string]``: the string law and its material constants."""

    model: Literal["elastic", "redistribution"] = "elastic"
    length: PositiveFloat = Field(1.0, description="unstretched length l")
    density: PositiveFloat = Field(1.0, description="line density lam (mass per unstretched length)")
    stiffness: float = Field(1.0, description="axial stiffness SE (EA); 'inf' = inextensible")
    compression: Literal["spring", "slack"] = Field(
        "spring",
        description=(
            "how the elastic string treats compression: 'spring' (the paper's chain, "
            "springs push back when shorter than rest) or 'slack' (tension-only, as mooring codes)"
        ),
    )

    @field_validator("stiffness", mode="before")
    @classmethod
    def _stiffness(cls, v: Any) -> float:
        if isinstance(v, str):
            if v.strip().lower() in {"inf", "+inf", "infinity"}:
                return math.inf
            raise ValueError(f"must be a positive number or 'inf', got the string {v!r}")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"must be a positive number or 'inf', got {v!r}")
        if math.isnan(v) or v <= 0:
            raise ValueError(f"must be a positive number or 'inf', got {v!r}")
        return float(v)

    @property
    def inextensible(self) -> bool:
        return math.isinf(self.stiffness)

    @property
    def mass(self) -> float:
        return self.density * self.length


class GravitySpec(_Section):
    """``[gravity]``: uniform gravity along -z, optionally ramped up from 0."""

    g: NonNegativeFloat = 1.0
    ramp_time: NonNegativeFloat = Field(
        0.0, description="gravity grows linearly from 0 to g over [0, ramp_time]; 0 = no ramp"
    )

    def value(self, t: float) -> float:
        if self.ramp_time <= 0 or t >= self.ramp_time:
            return self.g
        return self.g * max(t, 0.0) / self.ramp_time

    def rate(self, t: float) -> float:
        if self.ramp_time <= 0 or t < 0 or t >= self.ramp_time:
            return 0.0
        return self.g / self.ramp_time


class EndSpec(_Section):
    """``[ends.a]`` / ``[ends.b]``: a support or a free/forced end."""

    kind: Literal["fixed", "free", "force"] = "fixed"
    position: Vector | None = Field(None, description="support position (fixed ends)")
    motion: TimeFunction | None = Field(
        None, description="time function: displacement of a fixed support from 'position'"
    )
    release_time: FiniteFloat | None = Field(
        None, description="a fixed end becomes free at this time (its reaction vanishes)"
    )
    force: Union[Vector, TimeFunction, None] = Field(
        None, description="applied end force (kind = 'force'): vector or time function"
    )

    @model_validator(mode="after")
    def _kind_fields(self) -> "EndSpec":
        if self.kind == "fixed":
            if self.position is None:
                raise ValueError("kind = 'fixed' needs 'position' (a list of 2 or 3 numbers)")
            if self.force is not None:
                raise ValueError("'force' is only allowed with kind = 'force'")
        else:
            for key in ("position", "motion", "release_time"):
                if getattr(self, key) is not None:
                    raise ValueError(f"'{key}' is only allowed with kind = 'fixed', not '{self.kind}'")
        if self.kind == "force" and self.force is None:
            raise ValueError("kind = 'force' needs 'force' (a vector or a time function)")
        if self.kind == "free" and self.force is not None:
            raise ValueError("'force' is only allowed with kind = 'force'")
        if self.position is not None and len(self.position) not in (2, 3):
            raise ValueError(f"'position' must have 2 or 3 components, got {len(self.position)}")
        return self

    @property
    def force_function(self) -> TimeFunction | None:
        """The end force as a time function (a plain vector becomes a constant)."""
        if self.force is None:
            return None
        if isinstance(self.force, list):
            return constant(self.force)
        return self.force

    def dimension(self) -> int | None:
        """Number of components of this end's vectors, None when it has none."""
        if self.position is not None:
            return len(self.position)
        f = self.force_function
        return None if f is None else f.vector_length()


class EndsSpec(_Section):
    a: EndSpec = Field(default_factory=lambda: EndSpec(kind="fixed", position=[0.0, 0.0]))
    b: EndSpec = Field(default_factory=lambda: EndSpec(kind="free"))


class MeshSpec(_Section):
    segments: Annotated[int, Field(ge=2, le=200_000)] = 200
    spacing: Literal["uniform", "curvature"] = Field(
        "uniform",
        description=(
            "node spacing in s: 'uniform', or 'curvature' (refined where the static shape of the "
            "case bends, density ~ curvature^(2/3); needs a closed-form static solution)"
        ),
    )


class DampingSpec(_Section):
    """``[damping]``: viscous drag, Kelvin-Voigt internal damping, transverse relaxation.

    Each quantity is given either as an absolute value (``drag``, ``internal``,
    ``transverse``) or relative to the case (``drag_rate``, ``internal_ratio``,
    ``transverse_ratio``), not both; with neither, the relative default applies
    (:mod:`catenaria.damping` resolves the effective values).
    """

    drag: NonNegativeFloat | None = Field(None, description="viscous drag rate c (s-1): force -c lam v per length")
    drag_rate: NonNegativeFloat | None = Field(
        None, description="drag rate in units of sqrt(g / l) (default 2): c = drag_rate sqrt(g / l)"
    )
    internal: NonNegativeFloat | None = Field(
        None, description="Kelvin-Voigt time constant tau (s): tension gains SE tau d(stretch)/dt"
    )
    internal_ratio: NonNegativeFloat | None = Field(
        None,
        description=(
            "damping ratio of the lowest axial mode (default 0.3): tau = 2 internal_ratio / omega_1, "
            "omega_1 = pi sqrt(SE / lam) / l (MoorDyn's negative BA = this ratio x 2 N / pi)"
        ),
    )
    transverse: NonNegativeFloat | None = Field(
        None,
        description=(
            "transverse relaxation time tau_t (s): a segment's tension acts along a direction lagging "
            "its rotation by tau_t (force T (e + tau_t de/dt)); damps transverse waves at rate "
            "~ tau_t omega^2 / 2, overdamps the grid-scale ones, leaves static shapes unchanged"
        ),
    )
    transverse_ratio: NonNegativeFloat | None = Field(
        None, description="transverse relaxation time in units of sqrt(l / g) (default 0.05)"
    )

    @model_validator(mode="after")
    def _one_of_each(self) -> "DampingSpec":
        for absolute, relative in (("drag", "drag_rate"), ("internal", "internal_ratio"),
                                   ("transverse", "transverse_ratio")):
            if getattr(self, absolute) is not None and getattr(self, relative) is not None:
                raise ValueError(
                    f"give either '{absolute}' (absolute) or '{relative}' (relative to the case), not both"
                )
        return self


class PerturbationSpec(_Section):
    amplitude: Vector
    mode: Annotated[int, Field(ge=1, le=1000)] = 1


class InitialSpec(_Section):
    """``[initial]``: the starting shape (at rest unless velocity is given)."""

    shape: Literal["straight", "parabola", "static", "file"] = "parabola"
    file: str | None = Field(None, description="netCDF output whose last state starts the run")
    direction: Vector | None = Field(
        None, description="for 'straight' with a free or forced end: direction from end a"
    )
    perturbation: PerturbationSpec | None = Field(
        None, description="displacement amplitude * sin(mode pi s / l) added to the shape"
    )

    @model_validator(mode="after")
    def _file(self) -> "InitialSpec":
        if self.shape == "file" and not self.file:
            raise ValueError("shape = 'file' needs 'file' (path of a catenaria netCDF output)")
        if self.shape != "file" and self.file is not None:
            raise ValueError("'file' is only used with shape = 'file'")
        if self.direction is not None and not any(self.direction):
            raise ValueError("'direction' must not be the zero vector")
        return self


class RunSpec(_Section):
    """``[run]``: time span, output, tolerances, settling."""

    t_end: PositiveFloat = 100.0
    output_interval: PositiveFloat = 0.5
    stop_when_settled: bool = False
    rtol: Annotated[float, Field(ge=1e-14, le=1e-2)] = 1e-6
    atol: Annotated[float, Field(gt=0, le=1.0)] = 1e-9
    max_num_steps: Annotated[int, Field(ge=10)] = 100_000
    max_step: NonNegativeFloat = 0.0
    linsolver: Literal["auto", "band", "sparse"] = Field(
        "auto",
        description=(
            "IDA linear solver: 'band' (fastest for small systems; scikit-sundae keeps a dense "
            "NEQ x NEQ template, so memory grows as N^2), 'sparse' (SuperLU_MT, O(N) memory), "
            "'auto' = band up to 5000 unknowns, sparse above"
        ),
    )
    settle_tolerance: Annotated[float, Field(gt=0, le=1e-1)] = Field(
        1e-10, description="settled when max node speed and acceleration are below this (scaled)"
    )
    settle_dwell: NonNegativeFloat = Field(
        1.0, description="the settle criteria must hold this long before the run stops"
    )


class Case(BaseModel):
    """A complete, validated simulation case.

    Build one with :func:`load_case` (file or mapping, with overrides).
    """

    model_config = ConfigDict(extra="forbid", validate_default=True)

    title: str = "untitled"
    string: StringSpec = Field(default_factory=StringSpec)
    gravity: GravitySpec = Field(default_factory=GravitySpec)
    ends: EndsSpec = Field(default_factory=EndsSpec)
    mesh: MeshSpec = Field(default_factory=MeshSpec)
    damping: DampingSpec = Field(default_factory=DampingSpec)
    initial: InitialSpec = Field(default_factory=InitialSpec)
    run: RunSpec = Field(default_factory=RunSpec)

    @model_validator(mode="after")
    def _consistency(self) -> "Case":
        a, b = self.ends.a, self.ends.b
        dims = {d for d in (a.dimension(), b.dimension()) if d is not None}
        for end_name, end in (("a", a), ("b", b)):
            if end.motion is not None:
                dims.add(end.motion.vector_length())
        if self.initial.direction is not None:
            dims.add(len(self.initial.direction))
        if self.initial.perturbation is not None:
            dims.add(len(self.initial.perturbation.amplitude))
        if len(dims) > 1:
            raise ValueError(
                "positions, forces, motions, direction and perturbation must all have the same "
                f"number of components (2 for (x, z), 3 for (x, y, z)); got {sorted(dims)}"
            )
        if a.kind != "fixed" and b.kind != "fixed":
            raise ValueError(
                f"at least one end must be fixed; got ends.a.kind = '{a.kind}', ends.b.kind = '{b.kind}'"
            )
        if self.string.model == "redistribution":
            if self.string.compression != "spring":
                raise ValueError(
                    "string.compression = 'slack' is only for the elastic model; the "
                    "redistribution springs carry compression (use 'spring')"
                )
            if a.kind == "fixed" and b.kind == "fixed":
                chord = math.dist(a.position, b.position)  # type: ignore[arg-type]
                if chord > self.string.length:
                    raise ValueError(
                        f"ends.b.position: the chord between the fixed ends is {chord:.6g} but the "
                        f"redistribution wire has fixed length string.length = {self.string.length:.6g}; "
                        "the wire cannot reach (the chord must be <= length)"
                    )
        return self

    # ------------------------------------------------------------------ helpers
    @property
    def dimension(self) -> int:
        """2 for planar (x, z) motion, 3 for (x, y, z)."""
        for d in (self.ends.a.dimension(), self.ends.b.dimension()):
            if d is not None:
                return d
        return 2

    @property
    def weight_per_length(self) -> float:
        """``w = lam g``."""
        return self.string.density * self.gravity.g

    def at_time(self, t: float) -> "Case":
        """The static configuration of this case at time ``t``.

        Supports are frozen where their motion has them at ``t``, ends
        released by ``t`` become free, end forces take their value at ``t``
        and gravity its ramped value. This is the case whose static
        equilibrium a run settling at ``t`` approaches; at ``t = 0`` with
        nothing time-dependent it equals the case.
        """
        data = self.to_dict()
        for name in ("a", "b"):
            spec = getattr(self.ends, name)
            end = data["ends"][name]
            if spec.kind == "fixed":
                if spec.release_time is not None and t >= spec.release_time:
                    data["ends"][name] = {"kind": "free"}
                    continue
                if spec.motion is not None:
                    end["position"] = [float(v) for v in np.asarray(spec.position) + spec.motion.value(t)]
                end.pop("motion", None)
                end.pop("release_time", None)
            elif spec.kind == "force":
                end["force"] = [float(v) for v in spec.force_function.value(t)]
        data["gravity"] = {"g": self.gravity.value(t), "ramp_time": 0.0}
        return case_from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """The full resolved case as plain data (defaults filled in)."""
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)

    def to_toml(self) -> str:
        """The full resolved case as TOML text (``inf`` written as a TOML float)."""
        return tomli_w.dumps(_toml_ready(self.to_dict()))

    def updated(self, overrides: Mapping[str, Any] | None = None, **sections: Any) -> "Case":
        """A new validated case with dotted-key ``overrides`` applied.

        Examples
        --------
        >>> case.updated({"mesh.segments": 100, "string.stiffness": 2.0})  # doctest: +SKIP
        """
        data = self.to_dict()
        for key, value in (overrides or {}).items():
            _set_dotted(data, key, value)
        for key, value in sections.items():
            _set_dotted(data, key, value)
        return case_from_dict(data)


# ---------------------------------------------------------------------- loading
def _toml_ready(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _toml_ready(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_toml_ready(v) for v in obj]
    if obj == "inf":  # pydantic's JSON dump of math.inf
        return math.inf
    return obj


def _set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    if not all(parts):
        raise CaseError(f"override key {key!r}: empty component in dotted key")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            raise CaseError(f"override key {key!r}: '{part}' holds a value, not a table")
        node = child
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``dotted.key=value``; the value is a TOML literal (bare words become strings).

    Examples
    --------
    >>> parse_override("ends.b.position=[0.7,0]")
    ('ends.b.position', [0.7, 0])
    >>> parse_override("string.model=redistribution")
    ('string.model', 'redistribution')
    """
    if "=" not in text:
        raise CaseError(f"--set {text!r}: expected dotted.key=value")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise CaseError(f"--set {text!r}: missing key before '='")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word such as redistribution or fixed
    return key, value


def _format_validation_error(err: ValidationError, model: type[BaseModel]) -> str:
    errors = err.errors()
    # A vector-or-time-function field reports a failure per union branch; when
    # the time-function branch has something specific to say, the generic
    # "not a list" of the vector branch is noise.
    union_fields = {tuple(map(str, e["loc"][: e["loc"].index("list[float]")]))
                    for e in errors if "list[float]" in e["loc"]}
    lines = []
    for e in errors:
        loc = [str(p) for p in e["loc"]]
        if "list[float]" in loc:
            prefix = tuple(loc[: loc.index("list[float]")])
            others = [o for o in errors if "list[float]" not in o["loc"]
                      and tuple(map(str, o["loc"][: len(prefix)])) == prefix]
            if others:
                continue
        loc = [p for p in loc if p != "list[float]" and not p.startswith(("function-", "tagged-union"))]
        if union_fields and len(loc) > 1 and loc[-2] in {"constant", "ramp", "sine", "table"}:
            loc.pop(-2)
        field = ".".join(loc) or "<case>"
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        if e["type"] == "extra_forbidden":
            known = _known_keys(model, loc[:-1])
            lines.append(f"{field}: unknown key; known keys here: {', '.join(known)}")
        elif e["type"] == "missing":
            lines.append(f"{field}: required field is missing")
        elif isinstance(e.get("input"), dict) or e.get("input") is None:
            lines.append(f"{field}: {msg}")
        else:
            lines.append(f"{field} = {e['input']!r}: {msg}")
    return "invalid case:\n  " + "\n  ".join(dict.fromkeys(lines))


def _known_keys(model: type[BaseModel], loc: list[str]) -> list[str]:
    cls: Any = model
    for part in loc:
        field = getattr(cls, "model_fields", {}).get(part)
        if field is None:
            break
        ann = field.annotation
        sub = [t for t in getattr(ann, "__args__", (ann,)) if isinstance(t, type) and issubclass(t, BaseModel)]
        if not sub:
            break
        cls = sub[0]
    fields = getattr(cls, "model_fields", {})
    return [f.alias or name for name, f in fields.items()]


def case_from_dict(data: Mapping[str, Any]) -> Case:
    """Validate plain data into a :class:`Case`; raises :class:`CaseError`."""
    try:
        return Case.model_validate(copy.deepcopy(dict(data)))
    except ValidationError as err:
        raise CaseError(_format_validation_error(err, Case)) from None


def load_case(
    source: str | Path | Mapping[str, Any],
    overrides: Mapping[str, Any] | list[str] | None = None,
) -> Case:
    """Load and validate a case.

    Parameters
    ----------
    source : path or mapping
        A TOML case file, or the case as a (nested) mapping.
    overrides : mapping or list of str, optional
        Dotted-key overrides, ``{"mesh.segments": 50}`` or
        ``["mesh.segments=50"]`` (CLI ``--set`` syntax, values as TOML literals).

    Returns
    -------
    Case
        The validated case, with the overrides applied.

    Raises
    ------
    CaseError
        The file cannot be read, is not TOML, or a field is invalid.
    """
    if isinstance(source, Mapping):
        data: dict[str, Any] = copy.deepcopy(dict(source))
    else:
        path = Path(source)
        try:
            text = path.read_text()
        except OSError as err:
            raise CaseError(f"case file {str(path)!r}: cannot be read ({err.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"case file {str(path)!r}: not valid TOML: {err}") from None
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, value)
    return case_from_dict(data)


__all__ = [
    "Case",
    "StringSpec",
    "GravitySpec",
    "EndSpec",
    "MeshSpec",
    "DampingSpec",
    "InitialSpec",
    "RunSpec",
    "load_case",
    "case_from_dict",
    "parse_override",
    "Constant",
    "FiniteFloat",
]
