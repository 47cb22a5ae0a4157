"""Test helper: a random line of a chain (shared by the kernel-consistency tests of the one-step scheme)."""

from __future__ import annotations

import numpy as np


def random_line(chain, dim: int, stretches, rng: np.random.Generator, speed: float = 1.0):
    """Node positions from end a along random directions, each segment ``h_j`` times a random choice of
    ``stretches`` (slack below 1, taut above), and random node velocities of scale ``speed``."""
    steps = rng.normal(size=(chain.N, dim))
    steps /= np.linalg.norm(steps, axis=1)[:, None]
    steps *= (chain.h * rng.choice(stretches, chain.N))[:, None]
    r = np.vstack([np.zeros(dim), np.cumsum(steps, axis=0)])
    v = rng.normal(scale=speed, size=r.shape)
    return r, v
