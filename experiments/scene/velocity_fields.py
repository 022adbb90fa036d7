"""The `velocity_field:` entry of an object: a non-uniform initial velocity (m/s) added to the rigid motion.

Types (world coordinates x, y, z in m; velocities in m/s):
  sine        v = amplitude sin(k (x_axis - origin) + phase), k = wavenumber (rad/m) or 2 pi / wavelength (m)
  linear      v = gradient (x - origin): gradient a dim x dim matrix (1/s), origin a point (default 0)
  expression  one safe arithmetic expression in x, y (, z) per component (experiments/scene/expressions.py)

`problems(dim, x)` lists what is wrong for a scene of dimension `dim` (component counts, variables, non-finite
values at the sampled positions `x`) as (key, message) pairs; `velocities(x)` evaluates the field.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from .expressions import Expression

AXES = ("x", "y", "z")


class FieldBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    def velocities(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def shape_problems(self, dim: int) -> list[tuple[str, str]]:
        raise NotImplementedError

    def problems(self, dim: int, x: np.ndarray) -> list[tuple[str, str]]:
        found = self.shape_problems(dim)
        if not found:
            v = self.velocities(x)
            bad = ~np.isfinite(v).all(axis=1)
            if bad.any():
                p = ", ".join(f"{c:.4g}" for c in x[np.argmax(bad)])
                found.append(("", f"gives a non-finite velocity at {int(bad.sum())} of {len(x)} particles "
                                  f"(first at [{p}] m)"))
        return found


def _count(key: str, values: list, dim: int, what: str) -> list[tuple[str, str]]:
    return [] if len(values) == dim else [(key, f"needs {dim} {what} in {dim}D, got {len(values)}")]


class SineField(FieldBase):
    """v = amplitude sin(k (x_axis - origin) + phase); give wavenumber k (rad/m) or wavelength 2 pi / k (m)."""

    type: Literal["sine"]
    amplitude: list[float]  # m/s, one per component
    axis: Literal["x", "y", "z"] = "x"
    wavenumber: Annotated[float, Field(gt=0)] | None = None  # rad/m
    wavelength: Annotated[float, Field(gt=0)] | None = None  # m
    origin: float = 0.0  # m, along `axis`
    phase: float = 0.0  # rad

    @model_validator(mode="after")
    def _one_scale(self):
        if (self.wavenumber is None) == (self.wavelength is None):
            raise ValueError("wavelength: give exactly one of wavenumber (rad/m) or wavelength (m)")
        return self

    @property
    def k(self) -> float:
        return self.wavenumber if self.wavenumber is not None else 2 * math.pi / self.wavelength

    def shape_problems(self, dim):
        found = _count("amplitude", self.amplitude, dim, "components")
        if AXES.index(self.axis) >= dim:
            found.append(("axis", f"must be one of {', '.join(AXES[:dim])} in {dim}D, got {self.axis!r}"))
        return found

    def velocities(self, x):
        s = np.sin(self.k * (x[:, AXES.index(self.axis)] - self.origin) + self.phase)
        return s[:, None] * np.asarray(self.amplitude, float)[None, :]


class LinearField(FieldBase):
    """v = gradient (x - origin): `gradient` rows are components, columns axes (1/s)."""

    type: Literal["linear"]
    gradient: list[list[float]]  # 1/s
    origin: list[float] | None = None  # m, default the world origin

    def shape_problems(self, dim):
        found = _count("gradient", self.gradient, dim, "rows")
        for i, row in enumerate(self.gradient):
            found += [(f"gradient[{i}]", m) for _, m in _count("", row, dim, "entries")]
        if self.origin is not None:
            found += _count("origin", self.origin, dim, "coordinates")
        return found

    def velocities(self, x):
        o = np.zeros(x.shape[1]) if self.origin is None else np.asarray(self.origin, float)
        return (x - o) @ np.asarray(self.gradient, float).T


def _parsed(text: str) -> str:
    Expression(text)  # raises ValueError naming what is not allowed
    return text


class ExpressionField(FieldBase):
    """One expression per component in x, y (, z) (m), giving m/s, e.g. ['0.01 * sin(pi * x / 1.5)', '0']."""

    type: Literal["expression"]
    components: list[Annotated[str, AfterValidator(_parsed)]]

    def shape_problems(self, dim):
        found = _count("components", self.components, dim, "components")
        for i, text in enumerate(self.components):
            try:
                Expression(text, dim)
            except ValueError as e:
                found.append((f"components[{i}]", str(e)))
        return found

    def velocities(self, x):
        values = dict(zip(AXES, x.T, strict=False))
        return np.stack([Expression(t, x.shape[1])(values) for t in self.components], axis=1)


VelocityFieldSpec = Annotated[Union[SineField, LinearField, ExpressionField], Field(discriminator="type")]  # noqa: UP007
VELOCITY_FIELD_TYPES = ("sine", "linear", "expression")
