"""
A mode start ringing down, against ``catenaria modes``
======================================================

:func:`catenaria.modes` (``catenaria modes CASE.toml -o MODES.nc``)
linearises the discrete chain about its static state and solves for its
natural frequencies, decay rates and mode shapes. A run started along one of
those shapes (``initial.mode = {number = k, amplitude = a}``) must then ring
at that mode's damped frequency and decay at its rate, with the other modes
staying still: two independent computations, an eigen-solve and a time
integration, that have to agree.

A chain hangs from one end, lightly damped; it starts from its static shape
displaced along mode 2.
"""

# %%
import catenaria as cat
from catenaria import analysis, figures

case = cat.load_case({
    "title": "hanging chain started along mode 2",
    "string": {"model": "elastic", "stiffness": 1e3},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}},
    "mesh": {"segments": 20},
    "damping": {"drag": 0.1, "internal": 0.01, "transverse": 0.02},
    "initial": {"shape": "static", "mode": {"number": 2, "amplitude": 1e-3}},
    "run": {"t_end": 12.0, "output_interval": 0.04, "rtol": 1e-9, "atol": 1e-12},
})
modes = cat.modes(case, count=4)
print(modes[["frequency", "damped_frequency", "decay_rate", "polarisation"]].to_dataframe())

# %%
# The mode shapes about the static state
fig = figures.mode_shapes(modes, n=4)

# %%
# The run and its modal coordinates
# ---------------------------------
# ``ds.catenaria.modal_amplitudes(modes)`` projects the displacement from the
# static state on the mass-normalised shapes: mode 2 rings, the others stay
# at the level of the nonlinear coupling.
ds = cat.simulate(case, None, progress=False).dataset()
q = ds.catenaria.modal_amplitudes(modes)

import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
for k in q.mode.values:
    q.sel(mode=k).plot(ax=ax, label=f"mode {k}")
ax.set_title("modal coordinates of the run")
ax.legend()
print("largest |q| of the other modes / largest |q_2|:",
      float(abs(q.drop_sel(mode=2)).max() / abs(q.sel(mode=2)).max()))

# %%
# Measured against predicted
# --------------------------
# :func:`catenaria.analysis.modal_fit` fits a damped sinusoid to q_2(t).
fit = analysis.modal_fit(ds, modes, 2)
for name in ("measured_frequency", "predicted_frequency", "measured_decay_rate", "predicted_decay_rate",
             "frequency_error", "decay_rate_error"):
    print(f"{name:22s} {float(fit[name].sel(mode=2)):+.5g} {fit[name].attrs.get('units', '')}")
