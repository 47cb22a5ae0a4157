"""The seabed's contact law: derivatives, energy identity, unilaterality, Coulomb limit."""

import numpy as np
import pytest

from catenaria.physics.seabed import contact, seabed_defaults

RNG = np.random.default_rng(7)


def _plane(dim):
    n = RNG.normal(size=dim)
    return n / np.linalg.norm(n), 0.3


def _states(dim, n=400):
    r = RNG.normal(scale=1e-3, size=(n, dim))
    v = RNG.normal(scale=0.05, size=(n, dim))
    return r, v


@pytest.mark.parametrize("dim", [2, 3])
def test_blocks_equal_finite_differences(dim):
    normal, _ = _plane(dim)
    k, c, mu, vs = 2e3, 30.0, 0.6, 0.01
    r, v = _states(dim)
    a, a_r, a_v, _, q, q_r, q_v = contact(r, v, normal, 0.0, k, c, mu, vs)
    eps = 1e-7
    # stay away from the kinks (contact onset, the push/pull switch), where the derivative jumps
    delta, fn_raw = -r @ normal, -k * (r @ normal) - c * (v @ normal)
    smooth = (np.abs(delta) > 1e-5) & (np.abs(fn_raw) > 1e-2)
    assert smooth.sum() > 100
    for j in range(dim):
        for x, blocks, qblk in ((r, a_r, q_r), (v, a_v, q_v)):
            xp, xm = x.copy(), x.copy()
            xp[:, j] += eps
            xm[:, j] -= eps
            args_p = (xp, v) if x is r else (r, xp)
            args_m = (xm, v) if x is r else (r, xm)
            ap, *_, qp, _, _ = contact(*args_p, normal, 0.0, k, c, mu, vs)
            am, *_, qm, _, _ = contact(*args_m, normal, 0.0, k, c, mu, vs)
            fd = (ap - am) / (2 * eps)
            scale = np.abs(blocks).max() + 1.0
            assert np.abs(fd[smooth] - blocks[smooth][:, :, j]).max() < 1e-5 * scale
            assert np.abs(((qp - qm) / (2 * eps))[smooth] - qblk[smooth][:, j]).max() < 1e-5 * (np.abs(qblk).max() + 1)


@pytest.mark.parametrize("dim", [2, 3])
def test_energy_identity_and_dissipation_is_never_negative(dim):
    normal, off = _plane(dim)
    k, c, mu, vs = 1e4, 50.0, 0.4, 1e-3
    r, v = _states(dim, 2000)
    r += off * normal  # about half the nodes below the plane
    a, _, _, E, q, _, _ = contact(r, v, normal, off, k, c, mu, vs)
    # dE/dt along the motion by central differences in time (exact: E is quadratic along a line)
    dt = 1e-5
    _, _, _, Ep, *_ = contact(r + dt * v, v, normal, off, k, c, mu, vs)
    _, _, _, Em, *_ = contact(r - dt * v, v, normal, off, k, c, mu, vs)
    dEdt = (Ep - Em) / (2 * dt)
    away = np.abs(off - r @ normal) > 1e-5  # the onset of contact is a kink of E's derivative
    assert np.allclose((dEdt + q)[away], -np.einsum("ij,ij->i", a, v)[away], rtol=1e-6, atol=1e-9)
    assert q.min() >= -1e-12
    # never pulls: the normal component of the force is >= 0, and zero off the seabed
    an = a @ normal
    assert an.min() >= 0.0
    assert np.all(a[(r @ normal) > off] == 0.0)


def test_sliding_friction_has_the_coulomb_magnitude_and_opposes_the_slip():
    normal = np.array([0.0, 1.0])
    k, c, mu, vs = 1e4, 0.0, 0.5, 1e-6
    r = np.array([[0.0, -1e-3]])
    v = np.array([[0.2, 0.0]])
    a, *_ = contact(r, v, normal, 0.0, k, c, mu, vs)
    fn = k * 1e-3
    assert a[0, 1] == pytest.approx(fn, rel=1e-14)
    assert a[0, 0] == pytest.approx(-mu * fn, rel=1e-9)


def test_defaults_scale_with_the_line():
    thread = seabed_defaults(weight=9.81e-3, density=1e-3, size=1e-3, g=9.81, length=1.0)
    mooring = seabed_defaults(weight=500.0, density=51.0, size=0.1, g=9.81, length=100.0)
    for line, w, lam, d in ((thread, 9.81e-3, 1e-3, 1e-3), (mooring, 500.0, 51.0, 0.1)):
        assert w / line.stiffness == pytest.approx(1e-3 * d)  # penetration under own weight
        assert line.damping**2 == pytest.approx(4 * line.stiffness * lam)  # critical
    assert mooring.stick_speed / thread.stick_speed == pytest.approx(10.0)  # sqrt(g l)
