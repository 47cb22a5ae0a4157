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
import re
import sys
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
from .physics.models import MODELS
from .timefunctions import Constant, FiniteFloat, TimeFunction, Vector, constant

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


def _tension_table(v: dict[str, Any]) -> dict[str, list[list[float]]]:
    """Validate ``{table = [[strain, tension], ...]}``: starts at (0, 0), both columns strictly increasing."""
    if set(v) != {"table"}:
        raise ValueError(f"a tabulated stiffness is {{table = [[strain, tension], ...]}}; got the keys {sorted(v)}")
    rows = v["table"]
    if not isinstance(rows, list) or len(rows) < 2:
        raise ValueError("table: needs at least two [strain, tension] points, the first [0, 0]")
    pts = []
    for k, row in enumerate(rows):
        if (not isinstance(row, list) or len(row) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in row)):
            raise ValueError(f"table[{k}]: must be [strain, tension] with two finite numbers, got {str(row)[:80]}")
        pts.append([float(row[0]), float(row[1])])
    if pts[0] != [0.0, 0.0]:
        raise ValueError(f"table[0]: the table must start at [0, 0] (no tension at rest), got {pts[0]}")
    for k in range(1, len(pts)):
        if not (pts[k][0] > pts[k - 1][0] and pts[k][1] > pts[k - 1][1]):
            raise ValueError(
                f"table[{k}] = {pts[k]}: strains and tensions must both increase strictly "
                f"(previous point {pts[k - 1]})"
            )
    return {"table": pts}


class StringSpec(_Section):
    """``[string]``: the string law and its material constants."""

    model: Literal["elastic", "redistribution"] = Field(
        "elastic",
        description=(
            "string model: 'elastic' (extensible string, paper eq 9) or 'redistribution' "
            "(inextensible wire whose mass redistributes: uniform multiplier Theta(t), total length "
            "held by an algebraic equation)"
        ),
    )
    length: PositiveFloat = Field(1.0, description="unstretched length l (m)")
    density: PositiveFloat = Field(1.0, description="line density lam: mass per unstretched length (kg m-1)")
    stiffness: Union[float, dict[str, list[list[float]]]] = Field(
        1.0,
        description=(
            "axial stiffness SE = EA (N); 'inf' = inextensible (statics only); or a strain-tension table "
            "{table = [[0, 0], [strain, tension (N)], ...]} (elastic model: a nonlinear rope)"
        ),
        json_schema_extra={"anyOf": [
            {"type": "number", "exclusiveMinimum": 0, "title": "number"},
            {"type": "string", "title": "\"inf\"", "pattern": "^\\s*\\+?([Ii][Nn][Ff]|[Ii][Nn][Ff][Ii][Nn][Ii][Tt][Yy])\\s*$"},
            {"type": "object", "title": "{table = [[strain, tension], ...]}", "additionalProperties": False,
             "required": ["table"],
             "properties": {"table": {"type": "array", "minItems": 2, "items": {
                 "type": "array", "minItems": 2, "maxItems": 2, "items": {"type": "number"}}}}},
        ]},
    )
    diameter: NonNegativeFloat = Field(
        0.0, description="hydrodynamic diameter D (m): buoyancy volume pi D^2 / 4 per length and drag width in a [fluid]"
    )
    drag_normal: NonNegativeFloat = Field(
        1.2, description="Morison drag coefficient C_dn (1) on the velocity normal to the line, per D and length"
    )
    drag_tangential: NonNegativeFloat = Field(
        0.008, description="Morison drag coefficient C_dt (1) on the tangential velocity, per pi D and length"
    )
    added_mass: NonNegativeFloat = Field(
        1.0, description="added-mass coefficient C_a (1): the line carries C_a rho_f A per length on its normal "
                         "acceleration in a [fluid]"
    )
    compression: Literal["spring", "slack", "tension_only"] = Field(
        "spring",
        description=(
            "how the elastic string treats compression: 'spring' (the paper's chain, "
            "springs push back when shorter than rest), 'slack' (tension-only, as mooring codes: "
            "T = T_el + c lam' on a taut segment, T_el > 0, no force at all on a slack one; the force jumps "
            "by c lam' where a segment snaps taut) or 'tension_only' (the continuous tension-only "
            "Kelvin-Voigt law T = max(0, T_el + c lam'): never pushes, no jump; a segment may pull while its "
            "spring is compressed or go slack while it is stretched). 'slack' and 'tension_only' have the "
            "same statics and modes. Unlike MoorDyn, neither damps a slack segment (a slack MoorDyn "
            "segment pushes when it shortens)"
        ),
    )

    @field_validator("stiffness", mode="before")
    @classmethod
    def _stiffness(cls, v: Any) -> Any:
        if isinstance(v, dict):
            return _tension_table(v)
        if isinstance(v, str):
            if v.strip().lower() in {"inf", "+inf", "infinity"}:
                return math.inf
            raise ValueError("must be a positive number, 'inf' or {table = [[strain, tension], ...]}")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError("must be a positive number, 'inf' or {table = [[strain, tension], ...]}")
        try:
            v = float(v)
        except OverflowError:  # an integer beyond the float range
            raise ValueError("must be a positive number or 'inf' (this integer is beyond the float range)") from None
        if math.isnan(v) or v <= 0:
            raise ValueError("must be a positive number or 'inf'")
        return float(v)

    @property
    def axial_stiffness(self) -> float:
        """Nominal axial stiffness EA: ``stiffness``, or the largest slope of a tension table."""
        table = self.table
        if table is None:
            return self.stiffness
        return max((t1 - t0) / (e1 - e0) for (e0, t0), (e1, t1) in zip(table, table[1:]))

    @property
    def table(self) -> list[list[float]] | None:
        """The strain-tension table of a tabulated law (None for the linear law)."""
        return self.stiffness["table"] if isinstance(self.stiffness, dict) else None

    @property
    def area(self) -> float:
        """Cross-section ``A = pi D^2 / 4`` that displaces fluid (m2)."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def inextensible(self) -> bool:
        return self.table is None and math.isinf(self.stiffness)

    @property
    def stiffness_label(self) -> str:
        """``SE`` for text and figures: ``"SE = 2"``, or ``"tabulated law (4 points, EA up to 14.3)"``."""
        table = self.table
        if table is None:
            return f"SE = {self.stiffness:g}"
        return f"tabulated law ({len(table)} points, EA up to {self.axial_stiffness:.3g})"

    @property
    def mass(self) -> float:
        return self.density * self.length


class GravitySpec(_Section):
    """``[gravity]``: uniform gravity along -z, optionally ramped up from 0."""

    g: NonNegativeFloat = Field(1.0, description="gravitational acceleration along -z (m s-2)")
    ramp_time: NonNegativeFloat = Field(
        0.0, description="gravity grows linearly from 0 to g over [0, ramp_time] (s); 0 = no ramp"
    )

    def value(self, t: float) -> float:
        if self.ramp_time <= 0 or t >= self.ramp_time:
            return self.g
        return self.g * max(t, 0.0) / self.ramp_time

    def rate(self, t: float) -> float:
        if self.ramp_time <= 0 or t < 0 or t >= self.ramp_time:
            return 0.0
        return self.g / self.ramp_time


def _check_kind_keys(spec: BaseModel, takes: dict[str, set[str]], required: set[str]) -> None:
    """A ``kind``-tagged table has the keys its kind requires and none that only another kind takes.

    ``takes`` maps every kind to the keys it allows (besides the ones all kinds share).
    """
    for key in sorted(required):
        if getattr(spec, key) is None:
            raise ValueError(f"kind = '{spec.kind}' needs '{key}'")
    for key in sorted(set().union(*takes.values()) - takes[spec.kind]):
        if getattr(spec, key) is not None:
            kinds = sorted(k for k, keys in takes.items() if key in keys)
            raise ValueError(
                f"'{key}' is only allowed with kind = {' or '.join(repr(k) for k in kinds)}, not '{spec.kind}'"
            )


#: the keys each field kind takes (besides 'kind'), and those it requires
_FIELD_KEYS = {
    "uniform": ({"force"}, {"force"}),
    "central": ({"centre", "mu"}, {"centre", "mu"}),
    "rotation": ({"point", "axis", "omega"}, {"axis", "omega"}),
}


class FieldSpec(_Section):
    """``[[fields]]``: an external field added to ``[gravity]`` (any number of them)."""

    kind: Literal["uniform", "central", "rotation"] = Field(
        description=(
            "'uniform': a force per unit rest length (a steady wind, a tilted gravity); 'central': "
            "potential -lam mu / |r - centre| (the true catenary); 'rotation': a frame rotating about an "
            "axis (centrifugal and Coriolis forces; 3-D cases)"
        ),
    )
    force: Union[Vector, TimeFunction, None] = Field(
        None, description="uniform: force per unit rest length (N m-1), a vector or a time function"
    )
    centre: Vector | None = Field(None, description="central: position of the attracting centre (m)")
    mu: Union[PositiveFloat, TimeFunction, None] = Field(
        None, description="central: gravitational parameter G M of the centre (m3 s-2), a number or a "
                          "one-component time function"
    )
    point: Vector | None = Field(
        None, description="rotation: a point on the rotation axis (m); default the origin"
    )
    axis: Vector | None = Field(None, description="rotation: direction of the rotation axis (1, normalised)")
    omega: Union[FiniteFloat, TimeFunction, None] = Field(
        None, description="rotation: angular velocity about 'axis' (rad s-1, right-handed), a number or a "
                          "one-component time function (a spin-up adds the Euler force)"
    )

    @model_validator(mode="after")
    def _kind_fields(self) -> "FieldSpec":
        _check_kind_keys(self, {kind: keys for kind, (keys, _) in _FIELD_KEYS.items()}, _FIELD_KEYS[self.kind][1])
        for key in ("mu", "omega"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, (int, float)) and value.vector_length() != 1:
                raise ValueError(f"'{key}' as a time function has one component ([value]), got {value.vector_length()}")
        if self.axis is not None and not any(self.axis):
            raise ValueError("'axis' must not be the zero vector (it gives the direction of the rotation axis)")
        if self.kind == "rotation" and self.point is None:
            self.point = [0.0] * len(self.axis)  # type: ignore[arg-type]
        return self

    def scalar_function(self, key: str) -> TimeFunction | None:
        """``mu`` or ``omega`` as a one-component time function (a number becomes a constant)."""
        value = getattr(self, key)
        if value is None:
            return None
        return constant([value]) if isinstance(value, (int, float)) else value

    @property
    def force_function(self) -> TimeFunction | None:
        """The uniform force as a time function (a plain vector becomes a constant)."""
        if self.force is None:
            return None
        return constant(self.force) if isinstance(self.force, list) else self.force

    def vectors(self) -> dict[str, int]:
        """Component counts of this field's vectors, by key."""
        out = {key: len(getattr(self, key)) for key in ("centre", "point", "axis") if getattr(self, key) is not None}
        if self.force is not None:
            out["force"] = self.force_function.vector_length()
        return out


class SeabedSpec(_Section):
    """``[seabed]``: a plane the line rests on (penalty contact of every node, Coulomb friction).

    Give either ``depth`` (the horizontal plane ``z = -depth``) or ``point`` and
    ``normal`` (a sloped plane through ``point``, ``normal`` pointing up out of
    the seabed). The penalty parameters default to values scaled to the line
    (:func:`catenaria.physics.seabed.seabed_defaults`).
    """

    depth: FiniteFloat | None = Field(None, description="the horizontal seabed z = -depth (m)")
    point: Vector | None = Field(None, description="a point of a sloped seabed plane (m)")
    normal: Vector | None = Field(
        None, description="normal of a sloped seabed plane, pointing up out of the seabed (normalised; z > 0)"
    )
    stiffness: PositiveFloat | None = Field(
        None,
        description=(
            "penalty stiffness k (N/m per metre of line); default: the line's weight per length over "
            "1e-3 of its diameter (or of its segment length without one): it rests 1e-3 diameters deep"
        ),
    )
    damping: NonNegativeFloat | None = Field(
        None, description="normal damping c (N s/m per metre of line); default 2 sqrt(k lam): critical"
    )
    friction: NonNegativeFloat = Field(
        0.0, description=(
            "Coulomb friction coefficient mu_T of the seabed across the line (transverse; friction force <= "
            "mu x normal force); without 'axial_friction' it holds along the line too (isotropic)"
        )
    )
    axial_friction: NonNegativeFloat | None = Field(
        None, description=(
            "Coulomb friction coefficient mu_A of the seabed along the line's axis; default: 'friction' "
            "(isotropic). The closed-form statics mobilise it toward the anchor (MoorPy's CB); in 2D, where "
            "a line on the seabed can only slide along itself, it is the friction that acts"
        )
    )
    stick_speed: PositiveFloat | None = Field(
        None,
        description=(
            "width of the regularised stick band (m s-1): friction -f_n D v_t / sqrt(|v_t|^2 + v_s^2) with D "
            "mu_A along the line and mu_T across it; default 1e-3 sqrt(g l)"
        ),
    )

    @property
    def axial(self) -> float:
        """The axial friction coefficient ``mu_A`` (``friction`` unless ``axial_friction`` is given)."""
        return float(self.friction if self.axial_friction is None else self.axial_friction)

    @model_validator(mode="after")
    def _plane(self) -> "SeabedSpec":
        if (self.depth is None) == (self.point is None and self.normal is None):
            raise ValueError("give either 'depth' (a horizontal seabed) or 'point' and 'normal' (a slope), not both")
        if self.depth is None and (self.point is None or self.normal is None):
            raise ValueError("a sloped seabed needs both 'point' and 'normal'")
        for key in ("point", "normal"):
            value = getattr(self, key)
            if value is not None and len(value) not in (2, 3):
                raise ValueError(f"'{key}' must have 2 or 3 components, got {len(value)}")
        if self.normal is not None:
            if len(self.normal) != len(self.point):
                raise ValueError(f"'point' has {len(self.point)} components, 'normal' {len(self.normal)}")
            if not self.normal[-1] > 0:
                raise ValueError(f"'normal' = {self.normal} must point up out of the seabed (a positive z component)")
        return self

    def plane(self, dim: int) -> tuple[np.ndarray, float]:
        """Unit normal ``n`` and offset ``c`` of the plane ``n . r = c`` in ``dim`` dimensions."""
        if self.depth is not None:
            n = np.zeros(dim)
            n[-1] = 1.0
            return n, -float(self.depth)
        n = np.asarray(self.normal, dtype=float)
        n = n / np.linalg.norm(n)
        return n, float(n @ np.asarray(self.point, dtype=float))


#: the keys each surface kind takes (besides 'kind', 'side', 'friction', 'stick_speed'); all are required
_SURFACE_KEYS = {
    "plane": {"point", "normal"},
    "sphere": {"centre", "radius"},
    "cylinder": {"point", "axis", "radius"},
    "quadric": {"matrix", "vector", "constant"},
}


class SurfaceSpec(_Section):
    """``[[surfaces]]``: a surface the string is constrained to (an algebraic equation per node).

    Every kind is a quadric ``r.A r + b.r + c = 0`` (:mod:`catenaria.physics.surfaces`);
    ``g > 0`` is outside (the side a plane's normal points to, outside a sphere or a cylinder).
    """

    kind: Literal["plane", "sphere", "cylinder", "quadric"] = Field(
        description=(
            "'plane' (point, normal), 'sphere' (centre, radius; a circle in 2-D), 'cylinder' (point on "
            "the axis, axis, radius; in 2-D the axis is y), or 'quadric': r.A r + b.r + c = 0 "
            "(matrix, vector, constant)"
        ),
    )
    point: Vector | None = Field(None, description="plane: a point of the plane; cylinder: a point of its axis (m)")
    normal: Vector | None = Field(None, description="plane: its normal, pointing to the outside (normalised)")
    centre: Vector | None = Field(None, description="sphere: its centre (m)")
    radius: PositiveFloat | None = Field(None, description="sphere, cylinder: the radius (m)")
    axis: Vector | None = Field(None, description="cylinder: direction of its axis (normalised); in 2-D [0, 1, 0]")
    matrix: list[Vector] | None = Field(
        None, description="quadric: the matrix A of r.A r + b.r + c (d x d; its symmetric part is used; m-1)"
    )
    vector: Vector | None = Field(None, description="quadric: the vector b of r.A r + b.r + c (1)")
    constant: FiniteFloat | None = Field(None, description="quadric: the constant c of r.A r + b.r + c (m)")
    side: Literal["both", "outside"] = Field(
        "both", description="'both': the string stays on the surface; 'outside': it may lift off (g >= 0)"
    )
    friction: NonNegativeFloat = Field(
        0.0, description="Coulomb friction coefficient of the surface (capstan friction); 0: frictionless"
    )
    stick_speed: PositiveFloat | None = Field(
        None, description="width of the friction's regularised stick band (m s-1); default 1e-3 sqrt(g l)"
    )

    @model_validator(mode="after")
    def _kind_keys(self) -> "SurfaceSpec":
        _check_kind_keys(self, _SURFACE_KEYS, _SURFACE_KEYS[self.kind])
        for key in ("normal", "axis"):
            value = getattr(self, key)
            if value is not None and not any(value):
                raise ValueError(f"'{key}' must not be the zero vector")
        if self.kind == "quadric":
            d = len(self.vector)  # type: ignore[arg-type]
            if len(self.matrix) != d or any(len(row) != d for row in self.matrix):  # type: ignore[union-attr]
                raise ValueError(f"'matrix' must be {d} x {d} (the size of 'vector'), got "
                                 f"{[len(row) for row in self.matrix]} rows")  # type: ignore[union-attr]
            if not any(any(row) for row in self.matrix) and not any(self.vector):  # type: ignore[union-attr]
                raise ValueError("a degenerate quadric: 'matrix' and 'vector' are both zero (r.A r + b.r + c "
                                 "is the constant c, not a surface)")
        return self

    def vectors(self) -> dict[str, int]:
        """Component counts of this surface's vectors, by key (the cylinder's axis is checked apart)."""
        out = {key: len(getattr(self, key)) for key in ("point", "normal", "centre", "vector")
               if getattr(self, key) is not None}
        if self.matrix is not None:
            out["matrix"] = len(self.matrix)
        return out


#: a point mass at an end that is not held: its keys
_MASS_KEYS = {"mass", "volume", "drag_area"}

#: the keys each end kind takes (besides 'kind'), and those it requires
_END_KEYS = {
    "fixed": ({"position", "motion", "release_time"}, {"position"}),
    "spring": ({"position", "motion", "stiffness", "damping"} | _MASS_KEYS, {"position", "stiffness"}),
    "force": ({"force"} | _MASS_KEYS, {"force"}),
    "free": (set(_MASS_KEYS), set()),
}


class FluidSpec(_Section):
    """``[fluid]``: the line is immersed in a fluid (buoyancy, current, Morison drag)."""

    density: NonNegativeFloat = Field(description="fluid density rho_f (kg m-3)")
    current: Union[Vector, TimeFunction, None] = Field(
        None, description="fluid velocity (m s-1): a vector or a time function; default at rest"
    )

    @property
    def current_function(self) -> TimeFunction | None:
        if self.current is None:
            return None
        return constant(self.current) if isinstance(self.current, list) else self.current


class MassSpec(_Section):
    """``[[masses]]``: a point mass (a clump weight, a buoy) on the line; the mesh puts a node at ``s``."""

    s: NonNegativeFloat = Field(description="unstretched arc length of the mass from end a (m), in [0, string.length]")
    mass: NonNegativeFloat = Field(description="mass M (kg)")
    volume: NonNegativeFloat = Field(0.0, description="displaced volume V (m3): buoyancy rho_f V g in a [fluid]")
    drag_area: NonNegativeFloat = Field(
        0.0, description="drag area C_d A (m2): quadratic drag rho_f C_d A |u| u / 2 on the velocity relative to the current"
    )


class EndSpec(_Section):
    """``[ends.a]`` / ``[ends.b]``: a support or a free/forced end."""

    kind: Literal["fixed", "free", "force", "spring"] = Field(
        "fixed",
        description=(
            "end condition: 'fixed' (a support, may move or be released), 'free', 'force' "
            "(an applied end force), 'spring' (tied to an anchor by a spring and a dashpot)"
        ),
    )
    position: Vector | None = Field(None, description="support position (fixed ends), anchor position (spring ends), (x, z) or (x, y, z) (m)")
    motion: TimeFunction | None = Field(
        None, description="time function: displacement (m) of a fixed support or a spring anchor from 'position'"
    )
    stiffness: PositiveFloat | None = Field(
        None, description="spring ends: stiffness k (N m-1) of the linear spring tying the end to its anchor"
    )
    damping: NonNegativeFloat | None = Field(
        None, description="spring ends: dashpot coefficient c (N s m-1) in parallel with the spring (default 0)"
    )
    release_time: FiniteFloat | None = Field(
        None, description="a fixed end becomes free at this time (s) (its reaction vanishes)"
    )
    force: Union[Vector, TimeFunction, None] = Field(
        None, description="applied end force on the string (N) (kind = 'force'): vector or time function"
    )
    mass: NonNegativeFloat | None = Field(
        None, description="point mass M (kg) carried by an end that is not held (free, force, spring)"
    )
    volume: NonNegativeFloat | None = Field(
        None, description="displaced volume V (m3) of the end's body: buoyancy rho_f V g in a [fluid]"
    )
    drag_area: NonNegativeFloat | None = Field(
        None, description="drag area C_d A (m2) of the end's body: quadratic drag on the velocity relative to the current"
    )

    @model_validator(mode="after")
    def _kind_fields(self) -> "EndSpec":
        allowed, required = _END_KEYS[self.kind]
        for key in sorted(required):
            if getattr(self, key) is None:
                what = "a list of 2 or 3 numbers" if key == "position" else (
                    "a vector or a time function" if key == "force" else "a positive number")
                raise ValueError(f"kind = '{self.kind}' needs '{key}' ({what})")
        for key in ("position", "motion", "release_time", "force", "stiffness", "damping", *sorted(_MASS_KEYS)):
            if key in _MASS_KEYS and self.kind == "fixed" and getattr(self, key) is not None:
                raise ValueError(
                    f"'{key}': a held end (kind = 'fixed') carries no point mass, its support moves it; "
                    "give it to an end of kind 'free', 'force' or 'spring', or to [[masses]]"
                )
            if key not in allowed and getattr(self, key) is not None:
                takes = sorted(k for k, (keys, _) in _END_KEYS.items() if key in keys)
                raise ValueError(
                    f"'{key}' is only allowed with kind = {' or '.join(repr(k) for k in takes)}, not '{self.kind}'"
                )
        if self.kind == "spring" and self.damping is None:
            self.damping = 0.0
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
    a: EndSpec = Field(default_factory=lambda: EndSpec(kind="fixed", position=[0.0, 0.0]),
                       description="the end at s = 0 (without [ends.a]: fixed at the origin)")
    b: EndSpec = Field(default_factory=lambda: EndSpec(kind="free"),
                       description="the end at s = l (without [ends.b]: free)")


class MeshSpec(_Section):
    segments: Annotated[int, Field(ge=2, le=200_000)] = Field(
        200, description="number N of segments of the discrete chain (N + 1 nodes)"
    )
    spacing: Literal["uniform", "curvature", "tension"] = Field(
        "uniform",
        description=(
            "node spacing in s: 'uniform', 'curvature' (refined where the static shape of the "
            "case bends, density ~ curvature^(2/3)) or 'tension' (refined where the static tension "
            "is low, density ~ tension^(-1/2): towards a free end; for modal analysis); both need a "
            "static solution of the case"
        ),
    )


class DampingSpec(_Section):
    """``[damping]``: viscous drag, Kelvin-Voigt internal damping, transverse relaxation.

    Each quantity is given either as an absolute value (``drag``, ``internal``,
    ``transverse``) or relative to the case (``drag_rate``, ``internal_ratio``,
    ``transverse_ratio``), not both; with neither, the relative default applies
    (:mod:`catenaria.physics.damping` resolves the effective values).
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
    amplitude: Vector = Field(description="displacement amplitude vector (m), one component per axis")
    mode: Annotated[int, Field(ge=1, le=1000)] = Field(1, description="number of half sine waves along s")


class ModeStartSpec(_Section):
    """A natural mode to start from: ``{number = k, amplitude = a}`` (see :func:`catenaria.modes`)."""

    number: Annotated[int, Field(ge=1, le=10_000)] = Field(description="mode number (1 = lowest frequency)")
    amplitude: FiniteFloat = Field(
        description="largest node displacement (mode) in m, or largest node speed (velocity_mode) in m s-1"
    )


class InitialSpec(_Section):
    """``[initial]``: the starting shape (at rest unless velocity is given)."""

    shape: Literal["straight", "parabola", "static", "file"] | None = Field(
        None,
        description=(
            "default: what fits the ends, 'parabola' between two supports closer than the length, "
            "else 'straight' (taut between two supports; hanging down from the one fixed end)"
        ),
    )
    file: str | None = Field(None, description="path of a catenaria netCDF output whose last state starts the run (shape = 'file')")
    direction: Vector | None = Field(
        None, description="for 'straight' with a free or forced end: direction from end a (normalised)"
    )
    perturbation: PerturbationSpec | None = Field(
        None, description="displacement amplitude * sin(mode pi s / l) (m) added to the shape"
    )
    mode: ModeStartSpec | None = Field(
        None, description="shape 'static' plus amplitude * (shape of natural mode 'number', largest displacement 1)"
    )
    velocity_mode: ModeStartSpec | None = Field(
        None, description="initial velocity amplitude * (shape of natural mode 'number', largest speed 1)"
    )

    @model_validator(mode="after")
    def _file(self) -> "InitialSpec":
        if self.shape == "file" and not self.file:
            raise ValueError("shape = 'file' needs 'file' (path of a catenaria netCDF output)")
        if self.shape != "file" and self.file is not None:
            raise ValueError("'file' is only used with shape = 'file'")
        for key in ("mode", "velocity_mode"):
            if getattr(self, key) is not None and self.shape != "static":
                raise ValueError(f"'{key}' starts from the static shape: it needs shape = 'static', not {self.shape!r}")
        return self

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and not any(v):
            raise ValueError("must not be the zero vector (it gives the direction, normalised)")
        return v


class RunSpec(_Section):
    """``[run]``: time span, output, tolerances, settling."""

    t_end: PositiveFloat = Field(100.0, description="end time of the run (s)")
    output_interval: PositiveFloat = Field(0.5, description="time between output records (s)")
    stop_when_settled: bool = Field(
        False, description="stop before t_end once the string has settled (see settle_tolerance)"
    )
    rtol: Annotated[float, Field(ge=1e-14, le=1e-2)] = Field(1e-6, description="IDA relative tolerance")
    atol: Annotated[float, Field(gt=0, le=1.0)] = Field(
        1e-9,
        description=(
            "IDA absolute tolerance, relative to the case's scales (dimensionless): positions get "
            "atol l, velocities atol sqrt(g l + SE / lam), energies atol x mass x that speed squared"
        ),
    )
    max_num_steps: Annotated[int, Field(ge=10)] | None = Field(
        None,
        description=(
            "window of the step limit: every this many step attempts the run fails if, at that "
            "window's pace, reaching t_end would take more than 1000 windows (stuck), else it goes on; "
            "default max(100000, 100 N): a release from slack takes steps in proportion to its N "
            "segments' snaps"
        ),
    )
    max_step: NonNegativeFloat = Field(0.0, description="largest IDA time step (s); 0 = no limit")
    linsolver: Literal["auto", "band", "sparse"] = Field(
        "auto",
        description=(
            "IDA linear solver: 'band' (2-3x faster per step; scikit-sundae keeps a dense NEQ x NEQ "
            "template, of which only the band is resident), 'sparse' (SuperLU_MT), 'auto' = band while "
            "that template takes at most 4 GiB of address space (N <= 3860 for the 2-D elastic string), "
            "sparse above"
        ),
    )
    settle_tolerance: Annotated[float, Field(gt=0, le=1e-1)] = Field(
        1e-10,
        description=(
            "settled when every node speed is below settle_tolerance x sqrt(a l) and the largest net "
            "force per unit mass below settle_tolerance x a, a = g + SE / (lam l) (dimensionless)"
        ),
    )
    settle_dwell: NonNegativeFloat = Field(
        1.0, description="the settle criteria must hold this long (s) before the run stops"
    )
    method: Literal["auto", "ida", "imex", "settle"] = Field(
        "auto",
        description=(
            "time integration: 'ida' (SUNDIALS IDA, implicit BDF, every phase), 'imex' (compiled "
            "one-step ROS34PW2, linearly implicit, third order, with step control and the slack/taut "
            "switches located; elastic string with still or free ends and constant gravity), 'auto' = "
            "imex while the line moves, IDA once it is nearly at rest or in a phase imex "
            "does not take; the redistribution model always runs on IDA; the file's 'method' "
            "attribute says what ran; 'settle' = 'auto' that starts each phase on backward Euler with the "
            "slack/taut snaps captured at the steps' ends (not located; steps independent of N): the "
            "fastest way to the settled shape, a first-order transient (see docs/guide/performance.md)"
        ),
    )
    kernels: Literal["compiled", "numpy"] = Field(
        "compiled",
        description=(
            "residual and Jacobian: 'compiled' (numba kernels, cached after the first run; numpy if "
            "numba is missing) or 'numpy' (the vectorised reference implementation)"
        ),
    )


class Case(BaseModel):
    """A complete, validated simulation case.

    Build one with :func:`load_case` (file or mapping, with overrides).

    Examples
    --------
    >>> case = cat.load_case({"ends": {"b": {"kind": "fixed", "position": [0.8, 0.0]}}})
    >>> case.dimension, case.string.mass
    (2, 1.0)
    >>> case.initial.shape  # resolved from the ends: two supports closer than the length
    'parabola'
    >>> print(case.to_toml().splitlines()[0])
    title = "untitled"
    """

    model_config = ConfigDict(extra="forbid", validate_default=True)

    title: str = Field("untitled", description="free text, written to the output files")
    string: StringSpec = Field(default_factory=StringSpec, description="the string law and its constants")
    gravity: GravitySpec = Field(default_factory=GravitySpec, description="uniform gravity along -z")
    fields: list[FieldSpec] = Field(
        default_factory=list, description="external fields added to gravity ([[fields]] tables)"
    )
    fluid: FluidSpec | None = Field(None, description="the fluid the line is immersed in ([fluid]); none: in vacuum")
    masses: list[MassSpec] = Field(
        default_factory=list, description="point masses along the line ([[masses]] tables)"
    )
    seabed: SeabedSpec | None = Field(None, description="a seabed plane the line rests on (none by default)")
    surfaces: list[SurfaceSpec] = Field(
        default_factory=list, description="surfaces the string is constrained to ([[surfaces]] tables)"
    )
    ends: EndsSpec = Field(default_factory=EndsSpec, description="the end conditions at s = 0 (a) and s = l (b)")
    mesh: MeshSpec = Field(default_factory=MeshSpec, description="the discretisation in s")
    damping: DampingSpec = Field(default_factory=DampingSpec, description="viscous, internal and transverse damping")
    initial: InitialSpec = Field(default_factory=InitialSpec, description="the initial state of a run")
    run: RunSpec = Field(default_factory=RunSpec, description="time span, output, solver tolerances, settling")

    @model_validator(mode="after")
    def _consistency(self) -> "Case":
        a, b = self.ends.a, self.ends.b
        # every vector of the case, by its field name: they must agree on 2 (x, z) or 3 (x, y, z)
        vectors: dict[str, int] = {}
        for end_name, end in (("a", a), ("b", b)):
            if end.position is not None:
                vectors[f"ends.{end_name}.position"] = len(end.position)
            if end.force is not None:
                vectors[f"ends.{end_name}.force"] = end.force_function.vector_length()
            if end.motion is not None:
                vectors[f"ends.{end_name}.motion"] = end.motion.vector_length()
        for k, spec in enumerate(self.fields):
            for key, n in spec.vectors().items():
                vectors[f"fields[{k}].{key}"] = n
        if self.fluid is not None and self.fluid.current is not None:
            vectors["fluid.current"] = self.fluid.current_function.vector_length()
        if self.initial.direction is not None:
            vectors["initial.direction"] = len(self.initial.direction)
        if self.initial.perturbation is not None:
            vectors["initial.perturbation.amplitude"] = len(self.initial.perturbation.amplitude)
        if self.seabed is not None and self.seabed.point is not None:
            vectors["seabed.point"] = len(self.seabed.point)
        for k, spec in enumerate(self.surfaces):
            for key, n in spec.vectors().items():
                vectors[f"surfaces[{k}].{key}"] = n
        for name, n in vectors.items():
            if n not in (2, 3):
                raise ValueError(f"{name} has {n} components; vectors have 2 (x, z) or 3 (x, y, z)")
        first = next(iter(vectors.items()), None)
        for name, n in vectors.items():
            if first is not None and n != first[1]:
                raise ValueError(
                    f"{first[0]} has {first[1]} components, {name} has {n}; all vectors of a case "
                    "must have 2 (x, z) or all 3 (x, y, z) components"
                )
        for k, spec in enumerate(self.fields):
            if spec.kind == "rotation" and len(spec.axis) != 3:  # type: ignore[arg-type]
                raise ValueError(
                    f"fields[{k}].axis has {len(spec.axis)} components: a rotating frame needs a 3-D case "  # type: ignore[arg-type]
                    "(3 components: the Coriolis force leaves the plane of a planar motion)"
                )
        if a.kind != "fixed" and b.kind != "fixed":
            raise ValueError(
                f"at least one end must be fixed; got ends.a.kind = '{a.kind}', ends.b.kind = '{b.kind}'"
            )
        for k, spec in enumerate(self.masses):
            if spec.s > self.string.length:
                raise ValueError(
                    f"masses[{k}].s = {spec.s:g} is outside the line: it must lie in [0, string.length = "
                    f"{self.string.length:g}]"
                )
            for name, end, at in (("a", a, 0.0), ("b", b, self.string.length)):
                if spec.s == at and end.kind == "fixed":
                    raise ValueError(
                        f"masses[{k}].s = {spec.s:g} is at end {name}, which is held (kind = 'fixed'): "
                        "a held node carries no point mass"
                    )
        model = MODELS[self.string.model]
        if self.string.table is not None and not model.tabulated_laws:
            raise ValueError(
                "string.stiffness: a tension table is for the elastic model only; the redistribution "
                "model's springs are linear (give a number)"
            )
        if self.seabed is not None:
            self._above_seabed()
        if self.surfaces:
            self._on_surfaces()
        if self.initial.shape is None:
            self._default_shape()
        if self.string.compression != "spring" and not model.tension_only:
            raise ValueError(
                f"string.compression = '{self.string.compression}' is only for the elastic model; the "
                "redistribution springs carry compression (allowed: 'spring')"
            )
        if model.holds_length:
            if a.kind == "fixed" and b.kind == "fixed":
                chord = math.dist(a.position, b.position)  # type: ignore[arg-type]
                if chord > self.string.length:
                    raise ValueError(
                        f"ends.b.position: the chord between the fixed ends is {chord:.6g} but the "
                        f"redistribution wire has fixed length string.length = {self.string.length:.6g}; "
                        "the wire cannot reach (the chord must be <= length)"
                    )
        return self

    def _above_seabed(self) -> None:
        """Supports and anchors must not lie below the seabed (a penetration of round-off is the seabed itself)."""
        n, c = self.seabed.plane(self.dimension)
        scale = max(self.string.length, abs(c))
        for name, end in (("a", self.ends.a), ("b", self.ends.b)):
            if end.position is None:
                continue
            gap = float(n @ np.asarray(end.position, dtype=float)) - c
            if gap < -1e-9 * scale:
                raise ValueError(
                    f"ends.{name}.position = {end.position} lies {-gap:.6g} m below the seabed "
                    f"({'depth = ' + repr(self.seabed.depth) if self.seabed.depth is not None else 'its plane'}); "
                    "a support must be on or above it"
                )

    def _on_surfaces(self) -> None:
        """Held ends lie on every bilateral surface and outside every unilateral one; the surface is one."""
        from .physics.surfaces import ON_SURFACE, surface_from_spec

        dim = self.dimension
        for k, spec in enumerate(self.surfaces):
            where = f"surfaces[{k}]"
            if spec.kind == "cylinder":
                if len(spec.axis) != 3:  # type: ignore[arg-type]
                    raise ValueError(f"{where}.axis has {len(spec.axis)} components; a cylinder's axis has 3 "  # type: ignore[arg-type]
                                     "(in a 2-D case [0, 1, 0]: the circle it cuts in the x-z plane)")
                if dim == 2:
                    a = np.asarray(spec.axis, dtype=float)
                    if abs(a[0]) + abs(a[2]) > 1e-12 * abs(a[1]):
                        raise ValueError(f"{where}.axis = {spec.axis}: in a 2-D case (x, z) a cylinder's axis is "
                                         "y, [0, 1, 0] (the motion stays in the x-z plane)")
            surface = surface_from_spec(spec, dim, where)
            scale = self.string.length
            for name, end in (("a", self.ends.a), ("b", self.ends.b)):
                if end.kind != "fixed" or end.position is None:
                    continue
                r = np.asarray(end.position, dtype=float)
                g = float(surface.value(r))
                if spec.side == "both" and abs(g) > ON_SURFACE * scale:
                    raise ValueError(f"ends.{name}.position = {end.position} is not on {where} (kind = "
                                     f"'{spec.kind}', side = 'both'): g = {g:.6g}; a held end of a string on a "
                                     "surface must lie on it")
                if spec.side == "outside" and g < -ON_SURFACE * scale:
                    raise ValueError(f"ends.{name}.position = {end.position} is inside {where} (kind = "
                                     f"'{spec.kind}', side = 'outside'): g = {g:.6g}; it must be on or outside it")
                if not float(np.linalg.norm(surface.gradient(r))) > 0:
                    raise ValueError(f"ends.{name}.position = {end.position} is a singular point of {where} "
                                     "(its gradient vanishes there): the surface has no normal at that end")

    def _default_shape(self) -> None:
        """Resolve an unset ``initial.shape`` to the shape that fits the ends (written to the output)."""
        a, b, init = self.ends.a, self.ends.b, self.initial
        anchored = ("fixed", "spring")  # a spring end starts at its anchor
        if a.kind in anchored and b.kind in anchored:
            chord = math.dist(a.position, b.position)  # type: ignore[arg-type]
            init.shape = "parabola" if chord < self.string.length else "straight"
            return
        init.shape = "straight"
        if init.direction is None:  # hang from the fixed end; direction points from end a to end b
            down = [0.0] * self.dimension
            down[-1] = -1.0 if a.kind in anchored else 1.0
            init.direction = down
            forced = b if b.kind == "force" else a if a.kind == "force" else None
            if MODELS[self.string.model].holds_length and forced is not None and forced.force_function is not None:
                # The wire starts with a uniform stretch, so its consistent Theta makes the tension uniform and
                # equal to F . e at the forced end: hanging straight down, an upward end force puts the whole
                # wire in compression, at the switch T = 0 of the transverse relaxation, and the tension then
                # swings through zero until IDA's step collapses. Start along the force instead: the tangent
                # of every static state at a force end is parallel to its force (T e = F), and the start is
                # taut (T = |F|). Along +F from end a to a forced end b; along -F from a forced end a to b.
                force = [float(c) for c in forced.force_function.value(0.0)]
                size = math.hypot(*force)
                if size > 0 and math.isfinite(size):
                    sign = 1.0 if forced is b else -1.0
                    init.direction = [sign * c / size for c in force]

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
            if spec.kind in ("fixed", "spring"):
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
        for spec, field in zip(self.fields, data.get("fields", [])):
            if spec.force is not None:
                field["force"] = [float(v) for v in spec.force_function.value(t)]
            for key in ("mu", "omega"):
                if getattr(spec, key) is not None:
                    field[key] = float(spec.scalar_function(key).value(t)[0])
        if self.fluid is not None and self.fluid.current is not None:
            data["fluid"]["current"] = [float(v) for v in self.fluid.current_function.value(t)]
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
        >>> stiffer = case.updated({"mesh.segments": 100, "string.stiffness": 2.0})
        >>> stiffer.mesh.segments, stiffer.string.stiffness, case.mesh.segments
        (100, 2.0, 10)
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
        raise CaseError(f"override key {_short(key)}: empty component in dotted key")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            raise CaseError(f"override key {_short(key)}: '{part}' holds a value, not a table")
        node = child
    node[parts[-1]] = value


#: longest echo of an offending value in an error message
ECHO_LIMIT = 80
#: most problems listed by one validation message (the first ones; the count of the rest follows)
MAX_CLAUSES = 4


def _short(value: Any) -> str:
    """``repr(value)``, cut to :data:`ECHO_LIMIT` characters with an ellipsis."""
    text = repr(value)
    return text if len(text) <= ECHO_LIMIT else text[: ECHO_LIMIT - 3] + "..."


def _line_of(text: str, index: int) -> int:
    return text.count("\n", 0, index) + 1


def _deepest_line(text: str) -> tuple[int, int]:
    """Nesting depth of ``[`` / ``{`` and the line where it is deepest (brackets in strings count too:
    this only locates the culprit of a RecursionError for the message)."""
    depth = best = 0
    where = 0
    for i, ch in enumerate(text):
        if ch in "[{":
            depth += 1
            if depth > best:
                best, where = depth, i
        elif ch in "]}":
            depth -= 1
    return best, _line_of(text, where)


def parse_toml(data: bytes | str, origin: str) -> dict[str, Any]:
    """Parse TOML text; every failure to decode or parse becomes one :class:`CaseError`.

    This is the single reader of case text (files and ``--set`` literals):
    invalid UTF-8, TOML syntax errors, integer literals beyond Python's digit
    limit and nesting too deep for the parser all give a one-line message
    naming ``origin`` and the line.

    Parameters
    ----------
    data : bytes or str
        The TOML document (bytes are decoded as UTF-8, as TOML requires).
    origin : str
        What the text is, for the message (``"case file 'x.toml'"``, ``"--set 'a=b'"``).
    """
    if isinstance(data, bytes):
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as err:
            line = data.count(b"\n", 0, err.start) + 1
            raise CaseError(
                f"{origin}: not valid UTF-8 (TOML files are UTF-8 text): byte "
                f"{data[err.start:err.start + 1]!r} at line {line}"
            ) from None
    else:
        text = data
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{origin}: not valid TOML: {err}") from None
    except RecursionError:
        depth, line = _deepest_line(text)
        raise CaseError(
            f"{origin}: arrays or tables nested {depth} deep at line {line}; too deep to read "
            "(a case needs at most 3 levels)"
        ) from None
    except ValueError as err:  # int() beyond sys.get_int_max_str_digits()
        match = re.search(r"[0-9][0-9_]{%d,}" % (getattr(sys, "get_int_max_str_digits", lambda: 4300)() or 4300), text)
        where = f" at line {_line_of(text, match.start())}" if match else ""
        raise CaseError(f"{origin}: a number literal{where} cannot be read: {str(err).split(';')[0]}") from None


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
        raise CaseError(f"--set {_short(text)}: expected dotted.key=value")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise CaseError(f"--set {_short(text)}: missing key before '='")
    origin = f"--set {_short(text)}"
    try:
        return key, parse_toml(f"v = {raw}", origin)["v"]
    except CaseError:
        if not raw or raw[0] in "[{\"'+-.0123456789":
            raise  # meant as an array, table, string or number: the TOML error says what is wrong
        return key, raw  # a bare word such as redistribution or fixed


def _format_validation_error(err: ValidationError, model: type[BaseModel]) -> str:
    errors = err.errors()
    # A vector-or-time-function field reports a failure per union branch; when
    # the time-function branch has something specific to say, the generic
    # "not a list" of the vector branch is noise.
    union_fields = {tuple(map(str, e["loc"][: e["loc"].index("list[float]")]))
                    for e in errors if "list[float]" in e["loc"]}
    lines = []
    unknown: dict[tuple[str, ...], list[str]] = {}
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
        # keys are echoed as written unless they hold control characters (one line, always)
        field = ".".join(p if p.isprintable() else repr(p) for p in loc) or "<case>"
        if len(field) > ECHO_LIMIT:  # an unknown key can be any length
            field = field[: ECHO_LIMIT - 3] + "..."
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        if len(msg) > 4 * ECHO_LIMIT:  # pydantic echoes some inputs inside its message (a union's tag)
            msg = msg[: 4 * ECHO_LIMIT - 3] + "..."
        if e["type"] == "extra_forbidden":  # grouped per table below
            unknown.setdefault(tuple(loc[:-1]), []).append(field)
        elif e["type"] == "missing":
            lines.append(f"{field}: required field is missing")
        elif isinstance(e.get("input"), dict) or e.get("input") is None:
            lines.append(f"{field}: {msg}" if loc else msg)  # a whole-case check names its fields itself
        else:
            lines.append(f"{field} = {_short(e['input'])}: {msg}")
    for table, fields in unknown.items():
        known = ", ".join(_known_keys(model, list(table)))
        if len(fields) == 1:
            lines.append(f"{fields[0]}: unknown key; known keys here: {known}")
        else:
            more = f" (and {len(fields) - 3} more)" if len(fields) > 3 else ""
            lines.append(f"{', '.join(fields[:3])}{more}: unknown keys; known keys here: {known}")
    # one line (the CLI prints one line per error), one clause per field, at most MAX_CLAUSES
    clauses = list(dict.fromkeys(line.replace("\n", " ") for line in lines))
    more = f"; and {len(clauses) - MAX_CLAUSES} more" if len(clauses) > MAX_CLAUSES else ""
    return "invalid case: " + "; ".join(clauses[:MAX_CLAUSES]) + more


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
    """Validate plain data into a :class:`Case`; raises :class:`CaseError`.

    Examples
    --------
    >>> from catenaria.case import case_from_dict
    >>> case_from_dict({"mesh": {"segments": 20}}).mesh.segments
    20
    """
    try:
        return Case.model_validate(copy.deepcopy(dict(data)))
    except ValidationError as err:
        raise CaseError(_format_validation_error(err, Case)) from None
    except RecursionError:
        raise CaseError("invalid case: values nested too deep to validate (a case needs at most 3 levels)") from None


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

    Examples
    --------
    >>> import catenaria as cat
    >>> case = cat.load_case("cases/sag/default.toml", {"mesh.segments": 50})
    >>> case.mesh.segments, case.string.model
    (50, 'elastic')
    >>> cat.load_case({"string": {"stiffness": -1}})
    Traceback (most recent call last):
    ...
    catenaria.errors.CaseError: invalid case: string.stiffness = -1: must be a positive number or 'inf'
    """
    if isinstance(source, Mapping):
        try:
            data: dict[str, Any] = copy.deepcopy(dict(source))
        except RecursionError:
            raise CaseError("invalid case: values nested too deep to read (a case needs at most 3 levels)") from None
    else:
        path = Path(source)
        try:
            raw = path.read_bytes()
        except OSError as err:
            raise CaseError(f"case file {str(path)!r}: cannot be read ({err.strerror})") from None
        data = parse_toml(raw, f"case file {str(path)!r}")
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, value)
    return case_from_dict(data)


__all__ = [
    "Case",
    "StringSpec",
    "GravitySpec",
    "FieldSpec",
    "FluidSpec",
    "MassSpec",
    "EndSpec",
    "MeshSpec",
    "DampingSpec",
    "InitialSpec",
    "RunSpec",
    "load_case",
    "case_from_dict",
    "parse_override",
    "parse_toml",
    "Constant",
    "FiniteFloat",
]
