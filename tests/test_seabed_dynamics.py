"""The seabed in statics and dynamics: the penalty statics against the closed form, friction on a slope,
the energy balance with contact and friction."""

import math

import numpy as np
import pytest

import catenaria as cat
from catenaria import analysis
from catenaria.discretisation.static_solve import discrete_static
from catenaria.output import write_static
from catenaria.physics.seabed import STICK

G = 9.80392156862745  # w = lam g = 500 N/m with lam = 51 kg/m


def _mooring(N, **seabed):
    return cat.load_case({
        "string": {"length": 100.0, "density": 51.0, "stiffness": 5e7},
        "gravity": {"g": G},
        "seabed": {"depth": 30.0, **seabed},
        "ends": {"a": {"kind": "fixed", "position": [0.0, -30.0]}, "b": {"kind": "fixed", "position": [80.0, 0.0]}},
        "mesh": {"segments": N},
    })


def test_the_discrete_penalty_statics_converge_to_the_closed_form_at_second_order():
    """The discrete chain on the penalty seabed tends to the closed form at O(h^2).

    The touchdown point falls between nodes: the segment that straddles it
    is flat where the continuum already curves, a local error up to
    ``kappa h^2 / 2`` (``kappa = w / H``, the curvature at touchdown) whose
    constant depends on where the point falls, so the error is bounded by
    that, and its fitted order over four meshes is second order, rather
    than each ratio being exactly 4.
    """
    hs, errors = [], []
    for N in (25, 50, 100, 200):
        case = _mooring(N)
        closed = cat.solve_static(case)
        assert closed.extra["touchdown_s"] == pytest.approx(63.82046297646, rel=1e-10)  # MoorPy's LBot
        discrete = discrete_static(case)
        hs.append(100.0 / N)
        errors.append(float(np.max(np.linalg.norm(discrete.position - closed.position, axis=1))))
        kappa = 500.0 / closed.extra["seabed"].H
        assert errors[-1] <= 0.5 * kappa * hs[-1] ** 2
    order = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert order > 1.7


def test_the_penetration_of_the_resting_line_is_its_weight_over_the_stiffness():
    case = _mooring(50)
    sol = discrete_static(case)
    h = 100.0 / 50
    # well inside the grounded part (touchdown at 63.8 m), away from the anchor held on the plane itself
    grounded = (sol.s > 10.0) & (sol.s < 55.0)
    depth = -30.0 - sol.position[grounded, -1]
    # the default penalty: the line's own weight sinks it 1e-3 of its segment length (no diameter given)
    assert np.allclose(depth, 1e-3 * h, rtol=1e-9)
    stiff = discrete_static(_mooring(50, stiffness=1e6))
    assert np.allclose(-30.0 - stiff.position[grounded, -1], 500.0 / 1e6, rtol=1e-9)


def _slope(mu, t_end=1.0, N=20):
    a = math.radians(30.0)
    down = [math.cos(a), -math.sin(a)]
    case = cat.load_case({
        "string": {"length": 1.0, "density": 1.0, "stiffness": 1e3},
        "gravity": {"g": 9.81},
        "seabed": {"point": [0.0, 0.0], "normal": [math.sin(a), math.cos(a)], "friction": mu},
        # released at once: the whole line lies on the slope, held by friction only
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0], "release_time": 1e-3}, "b": {"kind": "free"}},
        "mesh": {"segments": N},
        "damping": {"drag": 0.0},  # numerical drag would brake the slide
        "initial": {"shape": "straight", "direction": down},
        "run": {"t_end": t_end, "output_interval": 0.05},
    })
    ds = cat.simulate(case, None).dataset()
    along = (ds.x * down[0] + ds.z * down[1]).mean("s").values
    t = ds.time.values
    sel = t >= 0.2  # after the line has sunk to its penalty depth
    return a, np.polyfit(t[sel], along[sel], 2), ds


@pytest.mark.slow
def test_above_the_friction_angle_the_line_slides_at_g_sin_minus_mu_cos():
    a, (c2, _, _), ds = _slope(0.3)
    assert 2 * c2 == pytest.approx(9.81 * (math.sin(a) - 0.3 * math.cos(a)), rel=1e-3)
    budget = analysis.energy_budget(ds)
    assert float(budget.attrs["max_relative_balance_error"]) < 1e-6
    assert float(ds.dissipated.isel(time=-1)) > 0  # friction dissipates


@pytest.mark.slow
def test_below_the_friction_angle_the_line_creeps_only_within_the_stick_band():
    mu = 0.8
    a, (c2, c1, _), _ = _slope(mu, t_end=2.0)
    # steady creep of the regularised law: mu f_n v / sqrt(v^2 + v_s^2) = w sin a
    vs = STICK * math.sqrt(9.81 * 1.0)
    r = math.tan(a) / mu
    creep = vs * r / math.sqrt(1.0 - r * r)
    assert abs(2 * c2) < 1e-6  # no acceleration: it sticks
    assert c1 + 2 * c2 * 1.0 == pytest.approx(creep, rel=1e-3)
    assert creep < 2 * vs  # the band's width, not a slide


def test_touchdown_and_grounded_length_are_written_and_follow_the_closed_form(tmp_path):
    case = _mooring(50).updated({"initial.shape": "static", "run.t_end": 1.0, "run.output_interval": 0.5})
    static = tmp_path / "s.nc"
    run = tmp_path / "r.nc"
    write_static(cat.solve_static(case), case, static)
    cat.simulate(case, run)
    s, r = cat.open_output(static), cat.open_output(run)
    assert float(s.touchdown_s) == pytest.approx(63.82046297646, rel=1e-10)
    assert float(s.grounded_length) == float(s.touchdown_s)
    # the discrete chain's touchdown is a node: the one within a segment of the closed form's
    assert abs(float(r.touchdown_s.isel(time=-1)) - float(s.touchdown_s)) <= 100.0 / 50
    assert float(r.grounded_length.isel(time=-1)) == float(r.touchdown_s.isel(time=-1))
    # a case without a seabed writes NaN (the variable may be absent in meaning, never in layout)
    plain = tmp_path / "p.nc"
    write_static(cat.solve_static(cat.load_case("cases/sag/default.toml")), cat.load_case("cases/sag/default.toml"), plain)
    assert np.isnan(float(cat.open_output(plain).touchdown_s))


@pytest.mark.slow
def test_a_fairlead_pulled_out_moves_the_touchdown_and_the_line_settles_onto_the_closed_form():
    case = cat.load_case("cases/contact/mooring_moving_fairlead.toml", {"mesh.segments": 50})
    ds = cat.simulate(case, None).dataset()
    assert int(ds.attrs["settled"]) == 1
    # the closed form at the final fairlead (80 + 6, 0): MoorPy's catenary gives the same (test_statics_seabed)
    final = cat.solve_static(case.at_time(float(ds.time[-1])), ds.s.values)
    td0, td1 = float(ds.touchdown_s.isel(time=0)), float(ds.touchdown_s.isel(time=-1))
    assert td1 < td0 - 5.0  # pulled toward the anchor (63.8 m -> 53.0 m)
    assert abs(td1 - final.extra["touchdown_s"]) <= 100.0 / 50
    r = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
    kappa = 500.0 / final.extra["seabed"].H
    assert float(np.max(np.linalg.norm(r - final.position, axis=1))) <= 0.5 * kappa * (100.0 / 50) ** 2


@pytest.mark.parametrize("seabed, needle", [
    ({"depth": 30.0, "friction": -0.1}, "seabed.friction"),
    ({"depth": 10.0}, "ends.a.position"),  # the anchor at z = -30 lies below a seabed at -10
    ({"point": [0.0, -30.0]}, "needs both 'point' and 'normal'"),
    ({"point": [0.0, -30.0], "normal": [1.0, 0.0]}, "must point up"),
    ({"point": [0.0, -30.0, 0.0], "normal": [0.0, 0.0, 1.0]}, "components"),
    ({"depth": 30.0, "point": [0.0, -30.0], "normal": [0.0, 1.0]}, "not both"),
    ({"depth": 30.0, "stiffness": 0.0}, "seabed.stiffness"),
])
def test_bad_seabed_input_is_a_one_line_error_naming_the_field(seabed, needle):
    data = _mooring(20).to_dict()
    data["seabed"] = seabed
    with pytest.raises(cat.CaseError) as err:
        cat.load_case(data)
    assert needle in str(err.value) and "\n" not in str(err.value).strip()


@pytest.mark.slow
def test_a_redistribution_wire_on_the_seabed_settles_onto_its_discrete_statics():
    case = cat.load_case("cases/contact/mooring_moving_fairlead.toml",
                         {"mesh.segments": 30, "string.model": "redistribution"})
    ds = cat.simulate(case, None, progress=False).dataset()
    assert int(ds.attrs["settled"]) == 1
    static = discrete_static(case.at_time(float(ds.time[-1])))
    r = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
    assert float(np.max(np.linalg.norm(r - static.position, axis=1))) < 1e-6
    assert abs(float(ds.length_error.isel(time=-1))) < 1e-9 * 100.0
    assert float(ds.theta.isel(time=-1)) == pytest.approx(static.theta, rel=1e-6)
    assert float(ds.touchdown_s.isel(time=-1)) == pytest.approx(static.extra["touchdown_s"])


def test_in_water_the_line_on_the_seabed_is_the_closed_form_with_its_submerged_weight():
    D, rho = 0.1, 1025.0
    area = math.pi * D**2 / 4
    data = _mooring(40).to_dict()
    data["string"]["diameter"] = D
    data["fluid"] = {"density": rho}
    wet = cat.solve_static(cat.load_case(data))
    from catenaria.statics.seabed import seabed_catenary

    w_sub = (51.0 - rho * area) * G
    line = seabed_catenary(100.0, w_sub, 5e7, 80.0, 30.0)
    assert wet.extra["touchdown_s"] == pytest.approx(line.grounded, rel=1e-10)
    assert wet.force_b == pytest.approx([line.H, line.V], rel=1e-10)
    # and the discrete chain in water (buoyancy as a term, the penalty scaled to the submerged weight) agrees
    discrete = discrete_static(cat.load_case(data))
    kappa = w_sub / line.H
    assert float(np.max(np.linalg.norm(discrete.position - wet.position, axis=1))) <= 0.5 * kappa * 2.5**2


def test_a_stiff_tension_only_line_on_a_coarse_mesh_has_its_discrete_statics():
    """The closed form sampled at coarse nodes has chords shorter than the arcs: tension-only segments without
    stiffness, a singular Newton matrix. Started from the compression-spring chain's equilibrium instead, the
    tension-only solve lands on the same state (taut everywhere, the two laws agree there)."""
    case = _mooring(50).updated({"string.compression": "slack"})
    slack = discrete_static(case)
    spring = discrete_static(case.updated({"string.compression": "spring"}))
    assert np.all(slack.segment_stretch > 1.0)
    assert float(np.max(np.abs(slack.position - spring.position))) < 1e-9
    closed = cat.solve_static(case)
    kappa = 500.0 / closed.extra["seabed"].H
    assert float(np.max(np.linalg.norm(slack.position - closed.position, axis=1))) <= 0.5 * kappa * 2.0**2
