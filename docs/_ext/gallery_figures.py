"""sphinx-gallery image scraper for catenaria's figures.

:mod:`catenaria.figures` builds every figure as a bare
:class:`matplotlib.figure.Figure` (no pyplot: no global registry, safe in
threads), so sphinx-gallery's matplotlib scraper, which asks pyplot for its
open figures, never sees them. This scraper looks instead at what the
example holds: every Figure, Axes or array of Axes among the example's
variables whose figure is not a pyplot one (those the matplotlib scraper
takes) is saved once, in the order the example created the variables.
"""

from __future__ import annotations

from typing import Any, Iterator

#: figures already saved, per example file (a figure is shown after the block that made it)
_SAVED: dict[str, set[int]] = {}


def _figures(value: Any, depth: int = 0) -> Iterator[Any]:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    if isinstance(value, Figure):
        yield value
    elif isinstance(value, Axes):
        yield value.figure
    elif depth < 2 and isinstance(value, (list, tuple)) or type(value).__name__ == "ndarray" and getattr(
            value, "dtype", None) == object:
        for item in list(value)[:50]:
            yield from _figures(item, depth + 1)


def scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """Save the example's new catenaria figures and return their reST (the sphinx-gallery scraper API)."""
    from sphinx_gallery.scrapers import figure_rst

    saved = _SAVED.setdefault(str(block_vars["src_file"]), set())
    paths = []
    for name, value in list(block_vars["example_globals"].items()):
        if name.startswith("_"):
            continue
        for fig in _figures(value):
            if id(fig) in saved:
                continue
            saved.add(id(fig))
            if fig.canvas.manager is not None:  # a pyplot figure: the matplotlib scraper saves (and closes) it
                continue
            path = next(block_vars["image_path_iterator"])
            fig.savefig(path, dpi=fig.dpi)
            paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
