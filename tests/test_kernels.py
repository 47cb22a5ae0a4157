"""The compiled kernels against the numpy reference: residual, Jacobian, law table, fallback, a run."""

import numpy as np
import pytest
import xarray as xr

from catenaria.case import load_case
from catenaria.discretisation import kernels
from catenaria.discretisation.chain import Chain
from catenaria.errors import CaseError
from catenaria.integrate import simulate
from catenaria.physics.laws import LinearLaw, TabulatedLaw

from test_chain import CONFIGS, TABLE, _case, _random_state

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def _pair(case):
    """The same chain twice: numpy reference and compiled kernels."""
    ref = Chain.from_case(case.model_copy(update={"run": case.run.model_copy(update={"kernels": "numpy"})}))
    return ref, Chain.from_case(case)


def _close(a, b):
    """``|a - b| <= 1e-12`` of the reference's largest entry."""
    return np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


@needs_numba
@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_compiled_residual_and_jacobian_match_numpy(model, kind_b, dim, compression):
    ref, fast = _pair(_case(model, kind_b, dim, compression, N=7))
    assert (ref.kernels, fast.kernels) == ("numpy", "compiled")
    rng = np.random.default_rng(5)
    # during the gravity ramp (g' != 0) and after it; several random states each
    for t in (1.3, 6.0):
        for _ in range(3):
            y = _random_state(ref, rng)
            yp = rng.normal(size=y.size)
            cj = float(rng.uniform(0.5, 50.0))
            a, b = np.full(y.size, np.nan), np.full(y.size, np.nan)
            ref.residual(t, y, yp, a)
            fast.residual(t, y, yp, b)
            assert np.all(np.isfinite(b)) and _close(b, a)  # every entry written
            Ja, Jb = ref.jacobian_blocks(t, y, cj), fast.jacobian_blocks(t, y, cj)
            assert Jb.shape == Ja.shape and _close(Jb, Ja)
            assert _close(fast.jacobian_values(t, y, cj), ref.jacobian_values(t, y, cj))


@needs_numba
def test_compiled_is_the_case_default():
    """So the finite-difference Jacobian test of test_chain.py checks the compiled path."""
    assert load_case({}).run.kernels == "compiled"
    assert Chain.from_case(_case("elastic", "fixed", 2, "spring")).kernels == "compiled"


@needs_numba
@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS[:4])
def test_numpy_reference_jacobian_matches_finite_differences(model, kind_b, dim, compression):
    """The reference itself against central differences of its own residual."""
    ref, _ = _pair(_case(model, kind_b, dim, compression))
    rng = np.random.default_rng(1)
    y = _random_state(ref, rng)
    yp = rng.normal(size=y.size)
    t, cj, eps = 1.3, 3.7, 1e-6
    J = ref.jacobian_dense(t, y, cj)

    def F(yy, yyp):
        out = np.zeros(y.size)
        ref.residual(t, yy, yyp, out)
        return out

    Jfd = np.zeros_like(J)
    for k in range(y.size):
        dy = np.zeros(y.size)
        dy[k] = eps
        Jfd[:, k] = (F(y + dy, yp) - F(y - dy, yp) + cj * (F(y, yp + dy) - F(y, yp - dy))) / (2 * eps)
    assert np.max(np.abs(J - Jfd) / np.maximum(1.0, np.abs(Jfd))) < 1e-6


def test_linear_law_is_the_two_point_table():
    tab = LinearLaw(2.5, 0.3, True).kernel_table()
    np.testing.assert_array_equal(tab.strain, [0.0, 1.0])
    np.testing.assert_array_equal(tab.tension, [0.0, 2.5])
    np.testing.assert_array_equal(tab.slopes, [2.5])
    assert (tab.stiffness, tab.viscous, tab.slack) == (2.5, 2.5 * 0.3, True)


@needs_numba
@pytest.mark.parametrize("law", [
    LinearLaw(2.5, 0.3, False), LinearLaw(2.5, 0.3, True),
    TabulatedLaw(np.array(TABLE)[:, 0], np.array(TABLE)[:, 1], 0.2, False),
    TabulatedLaw(np.array(TABLE)[:, 0], np.array(TABLE)[:, 1], 0.2, True),
], ids=["linear", "linear-slack", "table", "table-slack"])
def test_law_kernel_is_bit_identical_to_evaluate(law):
    """Compressed, inside the table, on its points, beyond its end (both extrapolations), with Theta."""
    rng = np.random.default_rng(7)
    stretch = np.concatenate([rng.uniform(0.3, 3.0, 200), 1.0 + np.array([0.0, 0.1, 0.3, 1.0, 2.0])])
    rate = rng.normal(size=stretch.size)
    theta = 0.05
    ref = law.evaluate(stretch, rate, theta)
    tab = law.kernel_table()
    got = np.array([kernels.law_point(s, q, theta, *tab) for s, q in zip(stretch, rate)]).T
    for k, name in enumerate(("tension", "elastic", "slope", "rate_coefficient", "theta_coefficient", "taut")):
        np.testing.assert_array_equal(got[k], getattr(ref, name), err_msg=name)
    assert np.any(~ref.taut) and np.any(ref.taut)


def test_without_numba_the_chain_falls_back_to_numpy_once(monkeypatch):
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    monkeypatch.setattr(kernels, "_noted", False)
    case = _case("elastic", "fixed", 2, "spring")
    with pytest.warns(RuntimeWarning, match="numba is not installed"):
        chain = Chain.from_case(case)
    assert chain.kernels == "numpy"
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the note is given once per process
        assert Chain.from_case(case).kernels == "numpy"
    y = _random_state(chain, np.random.default_rng(0))
    res = np.zeros(y.size)
    chain.residual(0.5, y, np.zeros_like(y), res)
    assert np.all(np.isfinite(res))


def test_unknown_kernels_are_a_case_error():
    with pytest.raises(CaseError, match="run.kernels"):
        load_case({"run": {"kernels": "fortran"}})
    with pytest.raises(ValueError, match="kernels must be"):
        kernels.resolve("fortran")


@needs_numba
@pytest.mark.parametrize("model", ["elastic", "redistribution"])
def test_a_run_is_the_same_with_both_kernels(tmp_path, model):
    """Inside IDA (its own arrays, its own call pattern) the two paths give the same trajectory."""
    data = {
        "string": {"model": model, "stiffness": 3.0 if model == "elastic" else 0.4},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
        "mesh": {"segments": 12},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 2.0, "output_interval": 0.5, "rtol": 1e-9, "atol": 1e-12},
    }
    out = {}
    for k in ("numpy", "compiled"):
        data["run"]["kernels"] = k
        result = simulate(load_case(data), tmp_path / f"{k}.nc", progress=False)
        with xr.open_dataset(result.path) as ds:
            out[k] = (ds.x.values.copy(), ds.z.values.copy())
    for a, b in zip(out["numpy"], out["compiled"]):
        assert a.shape == b.shape and np.max(np.abs(a - b)) < 1e-7


@pytest.mark.parametrize("linsolver", ["band", "sparse"])
@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS[:4])
def test_solver_jacobian_callback_fills_the_dense_jacobian(linsolver, model, kind_b, dim, compression):
    """IDA's jacfn writes every entry where the solver's matrix storage expects it, on both kernel paths.

    Band: scikit-sundae's dense (n, n) template; sparse: the CSC data of the
    sparsity pattern the solver was given. Checked against ``jacobian_dense``.
    """
    import scipy.sparse as sp

    from catenaria.integrate import _Solver

    base = _case(model, kind_b, dim, compression, N=7)
    rng = np.random.default_rng(11)
    for kernel in ("numpy", "compiled"):
        case = base.model_copy(update={"run": base.run.model_copy(update={"kernels": kernel, "linsolver": linsolver})})
        chain = Chain.from_case(case)
        solver = _Solver(chain, case, 0.0)
        assert solver.linsolver == linsolver
        y = _random_state(chain, rng)
        cj = float(rng.uniform(0.5, 50.0))
        dense = chain.jacobian_dense(1.3, y, cj)
        n = chain.layout.size
        if linsolver == "band":
            JJ = np.full((n, n), 0.0)
            solver._jacobian(1.3, y, y, y, cj, JJ)
            got = JJ
        else:
            pattern = sp.csc_matrix((np.ones(chain._rows.size), (chain._rows, chain._cols)), shape=(n, n))
            data = np.full(pattern.nnz, np.nan)
            solver._jacobian(1.3, y, y, y, cj, data)
            got = sp.csc_matrix((data, pattern.indices, pattern.indptr), shape=(n, n)).toarray()
        assert np.array_equal(got, dense)


@needs_numba
@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS[:4])
def test_compiled_min_stretch_matches_numpy(model, kind_b, dim, compression):
    ref, fast = _pair(_case(model, kind_b, dim, compression, N=7))
    y = _random_state(ref, np.random.default_rng(2))
    r = ref.layout.blocks(y)[:, ref.layout.r]
    expected = np.min(np.linalg.norm(np.diff(r, axis=0), axis=1) / ref.h)
    assert fast.min_stretch(y) == pytest.approx(expected, rel=1e-14) and ref.min_stretch(y) == expected


@needs_numba
@pytest.mark.parametrize("model,kind_b,dim,compression", CONFIGS)
def test_compiled_diagnostics_match_numpy(model, kind_b, dim, compression):
    """The outputs of a state: the compiled segment pass and net force against the numpy reference."""
    ref, fast = _pair(_case(model, kind_b, dim, compression, N=7))
    rng = np.random.default_rng(11)
    for t in (1.3, 6.0):
        y = _random_state(ref, rng)
        a, b = ref.diagnostics(t, y), fast.diagnostics(t, y)
        assert a.keys() == b.keys()
        for key, expected in a.items():
            got = np.asarray(b[key], float)
            expected = np.asarray(expected, float)
            assert got.shape == expected.shape, key
            assert np.array_equal(np.isnan(got), np.isnan(expected)), key
            finite = ~np.isnan(expected)
            scale = max(float(np.max(np.abs(expected[finite]), initial=0.0)), 1e-300)
            assert np.max(np.abs(got[finite] - expected[finite]), initial=0.0) <= 1e-12 * scale, key


def test_import_sets_passive_openmp_waiting_unless_the_user_chose():
    """SuperLU_MT's spinning OpenMP thread would take a core from every sparse run (see __init__)."""
    import os
    import subprocess
    import sys

    code = "import os, catenaria; print(os.environ.get('OMP_WAIT_POLICY'))"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "PASSIVE"
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OMP_WAIT_POLICY": "ACTIVE"},
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ACTIVE"
