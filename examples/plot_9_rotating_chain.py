"""
Euler's rotating chain: gyroscopic modes against a plucked run
==============================================================

A chain with both ends on the x axis, no gravity, seen from a frame turning
about that axis at ``omega`` (``[[fields]] kind = "rotation"``,
``cases/fields/rotating_chain.toml``): in that frame the skipping rope is at
rest, bowed out by the centrifugal force into a *troposkein*, and anything
that moves feels the Coriolis force ``-2 m Omega x v``.

Two independent truths:

* **The troposkein carries a uniform axial force.** The centrifugal force is
  perpendicular to the axis, so nothing loads the chain along x: ``T dx/ds``
  is the same in every segment of the static state (the discrete Newton
  solve, :func:`catenaria.discrete_static`).
* **The modes are gyroscopic.** :func:`catenaria.modes` keeps the Coriolis
  part of the linearisation and solves ``M q'' + G q' + K q = 0``. An
  undamped run plucked slightly in its plane must then be a sum of
  sinusoids at exactly those frequencies; with the frequencies of ``K``
  and ``M`` alone (Coriolis left out) the same fit fails. The pluck is
  small (1e-5 m) so the run stays linear.
"""

# %%
import numpy as np
import scipy.linalg

import catenaria as cat
from catenaria import modal

case = cat.load_case("../cases/fields/rotating_chain.toml", {
    "mesh.segments": 12,
    "damping.drag": 0.0, "damping.internal": 0.0, "damping.transverse": 0.0,
    "initial.perturbation": {"amplitude": [0.0, 0.0, 1e-5], "mode": 2},
    "run.t_end": 20.0, "run.output_interval": 0.02, "run.stop_when_settled": False,
    "run.rtol": 1e-10, "run.atol": 1e-14,
})
static = cat.discrete_static(case)
d = np.diff(static.position, axis=0)
H = static.segment_tension * d[:, 0] / np.linalg.norm(d, axis=1)
print(f"bow-out {np.max(np.linalg.norm(static.position[:, 1:], axis=1)):.4f} m; axial force {H.mean():.6f} N, "
      f"spread over the segments {np.ptp(H) / abs(H.mean()):.1e} (relative)")
assert np.ptp(H) <= 1e-9 * abs(H.mean())

# %%
# The modes in the rotating frame
# -------------------------------
# All 33 degrees of freedom of the 11 free nodes. Mode 1 has zero frequency:
# with both ends on the axis every turned copy of the troposkein is an
# equilibrium too.
modes = cat.modes(case, count=33)
print(modes[["frequency", "polarisation"]].to_dataframe().head(8))

# %%
# The plucked run, fitted by sinusoids
# ------------------------------------
# Least squares of the free nodes' y and z displacements on a constant, a
# drift (the neutral turn) and cos, sin at each angular frequency; the
# relative residual says how much of the motion the frequencies explain.
ds = cat.simulate(case, None, progress=False).dataset()
t = ds.time.values
signal = np.concatenate([ds.y.values[:, 1:-1], (ds.z - modes.z).values[:, 1:-1]], axis=1)


def misfit(omegas):
    columns = [np.ones_like(t), t] + [f(w * t) for w in omegas if w > 1e-6 for f in (np.cos, np.sin)]
    A = np.stack(columns, axis=1)
    coef, *_ = np.linalg.lstsq(A, signal, rcond=None)
    return float(np.linalg.norm(signal - A @ coef) / np.linalg.norm(signal - signal.mean(axis=0)))


# the frequencies without Coriolis: K q = omega^2 M q, the same linearisation's symmetric part
lin = modal.linearise(case)
omega2 = scipy.linalg.eigh(lin.stiffness.toarray(), np.diag(lin.mass), eigvals_only=True)
plain = np.sqrt(np.clip(omega2, 0.0, None))
with_coriolis, without = misfit(modes.angular_frequency.values), misfit(plain)
print(f"relative residual with the gyroscopic frequencies of catenaria.modes: {with_coriolis:.2e}")
print(f"relative residual with the frequencies of K and M alone:            {without:.2f}")
assert with_coriolis < 1e-3 and without > 0.1

# %%
# The spectrum of the run
# -----------------------
# The energy of the displacements against frequency, with the gyroscopic
# frequencies (solid) and those without Coriolis (dotted).
import matplotlib.pyplot as plt

window = np.hanning(len(t))[:, None]
pad = 8 * len(t)  # zero padding: a smooth spectrum (the resolution stays 1 / t_end)
spectrum = np.abs(np.fft.rfft((signal - signal.mean(axis=0)) * window, n=pad, axis=0)) ** 2
f = np.fft.rfftfreq(pad, t[1] - t[0])
fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
ax.semilogy(f, spectrum.sum(axis=1), "k", lw=1)
for w in modes.angular_frequency.values[1:9]:
    ax.axvline(w / (2 * np.pi), color="C0", lw=0.8)
for w in plain[1:9]:
    ax.axvline(w / (2 * np.pi), color="C3", ls=":", lw=0.8)
ax.set_xlim(0, 1.5)
ax.set_ylim(spectrum.sum(axis=1).max() * 1e-8, None)
ax.set_xlabel("frequency (Hz)")
ax.set_ylabel("spectral energy of the displacements")
ax.set_title("plucked rotating chain: peaks at the gyroscopic frequencies (blue), not at K, M's (red)")
