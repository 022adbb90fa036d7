"""The experiment file's schema (pydantic, extra keys forbidden): axes and their value sources, metrics,
what is recorded, checkpoints, the expected divergence and profiles. See docs/sweeps.md."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..overrides import as_number, split_path
from ..storage import PARTICLE_FIELDS

NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")
ALIAS = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
SOURCES = ("values", "linspace", "logspace", "range")
SEED = "seed"
RESERVED = {"status", "wall_time", "substeps", "point", "message", "diverged_check", "diverged_time"}
SIG = 12  # significant digits kept for generated axis values (1e4, not 9999.999999999998)

# Units of common scene keys, for axis coordinates in metrics.nc when an axis gives no `units`.
UNITS_BY_KEY = {
    "E": "Pa", "bulk_modulus": "Pa", "nu": "1", "density": "kg/m^3", "viscosity": "Pa s", "friction_angle": "degree",
    "theta_c": "1", "theta_s": "1", "xi": "1", "h_min": "1", "h_max": "1", "friction": "1", "fixed_dt": "s",
    "max_dt": "s", "duration": "s", "fps": "1/s", "cfl": "1", "n_grid": "1", "dx": "m", "ppc": "1", "count": "1",
    "seed": "1", "velocity": "m/s", "speed": "m/s", "position": "m", "size": "m", "radius": "m", "width": "m",
    "gravity": "m/s^2", "rate": "1/s", "flip_ratio": "1", "angular_velocity": "rad/s", "rotation": "degree",
    "start": "s", "stop": "s", "check_every": "1", "padding": "1",
}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Span(Strict):
    start: float
    stop: float
    num: int = Field(ge=1)


class Steps(Strict):
    start: float
    stop: float
    step: float

    @model_validator(mode="after")
    def _step(self):
        if self.step == 0 or not math.isfinite(self.step):
            raise ValueError("step: must be a non-zero number")
        return self


class Axis(Strict):
    """One swept scene key. Exactly one of values / linspace / logspace / range gives its values."""

    alias: str
    path: str
    values: list[Any] | None = None
    linspace: Span | None = None
    logspace: Span | None = None
    range: Steps | None = None
    zip: str | None = None
    units: str | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if not ALIAS.match(self.alias):
            raise ValueError(f"alias: must be an identifier (letters, digits, '_'), got {self.alias!r}")
        given = [k for k in SOURCES if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of {', '.join(SOURCES)} (got {', '.join(given) or 'none'})")
        if self.logspace is not None and not (self.logspace.start > 0 and self.logspace.stop > 0):
            raise ValueError("logspace: start and stop are values (not exponents) and must be > 0")
        split_path(self.path)
        return self

    def expand(self) -> list[Any]:
        if self.values is not None:
            return [as_number(v) for v in self.values]
        if self.linspace is not None:
            s = self.linspace
            return [_clean(v) for v in np.linspace(s.start, s.stop, s.num)]
        if self.logspace is not None:
            s = self.logspace
            return [_clean(v) for v in np.geomspace(s.start, s.stop, s.num)]
        r = self.range
        if all(float(x).is_integer() for x in (r.start, r.stop, r.step)):
            return list(range(int(r.start), int(r.stop), int(r.step)))
        n = max(0, math.ceil((r.stop - r.start) / r.step - 1e-9))
        return [_clean(r.start + i * r.step) for i in range(n)]

    def coord_units(self, values: list | None = None) -> str:
        if self.units:
            return self.units
        if values and not any(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            return "-"  # names, flags, mappings
        keys = [p for p in split_path(self.path) if isinstance(p, str)]
        return UNITS_BY_KEY.get(keys[-1], "unknown") if keys else "unknown"


class MetricSpec(Strict):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    name: str
    params: dict[str, Any] = Field(default_factory=dict)
    as_: str | None = Field(None, alias="as")

    @property
    def column(self) -> str:
        return self.as_ or self.name

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"name": self.name, "params": self.params}
        if self.as_:
            d["as"] = self.as_
        return d


class RecordSpec(Strict):
    fields: list[str] = Field(default_factory=lambda: ["position", "velocity"])
    every: int = Field(1, ge=1)

    @field_validator("fields")
    @classmethod
    def _known(cls, v: list[str]) -> list[str]:
        bad = [f for f in v if f not in PARTICLE_FIELDS]
        if bad:
            raise ValueError(f"unknown particle field(s) {bad}; choose from {', '.join(PARTICLE_FIELDS)}")
        return v


class CheckpointSpec(Strict):
    """Engine checkpoints of a running point: every `every` s of wall time (null: never)."""

    every: float | None = Field(300.0, ge=0)


class Experiment(Strict):
    name: str
    description: str = ""
    scene: str | dict[str, Any]
    scene_profile: str | None = None
    scene_sets: dict[str, Any] = Field(default_factory=dict)
    sweep: list[Axis] = Field(default_factory=list)
    repeats: int = Field(1, ge=1)
    metrics: list[MetricSpec] = Field(default_factory=list)
    record: RecordSpec = Field(default_factory=RecordSpec)
    checkpoint: CheckpointSpec = Field(default_factory=CheckpointSpec)
    expect_diverged: bool | list[dict[str, Any]] = Field(default_factory=list)
    profiles: dict[str, dict[str, Any]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _name(self):
        if not NAME.match(self.name):
            raise ValueError(f"name: must use only letters, digits, '_', '-' and '.', got {self.name!r}")
        return self


SUBMODELS: dict[str, type[BaseModel]] = {"sweep": Axis, "metrics": MetricSpec, "record": RecordSpec,
                                         "checkpoint": CheckpointSpec}
AXIS_SUB = {"linspace": Span, "logspace": Span, "range": Steps}


def _clean(v: float) -> float:
    return float(f"{float(v):.{SIG}g}")
