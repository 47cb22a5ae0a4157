"""Analysis of run files: estimators on synthetic files with known answers, and on real runs."""

import math
import re

import numpy as np
import pytest

from catenaria import analysis as an
from catenaria.case import load_case
from catenaria.cli import main
from catenaria.compare import compare_to_static
from catenaria.discretisation.static_solve import discrete_static
from catenaria.integrate import simulate
from catenaria.output import RunWriter, open_output

BOTH_FIXED = {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}}
NO_DAMPING = {"drag": 0.0, "internal": 0.0, "transverse": 0.0}
SETTLING = {"string": {"stiffness": 2.0}, "mesh": {"segments": 30}, "ends": BOTH_FIXED,
            "initial": {"shape": "parabola"},
            "run": {"t_end": 40, "output_interval": 0.1, "stop_when_settled": True}}

# the synthetic damped oscillation: known rate, frequency, amplitude, energy drift
GAMMA, FREQ, AMP, DRIFT = 0.25, 1.3, 0.02, 1e-3


def write_synthetic(path, gamma=GAMMA, freq=FREQ, amp=AMP, drift=DRIFT, t_end=12.0, dt=0.04):
    """A run file whose state is static + amp sin(pi s / l) exp(-gamma t) cos(2 pi f t) along z.

    Written with RunWriter in the file layout; the energies are built by hand:
    kinetic from the node masses and velocities, elastic = const - kinetic (a
    conserving exchange), and a work term drift * t, so the balance error is
    exactly -drift * t.
    """
    case = load_case({**SETTLING, "run": {"t_end": t_end, "output_interval": dt}})
    st = discrete_static(case)
    N, l = case.mesh.segments, case.string.length
    s = np.linspace(0.0, l, N + 1)
    mass = np.full(N + 1, case.string.density * l / N)
    mass[[0, -1]] *= 0.5
    shape = np.sin(np.pi * s / l)
    w = 2 * np.pi * freq
    E0 = 1.0
    # one flush at the end: per-record syncs would dominate the test time
    with RunWriter(path, case, s, 2, sync_every=10**9, sync_seconds=1e9) as writer:
        for t in np.arange(0.0, t_end + dt / 2, dt):
            q = amp * math.exp(-gamma * t) * math.cos(w * t)
            qdot = amp * math.exp(-gamma * t) * (-gamma * math.cos(w * t) - w * math.sin(w * t))
            pos = st.position.copy()
            pos[:, 1] += q * shape
            vel = np.zeros_like(pos)
            vel[:, 1] = qdot * shape
            K = 0.5 * float(np.sum(mass * vel[:, 1] ** 2))
            writer.append(t, {
                "position": pos, "velocity": vel, "stretch": st.stretch, "tension": st.tension,
                "segment_stretch": st.segment_stretch, "segment_tension": st.segment_tension,
                "theta": 0.0, "length_error": 0.0, "gravity": 1.0, "kinetic": K, "elastic": E0 - K,
                "gravitational": -0.25, "dissipated": 0.0, "work": drift * t,
                "force_a": st.force_a, "force_b": st.force_b,
            })
        writer.set_status("complete", "synthetic")
    return case, st


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("synthetic") / "synthetic.nc"
    write_synthetic(path)
    with open_output(path) as ds:
        yield ds.load()


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    path = tmp_path_factory.mktemp("settled") / "settled.nc"
    result = simulate(load_case(SETTLING), path, progress=False)
    assert result.status == "settled"
    return path


def test_decay_rate_of_synthetic_distance_and_kinetic_energy(synthetic):
    dist = an.distance_to_static(synthetic)
    assert dist.attrs["static_method"] == "discrete"
    # the static limit of the recorded case is the base state: distance = |q| at mid-span
    assert dist["max_distance"].attrs["units"] == "m"
    fit = an.decay_rate(dist["max_distance"])
    assert fit["rate"].attrs["units"] == "s-1"
    assert fit.attrs["method"] == "peaks"
    assert abs(float(fit["rate"]) / GAMMA - 1) < 0.01
    assert float(fit["rate_uncertainty"]) < 0.01 * GAMMA
    assert abs(float(fit["amplitude"]) / AMP - 1) < 0.01
    # a kinetic energy decays at twice the amplitude rate
    fit_k = an.decay_rate(synthetic["kinetic"])
    assert abs(float(fit_k["rate"]) / (2 * GAMMA) - 1) < 0.01


def test_frequency_of_synthetic_oscillation(synthetic):
    fr = an.oscillation_frequency(synthetic, "z", s=0.5)
    assert fr["frequency"].attrs["units"] == "Hz"
    f = float(fr["frequency"].squeeze())
    assert abs(f / FREQ - 1) < 0.01
    assert float(fr["frequency_uncertainty"].squeeze()) < 0.001 * FREQ
    assert abs(float(fr["damping_rate"].squeeze()) / GAMMA - 1) < 0.01
    # the spectrum peak alone is already close; the fit is what makes it exact
    assert abs(float(fr["spectral_frequency"].squeeze()) / FREQ - 1) < 0.05
    # default node: the one that moves most (mid-span)
    assert float(an.oscillation_frequency(synthetic)["s"].squeeze()) == pytest.approx(0.5)


def test_settle_time_of_synthetic(synthetic):
    dist = an.distance_to_static(synthetic)["max_distance"]
    tol = 1e-3
    t_env = math.log(AMP / tol) / GAMMA  # when the envelope crosses tol
    ts = float(an.settle_time(dist, tol))
    assert t_env - 0.5 / FREQ - 0.05 < ts <= t_env + 0.05
    assert math.isnan(float(an.settle_time(dist, 1e-9)))  # never reached within the run
    assert float(an.settle_time(dist, 1.0)) == 0.0


def test_energy_budget_of_synthetic(synthetic):
    eb = an.energy_budget(synthetic)
    t = synthetic["time"]
    assert eb["total"].attrs["units"] == "J"
    assert np.allclose(eb["balance_error"], -DRIFT * t, rtol=0, atol=1e-12)
    assert eb.attrs["energy_scale"] == pytest.approx(1.0)  # |elastic| is the largest term
    assert eb.attrs["max_relative_balance_error"] == pytest.approx(DRIFT * float(t[-1]))


def test_end_forces_and_peak_tension_of_synthetic(synthetic):
    f = an.end_forces(synthetic)
    assert f["force_a_magnitude"].attrs["units"] == "N"
    assert np.allclose(f["force_a_magnitude"], np.hypot(synthetic.force_a_x, synthetic.force_a_z))
    pk = an.peak_tension(synthetic)
    assert float(pk) == pytest.approx(float(synthetic.tension.max()))
    assert float(pk["s"]) in (0.0, 1.0)  # the static tension is largest at the supports
    assert pk.attrs["units"] == "N"


def test_taut_string_frequency_matches_the_wave_equation(tmp_path):
    l, lam, SE, L = 1.0, 1.0, 10.0, 1.2
    case = load_case({
        "string": {"stiffness": SE, "length": l, "density": lam}, "gravity": {"g": 0.0},
        "mesh": {"segments": 20}, "damping": NO_DAMPING,
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [L, 0.0]}},
        "initial": {"shape": "straight", "perturbation": {"amplitude": [0.0, 1e-4], "mode": 1}},
        "run": {"t_end": 4.0, "output_interval": 0.02, "rtol": 1e-9, "atol": 1e-13},
    })
    result = simulate(case, tmp_path / "taut.nc", progress=False)
    T = SE * (L / l - 1)
    lam_s = lam * l / L
    f_theory = math.sqrt(T / lam_s) / (2 * L)
    with open_output(result.path) as ds:
        fr = an.oscillation_frequency(ds, "z", s=0.5)
    f = float(fr["frequency"].squeeze())
    assert abs(f / f_theory - 1) < 5e-3
    assert float(fr["frequency_uncertainty"].squeeze()) < 1e-3 * f_theory
    assert abs(float(fr["damping_rate"].squeeze())) < 1e-3  # undamped


def test_distance_of_settled_run_matches_compare(settled, capsys):
    with open_output(settled) as ds:
        ds = ds.load()
    # the default (discrete) reference, passed to compare_to_static: identical numbers
    static = an.static_limit(ds)
    dist = an.distance_to_static(ds, static)
    ref = compare_to_static(ds, static=static)
    for key in ("max_distance", "rms_distance", "max_stretch_difference", "max_tension_difference",
                "force_a_difference_norm", "force_b_difference_norm"):
        assert float(dist[key][-1]) == pytest.approx(ref[key], rel=1e-12, abs=1e-300)
    assert float(dist["max_distance"][-1]) < 1e-8  # settled onto the discrete equilibrium
    # `catenaria compare` (closed-form reference) prints the closed-form distance
    assert main(["compare", str(settled)]) == 0
    out = capsys.readouterr().out
    printed = re.search(r"node distance\s+max (\S+)\s+RMS (\S+)", out)
    closed = an.distance_to_static(ds, "closed_form")
    assert printed.group(1) == f"{float(closed['max_distance'][-1]):.3e}"
    assert printed.group(2) == f"{float(closed['rms_distance'][-1]):.3e}"
    # the closed form differs from the discrete chain by the discretisation error only
    assert 1e-6 < float(closed["max_distance"][-1]) < 1e-2 * load_case(SETTLING).string.length


def test_relaxation_metrics_of_settled_run(settled):
    with open_output(settled) as ds:
        m = an.relaxation_metrics(ds)
        decay = an.decay_rate(an.distance_to_static(ds)["max_distance"])
    assert m.attrs["notes"] == ""
    assert m["settle_time"].attrs["units"] == "s"
    assert 0 < float(m["settle_time"]) < float(ds["time"][-1])
    assert float(m["final_max_distance"]) < 1e-8
    # the kinetic energy decays at twice the rate of the distance
    k, d = float(m["kinetic_decay_rate"]), float(m["distance_decay_rate"])
    assert d == float(decay["rate"]) and abs(k / (2 * d) - 1) < 0.1
    assert float(m["max_relative_balance_error"]) < 1e-5
    assert float(m["frequency"]) > 0
