"""
The true catenary: a chain in a central field
=============================================

Uniform gravity is the limit of the field of a point mass far away. In a
``[[fields]]`` table of ``kind = "central"`` each node of mass ``m`` is
pulled towards ``centre`` with ``m mu / |r - centre|^2`` (potential
``-lam mu / |r - centre|`` per length): the chain between two supports then
hangs in the *true* catenary ("catenaria vera"), which is not the
hyperbolic cosine. There is no closed form: its statics is the discrete
Newton solve of the chain (:func:`catenaria.discrete_static`), which is what
``catenaria compare`` and ``report`` use for such a case.

The independent truth checked here is the limit: with the centre at depth
``D`` below the chord and ``mu / D^2 = g`` held fixed, the field at the chain
tends to uniform gravity ``g`` as ``D -> inf`` (its gradient over the chain
falls like ``1 / D``), so the shapes must converge to the catenary under
``g``, the distance falling tenfold per decade of ``D``. Then a damped run
in the nearest field (``D = 3``: the case ``cases/fields/central.toml``, here on 30 segments)
settles onto its discrete statics.
"""

# %%
import numpy as np

import catenaria as cat
from catenaria.errors import NoClosedForm


def chain(fields, g, segments=30):
    """A unit chain between two supports 0.6 apart, in gravity g plus the given fields."""
    return cat.load_case({
        "title": "a chain between two supports",
        "string": {"length": 1.0, "density": 1.0, "stiffness": 50.0},
        "gravity": {"g": g},
        "fields": fields,
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.6, 0.0]}},
        "mesh": {"segments": segments},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 200.0, "output_interval": 0.5, "stop_when_settled": True},
    })


def central(D):
    """No gravity; a centre at depth D below the chord's midpoint with mu / D^2 = 1 (the pull at the chord)."""
    return chain([{"kind": "central", "centre": [0.3, -D], "mu": D * D}], g=0.0)


uniform = cat.discrete_static(chain([], g=1.0))
try:
    cat.solve_static(central(3.0))
except NoClosedForm as err:
    print("solve_static:", err)

# %%
# The limit D -> inf
# ------------------
# The same chain (same mesh), so the node distance measures the field alone.
depths = [3.0, 10.0, 1e2, 1e3, 1e4]
distances = []
for D in depths:
    sol = cat.discrete_static(central(D))
    distances.append(float(np.max(np.linalg.norm(sol.position - uniform.position, axis=1))))
for D, d in zip(depths, distances):
    print(f"D = {D:8.0f}   max node distance to the uniform-gravity chain {d:.3e}")
ratios = np.array(distances[1:-1]) / np.array(distances[2:])  # per decade of D, from D = 10 on
print("ratio per decade of D:", np.round(ratios, 3))
assert np.all(np.abs(ratios - 10.0) < 1.0), ratios  # first order in 1 / D, as the field's gradient

# %%
# The shapes
# ----------
# Near the centre the pull grows below the chord and turns towards the
# centre: the true catenary hangs deeper than the hyperbolic cosine with the
# same pull at the supports.
import matplotlib.pyplot as plt

fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
ax.plot(*uniform.position.T, "k--", label="uniform gravity g = 1")
for D in (3.0, 10.0):
    ax.plot(*cat.discrete_static(central(D)).position.T, label=f"central, D = {D:g}, mu = D^2")
ax.set_aspect("equal")
ax.set_xlabel("x (m)")
ax.set_ylabel("z (m)")
ax.legend()
ax2.loglog(depths, distances, "o-", label="true catenary vs catenary")
ax2.loglog(depths, distances[1] * 10.0 / np.array(depths), "k:", label="1 / D")
ax2.set_xlabel("depth of the centre D (m)")
ax2.set_ylabel("max node distance (m)")
ax2.legend()

# %%
# A run settles onto the true catenary
# ------------------------------------
# Started from a parabola, damped by the defaults; the reference is the
# discrete equilibrium of the run's own case and mesh, computed apart from
# the run by Newton's method.
case = central(3.0)
result = cat.simulate(case, None, progress=False)
ds = result.dataset()
distance = ds.catenaria.distance_to_static()["max_distance"]
print(f"{result.status} at t = {float(ds.time[-1]):g} s; distance to the discrete statics {float(distance[-1]):.2e} m")
assert result.status == "settled" and float(distance[-1]) < 1e-8
ax = ds.catenaria.plot.shapes()
