"""State layout of the method-of-lines chain: which entry of ``y`` is what.

Unknowns are interleaved node by node so the Jacobian is block-tridiagonal
(each node couples only to its two neighbours). Per node ``i = 0..N``:

=========  ===========  ===============================================
offset     name         meaning
=========  ===========  ===============================================
0..d-1     ``r``        position (x, z) or (x, y, z)
d..2d-1    ``v``        velocity
2d         ``D``        dissipated energy accumulated at this node
2d+1       ``W``        external work accumulated at this node
2d+2       ``sigma``    running sum of segment lengths (redistribution)
2d+3       ``rho``      running sum of segment length rates (redistribution)
2d+4       ``Theta``    copy of the uniform multiplier (redistribution)
2d+5       ``mu``       copy of the GGL position multiplier (redistribution)
=========  ===========  ===============================================

``D`` and ``W`` are quadratures carried per node (a global sum would be a
dense row); totals are sums over nodes. See :mod:`.chain` for the equations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StateLayout:
    """Index bookkeeping for ``N`` segments in ``dim`` dimensions.

    Parameters
    ----------
    segments : int
        Number of segments ``N`` (``N + 1`` nodes).
    dim : int
        2 (x, z) or 3 (x, y, z).
    redistribution : bool
        Whether the four multiplier/auxiliary unknowns are present.
    """

    segments: int
    dim: int
    redistribution: bool = False

    @property
    def nodes(self) -> int:
        return self.segments + 1

    @property
    def per_node(self) -> int:
        return 2 * self.dim + 2 + (4 if self.redistribution else 0)

    @property
    def size(self) -> int:
        return self.nodes * self.per_node

    # offsets inside a node block
    @property
    def r(self) -> slice:
        return slice(0, self.dim)

    @property
    def v(self) -> slice:
        return slice(self.dim, 2 * self.dim)

    @property
    def D(self) -> int:
        return 2 * self.dim

    @property
    def W(self) -> int:
        return 2 * self.dim + 1

    @property
    def sigma(self) -> int:
        return 2 * self.dim + 2

    @property
    def rho(self) -> int:
        return 2 * self.dim + 3

    @property
    def theta(self) -> int:
        return 2 * self.dim + 4

    @property
    def mu(self) -> int:
        return 2 * self.dim + 5

    def blocks(self, y: np.ndarray) -> np.ndarray:
        """View of ``y`` as ``(nodes, per_node)``."""
        return y.reshape(self.nodes, self.per_node)

    def pack(
        self,
        r: np.ndarray,
        v: np.ndarray,
        D: np.ndarray | float = 0.0,
        W: np.ndarray | float = 0.0,
        sigma: np.ndarray | float = 0.0,
        rho: np.ndarray | float = 0.0,
        theta: np.ndarray | float = 0.0,
        mu: np.ndarray | float = 0.0,
    ) -> np.ndarray:
        """Assemble a state vector from its parts (scalars broadcast to all nodes)."""
        y = np.zeros(self.size)
        b = self.blocks(y)
        b[:, self.r] = r
        b[:, self.v] = v
        b[:, self.D] = D
        b[:, self.W] = W
        if self.redistribution:
            b[:, self.sigma] = sigma
            b[:, self.rho] = rho
            b[:, self.theta] = theta
            b[:, self.mu] = mu
        return y

    def multiplier_indices(self) -> np.ndarray:
        """Indices of ``Theta`` and ``mu`` (kept out of the error test)."""
        if not self.redistribution:
            return np.zeros(0, dtype=int)
        base = np.arange(self.nodes) * self.per_node
        return np.sort(np.concatenate([base + self.theta, base + self.mu]))

    def pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns of the block-tridiagonal Jacobian pattern.

        Ordered as ``blocks[i, k, a, b]`` for node ``i``, neighbour offset
        ``k - 1`` in {-1, 0, +1}, row ``a`` and column ``b`` inside the blocks;
        entries that fall outside the matrix (node 0's left and node N's
        right neighbour) are dropped by the caller with :meth:`pattern_mask`.
        """
        n, p = self.nodes, self.per_node
        i = np.arange(n)[:, None, None, None]
        k = np.arange(3)[None, :, None, None]
        a = np.arange(p)[None, None, :, None]
        b = np.arange(p)[None, None, None, :]
        rows = np.broadcast_to(i * p + a, (n, 3, p, p))
        cols = np.broadcast_to((i + k - 1) * p + b, (n, 3, p, p))
        return rows.ravel(), cols.ravel()

    def pattern_mask(self) -> np.ndarray:
        """Which entries of :meth:`pattern` lie inside the matrix."""
        rows, cols = self.pattern()
        return (cols >= 0) & (cols < self.size)

    def bandwidth(self) -> tuple[int, int]:
        """(lower, upper) bandwidth of the Jacobian, derived from the pattern."""
        rows, cols = self.pattern()
        m = self.pattern_mask()
        return int(np.max(rows[m] - cols[m])), int(np.max(cols[m] - rows[m]))
