"""
The redistribution threshold of the paper
=========================================

The inextensible wire with mass redistribution (``string.model =
"redistribution"``) holds its total length fixed; its mass slides along it.
A smooth static shape exists only above a threshold stiffness. Hanging from
one end the threshold is ``SE = w l / 2`` (the paper's eq 73-74: the stretch
vanishes at the free end there); with both ends fixed ``d = 0.5`` apart,
the paper's figure 7 draws ``SE = 0.138`` as "close to the threshold".

:func:`catenaria.threshold` computes it for any geometry; below it,
:func:`catenaria.solve_static` refuses with :class:`catenaria.NoEquilibrium`
(exit code 3 on the command line) and says where the threshold lies.
"""

# %%
import catenaria as cat

hanging = cat.load_case({
    "string": {"model": "redistribution", "length": 1.0, "density": 1.0, "stiffness": 1.0},
    "gravity": {"g": 1.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "free"}},
})
w_l_half = hanging.weight_per_length * hanging.string.length / 2
print(f"hanging: threshold SE = {cat.threshold(hanging):.6g}, w l / 2 = {w_l_half:.6g}")

# %%
# Both ends fixed: the case of the paper's figure 7
# -------------------------------------------------
fig7 = cat.load_case({
    "string": {"model": "redistribution", "length": 1.0, "density": 1.0, "stiffness": 0.4},
    "gravity": {"g": 1.0},
    "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [0.5, 0.0]}},
    "mesh": {"segments": 200},
})
se_min = cat.threshold(fig7)
print(f"both ends fixed, d = 0.5: threshold SE = {se_min:.6g} (the paper's figure 7 uses 0.138)")

try:
    cat.solve_static(fig7.updated({"string.stiffness": 0.9 * se_min}))
except cat.NoEquilibrium as err:
    print("SE = 0.9 x threshold:", err)

# %%
# Close to the threshold
# ----------------------
# A static file (:func:`catenaria.output.static_dataset`, as ``catenaria
# statics`` writes it) has the accessor too: its shape, tension and stretch.
# At SE = 0.138 the stretch at the lowest point has nearly dropped to zero:
# the springs between the rings are almost fully compressed there.
from catenaria.output import static_dataset

near = fig7.updated({"string.stiffness": 0.138})
near_ds = static_dataset(cat.solve_static(near), near)
axes = near_ds.catenaria.plot.shapes()

# %%
# Shapes and stretch from the threshold up (the paper's figure 7)
# ----------------------------------------------------------------
import matplotlib.pyplot as plt

fig, (ax_shape, ax_stretch) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
for se in [0.138, 0.2, 0.25, 0.4, float("inf")]:
    case = fig7.updated({"string.stiffness": se})
    ds = static_dataset(cat.solve_static(case), case)
    style = dict(color="k", ls="--") if se == float("inf") else {}
    ax_shape.plot(ds.x, ds.z, label=f"SE = {se:g}", **style)
    ax_stretch.plot(ds.s, ds.stretch, **style)
    print(f"SE = {se:<6g} Theta = {float(ds.theta):+.4f}  smallest stretch = {float(ds.stretch.min()):.4f}")
ax_shape.set(xlabel="x [m]", ylabel="z [m]", aspect="equal")
ax_shape.legend(fontsize="small")
ax_stretch.set(xlabel="s [m]", ylabel="stretch |r_s|")
