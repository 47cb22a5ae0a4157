"""``string.compression = "tension_only"``: the continuous tension-only Kelvin-Voigt law ``T = max(0, T_el + c lam')``.

Independent truths: the law's definition and its dissipation inequality,
the closed form of a mass on two tension-only Kelvin-Voigt segments falling
and bouncing (against ``"slack"``'s own, different closed form), the energy
balance through many snaps on both integrators, the limits ``c -> 0`` and
"never slack", IMEX against IDA, and the bad input.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from catenaria.case import load_case
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain
from catenaria.errors import CaseError
from catenaria.integrate import simulate
from catenaria.physics.laws import Compression, LinearLaw, TabulatedLaw
from lines import random_line

from test_chain import TABLE, _case, _random_state
from test_imex import EA as SE, G as G_LINE, L, LAM, line as imex_line, positions

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

BRANCHES = ("pulls, spring stretched", "pulls, spring compressed", "slack, spring stretched",
            "slack, spring compressed")


def _branches(T, T_el):
    """Counts of the four branches of the law (``T`` the tension, ``T_el`` the unclipped spring tension)."""
    pulls, taut = T > 0.0, T_el > 0.0
    return [int(np.sum(pulls & taut)), int(np.sum(pulls & ~taut)), int(np.sum(~pulls & taut)),
            int(np.sum(~pulls & ~taut))]


# ----------------------------------------------------------------------------------------------- the law
def test_the_law_is_its_definition_and_dissipates():
    """T = max(0, SE (lam - 1) + c lam'); the stored tension T_el^+; q = (T - T_el^+) lam' >= 0 in every branch."""
    SE, tau = 3.0, 0.2
    c = SE * tau
    law = LinearLaw(SE, tau, "tension_only")
    rng = np.random.default_rng(11)
    lam, rate = rng.uniform(0.5, 1.5, 400), rng.normal(scale=2.0, size=400)
    st = law.evaluate(lam, rate)
    T_el = SE * (lam - 1.0)
    assert np.array_equal(st.tension, np.maximum(0.0, T_el + c * rate))
    assert np.array_equal(st.elastic, np.maximum(T_el, 0.0))
    assert min(_branches(st.tension, T_el)) > 20  # every branch met
    np.testing.assert_allclose(st.dissipation, (st.tension - np.maximum(T_el, 0.0)) * rate, rtol=1e-12, atol=1e-14)
    assert np.all(st.dissipation >= 0.0)
    # its derivatives: central differences of T and q in lam and lam' (away from the kinks)
    eps = 1e-7
    up, dn = law.evaluate(lam + eps, rate), law.evaluate(lam - eps, rate)
    rup, rdn = law.evaluate(lam, rate + eps), law.evaluate(lam, rate - eps)
    smooth = (np.abs(T_el + c * rate) > 1e-4) & (np.abs(T_el) > 1e-4)
    for got, fd in ((st.slope, (up.tension - dn.tension) / (2 * eps)),
                    (st.rate_coefficient, (rup.tension - rdn.tension) / (2 * eps)),
                    (st.elastic_slope, (up.elastic - dn.elastic) / (2 * eps)),
                    (st.dissipation_stretch, (up.dissipation - dn.dissipation) / (2 * eps)),
                    (st.dissipation_rate, (rup.dissipation - rdn.dissipation) / (2 * eps))):
        np.testing.assert_allclose(got[smooth], fd[smooth], rtol=1e-6, atol=1e-6)
    # at rest it is the slack law (the statics): the same static tension and stored energy
    slack = LinearLaw(SE, tau, "slack")
    at_rest = np.zeros_like(lam)
    assert np.array_equal(law.evaluate(lam, at_rest).tension, slack.evaluate(lam, at_rest).tension)
    assert np.array_equal(law.elastic_tension(lam), slack.elastic_tension(lam))
    assert np.array_equal(law.energy_density(lam), slack.energy_density(lam))
    assert law.slack and law.kernel_table().slack and law.kernel_table().mode == Compression.TENSION_ONLY


def test_compression_modes_of_the_former_flag():
    """``slack`` True/False (the former bool) still means SLACK/SPRING; a case's name gives its mode."""
    assert LinearLaw(2.0, 0.1, True).compression is Compression.SLACK
    assert LinearLaw(2.0, 0.1, False).compression is Compression.SPRING
    assert TabulatedLaw(np.array(TABLE)[:, 0], np.array(TABLE)[:, 1], 0.1, "tension_only").compression \
        is Compression.TENSION_ONLY
    assert not LinearLaw(2.0).slack and LinearLaw(2.0, 0.0, "slack").slack


@needs_numba
@pytest.mark.parametrize("law", [
    LinearLaw(2.5, 0.3, "tension_only"),
    TabulatedLaw(np.array(TABLE)[:, 0], np.array(TABLE)[:, 1], 0.2, "tension_only"),
    LinearLaw(2.5, 0.3, "slack"), LinearLaw(2.5, 0.3, "spring"),
], ids=["linear", "table", "linear-slack", "linear-spring"])
def test_law_kernel_is_bit_identical_to_evaluate_in_every_output(law):
    rng = np.random.default_rng(7)
    stretch = np.concatenate([rng.uniform(0.3, 3.0, 300), 1.0 + np.array([0.0, 0.1, 0.3, 1.0, 2.0])])
    rate = rng.normal(size=stretch.size)
    ref = law.evaluate(stretch, rate)
    got = np.array([kernels.law_point(s, q, 0.0, *law.kernel_table()) for s, q in zip(stretch, rate)]).T
    names = ("tension", "elastic", "slope", "rate_coefficient", "theta_coefficient", "taut", "elastic_slope",
             "dissipation", "dissipation_stretch", "dissipation_rate")
    for k, name in enumerate(names):
        np.testing.assert_array_equal(got[k], getattr(ref, name), err_msg=name)


def test_the_jacobian_tests_meet_every_branch():
    """test_chain / test_kernels check the Jacobian on these states (CONFIGS): all four branches are in them."""
    seen = np.zeros(4, int)
    for cfg in (("elastic", "fixed", 2, "tension_only"), ("elastic", "spring", 3, "tension_only"),
                ("elastic", "force", 2, "table-tension_only")):
        chain = Chain.from_case(_case(*cfg))
        y = _random_state(chain, np.random.default_rng(1))
        r, v, theta, _ = chain.unpack(y)
        seg = chain.segments(r, v, theta)
        unclipped = LinearLaw(2.0) if not cfg[3].startswith("table") else TabulatedLaw(
            np.array(TABLE)[:, 0], np.array(TABLE)[:, 1])
        seen += _branches(seg.tension, unclipped.elastic_tension(seg.length / chain.h))
    assert np.all(seen > 0), dict(zip(BRANCHES, seen))


@pytest.mark.parametrize("dim", [2, 3])
def test_imex_forces_are_the_chains_forces(dim):
    """The IMEX force kernel, each segment on the law's own branch: the chain's forces; its damping part dissipates D'.

    The branch of the continuous law is "pulls" (``T_el + c lam' > 0``: the
    kernel's switch function ``el``) or not; off, the stretched spring's
    stored share is cancelled by a dissipating one (power ``-T_el lam'``).
    """
    from catenaria.imex.forces import chain_forces, rhs_parameters

    end_b = [80.0, 0.0] if dim == 2 else [80.0, 5.0, 0.0]
    case = load_case({
        "string": {"length": L, "density": LAM, "stiffness": SE, "compression": "tension_only"},
        "gravity": {"g": 9.81}, "mesh": {"segments": 40},
        "ends": {"a": {"kind": "fixed", "position": [0.0] * dim}, "b": {"kind": "fixed", "position": end_b}},
        "damping": {"transverse_ratio": 0.05}, "initial": {"shape": "straight"},
    })
    chain = Chain.from_case(case)
    lay = chain.layout
    r, v = random_line(chain, dim, [0.9995, 1.0005], np.random.default_rng(3), speed=0.3)
    y = np.zeros(lay.size)
    B = lay.blocks(y)
    B[:, lay.r], B[:, lay.v] = r, v
    res = np.zeros(lay.size)
    chain.residual(0.0, y, np.zeros(lay.size), res)
    seg = chain.segments(r, v)
    assert min(_branches(seg.tension, SE * (seg.length / chain.h - 1.0))) > 0
    P = rhs_parameters(chain, case.gravity, 0.0)
    F, Fd = np.zeros(r.shape), np.zeros(r.shape)
    el, C, K = np.zeros(chain.N), np.zeros((chain.N, dim, dim)), np.zeros((chain.N, dim, dim))
    pulls = (seg.tension > 0.0).astype(float)
    chain_forces(r, v, pulls, P, F, Fd, el, C, K, True)
    assert np.array_equal(el > 0.0, pulls > 0.0)
    free = chain.free_nodes.astype(bool)
    scale = SE / 100
    assert np.allclose(F[free], -lay.blocks(res)[:, lay.v][free], rtol=1e-12, atol=1e-9 * scale)
    # the power of the damping part is the chain's dissipation rows (sum over every node: D' = diss)
    diss = -np.sum(lay.blocks(res)[:, lay.D])
    assert diss > 0.0
    assert float(-np.sum(Fd * v)) == pytest.approx(diss, rel=1e-9)


# ------------------------------------------------------------------------- a mass on two tension-only springs
EA, TAU, G, H = 50.0, 0.03, 9.81, 0.5  # SE, Kelvin-Voigt time, gravity, rest length of a segment (l = 1, N = 2)


def bouncer(compression, method="ida", tau=TAU, t_end=0.75, dt=0.0025, rtol=1e-10):
    """Both ends at the origin, N = 2: the middle node (mass lam h) hangs on two equal segments, a 1-D oscillator.

    It starts at rest half a rest length below the supports (both segments
    slack), falls freely, is caught by the two segments and bounces.
    """
    return load_case({
        "string": {"length": 2 * H, "density": 1.0, "stiffness": EA, "compression": compression},
        "gravity": {"g": G}, "mesh": {"segments": 2},
        "damping": {"drag": 0.0, "internal": tau, "transverse": 0.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.0, 0.0]}},
        "initial": {"shape": "straight", "perturbation": {"mode": 1, "amplitude": [0.0, -H / 2]}},
        "run": {"t_end": t_end, "output_interval": dt, "rtol": rtol, "atol": 1e-12, "method": method},
    })


def bouncer_closed_form(compression, t, tau=TAU):
    """Extension ``u = -z - h`` of each segment and its rate at the times ``t``, phase by phase in closed form.

    Node mass ``m = lam h``, per segment ``k = SE / h`` and ``c' = tau SE / h``.
    Free flight: ``u'' = g``. Contact (both segments pull, ``T = k u + c' u'``):
    ``u'' + 2 a u' + w0^2 u = g`` with ``w0^2 = 2 k / m``, ``a = c' / m``.
    Contact while ``u > 0`` for "slack" (the damper may push); while
    ``k u + c' u' > 0`` (i.e. ``u + tau u' > 0``) for "tension_only", so
    its contact starts before ``u = 0`` (the compressed springs lengthen fast)
    and ends before ``u = 0`` (they shorten fast). Returns ``u, u'`` and the
    phase changes ``[(t, u, u', "contact" | "flight")]``.
    """
    m = 1.0 * H
    w0 = math.sqrt(2 * EA / H / m)
    a = tau * EA / H / m
    wd = math.sqrt(w0**2 - a**2)
    pulls = (lambda u, v: u) if compression == "slack" else (lambda u, v: u + tau * v)

    def flight(s, u0, v0):
        return u0 + v0 * s + 0.5 * G * s * s, v0 + G * s

    def contact(s, u0, v0):
        A = u0 - G / w0**2
        Bc = (v0 + a * A) / wd
        ex = np.exp(-a * s)
        u = G / w0**2 + ex * (A * np.cos(wd * s) + Bc * np.sin(wd * s))
        v = ex * ((Bc * wd - a * A) * np.cos(wd * s) - (a * Bc + A * wd) * np.sin(wd * s))
        return u, v

    def next_change(motion, u0, v0, sign):
        """First s > 0 where ``pulls`` turns to ``sign`` (just after s = 0 it has sign ``-sign``; inf: never)."""
        grid = np.linspace(0.0, 2.0, 200001)[1:]
        f = sign * pulls(*motion(grid, u0, v0))
        if not np.any(f > 0):
            return math.inf  # caught for good: it rests on the segments
        k = int(np.argmax(f > 0))
        assert k > 0 and f[k - 1] <= 0
        return brentq(lambda s: pulls(*motion(s, u0, v0)), grid[k - 1], grid[k], xtol=1e-15, rtol=1e-15)

    u0, v0, t0, motion = -H / 2, 0.0, 0.0, flight
    changes = []
    u, v = np.empty_like(t), np.empty_like(t)
    while t0 <= t[-1]:
        s = next_change(motion, u0, v0, 1.0 if motion is flight else -1.0)
        inside = (t >= t0) & (t <= t0 + s)
        u[inside], v[inside] = motion(t[inside] - t0, u0, v0)
        if s == math.inf:
            break
        u0, v0 = motion(s, u0, v0)
        t0 += s
        motion = contact if motion is flight else flight
        changes.append((t0, float(u0), float(v0), "contact" if motion is contact else "flight"))
    return u, v, changes


@pytest.mark.parametrize("method", ["ida", "imex"])
def test_a_bouncing_mass_follows_its_closed_form(method):
    """Release and rebound of the tension-only law (u + tau u' = 0, before u = 0) and of "slack" (at u = 0).

    The coefficient of restitution (rebound speed / impact speed) comes out
    of the closed form; the two laws' differ, and each run follows its own.
    """
    t = None
    results = {}
    for compression in ("tension_only", "slack"):
        ds = simulate(bouncer(compression, method, rtol=1e-10 if method == "ida" else 1e-9), None,
                      progress=False).dataset()
        t = ds.time.values
        results[compression] = (-(ds.z.isel(s=1).values + H), -ds.vz.isel(s=1).values,
                                *bouncer_closed_form(compression, t))
    (u_to, v_to, cu_to, cv_to, ch_to), (u_sl, v_sl, cu_sl, cv_sl, ch_sl) = results["tension_only"], results["slack"]
    # the phases: impact speed, release and rebound speed (coefficient of restitution) of each law
    t_c, u_c, v_c, _ = ch_to[0]
    t_r, u_r, v_r, kind = ch_to[1]
    assert kind == "flight" and u_c < 0.0 < v_c and u_r > 0.0 > v_r  # caught before u = 0, let go before u = 0
    s_c, s_u, s_v, _ = ch_sl[0]
    s_r, s_ur, s_vr, _ = ch_sl[1]
    assert s_u == pytest.approx(0.0, abs=1e-12) and s_ur == pytest.approx(0.0, abs=1e-12)
    restitution_to, restitution_sl = -v_r / v_c, -s_vr / s_v
    assert abs(restitution_to - restitution_sl) > 0.02  # the two laws differ visibly
    assert ch_to[2][0] < t[-1] and ch_sl[2][0] < t[-1]  # the runs see the second catch too
    for u, v, cu, cv in ((u_to, v_to, cu_to, cv_to), (u_sl, v_sl, cu_sl, cv_sl)):
        assert np.max(np.abs(u - cu)) < 2e-7 * H
        assert np.max(np.abs(v - cv)) < 2e-6 * math.sqrt(G * H)
    assert np.max(np.abs(u_to - cu_sl)) > 1e-2 * H  # each law's closed form tells the runs apart
    # the rebound speed of the run: its velocity in the flight after the release, carried back to t_r
    flying = (t > t_r + 1e-3) & (t < ch_to[2][0] - 1e-3)
    assert np.sum(flying) > 5
    np.testing.assert_allclose(v_to[flying] - G * (t[flying] - t_r), v_r, rtol=1e-5)


def test_bouncing_limit_of_no_damping_is_slack():
    """c -> 0: the tension-only run converges to the slack run (at least first order in tau; measured second)."""
    gaps = []
    for tau in (1e-3, 1e-4):
        runs = [simulate(bouncer(comp, tau=tau, t_end=0.6, rtol=1e-9), None, progress=False).dataset()
                for comp in ("tension_only", "slack")]
        gaps.append(float(np.max(np.abs(runs[0].z.values - runs[1].z.values))))
    assert gaps[1] < 0.2 * gaps[0] and gaps[1] < 1e-3 * H, gaps


# -------------------------------------------------------------------------- the release of a stiff line
def line(N=20, compression="tension_only", **run):
    """test_imex's stiff benchmark line (released from the straight slack start), with this law."""
    return imex_line(N, **run).updated({"string.compression": compression})


@pytest.mark.parametrize("method", ["ida", "imex"])
def test_energy_balance_through_the_snaps(method):
    """kinetic + elastic + gravitational + dissipated - work constant through every segment's snap."""
    ds = simulate(line(method=method, rtol=1e-7, atol=1e-10, output_interval=0.05), None, progress=False).dataset()
    E = ds.kinetic + ds.elastic + ds.gravitational + ds.dissipated - ds.work
    scale = float(np.abs(ds.gravitational).max())
    assert float(np.min(ds.segment_stretch.values.max(axis=0))) > 1.0  # every segment has snapped taut
    assert float(ds.dissipated[-1]) > 0.1 * scale  # the snaps dissipate: the check is not trivial
    assert float(np.abs(E - E[0]).max()) / scale < 1e-4


@pytest.fixture(scope="module")
def ida_reference():
    return positions(simulate(line(method="ida", rtol=1e-10, atol=1e-12), None, progress=False).dataset())


@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_imex_agrees_with_ida_on_the_release(ida_reference, rtol):
    result = simulate(line(method="imex", rtol=rtol, atol=min(1e-9, 1e-2 * rtol)), None, progress=False)
    assert result.stats["solver_imex_steps"] > 0 and result.stats["solver_imex_switches"] > 0  # kinks located
    error = float(np.max(np.linalg.norm(positions(result.dataset()) - ida_reference, axis=-1))) / L
    assert error <= 10 * rtol


def test_a_line_that_never_goes_slack_is_the_slack_line():
    """Taut everywhere at all times (pre-stretched, plucked gently): the same law as "slack", the same run."""
    case = {
        "string": {"length": L, "density": LAM, "stiffness": SE},
        "gravity": {"g": G_LINE}, "mesh": {"segments": 20},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [1.001 * L, 0.0]}},
        "initial": {"shape": "straight", "perturbation": {"mode": 2, "amplitude": [0.0, 0.05]}},
        "run": {"t_end": 2.0, "output_interval": 0.02, "rtol": 1e-8, "method": "ida"},
    }
    out = {}
    for comp in ("tension_only", "slack"):
        case["string"]["compression"] = comp
        out[comp] = simulate(load_case(case), None, progress=False).dataset()
    assert float(out["tension_only"].segment_tension.min()) > 0.2 * SE * 1e-3  # never near slack
    np.testing.assert_allclose(positions(out["tension_only"]), positions(out["slack"]), rtol=0, atol=1e-12 * L)


# ------------------------------------------------------------------------------------------------ bad input
def test_tension_only_is_for_the_elastic_model():
    with pytest.raises(CaseError) as err:
        load_case({"string": {"model": "redistribution", "compression": "tension_only"}})
    message = str(err.value)
    assert "\n" not in message.strip()
    assert "string.compression" in message and "'tension_only'" in message and "'spring'" in message


def test_an_unknown_compression_names_the_allowed_values():
    with pytest.raises(CaseError) as err:
        load_case({"string": {"compression": "tension-only"}})
    message = str(err.value)
    assert "string.compression" in message
    for allowed in ("spring", "slack", "tension_only"):
        assert allowed in message


def test_statics_and_modes_are_the_slack_ones():
    """At rest lam' = 0: "tension_only"'s static state and natural modes are "slack"'s (a consistency check: a taut
    static state is the same for every law, so this cannot tell the laws apart; the law-level test does)."""
    import catenaria as cat

    base = line(N=30, compression="slack")
    other = base.updated({"string.compression": "tension_only"})
    a, b = cat.discrete_static(base), cat.discrete_static(other)
    np.testing.assert_array_equal(a.position, b.position)
    ma, mb = cat.modes(base, 4), cat.modes(other, 4)
    np.testing.assert_array_equal(ma.frequency.values, mb.frequency.values)
