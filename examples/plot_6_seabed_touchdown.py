"""
A mooring line on the seabed: the touchdown point moves
=========================================================

100 m of chain (500 N/m, EA = 5e7 N) is anchored on a flat seabed 30 m
down; its fairlead is pulled 6 m further out over 20 s. The touchdown point
moves toward the anchor, and the line settles onto the closed-form catenary
on the seabed at the new fairlead position (which equals MoorPy's).
"""

# %%
import numpy as np

import catenaria as cat

case = cat.load_case({  # cases/contact/mooring_moving_fairlead.toml on 40 segments
    "title": "mooring line on the seabed, fairlead pulled out",
    "string": {"length": 100.0, "density": 500.0 / 9.81, "stiffness": 5e7},
    "gravity": {"g": 9.81},
    "seabed": {"depth": 30.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, -30.0]},
             "b": {"kind": "fixed", "position": [80.0, 0.0],
                   "motion": {"type": "ramp", "start": [0.0, 0.0], "end": [6.0, 0.0], "t0": 0.0, "t1": 20.0}}},
    "mesh": {"segments": 40},
    "initial": {"shape": "static"},
    "run": {"t_end": 60.0, "output_interval": 1.0, "stop_when_settled": True},
})
ds = cat.simulate(case, None, progress=False).dataset()
print(ds.attrs["status"], "at t =", float(ds.time[-1]), "s")

# %%
# The touchdown point over time, against the closed form at the start and the end
start = cat.solve_static(case.at_time(0.0))
end = cat.solve_static(case.at_time(float(ds.time[-1])))
print(f"touchdown: closed form {start.extra['touchdown_s']:.3f} m -> {end.extra['touchdown_s']:.3f} m; "
      f"run (a node) {float(ds.touchdown_s[0]):.1f} m -> {float(ds.touchdown_s[-1]):.1f} m")

import matplotlib.pyplot as plt

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.5), layout="constrained")
ds.touchdown_s.plot(ax=ax1, label="run (node in contact)")
ax1.axhline(start.extra["touchdown_s"], color="k", ls=":", label="closed form, start")
ax1.axhline(end.extra["touchdown_s"], color="k", ls="--", label="closed form, end")
ax1.set_ylabel("touchdown arc length [m]")
ax1.legend()
ax2.plot(ds.x[-1], ds.z[-1], "o", ms=3, label="settled run")
ax2.plot(end.position[:, 0], end.position[:, 1], "k-", lw=1, label="closed form")
ax2.axhline(-30.0, color="C5", lw=3, alpha=0.5, label="seabed")
ax2.set_xlabel("x [m]")
ax2.set_ylabel("z [m]")
ax2.legend()

# %%
# The settled line against the closed form: the distance is the discretisation error (second order in
# the segment length, with the touchdown point falling between nodes) plus the penalty's resting depth.
distance = np.linalg.norm(np.stack([ds.x[-1], ds.z[-1]], axis=1) - end.position, axis=1)
print(f"max distance to the closed form {distance.max():.2e} m (h = {100 / 40} m)")
