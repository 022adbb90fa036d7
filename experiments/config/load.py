"""Read an experiment file, apply its profile then `--set`, and validate it into an `Experiment`.

Each problem is a ConfigError naming the key path (sweep axes by alias: ``sweep.E.linspace.num``) and
the file; pydantic's errors go through the project's one translator (`experiments.validation`) in the
experiment file's dialect.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from ..overrides import check_finite
from ..scene.load import read_yaml
from ..validation import Dialect, as_one, config_errors, plain_message
from .profiles import apply_profile, apply_sets, at_experiment_profile, check_profile_keys, route_sets, sweep_by_alias
from .schema import AXIS_SUB, SUBMODELS, Axis, Experiment

UNION_MESSAGES = {
    "scene": "must be a scene file path (relative to the experiment file) or an inline scene mapping",
    "expect_diverged": "must be true/false or a list of {alias: value or condition} mappings",
}


def _model_at(fields: list[str]) -> type[BaseModel] | None:
    """The model whose keys `fields` (a key path without list indices) leads into."""
    model: type[BaseModel] | None = Experiment
    for f in fields:
        if model is Experiment:
            model = SUBMODELS.get(f)
        elif model is Axis:
            model = AXIS_SUB.get(f)
        else:
            model = None
    return model


class ExperimentDialect(Dialect):
    """Axes named by alias, unknown keys told the allowed ones, pydantic's own wording otherwise."""

    def location(self, e: dict, data: Any) -> list[str]:
        aliases = [ax.get("alias", str(i)) if isinstance(ax, Mapping) else str(i)
                   for i, ax in enumerate(data.get("sweep") or [])]
        parts: list[str] = []
        for part in e["loc"]:
            if isinstance(part, int):
                if parts == ["sweep"] and part < len(aliases):
                    parts.append(str(aliases[part]))
                elif parts:
                    parts[-1] = f"{parts[-1]}[{part}]"
                continue
            if len(parts) == 1 and parts[0] in UNION_MESSAGES:
                break  # the members of a union (str | dict) are no keys of the file
            parts.append(str(part))
        return parts

    def message(self, e: dict, where: list[str]) -> tuple[list[str], str]:
        if len(e["loc"]) > 1 and e["loc"][0] in UNION_MESSAGES and where == [e["loc"][0]]:
            return where, UNION_MESSAGES[where[0]]
        if e["type"] == "extra_forbidden":
            fields = [p.split("[")[0] for p in where if p.split("[")[0]]
            if fields and fields[0] == "sweep" and len(fields) > 1:
                fields = ["sweep", *fields[2:]]  # sweep.<alias>.x: the alias is no model field
            model = _model_at(fields[:-1])
            allowed = sorted("as" if a == "as_" else a for a in getattr(model, "model_fields", {}))
            return where, f"unknown key {where[-1]!r}" + (f"; allowed: {', '.join(allowed)}" if allowed else "")
        if e["type"] == "missing":
            return where, "required key missing"
        return where, plain_message(e)


def read_experiment(path: str | Path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"experiment file not found: {p}")
    try:
        data = read_yaml(p)  # the scenes' YAML dialect (1e5 is a float)
    except ConfigError as e:
        raise ConfigError(e.message.replace("scene file", "experiment file"), where=e.where, file=str(p)) from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"an experiment must be a mapping of keys, got {type(data).__name__}", file=str(p))
    return dict(data)


def load_experiment(source: str | Path | Mapping, *, profile: str | None = None,
                    sets: Mapping[str, Any] | None = None, file: str | None = None) -> tuple[Experiment, dict]:
    """Read, apply profile then --set, validate. Returns (experiment, scene --set items)."""
    if isinstance(source, Mapping):
        raw = copy.deepcopy(dict(source))
    else:
        file = str(source)
        raw = read_experiment(source)
    raw["sweep"] = sweep_by_alias(raw.get("sweep"), "sweep", file)
    profiles = raw.get("profiles") or {}
    check_profile_keys(profiles, file)
    check_finite(raw, file)
    if profile:
        raw = apply_profile(raw, profile, file)
    exp_sets, scene_sets = route_sets(sets or {})
    raw = apply_sets(raw, exp_sets, file)
    if scene_sets:
        merged = dict(raw.get("scene_sets") or {})
        merged.update(scene_sets)
        raw["scene_sets"] = merged
    raw["sweep"] = [{"alias": a, **{k: v for k, v in ax.items() if k != "alias"}} for a, ax in raw["sweep"].items()]
    check_finite({k: v for k, v in raw.items() if k != "profiles"}, file)
    try:
        exp = Experiment.model_validate(raw)
    except ValidationError as exc:
        errors = config_errors(exc, raw, file, ExperimentDialect())
        if profile:
            errors = [at_experiment_profile(e, profiles.get(profile) or {}, profile) for e in errors]
        raise as_one(errors) from None
    return exp, scene_sets
