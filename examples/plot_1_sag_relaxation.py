"""
A sag and its relaxation metrics
================================

The default demo case (``cases/sag/default.toml``): a shallow parabola between
two supports at equal height sags under gravity, ramped up over 2 s, and
settles, damped, to the elastic catenary. Here on a coarse mesh of 40
segments, so that the example runs in a second or two.

The run is compared with its static limit, the equilibrium of the same
discrete chain (:func:`catenaria.analysis.static_limit`), and its relaxation
is summarised by :func:`catenaria.analysis.relaxation_metrics`: settle time,
the decay rates of the kinetic energy and of the distance to static, the
energy balance. The decay rate has an independent prediction: the slowest
natural mode of the chain about its static state (:func:`catenaria.modes`).
"""

# %%
# The case and the run
# --------------------
# A case is data: a TOML file, or the same tables as a mapping. Overrides use
# dotted keys, as ``--set`` does on the command line.
import catenaria as cat

case = cat.load_case(
    {
        "title": "sag: damped settle to the elastic catenary",
        "string": {"model": "elastic", "length": 1.0, "density": 1.0, "stiffness": 2.0},
        "gravity": {"g": 1.0, "ramp_time": 2.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}},
        "damping": {"drag": 2.0, "internal": 0.2},
        "initial": {"shape": "parabola"},
        "run": {"t_end": 100.0, "output_interval": 0.25, "stop_when_settled": True},
    },
    {"mesh.segments": 40},
)
result = cat.simulate(case, None, progress=False)  # path=None: kept in memory
ds = result.dataset()
print(result.status, "at t =", float(ds.time[-1]))

# %%
# Shapes over time
# ----------------
# Snapshots spread evenly in log distance to the static limit (dashed).
ax = ds.catenaria.plot.shapes()

# %%
# Distance to the static limit
# ----------------------------
# The node distance to the discrete equilibrium decays exponentially down to
# the solver tolerance; the distance to the closed-form catenary (grey) levels
# off at the discretisation error, O(h^2).
from catenaria import figures

fig = figures.distance_figure(ds)

# %%
# Relaxation metrics
# ------------------
# One dataset of scalars, each with its units; a figure that cannot be had
# (here: no oscillation to fit, the sag creeps in overdamped) is NaN and the
# reason is in ``notes``.
metrics = ds.catenaria.relaxation_metrics()
for name in ("settle_time", "distance_decay_rate", "kinetic_decay_rate", "max_relative_balance_error"):
    da = metrics[name]
    print(f"{name:28s} {float(da):.4g} {da.attrs['units']}")
print("notes:", metrics.attrs["notes"])

# %%
# The decay rate against the chain's natural modes
# ------------------------------------------------
# Late in the run only the slowest-decaying modes are left. :func:`catenaria.modes`
# linearises the same chain about its static state and solves the damped
# eigenproblem. A symmetric sag excites only the symmetric modes, so the
# distance decays at a rate set by the slowest symmetric ones; fitted from
# t = 5 s on (after the gravity ramp) it lies between their rates.
from catenaria import analysis

modes = cat.modes(case.at_time(float(ds.time[-1])), count=6)
print(modes[["frequency", "decay_rate", "symmetry"]].to_dataframe())
late = analysis.decay_rate(ds.catenaria.distance_to_static()["max_distance"], start=5.0, floor=1e-11)
print(f"distance decay rate from t = 5 s: {float(late.rate):.3f} +- {float(late.rate_uncertainty):.3f} s-1")

# %%
# The energy budget
# -----------------
# Kinetic, elastic and gravitational energy, the dissipated energy and the
# work of gravity while it ramps: their balance error stays at the level of
# the solver tolerance.
axes = ds.catenaria.plot.energy()
