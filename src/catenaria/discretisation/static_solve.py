"""Direct static solve of the discrete chain (Newton), sharing the run's residual.

Unknowns: the positions of the nodes not held by a support and, for the
redistribution model, the uniform ``Theta``. Equations: zero net force on
every such node (the velocity rows of :meth:`Chain.residual` at rest) and,
for the redistribution model, ``sum L_j = l``. The Jacobian is taken from
:meth:`Chain.jacobian_values` (the same analytic blocks the integrator
uses), so a settled run and this solve are equilibria of one discrete
system and agree to solver tolerance.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..case import Case, case_from_dict
from ..errors import CatenariaError, NoClosedForm, NoEquilibrium, UnverifiedSolution
from ..physics.ends import configuration, ends_from_case
from ..physics.fields import fields_from_case
from ..physics.laws import law_from_case
from ..physics.models import model_of
from ..statics import solve_static
from ..statics.solution import StaticSolution
from .chain import Chain
from .constraint import length_gradient
from .mesh import Mesh
from .shapes import parabola, straight


#: imbalance accepted when Newton stalls at round-off
ROUNDOFF_LIMIT = 1e-8


def _initial_guess(case: Case, mesh: Mesh) -> tuple[np.ndarray, float]:
    """Closed-form solution when there is one, else a pre-tensioned parabola or line.

    A stress-free guess has no transverse stiffness (singular Newton
    matrix), so the fallback carries the tension of the hanging string:
    stretched by ``w l / (2 SE)`` (elastic) or with ``Theta = -w l / (2 SE)``
    (redistribution).
    """
    try:
        try:
            sol = solve_static(case, mesh.s)
        except NoClosedForm:
            sol = solve_static(_uniform_approximation(case), mesh.s)
        return sol.position.copy(), float(sol.theta)
    except (CatenariaError, NotImplementedError):
        l, N, dim = case.string.length, case.mesh.segments, case.dimension
        strain = 0.5 * case.weight_per_length * l / law_from_case(case).stiffness + 1e-3
        redis = model_of(case).holds_length
        length = l if redis else l * (1 + strain)
        a, b = ends_from_case(case)
        if a.anchored and b.anchored:
            pa, pb = a.point(0.0)[0], b.point(0.0)[0]
            frac = mesh.fractions
            r = parabola(pa, pb, length, frac) if np.linalg.norm(pb - pa) < length else straight(pa, pb, frac)
        else:
            down = np.zeros(dim)
            down[-1] = -length
            top = (a if a.anchored else b).point(0.0)[0]
            r = straight(top, top + down, mesh.fractions)
            if not a.anchored:
                r = r[::-1]
        return r, (-strain if redis else 0.0)


def _uniform_approximation(case: Case) -> Case:
    """The nearest case with closed-form statics: a start for Newton where the case has none.

    Every field becomes the uniform field of its pull at the supports'
    centre (the tilted catenary of the local field carries the right tension
    and sag to first order); point masses along the line, bodies on spring
    ends and the current are left out (Newton adds them). On a seabed the
    start is the elastic line's closed form on it where there is one (a
    redistribution wire anchored on it), else the line without the seabed,
    which the seabed's :meth:`~catenaria.physics.terms.NodeTerm.static_guess`
    lifts onto it.
    """
    if case.seabed is not None:
        data = case.to_dict()
        data.pop("initial", None)  # a start is not part of statics
        if model_of(case).holds_length:
            data["string"]["model"] = "elastic"
            try:
                elastic = case_from_dict(data)
                solve_static(elastic)
                return elastic
            except CatenariaError:
                data["string"]["model"] = case.string.model
        data.pop("seabed")
        case = case_from_dict(data)
    ends = [end for end in ends_from_case(case) if end.anchored]
    point = np.mean([end.point(0.0)[0] for end in ends], axis=0)
    lam = case.string.density
    fields = []
    for spec, term in zip(case.fields, fields_from_case(case, np.ones(1), np.ones(1))):
        a, _, _ = term.acceleration(0.0, point[None, :], np.zeros((1, point.size)))
        pull = a[0] if spec.kind != "uniform" else a[0] / lam  # a uniform field is per unit length already
        fields.append({"kind": "uniform", "force": [float(x) for x in lam * pull]})
    data = case.to_dict()
    data["fields"] = fields
    data.pop("masses", None)
    if "fluid" in data:
        data["fluid"].pop("current", None)
    for name in ("a", "b"):
        if data["ends"][name]["kind"] == "spring":
            for key in ("mass", "volume", "drag_area"):
                data["ends"][name].pop(key, None)
    return case_from_dict(data)


def _verify(chain: Chain, t: float, y: np.ndarray, r: np.ndarray, diag: dict, tol: float, scale: float) -> None:
    """Post-solve check, independent of the Newton iteration that found ``r``.

    Every value finite; the held ends at their supports; zero net force on
    every free node (the equilibrium equations, spring and applied end loads
    included) to ``tol`` per unit weight of a node; the length ``sum L = l``
    of the redistribution wire. Raises :class:`UnverifiedSolution` naming
    the check that failed.
    """
    l = chain.mesh.length
    values = [r, diag["segment_tension"], diag["force_a"], diag["force_b"], [diag["theta"]]]
    if not all(np.all(np.isfinite(v)) for v in values):
        raise UnverifiedSolution("discrete static solve: the solution has non-finite values")
    for node, end in zip(chain.end_nodes, chain.ends):
        if end.held:
            off = float(np.max(np.abs(r[node] - end.point(t)[0])))
            if off > 1e-12 * l:
                raise UnverifiedSolution(f"discrete static solve: the end node {node} is {off:.3g} from its support")
    rest = np.zeros_like(r)
    net = chain.internal_forces(chain.segments(r, rest, diag["theta"])) + chain.external_forces(t, r, rest)
    imbalance = float(np.max(np.abs(net * chain.free_nodes[:, None]))) / scale
    if not imbalance <= tol:
        raise UnverifiedSolution(
            f"discrete static solve: net force {imbalance:.3g} (per unit weight of a node) left on a free node, "
            f"tolerance {tol:.3g}")
    if chain.redistribution and not abs(chain.length_defect(y)) <= max(tol, 1e-12) * l:
        raise UnverifiedSolution(
            f"discrete static solve: the wire length is off by {chain.length_defect(y):.3g} (string.length = {l:g})")


def discrete_static(case: Case, t: float = 0.0, tol: float = 1e-11, max_iter: int = 200,
                    mesh: Mesh | None = None, _start: tuple[np.ndarray, float] | None = None) -> StaticSolution:
    """Equilibrium of the discrete chain of ``case`` (loads and supports at time ``t``).

    Parameters
    ----------
    case : Case
        Any validated case (dynamic keys are ignored).
    t : float
        Time at which supports, end forces and gravity are evaluated
        (:meth:`Case.at_time`).
    tol : float
        Convergence tolerance on the largest nodal force imbalance per unit
        weight of a node (and on the length error relative to ``l``).
    mesh : Mesh, optional
        The chain's nodes (a run's mesh, or ``Mesh.from_nodes`` of a file's
        ``s``); default: the mesh of ``case`` (built before freezing it at ``t``).

    Returns
    -------
    StaticSolution
        With ``method = "discrete"``.

    Raises
    ------
    NoEquilibrium
        Newton did not converge (e.g. below the existence threshold).

    Examples
    --------
    The discrete chain's equilibrium differs from the closed form by the
    discretisation error, second order in the segment length:

    >>> errors = []
    >>> for n in (20, 40):
    ...     c = cat.load_case("cases/paper/fig4.toml", {"mesh.segments": n})
    ...     errors.append(np.abs(cat.discrete_static(c).position - cat.solve_static(c).position).max())
    >>> bool(3.5 < errors[0] / errors[1] < 4.5)
    True
    """
    # the configuration at time t (moved supports, releases, forces, gravity), then statics at 0
    mesh = Mesh.from_case(case) if mesh is None else mesh
    case = case.at_time(t)
    t = 0.0
    chain = Chain.from_case(case, mesh)
    lay, dim, N = chain.layout, chain.dim, chain.N
    r, theta = _initial_guess(case, mesh) if _start is None else (_start[0].copy(), _start[1])
    if case.string.compression == "slack" and _start is None:
        # A tension-only segment shorter than its rest length has no stiffness at all, and the closed
        # form sampled at coarse nodes has chords shorter than its arcs (a stiff line: many of them):
        # Newton's matrix is singular there. The same chain with compression springs has no such hole,
        # and where its equilibrium is taut everywhere it is the tension-only one too: start from it.
        try:
            springs = discrete_static(case.updated({"string.compression": "spring"}), tol=tol,
                                      max_iter=max_iter, mesh=mesh)
            r, theta = springs.position.copy(), springs.theta
        except CatenariaError:
            pass  # the closed-form start, as before
    for term in chain.terms:  # e.g. a seabed puts the nodes on it at their resting depth (a kink at contact)
        r = term.static_guess(r)
    for node, end in zip(chain.end_nodes, chain.ends):
        if end.held:
            r[node] = end.point(t)[0]
    start = (r.copy(), theta)
    free = [i for i in range(N + 1) if not (i in chain.end_nodes and chain.held[chain.end_nodes.index(i)])]
    free = np.array(free)
    p = lay.per_node
    r_idx = (free[:, None] * p + lay.r.start + np.arange(dim)[None, :]).ravel()
    v_idx = r_idx + dim
    free_flat = (free[:, None] * dim + np.arange(dim)[None, :]).ravel()  # into r.reshape(-1)
    theta_cols = np.arange(N + 1) * p + lay.theta if chain.redistribution else None
    scale = float(np.max(chain.mass)) * (case.gravity.g + chain.stiffness / case.string.length / case.string.density + 1e-300)

    def assemble(r: np.ndarray, theta: float):
        y, _ = chain.consistent_state(t, r, np.zeros_like(r))
        if chain.redistribution:
            lay.blocks(y)[:, lay.theta] = theta
        res = np.zeros(lay.size)
        chain.residual(t, y, np.zeros(lay.size), res)
        J = sp.csr_matrix((chain.jacobian_values(t, y, 0.0), (chain._rows, chain._cols)),
                          shape=(lay.size, lay.size))
        F = res[v_idx]
        A = J[v_idx][:, r_idx]
        if chain.redistribution:
            seg = chain.segments(r, np.zeros_like(r), theta)
            G = length_gradient(seg.e)[free].ravel()
            dtheta = np.asarray(J[v_idx][:, theta_cols].sum(axis=1)).ravel()
            A = sp.bmat([[A, dtheta[:, None]], [G[None, :], None]], format="csc")
            F = np.concatenate([F, [np.sum(seg.length) - chain.length]])
        return F, A.tocsc()

    def measure(F: np.ndarray) -> float:
        m = np.max(np.abs(F[: v_idx.size])) / scale if v_idx.size else 0.0
        if chain.redistribution:
            m = max(m, abs(F[-1]) / chain.length)
        return m

    F, A = assemble(r, theta)
    err = measure(F)
    stalled = False
    for _ in range(max_iter):
        if err < tol:
            break
        step = spsolve(A, -F)
        lam = 1.0
        while lam > 1e-6:
            r_try = r.copy()
            r_try.reshape(-1)[free_flat] += lam * step[: r_idx.size]
            th_try = theta + lam * step[-1] if chain.redistribution else 0.0
            F_try, A_try = assemble(r_try, th_try)
            e_try = measure(F_try)
            if np.isfinite(e_try) and e_try < err * (1 - 1e-4 * lam) or e_try < tol:
                r, theta, F, A, err = r_try, th_try, F_try, A_try, e_try
                break
            lam *= 0.5
        else:
            stalled = True
            break
    # At large N the floating-point imbalance of the exact equilibrium is itself above tol
    # (~1e-10 at N = 1600): a Newton that can no longer reduce a tiny imbalance has converged.
    if not (err < tol or (stalled and err < ROUNDOFF_LIMIT)) and _start is None and case.masses:
        # Newton from a start without the point masses can stall far from the answer (a heavy clump on a
        # stiff line): add them in steps, each solve starting from the last
        r, theta = start
        try:
            for fraction in np.linspace(0.1, 1.0, 10):
                step = case.updated(masses=[dict(m.model_dump(), mass=fraction * m.mass, volume=fraction * m.volume)
                                            for m in case.masses])
                sol = discrete_static(step, tol=tol, max_iter=max_iter, mesh=mesh, _start=(r, theta))
                r, theta = sol.position, sol.theta
            return sol
        except NoEquilibrium:
            pass
    if not (err < tol or (stalled and err < ROUNDOFF_LIMIT)):
        raise NoEquilibrium(
            f"discrete static solve did not converge (force imbalance {err:.3g} > {tol:.1g}); "
            "no smooth equilibrium of the discrete chain was found from the closed-form start"
        )
    y, _ = chain.consistent_state(t, r, np.zeros_like(r))
    if chain.redistribution:
        lay.blocks(y)[:, lay.theta] = theta
    diag = chain.diagnostics(t, y)
    seg_stretch = diag["segment_stretch"]
    if np.any(seg_stretch <= 0):
        raise NoEquilibrium("discrete static solve: a segment has non-positive stretch")
    # the check guards against wrong answers, not the last digit of the Newton test: a margin of 10
    _verify(chain, t, y, r, diag, 10 * (max(tol, ROUNDOFF_LIMIT) if stalled else tol), scale)
    return StaticSolution(
        s=chain.s.copy(),
        position=r,
        stretch=diag["stretch"],
        tension=diag["tension"],
        segment_stretch=seg_stretch,
        segment_tension=diag["segment_tension"],
        theta=float(theta),
        mu=float("nan"),
        force_a=np.asarray(diag["force_a"]),
        force_b=np.asarray(diag["force_b"]),
        configuration=configuration(*chain.ends),
        method="discrete",
        extra={key: value for term in chain.terms for key, value in term.outputs(t, r).items()},
    )


