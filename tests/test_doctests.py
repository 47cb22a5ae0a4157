"""The examples in the docstrings of the public API run, as doctests, and every public function has one.

The examples of a module share a namespace (documented at the top of the API
reference): ``cat`` (the package), ``np``, ``xr``, ``analysis``, ``figures``;
``case``, a 10-segment version of ``cases/sag/default.toml`` that settles
within 20 s of simulated time, and ``ds``, its run; ``ring``, a lightly damped
hanging chain started along its first natural mode, and ``ringing``, its run.
They run in a scratch directory where ``cases/`` is the repository's, so
file names in the examples (``"sag.nc"``) are written there.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import catenaria as cat

ROOT = Path(__file__).resolve().parents[1]

#: modules whose docstrings hold the examples of the public API
MODULES = [
    "catenaria.case", "catenaria.case_schema", "catenaria.accessor", "catenaria.analysis",
    "catenaria.figures", "catenaria.statics.solve", "catenaria.statics.solution",
    "catenaria.discretisation.static_solve", "catenaria.integrate", "catenaria.output", "catenaria.modal",
    "catenaria.sweeps", "catenaria.report", "catenaria.errors",
]

RING = {
    "title": "hanging chain started along mode 1",
    "string": {"stiffness": 1e3},
    "mesh": {"segments": 10},
    "damping": {"drag": 0.1, "internal": 0.01, "transverse": 0.02},
    "initial": {"shape": "static", "mode": {"number": 1, "amplitude": 1e-3}},
    "run": {"t_end": 12.0, "output_interval": 0.05, "rtol": 1e-9, "atol": 1e-12},
}


@pytest.fixture(scope="module")
def namespace(tmp_path_factory):
    from catenaria import analysis, figures

    work = tmp_path_factory.mktemp("doctest")
    (work / "cases").symlink_to(ROOT / "cases", target_is_directory=True)
    old = os.getcwd()
    os.chdir(work)
    try:
        case = cat.load_case("cases/sag/default.toml", {"mesh.segments": 10, "run.t_end": 20.0})
        ring = cat.load_case(RING)
        yield {
            "cat": cat, "np": np, "xr": xr, "analysis": analysis, "figures": figures,
            "case": case, "ds": cat.simulate(case, None, progress=False).dataset(),
            "ring": ring, "ringing": cat.simulate(ring, None, progress=False).dataset(),
        }
    finally:
        os.chdir(old)


def _tests(module_name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(module_name)
    return [t for t in doctest.DocTestFinder(exclude_empty=True).find(module, module_name) if t.examples]


@pytest.mark.parametrize("module_name", MODULES)
def test_docstring_examples_run(module_name, namespace, tmp_path):
    tests = _tests(module_name)
    assert tests, f"{module_name} has no docstring examples"
    (tmp_path / "cases").symlink_to(ROOT / "cases", target_is_directory=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []  # doctest swaps sys.stdout while an example runs: collect the report instead
    old = os.getcwd()
    os.chdir(tmp_path)  # each module writes its files in a directory of its own
    try:
        for test in tests:
            test.globs = {**test.globs, **namespace}
            runner.run(test, out=report.append)
    finally:
        os.chdir(old)
    failed, attempted = runner.failures, runner.tries
    assert failed == 0, f"{failed} of {attempted} examples failed in {module_name}:\n" + "".join(report)


def _public_callables():
    from catenaria import accessor, analysis, case_schema, figures

    for name in cat.__all__:
        obj = getattr(cat, name)
        if inspect.isfunction(obj) or name in ("Case", "StaticSolution", "RunResult"):
            yield f"catenaria.{name}", obj
    for module in (analysis, figures, case_schema):
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj
    for cls in (accessor.CatenariaAccessor, accessor.CatenariaPlotAccessor):
        for name, obj in vars(cls).items():
            if not name.startswith("_") and name != "plot" and (inspect.isfunction(obj) or isinstance(obj, property)):
                yield f"{cls.__name__}.{name}", obj


def test_every_public_function_has_a_running_example():
    missing = []
    for name, obj in _public_callables():
        doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj) or ""
        examples = doctest.DocTestParser().get_examples(doc)
        running = [e for e in examples if not e.options.get(doctest.SKIP)]
        if "Examples\n--------" not in doc or not running:
            missing.append(name)
    assert not missing, f"public functions without a running example (numpy-style 'Examples' section): {missing}"
