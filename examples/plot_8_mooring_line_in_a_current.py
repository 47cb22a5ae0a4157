"""
A mooring line in water: buoyancy, a clump weight and a current
================================================================

``cases/fields/mooring_current.toml``: a 120 m chain (60 kg/m in air,
diameter 0.1 m) from an anchor 40 m down to a fairlead 100 m away, in sea
water (``[fluid] density = 1025``), with a clump weight of 2 t on it
(``[[masses]]`` at s = 40 m, 0.25 m^3, drag area 0.5 m^2), swept by a
current ramped to 0.5 m/s over 20 s. Buoyancy, the Morison drag of the line
and the point drag of the clump are terms of the same chain the run
integrates.

Two independent checks:

* **Buoyancy.** Without the current and the clump, the line in water is the
  catenary of its *submerged* weight, ``w_sub = lam - rho_f pi D^2 / 4``
  per length: the same line in air under ``g' = g w_sub / lam``, a closed
  form. The discrete chain must approach it at second order in ``h``.
* **Settling.** The damped run settles onto the discrete equilibrium of the
  same chain (Newton on the run's residual, computed apart from the run);
  with a current there is no closed form.
"""

# %%
import math

import numpy as np

import catenaria as cat

CASE = "../cases/fields/mooring_current.toml"
case = cat.load_case(CASE)
lam, D, rho, g = case.string.density, case.string.diameter, case.fluid.density, case.gravity.g
w_sub = lam - rho * math.pi * D**2 / 4
print(f"weight in air {lam:g} kg/m, displaced water {lam - w_sub:.3f} kg/m, submerged {w_sub:.3f} kg/m")

# %%
# Buoyancy: the submerged weight's catenary
# -----------------------------------------
# The still line without the clump, against the line in air under the
# reduced gravity, built here from the numbers above (not by catenaria).
still = {"fluid.current": None, "masses": []}
in_air = {"fluid": None, "gravity.g": g * w_sub / lam, "masses": []}
errors = []
for N in (60, 120):
    water = cat.discrete_static(cat.load_case(CASE, {**still, "mesh.segments": N}))
    air = cat.solve_static(cat.load_case(CASE, {**in_air, "mesh.segments": N}))
    errors.append(float(np.max(np.linalg.norm(water.position - air.position, axis=1))))
    print(f"N = {N}: chain in water vs catenary of the submerged weight: {errors[-1]:.3e} m; "
          f"fairlead tension {np.linalg.norm(water.force_b):.6g} N vs {np.linalg.norm(air.force_b):.6g} N")
print(f"error ratio N = 60 -> 120: {errors[0] / errors[1]:.2f} (second order: 4)")
assert abs(errors[0] / errors[1] - 4.0) < 0.4

# %%
# The run with the clump and the current
# --------------------------------------
# 60 segments (the case's own mesh: a node sits on the clump at s = 40 m).
result = cat.simulate(case, None, progress=False)
ds = result.dataset()
distance = ds.catenaria.distance_to_static()["max_distance"]
print(f"{result.status} at t = {float(ds.time[-1]):g} s; distance to the discrete statics "
      f"{float(distance[-1]):.2e} m over a {case.string.length:g} m line")
assert result.status == "settled" and float(distance[-1]) < 1e-6 * case.string.length

# %%
# The shapes
# ----------
# The clump pulls a kink into the line. The current moves it only by
# centimetres: the chain's submerged weight, 510 N per metre, dwarfs the drag
# of a 0.5 m/s current, a few N per metre on its normal part (printed below).
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
ax.plot(*water.position.T, "k--", label="still water, no clump")
clumped = cat.discrete_static(cat.load_case(CASE, {"fluid.current": None}))
ax.plot(*clumped.position.T, label="still water, clump")
ax.plot(ds.x.isel(time=-1), ds.z.isel(time=-1), ":", lw=2, label="current 0.5 m/s, clump (settled run)")
k = int(np.argmin(np.abs(ds.s.values - case.masses[0].s)))
ax.plot(ds.x.isel(time=-1)[k], ds.z.isel(time=-1)[k], "ko", label="clump")
settled = np.stack([ds.x.isel(time=-1), ds.z.isel(time=-1)], axis=1)
print(f"the current moves the clump {settled[k, 0] - clumped.position[k, 0]:+.3f} m downstream and "
      f"{settled[k, 1] - clumped.position[k, 1]:+.3f} m up; fairlead tension {np.linalg.norm(clumped.force_b):.6g} N "
      f"in still water, {float(np.hypot(ds.force_b_x[-1], ds.force_b_z[-1])):.6g} N in the current")
ax.set_aspect("equal")
ax.set_xlabel("x (m)")
ax.set_ylabel("z (m)")
ax.legend()

# %%
# Where the energy went: the current does work on the line, the drag and
# the damping dissipate it.
axes = ds.catenaria.plot.energy()
