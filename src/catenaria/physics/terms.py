"""Physics terms: every external load on the chain's nodes, each one object.

A :class:`NodeTerm` is a force on every node ``i`` of the form
``F_i = w_i a(t, r_i, v_i)``: a weight per node ``w`` (the node's mass for
gravity, a field or linear drag; its rest length for a load per unit length;
its displaced fluid mass for buoyancy) times an acceleration that depends on
the node's own position and velocity only. Each term owns, in one class:

* its force and the per-node Jacobian blocks ``dF/dr``, ``dF/dv``
  (:meth:`NodeTerm.acceleration`; numpy, vectorised over nodes);
* its energy: the potential per unit weight (:meth:`NodeTerm.potential`,
  ``None`` when the force has none), the power that external agents feed
  in (:meth:`NodeTerm.work_rate`: ``dphi/dt`` at fixed ``r`` for a
  time-dependent potential) and the power it dissipates
  (:meth:`NodeTerm.dissipation`), so that for every term
  ``dU/dt + Q - P = -F . v`` along any motion (tested for every term);
* its compiled kernel (:attr:`NodeTerm.kernel`, a numba function with the
  one signature of :attr:`NodeTerm.kernel`, fed with :meth:`NodeTerm.parameters`
  at ``t``); the numpy methods are its test oracle and the ``kernels =
  "numpy"`` path;
* its part of the static problem: at rest a term is its force (the discrete
  static solve and :meth:`Chain.static_residual` call the same methods).

The per-node blocks fit the chain's band (a node couples to itself), so a
new term never changes the layout. Gravity and linear drag are *fused*:
the chain's core kernel (:mod:`catenaria.discretisation.kernels`) adds them
in its own loop (:meth:`NodeTerm.core`), which keeps the string-only cases
exactly as fast as before; every other term runs its own kernel after the
core (:func:`node_loads`, :func:`node_jacobian`).

A new term (a field, a load per unit length) is one subclass: the four
numpy methods, ``parameters`` and a kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jit import MAXDIM
from ..jit import jit as _jit


@dataclass
class NodeLoads:
    """What the terms put on every node (arrays over the ``n`` nodes).

    ``force (n, dim)`` and its blocks ``force_dr, force_dv (n, dim, dim)``;
    ``power`` (external work rate, booked on the W rows) and
    ``dissipation`` (the D rows), ``(n,)``, with their gradients ``(n, dim)``.
    """

    force: np.ndarray
    force_dr: np.ndarray
    force_dv: np.ndarray
    power: np.ndarray
    power_dr: np.ndarray
    power_dv: np.ndarray
    dissipation: np.ndarray
    dissipation_dr: np.ndarray
    dissipation_dv: np.ndarray

    @classmethod
    def zeros(cls, n: int, dim: int) -> "NodeLoads":
        v, m, s = (n, dim), (n, dim, dim), (n,)
        return cls(np.zeros(v), np.zeros(m), np.zeros(m), np.zeros(s), np.zeros(v), np.zeros(v),
                   np.zeros(s), np.zeros(v), np.zeros(v))

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The nine arrays in the kernels' order ``F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv``."""
        return (self.force, self.power, self.dissipation, self.force_dr, self.force_dv,
                self.power_dr, self.power_dv, self.dissipation_dr, self.dissipation_dv)


class NodeTerm:
    """``F_i = w_i a(t, r_i, v_i)`` (see the module docstring).

    Subclasses set :attr:`name` and :attr:`kernel` and define
    :meth:`acceleration`, :meth:`potential`, :meth:`parameters` and, when
    not zero, :meth:`work_rate` and :meth:`dissipation`.
    """

    #: short name (diagnostics, test ids)
    name: str = ""
    #: the compiled kernel: ``kernel(y, idx, weight, parameters, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv)``
    #: adds the term's loads (and with ``jac`` their blocks) into the :class:`NodeLoads` arrays
    kernel = None
    #: added by the chain's core kernel (:meth:`core`) instead of :attr:`kernel`
    fused: bool = False

    def __init__(self, weight: np.ndarray) -> None:
        self.weight = np.ascontiguousarray(weight, dtype=float)

    # ---------------------------------------------------------------- physics (numpy)
    def acceleration(self, t: float, r: np.ndarray, v: np.ndarray):
        """``a (n, dim)``, ``da/dr (n, dim, dim)``, ``da/dv (n, dim, dim)`` per unit weight."""
        raise NotImplementedError

    def potential(self, t: float, r: np.ndarray) -> np.ndarray | None:
        """Potential per unit weight ``phi(t, r_i)`` with ``a = -grad phi`` (None: no potential)."""
        return None

    def work_rate(self, t: float, r: np.ndarray, v: np.ndarray):
        """External power per unit weight and its gradients in ``r`` and ``v`` (``(n,)``, ``(n, dim)`` x 2)."""
        z = np.zeros_like(r)
        return np.zeros(r.shape[0]), z, z

    def dissipation(self, t: float, r: np.ndarray, v: np.ndarray):
        """Dissipated power per unit weight and its gradients in ``r`` and ``v``."""
        z = np.zeros_like(r)
        return np.zeros(r.shape[0]), z, z

    def parameters(self, t: float) -> np.ndarray:
        """The float array the compiled kernel reads at ``t``."""
        raise NotImplementedError

    def core(self, t: float) -> tuple[float, float, float]:
        """``(g, g', drag)`` this term adds to the core kernel (fused terms only)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- derived
    def loads(self, t: float, r: np.ndarray, v: np.ndarray) -> NodeLoads:
        """Force, power, dissipation and their derivatives on every node (the numpy reference)."""
        w = self.weight
        a, a_r, a_v = self.acceleration(t, r, v)
        P, P_r, P_v = self.work_rate(t, r, v)
        Q, Q_r, Q_v = self.dissipation(t, r, v)
        wv, wm = w[:, None], w[:, None, None]
        return NodeLoads(wv * a, wm * a_r, wm * a_v, w * P, wv * P_r, wv * P_v, w * Q, wv * Q_r, wv * Q_v)

    def energy(self, t: float, r: np.ndarray) -> float:
        """Potential energy ``sum_i w_i phi(t, r_i)`` (0 without a potential)."""
        phi = self.potential(t, r)
        return 0.0 if phi is None else float(np.sum(self.weight * phi))

    def breakpoints(self) -> list[float]:
        """Times where the term's data are not smooth (the integrator starts a phase there)."""
        return []

    def outputs(self, t: float, r: np.ndarray) -> dict[str, float]:
        """Output values the term produces (keys of :mod:`catenaria.schema` variables; none by default)."""
        return {}

    def static_guess(self, r: np.ndarray) -> np.ndarray:
        """A start for the discrete static solve, improved from ``r`` where the term knows better (its part of statics)."""
        return r


def add_loads(terms, t: float, r: np.ndarray, v: np.ndarray) -> NodeLoads:
    """The sum of the terms' :meth:`NodeTerm.loads` (numpy)."""
    total = NodeLoads.zeros(r.shape[0], r.shape[1])
    for term in terms:
        for acc, part in zip(total.arrays(), term.loads(t, r, v).arrays()):
            acc += part
    return total


# ------------------------------------------------------------------ gravity and drag
class Gravity(NodeTerm):
    """Uniform gravity ``g(t)`` along ``-z`` on a weight per node (the node masses).

    With ``weight = -displaced mass`` it is buoyancy. ``fused``: the core
    kernel adds it (the chain's own gravity, on the node masses).
    """

    name = "gravity"

    def __init__(self, weight: np.ndarray, spec, fused: bool = False) -> None:
        super().__init__(weight)
        self.spec, self.fused = spec, fused

    def acceleration(self, t, r, v):
        a = np.zeros_like(r)
        a[:, -1] = -self.spec.value(t)
        z = np.zeros(r.shape + (r.shape[1],))
        return a, z, z.copy()

    def potential(self, t, r):
        return self.spec.value(t) * r[:, -1]

    def work_rate(self, t, r, v):
        grad = np.zeros_like(r)
        grad[:, -1] = self.spec.rate(t)
        return self.spec.rate(t) * r[:, -1], grad, np.zeros_like(r)

    def parameters(self, t):
        return np.array([self.spec.value(t), self.spec.rate(t)])

    def core(self, t):
        return float(self.spec.value(t)), float(self.spec.rate(t)), 0.0

    def breakpoints(self):
        return [self.spec.ramp_time] if self.spec.ramp_time > 0 else []


@_jit
def _gravity_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, r0 = idx[0], idx[1], idx[2]
    g, grate = prm[0], prm[1]
    for i in range(w.size):
        F[i, dim - 1] -= w[i] * g
        P[i] += grate * w[i] * y[i * p + r0 + dim - 1]
        if jac:
            Pr[i, dim - 1] += grate * w[i]


Gravity.kernel = staticmethod(_gravity_kernel)


class LinearDrag(NodeTerm):
    """Numerical drag ``-c v`` per unit weight (the ``damping.drag`` keys; dissipates ``c w |v|^2``)."""

    name = "drag"

    def __init__(self, weight: np.ndarray, rate: float, fused: bool = False) -> None:
        super().__init__(weight)
        self.rate, self.fused = float(rate), fused

    def acceleration(self, t, r, v):
        dim = r.shape[1]
        a_v = np.broadcast_to(-self.rate * np.eye(dim), r.shape + (dim,)).copy()
        return -self.rate * v, np.zeros_like(a_v), a_v

    def dissipation(self, t, r, v):
        return self.rate * np.einsum("ij,ij->i", v, v), np.zeros_like(r), 2 * self.rate * v

    def parameters(self, t):
        return np.array([self.rate])

    def core(self, t):
        return 0.0, 0.0, self.rate


@_jit
def _drag_kernel(y, idx, w, prm, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv):
    p, dim, v0 = idx[0], idx[1], idx[3]
    c = prm[0]
    for i in range(w.size):
        for k in range(MAXDIM):
            if k == dim:
                break
            vk = y[i * p + v0 + k]
            F[i, k] -= c * w[i] * vk
            Q[i] += c * w[i] * vk * vk
            if jac:
                Fv[i, k, k] -= c * w[i]
                Qv[i, k] += 2 * c * w[i] * vk


LinearDrag.kernel = staticmethod(_drag_kernel)


# ------------------------------------------------------------------ assembly kernels
@_jit
def apply_loads(res, net, idx, F, P, Q):
    """Add the terms' loads to the residual's ``v, D, W`` rows and to the net force per node."""
    p, dim, v0, iD, iW = idx[0], idx[1], idx[3], idx[4], idx[5]
    for i in range(F.shape[0]):
        a = i * p
        for k in range(MAXDIM):
            if k == dim:
                break
            res[a + v0 + k] -= F[i, k]
            net[i, k] += F[i, k]
        res[a + iD] -= Q[i]
        res[a + iW] -= P[i]


@_jit
def apply_jacobian(J, idx, Fr, Fv, Pr, Pv, Qr, Qv):
    """Add the terms' per-node blocks to the Jacobian's ``v, D, W`` rows (diagonal blocks)."""
    p, dim, r0, v0, iD, iW = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    for i in range(Fr.shape[0]):
        for k in range(MAXDIM):
            if k == dim:
                break
            for q in range(MAXDIM):
                if q == dim:
                    break
                J[i, 1, v0 + k, r0 + q] -= Fr[i, k, q]
                J[i, 1, v0 + k, v0 + q] -= Fv[i, k, q]
            J[i, 1, iD, r0 + k] -= Qr[i, k]
            J[i, 1, iD, v0 + k] -= Qv[i, k]
            J[i, 1, iW, r0 + k] -= Pr[i, k]
            J[i, 1, iW, v0 + k] -= Pv[i, k]


def compiled_loads(terms, t: float, y: np.ndarray, idx: np.ndarray, acc: NodeLoads, jac: bool) -> NodeLoads:
    """The terms' loads from their compiled kernels, summed into ``acc`` (zeroed first)."""
    for a in acc.arrays():
        a.fill(0.0)
    arrays = acc.arrays()
    for term in terms:
        term.kernel(y, idx, term.weight, np.asarray(term.parameters(t), dtype=float), jac, *arrays)
    return acc
