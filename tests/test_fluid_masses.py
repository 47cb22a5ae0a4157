"""[fluid] (buoyancy, current, Morison drag) and point masses, against independent truths."""

import math

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation.chain import Chain
from catenaria.discretisation.mesh import Mesh
from catenaria.discretisation.static_solve import discrete_static
from catenaria.errors import CaseError, NoClosedForm
from catenaria.integrate import simulate
from catenaria.modal import modes
from catenaria.statics import solve_static

LAM, RHO, D = 2.0, 1.0, 1.0  # line density, fluid density, diameter: rho A = pi / 4


def _case(N=40, b=None, fluid=True, string=None, gravity=None, masses=()):
    data = {"string": string or {"stiffness": 80.0, "density": LAM, "diameter": D}, "gravity": gravity or {"g": 1.0},
            "mesh": {"segments": N}, "masses": list(masses),
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                     "b": b or {"kind": "fixed", "position": [0.6, 0.1]}}}
    if fluid:
        data["fluid"] = {"density": RHO}
    return load_case(data)


def test_buoyancy_is_the_closed_form_with_the_submerged_weight():
    sol = solve_static(_case())
    w_sub = LAM - RHO * math.pi * D**2 / 4
    ref = solve_static(_case(fluid=False, string={"stiffness": 80.0, "density": LAM}, gravity={"g": w_sub / LAM}))
    assert np.max(np.abs(sol.position - ref.position)) <= 1e-10
    assert np.max(np.abs(sol.force_a - ref.force_a)) <= 1e-10
    # and the chain (buoyancy a term on the nodes) settles onto it at O(h^2)
    errs = [np.max(np.abs(discrete_static(_case(N=N)).position - solve_static(_case(N=N)).position))
            for N in (25, 50, 100)]
    assert np.all(np.abs(np.log2(np.array(errs[:-1]) / errs[1:]) - 2.0) < 0.15), errs


def test_a_buoyant_riser_stands_up_from_its_anchor():
    """Negative submerged weight: the hanging catenary turned upside down (z -> -z)."""
    riser = _case(b={"kind": "free"}, string={"density": 0.5, "stiffness": 80.0, "diameter": D})
    sol = solve_static(riser)
    lift = RHO * math.pi * D**2 / 4 - 0.5
    ref = solve_static(_case(b={"kind": "free"}, fluid=False, string={"density": 0.5, "stiffness": 80.0},
                             gravity={"g": lift / 0.5}))
    assert np.max(np.abs(sol.position - ref.position * [1.0, -1.0])) <= 1e-10
    assert sol.position[-1, 1] > 0.99  # straight up
    assert np.max(np.abs(discrete_static(riser).position - sol.position)) < 1e-4


@pytest.mark.parametrize("kind", ["free", "force"])
def test_an_end_mass_is_the_end_force_family(kind):
    """A body M, V at a free or forced end = the end force F - (M - rho V) g e_z (closed form and discrete chain)."""
    M, V, F = 0.7, 0.2, [0.3, 0.1]
    body = {"kind": kind, "mass": M, "volume": V} | ({"force": F} if kind == "force" else {})
    case = _case(b=body)
    Fb = np.array(F if kind == "force" else [0.0, 0.0]) + [0.0, -(M - RHO * V) * 1.0]
    ref_case = _case(b={"kind": "force", "force": [float(x) for x in Fb]})
    sol, ref = solve_static(case), solve_static(ref_case)
    assert sol.configuration == "end_force"
    assert np.max(np.abs(sol.position - ref.position)) <= 1e-12
    # the force on the string at the end is the body's pull, in statics and in the chain alike
    assert np.allclose(sol.force_b, Fb, rtol=1e-12) and np.allclose(discrete_static(case).force_b, Fb, rtol=1e-10)
    # the chain carries the mass at its end node: its equilibrium converges to the family at O(h^2)
    # (the vertical line under a free end's body is exact at the nodes)
    if kind == "free":
        assert np.max(np.abs(discrete_static(case).position - sol.position)) <= 1e-12
        return
    errs = []
    for N in (25, 50, 100):
        errs.append(np.max(np.abs(discrete_static(_case(N=N, b=body)).position
                                  - solve_static(_case(N=N, b=body)).position)))
    assert np.all(np.abs(np.log2(np.array(errs[:-1]) / errs[1:]) - 2.0) < 0.2), errs


def test_a_mid_line_mass_sits_on_a_node_and_kinks_the_line():
    """Two catenary arcs: the horizontal tension is uniform, the vertical force jumps by (M - rho V) g at the mass."""
    M, V, s0 = 1.5, 0.3, 0.37
    case = _case(N=30, masses=[{"s": s0, "mass": M, "volume": V}], fluid=True)
    mesh = Mesh.from_case(case)
    k = int(np.argmin(np.abs(mesh.s - s0)))
    assert mesh.s[k] == s0 and mesh.segments == 30
    with pytest.raises(NoClosedForm):
        solve_static(case)
    sol = discrete_static(case, mesh=mesh)
    d = np.diff(sol.position, axis=0)
    f = sol.segment_tension[:, None] * d / np.linalg.norm(d, axis=1)[:, None]
    assert np.ptp(f[:, 0]) <= 1e-9 * np.max(np.abs(f[:, 0]))
    w_sub = (LAM - RHO * math.pi * D**2 / 4) * 1.0
    node_weight = w_sub * 0.5 * (mesh.h[k - 1] + mesh.h[k])
    assert f[k, 1] - f[k - 1, 1] == pytest.approx((M - RHO * V) * 1.0 + node_weight, rel=1e-9)


def test_a_heavy_end_mass_swings_at_the_pendulum_frequency():
    """M >> lam l: the lowest mode of a hanging line with a clump at its end is sqrt(g / l) (corrections ~ lam l / M)."""
    freqs = []
    for M in (10.0, 100.0):
        case = load_case({"string": {"stiffness": 1e5, "density": 0.01}, "gravity": {"g": 9.81}, "mesh": {"segments": 20},
                          "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free", "mass": M}}})
        ds = modes(case, 1)
        pendulum = math.sqrt(9.81 / abs(float(ds.z[-1])))  # the stretched line's length
        freqs.append(float(ds.angular_frequency[0]) / pendulum)
    errs = [abs(f - 1.0) for f in freqs]
    assert errs[1] < 2e-4 and errs[0] / errs[1] == pytest.approx(10.0, rel=0.2)


def _mooring(N=20, **run):
    return load_case({
        "string": {"stiffness": 50.0, "density": LAM, "diameter": 0.2}, "gravity": {"g": 1.0}, "mesh": {"segments": N},
        "fluid": {"density": RHO, "current": {"type": "ramp", "start": [0.0, 0.0], "end": [0.6, 0.0], "t1": 2.0}},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                 "b": {"kind": "free", "mass": 0.3, "volume": 0.05, "drag_area": 0.1}},
        "masses": [{"s": 0.5, "mass": 0.2, "drag_area": 0.05}],
        "initial": {"shape": "straight", "direction": [0.0, -1.0]},
        "run": {"rtol": 1e-9, "atol": 1e-12, **run},
    })


def test_energy_balance_closes_in_a_current(tmp_path):
    """Drag dissipates, the current does work: kinetic + elastic + potential + dissipated - work is constant."""
    ds = xr.open_dataset(simulate(_mooring(t_end=5.0, output_interval=0.1), tmp_path / "m.nc", progress=False).path)
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(max(np.abs(ds.kinetic).max(), np.abs(ds.elastic).max(), np.abs(ds.gravitational).max()))
    assert float(ds.work[-1]) > 0.01 and float(ds.dissipated[-1]) > float(ds.work[-1]) * 0.1
    assert float(np.abs(E - E[0]).max()) / scale < 1e-6


def test_a_line_in_a_steady_current_settles_onto_its_discrete_statics(tmp_path):
    case = _mooring(N=10, t_end=300.0, output_interval=1.0, stop_when_settled=True)
    ds = xr.open_dataset(simulate(case, tmp_path / "s.nc", progress=False).path)
    assert ds.attrs["status"] == "settled"
    sol = discrete_static(case, t=float(ds.time[-1]))
    last = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
    assert np.max(np.abs(last - sol.position)) < 1e-7
    assert sol.position[-1, 0] > 0.01  # swept downstream


def test_fluid_terms_are_in_the_chain_only_with_a_fluid():
    dry = Chain.from_case(_case(fluid=False))
    wet = Chain.from_case(_case())
    assert [t.name for t in dry.terms] == ["gravity", "drag"]
    assert [t.name for t in wet.terms] == ["gravity", "drag", "gravity", "morison"]


@pytest.mark.parametrize("override,message", [
    ({"ends.a.mass": 1.0}, "held end"),
    ({"ends.b.kind": "fixed", "ends.b.position": [0.5, 0.0], "ends.b.volume": 1.0}, "held end"),
    ({"masses": [{"s": 1.5, "mass": 1.0}]}, "masses[0].s = 1.5 is outside the line"),
    ({"masses": [{"s": 0.0, "mass": 1.0}]}, "at end a, which is held"),
    ({"string.diameter": -0.1}, "string.diameter"),
    ({"fluid.density": -1.0}, "fluid.density"),
    ({"fluid.density": 1.0, "fluid.current": [1.0, 0.0, 0.0]}, "fluid.current has 3"),
])
def test_bad_fluid_and_mass_input_is_a_one_line_error(override, message):
    base = load_case({"ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}}})
    with pytest.raises(CaseError) as err:
        base.updated(override)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_modes_in_a_current_say_why_there_are_none():
    """The drag of a current is circulatory (non-symmetric stiffness): a one-line error, at the time the
    current's ramp has ended (the default time of modes is when the loads are final)."""
    with pytest.raises(CaseError, match="fluid.current: the drag of a current is a circulatory load"):
        modes(_mooring(), 3)
    still = modes(_mooring().updated({"fluid.current": [0.0, 0.0]}), 3)
    assert np.all(np.diff(still.angular_frequency.values) > 0)


def test_added_mass_scales_the_taut_strings_transverse_frequencies():
    """Added mass C_a rho_f A on the normal acceleration: omega_wet / omega_dry = sqrt(lam / (lam + C_a rho_f A))
    for every transverse mode of a taut string; its axial direction carries no added mass."""
    base = {"string": {"stiffness": 1e6, "density": 2.0, "diameter": 0.3, "added_mass": 1.5}, "gravity": {"g": 0.0},
            "mesh": {"segments": 40}, "damping": {"drag": 0.0, "internal": 0.0, "transverse": 0.0},
            "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0, 0.0]},
                     "b": {"kind": "fixed", "position": [1.01, 0.0, 0.0]}}}
    dry = modes(load_case(base), 6)
    wet_case = load_case({**base, "fluid": {"density": 3.0}})
    wet = modes(wet_case, 6)
    rhoA = 3.0 * math.pi * 0.3**2 / 4
    ratio = wet.angular_frequency.values / dry.angular_frequency.values
    assert np.allclose(ratio, math.sqrt(2.0 / (2.0 + 1.5 * rhoA)), rtol=1e-10, atol=0.0)
    chain = Chain.from_case(wet_case)
    r = np.column_stack([np.linspace(0.0, 1.01, 41), np.zeros(41), np.zeros(41)])
    M = chain.mass_matrices(r)
    assert np.allclose(M[:, 0, 0], chain.mass) and np.allclose(M[1:-1, 1, 1], chain.mass[1:-1] * (1 + 1.5 * rhoA / 2.0))


def test_a_consistent_start_with_added_mass_solves_the_residual():
    """The start's accelerations solve (m I + M_a) a = F: every differential row of the residual vanishes."""
    case = _mooring()
    chain = Chain.from_case(case)
    assert chain.inertia is not None  # the energy balance above runs with the added mass
    rng = np.random.default_rng(1)
    s = chain.s / chain.s[-1]
    r = np.column_stack([0.3 * s + 0.02 * rng.normal(size=s.size), -s])
    r[0] = 0.0
    v = 0.1 * rng.normal(size=r.shape)
    y, yp = chain.consistent_state(0.5, r, v)
    res = np.zeros_like(y)
    chain.residual(0.5, y, yp, res)
    assert np.max(np.abs(res)) <= 1e-10 * max(1.0, np.max(np.abs(yp)))


def test_a_settled_run_with_an_end_body_has_the_end_force_of_its_statics(tmp_path):
    """The end force a run writes includes the body's weight: compare finds the closed form's end force."""
    from catenaria.compare import compare_to_static

    case = load_case({"string": {"stiffness": 80.0}, "mesh": {"segments": 20},
                      "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                               "b": {"kind": "force", "force": [0.3, 0.0], "mass": 0.5}},
                      "initial": {"shape": "straight", "direction": [1.0, -1.0]},
                      "run": {"t_end": 200.0, "output_interval": 1.0, "stop_when_settled": True}})
    ds = xr.open_dataset(simulate(case, tmp_path / "b.nc", progress=False).path)
    assert ds.attrs["status"] == "settled"
    cmp = compare_to_static(ds)
    assert cmp["force_b_difference_norm"] < 1e-8 and cmp["max_distance"] < 1e-3  # O(h^2) at N = 20


def test_a_mid_line_mass_joins_two_arcs_of_the_end_force_family():
    """Closed form, built here: below the mass the internal force carries its weight too, so
    r(s) = r_F'(s) for s <= s0 with F' = F - M g e_z, and r(s0) + r_F(s) - r_F(s0) above; the chain with
    the mass on a node converges to it at O(h^2)."""
    from catenaria.statics import closed_forms as cf

    M, s0, F, SE = 0.4, 0.4, (0.3, 0.1), 20.0

    def case(N):
        return load_case({"string": {"stiffness": SE}, "gravity": {"g": 1.0}, "mesh": {"segments": N},
                          "masses": [{"s": s0, "mass": M}],
                          "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                                   "b": {"kind": "force", "force": list(F)}}})

    def exact(s):
        below = cf.end_force_shape(np.minimum(s, s0), 1.0, 1.0, SE, F[0], F[1] - M)
        above, at = cf.end_force_shape(s, 1.0, 1.0, SE, *F), cf.end_force_shape(np.array([s0]), 1.0, 1.0, SE, *F)
        x = np.where(s <= s0, below.x, below.x + above.x - at.x[0])
        z = np.where(s <= s0, below.z, below.z + above.z - at.z[0])
        return np.column_stack([x, z])

    errs = []
    for N in (25, 50, 100):
        sol = discrete_static(case(N))
        errs.append(np.max(np.abs(sol.position - exact(sol.s))))
    orders = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(np.abs(orders - 2.0) < 0.15), (errs, orders)
    assert errs[-1] < 1e-4


def test_a_heavy_clump_on_a_coarse_stiff_line_is_added_in_steps():
    """Newton from a start without the clump stalls at N = 40 and 50 (it did before the steps); added in steps it converges, onto the
    state the fine mesh agrees with (the clump's depth within the O(h^2) of the coarse mesh)."""
    from catenaria.discretisation.static_solve import discrete_static

    fine = discrete_static(load_case("cases/fields/mooring_current.toml", {"mesh.segments": 120}))
    z_fine = float(np.interp(40.0, fine.s, fine.position[:, -1]))
    for N in (40, 50):
        coarse = discrete_static(load_case("cases/fields/mooring_current.toml", {"mesh.segments": N}))
        z = float(np.interp(40.0, coarse.s, coarse.position[:, -1]))
        assert abs(z - z_fine) < 0.01 * (120.0 / N) ** 2
