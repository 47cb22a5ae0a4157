"""Static equilibria: the paper's closed forms, 2-D root solves and the existence threshold."""

from .solution import StaticSolution
from .solve import solve_static, threshold

__all__ = ["solve_static", "threshold", "StaticSolution"]
