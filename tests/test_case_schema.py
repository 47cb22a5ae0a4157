"""``catenaria schema``: the JSON Schema of a case file validates every shipped case and rejects wrong ones."""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path

import jsonschema
import pytest

from catenaria.case import load_case, parse_toml
from catenaria.case_schema import json_schema
from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.sweeps import load_sweep

CASES = Path(__file__).resolve().parents[1] / "cases"
CASE_FILES = sorted(p for p in CASES.rglob("*.toml") if p.parent.name != "sweeps")
SWEEP_FILES = sorted((CASES / "sweeps").glob("*.toml"))


@pytest.fixture(scope="module")
def validator() -> jsonschema.Draft202012Validator:
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)  # a valid JSON Schema in the first place
    return jsonschema.Draft202012Validator(schema)


def test_cli_prints_the_schema(capsys, tmp_path):
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps(json_schema()))
    out = tmp_path / "case.schema.json"
    assert main(["schema", "-o", str(out)]) == 0
    assert json.loads(out.read_text()) == printed
    assert main(["schema", "-o", str(out)]) == 2  # exists: refused without --overwrite


def test_there_are_case_files():
    assert len(CASE_FILES) >= 10 and len(SWEEP_FILES) >= 3


@pytest.mark.parametrize("path", CASE_FILES, ids=lambda p: str(p.relative_to(CASES)))
def test_every_case_file_validates(validator, path):
    data = parse_toml(path.read_bytes(), str(path))
    assert list(validator.iter_errors(data)) == []
    # and the fully resolved case (every default written out, inf as the string "inf")
    assert list(validator.iter_errors(load_case(path).to_dict())) == []


@pytest.mark.parametrize("path", SWEEP_FILES, ids=lambda p: p.name)
def test_every_sweep_point_case_validates(validator, path):
    """Sweep files are not case files; the case of each of their points is."""
    for point in load_sweep(path).points:
        assert list(validator.iter_errors(point.case.to_dict())) == [], point.id


def _set(data, dotted, value):
    node = data
    *parents, last = dotted.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = value


#: (dotted key, wrong value): each breaks a different rule of the schema (unknown key, type, range,
#: enumeration, required key of a nested table, time-function form)
MUTATIONS = [
    ("string.stifness", 2.0),
    ("mesh.segmnts", 10),
    ("mesh.segments", 1),
    ("mesh.segments", "many"),
    ("string.length", -1.0),
    ("string.model", "rubber"),
    ("string.stiffness", "soft"),
    ("string.stiffness", {"tabel": [[0, 0], [1, 1]]}),
    ("ends.b.kind", "glued"),
    ("ends.b.force", {"type": "square", "amplitude": [0.1, 0.0], "frequency": 1.0}),
    ("ends.b.force", {"type": "ramp", "start": [0, 0], "end": [0.1, 0.0]}),
    ("initial.mode", {"amplitude": 0.01}),
    ("run.rtol", 0.5),
    ("run.stop_when_settled", [1]),
    ("gravity", 9.81),
]


@pytest.mark.parametrize("key,value", MUTATIONS, ids=[f"{k}={v!r}"[:40] for k, v in MUTATIONS])
def test_a_mutated_case_fails(validator, key, value):
    path = CASES / "sag" / "default.toml"
    data = parse_toml(path.read_bytes(), str(path))
    assert list(validator.iter_errors(data)) == []
    bad = copy.deepcopy(data)
    _set(bad, key, value)
    errors = list(validator.iter_errors(bad))
    assert errors, f"the schema accepted {key} = {value!r}"
    with pytest.raises(CaseError):  # and catenaria refuses it too: the schema says no more than the models
        load_case(bad)


def test_inf_stiffness_forms_validate(validator):
    for value in (math.inf, "inf", "Infinity", "+inf"):
        data = {"string": {"stiffness": value}}
        assert list(validator.iter_errors(data)) == [], value
        load_case(data)


def test_cli_schema_works_from_a_subprocess(tmp_path):
    """The installed command prints JSON on stdout (what an editor integration would run)."""
    import subprocess

    out = subprocess.run([sys.executable, "-m", "catenaria.cli", "schema"], capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert json.loads(out.stdout)["title"] == "catenaria case file"
