"""
A chain draped over a drum: the run settles onto the statics on the surface
===========================================================================

1.6 m of chain hangs between two supports 1.4 m apart, above a horizontal
drum of radius 0.3 m (a cylinder with ``side = "outside"``: the chain may
lift off it). It starts clear of the drum, stretches under its own weight,
lands on it node by node and settles draped over it. Two independent
computations of one discrete system: the run (IDA on the DAE with the
surface rows, the contact switched by root functions) and the static solve
(Newton on the bordered system with its own active set, started from the
chord lowered onto the drum). They meet to round-off, normal reactions
included.
"""

# %%
import numpy as np

import catenaria as cat

case = cat.load_case({  # cases/contact/drum_chain.toml
    "title": "chain draped over a drum",
    "string": {"length": 1.6, "density": 1.0, "stiffness": 20.0},
    "gravity": {"g": 9.81},
    "surfaces": [{"kind": "cylinder", "point": [0.0, 0.0], "axis": [0.0, 1.0, 0.0], "radius": 0.3,
                  "side": "outside"}],
    "ends": {"a": {"kind": "fixed", "position": [-0.7, 0.7]}, "b": {"kind": "fixed", "position": [0.7, 0.7]}},
    "mesh": {"segments": 24},
    "run": {"t_end": 20.0, "output_interval": 0.1, "stop_when_settled": True},
})
ds = cat.simulate(case, None, progress=False).dataset()
print(ds.attrs["status_reason"])

# %%
# The static solve on the drum, on the run's nodes and supports (what ``catenaria compare`` does)
static = ds.catenaria.static_limit()
r = np.stack([ds.x[-1], ds.z[-1]], axis=1)
print(f"max |run - statics| = {np.abs(r - static.position).max():.1e} m; "
      f"nodes on the drum: {int(static.extra['surface_contact'].sum())}")
print(f"max |run reaction - static reaction| = "
      f"{np.abs(ds.normal_reaction[-1].values - static.surface_reaction[:, 0]).max():.1e} N")

import matplotlib.pyplot as plt

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.5), layout="constrained")
phi = np.linspace(0.0, 2 * np.pi, 200)
ax1.fill(0.3 * np.cos(phi), 0.3 * np.sin(phi), color="C7", alpha=0.4, label="drum")
for k in (0, 5, 10):
    ax1.plot(ds.x[k], ds.z[k], lw=0.8, alpha=0.6, label=f"run, t = {float(ds.time[k]):.1f} s")
ax1.plot(ds.x[-1], ds.z[-1], "o", ms=3, label="run, settled")
ax1.plot(static.position[:, 0], static.position[:, 1], "k-", lw=1, label="statics on the drum")
ax1.set_aspect("equal")
ax1.set_xlabel("x [m]")
ax1.set_ylabel("z [m]")
ax1.legend(fontsize=7, loc="lower left")
ax2.plot(ds.s, ds.normal_reaction[-1], "o", ms=4, label="run: normal_reaction")
ax2.plot(static.s, static.surface_reaction[:, 0], "k+", ms=8, label="statics: surface_reaction")
ax2.set_xlabel("s [m]")
ax2.set_ylabel("normal reaction [N per node]")
ax2.legend()

# %%
# Along the contact the tension changes by the weight of the height difference,
# ``(1 + T / SE) dT = w dz`` (frictionless drum), and the free spans carry no
# reaction; the two nodes at the ends of the contact carry less than the
# interior ones, the chain turning less there.
