"""The method-of-lines chain: residual ``F(t, y, y') = 0`` and its analytic Jacobian.

Discretisation (the paper's discrete chain, eq 1-9): ``N`` segments of rest
length ``h = l / N`` between nodes ``i = 0..N``; node masses ``m_i = lam h``
(half at the two end nodes); segment ``j`` joins nodes ``j`` and ``j+1``
with length ``L_j``, unit vector ``e_j``, stretch ``lam_j = L_j / h`` and
tension ``T_j`` from the string law. This is a
consistent second-order scheme for eq 9: settled states differ from the
closed forms by O(h^2), free and forced ends included.

Equations per node (``F_i = T_i e_i - T_{i-1} e_{i-1}``)::

    free node   r_i' - v_i - mu_i (e_{i-1} - e_i)                     = 0
                (m_i I + M_i(r)) v_i' - F_i - ext_i(t, r, v) - P_i(t)  = 0
    held node   r_i - p(t) = 0,    v_i - p'(t) = 0                     (algebraic)
    all nodes   D_i' - (dissipated power: terms, Kelvin-Voigt, transverse lag, end dashpot) = 0
                W_i' - (external power at node i)                      = 0

``ext_i`` is the sum of the physics terms (:mod:`catenaria.physics.terms`:
gravity ``-m_i g(t) e_z`` and drag ``-c m_i v_i``, fused into the core
kernel, fields, buoyancy, fluid drag), ``M_i`` an added mass (or none),
``P_i`` the load of a loaded end (a force, a spring). ``D`` and ``W``
accumulate the dissipated energy and the work of the external agents (end
forces, moving supports through their reactions, a gravity ramp
``g'(t) m z``, a varying field, a current), so that ``kinetic + elastic +
gravitational + dissipated - work`` is constant.

Pieces it is assembled from (the chain knows none of their details):

* :class:`~catenaria.discretisation.mesh.Mesh` -- nodes, rest lengths ``h``, masses;
* a :class:`~catenaria.physics.laws.StringLaw` -- the tension and its derivatives;
* two :class:`~catenaria.physics.ends.EndCondition` -- held points or end loads;
* the physics terms (node and segment terms) and an optional added mass;
* a constraint add-on (:mod:`.constraint`): the redistribution model's
  length constraint (``sigma, rho, Theta, mu`` rows), or none;
* the surfaces' node-local rows (:mod:`.surface_rows`: ``nu, eta`` per node
  and surface, the normal reactions and the capstan friction), or none.

Two implementations of :meth:`Chain.residual` and :meth:`Chain.jacobian_blocks`
(``kernels``): ``"numpy"``, the vectorised reference below, and
``"compiled"``, the numba kernels of :mod:`.kernels` for the O(N) part with
the end conditions added on top in Python (:meth:`Chain._end_rows`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..case import Case, GravitySpec
from ..errors import CaseError
from ..physics.damping import resolve_damping
from ..physics.ends import EndCondition, ends_from_case
from ..physics.fields import fields_from_case
from ..physics.fluid import AddedMass, added_mass_of, fluid_terms
from ..physics.masses import end_body_terms, point_masses
from ..physics.laws import StringLaw, law_from_case
from ..physics.models import model_of
from ..physics.seabed import seabed_from_case
from ..physics.terms import Gravity, LinearDrag, NodeLoads, NodeTerm, SegmentLoads, SegmentTerm, add_loads, \
    add_segment_loads, apply_jacobian, apply_loads, apply_segment_jacobian, apply_segment_loads, compiled_loads, \
    compiled_segment_loads, add_neighbour_loads, apply_neighbour_jacobian, compiled_neighbour_loads
from . import kernels as _kernels
from .constraint import UNCONSTRAINED, LengthConstraint, Unconstrained, length_gradient
from .layout import StateLayout
from .mesh import Mesh
from .surface_rows import SurfaceRows, surface_residual, surface_jacobian, surface_rows_from_case


@dataclass
class SegmentState:
    """Kinematics of the segments for one state (all arrays over segments)."""

    d: np.ndarray  # (N, dim) r_{j+1} - r_j
    length: np.ndarray  # (N,)
    e: np.ndarray  # (N, dim) unit vectors
    du: np.ndarray  # (N, dim) v_{j+1} - v_j
    rate: np.ndarray  # (N,) dL/dt
    perp: np.ndarray  # (N, dim) transverse part of du, (I - e e^T) du
    tension: np.ndarray  # (N,)
    slope: np.ndarray  # (N,) dT/d(stretch)
    lag: np.ndarray  # (N,) tau_t max(T_elastic, 0) / L: transverse damping coefficient
    taut: np.ndarray  # (N,) bool, T_elastic > 0
    viscous: np.ndarray  # (N,) dT/d(stretch rate): the Kelvin-Voigt coefficient
    theta_coefficient: np.ndarray  # (N,) dT/dTheta
    elastic_slope: np.ndarray  # (N,) d(stored tension)/d(stretch): the transverse lag's
    dissipation: np.ndarray  # (N,) the law's dissipated power h q (Kelvin-Voigt; the laws' module docstring)
    dissipation_length: np.ndarray  # (N,) its d/dL
    dissipation_rate: np.ndarray  # (N,) its d/d(rate)
    elastic: np.ndarray  # (N,) the stored tension, without the viscous part (the static quantity)


class Chain:
    """Residual and Jacobian of the discrete chain for one phase of a run.

    A *phase* is a stretch of time with fixed end conditions (a release
    starts a new phase with a new chain).

    Parameters
    ----------
    mesh : Mesh
        Nodes, rest lengths and masses.
    law : StringLaw
        Segment tension law.
    ends : pair of EndCondition
        The conditions in force at end a (node 0) and end b (node N) in this phase.
    gravity : GravitySpec
        ``g(t)`` along ``-z`` and its rate.
    dim : int
        2 (x, z) or 3 (x, y, z).
    drag : float
        Viscous drag rate ``c`` (force ``-c m v`` per node).
    transverse : float
        Transverse relaxation time ``tau_t``.
    constraint : LengthConstraint, optional
        The redistribution model's length constraint (none: elastic string).
    kernels : {"compiled", "numpy"}
        Residual and Jacobian from the numba kernels (:mod:`.kernels`) or
        from the numpy reference. Without numba, ``"compiled"`` falls back
        to numpy (with a one-time warning).
    terms : sequence of NodeTerm
        External loads besides gravity and drag (:mod:`catenaria.physics.terms`:
        fields, buoyancy, ...); the chain adds their forces, blocks, powers
        and energies without knowing what they are.
    mass : ndarray, optional
        Node masses (default the mesh's: ``lam h``); point masses add to them.
    inertia : AddedMass, optional
        A mass matrix on top of ``mass`` (the added mass of a line in a fluid).
    end_bodies : sequence of NodeTerm
        The loads on bodies carried by the end nodes (already among ``terms``): the end
        forces written by :meth:`diagnostics` include them.
    surfaces : SurfaceRows, optional
        The constraint surfaces (``[[surfaces]]``) and the nodes they hold.
    """

    def __init__(self, mesh: Mesh, law: StringLaw, ends: tuple[EndCondition, EndCondition],
                 gravity: GravitySpec, *, dim: int, drag: float = 0.0, transverse: float = 0.0,
                 constraint: Unconstrained = UNCONSTRAINED, kernels: str = "compiled",
                 terms: tuple[NodeTerm, ...] = (), mass: np.ndarray | None = None,
                 inertia: AddedMass | None = None, end_bodies: tuple[NodeTerm, ...] = (),
                 surfaces: SurfaceRows | None = None) -> None:
        self.mesh, self.law, self.gravity = mesh, law, gravity
        self.ends = tuple(ends)
        self.held = tuple(bool(e.held) for e in self.ends)
        self.constraint = constraint
        self.redistribution = constraint.active
        self.dim = dim
        self.N = mesh.segments
        self.surfaces = surfaces
        self.layout = StateLayout(self.N, dim, constraint.active, surfaces.K if surfaces is not None else 0)
        self.s, self.h = mesh.s, mesh.h
        self.mass = mesh.mass if mass is None else np.asarray(mass, float)
        self.inertia = inertia
        self.end_bodies = tuple(end_bodies)
        self.stiffness = law.stiffness
        self.tau_t = transverse
        self.drag = drag
        # every external load is a term; gravity and drag on the node masses run inside the core kernel
        self.terms = (Gravity(self.mass, gravity, fused=True), LinearDrag(self.mass, drag, fused=True), *terms)
        self._segment_terms = [term for term in self.terms if isinstance(term, SegmentTerm)]
        self._node_terms = [term for term in self.terms if not isinstance(term, SegmentTerm)]
        self._fused = [term for term in self._node_terms if term.fused]
        self._extra = [term for term in self._node_terms if not term.fused]
        self.end_nodes = (0, self.N)
        free = np.ones(self.N + 1)
        for node, held in zip(self.end_nodes, self.held):
            if held:
                free[node] = 0.0
        self.free_nodes = free
        self.n_residual_calls = 0
        self.n_jacobian_calls = 0
        self.kernels = _kernels.resolve(kernels)
        if self.kernels == "compiled":
            self._kidx = _kernels.layout_index(self.layout)
            self._kmass = np.ascontiguousarray(self.mass, dtype=float)
            self._kh = np.ascontiguousarray(self.h, dtype=float)
            self._ktable = tuple(law.kernel_table())
            # Python floats whatever the case gave: an int would be a new signature (a compile)
            self._kdamp = (float(sum(term.core(0.0)[2] for term in self._fused)), float(transverse))
            # the core kernel's (g, g') once when no fused term varies (a residual call saves two lookups)
            self._kcore = None if any(term.varies for term in self._fused) else self._core_scalars(0.0)
            self._kloads = NodeLoads.zeros(self.N + 1, dim)
            self._ksegments = SegmentLoads.zeros(self.N, dim)
            self._kscratch = SegmentLoads.zeros(self.N, dim)
            self._no_block = np.zeros((3, dim, dim))
            self._no_theta = np.zeros((self.N, dim))
            # held ends: their nodes, the W rows their reactions' power is booked on, and their
            # supports' (p, p', p'') stacked once if no support moves; loaded ends: flat slices
            p = self.layout.per_node
            held_nodes = [node for node, end in zip(self.end_nodes, self.ends) if end.held]
            self._held_ends = [end for end in self.ends if end.held]
            self._held_nodes = np.array(held_nodes, dtype=np.int64)
            self._held_wrows = np.array([min(node, self.N - 1) * p + self.layout.W for node in held_nodes],
                                        dtype=np.int64)
            self._held_points = None if any(end.moves for end in self._held_ends) else self._stack_points(0.0)
            self._loaded = [
                (end, slice(node * p + self.layout.r.start, node * p + self.layout.r.stop),
                 slice(node * p + self.layout.v.start, node * p + self.layout.v.stop),
                 node * p + self.layout.D, node * p + self.layout.W)
                for node, end in zip(self.end_nodes, self.ends) if not end.held]

    # the Jacobian's pattern, built on first use (IDA, the statics): a phase on the IMEX scheme needs none
    @property
    def _rows(self) -> np.ndarray:
        return self.layout.pattern()[0]

    @property
    def _cols(self) -> np.ndarray:
        return self.layout.pattern()[1]

    @property
    def _index(self) -> np.ndarray:
        return self.layout.pattern_index()

    def _stack_points(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, p', p'')`` of the held ends as three ``(n_held, dim)`` arrays."""
        points = [end.point(t) for end in self._held_ends]
        return tuple(np.array([pt[k] for pt in points], dtype=float).reshape(len(points), self.dim)
                     for k in range(3))

    @classmethod
    def from_case(cls, case: Case, mesh: Mesh | None = None, t: float = 0.0, *,
                  surfaces: bool = False) -> "Chain":
        """The chain of a case in the phase that contains ``t`` (ends released by ``t`` are free).

        ``surfaces``: the caller takes the surface rows (the DAE of a run). The
        statics and the modes add the surfaces themselves (Newton's bordered
        system, the constrained eigenproblem) to the chain of
        :func:`~catenaria.discretisation.static_solve.without_surfaces`; a
        case with ``[[surfaces]]`` is refused otherwise, so no caller silently
        drops a surface.
        """
        if case.surfaces and not surfaces:
            raise CaseError("surfaces: a chain of this case without its surface rows would drop [[surfaces]]; "
                            "pass surfaces=True (a run's DAE) or build it from without_surfaces(case) "
                            "(statics and modes add the surfaces themselves)")
        mesh = Mesh.from_case(case) if mesh is None else mesh
        constraint = LengthConstraint(case.string.length) if model_of(case).holds_length else UNCONSTRAINED
        d = resolve_damping(case)  # absolute keys as given, relative ones scaled to the case
        bodies = point_masses(case, mesh.s)
        mass = mesh.mass + bodies.mass
        length = mesh.mass / mesh.density  # each node's share of the rest length
        terms = (fields_from_case(case, mass, length) + fluid_terms(case, mesh, bodies)
                 + seabed_from_case(case, length, mesh.s))
        ends = tuple(e.active(t) for e in ends_from_case(case))
        free = np.ones(mesh.segments + 1, bool)
        free[[0, -1]] = [not ends[0].held, not ends[1].held]
        return cls(mesh, law_from_case(case), ends,
                   case.gravity, dim=case.dimension, drag=d.drag, transverse=d.transverse,
                   constraint=constraint, kernels=case.run.kernels, terms=tuple(terms),
                   mass=mass if bodies.any else None, inertia=added_mass_of(case, mesh),
                   end_bodies=tuple(end_body_terms(case, bodies)), surfaces=surface_rows_from_case(case, free))

    @property
    def length(self) -> float:
        """The length the constraint holds (the rest length ``l`` for the elastic string)."""
        return self.constraint.length if self.redistribution else self.mesh.length

    @length.setter
    def length(self, value: float) -> None:
        if not self.redistribution:  # UNCONSTRAINED is shared by every elastic chain
            raise AttributeError("an elastic chain holds no length: its rest length is the mesh's")
        self.constraint.length = value

    # ------------------------------------------------------------ kinematics
    def segments(self, r: np.ndarray, v: np.ndarray, theta: np.ndarray | float = 0.0) -> SegmentState:
        """Segment lengths, directions, rates and tensions."""
        d = r[1:] - r[:-1]
        L = np.sqrt(np.einsum("ij,ij->i", d, d))
        e = d / L[:, None]
        du = v[1:] - v[:-1]
        rate = np.einsum("ij,ij->i", e, du)
        law = self.law.evaluate(L / self.h, rate / self.h, theta)
        lag = self.tau_t * np.where(law.taut, law.elastic, 0.0) / L
        return SegmentState(d, L, e, du, rate, du - rate[:, None] * e, law.tension, law.slope, lag,
                            law.taut, law.rate_coefficient, law.theta_coefficient, law.elastic_slope,
                            self.h * law.dissipation, law.dissipation_stretch, law.dissipation_rate, law.elastic)

    def internal_forces(self, seg: SegmentState) -> np.ndarray:
        """Net segment force on every node, ``f_i - f_{i-1}``.

        ``f_j = T_j e_j + tau_t T_j^+ de_j/dt``: the tension acts along a
        direction that lags the segment's rotation by ``tau_t`` (transverse
        relaxation; ``de/dt = (I - e e^T) du / L``).
        """
        f = seg.tension[:, None] * seg.e + seg.lag[:, None] * seg.perp
        F = np.zeros((self.N + 1, self.dim))
        F[:-1] += f
        F[1:] -= f
        return F

    def end_loads(self, t: float, r: np.ndarray, v: np.ndarray) -> list:
        """``(node, EndLoad)`` of the ends that are not held."""
        return [(node, end.load(t, r[node], v[node]))
                for node, end in zip(self.end_nodes, self.ends) if not end.held]

    def node_loads(self, t: float, r: np.ndarray, v: np.ndarray) -> NodeLoads:
        """The node terms' loads on every node (gravity, drag, fields, ...; numpy)."""
        return add_loads(self._node_terms, t, r, v)

    def segment_loads(self, t: float, r: np.ndarray, v: np.ndarray) -> SegmentLoads | None:
        """The segment terms' loads (line drag; numpy), None without segment terms."""
        return add_segment_loads(self._segment_terms, t, r, v) if self._segment_terms else None

    def _core_scalars(self, t: float) -> tuple[float, float]:
        """``g(t), g'(t)`` of the fused terms, for the core kernel."""
        g = grate = 0.0
        for term in self._fused:
            cg, cr, _ = term.core(t)
            g += cg
            grate += cr
        return g, grate

    def external_forces(self, t: float, r: np.ndarray, v: np.ndarray, loads: list | None = None,
                        nodes: NodeLoads | None = None, segments: SegmentLoads | None = None) -> np.ndarray:
        """The terms' forces (gravity, drag, fields, fluid) and the end loads on every node (no reactions)."""
        if nodes is None:
            ext = np.zeros_like(r)
            for term in self._node_terms:
                ext += term.force(t, r, v)
        else:
            ext = nodes.force.copy()
        segments = self.segment_loads(t, r, v) if segments is None else segments
        if segments is not None:
            ext += segments.node_forces()
        for node, load in self.end_loads(t, r, v) if loads is None else loads:
            ext[node] += load.force
        return ext

    def unpack(self, y: np.ndarray):
        """Positions, velocities and the multipliers ``Theta`` (per segment) and ``mu``."""
        B = self.layout.blocks(y)
        lay = self.layout
        return (B[:, lay.r], B[:, lay.v], *self.constraint.multipliers(B, lay))

    # -------------------------------------------------------------- residual
    def residual(self, t: float, y: np.ndarray, yp: np.ndarray, res: np.ndarray) -> None:
        """Fill ``res`` with ``F(t, y, y')`` (IDA's ``resfn``)."""
        self.n_residual_calls += 1
        if self.kernels == "compiled":
            net = _kernels.residual(y, yp, res, self._kidx, self._kmass, self._kh, *self._kdamp,
                                    *(self._kcore or self._core_scalars(t)), float(self.constraint.length),
                                    *self._ktable)
            if self._extra:
                acc = compiled_loads(self._extra, t, y, self._kidx, self._kloads, False)
                apply_loads(res, net, self._kidx, acc.force, acc.power, acc.dissipation)
            if self._segment_terms:
                sl = compiled_segment_loads(self._segment_terms, t, y, self._kidx, self._ksegments, self._kscratch,
                                            False)
                apply_segment_loads(res, net, self._kidx, sl.force, sl.power, sl.dissipation)
            if self.inertia is not None:
                self._inertia_rows(y, yp, res, net)
            if self.surfaces is not None:
                sa = self.surfaces.kernel_arrays(self.layout)
                surface_residual(y, res, self._kidx, sa[0], sa[1], sa[2], sa[3], sa[4], sa[5], sa[6])
            self._end_rows(t, y, res, net)
            return
        lay = self.layout
        B, Bp = lay.blocks(y), lay.blocks(yp)
        R = lay.blocks(res)
        r, v, theta, mu = self.unpack(y)
        seg = self.segments(r, v, theta)
        F = self.internal_forces(seg)
        loads = self.end_loads(t, r, v)
        nodes = self.node_loads(t, r, v)
        segments = self.segment_loads(t, r, v)
        ext = self.external_forces(t, r, v, loads, nodes, segments)
        m = self.mass[:, None]
        R[:, lay.r] = Bp[:, lay.r] - v
        self.constraint.position_rows(R, lay, seg, mu)
        R[:, lay.v] = m * Bp[:, lay.v] - F - ext
        if self.inertia is not None:  # the added mass: M(r) v' on the velocity rows, its work on W
            G, P_a, _ = self.inertia.inertia(r, v, Bp[:, lay.v])
            R[:, lay.v] += G
            ext = ext - G  # the held ends' reactions carry it
        # dissipation: the terms' (drag) on every node, Kelvin-Voigt and transverse lag of segment i at node i
        diss = nodes.dissipation.copy()
        diss[:-1] += seg.dissipation + seg.lag * np.einsum("ij,ij->i", seg.perp, seg.perp)
        power = nodes.power.copy()  # the terms' external work (a gravity ramp, a varying field, a current)
        if segments is not None:  # booked on the segment's left node
            diss[:-1] += segments.dissipation
            power[:-1] += segments.power
        if self.inertia is not None:
            power[:-1] += P_a
        for node, load in loads:
            power[node] += load.power
            diss[node] += load.dissipation
        for node, end in zip(self.end_nodes, self.ends):
            if end.held:
                p, pv, pa = end.point(t)
                R[node, lay.r] = r[node] - p
                R[node, lay.v] = v[node] - pv
                reaction = self.mass[node] * pa - F[node] - ext[node]
                # booked on the node left of the end segment, so W rows only look right (band)
                power[min(node, self.N - 1)] += reaction @ v[node]
        R[:, lay.D] = Bp[:, lay.D] - diss
        R[:, lay.W] = Bp[:, lay.W] - power
        self.constraint.residual(self, B, seg, R)
        if self.surfaces is not None:
            self.surfaces.residual(lay, B, R)

    def _inertia_rows(self, y: np.ndarray, yp: np.ndarray, res: np.ndarray, net: np.ndarray) -> None:
        """The added mass on top of the compiled residual: ``M(r) v'`` on the v rows, ``P_a`` on W."""
        lay = self.layout
        R = lay.blocks(res)
        G, P_a = self.inertia.compiled(y, yp, self._kidx, False)[:2]
        R[:, lay.v] += G
        net -= G
        R[:-1, lay.W] -= P_a

    def _inertia_jacobian(self, J: np.ndarray, y: np.ndarray, yp: np.ndarray | None, cj: float):
        """The added mass's blocks (``cj M``, ``d(M v')/dr``, ``dP_a``); returns them for the held nodes."""
        lay = self.layout
        rs, vs, W = lay.r, lay.v, lay.W
        if self.kernels == "compiled":
            _, _, M, XL, XR, P_d, P_vL, P_vR = self.inertia.compiled(
                y, np.zeros_like(y) if yp is None else yp, self._kidx, True)
        else:
            B = lay.blocks(y)
            r, v = B[:, rs], B[:, vs]
            acc = np.zeros_like(v) if yp is None else lay.blocks(yp)[:, vs]
            M, XL, XR, P_d, P_vL, P_vR = self.inertia.blocks(r, v, acc)
        J[:, 1, vs, vs] += cj * M
        J[:-1, 1, vs, rs] -= XL
        J[:-1, 2, vs, rs] += XL
        J[1:, 0, vs, rs] -= XR
        J[1:, 1, vs, rs] += XR
        J[:-1, 1, W, rs] += P_d
        J[:-1, 2, W, rs] -= P_d
        J[:-1, 1, W, vs] -= P_vL
        J[:-1, 2, W, vs] -= P_vR
        return cj * M, XL, XR

    def _end_rows(self, t: float, y: np.ndarray, res: np.ndarray, net: np.ndarray) -> None:
        """The end conditions on top of the compiled residual (``net`` = ``F + ext`` without end loads).

        A loaded end adds its force, power and dissipation to its node's
        rows; a held end replaces its ``r, v`` rows by the support's motion
        and books the reaction's power, as in the numpy :meth:`residual`.
        """
        if self._held_nodes.size:
            P, PV, PA = self._held_points if self._held_points is not None else self._stack_points(t)
            _kernels.held_rows(y, res, net, self._kidx, self._kmass, self._held_nodes, P, PV, PA, self._held_wrows)
        for end, rs, vs, iD, iW in self._loaded:
            load = end.load(t, y[rs], y[vs])
            res[vs] -= load.force
            res[iD] -= load.dissipation
            res[iW] -= load.power

    # -------------------------------------------------------------- Jacobian
    def jacobian_blocks(self, t: float, y: np.ndarray, cj: float, yp: np.ndarray | None = None) -> np.ndarray:
        """``dF/dy + cj dF/dy'`` as blocks ``J[i, k]`` = d res_i / d y_{i+k-1}.

        Shape ``(N+1, 3, p, p)`` with ``p`` unknowns per node. ``yp`` matters only with an
        added mass (``d(M(r) v')/dr``); None counts as ``y' = 0`` (statics, modes).
        """
        if self.kernels == "compiled":
            J, K, C, net, g_theta = _kernels.jacobian(
                y, self._kidx, self._kmass, self._kh, *self._kdamp, *(self._kcore or self._core_scalars(t)), float(cj),
                *self._ktable)
            acc = sl = nb = None
            if self._extra:
                acc = compiled_loads(self._extra, t, y, self._kidx, self._kloads, True)
                apply_jacobian(J, self._kidx, *acc.arrays()[3:])
                net += acc.force
                nb = compiled_neighbour_loads(self._extra, t, y, self._kidx, self.N + 1, self.dim)
                if nb is not None:  # terms that see a node's neighbours (the seabed's friction)
                    apply_neighbour_jacobian(J, self._kidx, *nb.arrays())
            if self._segment_terms:
                sl = compiled_segment_loads(self._segment_terms, t, y, self._kidx, self._ksegments, self._kscratch,
                                            True)
                apply_segment_jacobian(J, self._kidx, sl.force_d, sl.force_u, sl.power_d, sl.power_u,
                                       sl.dissipation_d, sl.dissipation_u)
                net += sl.node_forces()
            inertia = None
            if self.inertia is not None:
                inertia = self._inertia_jacobian(J, y, yp, cj)
                if any(self.held) and yp is not None:
                    net -= self.inertia.compiled(y, yp, self._kidx, False)[0]
            r, v, _, _ = self.unpack(y)
            if self.surfaces is not None:
                sa = self.surfaces.kernel_arrays(self.layout)
                surface_jacobian(J, y, self._kidx, sa[0], sa[1], sa[2], sa[4], sa[5], sa[6])
            self._end_jacobian(J, t, r, v, K, C, net, g_theta if self.redistribution else None, acc, sl, inertia, nb)
            return J
        lay, dim, N = self.layout, self.dim, self.N
        p = lay.per_node
        J = np.zeros((N + 1, 3, p, p))
        r, v, theta, mu = self.unpack(y)
        seg = self.segments(r, v, theta)
        h = self.h
        e, L = seg.e, seg.length
        eye = np.eye(dim)
        ee = e[:, :, None] * e[:, None, :]
        Pm = eye - ee
        Pdu = seg.perp
        visc = seg.viscous
        # df_j/dd_j and df_j/d(du_j) with f_j = T_j e_j
        K = (
            (seg.slope / h)[:, None, None] * ee
            + (visc / (h * L))[:, None, None] * e[:, :, None] * Pdu[:, None, :]
            + (seg.tension / L)[:, None, None] * Pm
        )
        C = (visc / h)[:, None, None] * ee
        # transverse relaxation f_t = a (I - e e^T) du, a = tau_t T^+ / L
        a = seg.lag
        da_dL = (self.tau_t * np.where(seg.taut, seg.elastic_slope / h, 0.0) - a) / L  # d a / d L
        K += (Pdu[:, :, None] * (da_dL[:, None] * e)[:, None, :]
              - (a / L)[:, None, None] * (seg.rate[:, None, None] * Pm + e[:, :, None] * Pdu[:, None, :]))
        C = C + a[:, None, None] * Pm
        m = self.mass
        rs, vs = lay.r, lay.v
        # velocity rows: m v' - F - ext
        J[:-1, 2, vs, rs] -= K
        J[:-1, 1, vs, rs] += K
        J[1:, 1, vs, rs] += K
        J[1:, 0, vs, rs] -= K
        J[:-1, 2, vs, vs] -= C
        J[:-1, 1, vs, vs] += C
        J[1:, 1, vs, vs] += C
        J[1:, 0, vs, vs] -= C
        nodes = self.node_loads(t, r, v)
        J[:, 1, vs, vs] += (cj * m)[:, None, None] * eye - nodes.force_dv
        J[:, 1, vs, rs] -= nodes.force_dr
        # position rows: r' - v - mu G
        J[:, 1, rs, rs] += cj * eye
        J[:, 1, rs, vs] -= eye
        # dissipation rows
        J[:, 1, lay.D, lay.D] = cj
        J[:, 1, lay.D, vs] -= nodes.dissipation_dv
        J[:, 1, lay.D, rs] -= nodes.dissipation_dr
        kv = seg.dissipation_rate  # d(h q)/d rate of the law's dissipated power (c_KV rate^2 / h: 2 c_KV rate / h)
        J[:-1, 1, lay.D, vs] += kv[:, None] * e
        J[:-1, 2, lay.D, vs] -= kv[:, None] * e
        J[:-1, 2, lay.D, rs] -= (kv / L)[:, None] * Pdu
        J[:-1, 1, lay.D, rs] += (kv / L)[:, None] * Pdu
        # d(a |P du|^2): du part 2 a P du; d part |P du|^2 da/dd - 2 a rate P du / L
        pp = np.einsum("ij,ij->i", Pdu, Pdu)
        J[:-1, 2, lay.D, vs] -= 2 * a[:, None] * Pdu
        J[:-1, 1, lay.D, vs] += 2 * a[:, None] * Pdu
        dd = (pp * da_dL + seg.dissipation_length)[:, None] * e - (2 * a * seg.rate / L)[:, None] * Pdu
        J[:-1, 2, lay.D, rs] -= dd
        J[:-1, 1, lay.D, rs] += dd
        # work rows: W' - (the terms' power) - (end power)
        J[:, 1, lay.W, lay.W] = cj
        J[:, 1, lay.W, rs] -= nodes.power_dr
        J[:, 1, lay.W, vs] -= nodes.power_dv
        nb = add_neighbour_loads(self._node_terms, t, r, v)
        if nb is not None:
            apply_neighbour_jacobian(J, _kernels.layout_index(lay), *nb.arrays())
        segments = self.segment_loads(t, r, v)
        if segments is not None:
            apply_segment_jacobian(J, _kernels.layout_index(lay), segments.force_d, segments.force_u,
                                   segments.power_d, segments.power_u, segments.dissipation_d, segments.dissipation_u)
        g_theta = self.theta_gradient(seg) if self.redistribution else None
        self.constraint.jacobian(self, J, seg, g_theta, Pm, Pdu, mu)
        if self.surfaces is not None:
            self.surfaces.jacobian(lay, lay.blocks(y), J)
        # the reactions of held ends need the net forces once (a held end has no load)
        net = self.internal_forces(seg) + self.external_forces(t, r, v, [], nodes, segments) \
            if any(self.held) else None
        inertia = None
        if self.inertia is not None:
            inertia = self._inertia_jacobian(J, y, yp, cj)
            if net is not None:
                acc = np.zeros_like(v) if yp is None else lay.blocks(yp)[:, lay.v]
                net = net - self.inertia.inertia(r, v, acc)[0]
        self._end_jacobian(J, t, r, v, K, C, net, g_theta, nodes, segments, inertia, nb)
        return J

    def _held_blocks(self, node: int, nodes: NodeLoads | None, segments: SegmentLoads | None, inertia=None,
                     neighbours=None):
        """``dF/dr``, ``dF/dv`` of a node's term forces in its neighbours ``k = 0, 1, 2`` (``(3, dim, dim)`` each).

        ``inertia`` (``cj M``, ``XL``, ``XR`` of :meth:`_inertia_jacobian`): the added mass enters the
        reaction as ``-M v'`` of the force.
        """
        Br, Bv = np.zeros((3, self.dim, self.dim)), np.zeros((3, self.dim, self.dim))
        if inertia is not None:
            cjM, XL, XR = inertia
            Bv[1] -= cjM[node]
            if node < self.N:
                Br[1] += XL[node]
                Br[2] -= XL[node]
            if node > 0:
                Br[0] += XR[node - 1]
                Br[1] -= XR[node - 1]
        if nodes is not None:
            Br[1] += nodes.force_dr[node]
            Bv[1] += nodes.force_dv[node]
        if neighbours is not None:  # a NeighbourTerm's force also moves with the neighbours' positions
            Br[0] += neighbours.force_rm[node]
            Br[2] += neighbours.force_rp[node]
        if segments is not None:
            sr, sv = segments.node_blocks(node)
            Br += sr
            Bv += sv
        return Br, Bv

    def _end_jacobian(self, J, t, r, v, K, C, net, g_theta, nodes: NodeLoads | None = None,
                      segments: SegmentLoads | None = None, inertia=None, neighbours=None) -> None:
        """Blocks of the end conditions: the loads' derivatives, the held nodes' rows.

        ``nodes``, ``segments`` the terms' loads with their blocks (the compiled path passes only
        those outside the core kernel: the fused ones are added by the compiled held-node rows).
        """
        lay, eye = self.layout, np.eye(self.dim)
        rs, vs = lay.r, lay.v
        for node, load in self.end_loads(t, r, v):
            J[node, 1, vs, rs] -= load.force_dr * eye
            J[node, 1, vs, vs] -= load.force_dv * eye
            J[node, 1, lay.W, vs] -= load.power_dv
            J[node, 1, lay.W, rs] -= load.power_dr
            J[node, 1, lay.D, vs] -= load.dissipation_dv
        for node, end in zip(self.end_nodes, self.ends):
            if not end.held:
                continue
            if self.kernels == "compiled":
                ext_r, ext_v = (self._no_block, self._no_block) if nodes is None and segments is None \
                    and inertia is None else self._held_blocks(node, nodes, segments, inertia, neighbours)
                _kernels.held_node_jacobian(J, node, np.ascontiguousarray(v[node]),
                                            np.asarray(end.point(t)[2], float), self._kidx, self._kmass,
                                            self._kdamp[0], K, C, net,
                                            g_theta if g_theta is not None else self._no_theta, ext_r, ext_v)
            else:
                self._held_node_jacobian(J, t, node, end, v, K, C, net[node], g_theta,
                                         self._held_blocks(node, nodes, segments, inertia, neighbours))

    def theta_gradient(self, seg: SegmentState) -> np.ndarray:
        """``-df_j / dTheta_j`` for every segment (redistribution model).

        ``f_j = T_j e_j + tau_t T_el^+ de_j/dt`` and ``dT/dTheta`` comes from the law.
        """
        k = -seg.theta_coefficient
        return k[:, None] * (seg.e + (self.tau_t * seg.taut / seg.length)[:, None] * seg.perp)

    def _held_node_jacobian(self, J, t, node, end, v, K, C, net_force, g_theta, blocks) -> None:
        """Rows of a prescribed node: algebraic position/velocity, reaction power."""
        lay, dim, N = self.layout, self.dim, self.N
        rs, vs = lay.r, lay.v
        J[node, :, rs, :] = 0.0
        J[node, :, vs, :] = 0.0
        J[node, 1, rs, rs] = np.eye(dim)
        J[node, 1, vs, vs] = np.eye(dim)
        # W' - R.v with R = m p'' - F - ext: d(R.v) = R dv + v^T dR
        vn = v[node]
        m = self.mass[node]
        _, _, pa = end.point(t)
        reaction = m * pa - net_force
        # dR/dy blocks equal the velocity-row blocks without the cj m term
        # the reaction power is booked on W of node min(node, N-1): its blocks relative to
        # that row are shifted by `shift` (node N's neighbour k is row N-1's neighbour k+1)
        row = min(node, N - 1)
        shift = node - row
        jr = np.zeros((3, lay.per_node))
        jr[1, vs] -= reaction
        dR_dr = np.zeros((3, dim, dim))
        dR_dv = np.zeros((3, dim, dim))
        if node < N:  # segment `node` to the right
            dR_dr[2] -= K[node]
            dR_dr[1] += K[node]
            dR_dv[2] -= C[node]
            dR_dv[1] += C[node]
        if node > 0:  # segment node-1 to the left
            dR_dr[1] += K[node - 1]
            dR_dr[0] -= K[node - 1]
            dR_dv[1] += C[node - 1]
            dR_dv[0] -= C[node - 1]
        dR_dr -= blocks[0]  # the terms' forces on the node (fields, drag, fluid) in its neighbours
        dR_dv -= blocks[1]
        for k in range(3):
            jr[k, rs] -= vn @ dR_dr[k]
            jr[k, vs] -= vn @ dR_dv[k]
        if self.redistribution:
            if node < N:
                jr[1, lay.theta] -= g_theta[node] @ vn
            if node > 0:
                jr[0, lay.theta] += g_theta[node - 1] @ vn
        # node N has no right neighbour: its block k = 2 is structurally zero
        for k in range(3 - shift):
            J[row, k + shift, lay.W, :] += jr[k]

    def jacobian_values(self, t: float, y: np.ndarray, cj: float, yp: np.ndarray | None = None) -> np.ndarray:
        """Jacobian entries in :meth:`StateLayout.pattern` order, inside the matrix."""
        self.n_jacobian_calls += 1
        return self.jacobian_blocks(t, y, cj, yp).ravel()[self._index]

    def scatter_plan(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gather/scatter indices for :meth:`jacobian_into`: entry ``k`` of :meth:`jacobian_values` goes to ``out[positions[k]]``.

        Sorted by destination, so the writes sweep a solver's (large) matrix
        in memory order instead of jumping through it.
        """
        positions = np.asarray(positions, dtype=np.int64)
        order = np.argsort(positions, kind="stable")
        return np.ascontiguousarray(self._index[order], dtype=np.int64), np.ascontiguousarray(positions[order])

    def jacobian_into(self, t: float, y: np.ndarray, cj: float, out: np.ndarray,
                      plan: tuple[np.ndarray, np.ndarray], yp: np.ndarray | None = None) -> None:
        """Write the Jacobian entries into a solver's flat matrix storage along a :meth:`scatter_plan`.

        ``out`` is a band solver's dense template raveled, or a sparse
        matrix's data; the compiled path gathers and scatters in one pass.
        """
        self.n_jacobian_calls += 1
        blocks = self.jacobian_blocks(t, y, cj, yp).ravel()
        src, dst = plan
        if self.kernels == "compiled":
            _kernels.scatter(blocks, src, out, dst)
        else:
            out[dst] = blocks[src]

    def min_stretch(self, y: np.ndarray) -> float:
        """The smallest segment stretch ``|r_s|`` of a state."""
        if self.kernels == "compiled":
            return float(_kernels.min_stretch(y, self._kidx, self._kh))
        r = self.layout.blocks(y)[:, self.layout.r]
        return float(np.min(np.linalg.norm(np.diff(r, axis=0), axis=1) / self.h))

    def jacobian_dense(self, t: float, y: np.ndarray, cj: float, yp: np.ndarray | None = None) -> np.ndarray:
        """The full Jacobian as a dense matrix (tests, small problems)."""
        n = self.layout.size
        Jd = np.zeros((n, n))
        Jd[self._rows, self._cols] = self.jacobian_blocks(t, y, cj, yp).ravel()[self._index]
        return Jd

    # ------------------------------------------------------ consistent start
    def accelerations(self, t: float, r: np.ndarray, v: np.ndarray, theta: float) -> np.ndarray:
        """Node accelerations for given positions, velocities and ``Theta``."""
        seg = self.segments(r, v, theta)
        force = self.internal_forces(seg) + self.external_forces(t, r, v)
        if self.surfaces is not None:  # the reactions (and friction) that keep the held nodes on their surfaces
            force = force + self.surfaces.multipliers(self, t, r, v, force)[1]
        if self.inertia is None:
            a = force / self.mass[:, None]
        else:
            a = np.linalg.solve(self.mass_matrices(r), force[:, :, None])[:, :, 0]
        for node, end in zip(self.end_nodes, self.ends):
            if end.held:
                a[node] = end.point(t)[2]
        return a

    def mass_matrices(self, r: np.ndarray) -> np.ndarray:
        """Every node's mass matrix ``m_i I (+ M_i(r)`` of an added mass), ``(N+1, dim, dim)``."""
        M = self.mass[:, None, None] * np.eye(self.dim)[None]
        return M if self.inertia is None else M + self.inertia.matrices(r)

    def consistent_theta(self, t: float, r: np.ndarray, v: np.ndarray) -> float:
        """``Theta`` from the acceleration-level constraint (0 without a constraint)."""
        return self.constraint.consistent_theta(self, t, r, v)

    def surface_multipliers(self, t: float, r: np.ndarray, v: np.ndarray, theta=None) -> np.ndarray:
        """``nu`` (nodes, K) from the acceleration-level surface constraints (``Theta`` consistent if None)."""
        if theta is None:
            theta = self.consistent_theta(t, r, v)
        seg = self.segments(r, v, theta)
        force = self.internal_forces(seg) + self.external_forces(t, r, v)
        return self.surfaces.multipliers(self, t, r, v, force)[0]

    def _surface_start(self, t: float, r: np.ndarray, v: np.ndarray, join: bool, keep_off=None):
        """Positions on the surfaces, velocities tangent to them, the active set; returns ``r, v`` and the kinetic energy the projection took (inelastic contact)."""
        rows = self.surfaces
        if join:
            rows.select(self, t, r, v, None, join=True, keep_off=keep_off)
        r = rows.project_positions(self, r)
        before = self._kinetic(r, v)
        v = rows.project_velocity(self, r, v)
        rows.select(self, t, r, v, None, join=False)
        return r, v, max(before - self._kinetic(r, v), 0.0)

    def _kinetic(self, r: np.ndarray, v: np.ndarray) -> float:
        kin = float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", v, v)))
        if self.inertia is not None:
            kin += float(0.5 * np.einsum("ij,ikq,iq->", v, self.inertia.matrices(r), v))
        return kin

    def consistent_state(self, t: float, r: np.ndarray, v: np.ndarray, D: float = 0.0, W: float = 0.0,
                         join: bool = True, keep_off: np.ndarray | None = None):
        """Consistent ``(y, y')`` from positions and velocities.

        Held nodes are put on their supports; with a constraint the
        velocities are projected onto the velocity constraint and the
        multipliers come from the acceleration-level constraint; ``y'``
        solves the residual exactly for the differential unknowns.

        With surfaces the positions are projected onto them (jointly with the
        length), the velocities made tangent (mass-weighted least change; the
        kinetic energy this takes is added to ``D``: an inelastic contact) and
        ``nu`` comes from the acceleration-level constraints, jointly with
        ``Theta``. ``join``: nodes on or inside a unilateral surface join it
        (but those of ``keep_off``, ``(nodes, K)``); False keeps the active set.
        """
        r = np.array(r, float)
        v = np.array(v, float)
        for node, end in zip(self.end_nodes, self.ends):
            if end.held:
                p, pv, _ = end.point(t)
                r[node], v[node] = p, pv
        if self.surfaces is not None:
            r, v, lost = self._surface_start(t, r, v, join, keep_off)
            D += lost
        v = self.constraint.project_velocity(self, t, r, v)
        theta = self.constraint.consistent_theta(self, t, r, v)
        Dn = np.zeros(self.N + 1)
        Wn = np.zeros(self.N + 1)
        Dn[0], Wn[0] = D, W
        lay = self.layout
        extras = self.constraint.extras(self.segments(r, v, theta))
        y = lay.pack(r, v, Dn, Wn, theta=theta, mu=0.0, **extras)
        if self.surfaces is not None:
            nu = self.surface_multipliers(t, r, v, theta)
            B = lay.blocks(y)
            for k in range(self.surfaces.K):
                B[:, lay.nu(k)] = np.where(self.surfaces.active[:, k], nu[:, k], 0.0)
        yp = np.zeros_like(y)
        Bp = lay.blocks(yp)
        Bp[:, lay.r] = v
        Bp[:, lay.v] = self.accelerations(t, r, v, theta)
        res = np.zeros_like(y)
        self.residual(t, y, yp, res)
        R = lay.blocks(res)
        # D' and W' from their own (explicit) rows
        Bp[:, lay.D] = -R[:, lay.D]
        Bp[:, lay.W] = -R[:, lay.W]
        return y, yp

    def length_defect(self, y: np.ndarray) -> float:
        """``sum L_j - l`` of a state."""
        r = self.layout.blocks(y)[:, self.layout.r]
        return float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))) - self.length

    def project(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Consistent ``(y, y')`` on the length constraint, closest to ``y`` in the mass metric.

        Newton on ``sum L = l`` along ``M^-1 grad(sum L)`` (quadratic convergence,
        two or three iterations), then the velocity projection and the
        multipliers of :meth:`consistent_state`. Accumulated energies are kept.
        """
        lay = self.layout
        B = lay.blocks(y)
        if self.surfaces is not None:  # the surfaces and the length together (consistent_state projects)
            r = B[:, lay.r]
        else:
            r = self.constraint.project_positions(self, B[:, lay.r])
        return self.consistent_state(t, r, B[:, lay.v], float(np.sum(B[:, lay.D])), float(np.sum(B[:, lay.W])),
                                     join=False)

    def surface_defect(self, y: np.ndarray) -> float:
        """Largest ``|g|`` of a state over the nodes the surfaces hold (0 without surfaces)."""
        if self.surfaces is None:
            return 0.0
        return self.surfaces.defect(self.layout.blocks(y)[:, self.layout.r])

    # ----------------------------------------------------------- diagnostics
    def diagnostics(self, t: float, y: np.ndarray) -> dict:
        """Physical output quantities of a state (what the run writes)."""
        lay = self.layout
        B = lay.blocks(y)
        r, v, theta, _ = self.unpack(y)
        held = any(self.held)
        # a run calls this at every output: the compiled path is two kernel calls, not ~70 numpy calls
        # (0.16 ms an output at N = 100 before, most of a short release's time outside the stepping)
        if self.kernels == "compiled":
            e, perp, sc = _kernels.segment_kinematics(y, self._kidx, self._kh, self._kdamp[1], *self._ktable)
            g = (self._kcore or self._core_scalars(t))[0]
            strain_tab, tension_tab, slopes, _, _, mode = self._ktable
            seg_stretch, nodes, sums = _kernels.outputs(y, self._kidx, self._kmass, self._kh, g, sc, strain_tab,
                                                         tension_tab, slopes, mode)
            seg_tension = sc[13]  # without the viscous part (the static quantity)
            stretch, tension = nodes
            # the fused terms' potential is gravity's on the node masses (in the kernel); the others' here
            kinetic, potential, elastic, dissipated, work, length = sums
            potential += sum(term.energy(t, r) for term in self._extra)
            length_error = length - self.length
            if held:  # the net forces F + ext on the nodes as the residual's held rows take them
                net = _kernels.net_force(y, self._kidx, self._kmass, self._kdamp[0], g,
                                         _kernels.internal_forces(e, perp, sc))
                if self._extra:
                    net += compiled_loads(self._extra, t, y, self._kidx, self._kloads, False).force
                if self._segment_terms:
                    net += compiled_segment_loads(self._segment_terms, t, y, self._kidx, self._ksegments,
                                                  self._kscratch, False).node_forces()
        else:
            seg = self.segments(r, v, theta)
            seg_stretch, seg_tension = seg.length / self.h, seg.elastic
            stretch, tension = to_nodes(seg_stretch, self.h), to_nodes(seg_tension, self.h)
            kinetic = float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", v, v)))
            potential = sum(term.energy(t, r) for term in self._node_terms)
            elastic = float(np.sum(self.h * self.law.energy_density(seg_stretch)))
            dissipated, work = float(np.sum(B[:, lay.D])), float(np.sum(B[:, lay.W]))
            length_error = self.length_defect(y)
            if held:
                net = self.internal_forces(seg) + self.external_forces(t, r, v, [])
        loads = self.end_loads(t, r, v)
        by_node = dict(loads)
        forces = []
        # held nodes are written where their supports are (IDA solves r = p(t) only to round-off)
        position, velocity = r.copy(), v.copy()
        for node, end in zip(self.end_nodes, self.ends):
            if end.held:
                p, pv, pa = end.point(t)
                position[node], velocity[node] = p, pv
                forces.append(self.mass[node] * pa - net[node])
            else:  # the end's load and the pull of a body it carries
                forces.append(by_node[node].force + sum((term.force(t, r, v)[node] for term in self.end_bodies),
                                                        np.zeros(self.dim)))
        if self.inertia is not None:
            kinetic += float(0.5 * np.einsum("ij,ikq,iq->", v, self.inertia.matrices(r), v))
        return {
            "position": position,
            "velocity": velocity,
            "stretch": stretch,
            "tension": tension,
            "segment_stretch": seg_stretch,
            "segment_tension": seg_tension,
            "theta": float(np.ravel(theta)[0]),  # Theta is uniform: its copies are equal
            "length_error": length_error,
            "gravity": self.gravity.value(t),
            "kinetic": kinetic,
            "elastic": elastic + sum(load.energy for _, load in loads),
            "gravitational": float(potential),
            "dissipated": dissipated,
            "work": work,
            "force_a": forces[0],
            "force_b": forces[1],
            **(self.surfaces.outputs(lay, B) if self.surfaces is not None
               else {"normal_reaction": np.full(self.N + 1, np.nan), "surface_defect": np.nan}),
            **{key: value for term in self.terms for key, value in term.outputs(t, r).items()},
        }

    def static_residual(self, t: float, y: np.ndarray) -> float:
        """Largest net force per unit mass on a node that is free to move."""
        r, v, theta, _ = self.unpack(y)
        zero = np.zeros_like(v)
        seg = self.segments(r, zero, theta)
        force = self.internal_forces(seg) + self.external_forces(t, r, zero)
        if self.surfaces is not None:  # the reactions the state holds (friction vanishes at rest)
            lay, B = self.layout, self.layout.blocks(y)
            for k, surface in enumerate(self.surfaces.surfaces):
                nu = np.where(self.surfaces.active[:, k], B[:, lay.nu(k)], 0.0)
                force += nu[:, None] * surface.gradient(r)
        acc = force / self.mass[:, None]
        acc *= self.free_nodes[:, None]
        return float(np.max(np.linalg.norm(acc, axis=1)))


def to_nodes(segment_values: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Second-order node values of a segment quantity given at the segment midpoints.

    Interior nodes interpolate linearly between their two segment midpoints;
    the end nodes extrapolate linearly from the first two.
    """
    q = segment_values
    out = np.empty(q.size + 1)
    out[1:-1] = (q[:-1] * h[1:] + q[1:] * h[:-1]) / (h[1:] + h[:-1])
    out[0] = q[0] - (q[1] - q[0]) * h[0] / (h[0] + h[1])
    out[-1] = q[-1] + (q[-1] - q[-2]) * h[-1] / (h[-1] + h[-2])
    return out
