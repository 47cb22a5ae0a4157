"""Static equilibria: the paper's closed forms, quadrature for other tension laws, 2-D root solves
(both ends fixed, spring ends), post-solve verification and the existence threshold.

Never imports :mod:`catenaria.discretisation`: a run passes its mesh nodes to
:func:`solve_static` (``s``).
"""

from .solution import StaticSolution
from .solve import solve_static, threshold

__all__ = ["solve_static", "threshold", "StaticSolution"]
