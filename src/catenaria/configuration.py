"""The configuration family of a case, from the kinds of its two ends.

One classifier for the whole package: the statics planner, the output
files (``configuration`` attribute) and the reports all ask this function.
It reads nothing but ``case.ends.a.kind`` and ``case.ends.b.kind``, so it
can move onto the end-condition classes unchanged.
"""

from __future__ import annotations

from typing import Any

#: The configuration families, in the paper's order.
CONFIGURATIONS = ("hanging", "end_force", "both_fixed")


def configuration(case: Any) -> str:
    """The configuration family of a case.

    Parameters
    ----------
    case : Case
        Anything with ``ends.a.kind`` and ``ends.b.kind`` (``"fixed"``,
        ``"free"`` or ``"force"``); a validated case has at least one fixed end.

    Returns
    -------
    str
        ``"both_fixed"`` (two supports), ``"end_force"`` (one support, a
        prescribed force at the other end) or ``"hanging"`` (one support,
        the other end free).
    """
    kinds = {case.ends.a.kind, case.ends.b.kind}
    if kinds == {"fixed"}:
        return "both_fixed"
    if "force" in kinds:
        return "end_force"
    return "hanging"


__all__ = ["CONFIGURATIONS", "configuration"]
