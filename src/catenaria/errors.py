"""Exceptions of catenaria, each mapped to one CLI exit code.

The CLI maps them to exit codes: :class:`CaseError` -> 2 (bad input),
:class:`NoEquilibrium`, :class:`SolverFailure`, :class:`EventStop` and
:class:`UnverifiedSolution` -> 3.
"""

from __future__ import annotations


class CatenariaError(Exception):
    """Base class of every error catenaria raises on purpose."""

    exit_code = 1


class CaseError(CatenariaError, ValueError):
    """A case file or override is invalid; the message names the field.

    Examples
    --------
    >>> try:
    ...     cat.load_case({"mesh": {"segments": 1}})
    ... except cat.CaseError as err:
    ...     print(err.exit_code, err)
    2 invalid case: mesh.segments = 1: Input should be greater than or equal to 2
    """

    exit_code = 2


class NoClosedForm(CaseError):
    """The case has no closed-form statics (a central or rotating field): the discrete solve is the answer.

    Callers that can fall back to the discrete Newton solve
    (:func:`catenaria.discretisation.static_solve.static_equilibrium`) catch it;
    elsewhere (a curvature mesh) it is a bad-input error naming the field.
    """


class NoEquilibrium(CatenariaError):
    """No smooth static equilibrium exists (redistribution model below its threshold).

    Parameters
    ----------
    message : str
        Human-readable explanation.
    threshold : float or None
        The smallest stiffness ``SE`` for which a smooth equilibrium exists
        for this geometry, when known.

    Examples
    --------
    >>> wire = cat.load_case("cases/paper/fig7.toml", {"string.stiffness": 0.1})
    >>> try:
    ...     cat.solve_static(wire)
    ... except cat.NoEquilibrium as err:
    ...     print(err.exit_code, round(err.threshold, 6))
    3 0.136127
    """

    exit_code = 3

    def __init__(self, message: str, threshold: float | None = None) -> None:
        super().__init__(message)
        self.threshold = threshold


class SolverFailure(CatenariaError):
    """The time integrator failed (step-size collapse, Newton failure, ...)."""

    exit_code = 3


class EventStop(CatenariaError):
    """A run was stopped by a physical event (stretch -> 0, chord > l, ...)."""

    exit_code = 3


class UnverifiedSolution(CatenariaError):
    """A computed static solution failed its own post-solve check (boundary conditions, equations, finite values)."""

    exit_code = 3


class OutputError(CatenariaError):
    """An output file could not be written (disk full, file-size limit, ...).

    The file keeps everything flushed before the failure.
    """

    exit_code = 4
