"""Natural modes of the discrete chain linearised about its static state.

The chain of a case (the run's mesh, residual and analytic Jacobian of
:mod:`catenaria.discretisation.chain`) is linearised about its discrete
static equilibrium (:func:`~catenaria.discretisation.static_solve.discrete_static`).
For the free (not held) nodes, with ``q`` their displacements::

    M q'' + C q' + K q + b dTheta = 0,      b^T q = 0   (redistribution only)

``M`` the node masses, ``K`` the velocity rows' position columns of the
Jacobian at zero velocity (``K_j = SE/h e e^T + T_j/L_j (I - e e^T)`` per
segment: axial springs plus the geometric stiffness of the static tension),
``C`` their velocity columns (drag, Kelvin-Voigt, transverse relaxation)
and, for the redistribution model, ``b`` the column of the uniform
multiplier: ``b = -SE grad(sum L)``, so the variation of ``Theta`` is the
Lagrange multiplier of the linearised length constraint. Both are solved
in the bordered (saddle-point) form, which keeps every matrix sparse:

* undamped: ``[[K, b], [b^T, 0]] x = omega^2 [[M, 0], [0, 0]] x``, by
  shift-invert Lanczos (:func:`scipy.sparse.linalg.eigsh` with ``sigma``
  below the lowest eigenvalue);
* damped: the quadratic problem as a first-order pencil in
  ``(q, q', dTheta)``, ``A x = lambda E x``, by shift-invert Arnoldi
  (:func:`scipy.sparse.linalg.eigs` on ``(A - sigma E)^-1 E``); the
  constraint's infinite eigenvalues map to zero and stay out of the way.
  Each damped eigenvector is matched to the undamped mode it resembles
  most (mass-weighted correlation, optimal assignment), giving that mode's
  decay rate ``-Re lambda`` and damped frequency ``Im lambda``.

Static states are planar (the horizontal tension is uniform, so the
horizontal projection is a line): in 3-D the in-plane and out-of-plane
displacements decouple exactly and each family is solved on its own,
which labels the polarisation without ambiguity even where the two
families are degenerate (a vertical hanging chain). With supports and mesh
symmetric about mid-span each mode is labelled symmetric or antisymmetric
(Irvine's convention: in-plane symmetric modes have a symmetric vertical
displacement).

On surfaces (``[[surfaces]]``) every free node in contact with surface
``k`` adds the linearised constraint ``grad g_k(r_i)^T q_i = 0`` (a column of
``B`` beside ``b``; a unilateral contact with the surface counts as
bilateral for small oscillations) and the stiffness gains the reaction's
geometric stiffness ``-nu_ik H_k`` (``H_k`` the surface's Hessian, ``nu_ik``
the static multiplier): the bordered problem is the null-space one
``Z^T (K - nu H) Z q = omega^2 Z^T M Z q``, ``Z`` a basis of the
displacements the constraints allow (the dense path forms it; the sparse
one keeps the border). Friction on a surface is not in the modes (at rest
it is statically indeterminate, see the statics).

Families too small for a Krylov solve (nearly every mode asked for) are
solved densely by LAPACK. The sparse path costs O(N) per iteration: N = 3200
with damping takes about 1.5 s, undamped under 1 s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import xarray as xr
from scipy.optimize import linear_sum_assignment
from scipy.sparse.linalg import ArpackError, LinearOperator, eigs, eigsh, splu
from threadpoolctl import threadpool_limits

from .case import Case
from .errors import CaseError, SolverFailure
from .physics.models import model_of
from .statics.solution import StaticSolution

__all__ = ["modes", "write_modes", "open_modes", "mode_shape", "LinearisedChain", "linearise", "degrees_of_freedom",
           "check_modes"]

#: families with at most this many unknowns are solved densely (LAPACK); otherwise densely only when
#: nearly all their modes are asked for. Shift-invert keeps the low eigenvalues' relative accuracy,
#: LAPACK loses ~eps ||K|| / omega_1^2 of it (1e-7 for SE = 1e6 at N = 100), so the default is 0.
DENSE_LIMIT = 0

#: relative size below which in-plane / out-of-plane couplings count as zero
_DECOUPLED = 1e-10

#: a system of at most this many unknowns is solved densely (LAPACK) when ARPACK fails on it (ARPACK
#: cannot build a Krylov space of a handful of vectors with a singular mass block, or does not converge
#: on a heavily overdamped pencil); larger ones are a SolverFailure naming the mode
DENSE_FALLBACK = 2400

#: omega^2 within this share of the largest K_ii / m_i of zero (the eigen-solve's round-off: LAPACK's
#: error is ~ eps ||M^-1 K||) is a zero-frequency mechanism: no restoring force
_NO_RESTORING = 10 * np.finfo(float).eps


def degrees_of_freedom(case: Case) -> int:
    """The most modes the chain of ``case`` has: ``dim`` per node not held, less one for the length constraint.

    Each bilateral surface takes one per node; a unilateral one (``side = "outside"``) only where the
    static state touches it (the count :func:`modes` checks), so it is not subtracted here.
    """
    from .physics.ends import ends_from_case

    free = case.mesh.segments + 1 - sum(bool(e.held) for e in ends_from_case(case))
    bilateral = sum(spec.side == "both" for spec in case.surfaces)  # a unilateral one may be off contact
    return (case.dimension - bilateral) * free - (1 if model_of(case).holds_length else 0)


@dataclass
class LinearisedChain:
    """The chain of a case linearised about its static state (free nodes only).

    Attributes
    ----------
    static : StaticSolution
        The discrete static equilibrium.
    free : ndarray of int
        Indices of the nodes not held by a support.
    mass : ndarray, shape (n,)
        Diagonal of ``M`` per free degree of freedom (node-major, then components).
    stiffness, damping : scipy.sparse matrix, shape (n, n)
        ``K`` and ``C`` in the *local* frame (see ``frame``).
    constraint : ndarray, shape (n,) or None
        ``b``, the multiplier column (redistribution model), local frame.
    frame : ndarray, shape (dim, dim)
        Columns: the in-plane horizontal direction, the vertical, and (3-D)
        the out-of-plane direction, in world components.
    nodes : int
        ``N + 1``.
    node_mass : ndarray, shape (N+1,)
        Masses of all nodes (held ones included).
    """

    static: StaticSolution
    free: np.ndarray
    mass: np.ndarray
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    constraint: np.ndarray | None
    frame: np.ndarray
    nodes: int
    node_mass: np.ndarray
    #: the skew part of ``damping`` (Coriolis forces of a rotating frame), None without one
    gyroscopic: sp.csr_matrix | None = None
    #: the added mass of a line in a fluid (in the frame's components), on top of ``mass``; None without
    added: sp.csr_matrix | None = None
    #: ``B``: one column ``grad g_k(r_i)`` (frame components) per free node in contact with a surface; None without
    surface_constraints: sp.csr_matrix | None = None

    @property
    def dim(self) -> int:
        return self.frame.shape[0]


def _chain_at_rest(case: Case, mesh, static: StaticSolution):
    """The run's :class:`Chain` for ``case`` on ``mesh`` and its state at rest in ``static``.

    The only place this module builds a chain; the modes use nothing of it
    but ``layout``, ``mass``, ``held``, ``consistent_state`` and the Jacobian.
    """
    from .discretisation.chain import Chain
    from .discretisation.static_solve import without_surfaces

    chain = Chain.from_case(without_surfaces(case), mesh)  # the surfaces' rows are added by linearise
    r = np.asarray(static.position, float)
    y, _ = chain.consistent_state(0.0, r, np.zeros_like(r))
    if chain.redistribution:  # the static multiplier, not the consistent-start estimate
        chain.layout.blocks(y)[:, chain.layout.theta] = static.theta
    return chain, y


def _plane_frame(position: np.ndarray, length: float) -> np.ndarray:
    """Columns (in-plane horizontal, vertical[, out-of-plane]) of the static state's plane."""
    dim = position.shape[1]
    if dim == 2:
        return np.eye(2)
    horizontal = position[:, :2] - position[:, :2].mean(axis=0)
    _, sv, vt = np.linalg.svd(horizontal, full_matrices=False)
    h = vt[0] if sv[0] > 1e-12 * length * np.sqrt(position.shape[0]) else np.array([1.0, 0.0])
    if h[np.argmax(np.abs(h))] < 0:  # deterministic orientation
        h = -h
    return np.array([[h[0], 0.0, -h[1]], [h[1], 0.0, h[0]], [0.0, 1.0, 0.0]])


def _default_time(case: Case) -> float:
    """Where the case's loads are final: the end of a gravity ramp or of the loads' time functions (0 without)."""
    from .physics.terms import load_time_functions

    last = [float(case.gravity.ramp_time)]
    for f in load_time_functions(case):  # fields, the current (a periodic one never ends: its start counts)
        last += f.breakpoints()
    return max(last)


def linearise(case: Case, time: float | None = None) -> LinearisedChain:
    """Linearise the chain of ``case`` about its discrete static equilibrium.

    Parameters
    ----------
    case : Case
        Any validated case; its supports, end forces and gravity are taken
        at ``time`` (:meth:`Case.at_time`).
    time : float, optional
        Default: the end of the gravity ramp (0 without one).

    Raises
    ------
    NoEquilibrium
        The discrete static solve failed.
    """
    from .discretisation.mesh import Mesh
    from .discretisation.static_solve import discrete_static

    t = _default_time(case) if time is None else float(time)
    mesh = Mesh.from_case(case)  # the run's mesh (built from the case before freezing it, as the run does)
    static = discrete_static(case, t, mesh=mesh)
    frozen = case.at_time(t)
    chain, y = _chain_at_rest(frozen, mesh, static)
    lay, dim = chain.layout, frozen.dimension
    held = tuple(bool(h) for h in chain.held)
    nodes = lay.nodes
    free = np.array([i for i in range(nodes) if not ((i == 0 and held[0]) or (i == nodes - 1 and held[1]))])
    p = lay.per_node
    r_idx = (free[:, None] * p + lay.r.start + np.arange(dim)[None, :]).ravel()
    v_idx = (free[:, None] * p + lay.v.start + np.arange(dim)[None, :]).ravel()
    rows, cols = lay.pattern()
    J = sp.csr_matrix((chain.jacobian_values(0.0, y, 0.0), (rows, cols)), shape=(lay.size, lay.size))
    Jv = J[v_idx]
    K = Jv[:, r_idx]
    C = Jv[:, v_idx]
    b = None
    if chain.redistribution:
        b = np.asarray(Jv[:, np.arange(nodes) * p + lay.theta].sum(axis=1)).ravel()
    S = None
    if frozen.surfaces:
        K, S = _surface_terms(frozen, static, free, K)
    # at rest the springs' stiffness and the viscous terms are symmetric; check, then symmetrise round-off;
    # the velocity columns' skew part is gyroscopic (Coriolis forces of a rotating frame: no power)
    asym = abs(K - K.T).max() if K.nnz else 0.0
    if asym > 1e-8 * max(abs(K).max(), 1e-300):
        current = frozen.fluid.current_function if frozen.fluid is not None else None
        if current is not None and np.any(current.value(0.0)):
            raise CaseError(
                "modes: fluid.current: the drag of a current is a circulatory load (its linearised stiffness is "
                "not symmetric); natural modes are for conservative loads: set fluid.current to zero for modes")
        raise RuntimeError(f"linearised stiffness matrix is not symmetric at rest ({asym:.3g})")
    frame = _plane_frame(static.position, case.string.length)
    T = sp.kron(sp.identity(free.size), sp.csr_matrix(frame), format="csr")
    K = (T.T @ (0.5 * (K + K.T)) @ T).tocsr()
    skew = 0.5 * (C - C.T)
    gyroscopic = None
    if skew.nnz and abs(skew).max() > 1e-8 * max(abs(C).max(), 1e-300):
        gyroscopic = (T.T @ skew @ T).tocsr()
    C = (T.T @ (0.5 * (C + C.T)) @ T).tocsr()
    if gyroscopic is not None:
        C = (C + gyroscopic).tocsr()
    added = None
    if chain.inertia is not None:  # the added mass on the normal acceleration: a block per node
        blocks = chain.inertia.matrices(np.asarray(static.position, float))[free]
        added = (T.T @ sp.block_diag(list(blocks), format="csr") @ T).tocsr()
    if b is not None:
        b = T.T @ b
    if S is not None:
        S = (T.T @ S).tocsc()
    return LinearisedChain(
        static=static, free=free, mass=np.repeat(chain.mass[free], dim), stiffness=K, damping=C,
        constraint=b, frame=frame, nodes=nodes, node_mass=chain.mass.copy(), gyroscopic=gyroscopic,
        added=added, surface_constraints=S,
    )


def _surface_terms(case: Case, static: StaticSolution, free: np.ndarray, K: sp.csr_matrix):
    """``K - sum nu_ik H_k`` and the constraint columns ``grad g_k(r_i)`` of the contacts (world components)."""
    from .physics.surfaces import surfaces_from_case

    dim = case.dimension
    r = np.asarray(static.position, float)
    nu = static.surface_reaction
    contact = static.extra["surface_contact"]
    pos = np.full(r.shape[0], -1)
    pos[free] = np.arange(free.size)
    H = sp.csr_matrix(K.shape)
    cols = []
    for k, surface in enumerate(surfaces_from_case(case)):
        nodes = np.flatnonzero(contact[:, k] & (pos >= 0))
        blocks = [-nu[i, k] * surface.hessian for i in nodes]
        rows = pos[nodes]
        if nodes.size:
            H = H + sp.csr_matrix((np.ravel(blocks), (
                np.repeat(rows * dim, dim * dim) + np.tile(np.repeat(np.arange(dim), dim), nodes.size),
                np.repeat(rows * dim, dim * dim) + np.tile(np.tile(np.arange(dim), dim), nodes.size))), shape=K.shape)
            G = surface.gradient(r[nodes])
            cols.append(sp.csr_matrix((G.ravel(), ((rows[:, None] * dim + np.arange(dim)).ravel(),
                                                    np.repeat(np.arange(nodes.size), dim))),
                                      shape=(K.shape[0], nodes.size)))
    S = sp.hstack(cols, format="csc") if cols else None
    return (K + H).tocsr(), S


# ---------------------------------------------------------------------- eigen-solves
# the mass is a vector (node masses) or, with an added mass, a sparse matrix
def _quad(m, V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``V_j^T M W_j`` for every column ``j``."""
    return np.einsum("i,ij,ij->j", m, V, W) if not sp.issparse(m) else np.einsum("ij,ij->j", V, m @ W)


def _times(m, Q: np.ndarray) -> np.ndarray:
    """``M Q``."""
    return m[:, None] * Q if not sp.issparse(m) else m @ Q


def _columns(b) -> sp.csc_matrix | None:
    """The constraint columns as a sparse ``(n, c)`` matrix: ``b`` a vector (one column), a matrix, or None."""
    if b is None:
        return None
    return sp.csc_matrix(b[:, None]) if not sp.issparse(b) and np.ndim(b) == 1 else sp.csc_matrix(b)


def _undamped(K: sp.csr_matrix, m: np.ndarray, b, k: int, sigma: float):
    """The ``k`` lowest ``omega^2`` and mass-normalised shapes of ``K x = omega^2 M x`` (with ``B^T x = 0``).

    ``b``: the constraint column(s), a vector or an ``(n, c)`` matrix (:func:`_columns`), or None.
    """
    n = K.shape[0]
    B = _columns(b)
    nc = 0 if B is None else B.shape[1]
    k = min(k, n - nc)
    dense = n <= DENSE_LIMIT or k >= n - 1 - nc
    if not dense:
        if B is not None:
            A = sp.bmat([[K, B], [B.T, None]], format="csc")
            Mb = sp.block_diag((m, sp.csr_matrix((nc, nc))), format="csc") if sp.issparse(m) \
                else sp.diags(np.r_[m, np.zeros(nc)], format="csc")
        else:
            A, Mb = K.tocsc(), (m.tocsc() if sp.issparse(m) else sp.diags(m, format="csc"))
        v0 = np.random.default_rng(0).standard_normal(A.shape[0])  # fixed start: reproducible to the last bit
        try:
            w, V = eigsh(A, k=k, M=Mb, sigma=sigma, which="LM", v0=v0)
            order = np.argsort(w)
            w, V = w[order], V[:n, order]
        except (ArpackError, RuntimeError) as err:  # ArpackNoConvergence is an ArpackError
            if n > DENSE_FALLBACK:
                raise SolverFailure(f"modes: the sparse eigen-solver (ARPACK) failed on {n} unknowns ({err})") from None
            dense = True
    if dense:
        Kd, Md = K.toarray(), (m.toarray() if sp.issparse(m) else np.diag(m))
        if B is not None:
            Z = la.null_space(B.toarray().T)
            w, V = la.eigh(Z.T @ Kd @ Z, Z.T @ Md @ Z)
            V = Z @ V
        else:
            w, V = la.eigh(Kd, Md)
        w, V = w[:k], V[:, :k]
    V = V / np.sqrt(_quad(m, V, V))[None, :]
    # deterministic sign: the largest displacement component is positive
    big = np.argmax(np.abs(V), axis=0)
    V = V * np.sign(V[big, np.arange(V.shape[1])])[None, :]
    return w, V


def _damped(K, C, m, b, shapes: np.ndarray, omega2: np.ndarray, dense: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ``lambda`` of ``M q'' + C q' + K q (+ b Theta) = 0`` matched to the undamped ``shapes``.

    Returns the eigenvalue of every shape (``Im >= 0``; for an overdamped
    mode the slower real root) and the mass-weighted correlation of the
    matched damped shape with it (1 = same shape).

    The sparse path shifts at each mode's first-order estimate
    ``-delta + i sqrt(omega^2 - delta^2)``, ``delta = phi^T C phi / 2``: one
    shift below the spectrum would meet the clusters of overdamped
    eigenvalues (Kelvin-Voigt near ``-1/tau``, grid-scale transverse
    relaxation near ``-1/tau_t``) before the slow modes, and Arnoldi would
    crawl through them.
    """
    n = K.shape[0]
    k = shapes.shape[1]
    bc = _columns(b)
    nc = 0 if bc is None else bc.shape[1]
    I = sp.identity(n, format="csr")
    blocks = [[None, I], [-K, -C]]
    if bc is not None:
        blocks = [[None, I, None], [-K, -C, -bc], [bc.T, None, None]]
    A = sp.bmat(blocks, format="csc")
    if sp.issparse(m):
        E = sp.block_diag((sp.identity(n), m) + ((sp.csr_matrix((nc, nc)),) if nc else ()), format="csc")
    else:
        E = sp.diags(np.r_[np.ones(n), m, np.zeros(nc)], format="csc")
    size = 2 * n + nc

    def correlation(Q: np.ndarray) -> np.ndarray:
        norms = np.sqrt(_quad(m, Q.conj(), Q).real)
        return np.abs(shapes.T @ _times(m, Q)) / norms[None, :]

    out = np.full(k, np.nan + 0j)
    match = np.zeros(k)

    def solve_dense() -> tuple[np.ndarray, np.ndarray]:
        lam, X = la.eig(A.toarray(), E.toarray())
        keep = np.isfinite(lam) & (lam.imag >= -1e-9 * np.abs(lam))
        lam, X = lam[keep], X[:, keep]
        corr = correlation(X[:n])
        rows, cols = linear_sum_assignment(-corr)
        out[rows], match[rows] = lam[cols], corr[rows, cols]
        return _slow_root(out), match

    if n <= DENSE_LIMIT or size < 4 or dense:
        return solve_dense()
    delta = 0.5 * np.einsum("ij,ij->j", shapes, C @ shapes)
    # the eigenvalue nearest each mode's first-order estimate, and where that one is another mode's (its
    # shape does not match, or a neighbouring shift found it already) a few more; then every one found
    # matched to the shapes as the dense path does. The nearest can be a near-degenerate partner's: the
    # two spans of a chain over a drum, where both modes of a pair took one eigenvalue (correlation 1e-13)
    found, vectors = [], []
    near = min(4, size - 2)
    for j in range(k):
        disc = omega2[j] - delta[j] ** 2
        # overdamped: the slower root -delta + sqrt(delta^2 - omega^2), written without cancellation
        sigma = -delta[j] + 1j * np.sqrt(disc) if disc > 0 else -omega2[j] / (delta[j] + np.sqrt(-disc))
        if sigma == 0:  # a shift on the eigenvalue itself: the pencil is singular there
            sigma = -1e-6 * max(abs(delta[j]), np.sqrt(abs(omega2[j])), 1e-300)
        v0 = np.r_[shapes[:, j], sigma * shapes[:, j], np.zeros(nc)]
        lu = None
        for want, ncv in ((1, min(8, size - 1)), (near, min(max(8, 2 * near + 1), size))):
            try:
                lu = splu((A - sigma * E).tocsc().astype(complex)) if lu is None else lu
                op = LinearOperator((size, size), matvec=lambda x: lu.solve(E @ x), dtype=complex)
                # start from the undamped shape moving at the estimated eigenvalue: a few Arnoldi steps suffice
                nu, X = eigs(op, k=want, which="LM", v0=v0, ncv=ncv)
            except (ArpackError, RuntimeError) as err:  # no convergence (heavily overdamped), singular shift
                if size > DENSE_FALLBACK:
                    raise SolverFailure(f"modes: the damped eigenvalue of mode {j + 1} was not found by the "
                                        f"sparse eigen-solver (ARPACK) on {size} unknowns ({err})") from None
                return solve_dense()
            mine = False
            for lam, x in zip(sigma + 1.0 / nu, X.T):  # each eigenvalue once
                if lam.imag >= -1e-9 * abs(lam) and not any(abs(lam - f) <= 1e-8 * abs(lam) for f in found):
                    found.append(lam)
                    vectors.append(x[:n])
                    mine = mine or correlation(x[:n, None])[j, 0] > 0.5
            if mine:
                break
    corr = correlation(np.array(vectors).T)
    rows, cols = linear_sum_assignment(-corr)
    out[rows], match[rows] = np.array(found)[cols], corr[rows, cols]
    return _slow_root(out), match


def _slow_root(lam: np.ndarray) -> np.ndarray:
    """Eigenvalues in the upper half plane (conjugate pairs share decay and |frequency|)."""
    return lam.real + 1j * np.abs(lam.imag)


def _sigma(lin: LinearisedChain, case: Case) -> float:
    """A shift just below the lowest ``omega^2``: a tenth of a pendulum / string estimate, negated."""
    l, lam = case.string.length, case.string.density
    tension = float(np.mean(np.abs(lin.static.segment_tension)))
    est = case.gravity.g / l + np.pi**2 * tension / (lam * l * l)
    if est <= 0 or not np.isfinite(est):
        est = float(np.median(lin.stiffness.diagonal() / lin.mass)) / lin.nodes**2
    return -0.1 * est


def _solve_family(lin: LinearisedChain, idx: np.ndarray, count: int, sigma: float, damped: bool):
    """Undamped ``omega^2``, shapes, damped eigenvalues and shape correlations of one family."""
    m = lin.mass[idx] if lin.added is None else (sp.diags(lin.mass) + lin.added)[idx][:, idx].tocsr()
    K = lin.stiffness[idx][:, idx]
    b = None if lin.constraint is None else lin.constraint[idx]
    # a family the constraint does not reach (the out-of-plane one): its column is round-off, not a
    # constraint (kept, it would remove a mode from the family that has none to lose)
    if b is not None and not np.abs(b).max() > _DECOUPLED * np.abs(lin.constraint).max():
        b = None
    if lin.surface_constraints is not None:  # the contacts' columns that reach this family
        S = lin.surface_constraints[idx]
        S = S[:, np.flatnonzero(abs(S).max(axis=0).toarray().ravel() > _DECOUPLED)]
        if S.shape[1]:
            b = S if b is None else sp.hstack([sp.csc_matrix(b[:, None]), S], format="csc")
    w, V = _undamped(K, m, b, count, sigma)
    diag_m = m.diagonal() if sp.issparse(m) else m
    scale = float(np.max(K.diagonal() / diag_m)) if diag_m.size else 0.0
    G = None if lin.gyroscopic is None else lin.gyroscopic[idx][:, idx]
    tension = float(np.max(np.abs(lin.static.segment_tension))) if lin.static.segment_tension is not None else 0.0
    # a zero omega^2 of a tensioned chain is a symmetry (a chain with both ends on a rotation axis turned
    # about it); of a tensionless one (a strain below 1e-9 of its axial stiffness ~ K_ii h) a mechanism
    axial = float(np.max(np.abs(K.diagonal()), initial=0.0)) * float(np.min(np.diff(lin.static.s)))
    tensionless = tension <= 1e-9 * axial
    if tensionless and w.size and not w[0] > _NO_RESTORING * scale:
        raise CaseError(
            f"modes: the static state has no restoring force (its lowest omega^2 = {w[0]:.3g} is zero against "
            f"the chain's {scale:.3g}; largest tension {tension:.3g}): a slack line without gravity or end force "
            "is a mechanism, its natural modes are undefined; give it tension (gravity.g > 0, a chord, an end force)")
    if G is not None:
        # a rotating frame: the undamped frequencies are those of M q'' + G q' + K q = 0 (dense: the
        # frame's rotation about its axis can be a zero mode, which a shift at 0 cannot factor)
        lam0, _ = _damped(K, G, m, b, V, w, dense=True)
        w = lam0.imag**2
    if damped:
        lam, match = _damped(K, lin.damping[idx][:, idx], m, b, V, w, dense=G is not None)
    else:
        lam, match = 1j * np.sqrt(np.maximum(w, 0.0)), np.ones(w.size)
    return w, V, lam, match


def _frequency_order(omega2: np.ndarray, family: np.ndarray) -> np.ndarray:
    """Increasing ``omega^2``; degenerate pairs (equal to 1e-9) in-plane first, whatever their round-off.

    Without the tie rule mode numbers of a degenerate pair (a vertical
    hanging chain in 3-D) would depend on round-off, i.e. on ``count``.
    """
    order = list(np.argsort(omega2, kind="stable"))

    def tied(a: float, b: float) -> bool:  # relative to the pair itself, not to the largest omega^2
        return abs(a - b) <= 1e-9 * max(abs(a), abs(b))

    for i in range(1, len(order)):
        j = i
        while j > 0 and tied(omega2[order[j]], omega2[order[j - 1]]) and family[order[j]] < family[order[j - 1]]:
            order[j - 1], order[j] = order[j], order[j - 1]
            j -= 1
    return np.array(order, dtype=int)


def _families(lin: LinearisedChain) -> list[tuple[str, np.ndarray]]:
    """``(label, local dof indices)`` of the decoupled families."""
    dim, nf = lin.dim, lin.free.size
    comp = np.tile(np.arange(dim), nf)
    if dim == 2:
        return [("in-plane", np.arange(dim * nf))]
    ip, op = np.flatnonzero(comp < 2), np.flatnonzero(comp == 2)
    K, C = lin.stiffness, lin.damping
    scale = max(abs(K).max(), 1e-300)
    coupled = abs(K[ip][:, op]).max() > _DECOUPLED * scale or (
        C.nnz and abs(C[ip][:, op]).max() > _DECOUPLED * max(abs(C).max(), 1e-300))
    if lin.constraint is not None:
        coupled = coupled or np.abs(lin.constraint[op]).max() > _DECOUPLED * np.abs(lin.constraint).max()
    if lin.surface_constraints is not None:  # a contact normal with components in both families couples them
        S = abs(lin.surface_constraints)
        coupled = coupled or bool(np.any((S[ip].max(axis=0).toarray() > _DECOUPLED)
                                         & (S[op].max(axis=0).toarray() > _DECOUPLED)))
    if coupled:  # not expected for a static state (they are planar); solved together, labelled by energy
        return [("mixed", np.arange(dim * nf))]
    return [("in-plane", ip), ("out-of-plane", op)]


def _symmetric_system(lin: LinearisedChain, tol: float) -> bool:
    """Supports, masses and static shape symmetric about mid-span."""
    held = np.ones(lin.nodes, bool)
    held[lin.free] = False
    if held[0] != held[-1] or not np.allclose(lin.node_mass, lin.node_mass[::-1], rtol=1e-12, atol=0):
        return False
    loc = lin.static.position @ lin.frame
    mirrored = loc[::-1] * _reflection(lin.dim)
    offset = np.zeros(lin.dim)
    offset[0] = loc[0, 0] + loc[-1, 0]
    return bool(np.max(np.abs(mirrored + offset - loc)) <= tol)


def _reflection(dim: int) -> np.ndarray:
    """Mirror about mid-span in the local frame: the in-plane horizontal component changes sign."""
    r = np.ones(dim)
    r[0] = -1.0
    return r


# ---------------------------------------------------------------------- public API
def modes(case: Case, count: int = 6, *, time: float | None = None) -> xr.Dataset:
    """The ``count`` lowest natural modes of the chain of ``case`` about its static state.

    Parameters
    ----------
    case : Case
        A validated case (either model, 2-D or 3-D). Its mesh is the run's
        mesh; its damping gives the decay rates.
    count : int
        Number of modes (lowest undamped frequencies first).
    time : float, optional
        Configuration time (:meth:`Case.at_time`); default the end of the
        gravity ramp, i.e. the state a run settles to.

    Returns
    -------
    xarray.Dataset
        Dimensions ``mode`` (1..count) and ``s``: ``frequency`` (Hz),
        ``angular_frequency`` (rad s-1), ``decay_rate`` (s-1, of the
        amplitude), ``damped_frequency``, ``damped_angular_frequency``,
        ``damping_ratio``, ``polarisation`` (``in-plane`` / ``out-of-plane``),
        ``symmetry`` (``symmetric`` / ``antisymmetric`` / ``mixed`` /
        ``none`` when the system is not symmetric), ``out_of_plane_fraction``,
        ``modal_mass``, the mass-normalised shapes ``shape_x``, ``shape_z``
        (``shape_y``) over ``(mode, s)``, and the static state (``x``, ``z``,
        ``tension``, ... as in static files). ``kind = "modes"``.

    Raises
    ------
    CaseError
        ``count`` out of range.
    NoEquilibrium
        No discrete static equilibrium.

    Examples
    --------
    A hanging chain: ``f_n = (alpha_n / 2) sqrt(g / l) / (2 pi)`` with ``alpha_n``
    the zeros of the Bessel function ``J_0``.

    >>> from scipy.special import jn_zeros
    >>> hanging = cat.load_case({"string": {"stiffness": 1e4}, "mesh": {"segments": 200}})
    >>> m = cat.modes(hanging, count=3)
    >>> m.frequency.attrs["units"], list(m.polarisation.values)
    ('Hz', ['in-plane', 'in-plane', 'in-plane'])
    >>> f = jn_zeros(0, 3) / 2 / (2 * np.pi)
    >>> bool(np.allclose(m.frequency, f, rtol=1e-3))
    True
    """
    from .output import _global_attrs, components, static_dataset

    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise CaseError(f"modes: count must be a positive integer, got {count!r}")
    lin = linearise(case, time)
    dim, nf, N1 = lin.dim, lin.free.size, lin.nodes
    limit = dim * nf - (1 if lin.constraint is not None else 0) - (
        0 if lin.surface_constraints is None else lin.surface_constraints.shape[1])
    if count > limit:
        raise CaseError(f"modes: count = {count} exceeds the {limit} degrees of freedom of this chain "
                        f"(mesh.segments = {N1 - 1}); allowed 1..{limit}")
    sigma = _sigma(lin, case)
    damped = lin.damping.nnz > 0 and abs(lin.damping).max() > 0
    omega2, lams, matches, labels, local = [], [], [], [], []
    with threadpool_limits(limits=1, user_api="blas"):  # Krylov vectors are thin: BLAS threads only contend
        results = [_solve_family(lin, idx, count, sigma, damped) for _, idx in _families(lin)]
    for (label, idx), (w, V, lam, match) in zip(_families(lin), results):
        full = np.zeros((dim * nf, w.size))
        full[idx] = V
        omega2.append(w), lams.append(lam), matches.append(match), local.append(full)
        labels += [label] * w.size
    omega2 = np.concatenate(omega2)
    order = _frequency_order(omega2, np.array([lab != "in-plane" for lab in labels]))[:count]
    omega = np.sqrt(np.maximum(omega2[order], 0.0))
    lam = np.concatenate(lams)[order]
    match = np.concatenate(matches)[order]
    loc = np.concatenate(local, axis=1)[:, order]
    labels = [labels[i] for i in order]
    # shapes on all nodes (held nodes do not move), local and world components
    loc_nodes = np.zeros((count, N1, dim))
    loc_nodes[:, lin.free, :] = loc.T.reshape(count, nf, dim)
    world = loc_nodes @ lin.frame.T
    mnode = lin.node_mass
    oop = (np.einsum("n,kn->k", mnode, loc_nodes[:, :, 2] ** 2) if dim == 3 else np.zeros(count))
    if labels and labels[0] == "mixed":
        labels = ["out-of-plane" if f > 0.5 else "in-plane" for f in oop]
    tol = 1e-7 * case.string.length
    if _symmetric_system(lin, tol):
        S = np.einsum("n,knd,knd->k", mnode, loc_nodes, loc_nodes[:, ::-1, :] * _reflection(dim))
        symmetry = np.where(S > 0.9, "symmetric", np.where(S < -0.9, "antisymmetric", "mixed"))
    else:
        symmetry = np.full(count, "none")
    peak = np.max(np.linalg.norm(world, axis=2), axis=1)
    decay = -lam.real
    wd = np.abs(lam.imag)
    ratio = np.where(np.abs(lam) > 0, decay / np.where(np.abs(lam) > 0, np.abs(lam), 1.0), 0.0)

    ds = static_dataset(lin.static, case.at_time(_default_time(case) if time is None else float(time)))
    ds.attrs = _global_attrs(case, kind="modes", configuration=lin.static.configuration, method="linearised_chain")
    ds.attrs["static_time"] = _default_time(case) if time is None else float(time)
    ds.attrs["damped"] = int(damped)
    ds = ds.assign_coords(mode=("mode", np.arange(1, count + 1), {
        "long_name": "mode number (by increasing undamped frequency)", "units": "1"}))
    two_pi = 2 * np.pi

    def var(values, dims, units, long_name, **extra):
        return (dims, values, {"units": units, "long_name": long_name, **extra})

    ds["angular_frequency"] = var(omega, "mode", "rad s-1", "undamped angular frequency omega")
    ds["frequency"] = var(omega / two_pi, "mode", "Hz", "undamped frequency omega / 2 pi")
    ds["decay_rate"] = var(decay, "mode", "s-1", "amplitude decay rate -Re(lambda) with the case's damping")
    ds["damped_angular_frequency"] = var(wd, "mode", "rad s-1", "damped angular frequency Im(lambda) (0: overdamped)")
    ds["damped_frequency"] = var(wd / two_pi, "mode", "Hz", "damped frequency Im(lambda) / 2 pi")
    ds["damping_ratio"] = var(ratio, "mode", "1", "damping ratio -Re(lambda) / |lambda|")
    ds["damped_shape_correlation"] = var(match, "mode", "1",
                                         "mass-weighted correlation of the damped mode with the undamped shape")
    ds["polarisation"] = ("mode", np.array(labels, dtype=object), {
        "long_name": "polarisation: in-plane or out-of-plane of the static state's vertical plane"})
    ds["symmetry"] = ("mode", np.array(symmetry, dtype=object), {
        "long_name": "symmetry about mid-span (in-plane symmetric: vertical displacement symmetric); "
                     "none = the system is not symmetric"})
    ds["out_of_plane_fraction"] = var(oop, "mode", "1", "share of the modal mass moving out of the plane")
    ds["modal_mass"] = var(1.0 / peak**2, "mode", "kg",
                           "modal mass of the shape scaled to a largest node displacement of 1 m")
    ds["node_mass"] = var(mnode, "s", "kg", "node mass of the chain (the mass matrix M of the shapes)")
    for k, c in enumerate(components(dim)):
        ds[f"shape_{c}"] = var(world[:, :, k], ("mode", "s"), "kg-1/2",
                               f"mass-normalised mode shape, {c} component (sum m |phi|^2 = 1)")
    # unit normal of the static state's plane, world components (x, y, z); 2-D: the y axis
    ds.attrs["plane_normal"] = lin.frame[:, -1] if dim == 3 else np.array([0.0, 1.0, 0.0])
    return ds


def mode_shape(ds: xr.Dataset, number: int, *, normalise: str = "displacement") -> np.ndarray:
    """The shape of mode ``number`` as an ``(N+1, dim)`` array.

    Parameters
    ----------
    ds : xarray.Dataset
        The result of :func:`modes`.
    number : int
        Mode number (1 = lowest).
    normalise : {"displacement", "mass"}
        ``"displacement"``: largest node displacement 1; ``"mass"``: as stored.
    """
    from .output import components

    if number not in ds["mode"].values:
        raise CaseError(f"mode number {number} is not among the modes computed (1..{ds.sizes['mode']})")
    dim = 3 if "shape_y" in ds else 2
    phi = np.column_stack([ds[f"shape_{c}"].sel(mode=number).values for c in components(dim)])
    if normalise == "displacement":
        phi = phi / np.max(np.linalg.norm(phi, axis=1))
    return phi


def write_modes(ds: xr.Dataset, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write the result of :func:`modes` to a netCDF file (``MODES.nc``).

    Raises
    ------
    CaseError
        The file exists (and ``overwrite`` is false) or cannot be written.

    Examples
    --------
    >>> path = cat.write_modes(cat.modes(case, count=2), "modes.nc")
    >>> with xr.open_dataset(path) as m:
    ...     print(m.attrs["kind"], m.sizes["mode"])
    modes 2
    """
    from .output import check_writable, partial_path

    path = check_writable(path, overwrite)
    tmp = partial_path(path)
    encoding: dict[str, Any] = {name: {"_FillValue": None} for name in ds.coords}
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise CaseError(f"cannot write modes {str(path)!r}: {err}") from None
    return path


def open_modes(path: str | os.PathLike[str]) -> xr.Dataset:
    """Open a file written by :func:`write_modes` (``kind = "modes"``).

    Raises
    ------
    CaseError
        Missing, unreadable, or not a modes file.
    """
    from .paths import input_file

    path = input_file(path, "modes file")
    try:  # read whole (a modes file is small): damage deep in the file shows here, not in a reader later
        with xr.open_dataset(path, engine="netcdf4") as f:
            ds = f.load()
    except Exception as err:  # netCDF4 raises OSError, RuntimeError, AttributeError (attributes), xarray ValueError
        raise CaseError(f"modes file {str(path)!r} is not a readable netCDF file ({err})") from None
    if ds.attrs.get("kind") != "modes" or "mode" not in ds.coords:
        raise CaseError(f"{str(path)!r} is not a catenaria modes file (kind = {ds.attrs.get('kind')!r}); "
                        "write one with: catenaria modes CASE.toml -o MODES.nc")
    check_modes(ds, f"modes file {str(path)!r}")
    return ds


#: what every modes dataset holds (besides ``shape_<c>`` and the static ``<c>`` of each component)
MODES_VARIABLES = ("frequency", "decay_rate", "damped_frequency", "damping_ratio", "polarisation", "symmetry",
                   "node_mass")


def check_modes(ds: xr.Dataset, where: str = "modes") -> int:
    """Check that ``ds`` holds what the readers of modes use; returns its dimension (2 or 3).

    Raises
    ------
    CaseError
        A variable or coordinate is missing, or has the wrong dimensions.
    """
    if "mode" not in ds.coords or "s" not in ds.dims:
        raise CaseError(f"{where}: no 'mode' coordinate or 's' dimension; write it with `catenaria modes`")
    dim = 3 if "shape_y" in ds.variables else 2
    names = ["x", "y", "z"] if dim == 3 else ["x", "z"]
    wanted = {**{v: ("mode",) for v in MODES_VARIABLES if v != "node_mass"}, "node_mass": ("s",),
              **{f"shape_{c}": ("mode", "s") for c in names}, **{c: ("s",) for c in names}}
    missing = [v for v in wanted if v not in ds.variables]
    if missing:
        raise CaseError(f"{where} is damaged or incomplete: missing {', '.join(missing[:5])}"
                        + (f" (and {len(missing) - 5} more)" if len(missing) > 5 else ""))
    wrong = [f"{v} over {ds[v].dims}" for v, dims in wanted.items() if tuple(ds[v].dims) != dims]
    if wrong:
        raise CaseError(f"{where} is damaged: {', '.join(wrong[:3])} (expected: mode variables over ('mode',), "
                        "shapes over ('mode', 's'), node_mass and the static state over ('s',))")
    numeric = [v for v in wanted if v not in ("polarisation", "symmetry")]
    bad = [v for v in numeric if ds[v].dtype.kind not in "fiu" or not np.all(np.isfinite(ds[v].values))]
    if bad:
        raise CaseError(f"{where} is damaged: {', '.join(bad[:5])} not finite numbers")
    if not np.all(ds["node_mass"].values > 0):
        raise CaseError(f"{where} is damaged: node_mass must be positive")
    return dim
