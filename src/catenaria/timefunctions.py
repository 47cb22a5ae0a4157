"""Time functions given as data: constant, linear ramp, sine, piecewise-linear table.

Supports (moving ends, end forces) take a time function for a vector value.
They are declared in case files as inline TOML tables, e.g.::

    force  = {type = "ramp", start = [0, 0], end = [0.01, 0.4], t0 = 0, t1 = 5}
    motion = {type = "sine", amplitude = [0.05, 0], frequency = 0.2}
    motion = {type = "table", times = [0, 10, 20], values = [[0, 0], [-0.2, 0], [-0.2, 0]]}

Nothing is ever evaluated as code. Each function gives its value and its
first two time derivatives (needed by prescribed motions: support velocity
for the residual, support acceleration for the reaction force).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vector = list[FiniteFloat]


class _TimeFunctionBase(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    def vector_length(self) -> int:
        """Number of components of the value."""
        raise NotImplementedError

    def value(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def rate(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def acceleration(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def breakpoints(self) -> list[float]:
        """Times where the function is not smooth (the integrator stops there)."""
        return []


class Constant(_TimeFunctionBase):
    """``f(t) = value``."""

    type: Literal["constant"] = Field(description="'constant': f(t) = value")
    value_: Vector = Field(alias="value", description="the value (units of the quantity: m for a motion, N for a force)")

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    def vector_length(self) -> int:
        return len(self.value_)

    def value(self, t: float) -> np.ndarray:
        return np.asarray(self.value_, dtype=float)

    def rate(self, t: float) -> np.ndarray:
        return np.zeros(len(self.value_))

    def acceleration(self, t: float) -> np.ndarray:
        return np.zeros(len(self.value_))


class Ramp(_TimeFunctionBase):
    """Linear ramp from ``start`` (for ``t <= t0``) to ``end`` (for ``t >= t1``).

    ``t1 == t0`` is a step at ``t0``.
    """

    type: Literal["ramp"] = Field(description="'ramp': linear from start (t <= t0) to end (t >= t1)")
    start: Vector = Field(description="value until t0 (units of the quantity: m for a motion, N for a force)")
    end: Vector = Field(description="value from t1 on (same units as start)")
    t0: FiniteFloat = Field(0.0, description="start time of the ramp (s)")
    t1: FiniteFloat = Field(description="end time of the ramp (s); t1 = t0 is a step")

    @model_validator(mode="after")
    def _check(self) -> "Ramp":
        if len(self.start) != len(self.end):
            raise ValueError("'start' and 'end' must have the same number of components")
        if self.t1 < self.t0:
            raise ValueError(f"'t1' ({self.t1}) must be >= 't0' ({self.t0})")
        return self

    def vector_length(self) -> int:
        return len(self.start)

    def _fraction(self, t: float) -> float:
        if t <= self.t0:
            return 0.0
        if t >= self.t1:
            return 1.0
        return (t - self.t0) / (self.t1 - self.t0)

    def value(self, t: float) -> np.ndarray:
        a, b = np.asarray(self.start, float), np.asarray(self.end, float)
        return a + self._fraction(t) * (b - a)

    def rate(self, t: float) -> np.ndarray:
        # right-sided at the kinks: a phase that starts at t0 moves on with the ramp's speed
        if self.t0 <= t < self.t1:
            return (np.asarray(self.end, float) - np.asarray(self.start, float)) / (self.t1 - self.t0)
        return np.zeros(len(self.start))

    def acceleration(self, t: float) -> np.ndarray:
        return np.zeros(len(self.start))

    def breakpoints(self) -> list[float]:
        return sorted({self.t0, self.t1})


class Sine(_TimeFunctionBase):
    """``f(t) = mean + amplitude * sin(2 pi frequency (t - t0) + phase)`` for ``t >= t0``.

    Before ``t0`` the value is ``mean + amplitude * sin(phase)``.
    """

    type: Literal["sine"] = Field(description="'sine': mean + amplitude sin(2 pi frequency (t - t0) + phase)")
    mean: Vector | None = Field(None, description="mean value (default zero; same units as amplitude)")
    amplitude: Vector = Field(description="amplitude (units of the quantity: m for a motion, N for a force)")
    frequency: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(description="frequency (Hz)")
    phase: FiniteFloat = Field(0.0, description="phase at t0 (rad)")
    t0: FiniteFloat = Field(0.0, description="start time (s); before it the value is held at mean + amplitude sin(phase)")

    @model_validator(mode="after")
    def _check(self) -> "Sine":
        if self.mean is not None and len(self.mean) != len(self.amplitude):
            raise ValueError("'mean' and 'amplitude' must have the same number of components")
        return self

    def vector_length(self) -> int:
        return len(self.amplitude)

    def _mean(self) -> np.ndarray:
        return np.zeros(len(self.amplitude)) if self.mean is None else np.asarray(self.mean, float)

    def value(self, t: float) -> np.ndarray:
        arg = 2 * math.pi * self.frequency * max(t - self.t0, 0.0) + self.phase
        return self._mean() + np.asarray(self.amplitude, float) * math.sin(arg)

    def rate(self, t: float) -> np.ndarray:
        if t < self.t0:
            return np.zeros(len(self.amplitude))
        om = 2 * math.pi * self.frequency
        arg = om * (t - self.t0) + self.phase
        return np.asarray(self.amplitude, float) * om * math.cos(arg)

    def acceleration(self, t: float) -> np.ndarray:
        if t < self.t0:
            return np.zeros(len(self.amplitude))
        om = 2 * math.pi * self.frequency
        arg = om * (t - self.t0) + self.phase
        return -np.asarray(self.amplitude, float) * om * om * math.sin(arg)

    def breakpoints(self) -> list[float]:
        return [self.t0]


class Table(_TimeFunctionBase):
    """Piecewise-linear interpolation of ``values`` at ``times``; held constant outside."""

    type: Literal["table"] = Field(description="'table': piecewise-linear in time, held constant outside")
    times: list[FiniteFloat] = Field(description="strictly increasing times (s), at least 2")
    values: list[Vector] = Field(description="one value per time (units of the quantity: m for a motion, N for a force)")

    @field_validator("times")
    @classmethod
    def _increasing(cls, times: list[float]) -> list[float]:
        if len(times) < 2:
            raise ValueError(f"needs at least 2 times, got {len(times)}")
        bad = [i for i in range(1, len(times)) if not times[i] > times[i - 1]]
        if bad:
            i = bad[0]
            raise ValueError(
                f"must be strictly increasing; times[{i - 1}] = {times[i - 1]} "
                f">= times[{i}] = {times[i]}"
            )
        return times

    @model_validator(mode="after")
    def _check(self) -> "Table":
        if len(self.values) != len(self.times):
            raise ValueError(
                f"'values' has {len(self.values)} rows but 'times' has {len(self.times)} entries"
            )
        widths = {len(v) for v in self.values}
        if len(widths) != 1:
            raise ValueError("every row of 'values' must have the same number of components")
        return self

    def vector_length(self) -> int:
        return len(self.values[0])

    def value(self, t: float) -> np.ndarray:
        vals = np.asarray(self.values, float)
        return np.array([np.interp(t, self.times, vals[:, k]) for k in range(vals.shape[1])])

    def rate(self, t: float) -> np.ndarray:
        ts = self.times
        vals = np.asarray(self.values, float)
        if t < ts[0] or t >= ts[-1]:
            return np.zeros(vals.shape[1])
        i = int(np.searchsorted(ts, t, side="right")) - 1
        return (vals[i + 1] - vals[i]) / (ts[i + 1] - ts[i])

    def acceleration(self, t: float) -> np.ndarray:
        return np.zeros(len(self.values[0]))

    def breakpoints(self) -> list[float]:
        return list(self.times)


TimeFunction = Annotated[Union[Constant, Ramp, Sine, Table], Field(discriminator="type")]


def constant(value: list[float] | np.ndarray) -> Constant:
    """A :class:`Constant` time function holding ``value``."""
    return Constant(type="constant", value=[float(v) for v in value])
