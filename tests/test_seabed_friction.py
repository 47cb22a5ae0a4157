"""The seabed's axial and transverse friction: the chain's Jacobian with it, and slides and holds against closed forms.

Independent truths: a straight line on a flat seabed pulled along its axis by an end force ``F`` slides with
``(F - mu_A W) / M`` (pulled across it by a uniform load ``A`` per mass, which keeps it straight, with
``A - mu_T g``); below each threshold it holds, creeping at the regularised law's ``v_s r / sqrt(1 - r^2)``
(``r`` the applied over the limiting force); on a 30 deg slope a line along the fall line slides at
``g (sin a - mu_A cos a)``, one lying across it at ``g (sin a - mu_T cos a)``; the energy balance closes.
"""

import math

import numpy as np
import pytest

import catenaria as cat
from catenaria import analysis
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain
from catenaria.physics.seabed import STICK, SeabedFriction

from test_chain import _random_state
from test_terms import _assert_compiled_equals_numpy, _jacobian_error

G = 9.81


def _chain_case(dim, model, kind_b="free", mu=(0.5, 0.2)):
    """A line whose random states lie partly below a tilted seabed, the held end a moving on it."""
    normal = [-0.6, 0.1, 1.0][-dim:] if dim == 3 else [-0.6, 1.0]
    end_b = {"kind": kind_b} if kind_b == "free" else {"kind": "spring", "position": [0.5] + [0.0] * (dim - 2) + [0.4],
                                                       "stiffness": 3.0}
    return cat.load_case({
        "string": {"model": model, "stiffness": 2.0},
        "mesh": {"segments": 7},
        "gravity": {"g": 1.0},
        "seabed": {"point": [0.0] * (dim - 1) + [-0.01], "normal": normal, "friction": mu[0],
                   "axial_friction": mu[1], "stiffness": 40.0, "damping": 0.5, "stick_speed": 0.4},
        "damping": {"drag": 0.7, "internal": 0.3, "transverse": 0.1},
        "ends": {"a": {"kind": "fixed", "position": [0.0] * dim,
                       "motion": {"type": "sine", "amplitude": [0.1] * dim, "frequency": 0.3}},
                 "b": end_b},
    })


CHAIN = [(3, "elastic", "free"), (3, "redistribution", "spring"), (2, "elastic", "spring"), (3, "elastic", "spring")]


def _pressed(chain, rng):
    """A random state with the held end a's node pressed into the seabed (its reaction then carries friction)."""
    y = _random_state(chain, rng)
    chain.layout.blocks(y)[0, chain.layout.r.start + chain.dim - 1] -= 0.1
    r, v = chain.unpack(y)[:2]
    term = next(t for t in chain.terms if isinstance(t, SeabedFriction))
    assert np.abs(term.loads(1.3, r, v).force[0]).max() > 1e-3  # the moving held end slides on the seabed
    if chain.dim == 3:  # and its force moves with its neighbour (the axis)
        assert np.abs(term.neighbour_loads(1.3, r, v).force_rp[0]).max() > 1e-3
    return y


@pytest.mark.parametrize("dim,model,kind_b", CHAIN)
def test_chain_with_anisotropic_friction_jacobian_matches_finite_differences(dim, model, kind_b):
    case = _chain_case(dim, model, kind_b)
    for kernels_ in ("numpy", "compiled"):
        chain = Chain.from_case(case.updated({"run.kernels": kernels_}))
        assert _jacobian_error(chain, 11, _pressed) < 1e-6


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("dim,model,kind_b", CHAIN)
def test_chain_with_anisotropic_friction_compiled_matches_numpy(dim, model, kind_b):
    _assert_compiled_equals_numpy(_chain_case(dim, model, kind_b), 11, _pressed)


def test_frictionless_seabed_has_no_friction_term_and_axial_defaults_to_friction():
    base = _chain_case(3, "elastic")
    data = base.to_dict()
    data["seabed"].pop("axial_friction")
    data["seabed"]["friction"] = 0.0
    assert not any(isinstance(t, SeabedFriction) for t in Chain.from_case(cat.load_case(data)).terms)
    data["seabed"]["friction"] = 0.3
    term = next(t for t in Chain.from_case(cat.load_case(data)).terms if isinstance(t, SeabedFriction))
    assert term.mu_a == term.mu_t == 0.3
    data["seabed"].update(friction=0.0, axial_friction=0.4)  # friction along the line only
    term = next(t for t in Chain.from_case(cat.load_case(data)).terms if isinstance(t, SeabedFriction))
    assert (term.mu_t, term.mu_a) == (0.0, 0.4)


def test_bad_axial_friction_is_a_one_line_error_naming_the_field():
    data = _chain_case(3, "elastic").to_dict()
    data["seabed"]["axial_friction"] = -0.2
    with pytest.raises(cat.CaseError) as err:
        cat.load_case(data)
    assert "seabed.axial_friction" in str(err.value) and "\n" not in str(err.value).strip()


# ------------------------------------------------------------------ slides and holds (3D)
def _flat(mu_t, mu_a, pull, axial, t_end=1.0, N=16):
    """A 1 m line (1 kg/m) lying straight along x on the seabed z = 0, pulled by ``pull``: along x by a force at
    end b (N), or across (along y) by a uniform load per mass (m s-2), which keeps it straight."""
    # end a holds the line's start for the initial shape and lets go at once
    ends = {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0], "release_time": 1e-6},
            "b": {"kind": "force", "force": [pull, 0.0, 0.0]} if axial else {"kind": "free"}}
    data = {
        "string": {"length": 1.0, "density": 1.0, "stiffness": 1e3},
        "gravity": {"g": G},
        "seabed": {"depth": 0.0, "friction": mu_t, "axial_friction": mu_a},
        "ends": ends,
        "mesh": {"segments": N},
        "damping": {"drag": 0.0},
        "initial": {"shape": "straight", "direction": [1.0, 0.0, 0.0]},
        "run": {"t_end": t_end, "output_interval": 0.05},
    }
    if not axial:
        data["fields"] = [{"kind": "uniform", "force": [0.0, pull, 0.0]}]
    return cat.load_case(data)


def _motion(case, direction):
    ds = cat.simulate(case, None, progress=False).dataset()
    along = sum(ds[c] * d for c, d in zip(("x", "y", "z"), direction)).mean("s").values
    t = ds.time.values
    sel = t >= 0.3  # after the line has sunk to its penalty depth
    return np.polyfit(t[sel], along[sel], 2), ds


@pytest.mark.slow
@pytest.mark.parametrize("axial", [True, False], ids=["axial", "transverse"])
def test_a_line_on_a_flat_seabed_slides_with_its_own_coefficient(axial):
    mu_t, mu_a = 0.6, 0.2  # a line slides more easily along itself
    W, M = G, 1.0
    if axial:  # F = 4 N: above mu_A W = 1.96 N, below mu_T W = 5.9 N
        pull, expected = 4.0, (4.0 - mu_a * W) / M
    else:  # A = 7 m s-2 per mass: above mu_T g = 5.9
        pull, expected = 7.0, 7.0 - mu_t * G
    (c2, _, _), ds = _motion(_flat(mu_t, mu_a, pull, axial), [1.0, 0.0, 0.0] if axial else [0.0, 1.0, 0.0])
    assert 2 * c2 == pytest.approx(expected, rel=1e-3)  # the issue asks 1 %; observed < 1e-4
    # the line slides straight: no motion across its pull
    other = ds.y if axial else ds.x
    assert float(np.abs(other - other.isel(time=0)).max()) < 1e-5
    assert float(analysis.energy_budget(ds).attrs["max_relative_balance_error"]) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("axial", [True, False], ids=["axial", "transverse"])
def test_below_its_threshold_a_line_holds_creeping_within_the_stick_band(axial):
    # the held direction has the larger coefficient: 80 % of its limit would slide on the other one
    mu_t, mu_a = (0.2, 0.6) if axial else (0.6, 0.2)
    pull = 0.8 * (mu_a if axial else mu_t) * G  # N at the end (W = G) or m s-2 per mass
    (c2, c1, _), _ = _motion(_flat(mu_t, mu_a, pull, axial, t_end=1.5), [1.0, 0.0, 0.0] if axial else [0.0, 1.0, 0.0])
    vs = STICK * math.sqrt(G * 1.0)
    creep = vs * 0.8 / math.sqrt(1.0 - 0.8**2)  # mu f_n v / sqrt(v^2 + v_s^2) = 0.8 mu f_n
    assert abs(2 * c2) < 1e-5  # no acceleration: it holds
    assert c1 + 2 * c2 * 1.0 == pytest.approx(creep, rel=1e-4)
    assert creep < 2 * vs


def _slope(mu_t, mu_a, along, t_end=1.0, N=16):
    a = math.radians(30.0)
    down = [math.cos(a), 0.0, -math.sin(a)]  # the fall line
    case = cat.load_case({
        "string": {"length": 1.0, "density": 1.0, "stiffness": 1e3},
        "gravity": {"g": G},
        "seabed": {"point": [0.0, 0.0, 0.0], "normal": [math.sin(a), 0.0, math.cos(a)], "friction": mu_t,
                   "axial_friction": mu_a},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0], "release_time": 1e-6}, "b": {"kind": "free"}},
        "mesh": {"segments": N},
        "damping": {"drag": 0.0},
        "initial": {"shape": "straight", "direction": down if along else [0.0, 1.0, 0.0]},
        "run": {"t_end": t_end, "output_interval": 0.05},
    })
    return a, _motion(case, down)


@pytest.mark.slow
@pytest.mark.parametrize("along", [True, False], ids=["along-the-fall-line", "across-it"])
def test_on_a_slope_a_line_slides_at_g_sin_minus_its_coefficient_cos(along):
    mu_t, mu_a = 0.45, 0.15  # tan 30 deg = 0.577: both slide, each at its own rate
    a, ((c2, _, _), ds) = _slope(mu_t, mu_a, along)
    mu = mu_a if along else mu_t
    assert 2 * c2 == pytest.approx(G * (math.sin(a) - mu * math.cos(a)), rel=1e-3)  # observed < 1e-4
    assert float(analysis.energy_budget(ds).attrs["max_relative_balance_error"]) < 1e-6


def test_the_closed_form_statics_mobilise_the_axial_friction_as_moorpy_cb():
    """Friction mobilised toward the anchor acts along the grounded line: MoorPy's CB is the axial coefficient."""
    catenary = pytest.importorskip("moorpy.Catenary").catenary
    g = 500.0 / 51.0
    case = cat.load_case({
        "string": {"length": 100.0, "density": 51.0, "stiffness": 5e7},
        "gravity": {"g": g},
        "seabed": {"depth": 30.0, "friction": 0.5, "axial_friction": 0.05},
        "ends": {"a": {"kind": "fixed", "position": [0.0, -30.0]}, "b": {"kind": "fixed", "position": [80.0, 0.0]}},
        "mesh": {"segments": 40},
    })
    sol = cat.solve_static(case)
    fAH, _, fBH, fBV, info = catenary(80.0, 30.0, 100.0, 5e7, 500.0, CB=0.05, Tol=1e-13, MaxIter=500)
    assert sol.extra["touchdown_s"] == pytest.approx(info["LBot"], rel=1e-8)
    assert -sol.force_a[0] == pytest.approx(fAH, rel=1e-8)  # the anchor's pull, friction 0.05 w per metre lost
    assert sol.force_b == pytest.approx([-fBH, -fBV], rel=1e-8)
    transverse = catenary(80.0, 30.0, 100.0, 5e7, 500.0, CB=0.5, Tol=1e-13, MaxIter=500)[0]
    assert abs(-sol.force_a[0] - transverse) > 1e3  # not the transverse coefficient's anchor tension


@pytest.mark.slow
def test_one_line_holds_lying_across_a_slope_and_slides_lying_down_it():
    """mu_A < tan 30 deg < mu_T: the orientation alone decides (the isotropic law cannot do both)."""
    mu_t, mu_a = 0.8, 0.3
    a, ((c2, c1, _), _) = _slope(mu_t, mu_a, along=False, t_end=1.5)
    r = math.tan(a) / mu_t
    vs = STICK * math.sqrt(G * 1.0)
    assert abs(2 * c2) < 1e-5  # across: it holds, creeping within the band
    assert c1 + 2 * c2 * 1.0 == pytest.approx(vs * r / math.sqrt(1.0 - r * r), rel=1e-4)
    a, ((c2, _, _), _) = _slope(mu_t, mu_a, along=True)
    assert 2 * c2 == pytest.approx(G * (math.sin(a) - mu_a * math.cos(a)), rel=1e-3)
