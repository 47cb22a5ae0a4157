"""The case-file reference is generated from the models: it lists exactly the keys they accept, each described.

The reference (``catenaria.case_schema.reference_markdown``, the page the
documentation build writes) is generated through the JSON Schema; the keys
the models accept are read here independently, by walking the pydantic
fields of :class:`catenaria.case.Case`. New keys (any model, any depth) are
caught without editing this file.
"""

from __future__ import annotations

import re
import typing

import pytest
from pydantic import BaseModel

from catenaria.case import Case, load_case
from catenaria.case_schema import case_keys, reference_markdown
from catenaria.errors import CaseError
from catenaria.timefunctions import _TimeFunctionBase


def _models_in(annotation) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, Union, Annotated, list)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        found += _models_in(arg)
    return found


def _walk(model: type[BaseModel], prefix: str, keys: set[str], forms: dict[str, set[str]],
          undescribed: list[str]) -> None:
    for name, field in model.model_fields.items():
        key = prefix + (field.alias or name)
        if not (field.description or "").strip():
            undescribed.append(f"{model.__name__}.{name} ({key})")
        subs = _models_in(field.annotation)
        tables = [m for m in subs if not issubclass(m, _TimeFunctionBase)]
        for form in (m for m in subs if issubclass(m, _TimeFunctionBase)):
            form_keys = forms.setdefault(form.__name__.lower(), set())
            for fname, ffield in form.model_fields.items():
                form_keys.add(ffield.alias or fname)
                if not (ffield.description or "").strip():
                    undescribed.append(f"{form.__name__}.{fname}")
        if tables:
            for table in tables:
                _walk(table, key + ".", keys, forms, undescribed)
        else:
            keys.add(key)


def _model_keys() -> tuple[set[str], dict[str, set[str]], list[str]]:
    keys: set[str] = set()
    forms: dict[str, set[str]] = {}
    undescribed: list[str] = []
    _walk(Case, "", keys, forms, undescribed)
    return keys, forms, sorted(set(undescribed))


def _documented() -> tuple[set[str], dict[str, set[str]]]:
    """Keys in the generated reference page: case keys, and the keys of each time-function form."""
    keys: set[str] = set()
    forms: dict[str, set[str]] = {}
    current: set[str] | None = None
    for line in reference_markdown().splitlines():
        form = re.match(r'^### `type = "(\w+)"`', line)
        if form:
            current = forms.setdefault(form.group(1), set())
        elif line.startswith("## "):
            current = None
        row = re.match(r"^\| `([^`]+)` \|", line)
        if row:
            (keys if current is None else current).add(row.group(1))
    return keys, forms


def test_every_field_of_every_model_has_a_description():
    _, _, undescribed = _model_keys()
    assert not undescribed, f"fields without Field(description=...): {undescribed}"


def test_reference_lists_exactly_the_keys_the_models_accept():
    accepted, forms, _ = _model_keys()
    documented, documented_forms = _documented()
    assert sorted(accepted - documented) == [], "accepted by the models, missing from the reference"
    assert sorted(documented - accepted) == [], "documented, but not accepted by the models"
    assert documented_forms == forms
    # the walk found the whole case, not a part of it
    assert {"string.stiffness", "ends.b.force", "initial.mode.number", "run.kernels", "title"} <= accepted
    assert set(forms) == {"constant", "ramp", "sine", "table"}


def test_every_documented_key_is_accepted_by_load_case():
    """Each documented key, set alone on a valid case, is recognised (an unknown key would be refused)."""
    base = {"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}}}
    for doc in case_keys():
        parts = doc.key.split(".")
        data = {"ends": {"a": dict(base["ends"]["a"]), "b": dict(base["ends"]["b"])}}
        node = data
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = object()  # a value no key accepts: the error must be about the value, not the key
        with pytest.raises(CaseError) as err:
            load_case(data)
        assert "unknown key" not in str(err.value), (doc.key, str(err.value))


def test_every_key_has_a_description_in_the_reference():
    for doc in case_keys():
        assert doc.description.strip(), doc.key
