"""Modal analysis (catenaria.modes) against independent theory.

* hanging chain (one end fixed, other free): omega_n = (alpha_n / 2) sqrt(g / L),
  alpha_n the zeros of J0, second-order convergence; and the chain's own
  transverse tridiagonal problem built here by hand;
* taut string: the discrete chain's exact dispersion (2N/pi) sin(n pi / 2N),
  transverse and longitudinal, and the damping laws of docs/formulation.md;
* shallow sagged cable (sag/span = 1/50): Irvine-Caughey out-of-plane,
  antisymmetric and first symmetric in-plane modes on both sides of the
  lambda^2 = 4 pi^2 crossover; the redistribution wire reaches the
  inextensible limit tan(beta/2) = beta/2 through its length constraint.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la
from scipy.optimize import brentq
from scipy.special import jn_zeros

import catenaria as cat
from catenaria import modal
from catenaria.discretisation.mesh import Mesh

UNDAMPED = {"drag": 0.0, "internal": 0.0, "transverse": 0.0}


def _origin(dim: int) -> list[float]:
    return [0.0] * dim


def hanging(N: int, *, model: str = "elastic", SE: float = 1e6, dim: int = 2, damping=UNDAMPED) -> cat.Case:
    return cat.load_case({
        "string": {"model": model, "stiffness": SE},
        "ends": {"a": {"kind": "fixed", "position": _origin(dim)}, "b": {"kind": "free"}},
        "mesh": {"segments": N}, "damping": damping, "initial": {"shape": "static"},
    })


def taut(N: int, *, stretch: float = 1.01, SE: float = 50.0, dim: int = 2, damping=UNDAMPED) -> cat.Case:
    b = _origin(dim)
    b[0] = stretch
    return cat.load_case({
        "string": {"stiffness": SE}, "gravity": {"g": 0.0},
        "ends": {"a": {"kind": "fixed", "position": _origin(dim)}, "b": {"kind": "fixed", "position": b}},
        "mesh": {"segments": N}, "damping": damping, "initial": {"shape": "static"},
    })


def bessel(n: int) -> np.ndarray:
    return jn_zeros(0, n) / 2.0  # g = L = 1


# ---------------------------------------------------------------- hanging chain
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_hanging_chain_bessel_frequencies(model):
    """N = 200: modes 1-4 within 0.1 % of (alpha_n/2) sqrt(g/L); mode 5 needs N = 400 (see the order test)."""
    SE = 1e6 if model == "elastic" else 1e4
    w200 = cat.modes(hanging(200, model=model, SE=SE), count=5).angular_frequency.values
    err200 = np.abs(w200 / bessel(5) - 1)
    assert np.all(err200[:4] < 1e-3), err200
    w400 = cat.modes(hanging(400, model=model, SE=SE), count=5).angular_frequency.values
    err400 = np.abs(w400 / bessel(5) - 1)
    assert np.all(err400 < 1e-3), err400


@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_hanging_chain_on_a_tension_graded_mesh_meets_modes_1_to_5_at_N_200(model):
    """mesh.spacing = 'tension' (nodes per local wavelength): modes 1-5 within 0.1 % at N = 200, second order."""
    SE = 1e6  # w l / SE = 1e-6: the stretch's own shift of the frequencies stays below the h^2 error
    errs = []
    for N in (100, 200, 400):
        case = hanging(N, model=model, SE=SE).updated({"mesh.spacing": "tension"})
        w = cat.modes(case, count=5).angular_frequency.values
        errs.append(np.abs(w / bessel(5) - 1))
    errs = np.array(errs)
    assert np.all(errs[1] < 1e-3), errs[1]  # N = 200
    order = np.log2(errs[:-1] / errs[1:])
    # asymptotic order (200 -> 400); mode 1 sits at the chain's stretch floor (w l / SE) and is left out
    assert np.all(np.abs(order[-1, 1:] - 2.0) < 0.1), order


def test_hanging_chain_second_order():
    errs = []
    for N in (50, 100, 200):
        w = cat.modes(hanging(N), count=5).angular_frequency.values
        errs.append(np.abs(w / bessel(5) - 1))
    errs = np.array(errs)
    order = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(order - 2.0) < 0.1), order


def test_hanging_chain_matches_hand_built_transverse_chain():
    """Independent of the Jacobian: the small transverse motion of the hanging chain, built by hand.

    Node masses lam h (half at the free end), segment j carries the weight
    below it, T_j = g lam h (N - j - 1/2); m_i u_i'' = T_i (u_{i+1} - u_i)/h - T_{i-1} (u_i - u_{i-1})/h.
    The chain's small stretch (w l / SE = 1e-6) shifts the frequencies by ~1e-6.
    """
    N = 60
    h = 1.0 / N
    T = h * (N - np.arange(N) - 0.5)
    k = T / h  # spring constants of the segments for transverse motion
    K = np.zeros((N, N))  # free nodes 1..N
    for j in range(N):  # segment j joins nodes j, j+1 (node 0 fixed)
        for a in (j, j + 1):
            for b in (j, j + 1):
                if a >= 1 and b >= 1:
                    K[a - 1, b - 1] += k[j] * (1 if a == b else -1)
    m = np.full(N, h)
    m[-1] = h / 2
    expected = np.sqrt(la.eigh(K, np.diag(m), eigvals_only=True)[:6])
    ds = cat.modes(hanging(N, dim=3), count=12)
    out = ds.where(ds.polarisation == "out-of-plane", drop=True).angular_frequency.values[:6]
    np.testing.assert_allclose(out, expected, rtol=5e-6)
    inplane = ds.where(ds.polarisation == "in-plane", drop=True).angular_frequency.values[:6]
    np.testing.assert_allclose(inplane, expected, rtol=5e-6)


# ---------------------------------------------------------------- taut string
def _dispersion(N: int, n: np.ndarray) -> np.ndarray:
    return 2 * N / np.pi * np.sin(n * np.pi / (2 * N))


def test_taut_string_dispersion_transverse_and_longitudinal():
    N, stretch, SE = 40, 1.01, 50.0
    ds = cat.modes(taut(N, stretch=stretch, SE=SE), count=12)
    T = SE * (stretch - 1.0)
    n = np.arange(1, N)  # N - 1 free nodes per direction
    transverse = np.pi * np.sqrt(T / (1.0 / stretch)) / stretch * _dispersion(N, n)  # lam_stretched = 1/stretch
    longitudinal = np.pi * np.sqrt(SE) * _dispersion(N, n)
    expected = np.sort(np.r_[transverse, longitudinal])[:12]
    np.testing.assert_allclose(ds.angular_frequency.values, expected, rtol=1e-9)
    # the longitudinal ones move along x only, the transverse ones along z only
    is_long = np.isin(np.round(ds.angular_frequency.values, 9), np.round(longitudinal, 9))
    assert is_long.any() and (~is_long).any()
    x_share = (ds.shape_x**2).sum("s") / ((ds.shape_x**2 + ds.shape_z**2).sum("s"))
    np.testing.assert_allclose(x_share.values[is_long], 1.0, atol=1e-9)
    np.testing.assert_allclose(x_share.values[~is_long], 0.0, atol=1e-9)
    # symmetric system: mode n of each branch is symmetric for odd n (vertical displacement / x antisymmetric)
    assert set(ds.symmetry.values) <= {"symmetric", "antisymmetric"}


def test_taut_string_3d_degenerate_families_labelled():
    ds = cat.modes(taut(40, dim=3), count=6)
    pol = list(ds.polarisation.values)
    assert pol.count("in-plane") == 3 and pol.count("out-of-plane") == 3
    w = ds.angular_frequency.values
    np.testing.assert_allclose(w[0::2], w[1::2], rtol=1e-10)  # pairs: same frequency, one of each family
    oop = ds.out_of_plane_fraction.values
    np.testing.assert_allclose(np.sort(oop), [0, 0, 0, 1, 1, 1], atol=1e-12)


def test_damping_laws_on_the_taut_string():
    """drag c: every mode at c/2; Kelvin-Voigt tau: longitudinal at tau w^2/2; transverse relaxation tau_t: tau_t w^2/2."""
    N = 30
    ds = cat.modes(taut(N, damping={"drag": 0.3, "internal": 0.0, "transverse": 0.0}), count=8)
    np.testing.assert_allclose(ds.decay_rate.values, 0.15, rtol=1e-9)
    w = ds.angular_frequency.values
    np.testing.assert_allclose(ds.damped_angular_frequency.values, np.sqrt(w**2 - 0.15**2), rtol=1e-9)
    tau, tau_t = 1e-3, 2e-3
    ds = cat.modes(taut(N, damping={"drag": 0.0, "internal": tau, "transverse": tau_t}), count=8)
    w = ds.angular_frequency.values
    x_share = ((ds.shape_x**2).sum("s") / ((ds.shape_x**2 + ds.shape_z**2).sum("s"))).values
    expected = np.where(x_share > 0.5, tau, tau_t) * w**2 / 2
    np.testing.assert_allclose(ds.decay_rate.values, expected, rtol=1e-8)
    assert np.all(ds.damped_shape_correlation.values > 1 - 1e-9)


def test_sparse_path_equals_dense_path(monkeypatch):
    """The shift-invert (eigsh / eigs) path and LAPACK give the same modes, both models."""
    # moderate SE: LAPACK loses ~eps ||K|| / omega_1^2 of the low eigenvalues, shift-invert does not
    damping = {"drag": 0.4, "internal": 0.01, "transverse": 0.02}
    for case in (hanging(80, SE=1e3, damping=damping), hanging(80, model="redistribution", SE=1e3, damping=damping)):
        sparse = cat.modes(case, count=5)
        monkeypatch.setattr(modal, "DENSE_LIMIT", 10**6)
        dense = cat.modes(case, count=5)
        monkeypatch.undo()
        for v in ("angular_frequency", "decay_rate", "damped_angular_frequency"):
            np.testing.assert_allclose(sparse[v].values, dense[v].values, rtol=1e-8, err_msg=v)
        np.testing.assert_allclose(np.abs(sparse.shape_x.values), np.abs(dense.shape_x.values), atol=1e-7)


def test_shapes_mass_normalised_and_orthogonal():
    ds = cat.modes(hanging(100, model="redistribution", SE=1e3, dim=3), count=6)
    m = np.full(101, 1.0 / 100)
    m[[0, -1]] /= 2
    phi = np.stack([ds[f"shape_{c}"].values for c in "xyz"], axis=-1)  # (mode, s, dim)
    gram = np.einsum("s,asd,bsd->ab", m, phi, phi)
    np.testing.assert_allclose(gram, np.eye(6), atol=1e-9)
    np.testing.assert_allclose(phi[:, 0, :], 0.0)  # the held end does not move
    peak = np.max(np.linalg.norm(phi, axis=2), axis=1)
    np.testing.assert_allclose(ds.modal_mass.values, 1 / peak**2)


def test_redistribution_modes_keep_the_length():
    """Every redistribution mode is tangent to the constraint sum L = l: d(sum L) = grad . phi = 0."""
    ds = cat.modes(hanging(100, model="redistribution", SE=1e3), count=6)
    r = np.column_stack([ds.x.values, ds.z.values])
    e = np.diff(r, axis=0)
    e /= np.linalg.norm(e, axis=1)[:, None]
    for k in ds.mode.values:
        phi = np.column_stack([ds.shape_x.sel(mode=k).values, ds.shape_z.sel(mode=k).values])
        dL = np.sum(np.einsum("ij,ij->i", e, np.diff(phi, axis=0)))
        assert abs(dL) < 1e-10 * np.max(np.abs(phi))


# ---------------------------------------------------------------- Irvine-Caughey
def _irvine_case(ratio: float, lam2: float, N: int, dim: int) -> cat.Case:
    """Both ends fixed at equal height, span 1, w = 1: EA chosen for Irvine's lambda^2 ~ lam2."""
    H = 1.0 / (8 * ratio)
    EA = lam2 * H * (1 + 8 * ratio**2) / (8 * ratio) ** 2
    length = (1 + 8 / 3 * ratio**2) / (1 + H / EA)  # parabola length, less the elastic stretch
    b = _origin(dim)
    b[0] = 1.0
    return cat.load_case({
        "string": {"stiffness": EA, "length": length},
        "ends": {"a": {"kind": "fixed", "position": _origin(dim)}, "b": {"kind": "fixed", "position": b}},
        "mesh": {"segments": N}, "damping": UNDAMPED, "initial": {"shape": "static"},
    })


def _first_symmetric_beta(lam2: float) -> float:
    """First root of tan(beta/2) = beta/2 - (4/lam2)(beta/2)^3 in (pi, 3 pi)."""
    g = lambda b: np.tan(b / 2) - b / 2 + 4 / lam2 * (b / 2) ** 3  # noqa: E731
    return brentq(g, np.pi * (1 + 1e-9), 3 * np.pi * (1 - 1e-9))


@pytest.mark.parametrize("lam2", [10.0, 100.0])
def test_irvine_caughey_shallow_cable(lam2):
    case = _irvine_case(1 / 50, lam2, 200, 3)
    ds = cat.modes(case, count=10)
    span, EA = 1.0, case.string.stiffness
    H = float(abs(ds.force_a_x))
    f = float(-ds.z.min()) / span
    assert f <= 1 / 50 * (1 + 1e-3)
    mass = case.string.mass / span  # per unit span (shallow theory)
    Le = span * (1 + 8 * f**2)
    lam2_actual = (mass * span / H) ** 2 * span * EA / (H * Le)
    assert (lam2_actual - 4 * np.pi**2) * (lam2 - 4 * np.pi**2) > 0  # on the intended side of the crossover
    w0 = np.pi / span * np.sqrt(H / mass)
    tol = 8 * f**2  # the shallow approximation neglects terms of relative size (slope)^2 ~ 8 (sag/span)^2
    w = ds.angular_frequency.values / w0
    pol, sym = ds.polarisation.values, ds.symmetry.values
    oop = w[pol == "out-of-plane"]
    np.testing.assert_allclose(oop[:4], np.arange(1, 5), rtol=tol)
    anti = w[(pol == "in-plane") & (sym == "antisymmetric")]
    np.testing.assert_allclose(anti[:2], 2 * np.arange(1, 3), rtol=tol)
    first_sym = w[(pol == "in-plane") & (sym == "symmetric")][0]
    beta = _first_symmetric_beta(lam2_actual)
    np.testing.assert_allclose(first_sym, beta / np.pi, rtol=tol)
    # the crossover: below 4 pi^2 the symmetric mode is the lowest in-plane one, above it the antisymmetric
    first_inplane = sym[pol == "in-plane"][0]
    assert first_inplane == ("symmetric" if lam2 < 4 * np.pi**2 else "antisymmetric")


def test_redistribution_wire_reaches_the_inextensible_irvine_limit():
    """Length constraint on: the first symmetric in-plane mode tends to tan(beta/2) = beta/2 (lambda^2 -> inf)."""
    f = 1 / 50
    length = 1 + 8 / 3 * f**2
    case = cat.load_case({
        "string": {"model": "redistribution", "stiffness": 1e4, "length": length},
        "ends": {"a": {"kind": "fixed", "position": [0, 0]}, "b": {"kind": "fixed", "position": [1, 0]}},
        "mesh": {"segments": 200}, "damping": UNDAMPED, "initial": {"shape": "static"},
    })
    ds = cat.modes(case, count=4)
    H = float(abs(ds.force_a_x))
    sag = float(-ds.z.min())
    w0 = np.pi * np.sqrt(H / length)
    g = lambda b: np.tan(b / 2) - b / 2  # noqa: E731
    beta = brentq(g, np.pi * (1 + 1e-9), 3 * np.pi * (1 - 1e-9))
    sym = ds.angular_frequency.values[ds.symmetry.values == "symmetric"][0] / w0
    np.testing.assert_allclose(sym, beta / np.pi, rtol=8 * sag**2)


def test_modes_count_validation():
    with pytest.raises(cat.CaseError, match="count"):
        cat.modes(hanging(10), count=0)
    with pytest.raises(cat.CaseError, match="allowed 1..20"):
        cat.modes(hanging(10), count=21)


def test_initial_mode_keys_validated():
    base = {"ends": {"a": {"kind": "fixed", "position": [0, 0]}, "b": {"kind": "free"}}, "mesh": {"segments": 10}}
    with pytest.raises(cat.CaseError, match="shape = 'static'"):
        cat.load_case({**base, "initial": {"shape": "straight", "mode": {"number": 1, "amplitude": 0.01}}})
    with pytest.raises(cat.CaseError, match="number"):
        cat.load_case({**base, "initial": {"shape": "static", "mode": {"number": 0, "amplitude": 0.01}}})
    from catenaria.initial import initial_positions

    ramped = cat.load_case({**base, "gravity": {"ramp_time": 1.0},
                            "initial": {"shape": "static", "velocity_mode": {"number": 1, "amplitude": 0.01}}})
    with pytest.raises(cat.CaseError, match="ramp_time"):
        initial_positions(ramped, Mesh.from_case(ramped))


def test_initial_mode_displacement_and_kept_length():
    """Start = static + a phi_k (largest node displacement a): exact for the elastic string; the
    redistribution start is rescaled to keep sum L = l, a correction of second order in a."""
    from catenaria.initial import initial_positions

    for model in ("elastic", "redistribution"):
        errors = []
        for a in (0.01, 0.005):
            case = hanging(30, model=model, SE=1e3).updated({"initial.mode": {"number": 2, "amplitude": a}})
            r, v, _ = initial_positions(case, Mesh.from_case(case))
            ds = cat.modes(case, count=2)
            d = r - np.column_stack([ds.x.values, ds.z.values])
            errors.append(np.max(np.abs(d - a * modal.mode_shape(ds, 2))))
            assert not np.any(v)
            if model == "redistribution":
                assert abs(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)) - 1.0) < 1e-12
        if model == "elastic":
            assert max(errors) < 1e-14
        else:
            assert 3.5 < errors[0] / errors[1] < 4.5, errors


def test_cli_modes_writes_a_cf_file(tmp_path):
    from catenaria.cli import main

    case = tmp_path / "hang.toml"
    case.write_text('[ends.a]\nkind = "fixed"\nposition = [0.0, 0.0]\n[ends.b]\nkind = "free"\n'
                    '[string]\nstiffness = 1e6\n[mesh]\nsegments = 40\n')
    out = tmp_path / "modes.nc"
    assert main(["modes", str(case), "-o", str(out), "--count", "4"]) == 0
    ds = modal.open_modes(out)
    assert ds.attrs["Conventions"].startswith("CF-") and ds.attrs["kind"] == "modes"
    assert ds.sizes["mode"] == 4 and ds.sizes["s"] == 41
    for name in ("frequency", "angular_frequency", "decay_rate", "modal_mass", "shape_x", "shape_z"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
    api = cat.modes(cat.load_case(case), count=4)
    for name in ("angular_frequency", "decay_rate", "shape_x", "shape_z", "x", "z"):
        np.testing.assert_array_equal(ds[name].values, api[name].values)
    assert list(ds.polarisation.values) == list(api.polarisation.values)
    assert main(["modes", str(case), "-o", str(out), "--count", "4"]) == 2  # exists, no --overwrite
    assert main(["modes", str(case), "-o", str(tmp_path / "m2.nc"), "--count", "0"]) == 2
    static = tmp_path / "static.nc"
    assert main(["statics", str(case), "-o", str(static)]) == 0
    with pytest.raises(cat.CaseError, match="not a catenaria modes file"):
        modal.open_modes(static)
    with pytest.raises(cat.CaseError, match="not a readable netCDF"):
        modal.open_modes(case)


def test_mode_figures(tmp_path):
    """The mode-shape and frequency-sweep figures render at their nominal size."""
    from PIL import Image

    from catenaria import figures

    cases = [taut(20, stretch=st, damping={"drag": 0.1, "internal": 0.0, "transverse": 0.0}) for st in (1.01, 1.04)]
    runs = [cat.modes(c, count=4) for c in cases]
    for name, fig in (("modes", figures.mode_shapes(runs[0])),
                      ("frequency_sweep", figures.frequency_sweep(runs, [1.01, 1.04], "chord / l"))):
        path = figures.save(fig, tmp_path / f"{name}.png")
        with Image.open(path) as im:
            w, h = figures.SIZES[name]
            assert im.size == (round(w * figures.DPI), round(h * figures.DPI))
    # the taut string's transverse frequencies grow with the tension: sqrt(T / stretch) ~ sqrt((st - 1) / st)
    ratio = float(runs[1].frequency[0] / runs[0].frequency[0])
    assert ratio == pytest.approx(np.sqrt((0.04 / 1.04) / (0.01 / 1.01)), rel=1e-9)


def test_info_summarises_a_modes_file(tmp_path, capsys):
    from catenaria.cli import main

    from pathlib import Path

    out = tmp_path / "m.nc"
    case_file = Path(__file__).resolve().parent.parent / "cases" / "sag" / "default.toml"
    assert main(["modes", str(case_file), "-o", str(out), "--count", "2",
                 "--set", "mesh.segments=20"]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "kind        modes" in text and "mode 2" in text and "Hz" in text
