"""
A sag and its relaxation
========================

Placeholder.
"""
import catenaria as cat

case = cat.load_case("../cases/sag/default.toml", {"mesh.segments": 20})
ds = cat.simulate(case, None, progress=False).dataset()
ax = ds.catenaria.plot.shapes()
