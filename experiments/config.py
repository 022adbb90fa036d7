"""Experiment configs: the schema (pydantic, extra keys forbidden), profiles and `--set`, and expansion of
the sweep into points.

    plan = load_plan("configs/experiments/stiffness.yaml", profile="quick", sets={"repeats": 2})
    for p in plan.points:
        p.key, p.values, p.scene      # content hash, {alias: value}, resolved scene dict

Every check runs here, before any point runs; each problem is a ConfigError naming the key path and the
file. See docs/sweeps.md for the file format.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import metrics as metric_registry
from .errors import ConfigError, ConfigErrors
from .overrides import as_number, check_finite, deep_merge, get_path, has_path, set_path, split_path
from .points import content_hash, point_payload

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
        from .storage import PARTICLE_FIELDS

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


# ---------------------------------------------------------------------- plan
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
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.values.items())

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


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


# ---------------------------------------------------------------------- reading and overrides
def read_experiment(path: str | Path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"experiment file not found: {p}")
    try:
        from .scene import read_yaml  # same YAML dialect as scenes (1e5 is a float)

        data = read_yaml(p)
    except ConfigError as e:
        raise ConfigError(e.message.replace("scene file", "experiment file"), where=e.where, file=str(p)) from None
    except ImportError:  # pragma: no cover - scene layer always present
        data = yaml.safe_load(p.read_text())
    if not isinstance(data, Mapping):
        raise ConfigError(f"an experiment must be a mapping of keys, got {type(data).__name__}", file=str(p))
    return dict(data)


def _sweep_by_alias(sweep: Any, where: str, file: str | None) -> dict[str, dict]:
    """The sweep list as {alias: axis dict} (checking aliases), or a partial mapping form as given."""
    if sweep is None:
        return {}
    if isinstance(sweep, Mapping):
        out = {}
        for alias, ax in sweep.items():
            if not isinstance(ax, Mapping):
                raise ConfigError("each axis must be a mapping", where=f"{where}.{alias}", file=file)
            out[str(alias)] = dict(ax)
        return out
    if not isinstance(sweep, list):
        raise ConfigError(f"must be a list of axes, got {type(sweep).__name__}", where=where, file=file)
    out: dict[str, dict] = {}
    for i, ax in enumerate(sweep):
        if not isinstance(ax, Mapping):
            raise ConfigError(f"must be a mapping with alias and path, got {ax!r}", where=f"{where}[{i}]", file=file)
        alias = ax.get("alias")
        if not isinstance(alias, str) or not alias:
            raise ConfigError("every axis needs an alias", where=f"{where}[{i}].alias", file=file)
        if alias in out:
            raise ConfigError(f"duplicate alias {alias!r}", where=f"{where}[{i}].alias", file=file)
        out[alias] = dict(ax)
    return out


def _merge_axis(base: dict, update: Mapping) -> dict:
    """Axis override: a new value source replaces the old one (values over linspace, ...)."""
    out = dict(base)
    if any(k in update for k in SOURCES):
        for k in SOURCES:
            out.pop(k, None)
    return deep_merge(out, update)


def _merge_sweep(base: dict[str, dict], update: dict[str, dict], replace: bool) -> dict[str, dict]:
    if replace:
        return update
    out = dict(base)
    for alias, ax in update.items():
        out[alias] = _merge_axis(out.get(alias, {}), ax)
    return out


def _apply_profile(raw: dict, profile: str, file: str | None) -> dict:
    profiles = raw.get("profiles") or {}
    if not isinstance(profiles, Mapping) or profile not in profiles:
        have = ", ".join(sorted(profiles)) if isinstance(profiles, Mapping) else ""
        raise ConfigError(f"unknown profile {profile!r}; available: {have or 'none'}", where="--profile", file=file)
    prof = profiles[profile]
    if not isinstance(prof, Mapping):
        raise ConfigError("a profile must be a mapping (a partial experiment)", where=f"profiles.{profile}",
                          file=file)
    prof = dict(prof)
    out = dict(raw)
    if "sweep" in prof:
        upd = prof.pop("sweep")
        out["sweep"] = _merge_sweep(out["sweep"], _sweep_by_alias(upd, f"profiles.{profile}.sweep", file),
                                    replace=isinstance(upd, list))
    return deep_merge(out, prof)


def _route_sets(sets: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split --set items into (experiment paths, scene paths)."""
    exp, scene = {}, {}
    for path, value in sets.items():
        for prefix in ("scene.", "scene_sets."):
            if path.startswith(prefix):
                scene[path[len(prefix):]] = value
                break
        else:
            exp[path] = value
    return exp, scene


def _apply_sets(raw: dict, sets: Mapping[str, Any], file: str | None) -> dict:
    out = raw
    for path, value in sets.items():
        parts = split_path(path)
        if parts[0] == "sweep" and len(parts) >= 2:
            aliases = list(out["sweep"])
            alias = parts[1]
            if isinstance(alias, int):
                if not 0 <= alias < len(aliases):
                    raise ConfigError(f"sweep has {len(aliases)} axes", where=f"--set {path}", file=file)
                alias = aliases[alias]
            alias = str(alias)
            sweep = dict(out["sweep"])
            axis = sweep.get(alias, {"alias": alias})
            if len(parts) == 2:
                if not isinstance(value, Mapping):
                    raise ConfigError("an axis must be a mapping", where=f"--set {path}", file=file)
                sweep[alias] = _merge_axis(axis, dict(value))
            elif len(parts) > 3 and isinstance(axis.get(parts[2]), Mapping):  # one key inside a source
                sweep[alias] = set_path(copy.deepcopy(axis), ".".join(map(str, parts[2:])), value)
            else:
                sweep[alias] = _merge_axis(axis, set_path({}, ".".join(map(str, parts[2:])), value))
            out = {**out, "sweep": sweep}
            continue
        if parts[0] not in Experiment.model_fields:
            raise ConfigError(f"unknown experiment key {parts[0]!r} (scene keys take the prefix scene.); allowed: "
                              f"{', '.join(sorted(Experiment.model_fields))}", where=f"--set {path}", file=file)
        try:
            out = set_path(out, path, value)
        except ConfigError as e:
            raise ConfigError(e.message, where=f"--set {path}", file=file) from None
    return out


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


def _validation_errors(exc: ValidationError, data: dict, file: str | None) -> list[ConfigError]:
    """Pydantic errors as ConfigErrors with key paths (sweep axes named by alias: sweep.E.linspace.num)."""
    aliases = [ax.get("alias", str(i)) if isinstance(ax, Mapping) else str(i)
               for i, ax in enumerate(data.get("sweep") or [])]
    errors: dict[str, ConfigError] = {}
    for e in exc.errors():
        loc = list(e["loc"])
        parts: list[str] = []
        fields: list[str] = []
        msg = e["msg"].removeprefix("Value error, ")
        for part in loc:
            if isinstance(part, int):
                if parts == ["sweep"] and part < len(aliases):
                    parts.append(str(aliases[part]))
                elif parts:
                    parts[-1] = f"{parts[-1]}[{part}]"
                continue
            if len(parts) == 1 and parts[0] in UNION_MESSAGES:
                msg = UNION_MESSAGES[parts[0]]
                break
            parts.append(str(part))
            fields.append(str(part))
        where = ".".join(parts) or None
        if e["type"] == "extra_forbidden":
            model = _model_at(fields[:-1])
            allowed = sorted("as" if a == "as_" else a for a in getattr(model, "model_fields", {}))
            msg = f"unknown key {fields[-1]!r}" + (f"; allowed: {', '.join(allowed)}" if allowed else "")
        elif e["type"] == "missing":
            msg = "required key missing"
        errors.setdefault(where or "", ConfigError(msg, where=where, file=file))
    return list(errors.values())


def _at_profile(err: ConfigError, prof: Mapping, profile: str) -> ConfigError:
    """An error at a key the profile set, reported at the profile's path (profiles.<name>.<key>)."""
    if not err.where:
        return err
    tree = dict(prof)
    if isinstance(tree.get("sweep"), list):
        tree["sweep"] = _sweep_by_alias(tree["sweep"], "sweep", None)
    if has_path(tree, err.where):
        return ConfigError(err.message, where=f"profiles.{profile}.{err.where}", file=err.file)
    return err


def load_experiment(source: str | Path | Mapping, *, profile: str | None = None,
                    sets: Mapping[str, Any] | None = None, file: str | None = None) -> tuple[Experiment, dict]:
    """Read, apply profile then --set, validate. Returns (experiment, scene --set items)."""
    if isinstance(source, Mapping):
        raw = copy.deepcopy(dict(source))
    else:
        file = str(source)
        raw = read_experiment(source)
    raw["sweep"] = _sweep_by_alias(raw.get("sweep"), "sweep", file)
    profiles = raw.get("profiles") or {}
    if isinstance(profiles, Mapping):
        allowed = set(Experiment.model_fields) - {"profiles", "name"}
        for pname, prof in profiles.items():
            if isinstance(prof, Mapping):
                for k in prof:
                    if k not in allowed:
                        raise ConfigError(f"unknown key {k!r}; a profile may set {', '.join(sorted(allowed))}",
                                          where=f"profiles.{pname}.{k}", file=file)
    check_finite(raw, file)
    if profile:
        raw = _apply_profile(raw, profile, file)
    exp_sets, scene_sets = _route_sets(sets or {})
    raw = _apply_sets(raw, exp_sets, file)
    if scene_sets:
        merged = dict(raw.get("scene_sets") or {})
        merged.update(scene_sets)
        raw["scene_sets"] = merged
    raw["sweep"] = [{"alias": a, **{k: v for k, v in ax.items() if k != "alias"}} for a, ax in raw["sweep"].items()]
    check_finite({k: v for k, v in raw.items() if k != "profiles"}, file)
    try:
        exp = Experiment.model_validate(raw)
    except ValidationError as exc:
        errors = _validation_errors(exc, raw, file)
        if profile:
            errors = [_at_profile(e, profiles.get(profile) or {}, profile) for e in errors]
        raise (errors[0] if len(errors) == 1 else ConfigErrors(errors)) from None
    return exp, scene_sets


# ---------------------------------------------------------------------- scene and expansion
def _scene_source(exp: Experiment, file: str | None) -> tuple[Any, str | None]:
    if isinstance(exp.scene, dict):  # relative assets are read from the experiment file's folder
        return exp.scene, str(Path(file).resolve()) if file else None
    base = Path(file).resolve().parent if file else Path.cwd()
    p = Path(exp.scene).expanduser()
    p = p if p.is_absolute() else base / p
    if not p.is_file():
        raise ConfigError(f"scene file not found: {p}", where="scene", file=file)
    return str(p), str(p)


def _load(source: Any, scene_file: str | None, profile: str | None, sets: dict, caught: list[str],
          force: bool = False) -> dict:
    from .resources import check_substeps
    from .scene_bridge import load_scene

    with warnings.catch_warnings(record=True) as ws:
        warnings.simplefilter("always")
        spec = load_scene(source, profile=profile, sets=sets, file=scene_file)
    check_substeps(spec, force=force)
    for w in ws:
        msg = str(w.message)
        if msg not in caught:
            caught.append(msg)
    return spec.to_dict()


def _object_keys(scene: dict) -> list[str]:
    objs = scene.get("objects") or {}
    return list(objs) if isinstance(objs, Mapping) else [str(i) for i in range(len(objs))]


def _dims(exp: Experiment, base_scene: dict, file: str | None) -> list[Dim]:
    if not exp.sweep and exp.repeats == 1:
        raise ConfigError("empty sweep: give at least one axis (or repeats > 1)", where="sweep", file=file)
    dims: list[Dim] = []
    groups: dict[str, Dim] = {}
    paths: dict[str, str] = {}
    for ax in exp.sweep:
        where = f"sweep.{ax.alias}"
        if ax.alias == SEED and exp.repeats > 1:
            raise ConfigError(f"alias {SEED!r} is taken by repeats", where=f"{where}.alias", file=file)
        if ax.alias in RESERVED:
            raise ConfigError(f"alias {ax.alias!r} is reserved for a summary column", where=f"{where}.alias",
                              file=file)
        try:
            get_path(base_scene, ax.path)
        except ConfigError as e:
            raise ConfigError(f"unknown axis path {ax.path!r} in the scene: {e.message}", where=f"{where}.path",
                              file=file) from None
        if ax.path in paths:
            raise ConfigError(f"path {ax.path!r} is already swept by axis {paths[ax.path]!r}", where=f"{where}.path",
                              file=file)
        paths[ax.path] = ax.alias
        vals = ax.expand()
        if not vals:
            raise ConfigError("the axis has no values", where=where, file=file)
        if len({_hashable(v) for v in vals}) != len(vals):
            raise ConfigError(f"repeated values {vals}", where=where, file=file)
        if ax.zip is not None and ax.zip in groups:
            g = groups[ax.zip]
            if len(vals) != g.size:
                raise ConfigError(f"zipped axes must have equal lengths: {ax.alias!r} has {len(vals)} values, "
                                  f"{g.aliases[0]!r} has {g.size} (zip group {ax.zip!r})", where=f"{where}.zip",
                                  file=file)
            g.aliases.append(ax.alias)
            g.values[ax.alias] = vals
            g.units[ax.alias] = ax.coord_units(vals)
            continue
        d = Dim(name=ax.alias, aliases=[ax.alias], values={ax.alias: vals}, units={ax.alias: ax.coord_units(vals)})
        dims.append(d)
        if ax.zip is not None:
            groups[ax.zip] = d
    if exp.repeats > 1:
        dims.append(Dim(name=SEED, aliases=[SEED], values={SEED: list(range(exp.repeats))}, units={SEED: "1"}))
    return dims


def _hashable(v: Any) -> Any:
    return repr(v) if isinstance(v, list | dict) else v


def _matches(value: Any, cond: Any) -> bool:
    if isinstance(cond, Mapping):
        ops = {"lt": lambda a, b: a < b, "le": lambda a, b: a <= b, "gt": lambda a, b: a > b,
               "ge": lambda a, b: a >= b, "eq": _equal, "ne": lambda a, b: not _equal(a, b),
               "in": lambda a, b: any(_equal(a, x) for x in b)}
        return all(ops[op](value, arg) for op, arg in cond.items())
    if isinstance(cond, list):
        return any(_equal(value, c) for c in cond)
    return _equal(value, cond)


def _equal(a: Any, b: Any, rtol: float = 1e-9) -> bool:
    a, b = as_number(a), as_number(b)
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=rtol, abs_tol=0.0)
    return a == b


OPS = {"lt", "le", "gt", "ge", "eq", "ne", "in"}


def _check_expect(exp: Experiment, aliases: list[str], file: str | None) -> None:
    if isinstance(exp.expect_diverged, bool):
        return
    for i, entry in enumerate(exp.expect_diverged):
        for alias, cond in entry.items():
            where = f"expect_diverged[{i}].{alias}"
            if alias not in aliases:
                raise ConfigError(f"unknown alias {alias!r}; sweep aliases: {', '.join(aliases)}", where=where,
                                  file=file)
            if isinstance(cond, Mapping):
                bad = set(cond) - OPS
                if bad:
                    raise ConfigError(f"unknown condition(s) {sorted(bad)}; use {', '.join(sorted(OPS))}",
                                      where=where, file=file)


def expected_divergence(exp_expect: bool | Sequence[Mapping], values: Mapping[str, Any]) -> bool:
    """Whether a point with these alias values is declared as expected to diverge."""
    if isinstance(exp_expect, bool):
        return exp_expect
    return any(all(a in values and _matches(values[a], c) for a, c in entry.items()) for entry in exp_expect)


def _seed_sets(scene: dict, seed: int) -> dict[str, Any]:
    return {f"objects.{k}.sampling.seed": int(seed) for k in _object_keys(scene)}


def load_plan(source: str | Path | Mapping, *, profile: str | None = None, sets: Mapping[str, Any] | None = None,
              file: str | None = None, force: bool = False) -> Plan:
    """Validate an experiment completely and expand it into points (nothing is run or written). `force`
    lets through points estimated at more than resources.MAX_SUBSTEPS substeps."""
    exp, _ = load_experiment(source, profile=profile, sets=sets, file=file)
    file = file if isinstance(source, Mapping) else str(source)
    for i, m in enumerate(exp.metrics):
        try:
            metric_registry.check_spec(m.to_dict(), where=f"metrics[{i}]")
        except ConfigError as e:
            raise ConfigError(e.message, where=e.where, file=file) from None
    cols = [m.column for m in exp.metrics]
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise ConfigError(f"duplicate metric column(s) {dup}; give `as:` names", where="metrics", file=file)
    src, scene_file = _scene_source(exp, file)
    caught: list[str] = []
    try:
        base = _load(src, scene_file, exp.scene_profile, dict(exp.scene_sets), caught, force)
    except ConfigError as e:
        raise _scene_error(e, scene_file or file, None) from None
    _check_metric_objects(exp, base, file)
    dims = _dims(exp, base, file)
    aliases = [a for d in dims for a in d.aliases]
    clash = sorted(set(aliases) & set(cols))
    if clash:
        raise ConfigError(f"metric column(s) {clash} clash with sweep aliases", where="metrics", file=file)
    _check_expect(exp, aliases, file)
    paths = {ax.alias: ax.path for ax in exp.sweep}
    from engine import ENGINE_VERSION

    record = exp.record.model_dump()
    mspecs = [m.to_dict() for m in exp.metrics]
    points: list[Point] = []
    seen: dict[str, Point] = {}
    for combo in itertools.product(*[range(d.size) for d in dims]):
        values: dict[str, Any] = {}
        index: dict[str, int] = {}
        for d, i in zip(dims, combo, strict=True):
            index[d.name] = i
            for a in d.aliases:
                values[a] = d.values[a][i]
        sets_i = {paths[a]: v for a, v in values.items() if a in paths}
        if SEED in values and exp.repeats > 1:
            sets_i.update(_seed_sets(base, values[SEED]))
        label = ", ".join(f"{k}={_fmt(v)}" for k, v in values.items())
        try:
            scene = _load(src, scene_file, exp.scene_profile, {**exp.scene_sets, **sets_i}, caught, force)
        except ConfigError as e:
            raise _scene_error(e, scene_file or file, label) from None
        key = content_hash(point_payload(scene, record, mspecs, ENGINE_VERSION))
        p = Point(key=key, values=values, index=index, sets=sets_i, scene=scene,
                  expected=expected_divergence(exp.expect_diverged, values))
        if key in seen:
            raise ConfigError(f"points {seen[key].label!r} and {label!r} resolve to the same scene "
                              "(an axis path that the scene ignores or overrides?)", where="sweep", file=file)
        seen[key] = p
        points.append(p)
    return Plan(experiment=exp, file=file, profile=profile, sets=dict(sets or {}), scene_source=src,
                scene_file=scene_file, base_scene=base, dims=dims, points=points, warnings=caught)


OBJECT_PARAMS = ("object", "ball", "target")  # metric parameters that name an object of the scene


def _check_metric_objects(exp: Experiment, scene: dict, file: str | None) -> None:
    """Metric parameters (given or defaulted) that name an object must name one in the scene."""
    import inspect

    names = [*(scene.get("objects") or {}), *(scene.get("emitters") or {})]
    for i, m in enumerate(exp.metrics):
        sig = inspect.signature(metric_registry.get(m.name).func).parameters
        for p in OBJECT_PARAMS:
            given = p in m.params
            value = m.params[p] if given else (sig[p].default if p in sig else None)
            if isinstance(value, str) and value not in names:
                where = f"metrics[{i}].params.{p}" if given else f"metrics[{i}].name"
                how = "" if given else f" (the default of {m.name!r}'s parameter {p!r}; give params.{p})"
                raise ConfigError(f"no object {value!r} in the scene{how}; objects: {', '.join(names) or 'none'}",
                                  where=where, file=file)


def _scene_error(e: ConfigError, file: str | None, label: str | None) -> ConfigError:
    suffix = f" (sweep point {label})" if label else ""
    if isinstance(e, ConfigErrors):
        return ConfigErrors([ConfigError(x.message + suffix, where=_scene_where(x.where), file=x.file or file)
                             for x in e.errors])
    return ConfigError(e.message + suffix, where=_scene_where(e.where), file=e.file or file)


def _scene_where(where: str | None) -> str:
    return f"scene.{where}" if where else "scene"


def select(plan: Plan, only: Mapping[str, Any]) -> list[Point]:
    """The points matching every `alias=value` of `only` (floats compared with a relative tolerance)."""
    if not only:
        return list(plan.points)
    aliases = plan.aliases
    for a, v in only.items():
        if a not in aliases:
            raise ConfigError(f"unknown alias {a!r}; sweep aliases: {', '.join(aliases)}", where=f"--only {a}")
        have = [p.values[a] for p in plan.points]
        if not any(_equal(h, v, rtol=1e-6) for h in have):
            uniq = sorted({_fmt(h) for h in have})
            raise ConfigError(f"no point has {a}={_fmt(v)}; values: {', '.join(uniq)}", where=f"--only {a}")
    return [p for p in plan.points if all(_equal(p.values[a], v, rtol=1e-6) for a, v in only.items())]
