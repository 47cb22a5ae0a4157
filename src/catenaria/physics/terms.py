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

Two kinds see more than a node: a :class:`SegmentTerm` (a load on every
segment from its chord and midpoint velocity, shared by its two nodes:
line drag) and a :class:`NeighbourTerm` (a node term whose force also
depends on its neighbours' positions, e.g. through the line's local axis:
the seabed's axial and transverse friction), whose extra blocks fill the
band's neighbour blocks (:func:`apply_neighbour_jacobian`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from operator import attrgetter

import numpy as np

from ..jit import MAXDIM
from ..jit import jit as _jit


_GETTERS: dict[type, attrgetter] = {}


def _getter(cls) -> attrgetter:
    # the dataclass fields' getter once per class (arrays() runs at every residual and Jacobian call)
    get = _GETTERS.get(cls)
    if get is None:
        get = _GETTERS[cls] = attrgetter(*(f.name for f in fields(cls)))
    return get


class _Loads:
    """Arrays over nodes or segments, in the kernels' order (the dataclass fields' order)."""

    #: shape of each field in order: "v" (n, dim), "m" (n, dim, dim), "s" (n,)
    _SHAPES = ""

    @classmethod
    def zeros(cls, n: int, dim: int):
        shapes = {"v": (n, dim), "m": (n, dim, dim), "s": (n,)}
        return cls(*(np.zeros(shapes[k]) for k in cls._SHAPES))

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays in the kernels' order."""
        return _getter(type(self))(self)


@dataclass
class NodeLoads(_Loads):
    """What the terms put on every node (arrays over the ``n`` nodes), in the kernels' order
    ``F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv``.

    ``force (n, dim)`` and its blocks ``force_dr, force_dv (n, dim, dim)``;
    ``power`` (external work rate, booked on the W rows) and
    ``dissipation`` (the D rows), ``(n,)``, with their gradients ``(n, dim)``.
    """

    force: np.ndarray
    power: np.ndarray
    dissipation: np.ndarray
    force_dr: np.ndarray
    force_dv: np.ndarray
    power_dr: np.ndarray
    power_dv: np.ndarray
    dissipation_dr: np.ndarray
    dissipation_dv: np.ndarray

    _SHAPES = "vssmmvvvv"


class Term:
    """What every physics term has besides its loads: the times it is not smooth, its outputs, its static start."""

    #: short name (diagnostics, test ids)
    name: str = ""

    def breakpoints(self) -> list[float]:
        """Times where the term's data are not smooth (the integrator starts a phase there)."""
        return []

    def outputs(self, t: float, r: np.ndarray) -> dict[str, float]:
        """Output values the term produces (keys of :mod:`catenaria.schema` variables; none by default)."""
        return {}

    def static_guess(self, r: np.ndarray) -> np.ndarray:
        """A start for the discrete static solve, improved from ``r`` where the term knows better (its part of statics)."""
        return r


class NodeTerm(Term):
    """``F_i = w_i a(t, r_i, v_i)`` (see the module docstring).

    Subclasses set :attr:`name` and :attr:`kernel` and define
    :meth:`acceleration`, :meth:`potential`, :meth:`parameters` and, when
    not zero, :meth:`work_rate` and :meth:`dissipation`.
    """

    #: the compiled kernel: ``kernel(y, idx, weight, parameters, jac, F, P, Q, Fr, Fv, Pr, Pv, Qr, Qv)``
    #: adds the term's loads (and with ``jac`` their blocks) into the :class:`NodeLoads` arrays
    kernel = None
    #: added by the chain's core kernel (:meth:`core`) instead of :attr:`kernel`
    fused: bool = False
    #: the term's data depend on time (else :meth:`parameters` and :meth:`core` are constant)
    varies: bool = True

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
        return NodeLoads(force=wv * a, power=w * P, dissipation=w * Q, force_dr=wm * a_r, force_dv=wm * a_v,
                         power_dr=wv * P_r, power_dv=wv * P_v, dissipation_dr=wv * Q_r, dissipation_dv=wv * Q_v)

    def force(self, t: float, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The force on every node alone (:meth:`loads` without the blocks, powers and dissipation)."""
        return self.weight[:, None] * self.acceleration(t, r, v)[0]

    def energy(self, t: float, r: np.ndarray) -> float:
        """Potential energy ``sum_i w_i phi(t, r_i)`` (0 without a potential)."""
        phi = self.potential(t, r)
        return 0.0 if phi is None else float(np.sum(self.weight * phi))


def load_time_functions(case) -> list:
    """The time functions of a case's external loads besides gravity ([[fields]], the current).

    The integrator starts a phase at their breakpoints and knows when the
    loads stop changing (the one place that lists the loads' time keys).
    """
    functions = [f for spec in case.fields
                 for f in (spec.force_function, spec.scalar_function("mu"), spec.scalar_function("omega"))]
    if case.fluid is not None:
        functions.append(case.fluid.current_function)
    return [f for f in functions if f is not None]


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
        self.varies = spec.ramp_time > 0

    def acceleration(self, t, r, v):
        a = np.zeros_like(r)
        a[:, -1] = -self.spec.value(t)
        z = np.zeros(r.shape + (r.shape[1],))
        return a, z, z.copy()

    def force(self, t, r, v):
        F = np.zeros_like(r)
        F[:, -1] = -self.spec.value(t) * self.weight
        return F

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
    varies = False

    def __init__(self, weight: np.ndarray, rate: float, fused: bool = False) -> None:
        super().__init__(weight)
        self.rate, self.fused = float(rate), fused

    def acceleration(self, t, r, v):
        dim = r.shape[1]
        a_v = np.broadcast_to(-self.rate * np.eye(dim), r.shape + (dim,)).copy()
        return -self.rate * v, np.zeros_like(a_v), a_v

    def force(self, t, r, v):
        return -self.rate * self.weight[:, None] * v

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
    """The terms' loads from their compiled kernels, summed into ``acc`` (zeroed first).

    Without ``jac`` only the force, power and dissipation are zeroed: the kernels leave the blocks
    alone then, and a Jacobian call zeroes everything before it sums them (the residual is hot).
    """
    arrays = acc.arrays()
    for a in arrays if jac else arrays[:3]:
        a.fill(0.0)
    for term in terms:
        term.kernel(y, idx, term.weight, np.asarray(term.parameters(t), dtype=float), jac, *arrays)
    return acc


# ------------------------------------------------------------------ segment terms
@dataclass
class SegmentLoads(_Loads):
    """What segment terms put on every segment (arrays over the ``N`` segments), in the kernels' order
    ``F, Fd, Fu, P, Pd, Pu, Q, Qd, Qu``.

    ``force (N, dim)`` on the segment, shared half and half by its two
    nodes, with its blocks in ``d = r_{j+1} - r_j`` and in the midpoint
    velocity ``ubar = (v_j + v_{j+1}) / 2``; ``power`` and ``dissipation``
    (booked on the left node's W and D rows) with their gradients.
    """

    force: np.ndarray
    force_d: np.ndarray
    force_u: np.ndarray
    power: np.ndarray
    power_d: np.ndarray
    power_u: np.ndarray
    dissipation: np.ndarray
    dissipation_d: np.ndarray
    dissipation_u: np.ndarray

    _SHAPES = "vmmsvvsvv"

    def node_forces(self) -> np.ndarray:
        """The segment forces on the nodes, half to each end of a segment."""
        F = np.zeros((self.force.shape[0] + 1, self.force.shape[1]))
        F[:-1] += 0.5 * self.force
        F[1:] += 0.5 * self.force
        return F

    def node_blocks(self, node: int) -> tuple[np.ndarray, np.ndarray]:
        """``dF_node / dr_{node+k-1}`` and ``dF_node / dv_{node+k-1}``, ``k = 0, 1, 2`` (held ends' reactions)."""
        N, dim = self.force.shape
        Br, Bv = np.zeros((3, dim, dim)), np.zeros((3, dim, dim))
        if node < N:  # the segment to the right: d = r_{node+1} - r_node
            Br[1] -= 0.5 * self.force_d[node]
            Br[2] += 0.5 * self.force_d[node]
            Bv[1] += 0.25 * self.force_u[node]
            Bv[2] += 0.25 * self.force_u[node]
        if node > 0:  # the segment to the left: d = r_node - r_{node-1}
            Br[1] += 0.5 * self.force_d[node - 1]
            Br[0] -= 0.5 * self.force_d[node - 1]
            Bv[1] += 0.25 * self.force_u[node - 1]
            Bv[0] += 0.25 * self.force_u[node - 1]
        return Br, Bv


class SegmentTerm(Term):
    """A load on every segment that depends on its chord ``d`` and midpoint velocity (drag on a line).

    Subclasses define :meth:`segment_loads` (numpy reference), :meth:`parameters`
    and :attr:`kernel` ``(y, idx, parameters, jac, F, Fd, Fu, P, Pd, Pu, Q, Qd, Qu)``,
    which *sets* the nine :class:`SegmentLoads` arrays. A segment term has no
    potential (its energy is in the dissipation and the work).
    """

    kernel = None

    def segment_loads(self, t: float, d: np.ndarray, ubar: np.ndarray) -> tuple[np.ndarray, ...]:
        raise NotImplementedError

    def parameters(self, t: float) -> np.ndarray:
        raise NotImplementedError

    def loads(self, t: float, r: np.ndarray, v: np.ndarray) -> SegmentLoads:
        """The segment loads of node positions and velocities (numpy reference)."""
        return SegmentLoads(*self.segment_loads(t, np.diff(r, axis=0), 0.5 * (v[1:] + v[:-1])))

    def energy(self, t: float, r: np.ndarray) -> float:
        return 0.0


def add_segment_loads(terms, t: float, r: np.ndarray, v: np.ndarray) -> SegmentLoads:
    """The sum of the segment terms' loads (numpy)."""
    total = SegmentLoads.zeros(r.shape[0] - 1, r.shape[1])
    for term in terms:
        for acc, part in zip(total.arrays(), term.loads(t, r, v).arrays()):
            acc += part
    return total


def compiled_segment_loads(terms, t: float, y: np.ndarray, idx: np.ndarray, acc: SegmentLoads,
                           part: SegmentLoads, jac: bool) -> SegmentLoads:
    """The segment terms' loads from their kernels, summed into ``acc`` (``part`` is scratch)."""
    if len(terms) == 1:  # the common case: the kernel writes the total directly
        terms[0].kernel(y, idx, np.asarray(terms[0].parameters(t), dtype=float), jac, *acc.arrays())
        return acc
    for a in acc.arrays():
        a.fill(0.0)
    for term in terms:
        term.kernel(y, idx, np.asarray(term.parameters(t), dtype=float), jac, *part.arrays())
        for a, b in zip(acc.arrays(), part.arrays()):
            a += b
    return acc


@_jit
def apply_segment_loads(res, net, idx, F, P, Q):
    """Add the segment loads to the residual: half the force to each node, power and dissipation at the left one."""
    p, dim, v0, iD, iW = idx[0], idx[1], idx[3], idx[4], idx[5]
    for j in range(F.shape[0]):
        a, b = j * p, (j + 1) * p
        for k in range(MAXDIM):
            if k == dim:
                break
            half = 0.5 * F[j, k]
            res[a + v0 + k] -= half
            res[b + v0 + k] -= half
            net[j, k] += half
            net[j + 1, k] += half
        res[a + iD] -= Q[j]
        res[a + iW] -= P[j]


@_jit
def apply_segment_jacobian(J, idx, Fd, Fu, Pd, Pu, Qd, Qu):
    """Add the segment loads' blocks: both nodes' velocity rows, the left node's D and W rows."""
    p, dim, r0, v0, iD, iW = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    for j in range(Fd.shape[0]):
        for k in range(MAXDIM):
            if k == dim:
                break
            for q in range(MAXDIM):
                if q == dim:
                    break
                hd = 0.5 * Fd[j, k, q]
                qu = 0.25 * Fu[j, k, q]
                # node j: d/dr_j = -Fd/2, d/dr_{j+1} = +Fd/2; node j+1 the same; residual rows carry -F
                J[j, 1, v0 + k, r0 + q] += hd
                J[j, 2, v0 + k, r0 + q] -= hd
                J[j + 1, 0, v0 + k, r0 + q] += hd
                J[j + 1, 1, v0 + k, r0 + q] -= hd
                J[j, 1, v0 + k, v0 + q] -= qu
                J[j, 2, v0 + k, v0 + q] -= qu
                J[j + 1, 0, v0 + k, v0 + q] -= qu
                J[j + 1, 1, v0 + k, v0 + q] -= qu
            J[j, 1, iD, r0 + k] += Qd[j, k]
            J[j, 2, iD, r0 + k] -= Qd[j, k]
            J[j, 1, iD, v0 + k] -= 0.5 * Qu[j, k]
            J[j, 2, iD, v0 + k] -= 0.5 * Qu[j, k]
            J[j, 1, iW, r0 + k] += Pd[j, k]
            J[j, 2, iW, r0 + k] -= Pd[j, k]
            J[j, 1, iW, v0 + k] -= 0.5 * Pu[j, k]
            J[j, 2, iW, v0 + k] -= 0.5 * Pu[j, k]


# ------------------------------------------------------------------ neighbour terms
@dataclass
class NeighbourLoads(_Loads):
    """A :class:`NeighbourTerm`'s blocks in a node's neighbours (arrays over the ``n`` nodes), in the kernels' order
    ``Frm, Frp, Prp, Pvp, Qrp, Qvp``.

    ``force_rm, force_rp (n, dim, dim)``: ``dF_i/dr_{i-1}`` and ``dF_i/dr_{i+1}`` (zero where there is
    no such neighbour); ``power_rp, power_vp, dissipation_rp, dissipation_vp (n, dim)``: the gradients
    of node ``i``'s power and dissipation in the position and velocity of node ``i + 1`` (the band's
    D and W rows look right only, so a term books them where they depend on nodes ``i, i+1``).
    """

    force_rm: np.ndarray
    force_rp: np.ndarray
    power_rp: np.ndarray
    power_vp: np.ndarray
    dissipation_rp: np.ndarray
    dissipation_vp: np.ndarray

    _SHAPES = "mmvvvv"


class NeighbourTerm(NodeTerm):
    """A node term whose force also depends on the positions of the node's two neighbours (the line's local axis).

    ``F_i = F(t, r_{i-1}, r_i, r_{i+1}, v_i)``; its power and dissipation on node ``i`` depend on
    nodes ``i`` and ``i + 1`` only. As a :class:`NodeTerm` it gives, through :meth:`loads` and
    :attr:`kernel`, the force, power, dissipation and their blocks in the node's *own* position and
    velocity; :meth:`neighbour_loads` (numpy) and :attr:`neighbour_kernel` ``(y, idx, weight,
    parameters, Frm, Frp, Prp, Pvp, Qrp, Qvp)`` (adds into a :class:`NeighbourLoads`) give the blocks
    in the neighbours, which fit the chain's band (``J[i, 0]`` and ``J[i, 2]``,
    :func:`apply_neighbour_jacobian`). Subclasses define :meth:`loads` and :meth:`neighbour_loads`
    (the loads themselves, not per unit weight: the weight is only the kernels' argument).
    """

    neighbour_kernel = None

    def acceleration(self, t, r, v):
        L = self.loads(t, r, v)
        w = self.weight
        return L.force / w[:, None], L.force_dr / w[:, None, None], L.force_dv / w[:, None, None]

    def force(self, t, r, v):
        return self.loads(t, r, v).force

    def neighbour_loads(self, t: float, r: np.ndarray, v: np.ndarray) -> NeighbourLoads:
        """The blocks in the neighbours (numpy reference)."""
        raise NotImplementedError


def add_neighbour_loads(terms, t: float, r: np.ndarray, v: np.ndarray) -> NeighbourLoads | None:
    """The sum of the neighbour terms' :meth:`NeighbourTerm.neighbour_loads` (numpy), None without such terms."""
    terms = [term for term in terms if isinstance(term, NeighbourTerm)]
    if not terms:
        return None
    total = NeighbourLoads.zeros(r.shape[0], r.shape[1])
    for term in terms:
        for acc, part in zip(total.arrays(), term.neighbour_loads(t, r, v).arrays()):
            acc += part
    return total


def compiled_neighbour_loads(terms, t: float, y: np.ndarray, idx: np.ndarray, n: int,
                             dim: int) -> NeighbourLoads | None:
    """The neighbour terms' blocks in the neighbours from their kernels, None without such terms.

    The sum is kept with the first such term (a buffer reused at every Jacobian call: the caller
    reads it before the next one).
    """
    total = None
    for term in terms:
        if not isinstance(term, NeighbourTerm):
            continue
        if total is None:
            total = term.__dict__.get("_neighbour_buffer")
            if total is None or total.force_rm.shape != (n, dim, dim):
                total = term._neighbour_buffer = NeighbourLoads.zeros(n, dim)
            arrays = total.arrays()
            for a in arrays:
                a.fill(0.0)
        term.neighbour_kernel(y, idx, term.weight, np.asarray(term.parameters(t), dtype=float), *arrays)
    return total


@_jit
def apply_neighbour_jacobian(J, idx, Frm, Frp, Prp, Pvp, Qrp, Qvp):
    """Add the neighbour blocks: the velocity rows' ``J[i, 0]`` and ``J[i, 2]``, the D and W rows' ``J[i, 2]``."""
    p, dim, r0, v0, iD, iW = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    n = Frm.shape[0]
    for i in range(n):
        for k in range(MAXDIM):
            if k == dim:
                break
            for q in range(MAXDIM):
                if q == dim:
                    break
                if i > 0:
                    J[i, 0, v0 + k, r0 + q] -= Frm[i, k, q]
                if i < n - 1:
                    J[i, 2, v0 + k, r0 + q] -= Frp[i, k, q]
            if i < n - 1:
                J[i, 2, iD, r0 + k] -= Qrp[i, k]
                J[i, 2, iD, v0 + k] -= Qvp[i, k]
                J[i, 2, iW, r0 + k] -= Prp[i, k]
                J[i, 2, iW, v0 + k] -= Pvp[i, k]
