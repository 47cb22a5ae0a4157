"""``ds.catenaria``: an xarray accessor for catenaria's run and static datasets.

In the manner of cf_xarray, importing this module registers the accessor
(:func:`xarray.register_dataset_accessor`); the package imports it the first
time one of its dataset functions is used (``catenaria.open_output``,
``catenaria.simulate``, ``catenaria.modes``, ...), so a dataset they return
has it. Through the submodules (``catenaria.output.open_output``) or for a
file opened with :func:`xarray.open_dataset`, ``import catenaria.accessor`` first.

The accessor is a thin front: every method calls the function of
:mod:`catenaria.analysis` or :mod:`catenaria.figures` of the same meaning,
which stay the single implementation.

Examples
--------
>>> import catenaria as cat
>>> case = cat.load_case("cases/sag/default.toml", {"mesh.segments": 10, "run.t_end": 20.0})
>>> ds = cat.simulate(case, None, progress=False).dataset()
>>> ds.catenaria.kind
'run'
>>> bool(ds.catenaria.distance_to_static()["max_distance"][-1] < 1e-6)
True
>>> ax = ds.catenaria.plot.shapes()
>>> ax.get_xlabel()
'x [m]'
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import xarray as xr

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np
    from matplotlib.axes import Axes

    from .case import Case
    from .statics.solution import StaticSolution

__all__ = ["CatenariaAccessor", "CatenariaPlotAccessor"]


def _panels(fig: Any) -> "Axes | np.ndarray":
    """The data axes of a catenaria figure (colour bars left out): one Axes, or an array of them."""
    import numpy as np

    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    return axes[0] if len(axes) == 1 else np.array(axes, dtype=object)


@xr.register_dataset_accessor("catenaria")
class CatenariaAccessor:
    """Analysis of a catenaria dataset: ``ds.catenaria.<method>()``.

    Parameters
    ----------
    ds : xarray.Dataset
        A run file (``kind = "run"``) or a static file (``kind = "static"``),
        as written by catenaria.
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    @property
    def kind(self) -> str:
        """The file kind: ``"run"``, ``"static"`` (or ``"modes"``, ``"sweep"``).

        Examples
        --------
        >>> ds.catenaria.kind
        'run'
        """
        return str(self._ds.attrs.get("kind", ""))

    @property
    def case(self) -> "Case":
        """The case recorded in the dataset (:func:`catenaria.output.case_of`).

        Examples
        --------
        >>> ds.catenaria.case.mesh.segments
        10
        """
        from .output import case_of

        return case_of(self._ds)

    def static_limit(self, static: "str | StaticSolution" = "discrete") -> "StaticSolution":
        """The static equilibrium of a run (:func:`catenaria.analysis.static_limit`).

        Examples
        --------
        >>> ds.catenaria.static_limit().method
        'discrete'
        """
        from . import analysis

        return analysis.static_limit(self._ds, static)

    def distance_to_static(self, static: "str | StaticSolution" = "discrete") -> xr.Dataset:
        """Distance of every output time to the static limit (:func:`catenaria.analysis.distance_to_static`).

        Examples
        --------
        >>> dist = ds.catenaria.distance_to_static()
        >>> dist["max_distance"].attrs["units"]
        'm'
        """
        from . import analysis

        return analysis.distance_to_static(self._ds, static)

    def relaxation_metrics(self, **kwargs: Any) -> xr.Dataset:
        """Settle time, decay rates, frequency, energy balance (:func:`catenaria.analysis.relaxation_metrics`).

        Parameters
        ----------
        **kwargs
            ``tolerance``, ``static``, ``variable``, ``s``: as for the analysis function.

        Examples
        --------
        >>> m = ds.catenaria.relaxation_metrics()
        >>> bool(m["settle_time"] < 20.0)
        True
        """
        from . import analysis

        return analysis.relaxation_metrics(self._ds, **kwargs)

    def energy_budget(self) -> xr.Dataset:
        """Energy terms, their total and the balance error (:func:`catenaria.analysis.energy_budget`).

        Examples
        --------
        >>> bool(abs(ds.catenaria.energy_budget()["relative_balance_error"]).max() < 1e-3)
        True
        """
        from . import analysis

        return analysis.energy_budget(self._ds)

    def modal_amplitudes(self, modes: xr.Dataset, *, velocity: bool = False) -> xr.DataArray:
        """Modal coordinates of a run (:func:`catenaria.analysis.modal_amplitudes`).

        Parameters
        ----------
        modes : xarray.Dataset
            The natural modes of the run's case (:func:`catenaria.modes`).
        velocity : bool
            Project the node velocities instead.

        Examples
        --------
        >>> q = ds.catenaria.modal_amplitudes(cat.modes(ds.catenaria.case, count=2))
        >>> q.dims
        ('time', 'mode')
        """
        from . import analysis

        return analysis.modal_amplitudes(self._ds, modes, velocity=velocity)

    def sag(self) -> xr.DataArray:
        """Depth of the lowest node below the lower end (:func:`catenaria.analysis.sag`).

        Examples
        --------
        >>> float(ds.catenaria.sag()) > 0
        True
        """
        from . import analysis

        return analysis.sag(self._ds)

    @property
    def plot(self) -> "CatenariaPlotAccessor":
        """Figures of the dataset: ``ds.catenaria.plot.shapes() / fields() / energy()``."""
        return CatenariaPlotAccessor(self._ds)


class CatenariaPlotAccessor:
    """``ds.catenaria.plot``: the figures of :mod:`catenaria.figures`, returning their axes.

    Each method builds its figure with the :mod:`catenaria.figures` function
    named in its summary and returns the figure's data axes (one
    :class:`~matplotlib.axes.Axes`, or an array of them for several panels);
    ``ax.figure`` is the figure, for :func:`catenaria.figures.save` or
    ``savefig``.
    """

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    def shapes(self, static: "str | StaticSolution | None" = "discrete", n: int = 9) -> "Axes | np.ndarray":
        """Shapes over time with the static limit (:func:`catenaria.figures.shape_snapshots`).

        A static file draws its shape and tension (:func:`catenaria.figures.static_shape`).

        Examples
        --------
        >>> ax = ds.catenaria.plot.shapes(n=4)
        >>> ax.get_ylabel()
        'z [m]'
        """
        from . import figures

        if self._ds.attrs.get("kind") == "static":
            return _panels(figures.static_shape(self._ds))
        return _panels(figures.shape_snapshots(self._ds, static=static, n=n))

    def fields(self, static: "str | StaticSolution | None" = "discrete") -> "np.ndarray":
        """Stretch and tension over ``(s, t)`` (:func:`catenaria.figures.field_maps`).

        Examples
        --------
        >>> [ax.get_xlabel() for ax in ds.catenaria.plot.fields()]
        ['s [m]', 's [m]']
        """
        from . import figures

        return _panels(figures.field_maps(self._ds, static=static))

    def energy(self) -> "np.ndarray":
        """The energy budget, linear and log (:func:`catenaria.figures.energy_figure`).

        Examples
        --------
        >>> len(ds.catenaria.plot.energy())
        2
        """
        from . import figures

        return _panels(figures.energy_figure(self._ds))
