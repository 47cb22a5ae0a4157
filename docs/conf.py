"""Sphinx configuration of catenaria's documentation (``make docs``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT / "src"))  # document this tree, whatever is installed
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), str(DOCS / "_ext"), os.environ.get("PYTHONPATH", "")])
os.environ.setdefault("MPLBACKEND", "Agg")

import catenaria  # noqa: E402

project = "catenaria"
author = "the catenaria developers"
copyright = "2026, the catenaria developers"
release = catenaria.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_generated", "_ext", "**.ipynb_checkpoints", "sg_execution_times.rst"]
templates_path: list[str] = []

myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "none"  # numpydoc's parameter sections say the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "pydata_sphinx_theme"
html_title = f"catenaria {release}"
html_extra_path = ["_generated/extra"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("gallery_figures.scraper", "matplotlib"),
    "download_all_examples": True,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "capture_repr": ("_repr_html_", "__repr__"),
    "matplotlib_animations": False,
    "show_memory": False,
    "min_reported_time": 1,
}


def _generate() -> None:
    """Pages generated from the code: the case reference, the JSON Schema, CLI help, the paper's figures."""
    from catenaria.case_schema import json_schema, reference_markdown
    from catenaria.cli import build_parser

    import json

    out = DOCS / "_generated"
    (out / "extra").mkdir(parents=True, exist_ok=True)
    (out / "case-keys.md").write_text(reference_markdown(), encoding="utf-8")
    (out / "extra" / "case.schema.json").write_text(json.dumps(json_schema(), indent=2) + "\n", encoding="utf-8")

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    lines = []
    for name, p in sub.choices.items():
        p.prog = f"catenaria {name}"
        lines += [f"## `catenaria {name}`", "", "```text", p.format_help().rstrip(), "```", ""]
    (out / "cli-help.md").write_text("\n".join(lines), encoding="utf-8")

    # the paper's figures 3-8, drawn from static files as `make figures` does
    figures = out / "paper"
    subprocess.run([sys.executable, str(ROOT / "postprocess" / "paper_figures.py"), "-o", str(figures),
                    "--overwrite"], check=True, stdout=subprocess.DEVNULL, env=os.environ)


_generate()


def _output_layout() -> None:
    """The variables and global attributes of the output files, from catenaria.schema."""
    from catenaria import schema

    lines = ["## Variables", "",
             "| name | dimensions (run files put `time` first) | units | meaning | in |",
             "| --- | --- | --- | --- | --- |"]
    for v in schema.VARIABLES:
        dims = ", ".join(v.dims) if v.dims else "scalar"
        kinds = " and ".join(v.kinds) + (" (3-D only)" if v.component == 1 else "")
        lines.append(f"| `{v.name}` | {dims} | `{v.units}` | {v.long_name} | {kinds} |")
    lines += ["", "## Global attributes", "", "| name | meaning | in |", "| --- | --- | --- |"]
    for a in schema.ATTRIBUTES:
        lines.append(f"| `{a.name}` | {a.meaning.replace('|', '/')} | {' and '.join(a.kinds)} |")
    (DOCS / "_generated" / "output-layout.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


_output_layout()
