"""Sweep specifications: the TOML file (data, never evaluated), its validation and the points.

A sweep file names a base case and the overrides of every point::

    title = "sag against stiffness"          # optional
    base = "../sag/default.toml"             # a case file, relative to this file
    kind = "run"                             # "run" (dynamic), "statics" or "modes"
    count = 6                                # kind = "modes" only: modes per point (default 6)
    [set]                                    # optional: overrides of the base case for every point
    "mesh.segments" = 50
    [grid]                                   # cartesian product of dotted keys ...
    "string.stiffness" = [0.5, 1.0, 2.0]
    "ends.b.position" = [[0.4, 0.0], [0.65, 0.0]]
    # ... or an explicit list of override sets:
    # [[points]]
    # "string.stiffness" = 0.5
    # "mesh.segments" = 40

Every point's case is built and validated here, before anything runs; a
bad point is a :class:`~catenaria.errors.CaseError` naming the point, the
key and the value. Each point gets a stable id derived from its overrides,
which names its run file, so a resumed sweep finds the points already done.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

from ..case import Case, load_case, parse_override
from ..errors import CaseError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: the keys of a sweep file
SPEC_KEYS = ("title", "base", "kind", "set", "grid", "points", "count")
#: what a point computes
KINDS = ("run", "statics", "modes")
#: modes per point of a ``kind = "modes"`` sweep unless ``count`` says otherwise
DEFAULT_COUNT = 6


@dataclass(frozen=True)
class Point:
    """One point of a sweep.

    Attributes
    ----------
    id : str
        Stable id (from the overrides): the run file is ``runs/<id>.nc``.
    overrides : dict
        Dotted key -> value applied to the base case.
    index : tuple of int
        Position in the grid (one index per swept key), or ``(i,)`` in an
        explicit list of points.
    case : Case
        The validated case of the point.
    """

    id: str
    overrides: dict[str, Any]
    index: tuple[int, ...]
    case: Case


@dataclass
class SweepSpec:
    """A validated sweep: the base case, what is swept, every point.

    Attributes
    ----------
    title : str
    base : Case
        The base case (with any ``--set`` overrides applied).
    kind : {"run", "statics", "modes"}
    layout : {"grid", "points"}
        A cartesian grid (one dimension per key) or an explicit list
        (one ``point`` dimension).
    keys : tuple of str
        The swept dotted keys (grid order, or first appearance in the points).
    values : dict
        Grid values of every key (``layout == "grid"`` only).
    points : list of Point
    count : int
        Modes per point (``kind == "modes"``).
    """

    title: str
    base: Case
    kind: Literal["run", "statics", "modes"]
    layout: Literal["grid", "points"]
    keys: tuple[str, ...]
    values: dict[str, list[Any]] = field(default_factory=dict)
    points: list[Point] = field(default_factory=list)
    count: int = DEFAULT_COUNT


def point_id(overrides: Mapping[str, Any]) -> str:
    """Stable, readable id of a point: the last part of each key with its value, and a hash.

    The hash is of the canonical JSON of the overrides (sorted keys), so the
    same overrides always give the same id and different ones different ids.

    Examples
    --------
    >>> point_id({"string.stiffness": 0.5, "mesh.segments": 40})
    'segments-40_stiffness-0.5-...'  # doctest: +SKIP
    """
    canonical = json.dumps(dict(overrides), sort_keys=True, separators=(",", ":"), default=str)
    digest = hashlib.sha256(canonical.encode()).hexdigest()[:10]
    parts = []
    for key in sorted(overrides):
        text = json.dumps(overrides[key], separators=(",", ":"), default=str)
        parts.append(f"{key.rsplit('.', 1)[-1]}-{text}")
    slug = re.sub(r"[^A-Za-z0-9.+-]+", "_", "_".join(parts)).strip("_")[:60]
    return f"{slug}-{digest}" if slug else digest


def _check_key(where: str, key: Any) -> str:
    if not isinstance(key, str) or not key or not all(key.split(".")):
        raise CaseError(f"{where}: key {key!r} must be a dotted case key such as 'string.stiffness'")
    return key


def _points_of(spec: Mapping[str, Any], where: str) -> tuple[str, tuple[str, ...], dict[str, list[Any]],
                                                               list[tuple[tuple[int, ...], dict[str, Any]]]]:
    grid, points = spec.get("grid"), spec.get("points")
    if grid is not None and points is not None:
        raise CaseError(f"{where}: give either [grid] or [[points]], not both")
    if grid is None and points is None:
        raise CaseError(f"{where}: nothing to sweep; add a [grid] table of dotted keys or [[points]] tables")
    if grid is not None:
        if not isinstance(grid, Mapping):
            raise CaseError(f"{where}: grid must be a table of dotted keys, got {type(grid).__name__}")
        if not grid:
            raise CaseError(f"{where}: [grid] is empty; give at least one dotted key with a list of values")
        values: dict[str, list[Any]] = {}
        for key, vals in grid.items():
            _check_key(f"{where}: grid", key)
            if not isinstance(vals, (list, tuple)) or len(vals) == 0:
                raise CaseError(f"{where}: grid.{key!r} = {vals!r}: must be a non-empty list of values")
            texts = [json.dumps(v, sort_keys=True, default=str) for v in vals]
            if len(set(texts)) != len(texts):
                raise CaseError(f"{where}: grid.{key!r} = {list(vals)!r}: values must not repeat")
            values[key] = list(vals)
        keys = tuple(values)
        combos = [(idx, {k: values[k][i] for k, i in zip(keys, idx)})
                  for idx in itertools.product(*(range(len(values[k])) for k in keys))]
        return "grid", keys, values, combos
    if not isinstance(points, (list, tuple)) or len(points) == 0:
        raise CaseError(f"{where}: points must be a non-empty list of [[points]] tables of dotted keys")
    combos, keys_seen, seen = [], {}, {}
    for i, p in enumerate(points):
        if not isinstance(p, Mapping) or not p:
            raise CaseError(f"{where}: points[{i}] must be a non-empty table of dotted keys, got {p!r}")
        for key in p:
            keys_seen.setdefault(_check_key(f"{where}: points[{i}]", key), None)
        pid = point_id(p)
        if pid in seen:
            raise CaseError(f"{where}: points[{i}] repeats points[{seen[pid]}]")
        seen[pid] = i
        combos.append(((i,), dict(p)))
    return "points", tuple(keys_seen), {}, combos


def build_spec(
    base: str | Path | Mapping[str, Any] | Case,
    grid: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]],
    *,
    kind: str = "run",
    title: str | None = None,
    overrides: Mapping[str, Any] | list[str] | None = None,
    where: str = "sweep",
    count: int | None = None,
) -> SweepSpec:
    """Validate a sweep given as Python data.

    Parameters
    ----------
    base : path, mapping or Case
        The base case.
    grid : mapping or sequence of mappings
        ``{dotted key: [values]}`` (cartesian product) or a list of
        ``{dotted key: value}`` override sets (explicit points).
    kind : {"run", "statics", "modes"}
    title : str, optional
        Default: the base case's title.
    overrides : mapping or list of str, optional
        Applied to the base case first (``--set`` syntax allowed).
    where : str
        How errors name the sweep (the file name).
    count : int, optional
        Modes per point, ``kind = "modes"`` only (default 6).

    Returns
    -------
    SweepSpec

    Raises
    ------
    CaseError
        Anything invalid, every bad point listed with its overrides.
    """
    raw = {"points": list(grid)} if isinstance(grid, (list, tuple)) else {"grid": grid}
    return _build(base, raw, kind=kind, title=title, overrides=overrides, where=where, count=count)


def _mode_limit(case: Case) -> int:
    """Degrees of freedom of the chain of ``case`` (the most modes it has), as :func:`catenaria.modes` counts them."""
    from ..physics.ends import ends_from_case
    from ..physics.models import model_of

    free = case.mesh.segments + 1 - sum(bool(e.held) for e in ends_from_case(case))
    return case.dimension * free - (1 if model_of(case).holds_length else 0)


def _check_count(where: str, kind: str, count: Any) -> int:
    if count is None:
        return DEFAULT_COUNT
    if kind != "modes":
        raise CaseError(f"{where}: count = {count!r}: only a kind = \"modes\" sweep takes a count (this is {kind!r})")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise CaseError(f"{where}: count = {count!r}: must be a positive integer (modes per point, default "
                        f"{DEFAULT_COUNT})")
    return count


def _build(base: str | Path | Mapping[str, Any] | Case, raw: Mapping[str, Any], *, kind: str,
           title: str | None, overrides: Mapping[str, Any] | list[str] | None, where: str,
           count: Any = None) -> SweepSpec:
    """:func:`build_spec` with the sweep as the file's ``grid`` / ``points`` entries."""
    if kind not in KINDS:
        raise CaseError(f"{where}: kind = {kind!r}: must be one of {', '.join(map(repr, KINDS))}")
    count = _check_count(where, kind, count)
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    if isinstance(base, Case):
        base_case = base.updated(overrides or {})
    else:
        base_case = load_case(base, overrides=overrides)
    layout, keys, values, combos = _points_of(raw, where)
    points, errors = [], []
    if kind == "run":
        from ..integrate import check_runnable
    for idx, ov in combos:
        try:
            case = base_case.updated(ov)
            if kind == "run":
                check_runnable(case)
            elif kind == "modes" and count > _mode_limit(case):
                raise CaseError(f"count = {count} exceeds the {_mode_limit(case)} degrees of freedom of this "
                                f"chain (mesh.segments = {case.mesh.segments}); allowed 1..{_mode_limit(case)}")
        except CaseError as err:
            text = ", ".join(f"{k} = {json.dumps(v, default=str)}" for k, v in ov.items())
            errors.append(f"point ({text}): {str(err).replace(chr(10), chr(10) + '    ')}")
            continue
        points.append(Point(point_id(ov), ov, idx, case))
    if errors:
        raise CaseError(f"{where}: {len(errors)} of {len(combos)} points are invalid (nothing was run):\n  "
                        + "\n  ".join(errors))
    return SweepSpec(title or base_case.title, base_case, kind, layout, keys, values, points,  # type: ignore[arg-type]
                     count)


def load_sweep(path: str | Path, overrides: Mapping[str, Any] | list[str] | None = None) -> SweepSpec:
    """Read and validate a sweep file (TOML; nothing in it is evaluated).

    Parameters
    ----------
    path : path-like
        The sweep file; its ``base`` is relative to it.
    overrides : mapping or list of str, optional
        Overrides of the base case (``--set``), applied to every point
        after the file's own ``[set]`` table.

    Returns
    -------
    SweepSpec

    Raises
    ------
    CaseError
        The file cannot be read or is not TOML, an unknown key, an empty
        grid, a missing base case, a bad ``count``, or an invalid point.
    """
    path = Path(path)
    where = f"sweep file {str(path)!r}"
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise CaseError(f"{where}: cannot be read ({err.strerror})") from None
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{where}: not valid TOML: {err}") from None
    unknown = [k for k in data if k not in SPEC_KEYS]
    if unknown:
        raise CaseError(f"{where}: unknown key {unknown[0]!r}; known keys: {', '.join(SPEC_KEYS)}")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise CaseError(f"{where}: base: required, the path of a case file relative to the sweep file")
    base_path = (path.parent / base) if not Path(base).is_absolute() else Path(base)
    if not base_path.is_file():
        raise CaseError(f"{where}: base = {base!r}: case file {str(base_path)!r} does not exist")
    fixed = data.get("set", {})
    if not isinstance(fixed, Mapping):
        raise CaseError(f"{where}: set must be a table of dotted keys applied to every point")
    for key in fixed:
        _check_key(f"{where}: set", key)
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    fixed = {**fixed, **(overrides or {})}  # the command line's --set wins over the file's
    title = data.get("title")
    if title is not None and not isinstance(title, str):
        raise CaseError(f"{where}: title = {title!r}: must be a string")
    return _build(base_path, {k: data[k] for k in ("grid", "points") if k in data}, kind=str(data.get("kind", "run")),
                  title=title, overrides=fixed, where=where, count=data.get("count"))


__all__ = ["DEFAULT_COUNT", "KINDS", "SPEC_KEYS", "Point", "SweepSpec", "build_spec", "load_sweep", "point_id"]
