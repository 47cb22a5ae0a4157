"""The case file described from the pydantic models: JSON Schema and the key reference.

Both are generated from :class:`catenaria.case.Case` (its fields, their
types, defaults, constraints and ``Field(description=...)``), so neither can
drift from what :func:`catenaria.load_case` accepts:

* :func:`json_schema` is the JSON Schema of a case file (``catenaria
  schema``), for validating case files with any JSON Schema validator and for
  completion and hover help in editors (taplo / Even Better TOML read a
  ``#:schema`` line at the top of a TOML file);
* :func:`case_keys` lists every dotted key with its type, default, allowed
  values and description, read from that schema; :func:`reference_markdown`
  renders it as the case-file reference of the documentation.

The schema is stricter than the models only where TOML cannot say more:
TOML has no null, so an optional key is simply left out.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from typing import Any, Iterator

__all__ = ["SCHEMA_DIALECT", "json_schema", "KeyDoc", "case_keys", "time_function_keys", "reference_markdown"]

#: the JSON Schema dialect pydantic writes
SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

#: the forms of a time function, by their ``type`` (the definitions in the schema)
TIME_FUNCTIONS = ("Constant", "Ramp", "Sine", "Table")


def _drop_null(node: Any) -> Any:
    """Remove ``{"type": "null"}`` branches and ``default: null`` (TOML has no null: the key is left out)."""
    if isinstance(node, list):
        return [_drop_null(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {k: _drop_null(v) for k, v in node.items()}
    if out.get("default", 0) is None:
        del out["default"]
    branches = out.get("anyOf")
    if branches is not None:
        kept = [b for b in branches if b != {"type": "null"}]
        if len(kept) == 1:  # Optional[X] -> X, keeping this node's description and default
            del out["anyOf"]
            out = {**kept[0], **out}
        else:
            out["anyOf"] = kept
    return out


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a catenaria case file.

    Returns
    -------
    dict
        A JSON Schema (draft 2020-12) generated from :class:`catenaria.case.Case`:
        every table, key, type, default, range and description.

    Examples
    --------
    >>> from catenaria.case_schema import json_schema
    >>> schema = json_schema()
    >>> {"string", "gravity", "ends", "mesh", "damping", "initial", "run"} <= set(schema["properties"])
    True
    >>> schema["$defs"]["MeshSpec"]["properties"]["segments"]["minimum"]
    2
    """
    from .case import Case

    schema = _drop_null(copy.deepcopy(Case.model_json_schema(mode="validation")))
    return {
        "$schema": SCHEMA_DIALECT,
        "title": "catenaria case file",
        **{k: v for k, v in schema.items() if k != "title"},
        "description": (
            "A catenaria case (TOML): the string, gravity, its two ends, the mesh, damping, the initial "
            "state and the run settings. Every key is optional; a missing key takes its default."
        ),
    }


@dataclass(frozen=True)
class KeyDoc:
    """One key of a case file, as the reference documents it.

    Attributes
    ----------
    key : str
        Dotted key, e.g. ``"ends.b.force"``.
    type : str
        What the value is (``"number"``, ``"integer"``, ``"one of 'a', 'b'"``, ``"time function"``, ...).
    default : str
        The default as TOML text, or ``""`` when the key has none (required, or unset means "not used").
    allowed : str
        Ranges and other constraints, ``""`` when any value of the type is allowed.
    description : str
        Meaning and units (the field's ``description``).
    """

    key: str
    type: str
    default: str
    allowed: str
    description: str


def _resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    ref = node.get("$ref")
    if ref is None:
        return node
    target = schema["$defs"][ref.rsplit("/", 1)[-1]]
    return {**target, **{k: v for k, v in node.items() if k != "$ref"}}


def _ref_name(node: dict[str, Any]) -> str | None:
    ref = node.get("$ref")
    return None if ref is None else ref.rsplit("/", 1)[-1]


def _is_time_function(node: dict[str, Any]) -> bool:
    return "discriminator" in node or any(_is_time_function(b) for b in node.get("anyOf", []))


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string is a JSON string
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _type_text(schema: dict[str, Any], node: dict[str, Any]) -> str:
    if _is_time_function(node):
        branches = [b for b in node.get("anyOf", [node]) if not _is_time_function(b)]
        return " or ".join([_type_text(schema, b) for b in branches] + ["time function"])
    if "anyOf" in node:  # a branch's title says what it is better than its structure
        return " or ".join(b.get("title") or _type_text(schema, b) for b in node["anyOf"])
    if "enum" in node:
        return "one of " + ", ".join(_toml(v) for v in node["enum"])
    if "const" in node:
        return _toml(node["const"])
    kind = node.get("type")
    if kind == "array":
        items = node.get("items", {})
        inner = _type_text(schema, items) if items else "values"
        return f"array of {inner}" + ("s" if not inner.endswith("s") and " " not in inner else "")
    if kind == "object":
        return "table"
    if "pattern" in node:
        return f"string matching {node['pattern']}"
    return str(kind or "value")


def _allowed(node: dict[str, Any]) -> str:
    parts = []
    for branch in node.get("anyOf", [node]):
        lo = ("> ", branch["exclusiveMinimum"]) if "exclusiveMinimum" in branch else (
            (">= ", branch["minimum"]) if "minimum" in branch else None)
        hi = ("< ", branch["exclusiveMaximum"]) if "exclusiveMaximum" in branch else (
            ("<= ", branch["maximum"]) if "maximum" in branch else None)
        text = " and ".join(f"{bound[0]}{bound[1]:g}" for bound in (lo, hi) if bound)
        if text:
            parts.append(text)
    return "; ".join(parts)


def _keys(schema: dict[str, Any], node: dict[str, Any], prefix: str) -> Iterator[KeyDoc]:
    node = _resolve(schema, node)
    required = set(node.get("required", ()))
    for name, prop in node.get("properties", {}).items():
        key = f"{prefix}{name}"
        sub = _ref_name(prop)
        if sub is not None and sub not in TIME_FUNCTIONS:  # a nested table: its keys, one level down
            yield from _keys(schema, prop, f"{key}.")
            continue
        item = _ref_name(prop.get("items", {})) if prop.get("type") == "array" else None
        if item is not None and item not in TIME_FUNCTIONS:  # an array of tables ([[fields]]): its tables' keys
            yield from _keys(schema, prop["items"], f"{key}.")
            continue
        default = _toml(prop["default"]) if "default" in prop else ("(required)" if name in required else "")
        yield KeyDoc(key=key, type=_type_text(schema, prop), default=default, allowed=_allowed(prop),
                     description=str(prop.get("description", "")))


def _table_description(schema: dict[str, Any], table: str) -> str:
    """The description of the field that holds the (dotted) ``table``."""
    node: dict[str, Any] = schema
    prop: dict[str, Any] = {}
    for part in table.split("."):
        prop = _resolve(schema, node).get("properties", {}).get(part, {})
        node = prop
    return str(prop.get("description", ""))


def case_keys(schema: dict[str, Any] | None = None) -> list[KeyDoc]:
    """Every key of a case file, in the order of the models, read from the JSON Schema.

    Time functions (the values of ``motion`` and ``force``) are listed by
    :func:`time_function_keys`.

    Parameters
    ----------
    schema : dict, optional
        A schema from :func:`json_schema` (default: generated now).

    Returns
    -------
    list of KeyDoc

    Examples
    --------
    >>> from catenaria.case_schema import case_keys
    >>> mesh = {k.key: k for k in case_keys() if k.key.startswith("mesh.")}
    >>> sorted(mesh)
    ['mesh.segments', 'mesh.spacing']
    >>> mesh["mesh.segments"].default, mesh["mesh.segments"].allowed
    ('200', '>= 2 and <= 200000')
    """
    schema = json_schema() if schema is None else schema
    return list(_keys(schema, schema, ""))


def time_function_keys(schema: dict[str, Any] | None = None) -> dict[str, list[KeyDoc]]:
    """The keys of each time-function form (``type = "constant" | "ramp" | "sine" | "table"``).

    Returns
    -------
    dict
        Form name (``"constant"``, ...) -> its keys (``KeyDoc.key`` is the bare key, e.g. ``"t1"``).

    Examples
    --------
    >>> from catenaria.case_schema import time_function_keys
    >>> [k.key for k in time_function_keys()["ramp"]]
    ['type', 'start', 'end', 't0', 't1']
    """
    schema = json_schema() if schema is None else schema
    return {name.lower(): list(_keys(schema, {"$ref": f"#/$defs/{name}"}, "")) for name in TIME_FUNCTIONS}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _table(rows: list[KeyDoc], code_keys: bool = True) -> list[str]:
    lines = ["| key | type | default | allowed | description |", "| --- | --- | --- | --- | --- |"]
    for k in rows:
        default = f"`{k.default}`" if k.default and not k.default.startswith("(") else k.default
        lines.append(f"| `{k.key}` | {_cell(k.type)} | {_cell(default)} | {_cell(k.allowed)} | "
                     f"{_cell(k.description)} |")
    return lines


def reference_markdown() -> str:
    """The case-file reference page (Markdown): one table per case table, then the time functions.

    Every row is generated from the models (through :func:`json_schema`); the
    documentation build writes this text to a page, and the tests check that
    its keys are exactly the keys the models accept.

    Examples
    --------
    >>> from catenaria.case_schema import reference_markdown
    >>> "| `string.stiffness` |" in reference_markdown()
    True
    """
    schema = json_schema()
    keys = case_keys(schema)
    lines = [
        "<!-- generated by catenaria.case_schema.reference_markdown() from the pydantic models: do not edit -->",
        "",
    ]
    top = [k for k in keys if "." not in k.key]
    sections: dict[str, list[KeyDoc]] = {}
    for k in keys:
        if "." in k.key:
            head = k.key.rsplit(".", 1)[0]  # the TOML table the key is written in
            sections.setdefault(head, []).append(k)
    if top:
        lines += ["## Top level", ""] + _table(top) + [""]
    arrays = {name for name, prop in schema.get("properties", {}).items() if prop.get("type") == "array"}
    for head, rows in sections.items():
        lines += [f"## `[[{head}]]`" if head in arrays else f"## `[{head}]`", ""]
        about = _table_description(schema, head)
        if about:
            lines += [about[:1].upper() + about[1:] + ".", ""]
        lines += _table(rows) + [""]
    lines += [
        "## Time functions",
        "",
        "A moving support (`ends.*.motion`) or an end force (`ends.*.force`) takes a time function, "
        "an inline table whose `type` names its form. Nothing in it is evaluated as code.",
        "",
    ]
    for form, rows in time_function_keys(schema).items():
        lines += [f"### `type = \"{form}\"`", ""] + _table(rows) + [""]
    return "\n".join(lines)
