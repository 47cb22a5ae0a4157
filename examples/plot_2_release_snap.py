"""
Release from slack and the snap tension
=======================================

A stiff mooring line (l = 100 m, w = 500 N/m, EA = 5e7 N) is held at rest
along the straight segment between two supports 80 m apart: 20 m of slack.
It is tension-only (``string.compression = "slack"``: a slack segment carries
no force at all), so it first falls freely, and the tension appears only when
the line snaps taut at the bottom of its fall: a snap load many times the
static tension, which then rings down to the catenary.

This is the case of ``bench/bench_moordyn.py`` (where catenaria is compared
with MoorDyn), here on 40 segments.
"""

# %%
import numpy as np

import catenaria as cat
from catenaria import analysis

L, CHORD, W, G, EA = 100.0, 80.0, 500.0, 9.81, 5e7
case = cat.load_case({
    "title": "stiff line released from slack",
    "string": {"length": L, "density": W / G, "stiffness": EA, "compression": "slack"},
    "gravity": {"g": G},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [CHORD, 0.0]}},
    "mesh": {"segments": 40},
    "initial": {"shape": "straight"},
    "run": {"t_end": 60.0, "output_interval": 0.1, "stop_when_settled": True},
})
ds = cat.simulate(case, None, progress=False).dataset()
print(ds.attrs["status"], "at t =", float(ds.time[-1]), "s")

# %%
# The end tension over time
# -------------------------
# The force on the string at end a, against the static tension there (the
# closed-form elastic catenary, :func:`catenaria.solve_static`).
static = cat.solve_static(case)
f_static = float(np.hypot(*static.force_a))
forces = analysis.end_forces(ds)
peak = analysis.peak_tension(ds)
print(f"static end tension {f_static:.4g} N; peak tension {float(peak):.4g} N "
      f"({float(peak) / f_static:.1f} x static) at t = {float(peak.time):.2f} s, s = {float(peak.s):.1f} m")

import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
forces["force_a_magnitude"].plot(ax=ax, label="|force at end a|")
ax.axhline(f_static, color="k", ls="--", label="static (closed form)")
ax.axvline(float(peak.time), color="C3", ls=":", label="peak nodal tension")
ax.set_ylabel("force [N]")
ax.legend()

# %%
# Falling against drag, then the snap
# -----------------------------------
# Until the line is taut no segment carries any force, so its midpoint falls
# as a free particle against the viscous drag ``-c v`` (the default drag
# rate ``c = 2 sqrt(g / l)``): ``z(t) = -(g / c) (t - (1 - exp(-c t)) / c)``,
# an independent check of "no force in a slack segment".
from catenaria.physics.damping import resolve_damping

c = resolve_damping(case).drag
mid = ds.z.sel(s=L / 2, method="nearest")
for t in (0.5, 1.0, 1.5):
    falling = -(G / c) * (t - (1 - np.exp(-c * t)) / c)
    print(f"t = {t} s: midpoint z = {float(mid.sel(time=t, method='nearest')):.5f} m, "
          f"free fall against drag {falling:.5f} m")

# %%
# Tension and stretch over (s, t)
# -------------------------------
# The line becomes taut from the supports inwards (stretch 0.8 is the slack
# straight start, 80 m of chord for 100 m of line); the snap load comes when
# the two taut fronts meet in the middle: the peak nodal tension above, at
# s = l / 2.
axes = ds.catenaria.plot.fields()
