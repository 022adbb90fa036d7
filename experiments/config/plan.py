"""The expanded sweep: its dimensions (an axis, a zip group or the seed), its points and the plan."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .schema import Experiment


@dataclass
class Dim:
    """One dimension of the sweep: a single axis, a zip group (named after its first alias) or the seed."""

    name: str
    aliases: list[str]
    values: dict[str, list[Any]]  # alias -> values along this dimension
    units: dict[str, str]

    @property
    def size(self) -> int:
        return len(self.values[self.aliases[0]])

    def to_dict(self) -> dict:
        return {"name": self.name, "aliases": self.aliases, "values": self.values, "units": self.units}


@dataclass
class Point:
    key: str
    values: dict[str, Any]  # alias -> value
    index: dict[str, int]  # dim name -> position along it
    sets: dict[str, Any]  # scene path -> value
    scene: dict = field(repr=False, default_factory=dict)
    expected: bool = False  # divergence expected

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={fmt_value(v)}" for k, v in self.values.items())

    def to_dict(self) -> dict:
        return {"key": self.key, "values": self.values, "index": self.index, "expected_divergence": self.expected}


@dataclass
class Plan:
    experiment: Experiment
    file: str | None
    profile: str | None
    sets: dict[str, Any]
    scene_source: Any
    scene_file: str | None
    base_scene: dict
    dims: list[Dim]
    points: list[Point]
    warnings: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.experiment.name

    @property
    def aliases(self) -> list[str]:
        return [a for d in self.dims for a in d.aliases]

    @property
    def metric_specs(self) -> list[dict]:
        return [m.to_dict() for m in self.experiment.metrics]

    @property
    def record(self) -> dict:
        return self.experiment.record.model_dump()

    def default_out(self) -> Path:
        return Path("results") / (f"{self.name}-{self.profile}" if self.profile else self.name)

    def to_dict(self) -> dict:
        return {"name": self.name, "file": self.file, "profile": self.profile, "sets": self.sets,
                "experiment": self.experiment.model_dump(mode="json", by_alias=True),
                "scene_file": self.scene_file, "dims": [d.to_dict() for d in self.dims],
                "aliases": self.aliases, "metrics": self.metric_specs,
                "metric_columns": [m.column for m in self.experiment.metrics],
                "points": [p.to_dict() for p in self.points]}


def fmt_value(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)
