"""Strings on surfaces in time: on the surface to 1e-10, the energy balance, a slide on a slope (closed forms
with and without friction), the capstan law, the multipliers against the static force balance, lift-off from
a drum, the IMEX refusal and bad input."""

import math
import os

import numpy as np
import pytest

import catenaria as cat
from catenaria.cli import main
from catenaria.errors import CaseError
from catenaria.physics.surfaces import surfaces_from_case

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _positions(ds):
    return np.stack([ds[c].values for c in ("x", "y", "z") if c in ds], axis=-1)


def _energy_defect(ds):
    """``max |E(t) - E(0)|`` of ``kinetic + elastic + gravitational + dissipated - work``."""
    E = (ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work).values
    return float(np.max(np.abs(E - E[0])))


# ------------------------------------------------------------------ every kind, both models
KINDS = {
    # ends at (1, 0, 0) and (0, 1, 0) on each surface; the string longer than the distance along it
    "plane": {"kind": "plane", "point": [1.0, 0.0, 0.0], "normal": [1.0, 2.0, 0.4]},
    "sphere": {"kind": "sphere", "centre": [0.0, 0.0, 0.0], "radius": 1.0},
    "cylinder": {"kind": "cylinder", "point": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0], "radius": 1.0},
    # a hyperboloid of one sheet x^2 + y^2 - z^2 / 4 = 1
    "quadric": {"kind": "quadric", "matrix": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -0.25]],
                "vector": [0.0, 0.0, 0.0], "constant": -1.0},
}


def _kind_case(kind, model, friction=0.0):
    b = [0.0, 1.0, 0.0] if kind != "plane" else [0.0, 0.5, 0.0]
    return cat.load_case({
        "string": {"model": model, "length": 2.0, "density": 1.0, "stiffness": 500.0},
        "gravity": {"g": 9.81},
        "surfaces": [{**KINDS[kind], "friction": friction, "stick_speed": 0.01}],
        "ends": {"a": {"kind": "fixed", "position": [1.0, 0.0, 0.0]}, "b": {"kind": "fixed", "position": b}},
        "damping": {"drag": 0.0},
        "mesh": {"segments": 10},
        # the projected start snaps violently (kinetic energy 5 % of the scale within 15 ms): the energy
        # balance is the integrator's error, so the run asks for it well below the 1e-6 checked
        "run": {"t_end": 1.0, "output_interval": 0.05, "rtol": 1e-8},
    })


@pytest.mark.slow
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
@pytest.mark.parametrize("kind", list(KINDS))
def test_every_node_stays_on_every_kind_of_surface_and_the_energy_balance_closes(kind, model):
    case = _kind_case(kind, model, friction=0.2 if kind in ("sphere", "quadric") else 0.0)
    result = cat.simulate(case, None)
    assert result.status == "complete"
    ds = result.dataset()
    surface = surfaces_from_case(case)[0]
    r = _positions(ds)
    assert np.max(np.abs(surface.value(r))) <= 1e-10  # every node, every output (held ends too)
    assert float(ds.surface_defect.max()) <= 1e-10
    # it really moved: the string slid down the surface from its projected start
    assert float(np.max(np.linalg.norm(np.stack([ds[c] for c in ("vx", "vy", "vz")], -1), axis=-1))) > 0.02
    scale = case.string.mass * case.gravity.g * case.string.length
    assert _energy_defect(ds) <= 1e-6 * scale
    if model == "redistribution":
        assert float(np.max(np.abs(ds.length_error))) <= 1e-10


# ------------------------------------------------------------------ a slide on a slope
SLOPE = math.radians(30.0)


def _slope(model, mu, t_end=1.0, stick=0.01):
    down = [math.cos(SLOPE), -math.sin(SLOPE)]
    case = cat.load_case({
        "string": {"model": model, "length": 1.0, "density": 1.0, "stiffness": 1e3},
        "gravity": {"g": 9.81},
        "surfaces": [{"kind": "plane", "point": [0.0, 0.0], "normal": [math.sin(SLOPE), math.cos(SLOPE)],
                      "friction": mu, "stick_speed": stick}],
        # a bead chain lying on the plane, held at one end and let go at once
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0], "release_time": 1e-3}, "b": {"kind": "free"}},
        "mesh": {"segments": 10},
        "damping": {"drag": 0.0},  # numerical drag would brake the slide
        "initial": {"shape": "straight", "direction": down},
        "run": {"t_end": t_end, "output_interval": 0.05},
    })
    ds = cat.simulate(case, None).dataset()
    r = _positions(ds)
    along = r @ np.array(down)
    return case, ds, along


def _acceleration(ds, along):
    t = ds.time.values
    keep = t > 0.1
    return 2.0 * np.polyfit(t[keep], along[keep].mean(axis=1), 2)[0]


@pytest.mark.slow
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_a_frictionless_chain_slides_down_an_inclined_plane_at_g_sin_a(model):
    case, ds, along = _slope(model, 0.0)
    assert _acceleration(ds, along) == pytest.approx(9.81 * math.sin(SLOPE), rel=1e-4)
    assert np.max(np.abs(ds.z.values * math.cos(SLOPE) + ds.x.values * math.sin(SLOPE))) <= 1e-10
    # the plane carries the normal component of the weight: m g cos a per node
    reaction = ds.normal_reaction.values[-1]
    mass = np.full(11, 0.1)
    mass[[0, -1]] = 0.05
    assert np.allclose(reaction, mass * 9.81 * math.cos(SLOPE), rtol=1e-6)
    assert _energy_defect(ds) <= 1e-6 * case.string.mass * 9.81


@pytest.mark.slow
def test_above_the_friction_angle_it_slides_at_g_sin_minus_mu_cos():
    mu = 0.3
    case, ds, along = _slope("elastic", mu)
    expected = 9.81 * (math.sin(SLOPE) - mu * math.cos(SLOPE))
    assert abs(_acceleration(ds, along) / expected - 1.0) < 0.01
    assert _energy_defect(ds) <= 1e-6 * case.string.mass * 9.81
    assert float(ds.dissipated[-1]) > 0.1 * float(ds.kinetic[-1])  # the friction's work is booked


@pytest.mark.slow
def test_below_the_friction_angle_it_holds_within_the_stick_band():
    """No creep beyond the regularised law: ``|v| = v_s r / sqrt(1 - r^2)``, ``r = tan a / mu``."""
    mu, vs = 0.8, 0.01
    case, ds, along = _slope("elastic", mu, t_end=2.0, stick=vs)
    ratio = math.tan(SLOPE) / mu
    creep = vs * ratio / math.sqrt(1.0 - ratio**2)
    speed = np.hypot(ds.vx, ds.vz).values[ds.time.values > 0.5]
    assert np.max(speed) <= 1.01 * creep
    assert abs(_acceleration(ds, along)) < 1e-3 * 9.81


# ------------------------------------------------------------------ the capstan
@pytest.mark.slow
def test_a_rope_slipping_over_a_rough_drum_obeys_the_capstan_law(tmp_path):
    """``T2 = T1 exp(mu theta)``: a force T1 at one end, the other end pulled slowly so the rope slips.

    The rope first hangs on the frictionless drum (its shape is the start), then a support
    at end a is raised at 0.025 m/s and end b carries the force ``T1`` up; ``theta`` is the turning of the
    rope between the two ends (the first segment's direction to the force at b).
    """
    R, T1, mu = 0.5, 1.0, 0.3
    base = {"string": {"length": math.pi * R, "density": 0.1, "stiffness": 1000.0}, "mesh": {"segments": 32},
            "surfaces": [{"kind": "cylinder", "point": [0.0, 0.0], "axis": [0.0, 1.0, 0.0], "radius": R,
                          "stick_speed": 1e-4}]}
    hung = cat.load_case({**base, "gravity": {"g": 9.81},
                          "ends": {"a": {"kind": "fixed", "position": [-R, 0.0]},
                                   "b": {"kind": "fixed", "position": [R, 0.0]}},
                          "run": {"t_end": 1.0, "output_interval": 0.5}})
    cat.simulate(hung, tmp_path / "hung.nc")
    base["surfaces"][0]["friction"] = mu
    case = cat.load_case({**base, "gravity": {"g": 0.0},
                          "ends": {"a": {"kind": "fixed", "position": [-R, 0.0],
                                         "motion": {"type": "ramp", "start": [0.0, 0.0], "end": [0.0, 0.05],
                                                    "t0": 0.0, "t1": 2.0}},
                                   "b": {"kind": "force", "force": [0.0, T1]}},
                          "damping": {"drag": 0.0, "transverse": 0.0},
                          "initial": {"shape": "file", "file": str(tmp_path / "hung.nc")},
                          "run": {"t_end": 2.0, "output_interval": 0.1}})
    ds = cat.simulate(case, None).dataset()
    r = _positions(ds)
    e0 = r[:, 1] - r[:, 0]
    e0 /= np.linalg.norm(e0, axis=1)[:, None]
    Fa = np.stack([ds.force_a_x, ds.force_a_z], -1)
    Fb = np.stack([ds.force_b_x, ds.force_b_z], -1)
    fb = Fb / np.linalg.norm(Fb, axis=1)[:, None]
    theta = np.arctan2(np.abs(e0[:, 0] * fb[:, 1] - e0[:, 1] * fb[:, 0]), np.sum(e0 * fb, axis=1))
    slipping = ds.time.values >= 0.6  # the tension has redistributed: the whole rope slips toward a
    T2 = np.linalg.norm(Fa, axis=1)[slipping]
    assert np.all(np.abs(T2 / (T1 * np.exp(mu * theta[slipping])) - 1.0) < 0.01)
    assert np.all(theta[slipping] > 3.0)  # about half a turn
    assert _energy_defect(ds) <= 1e-6 * T1 * math.pi * R


# ------------------------------------------------------------------ settled states: multipliers = reactions
def _net_forces(ds, case, k=-1):
    """Tension + gravity on every node from the output's positions and segment tensions (no surface)."""
    r = _positions(ds)[k]
    d = np.diff(r, axis=0)
    e = d / np.linalg.norm(d, axis=1)[:, None]
    f = ds.segment_tension.values[k][:, None] * e
    F = np.zeros_like(r)
    F[:-1] += f
    F[1:] -= f
    N = case.mesh.segments
    m = np.full(N + 1, case.string.mass / N)
    m[[0, -1]] /= 2
    F[:, -1] -= m * case.gravity.g
    return r, F


@pytest.mark.slow
def test_at_rest_on_a_sphere_the_multipliers_are_the_normal_reactions_of_the_force_balance():
    """The redistribution wire settled on its sphere: nu |grad g| = -(tension + gravity) . n at every free node."""
    case = cat.load_case(os.path.join(ROOT, "cases", "contact", "sphere_wire.toml"))
    ds = cat.simulate(case, None).dataset()
    assert float(ds.kinetic[-1]) < 1e-12 * case.string.mass * case.gravity.g * case.string.length
    r, F = _net_forces(ds, case)
    n = surfaces_from_case(case)[0].normal(r)
    reaction = ds.normal_reaction.values[-1]
    expected = -np.einsum("ij,ij->i", F, n)
    scale = case.string.mass * case.gravity.g / case.mesh.segments
    assert np.max(np.abs(reaction[1:-1] - expected[1:-1])) <= 1e-6 * scale
    # and the rest of the force balance is tangential and vanishes (at rest)
    tangential = F[1:-1] + reaction[1:-1, None] * n[1:-1]
    assert np.max(np.abs(tangential)) <= 1e-6 * scale
    assert np.max(np.abs(ds.length_error)) <= 1e-10


@pytest.mark.slow
def test_a_chain_dropped_onto_a_drum_rests_on_it_pushing_and_the_free_spans_carry_nothing():
    case = cat.load_case(os.path.join(ROOT, "cases", "contact", "drum_chain.toml"))
    result = cat.simulate(case, None)
    ds = result.dataset()
    assert result.stats["solver_surface_switches"] >= 1  # it landed: the active set switched
    surface = surfaces_from_case(case)[0]
    r0 = _positions(ds)[0]
    assert np.min(surface.value(r0)) > 0.01  # it started clear of the drum
    assert float(ds.kinetic[-1]) < 1e-12 * case.string.mass * case.gravity.g * case.string.length
    r, F = _net_forces(ds, case)
    g = surface.value(r)
    reaction = ds.normal_reaction.values[-1]
    on = np.abs(g) <= 1e-10
    assert on[1:-1].sum() >= 2 and not on[[0, -1]].any()
    scale = case.string.mass * case.gravity.g / case.mesh.segments
    assert np.all(reaction[on] > 0.1 * scale)  # the drum pushes where the chain rests on it
    assert np.all(reaction[~on] == 0.0) and np.all(g[~on] > 0.0)  # off it: nothing, and outside
    # the reaction is what the static force balance asks of the drum
    n = surface.normal(r)
    assert np.allclose(reaction[on], -np.einsum("ij,ij->i", F[on], n[on]), atol=1e-6 * scale)
    free = ~on
    free[[0, -1]] = False
    assert np.max(np.abs(F[free])) <= 1e-6 * scale
    assert _energy_defect(ds) <= 1e-6 * case.string.mass * case.gravity.g * case.string.length


# ------------------------------------------------------------------ refusals
def test_imex_refuses_surfaces_naming_run_method_and_auto_runs_them_on_ida():
    base = _kind_case("plane", "elastic")
    data = base.model_dump(mode="json", exclude_none=True)
    data["run"].update(method="imex", t_end=0.1, output_interval=0.05)
    with pytest.raises(CaseError, match=r"run\.method = 'imex'.*surfaces"):
        cat.simulate(cat.load_case(data), None)
    data["run"]["method"] = "auto"
    result = cat.simulate(cat.load_case(data), None)
    assert result.dataset().attrs["method"] == "ida"


def test_compare_and_modes_take_a_surface_case_and_info_shows_the_reactions(tmp_path, capsys):
    """The static limit of a run on a surface is the discrete statics on the surface (not a catenary through it)."""
    from catenaria.analysis import static_limit

    data = _kind_case("sphere", "elastic").model_dump(mode="json", exclude_none=True)
    data["run"].update(t_end=0.1, output_interval=0.05)
    case = cat.load_case(data)
    assert cat.modes(case, 2).sizes["mode"] == 2
    cat.simulate(case, tmp_path / "run.nc")
    ds = cat.open_output(tmp_path / "run.nc")
    static = static_limit(ds)
    surface, = surfaces_from_case(case)
    assert np.max(np.abs(surface.value(static.position[1:-1]))) < 1e-10
    assert main(["compare", str(tmp_path / "run.nc")]) == 0
    capsys.readouterr()
    assert main(["info", str(tmp_path / "run.nc")]) == 0
    assert "9 nodes with a reaction" in capsys.readouterr().out


def test_a_held_end_off_its_surface_is_a_one_line_error_of_catenaria_run(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[ends.a]\nkind = "fixed"\nposition = [0.0, 0.0]\n[ends.b]\nkind = "fixed"\n'
                    'position = [0.8, 0.0]\n[[surfaces]]\nkind = "sphere"\ncentre = [0.0, 0.0]\nradius = 0.5\n')
    assert main(["run", str(path), "-o", str(tmp_path / "o.nc")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "surfaces[0]" in lines[0] and "ends.a.position" in lines[0]
    assert not (tmp_path / "o.nc").exists()


def test_a_wire_too_short_to_lie_on_its_sphere_exits_3_and_keeps_the_run(tmp_path, capsys):
    """The ends are a quarter turn apart on the unit sphere: 1.5 m < pi / 2 m of wire cannot lie on it."""
    out = tmp_path / "short.nc"
    case = os.path.join(ROOT, "cases", "contact", "sphere_wire.toml")
    assert main(["run", case, "--set", "string.length=1.5", "-o", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be put on its surfaces" in err[0]
    ds = cat.open_output(out)
    assert ds.attrs["status"] == "failed" and "surfaces" in ds.attrs["status_reason"]


@pytest.mark.slow
@pytest.mark.parametrize("model,stiffness", [("elastic", 20.0), ("redistribution", 1000.0)])
def test_a_3d_rope_on_a_rough_tilted_drum_stays_outside_pushed_and_the_energy_closes(model, stiffness):
    """Unilateral and rough at once, in 3-D: the rope starts through the drum (projected out), lands, creeps."""
    case = cat.load_case({
        "string": {"model": model, "length": 1.7, "stiffness": stiffness},
        "gravity": {"g": 9.81},
        "surfaces": [{"kind": "cylinder", "point": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.2], "radius": 0.3,
                      "side": "outside", "friction": 0.3}],
        "ends": {"a": {"kind": "fixed", "position": [-0.7, 0.2, 0.6]},
                 "b": {"kind": "fixed", "position": [0.7, -0.2, 0.6]}},
        "mesh": {"segments": 30},
        "run": {"t_end": 3.0, "output_interval": 0.1},
    })
    result = cat.simulate(case, None)
    ds = result.dataset()
    g = surfaces_from_case(case)[0].value(_positions(ds))
    assert np.min(g) >= -1e-10 * case.string.length  # never through the drum (but by the contact slack)
    reaction = ds.normal_reaction.values
    assert np.all(reaction >= 0.0) and np.all(reaction[np.abs(g) > 1e-10] == 0.0)
    assert np.count_nonzero(reaction[-1]) >= 3  # it rests on the drum
    assert result.stats["solver_surface_switches"] >= 1
    if model == "redistribution":
        assert float(np.max(np.abs(ds.length_error))) <= 1e-10
    assert _energy_defect(ds) <= 1e-6 * case.string.mass * case.gravity.g * case.string.length
