"""
A sweep on a dask LocalCluster
==============================

:func:`catenaria.sweep` (``catenaria sweep SWEEP.toml -o DIR``) runs every
point of a parameter grid as one ``dask.distributed`` task, writes one file
per point and stacks their summaries into one dataset, with the swept keys
as its dimensions. By default it starts a LocalCluster of its own; here a
cluster is started explicitly and its client handed over, exactly as one
would hand over the client of a remote cluster (``Client("tcp://host:8786")``,
see the user guide on sweeps).

The sag of the elastic string and of the redistribution wire against the
stiffness, each settled run next to its closed form.
"""

# %%
import tempfile
from pathlib import Path

from distributed import Client, LocalCluster

import catenaria as cat

base = {
    "title": "sag against stiffness",
    "string": {"length": 1.0, "density": 1.0},
    "gravity": {"g": 1.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.8, 0.0]}},
    "mesh": {"segments": 20},
    "initial": {"shape": "parabola"},
    "run": {"t_end": 60.0, "output_interval": 0.5, "stop_when_settled": True},
}
grid = {"string.model": ["elastic", "redistribution"], "string.stiffness": [0.5, 1.0, 2.0, 4.0]}

# Thread workers (processes=False): the example then runs as it is in a notebook and in this
# gallery. A cluster of worker processes (what ``catenaria sweep`` starts) works the same from a
# script whose code sits under ``if __name__ == "__main__":``, as multiprocessing requires.
out = Path(tempfile.mkdtemp()) / "sag_stiffness"
with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster, \
        Client(cluster) as client:
    sw = cat.sweep(base, grid, out, client=client)
print(sw)

# %%
# The combined dataset
# --------------------
# One variable per metric over the swept keys; each point's run file is in
# ``out / "runs"``, named by the point's stable id (so ``resume=True`` skips
# finished points after an interruption).
print(sw.status.to_series())
print(sorted(p.name for p in (out / "runs").iterdir())[:3], "...")
print((out / "summary.md").read_text()[:1200])

# %%
# Sag against stiffness, each run next to its closed form
# -------------------------------------------------------
# The elastic string lengthens as it softens and sags deeper; the
# redistribution wire keeps its length, so its sag hardly changes. The runs
# differ from the closed forms by the O(h^2) error of the 20-segment chain.
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
for model, colour in (("elastic", "C0"), ("redistribution", "C1")):
    sel = sw.sel(string_model=model)  # a swept key's dots become underscores in the dimension name
    ax.plot(sel["string_stiffness"], sel["sag"], "o", color=colour, label=f"{model}: settled run")
    ax.plot(sel["string_stiffness"], sel["closed_form_sag"], "-", color=colour, label=f"{model}: closed form")
ax.set(xscale="log", xlabel="stiffness SE [N]", ylabel="sag [m]")
ax.legend(fontsize="small")
print("largest |sag - closed-form sag|:", float(abs(sw["sag"] - sw["closed_form_sag"]).max()), "m")
