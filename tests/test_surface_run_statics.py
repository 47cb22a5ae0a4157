"""The two halves of the surfaces agree: a run settled on its surface IS the discrete statics on it.

The run (IDA on the DAE with the surface rows, the active set switched by
root functions) and the static solve (Newton on the bordered system, its own
active-set loop) are independent algorithms for one discrete system: the
settled state must be the equilibrium ``discrete_static`` finds from its own
start, with the same normal reactions, and a run's last state given as the
start must come back unchanged (it is an equilibrium).
"""

import os

import numpy as np
import pytest

import catenaria as cat
from catenaria.analysis import static_limit
from catenaria.cli import main
from catenaria.discretisation.mesh import Mesh
from catenaria.physics.surfaces import surfaces_from_case

ROOT = os.path.join(os.path.dirname(__file__), "..")
CASES = ["drum_chain", "sphere_wire"]


@pytest.fixture(scope="module", params=CASES)
def settled(request, tmp_path_factory):
    """A shipped case run until it says it settled (both do by t = 5 s, well before t_end): case, dataset, file."""
    name = request.param
    case = cat.load_case(os.path.join(ROOT, "cases", "contact", f"{name}.toml"), {"run.stop_when_settled": True})
    out = tmp_path_factory.mktemp(name) / f"{name}.nc"
    cat.simulate(case, out)
    ds = cat.open_output(out)
    assert ds.attrs["status"] == "settled"
    return name, case, ds, out


def _last_positions(ds) -> np.ndarray:
    last = ds.isel(time=-1)
    return np.stack([last[c].values for c in ("x", "y", "z") if c in last], axis=-1)


@pytest.mark.slow  # the report's figures: ~3 s a case
def test_a_settled_run_on_its_surface_is_the_discrete_statics_there_and_compare_says_so(settled, tmp_path, capsys):
    name, case, ds, out = settled
    l = case.string.length
    static = static_limit(ds)  # Newton from its own start (the drum: the chord lowered onto the drum)
    r = _last_positions(ds)
    assert np.max(np.abs(r - static.position)) <= 1e-8 * l
    # the run's reaction (N per node, sum_k nu |grad g|) is the static multiplier's
    surfaces = surfaces_from_case(case)
    expected = sum(static.surface_reaction[:, k] * np.linalg.norm(S.gradient(static.position), axis=-1)
                   for k, S in enumerate(surfaces))
    weight = case.string.mass * case.gravity.g
    assert np.max(np.abs(ds.normal_reaction.values[-1] - expected)) <= 1e-6 * weight
    if name == "drum_chain":  # it rests on the drum: the reactions are there to compare
        assert np.count_nonzero(expected) >= 3
    assert main(["compare", str(out)]) == 0
    assert main(["report", str(out), "-o", str(tmp_path / "report"), "--no-animation"]) == 0
    # no closed form on these surfaces: the report says so rather than calling the discrete statics one
    assert "distance to the closed form, final | n/a (no closed form" in (tmp_path / "report" / "summary.md").read_text()
    capsys.readouterr()


def test_newton_started_from_a_settled_run_stays_where_the_run_settled(settled):
    """An equilibrium given as the start is returned as it is (it was re-laid from the chord and lost)."""
    _, case, ds, _ = settled
    r = _last_positions(ds)
    theta = float(ds.theta.values[-1])
    mesh = Mesh.from_nodes(ds["s"].values, case.string.density)
    sol = cat.discrete_static(case, float(ds.time[-1]), mesh=mesh, start=(r, theta))
    assert np.max(np.abs(sol.position - r)) <= 1e-10 * case.string.length


def test_statics_and_modes_of_the_drum_case_exit_0(tmp_path, capsys):
    path = os.path.join(ROOT, "cases", "contact", "drum_chain.toml")
    assert main(["statics", path, "-o", str(tmp_path / "st.nc")]) == 0
    st = cat.open_output(tmp_path / "st.nc")
    case = cat.load_case(path)
    surface, = surfaces_from_case(case)
    r = np.stack([st[c].values for c in ("x", "z")], axis=-1)
    g = surface.value(r)
    assert np.min(g) >= -1e-10 * case.string.length and np.count_nonzero(np.abs(g) <= 1e-10) >= 3  # draped
    assert main(["modes", path, "-o", str(tmp_path / "modes.nc"), "--count", "3"]) == 0
    capsys.readouterr()


def test_the_damped_modes_of_the_drum_case_are_the_dense_pencils(monkeypatch):
    """ARPACK's shifted solves against LAPACK's whole spectrum, each matched to its undamped shape.

    The two free spans make near-degenerate pairs (2.071 / 2.082 Hz): the nearest eigenvalue to one
    mode's first-order estimate was its partner's, so both took one (correlation 1e-13 with one of them).
    """
    from catenaria import modal

    case = cat.load_case(os.path.join(ROOT, "cases", "contact", "drum_chain.toml"))
    sparse = cat.modes(case, 10)
    monkeypatch.setattr(modal, "DENSE_LIMIT", 10**6)
    dense = cat.modes(case, 10)
    np.testing.assert_allclose(sparse.frequency, dense.frequency, rtol=1e-8)
    for key in ("decay_rate", "damped_frequency"):
        np.testing.assert_allclose(sparse[key], dense[key], rtol=1e-7)
    assert np.unique(np.round(sparse.decay_rate.values, 6)).size == 10  # no eigenvalue taken twice
    assert np.all(sparse.damped_shape_correlation > 0.5)


def test_static_file_carries_the_normal_reaction_of_the_force_balance(tmp_path):
    """``catenaria statics`` writes ``normal_reaction``: minus the normal part of each node's tension + weight.

    Recomputed from the file's own segment tensions and positions (the drum's |grad g| = 1); NaN in a case
    without surfaces.
    """
    path = os.path.join(ROOT, "cases", "contact", "drum_chain.toml")
    assert main(["statics", path, "-o", str(tmp_path / "s.nc")]) == 0
    st = cat.open_output(tmp_path / "s.nc")
    case = cat.load_case(path)
    r = np.stack([st.x.values, st.z.values], axis=-1)
    d = np.diff(r, axis=0)
    e = d / np.linalg.norm(d, axis=1, keepdims=True)
    f = st.segment_tension.values[:, None] * e
    net = np.zeros_like(r)
    net[:-1] += f
    net[1:] -= f
    h = case.string.length / case.mesh.segments
    net[:, 1] -= case.string.density * h * case.gravity.g
    (drum,) = surfaces_from_case(case)
    n = drum.normal(r)
    expected = -np.einsum("ij,ij->i", net, n)[1:-1]
    got = st.normal_reaction.values[1:-1]
    on = got > 0
    assert on.sum() >= 3
    weight = case.string.density * h * case.gravity.g
    assert np.max(np.abs(got[on] - expected[on])) < 1e-8 * weight
    assert np.all(got[~on] == 0.0)
    assert float(st.surface_defect) < 1e-10 * case.string.length
    assert main(["statics", os.path.join(ROOT, "cases", "sag", "default.toml"), "-o", str(tmp_path / "p.nc")]) == 0
    plain = cat.open_output(tmp_path / "p.nc")
    assert np.all(np.isnan(plain.normal_reaction.values)) and np.isnan(float(plain.surface_defect))
