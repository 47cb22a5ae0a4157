"""Statics and modes of strings constrained to surfaces (``[[surfaces]]``), both models.

Independent truths: an elastic catenary written here in the plane's frame,
the tension law along a frictionless contact (``dT = w dz / stretch``), the
chain's own force balance recomputed without the surface, a scipy
constrained minimisation of the discrete energy written from the law, the
string's and the Jacobi equation's frequencies on a plane and a sphere.
"""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

import catenaria as cat
from catenaria.cli import main
from catenaria.discretisation.chain import Chain
from catenaria.discretisation.static_solve import without_surfaces
from catenaria.errors import CaseError, NoEquilibrium
from catenaria.physics.surfaces import surfaces_from_case

ENDS3 = {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0, 0.0]}}
PLANE = {"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 1.0]}
# each holds the ends (0, 0, 0) and (0.8, 0, 0); the curved ones have them off the top and bottom, so that a
# slack string sags down the surface to one minimum (a string hanging below a sphere's bottom would be
# compressed along the meridian, an equilibrium but a saddle of the energy: buckled sideways is lower)
SURFACES3 = [
    PLANE,
    {"kind": "sphere", "centre": [0.4, 0.3, 0.0], "radius": 0.5},
    {"kind": "cylinder", "point": [0.0, 0.3, 0.0], "axis": [2.0, 0.0, 0.0], "radius": 0.3},
    # an ellipsoid ((x - 0.4)^2 + (y - 0.3)^2) / 0.25 + z^2 / 0.09 = 1
    {"kind": "quadric", "matrix": [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 1.0 / 0.09]],
     "vector": [-3.2, -2.4, 0.0], "constant": 0.0},
]


def _order(h, err):
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _plane_case(model, N, SE=20.0):
    return cat.load_case({"string": {"stiffness": SE, "model": model}, "ends": ENDS3, "mesh": {"segments": N},
                          "surfaces": [PLANE]})


def test_plane_closed_form_is_the_catenary_of_the_plane():
    """Elastic catenary in the plane's frame (X along the chord, Z up the slope) under g' = g |P e_z|."""
    case = _plane_case("elastic", 40)
    sol = cat.solve_static(case)
    assert sol.method == "closed_form"
    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    ex = np.array([1.0, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0]) - n[2] * n  # the in-plane part of e_z
    w = case.string.density * case.gravity.g * np.linalg.norm(up)
    ez = up / np.linalg.norm(up)
    SE, l, D = case.string.stiffness, case.string.length, 0.8
    s = sol.s
    V0 = -0.5 * w * l  # symmetric: the vertical force at a is half the in-plane weight

    def X(s, H):
        return H * s / SE + H / w * (np.arcsinh((V0 + w * s) / H) - np.arcsinh(V0 / H))

    H = brentq(lambda H: X(l, H) - D, 1e-6, 1e3, xtol=1e-15)
    Z = (V0 * s + 0.5 * w * s * s) / SE + (np.hypot(H, V0 + w * s) - np.hypot(H, V0)) / w
    assert np.max(np.abs(sol.position @ ex - X(s, H))) < 1e-10
    assert np.max(np.abs(sol.position @ ez - Z)) < 1e-10
    assert np.max(np.abs(sol.position @ n)) < 1e-12
    # the plane carries the normal part of the weight: lam g (e_z.n) per unit rest length
    share = np.r_[0.0, np.full(len(s) - 2, l / 40), 0.0]
    assert np.allclose(sol.surface_reaction[:, 0], case.gravity.g * n[2] * share, atol=1e-14)


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_plane_discrete_statics_converge_to_the_closed_form(model):
    hs, errs = [], []
    for N in (20, 40, 80):
        case = _plane_case(model, N)
        d, c = cat.discrete_static(case), cat.solve_static(case)
        errs.append(np.max(np.abs(d.position - c.position)))
        hs.append(1.0 / N)
        n = surfaces_from_case(case)[0].b
        assert np.max(np.abs(d.position @ n)) < 1e-10
        # the reaction of the plane on each node is the normal part of its weight (nothing else is normal)
        chain = Chain.from_case(without_surfaces(case))
        assert np.allclose(d.surface_reaction[1:-1, 0], chain.mass[1:-1] * case.gravity.g * n[2], rtol=1e-9)
    assert _order(hs, errs) > 1.8


def test_threshold_on_a_plane_is_the_in_plane_catenary_threshold():
    wire = cat.load_case({"string": {"model": "redistribution"}, "ends": ENDS3, "surfaces": [PLANE]})
    tilted = cat.load_case({"string": {"model": "redistribution"}, "ends": ENDS3,
                            "gravity": {"g": 1.0 / np.sqrt(2.0)}})
    assert abs(cat.threshold(wire) - cat.threshold(tilted)) < 1e-6 * cat.threshold(tilted)


# ---------------------------------------------------------------- a drum
def _drum(N, model, SE=100.0):
    """A slack chain (5 % longer than the taut wrap) between supports beside and below a drum of radius 1."""
    R, end = 1.0, np.array([1.5, -0.5])
    d = np.linalg.norm(end)
    tangent = np.arctan2(end[1], end[0]) + np.arccos(R / d)  # angle of the tangent points
    path = 2 * np.sqrt(d * d - R * R) + 2 * (np.pi / 2 - tangent) * R  # the taut wrap, end to end
    return cat.load_case({
        "string": {"stiffness": SE, "length": 1.05 * path, "model": model},
        "ends": {"a": {"kind": "fixed", "position": [-1.5, -0.5]}, "b": {"kind": "fixed", "position": [1.5, -0.5]}},
        "mesh": {"segments": N},
        "surfaces": [{"kind": "cylinder", "point": [0.0, 0.0], "axis": [0.0, 1.0, 0.0], "radius": R,
                      "side": "outside"}]})


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_drum_tension_changes_by_the_weight_of_the_height(model):
    """On a frictionless drum and along the free spans ``stretch dT = w dz``.

    With ``stretch = 1 + Theta + T / SE``: ``T (1 + Theta) + T^2 / 2 SE - w z`` is constant along the line.
    """
    hs, spreads = [], []
    for N in (20, 40, 80, 160):
        case = _drum(N, model)
        with pytest.raises(CaseError, match="surfaces"):
            cat.solve_static(case)  # a cylinder: no closed form
        sol = cat.discrete_static(case)
        nu, contact = sol.surface_reaction[:, 0], sol.extra["surface_contact"][:, 0]
        assert 0 < contact.sum() < N - 1  # part on the drum, part in free spans
        assert np.all(nu[contact] > 0)  # the drum pushes
        assert np.all(nu[~contact] == 0.0)
        off = surfaces_from_case(case)[0].value(sol.position)
        assert np.all(off[~contact][1:-1] > 0) and np.max(np.abs(off[contact])) < 1e-10
        assert np.all(sol.segment_tension > 0)  # hanging, not a compressed equilibrium of the springs
        T, SE, w = sol.segment_tension, case.string.stiffness, case.weight_per_length
        z = 0.5 * (sol.position[1:, 1] + sol.position[:-1, 1])
        Q = T * (1 + sol.theta) + T * T / (2 * SE) - w * z
        spreads.append(np.ptp(Q))
        hs.append(1.0 / N)
    assert _order(hs, spreads) > 1.8


# ------------------------------------------------------ every surface kind
def _energy_minimum(case, sol):
    """scipy SLSQP on the discrete energy written from the law, nodes on the surface, from a perturbed start."""
    S = surfaces_from_case(case)[0]
    r0 = sol.position
    N = len(r0) - 1
    h = case.string.length / N
    m = np.full(N + 1, case.string.density * h)
    m[[0, -1]] *= 0.5
    SE, g = case.string.stiffness, case.gravity.g
    redis = case.string.model == "redistribution"
    ends = r0[[0, -1]]

    def nodes(x):
        return np.vstack([ends[0], x.reshape(N - 1, 3), ends[1]])

    def energy(x):
        r = nodes(x)
        d = np.diff(r, axis=0)
        L = np.linalg.norm(d, axis=1)
        E = float(np.sum(0.5 * SE * h * (L / h - 1) ** 2) + np.sum(m * g * r[:, 2]))
        f = (SE * (L / h - 1) / L)[:, None] * d  # dE/dd_j
        grad = np.zeros_like(r)
        grad[1:] += f
        grad[:-1] -= f
        grad[:, 2] += m * g
        return E, grad[1:-1].ravel()

    def on_surface_jac(x):
        G = S.gradient(nodes(x)[1:-1])
        J = np.zeros((N - 1, 3 * (N - 1)))
        for i in range(N - 1):
            J[i, 3 * i: 3 * i + 3] = G[i]
        return J

    def length_jac(x):
        d = np.diff(nodes(x), axis=0)
        e = d / np.linalg.norm(d, axis=1)[:, None]
        return (e[:-1] - e[1:]).ravel()

    cons = [{"type": "eq", "fun": lambda x: S.value(nodes(x)[1:-1]), "jac": on_surface_jac}]
    if redis:
        cons.append({"type": "eq", "fun": lambda x: np.sum(np.linalg.norm(np.diff(nodes(x), axis=0), axis=1))
                     - case.string.length, "jac": length_jac})
    x0 = r0[1:-1].ravel() + 0.01 * np.random.default_rng(3).standard_normal(3 * (N - 1))
    res = minimize(energy, x0, jac=True, method="SLSQP", constraints=cons, options={"ftol": 1e-14, "maxiter": 1000})
    assert res.success, res.message
    return nodes(res.x)


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("spec", SURFACES3, ids=lambda s: s["kind"])
def test_every_surface_kind(spec, model):
    case = cat.load_case({"string": {"stiffness": 50.0, "model": model},
                          "ends": ENDS3, "mesh": {"segments": 12}, "surfaces": [spec]})
    sol = cat.discrete_static(case)
    S = surfaces_from_case(case)[0]
    r = sol.position
    assert np.max(np.abs(S.value(r) / np.linalg.norm(S.gradient(r), axis=1))) < 1e-10
    # the multipliers are the normal reactions: nu grad g = -(the chain's net force without the surface)
    chain = Chain.from_case(without_surfaces(case))
    zero = np.zeros_like(r)
    net = chain.internal_forces(chain.segments(r, zero, sol.theta)) + chain.external_forces(0.0, r, zero)
    reaction = sol.surface_reaction[:, :1] * S.gradient(r)
    assert np.max(np.abs(reaction[1:-1] + net[1:-1])) < 1e-9 * case.weight_per_length
    assert np.all(sol.surface_reaction[[0, -1]] == 0.0)
    # the static state minimises the discrete energy on the surface
    assert np.max(np.abs(_energy_minimum(case, sol) - r)) < 1e-6


# ------------------------------------------------------------------ modes
def test_modes_of_a_taut_string_on_a_plane():
    """In-surface transverse modes ``n pi / L sqrt(T / rho)``; nothing moves off the plane."""
    n = np.array([0.0, 0.6, 0.8])
    SE, l, L = 10.0, 0.9, 1.0
    T, rho = SE * (L / l - 1), l / L  # tension and mass per stretched length (density 1)
    exact = np.pi * np.arange(1, 4) / L * np.sqrt(T / rho)
    hs, errs = [], []
    for N in (10, 20, 40):
        case = cat.load_case({"string": {"stiffness": SE, "length": l}, "gravity": {"g": 0.0},
                              "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]},
                                       "b": {"kind": "fixed", "position": [L, 0.0, 0.0]}},
                              "mesh": {"segments": N}, "surfaces": [{"kind": "plane", "point": [0, 0, 0],
                                                                     "normal": list(n)}]})
        ds = cat.modes(case, count=3)
        shape = np.stack([ds[f"shape_{c}"].values for c in "xyz"], axis=-1)
        assert np.max(np.abs(shape @ n)) < 1e-10 * np.max(np.abs(shape))
        assert np.max(np.abs(shape[..., 0])) < 1e-10 * np.max(np.abs(shape))  # transverse, not axial
        errs.append(np.max(np.abs(ds.angular_frequency.values / exact - 1)))
        hs.append(1.0 / N)
    assert errs[-1] < 5e-3 and _order(hs, errs) > 1.8


def test_modes_along_a_great_circle_follow_the_jacobi_equation():
    """Transverse on-sphere modes: ``omega^2 = (T / rho) ((n pi / L)^2 - 1 / R^2)`` (geodesic deviation).

    The elastic string only: a redistribution wire holds its length, and one no longer than the geodesic
    cannot lie on the sphere, one longer is slack (no taut great circle).
    """
    R, alpha, SE = 1.0, 1.0, 10.0
    L = 2 * alpha * R
    ends = {"a": {"kind": "fixed", "position": [-R * np.sin(alpha), 0.0, R * np.cos(alpha)]},
            "b": {"kind": "fixed", "position": [R * np.sin(alpha), 0.0, R * np.cos(alpha)]}}
    hs, errs = [], []
    for N in (10, 20, 40):
        case = cat.load_case({"string": {"stiffness": SE, "length": 0.9 * L}, "gravity": {"g": 0.0},
                              "ends": ends, "mesh": {"segments": N},
                              "surfaces": [{"kind": "sphere", "centre": [0.0, 0.0, 0.0], "radius": R}]})
        ds = cat.modes(case, count=6)
        T = SE * (L / (0.9 * L) - 1)  # the tension of the stretched geodesic
        exact = np.sqrt(T / (0.9) * ((np.pi * np.arange(1, 4) / L) ** 2 - 1 / R**2))
        y = ds.shape_y.values
        transverse = np.flatnonzero(np.sum(y * y, axis=1) > 0.5 * np.sum(
            sum(ds[f"shape_{c}"].values ** 2 for c in "xyz"), axis=1))[:3]
        errs.append(np.max(np.abs(ds.angular_frequency.values[transverse] / exact - 1)))
        hs.append(1.0 / N)
    assert errs[-1] < 5e-3 and _order(hs, errs) > 1.8


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_modes_on_an_inclined_plane_are_the_in_plane_modes_under_the_tilted_gravity(model):
    """The 3-D chain on the plane moves as the 2-D chain in the plane under ``g' = g |P e_z|``."""
    on_plane = cat.load_case({"string": {"stiffness": 20.0, "model": model}, "ends": ENDS3, "mesh": {"segments": 30},
                              "surfaces": [PLANE]})
    in_plane = cat.load_case({"string": {"stiffness": 20.0, "model": model}, "gravity": {"g": 1.0 / np.sqrt(2.0)},
                              "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                                       "b": {"kind": "fixed", "position": [0.8, 0.0]}}, "mesh": {"segments": 30}})
    w3 = cat.modes(on_plane, count=5).angular_frequency.values
    w2 = cat.modes(in_plane, count=5).angular_frequency.values
    assert np.allclose(w3, w2, rtol=1e-8)


# -------------------------------------------------------------- bad input
def test_too_many_bilateral_surfaces_is_a_one_line_error(tmp_path):
    planes = [{"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": v} for v in ([0, 0, 1], [0, 1, 0], [1, 1, 0])]
    ends = {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]}, "b": {"kind": "free"}}
    case = cat.load_case({"ends": ends, "surfaces": planes})
    with pytest.raises(CaseError, match=r"^surfaces: .*no freedom") as err:
        cat.discrete_static(case)
    assert "\n" not in str(err.value)
    path = tmp_path / "c.toml"
    path.write_text(case.to_toml())
    assert main(["statics", str(path), "-o", str(tmp_path / "s.nc")]) == 2


def test_no_equilibrium_on_a_surface_exits_3(tmp_path):
    """A wire shorter than the great-circle arc between its supports cannot lie on the sphere."""
    a = 0.6  # the supports at +-a on a great circle: chord 2 sin a = 1.13 < length 1.15 < arc 2 a = 1.2
    case = cat.load_case({"string": {"model": "redistribution", "stiffness": 50.0, "length": 1.15},
                          "ends": {"a": {"kind": "fixed", "position": [-np.sin(a), 0.0, np.cos(a)]},
                                   "b": {"kind": "fixed", "position": [np.sin(a), 0.0, np.cos(a)]}},
                          "mesh": {"segments": 12}, "surfaces": [{"kind": "sphere", "centre": [0.0, 0.0, 0.0],
                                                                  "radius": 1.0}]})
    with pytest.raises(NoEquilibrium):
        cat.discrete_static(case)
    path = tmp_path / "c.toml"
    path.write_text(case.to_toml())
    assert main(["statics", str(path), "-o", str(tmp_path / "s.nc")]) == 3
    assert main(["threshold", str(path)]) == 2  # a sphere: no closed form, named


def test_cli_statics_and_modes_on_a_surface(tmp_path):
    case = cat.load_case({"string": {"stiffness": 50.0}, "ends": ENDS3, "mesh": {"segments": 12},
                          "surfaces": [SURFACES3[1]]})
    path = tmp_path / "c.toml"
    path.write_text(case.to_toml())
    assert main(["statics", str(path), "-o", str(tmp_path / "s.nc")]) == 0
    with cat.open_output(tmp_path / "s.nc") as ds:
        r = np.stack([ds[c].values for c in "xyz"], axis=1)
    assert np.max(np.abs(surfaces_from_case(case)[0].value(r))) < 1e-10
    assert main(["modes", str(path), "--count", "3", "-o", str(tmp_path / "m.nc")]) == 0


@pytest.mark.parametrize("spec", [PLANE, SURFACES3[1]], ids=["plane", "sphere"])
def test_the_static_limit_of_a_run_on_a_surface(spec, tmp_path):
    """What `compare` and `report` compare a run with: the closed form on a plane, else the discrete statics."""
    import xarray as xr

    from catenaria.analysis import static_limit

    case = cat.load_case({"string": {"stiffness": 50.0}, "ends": ENDS3, "mesh": {"segments": 12}, "surfaces": [spec]})
    ds = xr.Dataset(coords={"s": np.linspace(0.0, 1.0, 13), "time": [0.0]}, attrs={"case": case.to_toml()})
    closed, discrete = static_limit(ds, "closed_form"), static_limit(ds, "discrete")
    assert closed.method == ("closed_form" if spec["kind"] == "plane" else "discrete")
    assert discrete.method == "discrete"
    S = surfaces_from_case(case)[0]
    for sol in (closed, discrete):
        assert np.max(np.abs(S.value(sol.position))) < 1e-10
    path = tmp_path / "c.toml"
    path.write_text(case.to_toml())
    assert main(["statics", str(path), "-o", str(tmp_path / "s.nc")]) == 0


def test_unilateral_plane_the_string_lifts_off_or_lies_on():
    """Gravity away from a unilateral plane: the free catenary, no reaction; into a level one: no in-plane load."""
    ends2 = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}}
    under = {"kind": "plane", "point": [0.0, 0.0], "normal": [0.0, -1.0], "side": "outside"}  # outside = below
    for N in (20, 40):
        case = cat.load_case({"string": {"stiffness": 20.0}, "ends": ends2, "mesh": {"segments": N},
                              "surfaces": [under]})
        free = cat.solve_static(case.updated(surfaces=[]))
        closed, discrete = cat.solve_static(case), cat.discrete_static(case)
        assert np.array_equal(closed.position, free.position)
        assert np.all(closed.surface_reaction == 0) and np.all(discrete.surface_reaction == 0)
        assert not discrete.extra["surface_contact"].any()
        assert np.max(np.abs(discrete.position - cat.discrete_static(case.updated(surfaces=[])).position)) < 1e-12
    level = cat.load_case({"ends": ends2, "surfaces": [dict(under, normal=[0.0, 1.0])]})
    with pytest.raises(CaseError, match=r"^surfaces\[0\]: .*in-plane") as err:
        cat.solve_static(level)
    assert "\n" not in str(err.value)


def test_damped_modes_on_a_sphere_decay_at_half_the_drag_rate():
    """Mass-proportional drag ``c``: every mode's ``lambda = -c/2 +- i sqrt(omega^2 - c^2/4)``, on the surface too."""
    R, a, c = 1.0, 1.0, 0.4
    case = cat.load_case({"string": {"stiffness": 10.0, "length": 1.8}, "gravity": {"g": 0.0},
                          "ends": {"a": {"kind": "fixed", "position": [-np.sin(a), 0.0, np.cos(a)]},
                                   "b": {"kind": "fixed", "position": [np.sin(a), 0.0, np.cos(a)]}},
                          "damping": {"drag": c, "internal": 0.0, "transverse": 0.0}, "mesh": {"segments": 20},
                          "surfaces": [{"kind": "sphere", "centre": [0.0, 0.0, 0.0], "radius": R}]})
    ds = cat.modes(case, count=4)
    w = ds.angular_frequency.values
    assert np.allclose(ds.decay_rate.values, c / 2, rtol=1e-8)
    assert np.allclose(ds.damped_angular_frequency.values, np.sqrt(w**2 - c**2 / 4), rtol=1e-8)


def test_a_string_on_two_surfaces_lies_on_their_intersection():
    """A sphere cut by a level plane: a circle. The plane carries the weight, the sphere the tension's pull.

    Taut along the circle (shorter than the arc), every node is pulled to the centre by
    ``2 T sin(delta / 2)``, ``delta`` the angle between neighbours. (Not the redistribution wire: on a
    curve between fixed ends its length fixes the polygon and leaves its tension undetermined.)
    """
    a, N = 1.2, 24
    ends = {"a": {"kind": "fixed", "position": [np.cos(a), -np.sin(a), 0.0]},
            "b": {"kind": "fixed", "position": [np.cos(a), np.sin(a), 0.0]}}
    case = cat.load_case({"string": {"stiffness": 30.0, "length": 2 * a * 0.95}, "ends": ends,
                          "mesh": {"segments": N},
                          "surfaces": [{"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]},
                                       {"kind": "sphere", "centre": [0.0, 0.0, 0.0], "radius": 1.0}]})
    sol = cat.discrete_static(case)
    r = sol.position
    assert np.max(np.abs(r[:, 2])) < 1e-10 and np.max(np.abs(np.linalg.norm(r, axis=1) - 1)) < 1e-10
    delta = np.diff(np.unwrap(np.arctan2(r[:, 1], r[:, 0])))
    assert np.allclose(delta, delta[0], rtol=1e-9)  # evenly spaced: uniform tension
    m = Chain.from_case(without_surfaces(case)).mass
    nu = sol.surface_reaction
    assert np.allclose(nu[1:-1, 0], m[1:-1] * case.gravity.g, rtol=1e-9)
    assert np.allclose(nu[1:-1, 1], 2 * sol.segment_tension[0] * np.sin(delta[0] / 2), rtol=1e-8)


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_drum_statics_mean_the_same_from_a_millimetre_to_a_hundred_metres(model):
    """All lengths times k and SE times k (the same w l / SE): the same shape in units of k."""
    base = _drum(40, model).to_dict()
    base.pop("initial", None)
    shapes = []
    for k in (1e-3, 1.0, 100.0):
        data = {**base, "string": dict(base["string"], length=base["string"]["length"] * k,
                                       stiffness=base["string"]["stiffness"] * k),
                "ends": {e: dict(base["ends"][e], position=[x * k for x in base["ends"][e]["position"]])
                         for e in ("a", "b")},
                "surfaces": [dict(base["surfaces"][0], radius=k)]}
        shapes.append(cat.discrete_static(cat.load_case(data)).position / k)
    assert np.max(np.abs(shapes[0] - shapes[1])) < 1e-9 and np.max(np.abs(shapes[2] - shapes[1])) < 1e-9
