"""Direct static solve of the discrete chain (Newton), sharing the run's residual.

Unknowns: the positions of the nodes not held by a support and, for the
redistribution model, the uniform ``Theta``. Equations: zero net force on
every such node (the velocity rows of :meth:`Chain.residual` at rest) and,
for the redistribution model, ``sum L_j = l``. The Jacobian is taken from
:meth:`Chain.jacobian_values` (the same analytic blocks the integrator
uses), so a settled run and this solve are equilibria of one discrete
system and agree to solver tolerance.

On surfaces (``[[surfaces]]``, :mod:`catenaria.physics.surfaces`) every free
node ``i`` in contact with surface ``k`` adds a multiplier ``nu_ik`` (the
normal reaction ``nu_ik grad g_k(r_i)``, a force: the named kinds have
``|grad g| = 1``) and the equation ``g_k(r_i) = 0``; the force rows become
``F_i + ext_i + sum_k nu_ik grad g_k(r_i) = 0`` and Newton runs on the
bordered system ``[[K - sum nu H_k, -G], [G^T, 0]]`` (with the length row
and the ``Theta`` column of the redistribution model). The chain is the
case's chain without its surfaces (:func:`without_surfaces`), so a settled
run with the surface rows and this solve are equilibria of one discrete
system. ``side = "outside"`` is an active-set loop: nodes that penetrate
join the contact, nodes whose ``nu`` pulls (``nu < 0``) leave it, until the
solution is complementary (``g >= 0``, ``nu >= 0``, ``nu g = 0``). Friction
is not in the statics: at rest the friction force is statically
indeterminate (any tangential reaction within the cone balances), and the
frictionless equilibrium computed here is one of the admissible ones.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import MatrixRankWarning, spsolve

from ..case import Case, case_from_dict
from ..errors import CaseError, CatenariaError, NoClosedForm, NoEquilibrium, UnverifiedSolution
from ..physics.ends import configuration, ends_from_case
from ..physics.fields import fields_from_case
from ..physics.laws import law_from_case
from ..physics.models import model_of
from ..physics.surfaces import Surface, reaction_outputs, surfaces_from_case
from ..statics import solve_static
from ..statics.solution import StaticSolution
from .chain import Chain
from .constraint import length_gradient
from .mesh import Mesh
from .shapes import parabola, straight


#: imbalance accepted when Newton stalls at round-off
ROUNDOFF_LIMIT = 1e-8

#: largest node displacement of one Newton step on surfaces: this share of the length, and of the
#: smallest radius of curvature of the surfaces (four times this share of it)
STEP_LIMIT = 0.05

#: most rounds of the contact (active-set) loop of unilateral surfaces
MAX_CONTACT_ROUNDS = 200


def without_surfaces(case: Case) -> Case:
    """The case without its ``[[surfaces]]``: the chain the static solve and the modes add the surface rows to."""
    return case.model_copy(update={"surfaces": []}) if case.surfaces else case


def _check_surfaces(case: Case, surfaces: tuple[Surface, ...]) -> None:
    """One-line errors for surface sets a node cannot satisfy (more bilateral surfaces than it has freedom)."""
    both = [s.name for s in surfaces if s.side == "both"]
    if len(both) >= case.dimension:
        raise CaseError(f"surfaces: {', '.join(both)} are {len(both)} bilateral surfaces (side = 'both'); a node of "
                        f"a {case.dimension}-D string on them has no freedom left (at most {case.dimension - 1})")


def _onto_surfaces(r: np.ndarray, surfaces: tuple[Surface, ...], free: np.ndarray) -> np.ndarray:
    """The free nodes of ``r`` put on every bilateral surface and out of every unilateral one.

    Alternating projections (exact in one sweep for a single surface; a few
    sweeps for the intersection of two).
    """
    r = r.copy()
    for _ in range(20 if len(surfaces) > 1 else 1):
        for S in surfaces:
            g = S.value(r) / np.maximum(np.linalg.norm(S.gradient(r), axis=-1), 1e-300)
            move = free & ((np.abs(g) > 0) if S.side == "both" else (g < 0))
            if np.any(move):
                try:
                    r[move] = S.project(r[move])
                except ValueError as err:
                    raise CaseError(f"surfaces: {err} (a node of the static start is there); "
                                    "move the supports or the surface") from None
    return r


def _lift_out(S: Surface, r: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Points inside or under ``S`` (along ``up``) moved along ``up`` to where they leave it for the last time.

    The largest root of ``g(r + t up) = 0``: a point inside a drum goes to
    its top, a point below the drum too; a point whose ray misses it stays.
    """
    a = float(up @ S.A @ up)
    b = S.gradient(r) @ up
    c = S.value(r)
    if a == 0.0:  # a plane: below it (c < 0) the ray leaves it once
        t = np.where((c < 0) & (b > 0), -c / np.where(b > 0, b, 1.0), 0.0)
    else:
        disc = b * b - 4 * a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        t = np.maximum((-b - root) / (2 * a), (-b + root) / (2 * a))
        t = np.where((disc > 0) & (t > 0), t, 0.0)  # the ray meets the surface ahead
    out = r + t[:, None] * up
    moved = t > 0
    if moved.any():
        out[moved] = S.project(out[moved])  # the last ulps
    return out


def _surface_start(case: Case, mesh: Mesh, surfaces: tuple[Surface, ...], r: np.ndarray,
                   free: np.ndarray) -> tuple[np.ndarray, bool]:
    """The start on the surfaces: the usual guess put on the bilateral ones and laid onto the unilateral ones.

    Where the guess passes inside or under a unilateral surface
    (``side = "outside"``), the chord between the supports (the guess of a
    line with a free end) is lifted against the load (upward
    under gravity) onto the surface and the line is resampled at its
    nodes' fractions of length: the string is lowered onto the surface from
    above, as a rope onto a drum. Of several equilibria (a chain draped
    over a drum, one hanging clear below it) this picks the one a string
    lowered onto the surface reaches: the draped one. Returns the start and
    whether it was laid so.
    """
    from ..statics.surfaces import uniform_load

    q = uniform_load(case)
    up = -q / np.linalg.norm(q) if np.any(q) else None
    laid = up is not None and any(S.side == "outside" and np.any(_lift_out(S, r[free], up) != r[free])
                                  for S in surfaces)
    if laid:
        ends = ends_from_case(case)
        if all(end.anchored for end in ends):  # the chord, not a sag that would fold under the surface
            r = straight(ends[0].point(0.0)[0], ends[1].point(0.0)[0], mesh.fractions)
        for _ in range(3):
            for S in surfaces:
                if S.side == "outside":
                    r[free] = _lift_out(S, r[free], up)
            r = _resampled(r, mesh)
    on = _onto_surfaces(r, surfaces, free)
    if np.max(np.abs(on - r)) > 1e-9 * case.string.length:
        # a guess far from the surface lands on it unevenly (a sag through a sphere: bunched near the
        # supports, stretched between): even it out along the line, and back onto the surfaces
        for _ in range(3):
            on = _onto_surfaces(_resampled(on, mesh), surfaces, free)
    return on, laid


def _lengthened(case: Case, r: np.ndarray, theta: float, tol: float, max_iter: int, mesh: Mesh) -> StaticSolution:
    """The statics of a line laid onto a surface shorter than its rest length: the length grown in steps.

    Laid along its chord over a drum, a slack line starts compressed and
    Newton would find a compressed equilibrium of the spring law (an
    elastic string) rather than the hanging one. Started taut at the laid
    polygon's length and lengthened by at most 1 % of ``l`` per step, each
    solve starting from the last, the free spans sag continuously into the
    hanging drape.
    """
    l = case.string.length
    laid = float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))
    first = laid if model_of(case).holds_length else 0.98 * laid  # taut (the wire: its Theta keeps it so)
    steps = max(1, int(np.ceil((l - first) / (0.01 * l))))
    for length in np.linspace(first, l, steps + 1)[:-1]:
        sol = discrete_static(case.updated({"string.length": float(length)}), tol=tol, max_iter=max_iter,
                              start=(r, theta))
        r, theta = sol.position, sol.theta
    return discrete_static(case, tol=tol, max_iter=max_iter, mesh=mesh, start=(r, theta))


def _resampled(r: np.ndarray, mesh: Mesh) -> np.ndarray:
    """The polyline ``r`` resampled at the nodes' fractions of its length."""
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(r, axis=0), axis=1))]
    return np.column_stack([np.interp(mesh.fractions * arc[-1], arc, r[:, k]) for k in range(r.shape[1])])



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
    lifts onto it. Surfaces are left out (the start is projected onto them).
    """
    case = without_surfaces(case)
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


def _verify(chain: Chain, t: float, y: np.ndarray, r: np.ndarray, diag: dict, tol: float, scale: float,
            surfaces: tuple[Surface, ...] = (), nu: np.ndarray | None = None,
            contact: np.ndarray | None = None) -> None:
    """Post-solve check, independent of the Newton iteration that found ``r``.

    Every value finite; the held ends at their supports; zero net force on
    every free node (the equilibrium equations, spring and applied end loads
    and the surfaces' reactions ``nu grad g`` included) to ``tol`` per unit
    weight of a node; the length ``sum L = l`` of the redistribution wire;
    on surfaces, the nodes in contact on them, no node inside a unilateral
    one and no unilateral reaction pulling. Raises :class:`UnverifiedSolution`
    naming the check that failed.
    """
    l = chain.mesh.length
    values = [r, diag["segment_tension"], diag["force_a"], diag["force_b"], [diag["theta"]]]
    if nu is not None:
        values.append(nu)
    if not all(np.all(np.isfinite(v)) for v in values):
        raise UnverifiedSolution("discrete static solve: the solution has non-finite values")
    for node, end in zip(chain.end_nodes, chain.ends):
        if end.held:
            off = float(np.max(np.abs(r[node] - end.point(t)[0])))
            if off > 1e-12 * l:
                raise UnverifiedSolution(f"discrete static solve: the end node {node} is {off:.3g} from its support")
    rest = np.zeros_like(r)
    net = chain.internal_forces(chain.segments(r, rest, diag["theta"])) + chain.external_forces(t, r, rest)
    for k, S in enumerate(surfaces):
        net += nu[:, k, None] * S.gradient(r)
        distance = S.value(r) / np.linalg.norm(S.gradient(r), axis=-1)
        off = float(np.max(np.abs(distance[contact[:, k]]), initial=0.0))
        if not off <= tol * l:
            raise UnverifiedSolution(f"discrete static solve: a node in contact is {off:.3g} off {S.name}")
        if S.side == "outside" and not (np.min(distance) >= -tol * l and np.min(nu[:, k]) >= -tol * scale):
            raise UnverifiedSolution(f"discrete static solve: {S.name} (side = 'outside') is penetrated "
                                     f"({np.min(distance):.3g}) or pulls ({np.min(nu[:, k]):.3g})")
    imbalance = float(np.max(np.abs(net * chain.free_nodes[:, None]))) / scale
    if not imbalance <= tol:
        raise UnverifiedSolution(
            f"discrete static solve: net force {imbalance:.3g} (per unit weight of a node) left on a free node, "
            f"tolerance {tol:.3g}")
    if chain.redistribution and not abs(chain.length_defect(y)) <= max(tol, 1e-12) * l:
        raise UnverifiedSolution(
            f"discrete static solve: the wire length is off by {chain.length_defect(y):.3g} (string.length = {l:g})")



def _newton_step(A, F: np.ndarray) -> np.ndarray | None:
    """``A^-1 (-F)``, or None where ``A`` is singular (SuperLU raises or warns, or the step is not finite)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", MatrixRankWarning)
            step = spsolve(A, -F)
    except (RuntimeError, MatrixRankWarning):
        return None
    return step if np.all(np.isfinite(step)) else None


def discrete_static(case: Case, t: float = 0.0, tol: float = 1e-11, max_iter: int = 200,
                    mesh: Mesh | None = None, start: tuple[np.ndarray, float] | None = None) -> StaticSolution:
    """Equilibrium of the discrete chain of ``case`` (loads and supports at time ``t``).

    Parameters
    ----------
    case : Case
        Any validated case (dynamic keys are ignored).
    t : float
        Time at which supports, end forces and gravity are evaluated
        (:meth:`Case.at_time`).
    start : (ndarray, float), optional
        Node positions and ``Theta`` to start Newton from (e.g. a run's last
        state, which picks the equilibrium the run settled in): used as
        given, only put back onto the surfaces to round-off (an equilibrium
        given so is returned unchanged). Default: the closed form, or the
        uniform approximation, laid onto the surfaces.
    tol : float
        Convergence tolerance on the largest nodal force imbalance per unit
        weight of a node (and on the length error relative to ``l``).
    mesh : Mesh, optional
        The chain's nodes (a run's mesh, or ``Mesh.from_nodes`` of a file's
        ``s``); default: the mesh of ``case`` (built before freezing it at ``t``).

    Returns
    -------
    StaticSolution
        With ``method = "discrete"``; on surfaces ``surface_reaction`` holds
        the multipliers ``nu`` (N, per node and surface) and
        ``extra["surface_contact"]`` which nodes touch which surface.

    Raises
    ------
    NoEquilibrium
        Newton did not converge (e.g. below the existence threshold, or a
        wire that cannot lie on its surface), or the contact set of a
        unilateral surface cycles.
    CaseError
        More bilateral surfaces than a node has freedom (``surfaces``).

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
    surfaces = surfaces_from_case(case)
    _check_surfaces(case, surfaces)
    chain = Chain.from_case(without_surfaces(case), mesh)  # the surfaces' rows are added here
    lay, dim, N = chain.layout, chain.dim, chain.N
    r, theta = _initial_guess(case, mesh) if start is None else (start[0].copy(), start[1])
    if case.string.compression != "spring" and start is None:  # "slack" or "tension_only": the same statics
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
    free = [i for i in range(N + 1) if not (i in chain.end_nodes and chain.held[chain.end_nodes.index(i)])]
    free = np.array(free)
    free_mask = np.zeros(N + 1, bool)
    free_mask[free] = True
    laid = False
    if surfaces and start is None:
        r, laid = _surface_start(case, mesh, surfaces, r, free_mask)
    elif surfaces:
        # a given start (a run's last state) is the basin the caller chose: kept as it is, only its
        # round-off off the surfaces undone; laying it anew would lift a draped chain off its drum
        r = _onto_surfaces(r, surfaces, free_mask)
    for node, end in zip(chain.end_nodes, chain.ends):
        if end.held:
            r[node] = end.point(t)[0]
    if laid and start is None and np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)) < chain.mesh.length:
        return _lengthened(case, r, theta, tol, max_iter, mesh)
    initial = (r.copy(), theta)
    p = lay.per_node
    r_idx = (free[:, None] * p + lay.r.start + np.arange(dim)[None, :]).ravel()
    v_idx = r_idx + dim
    free_flat = (free[:, None] * dim + np.arange(dim)[None, :]).ravel()  # into r.reshape(-1)
    theta_cols = np.arange(N + 1) * p + lay.theta if chain.redistribution else None
    scale = float(np.max(chain.mass)) * (case.gravity.g + chain.stiffness / case.string.length / case.string.density + 1e-300)
    l = case.string.length
    ns = len(surfaces)
    pos = np.full(N + 1, -1)
    pos[free] = np.arange(free.size)
    hessians = np.array([S.hessian for S in surfaces]).reshape(ns, dim, dim)
    unilateral = np.array([S.side == "outside" for S in surfaces], bool)
    # a radius of curvature is 1 / |H| where |grad g| = 1 (the named kinds): a 100 m line over a 1 m drum
    # steps by a share of the drum, not of the line
    curvature = max([float(np.linalg.norm(S.hessian, 2)) for S in surfaces], default=0.0)
    reach = STEP_LIMIT * min(l, 4.0 / curvature if curvature > 0 else np.inf)

    def distances(r: np.ndarray) -> np.ndarray:
        """``g_k(r_i) / |grad g_k(r_i)|`` (the distance to first order), ``(N+1, ns)``."""
        return np.stack([S.value(r) / np.linalg.norm(S.gradient(r), axis=-1) for S in surfaces], axis=1) \
            if ns else np.zeros((N + 1, 0))

    def newton(r: np.ndarray, theta: float, contact: np.ndarray):
        """Newton on the bordered system with the contact pairs ``contact`` (N+1, ns)."""
        nodes_p, surf_p = np.nonzero(contact)
        npairs = nodes_p.size
        base = pos[nodes_p] * dim
        g_rows = (base[:, None] + np.arange(dim)[None, :]).ravel()
        g_cols = np.repeat(np.arange(npairs), dim)
        h_rows = np.broadcast_to(base[:, None, None] + np.arange(dim)[None, :, None], (npairs, dim, dim)).ravel()
        h_cols = np.broadcast_to(base[:, None, None] + np.arange(dim)[None, None, :], (npairs, dim, dim)).ravel()

        def per_pair(r: np.ndarray, what: str) -> np.ndarray:
            """``S_k.value`` or ``S_k.gradient`` at the node of every contact pair."""
            out = np.zeros((npairs, dim) if what == "gradient" else npairs)
            for k, S in enumerate(surfaces):
                on = surf_p == k
                out[on] = getattr(S, what)(r[nodes_p[on]])
            return out

        def gradients(r: np.ndarray) -> np.ndarray:
            return per_pair(r, "gradient")

        def assemble(r: np.ndarray, theta: float, nu: np.ndarray, jacobian: bool = True):
            """The residual and (``jacobian``) its matrix; a line search's trials need only the residual."""
            y, _ = chain.consistent_state(t, r, np.zeros_like(r))
            if chain.redistribution:
                lay.blocks(y)[:, lay.theta] = theta
            res = np.zeros(lay.size)
            chain.residual(t, y, np.zeros(lay.size), res)
            F = res[v_idx]
            if npairs:  # -(F + ext) - sum nu grad g = 0 and g = 0
                B = sp.csr_matrix((gradients(r).ravel(), (g_rows, g_cols)), shape=(F.size, npairs))
                F = np.concatenate([F - B @ nu, per_pair(r, "value")])
            if chain.redistribution:
                F = np.concatenate([F, [chain.length_defect(y)]])
            if not jacobian:
                return F, None
            J = sp.csr_matrix((chain.jacobian_values(t, y, 0.0), (chain._rows, chain._cols)),
                              shape=(lay.size, lay.size))
            A = J[v_idx][:, r_idx]
            top, rows = [A], []
            if npairs:  # the reaction's stiffness -nu H, bordered by the constraint gradients
                H = sp.csr_matrix(((-nu[:, None, None] * hessians[surf_p]).ravel(), (h_rows, h_cols)),
                                  shape=A.shape)
                top = [A + H, -B]
                rows.append([B.T] + [None] * len(top[1:]))
            if chain.redistribution:
                seg = chain.segments(r, np.zeros_like(r), theta)
                Gl = length_gradient(seg.e)[free].ravel()
                dtheta = np.asarray(J[v_idx][:, theta_cols].sum(axis=1)).ravel()
                top.append(sp.csr_matrix(dtheta[:, None]))
                for row in rows:
                    row.append(None)
                rows.append([sp.csr_matrix(Gl[None, :])] + [None] * (len(top) - 1))
            A = sp.bmat([top] + rows, format="csc") if len(top) > 1 else A
            return F, A.tocsc()

        def measure(F: np.ndarray, r: np.ndarray) -> float:
            m = np.max(np.abs(F[: v_idx.size])) / scale if v_idx.size else 0.0
            if npairs:  # a distance: |grad g| is 1 on the named kinds (and scales a quadric's g)
                G = np.linalg.norm(gradients(r), axis=1)
                m = max(m, float(np.max(np.abs(F[v_idx.size: v_idx.size + npairs]) / G)) / l)
            if chain.redistribution:
                m = max(m, abs(F[-1]) / chain.length)
            return m

        nu = np.zeros(npairs)
        if npairs:  # the reactions that balance the start's net force (least squares per node)
            res = np.zeros(lay.size)
            y, _ = chain.consistent_state(t, r, np.zeros_like(r))
            if chain.redistribution:
                lay.blocks(y)[:, lay.theta] = theta
            chain.residual(t, y, np.zeros(lay.size), res)
            net = res[v_idx].reshape(-1, dim)  # -(F + ext) of the free nodes
            G = gradients(r)
            single = np.bincount(nodes_p, minlength=N + 1)[nodes_p] == 1
            nu[single] = np.einsum("pi,pi->p", G[single], net[pos[nodes_p[single]]]) / np.einsum(
                "pi,pi->p", G[single], G[single])
            for i in np.unique(nodes_p[~single]):  # a node on two surfaces
                at = np.flatnonzero(nodes_p == i)
                nu[at] = np.linalg.lstsq(G[at].T, net[pos[i]], rcond=None)[0]
        F, A = assemble(r, theta, nu)
        err = measure(F, r)
        stalled = False
        nr = r_idx.size
        for _ in range(max_iter):
            if err < tol:
                break
            step = _newton_step(A, F)
            if step is None:  # a singular bordered matrix (e.g. slack segments off gravity): no Newton step
                stalled = True
                break
            lam = 1.0
            if ns:  # on a surface a full step can slide nodes around it into another basin: a trust radius
                lam = min(1.0, reach / max(float(np.max(np.abs(step[:nr]))), 1e-300))
            while lam > 1e-6:
                r_try = r.copy()
                r_try.reshape(-1)[free_flat] += lam * step[:nr]
                nu_try = nu + lam * step[nr: nr + npairs]
                th_try = theta + lam * step[-1] if chain.redistribution else 0.0
                F_try, _ = assemble(r_try, th_try, nu_try, jacobian=False)
                e_try = measure(F_try, r_try)
                if np.isfinite(e_try) and e_try < err * (1 - 1e-4 * lam) or e_try < tol:
                    # crawling at the round-off floor (no quadratic decrease left): stalled, converged
                    crawling = ROUNDOFF_LIMIT > err and e_try > 0.5 * err
                    r, theta, nu, err = r_try, th_try, nu_try, e_try
                    F, A = assemble(r, theta, nu)
                    break
                lam *= 0.5
            else:
                stalled = True
                break
            if crawling and err >= tol:
                stalled = True
                break
        out = np.zeros((N + 1, ns))
        out[nodes_p, surf_p] = nu
        return r, theta, out, err, stalled

    contact = free_mask[:, None] & ((~unilateral)[None, :] | (distances(r) <= 1e-9 * l))
    seen = set()
    for _ in range(MAX_CONTACT_ROUNDS):
        r, theta, nu, err, stalled = newton(r, theta, contact)
        converged = err < tol or (stalled and err < ROUNDOFF_LIMIT)
        if not converged or not unilateral.any():
            break
        # the active set of the unilateral surfaces: pulling nodes leave, penetrating ones join
        seen.add(contact.tobytes())
        leave = contact & unilateral[None, :] & (nu < -10 * tol * scale)
        join = ~contact & free_mask[:, None] & unilateral[None, :] & (distances(r) < -10 * tol * l)
        if not (leave.any() or join.any()):
            break
        update = (contact & ~leave) | join
        if update.tobytes() in seen:  # batches cycle: one node at a time, the most pulling or the deepest first
            update = contact.copy()
            if leave.any():
                update[np.unravel_index(np.argmin(np.where(leave, nu, np.inf)), nu.shape)] = False
            else:
                update[np.unravel_index(np.argmin(np.where(join, distances(r), np.inf)), nu.shape)] = True
            if update.tobytes() in seen:
                raise NoEquilibrium("discrete static solve: the contact set of the unilateral surfaces (side = "
                                    "'outside') cycles; no complementary equilibrium was found")
        join = update & ~contact
        contact = update
        for k, S in enumerate(surfaces):
            if join[:, k].any():
                r[join[:, k]] = S.project(r[join[:, k]])
    else:
        raise NoEquilibrium(f"discrete static solve: the contact set of the unilateral surfaces (side = 'outside') "
                            f"did not settle in {MAX_CONTACT_ROUNDS} rounds")
    # At large N the floating-point imbalance of the exact equilibrium is itself above tol
    # (~1e-10 at N = 1600): a Newton that can no longer reduce a tiny imbalance has converged.
    if not (err < tol or (stalled and err < ROUNDOFF_LIMIT)) and start is None and case.masses:
        # Newton from a start without the point masses can stall far from the answer (a heavy clump on a
        # stiff line): add them in steps, each solve starting from the last
        r, theta = initial
        try:
            for fraction in np.linspace(0.1, 1.0, 10):
                step = case.updated(masses=[dict(m.model_dump(), mass=fraction * m.mass, volume=fraction * m.volume)
                                            for m in case.masses])
                sol = discrete_static(step, tol=tol, max_iter=max_iter, mesh=mesh, start=(r, theta))
                r, theta = sol.position, sol.theta
            return sol
        except NoEquilibrium:
            pass
    if not (err < tol or (stalled and err < ROUNDOFF_LIMIT)):
        where = " on its surfaces" if surfaces else ""
        raise NoEquilibrium(
            f"discrete static solve did not converge (force imbalance {err:.3g} > {tol:.1g}); "
            f"no smooth equilibrium of the discrete chain{where} was found from "
            f"{'the given start' if start is not None else 'the closed-form start'}"
        )
    y, _ = chain.consistent_state(t, r, np.zeros_like(r))
    if chain.redistribution:
        lay.blocks(y)[:, lay.theta] = theta
    diag = chain.diagnostics(t, y)
    seg_stretch = diag["segment_stretch"]
    if np.any(seg_stretch <= 0):
        raise NoEquilibrium("discrete static solve: a segment has non-positive stretch")
    # the check guards against wrong answers, not the last digit of the Newton test: a margin of 10
    _verify(chain, t, y, r, diag, 10 * (max(tol, ROUNDOFF_LIMIT) if stalled else tol), scale, surfaces, nu, contact)
    extra = {key: value for term in chain.terms for key, value in term.outputs(t, r).items()}
    if surfaces:
        extra["surface_contact"] = contact
        extra.update(reaction_outputs(surfaces, r, nu, contact))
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
        extra=extra,
        surface_reaction=nu if surfaces else None,
    )
