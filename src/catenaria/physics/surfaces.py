"""Surfaces a string is constrained to: every kind is a quadric ``g(r) = r.A r + b.r + c = 0``.

A plane, a sphere and a cylinder (any axis) are quadrics with a constant
Hessian ``2 A``, so one class holds them all: the constraint value, its
gradient and its Hessian are exact and cheap, which is what the DAE rows,
their Jacobian, the static Newton and the linearised modes need.

The three named kinds are scaled so that ``g`` is the signed distance to
first order (``|grad g| = 1`` on the surface), hence a multiplier ``nu``
with the reaction ``nu grad g`` has the units of a force and
``|nu|`` is the normal reaction's magnitude:

* plane through ``point`` with unit ``normal``: ``g = n.(r - p)``;
* sphere of ``centre``, ``radius`` R: ``g = (|r - c|^2 - R^2) / (2 R)``;
* cylinder of ``axis`` a (unit) through ``point`` p, radius R:
  ``g = (|P (r - p)|^2 - R^2) / (2 R)``, ``P = I - a a^T``;
* ``quadric``: ``matrix`` A (its symmetric part), ``vector`` b, ``constant`` c,
  as given (no normalisation: ``|grad g|`` may vary over the surface).

``g > 0`` is *outside* (the side the plane's normal points to, outside the
sphere or cylinder); ``side = "outside"`` makes the constraint unilateral
(``g >= 0``: the string may lift off), ``side = "both"`` bilateral.

In 2-D (``x, z``) a sphere is a circle and a cylinder's axis must be ``y``
(out of the plane of motion) — it is then the same circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .seabed import seabed_defaults

#: |g| at a held end, relative to the line length, accepted as "on the surface"
ON_SURFACE = 1e-9


@dataclass(frozen=True)
class Surface:
    """One constraint surface ``g(r) = r.A r + b.r + c = 0``.

    Parameters
    ----------
    A : ndarray, shape (d, d)
        Symmetric matrix of the quadratic part.
    b : ndarray, shape (d,)
        Linear part.
    c : float
        Constant.
    side : {"both", "outside"}
        Bilateral (the string stays on the surface) or unilateral (``g >= 0``).
    friction : float
        Coulomb coefficient of the surface (capstan friction); 0: frictionless.
    stick_speed : float
        Width of the regularised stick band of the friction (m/s).
    name : str
        Where the surface came from (``surfaces[k]``), for messages.
    """

    A: np.ndarray
    b: np.ndarray
    c: float
    side: str = "both"
    friction: float = 0.0
    stick_speed: float = 1e-3
    name: str = "surface"

    @property
    def dim(self) -> int:
        return self.b.size

    @property
    def hessian(self) -> np.ndarray:
        """``d^2 g / dr^2 = 2 A`` (constant)."""
        return 2.0 * self.A

    def value(self, r: np.ndarray) -> np.ndarray:
        """``g`` at every row of ``r`` (shape (..., d) -> (...))."""
        r = np.asarray(r, dtype=float)
        return np.einsum("...i,ij,...j->...", r, self.A, r) + r @ self.b + self.c

    def gradient(self, r: np.ndarray) -> np.ndarray:
        """``grad g = 2 A r + b`` at every row of ``r``."""
        return 2.0 * np.asarray(r, dtype=float) @ self.A + self.b

    def normal(self, r: np.ndarray) -> np.ndarray:
        """Unit outward normal ``grad g / |grad g|`` at every row of ``r``."""
        G = self.gradient(r)
        return G / np.linalg.norm(G, axis=-1, keepdims=True)

    def project(self, r: np.ndarray, tol: float = 1e-14, max_iter: int = 50) -> np.ndarray:
        """Points of the surface near ``r``: Newton steps along the gradient, row by row.

        Each step ``r -= g grad g / |grad g|^2`` is the closest point of the
        tangent plane; on a plane, sphere or cylinder it converges to the
        closest point of the surface in a few steps.

        Raises
        ------
        ValueError
            A point where the gradient vanishes (the centre of a sphere, the
            axis of a cylinder): it has no nearest point on the surface.
        """
        r = np.array(r, dtype=float, copy=True)
        scale = max(1.0, float(np.max(np.abs(r)))) if r.size else 1.0
        for _ in range(max_iter):
            g = self.value(r)
            if np.all(np.abs(g) <= tol * scale):
                break
            G = self.gradient(r)
            n2 = np.einsum("...i,...i->...", G, G)
            if np.any(n2 == 0.0):
                raise ValueError(f"{self.name}: a point at which the surface's gradient vanishes has no "
                                 "nearest point on it")
            r -= (g / n2)[..., None] * G
        return r

    def tangent_projector(self, r: np.ndarray) -> np.ndarray:
        """``I - n n^T`` at every row of ``r`` (shape (..., d, d))."""
        n = self.normal(r)
        return np.eye(self.dim) - n[..., :, None] * n[..., None, :]


def _unit(v, name: str, key: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(v))
    if not norm > 0:
        raise ValueError(f"{name}.{key}: must not be the zero vector")
    return v / norm


def surface_from_spec(spec, dim: int, name: str = "surface", stick_speed: float = 1e-3) -> Surface:
    """The quadric of one ``[[surfaces]]`` table (:class:`catenaria.case.SurfaceSpec`) in ``dim`` dimensions."""
    side, mu = spec.side, float(spec.friction)
    vs = float(spec.stick_speed) if spec.stick_speed is not None else float(stick_speed)
    if spec.kind == "plane":
        n = _unit(spec.normal, name, "normal")
        p = np.asarray(spec.point, dtype=float)
        return Surface(np.zeros((dim, dim)), n, -float(n @ p), side, mu, vs, name)
    if spec.kind == "sphere":
        c0, R = np.asarray(spec.centre, dtype=float), float(spec.radius)
        return Surface(np.eye(dim) / (2 * R), -c0 / R, (c0 @ c0 - R * R) / (2 * R), side, mu, vs, name)
    if spec.kind == "cylinder":
        a = _unit(spec.axis, name, "axis")
        p, R = np.asarray(spec.point, dtype=float), float(spec.radius)
        # in 2-D the axis is y, out of the x-z plane: the cylinder cuts the plane in a circle
        P = (np.eye(dim) - (np.outer(a, a) if dim == 3 else 0.0)) / (2 * R)
        return Surface(P, -2.0 * P @ p, float(p @ P @ p) - R / 2, side, mu, vs, name)
    A = np.asarray(spec.matrix, dtype=float)
    return Surface(0.5 * (A + A.T), np.asarray(spec.vector, dtype=float), float(spec.constant), side, mu, vs, name)


def surfaces_from_case(case) -> tuple[Surface, ...]:
    """The constraint surfaces of a case (``[[surfaces]]``), in order; none: ``()``.

    The friction's stick band defaults to the seabed's, ``1e-3 sqrt(g l)``
    (:func:`catenaria.physics.seabed.seabed_defaults`).
    """
    lam = case.string.density
    vs = seabed_defaults(lam * case.gravity.g, lam, 1.0, case.gravity.g, case.string.length,
                         stiffness=1.0, damping=0.0).stick_speed
    return tuple(surface_from_spec(spec, case.dimension, f"surfaces[{k}]", vs) for k, spec in enumerate(case.surfaces))


def reaction_outputs(surfaces: tuple[Surface, ...], r: np.ndarray, nu: np.ndarray, contact: np.ndarray) -> dict:
    """The output variables ``normal_reaction`` (N per node) and ``surface_defect`` (m) of a state on surfaces.

    Parameters
    ----------
    surfaces : tuple of Surface
        The case's surfaces.
    r : ndarray, shape (N+1, d)
        Node positions.
    nu : ndarray, shape (N+1, len(surfaces))
        The multipliers (reaction ``nu grad g``; 0 off contact).
    contact : ndarray of bool, same shape as ``nu``
        Which node each surface holds.
    """
    grad = np.stack([np.linalg.norm(S.gradient(r), axis=1) for S in surfaces], axis=1)
    gap = np.stack([np.abs(S.value(r)) for S in surfaces], axis=1)
    return {"normal_reaction": np.sum(np.where(contact, nu, 0.0) * grad, axis=1),
            "surface_defect": float(np.max(np.where(contact, gap, 0.0), initial=0.0))}

