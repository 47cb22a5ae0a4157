"""State layout of the method-of-lines chain: which entry of ``y`` is what.

Unknowns are interleaved node by node so the Jacobian is block-tridiagonal
(each node couples only to its two neighbours). Per node ``i = 0..N``, in
this order (``d`` = 2 or 3 components):

=============  ===========  ===============================================
elastic        name         meaning
=============  ===========  ===============================================
0..d-1         ``r``        position (x, z) or (x, y, z)
d..2d-1        ``v``        velocity
2d             ``D``        dissipated energy accumulated at this node
2d+1           ``W``        external work accumulated at this node
=============  ===========  ===============================================

The redistribution model puts two running sums in front and two
multipliers behind: ``sigma, rho, r, v, D, W, Theta, mu`` (``sigma`` the
running sum of segment lengths, ``rho`` of their rates, ``Theta`` and
``mu`` per-node copies of the uniform multipliers). See :mod:`.chain` for
the equations.

A string on ``K`` surfaces (``[[surfaces]]``) appends two slots per
surface at the end of every node block: ``nu_k`` (the multiplier of the
velocity-level constraint ``grad g_k . v = 0``: the normal reaction
``nu_k grad g_k``) and ``eta_k`` (the GGL multiplier that keeps the
position on ``g_k = 0``); see :mod:`.surface_rows`. Their rows are
node-local, so they widen the band only by their own ``2 K`` slots.

The order is chosen for a narrow band: the widest couplings are the
velocity rows to the neighbours' positions and velocities, so ``r, v``
stay contiguous and everything that couples to one side only sits on that
side of them (the running sums look left, the multiplier copies right).
The bandwidth is derived from :meth:`StateLayout.block_mask`, the
structural non-zeros of the Jacobian blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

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
    surfaces : int
        Number of constraint surfaces ``K`` (two slots ``nu_k, eta_k`` each).
    """

    segments: int
    dim: int
    redistribution: bool = False
    surfaces: int = 0

    @cached_property
    def nodes(self) -> int:
        return self.segments + 1

    @cached_property
    def per_node(self) -> int:
        return self._surface_base + 2 * self.surfaces

    @cached_property
    def _surface_base(self) -> int:
        return 2 * self.dim + 2 + (4 if self.redistribution else 0)

    @cached_property
    def size(self) -> int:
        return self.nodes * self.per_node

    @cached_property
    def _base(self) -> int:
        return 2 if self.redistribution else 0

    # offsets inside a node block (cached: the residual reads them many times per call)
    @cached_property
    def sigma(self) -> int:
        return 0

    @cached_property
    def rho(self) -> int:
        return 1

    @cached_property
    def r(self) -> slice:
        return slice(self._base, self._base + self.dim)

    @cached_property
    def v(self) -> slice:
        return slice(self._base + self.dim, self._base + 2 * self.dim)

    @cached_property
    def D(self) -> int:
        return self._base + 2 * self.dim

    @cached_property
    def W(self) -> int:
        return self._base + 2 * self.dim + 1

    @cached_property
    def theta(self) -> int:
        return self._base + 2 * self.dim + 2

    @cached_property
    def mu(self) -> int:
        return self._base + 2 * self.dim + 3

    def nu(self, k: int) -> int:
        """Offset of surface ``k``'s reaction multiplier ``nu_k``."""
        return self._surface_base + 2 * k

    def eta(self, k: int) -> int:
        """Offset of surface ``k``'s GGL multiplier ``eta_k``."""
        return self._surface_base + 2 * k + 1

    @cached_property
    def surface_slots(self) -> np.ndarray:
        """Offsets of every ``nu_k, eta_k`` (the algebraic unknowns of the surfaces)."""
        return np.arange(self._surface_base, self.per_node)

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

    def block_mask(self) -> np.ndarray:
        """Structural non-zeros ``mask[k, a, b]`` of d res_i[a] / d y_{i+k-1}[b].

        Every node's rows couple to the neighbour blocks only as listed here;
        :meth:`Chain.jacobian_blocks` writes nothing else (tested).
        """
        p = self.per_node
        m = np.zeros((3, p, p), bool)
        r, v = self.r, self.v
        rv = np.r_[r, v]
        LEFT, SELF, RIGHT = 0, 1, 2
        m[SELF, r, r] = m[SELF, r, v] = True
        m[np.ix_(range(3), np.arange(p)[v], rv)] = True  # springs and damping couple both neighbours
        m[SELF, self.D, self.D] = m[SELF, self.W, self.W] = True
        # D and W rows: powers of segment i (nodes i, i+1), incl. the reactions of held ends
        for row in (self.D, self.W):
            m[SELF, row, rv] = m[RIGHT, row, rv] = True
        if self.redistribution:
            m[LEFT, r, r] = m[RIGHT, r, r] = True  # GGL term mu_i (e_{i-1} - e_i)
            m[SELF, r, self.mu] = True
            m[LEFT, v, self.theta] = m[SELF, v, self.theta] = True
            m[SELF, self.W, self.theta] = m[SELF, self.D, self.theta] = True
            m[SELF, self.sigma, self.sigma] = m[LEFT, self.sigma, self.sigma] = True
            m[SELF, self.sigma, r] = m[LEFT, self.sigma, r] = True
            m[SELF, self.rho, self.rho] = m[LEFT, self.rho, self.rho] = True
            m[SELF, self.rho, rv] = m[LEFT, self.rho, rv] = True
            m[SELF, self.theta, self.theta] = m[RIGHT, self.theta, self.theta] = True
            m[SELF, self.theta, self.rho] = True  # rho_N = 0 at the last node
            m[SELF, self.mu, self.mu] = m[RIGHT, self.mu, self.mu] = True
            m[SELF, self.mu, self.sigma] = True  # sigma_N - l at the last node
        for k in range(self.surfaces):  # node-local rows (surface_rows)
            nu, eta = self.nu(k), self.eta(k)
            m[SELF, r, eta] = m[SELF, v, nu] = m[SELF, self.D, nu] = True
            m[SELF, nu, nu] = m[SELF, eta, eta] = True
            m[SELF, nu, rv] = m[SELF, eta, r] = True
        return m

    @cached_property
    def _pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n, p = self.nodes, self.per_node
        i = np.arange(n)[:, None, None, None]
        k = np.arange(3)[None, :, None, None]
        a = np.arange(p)[None, None, :, None]
        b = np.arange(p)[None, None, None, :]
        rows = np.broadcast_to(i * p + a, (n, 3, p, p)).ravel()
        cols = np.broadcast_to((i + k - 1) * p + b, (n, 3, p, p)).ravel()
        keep = (cols >= 0) & (cols < self.size) & np.broadcast_to(self.block_mask(), (n, 3, p, p)).ravel()
        return rows[keep], cols[keep], np.flatnonzero(keep)

    def pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns of the structural non-zeros of the Jacobian."""
        rows, cols, _ = self._pattern
        return rows, cols

    def pattern_index(self) -> np.ndarray:
        """Positions of :meth:`pattern` entries in ``blocks.ravel()`` of shape (N+1, 3, p, p)."""
        return self._pattern[2]

    def bandwidth(self) -> tuple[int, int]:
        """(lower, upper) bandwidth of the Jacobian, derived from the pattern."""
        rows, cols = self.pattern()
        return int(np.max(rows - cols)), int(np.max(cols - rows))
