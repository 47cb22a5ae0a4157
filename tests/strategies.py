"""Hypothesis strategies for catenaria input: case dicts, TOML texts, damaged bytes, overrides.

Reusable by every property test of the project's input paths (cases here,
output files in the readers' tests). Three families:

* :func:`case_dicts` - structurally valid cases (the validator may still
  reject a combination, e.g. a redistribution chord longer than ``l``), with
  magnitudes drawn log-uniformly over ``decades`` around 1 so that tiny
  threads and kilometre lines are both generated;
* :func:`invalid_case_dicts` - valid cases with one to three mutations (a
  value replaced by junk of another type or an extreme magnitude, an
  unknown key, a key removed);
* :func:`toml_documents` - the TOML text of either, as bytes, optionally
  damaged (bytes inserted or cut, invalid UTF-8, a 5000-digit integer,
  arrays nested thousands deep, truncation).

The fuzz profile (``CATENARIA_FUZZ=1``, ``make fuzz``) widens ``decades``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import tomli_w
from hypothesis import strategies as st

#: ``make fuzz`` sets this: many more examples, wider magnitudes
FUZZ = os.environ.get("CATENARIA_FUZZ", "") not in ("", "0")
#: decades of magnitudes around 1 drawn by default (the fuzz profile goes further)
DECADES = 12 if FUZZ else 3


def examples(n: int) -> int:
    """``n`` examples in the test suite, 25 n under ``make fuzz``."""
    return 25 * n if FUZZ else n


def magnitudes(decades: int = DECADES) -> st.SearchStrategy[float]:
    """Positive floats, log-uniform over ``10**-decades .. 10**decades``, plus the plain 1."""
    return st.one_of(
        st.just(1.0),
        st.floats(-decades, decades, allow_nan=False).map(lambda e: float(10.0**e)),
    )


def signed(decades: int = DECADES) -> st.SearchStrategy[float]:
    """Floats of either sign (and zero) with magnitudes as :func:`magnitudes`."""
    return st.one_of(st.just(0.0), st.tuples(st.sampled_from([-1.0, 1.0]), magnitudes(decades)).map(
        lambda p: p[0] * p[1]))


def vectors(dim: int, scale: float = 1.0, decades: int = DECADES) -> st.SearchStrategy[list[float]]:
    """Vectors of ``dim`` components of size ~ ``scale``."""
    return st.lists(signed(decades).map(lambda v: v * scale), min_size=dim, max_size=dim)


def _down(dim: int) -> list[float]:
    return [0.0] * (dim - 1) + [-1.0]


@st.composite
def time_functions(draw, dim: int, scale: float, t_scale: float) -> dict[str, Any]:
    """A constant, ramp, sine or table time function of vectors ~ ``scale`` over times ~ ``t_scale``."""
    vec = vectors(dim, scale, 2)
    kind = draw(st.sampled_from(["constant", "ramp", "sine", "table"]))
    if kind == "constant":
        return {"type": "constant", "value": draw(vec)}
    if kind == "ramp":
        t0 = draw(st.floats(0.0, 0.5)) * t_scale
        return {"type": "ramp", "start": draw(vec), "end": draw(vec), "t0": t0,
                "t1": t0 + draw(st.floats(0.0, 1.0)) * t_scale}
    if kind == "sine":
        return {"type": "sine", "amplitude": draw(vec), "frequency": draw(magnitudes(1)) / t_scale}
    n = draw(st.integers(2, 4))
    times = sorted(draw(st.lists(st.floats(0.0, 2.0), min_size=n, max_size=n, unique=True)))
    return {"type": "table", "times": [t * t_scale for t in times], "values": [draw(vec) for _ in times]}


@st.composite
def case_dicts(draw, decades: int = DECADES, max_segments: int = 10, dynamic: bool = True) -> dict[str, Any]:
    """A structurally valid case as plain data.

    Parameters
    ----------
    decades : int
        Magnitudes of length, density, stiffness, gravity and forces are
        drawn over ``10**-decades .. 10**decades`` around the case's own scales.
    max_segments : int
        Largest ``mesh.segments`` (runs stay cheap).
    dynamic : bool
        Also draw time functions (moving supports, ramped forces), releases
        and an ``initial`` section; False keeps the case static.
    """
    dim = draw(st.sampled_from([2, 3]))
    model = draw(st.sampled_from(["elastic", "redistribution"]))
    length = draw(magnitudes(decades))
    density = draw(magnitudes(decades))
    g = draw(st.one_of(st.just(1.0), st.just(0.0), magnitudes(decades)))
    weight = density * g * length  # w l
    # stiffness relative to w l: far below, near and far above the redistribution threshold
    stiffness: Any = draw(magnitudes(decades)) * (weight if weight > 0 else 1.0)
    if not dynamic and draw(st.booleans()):
        stiffness = "inf"
    elif model == "elastic" and draw(st.integers(0, 5)) == 0:  # a nonlinear rope: strain-tension table
        strains = sorted(draw(st.lists(st.floats(1e-4, 1.0), min_size=1, max_size=4, unique=True)))
        tensions = sorted(draw(st.lists(st.floats(1e-3, 1e3), min_size=len(strains), max_size=len(strains),
                                        unique=True)))
        stiffness = {"table": [[0.0, 0.0]] + [[e, t * float(stiffness) * e] for e, t in zip(strains, tensions)]}
    origin = draw(vectors(dim, length, 1))
    kinds = draw(st.sampled_from([("fixed", "fixed"), ("fixed", "free"), ("fixed", "force"),
                                  ("free", "fixed"), ("force", "fixed"), ("fixed", "spring"), ("spring", "fixed")]))
    se = float(stiffness) if not isinstance(stiffness, dict) else stiffness["table"][1][1] / stiffness["table"][1][0]
    t_scale = math.sqrt(length / g) if g > 0 else math.sqrt(density * length**2 / min(se, 1e300))
    ends: dict[str, Any] = {}
    for name, kind in zip("ab", kinds):
        end: dict[str, Any] = {"kind": kind}
        if kind == "fixed":
            if name == "a" or kinds[0] != "fixed":
                end["position"] = origin
            else:  # the chord as a fraction of the length, in a random direction
                direction = draw(vectors(dim, 1.0, 1).filter(lambda v: any(v)))
                norm = math.sqrt(sum(c * c for c in direction))
                chord = draw(st.floats(0.0, 1.2)) * length
                end["position"] = [o + chord * c / norm for o, c in zip(origin, direction)]
            if dynamic and draw(st.integers(0, 5)) == 0:
                end["motion"] = draw(time_functions(dim, 0.1 * length, t_scale))
        elif kind == "spring":  # anchored like a support, tied by a spring k ~ (w l / l) * magnitude
            end["position"] = [o + length * c for o, c in zip(origin, draw(vectors(dim, 1.0, 0)))]
            end["stiffness"] = draw(magnitudes(decades)) * (weight / length if weight > 0 else 1.0)
            if draw(st.booleans()):
                end["damping"] = draw(magnitudes(decades)) * end["stiffness"] * t_scale
        elif kind == "force":
            scale = draw(magnitudes(decades)) * (weight if weight > 0 else 1.0)
            if dynamic and draw(st.booleans()):
                end["force"] = draw(time_functions(dim, scale, t_scale))
            else:
                end["force"] = draw(vectors(dim, scale, 1))
        ends[name] = end
    case: dict[str, Any] = {
        "title": draw(st.text(max_size=20)),
        "string": {"model": model, "length": length, "density": density, "stiffness": stiffness},
        "gravity": {"g": g},
        "ends": ends,
        "mesh": {"segments": draw(st.integers(2, max_segments))},
    }
    # the physics of issues 17-18 (fields, a fluid, point masses, a seabed), each now and then
    lowest = min((e["position"][-1] for e in ends.values() if "position" in e), default=origin[-1])
    if draw(st.integers(0, 5)) == 0:
        fields = []
        for _ in range(draw(st.integers(1, 2))):
            kind = draw(st.sampled_from(["uniform", "central"] + (["rotation"] if dim == 3 else [])))
            if kind == "uniform":
                fields.append({"kind": "uniform", "force": draw(vectors(dim, weight / length if weight > 0 else 1.0, 1))})
            elif kind == "central":
                far = draw(magnitudes(1)) * 10.0 * length
                centre = [o for o in origin[:-1]] + [origin[-1] - far]
                fields.append({"kind": "central", "centre": centre, "mu": draw(magnitudes(decades)) * (g or 1.0) * far**2})
            else:
                fields.append({"kind": "rotation", "axis": draw(vectors(3, 1.0, 0)), "omega": draw(signed(1)) / t_scale})
        case["fields"] = fields
    if draw(st.integers(0, 5)) == 0:
        case["string"]["diameter"] = draw(magnitudes(1)) * 0.01 * length
        case["fluid"] = {"density": draw(magnitudes(1)) * density / (0.785e-4 * length**2)}
        if draw(st.booleans()):
            case["fluid"]["current"] = draw(vectors(dim, 0.1 * length / t_scale, 1))
    if draw(st.integers(0, 7)) == 0:
        case["masses"] = [{"s": draw(st.floats(-0.1, 1.1)) * length, "mass": draw(magnitudes(1)) * density * length}]
    for end in ends.values():
        if end["kind"] != "fixed" and draw(st.integers(0, 7)) == 0:
            end["mass"] = draw(magnitudes(1)) * density * length
    if draw(st.integers(0, 5)) == 0:  # sometimes above a support (refused), mostly below the line's ends
        seabed = {"depth": -(lowest - draw(st.floats(-0.1, 1.0)) * length), "friction": draw(st.floats(0.0, 1.0))}
        if draw(st.integers(0, 3)) == 0:
            seabed["stiffness"] = draw(magnitudes(decades)) * (weight / length if weight > 0 else 1.0) / (1e-3 * length)
        if draw(st.integers(0, 2)) == 0:  # anisotropic: along the line, sometimes the only friction
            seabed["axial_friction"] = draw(st.floats(0.0, 1.0))
        case["seabed"] = seabed
    if dynamic:
        shape = draw(st.sampled_from([None, None, "straight", "parabola", "static"]))
        initial: dict[str, Any] = {} if shape is None else {"shape": shape}
        if draw(st.integers(0, 3)) == 0:
            initial["direction"] = draw(vectors(dim, 1.0, decades))
        if draw(st.integers(0, 3)) == 0:
            initial["perturbation"] = {"amplitude": draw(vectors(dim, 0.05 * length, 1)),
                                       "mode": draw(st.integers(1, 3))}
        if shape == "static" and draw(st.integers(0, 2)) == 0:  # a mode start (sometimes beyond the chain)
            key = draw(st.sampled_from(["mode", "velocity_mode"]))
            scale = 0.01 * length if key == "mode" else 0.01 * length / t_scale
            initial[key] = {"number": draw(st.integers(1, 2 * (max_segments + 1) * dim + 2)),
                            "amplitude": draw(signed(1)) * scale}
        if initial:
            case["initial"] = initial
        t_end = draw(st.floats(0.05, 0.5)) * t_scale
        case["run"] = {"t_end": t_end, "output_interval": t_end / draw(st.integers(1, 3)),
                       "max_num_steps": 1000, "stop_when_settled": draw(st.booleans())}
        damping = draw(st.sampled_from(["default", "default", "absolute", "relative", "mixed", "both"]))
        if damping == "absolute":
            case["damping"] = {"drag": draw(st.floats(0.0, 5.0)) / t_scale,
                               "internal": draw(st.floats(0.0, 1.0)) * t_scale}
        elif damping != "default":  # the scaled keys; "both" gives a key and its relative twin (refused)
            relative = {"drag_rate": draw(st.floats(0.0, 5.0)), "internal_ratio": draw(st.floats(0.0, 1.0)),
                        "transverse_ratio": draw(st.one_of(st.floats(0.0, 1.0), magnitudes(3)))}
            keep = draw(st.lists(st.sampled_from(sorted(relative)), min_size=1, max_size=3, unique=True))
            case["damping"] = {k: relative[k] for k in keep}
            if damping in ("mixed", "both"):
                absolute = {"drag_rate": "drag", "internal_ratio": "internal", "transverse_ratio": "transverse"}
                twin = absolute[keep[0]]
                if damping == "both":
                    case["damping"][twin] = draw(st.floats(0.0, 1.0))
                else:
                    others = [a for r, a in absolute.items() if r not in keep]
                    if others:
                        case["damping"][others[0]] = draw(st.floats(0.0, 1.0)) * t_scale
        if draw(st.integers(0, 3)) == 0:
            case["run"]["kernels"] = draw(st.sampled_from(["compiled", "numpy"]))
        if draw(st.integers(0, 3)) == 0:  # every integrator (imex and settle refuse what they cannot take)
            case["run"]["method"] = draw(st.sampled_from(["auto", "ida", "imex", "settle"]))
        if draw(st.integers(0, 3)) == 0:  # the redistribution model refuses all but "spring"
            case["string"]["compression"] = draw(st.sampled_from(["spring", "slack", "tension_only"]))
        if kinds[1] == "fixed" and draw(st.integers(0, 5)) == 0:
            case["ends"]["b"]["release_time"] = draw(st.floats(0.1, 0.9)) * t_end
        if draw(st.integers(0, 5)) == 0:  # a surface through the origin (end a, when it is held there)
            case["surfaces"] = [draw(surface_specs(dim, origin, length))]
    return case


@st.composite
def surface_specs(draw, dim: int, point: list[float], length: float) -> dict[str, Any]:
    """A ``[[surfaces]]`` table through ``point`` (any kind, side and friction), scaled to ``length``."""
    kind = draw(st.sampled_from(["plane", "sphere", "cylinder", "quadric"]))
    o = np.asarray(point, dtype=float)
    unit = np.asarray(draw(vectors(dim, 1.0, 0).filter(lambda v: any(v))), dtype=float)
    unit /= np.linalg.norm(unit)
    radius = draw(magnitudes(1)) * length
    if kind == "plane":
        spec: dict[str, Any] = {"kind": "plane", "point": list(point), "normal": unit.tolist()}
    elif kind == "sphere":
        spec = {"kind": "sphere", "centre": (o - radius * unit).tolist(), "radius": radius}
    elif kind == "cylinder":
        axis = np.array([0.0, 1.0, 0.0]) if dim == 2 else np.asarray(
            draw(vectors(3, 1.0, 0).filter(lambda v: any(v))), dtype=float)
        axis /= np.linalg.norm(axis)
        across = unit - (unit @ axis) * axis if dim == 3 else unit
        if np.linalg.norm(across) < 1e-3:  # along the axis: any perpendicular
            across = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        across /= np.linalg.norm(across)
        spec = {"kind": "cylinder", "point": (o - radius * across).tolist(), "axis": axis.tolist(), "radius": radius}
    else:
        A = np.asarray(draw(st.lists(st.floats(-1.0, 1.0), min_size=dim * dim, max_size=dim * dim)),
                       dtype=float).reshape(dim, dim) / length
        b = unit * draw(st.floats(0.1, 2.0))
        spec = {"kind": "quadric", "matrix": A.tolist(), "vector": b.tolist(), "constant": -float(o @ A @ o + b @ o)}
    spec["side"] = draw(st.sampled_from(["both", "outside"]))
    if draw(st.booleans()):
        spec["friction"] = draw(st.floats(0.0, 1.0))
    return spec


#: values of other types and extreme magnitudes that replace a field's value
JUNK = st.one_of(
    st.text(max_size=200),
    st.integers(),
    st.integers(min_value=10**300, max_value=10**4000),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 1e308, -1e308, True, False]),
    st.lists(st.floats(), max_size=5),
    st.lists(st.lists(st.integers(), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=10), st.integers(), max_size=3),
    st.recursive(st.integers(), lambda inner: st.lists(inner, max_size=2), max_leaves=30),
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a nested dict (tables and leaves)."""
    out = []
    if isinstance(data, dict):
        for key, value in data.items():
            out.append(prefix + (key,))
            out += _paths(value, prefix + (key,))
    return out


@st.composite
def invalid_case_dicts(draw, decades: int = DECADES) -> dict[str, Any]:
    """A case with one to three mutations (most are invalid; some happen to stay valid)."""
    case = draw(case_dicts(decades))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(case)
        path = draw(st.sampled_from(paths))
        parent = case
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["junk", "junk", "unknown", "delete"]))
        if action == "junk":
            parent[path[-1]] = draw(JUNK)
        elif action == "unknown":
            parent[draw(st.text(min_size=1, max_size=120))] = draw(JUNK)
        else:
            del parent[path[-1]]
    return case


def _toml_safe(data: Any) -> Any:
    """Drop what TOML cannot hold (tomli_w rejects ints beyond 64 bits and non-string keys)."""
    if isinstance(data, dict):
        return {str(k): _toml_safe(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_toml_safe(v) for v in data]
    if isinstance(data, int) and not isinstance(data, bool) and abs(data) >= 2**63:
        return float("inf")
    return data


def toml_bytes(data: dict[str, Any]) -> bytes:
    """The TOML text of a case dict, as UTF-8 bytes."""
    return tomli_w.dumps(_toml_safe(data)).encode("utf-8")


@st.composite
def damaged(draw, text: bytes) -> bytes:
    """``text`` with one kind of damage, or unchanged."""
    kind = draw(st.sampled_from(["none", "insert", "cut", "truncate", "utf8", "digits", "nesting", "replace_line"]))
    at = draw(st.integers(0, len(text)))
    if kind == "insert":
        return text[:at] + draw(st.binary(min_size=1, max_size=20)) + text[at:]
    if kind == "cut":
        return text[:at] + text[at + draw(st.integers(1, 40)):]
    if kind == "truncate":
        return text[:at]
    if kind == "utf8":
        return text[:at] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80"])) + text[at:]
    lines = text.split(b"\n")
    line = draw(st.integers(0, len(lines)))
    if kind == "digits":
        new = b"segments = " + b"7" * draw(st.integers(4301, 6000))
    elif kind == "nesting":
        depth = draw(st.integers(500, 5000))
        new = b"direction = " + b"[" * depth + b"1" + b"]" * depth
    else:
        new = draw(st.binary(max_size=60))
    return b"\n".join(lines[:line] + [new] + lines[line:])


@st.composite
def toml_documents(draw, decades: int = DECADES) -> bytes:
    """Bytes of a case file: valid, invalid or damaged TOML."""
    data = draw(st.one_of(case_dicts(decades), invalid_case_dicts(decades)))
    return draw(damaged(toml_bytes(data)))


@st.composite
def overrides(draw) -> str:
    """A ``--set`` argument: a real or junk dotted key, and a TOML literal, bare word or damage."""
    key = draw(st.one_of(
        st.sampled_from(["mesh.segments", "string.length", "string.stiffness", "string.model",
                         "ends.b.position", "ends.b.kind", "initial.direction", "run.t_end", "gravity.g"]),
        st.text(max_size=30)))
    value = draw(st.one_of(
        st.sampled_from(["8", "0.5", "-1", "inf", "nan", "redistribution", "[0.5, 0]", "[0.5, 0, 0]",
                         "[1e-300, 0]", "{type = 'constant', value = [0, 1]}", "[0.7,0", "1e400"]),
        st.just("9" * 5000),
        st.integers(200, 4000).map(lambda d: "[" * d + "]" * d),
        st.text(max_size=40)))
    return f"{key}={value}"


# ---------------------------------------------------------------------- sweep files
#: dotted keys a sweep may vary, with values that stay cheap (small meshes), plus unknown ones
SWEEP_KEYS = {
    "string.stiffness": st.one_of(magnitudes(2), st.just(-1.0), st.just("stiff")),
    "mesh.segments": st.one_of(st.integers(2, 8), st.just(0), st.just(2.5)),
    "damping.drag": st.floats(0.0, 5.0),
    "damping.internal_ratio": st.floats(0.0, 1.0),
    "gravity.g": st.one_of(st.just(0.0), magnitudes(1)),
    "string.model": st.sampled_from(["elastic", "redistribution", "rubber"]),
    "ends.b.position": st.sampled_from([[0.5, 0.0], [0.7, 0.0], [0.5, 0.0, 0.0], [2.0, 0.0]]),
    "run.t_end": st.one_of(st.floats(0.1, 1.0), st.just(-1.0)),
    "mesh.segmnts": st.integers(2, 8),
    "string": st.just(1.0),
}


@st.composite
def sweep_documents(draw) -> bytes:
    """Bytes of a sweep file over the base case ``base.toml`` (beside it: ``basedir/``, no ``missing.toml``).

    Valid grids and point lists, and everything a user gets wrong: a missing
    or directory base, unknown kind or keys, empty, huge or repeating grids,
    duplicate points, wrong types, bad ``count`` / ``max_points``, damage.
    """
    if draw(st.booleans()):  # a sweep that should validate: known keys, valid and distinct values
        valid = {"string.stiffness": magnitudes(2), "damping.drag": st.floats(0.0, 5.0),
                 "mesh.segments": st.integers(2, 8), "gravity.g": magnitudes(1),
                 "string.model": st.sampled_from(["elastic", "redistribution"])}
        kind = draw(st.sampled_from(["run", "statics", "modes"]))
        doc: dict[str, Any] = {"base": "base.toml", "kind": kind}
        if kind == "modes" and draw(st.booleans()):
            doc["count"] = draw(st.integers(1, 6))
        table = {k: draw(st.lists(valid[k], min_size=1, max_size=3, unique=True))
                 for k in draw(st.lists(st.sampled_from(sorted(valid)), min_size=1, max_size=2, unique=True))}
        if draw(st.booleans()):
            doc["grid"] = table
        else:  # the same values as explicit points (duplicates are refused)
            doc["points"] = [dict(zip(table, combo)) for combo in zip(*table.values())]
        return toml_bytes(doc)
    doc = {}
    base = draw(st.sampled_from(["base.toml"] * 6 + ["missing.toml", "basedir", "", None, 7]))
    if base is not None:
        doc["base"] = base
    kind = draw(st.sampled_from([None, "run", "statics", "statics", "modes", "modes", "static", 3]))
    if kind is not None:
        doc["kind"] = kind
    if draw(st.integers(0, 3)) == 0:
        doc["count"] = draw(st.one_of(st.integers(-1, 12), st.just("six"), st.just(10**6)))
    if draw(st.integers(0, 4)) == 0:
        doc["max_points"] = draw(st.one_of(st.integers(-1, 20), st.just(True), st.just(1.5)))
    if draw(st.integers(0, 3)) == 0:
        doc["set"] = draw(st.one_of(st.just({"mesh.segments": 4}), st.just({"run.t_end": 0.2}),
                                    st.just({"nope": 1}), st.just([1, 2])))
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.text(min_size=1, max_size=20))] = draw(JUNK)
    keys = st.sampled_from(sorted(SWEEP_KEYS))
    layout = draw(st.sampled_from(["grid", "grid", "points", "both", "none", "huge"]))
    if layout in ("grid", "both"):
        grid = {}
        for key in draw(st.lists(keys, min_size=0, max_size=3, unique=True)):
            grid[key] = draw(st.one_of(st.lists(SWEEP_KEYS[key], min_size=0, max_size=3), SWEEP_KEYS[key]))
        doc["grid"] = grid
    if layout == "huge":  # beyond the default max_points: refused before a point is built
        doc["grid"] = {"damping.drag": [0.1 * i for i in range(40)], "gravity.g": [1.0 + i for i in range(40)],
                       "run.t_end": [1.0 + 0.1 * i for i in range(10)]}
    if layout in ("points", "both"):
        points = []
        for _ in range(draw(st.integers(0, 4))):
            point = {k: draw(SWEEP_KEYS[k]) for k in draw(st.lists(keys, min_size=0, max_size=2, unique=True))}
            points.append(point)
        if points and draw(st.booleans()):
            points.append(dict(points[0]))  # a duplicate point
        doc["points"] = points
    return draw(damaged(toml_bytes(doc)))
