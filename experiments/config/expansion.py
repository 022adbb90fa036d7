"""Expand a validated experiment into its points: the scene loaded (and prepared, so that every check
runs) once per point, axes and zip groups and repeats as dimensions, each point keyed by a content hash.

    plan = load_plan("configs/youngs_modulus.yaml", profile="quick", sets={"repeats": 2})
    for p in plan.points:
        p.key, p.values, p.scene      # content hash, {alias: value}, resolved scene dict

Nothing is run or written here; every problem is a ConfigError naming the key path and the file.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import metrics as metric_registry
from ..conditions import OPS, SELECT_RTOL, expected_divergence, same_value, unknown_operators
from ..errors import ConfigError, ConfigErrors
from ..overrides import get_path
from ..points import content_hash, point_payload
from .load import load_experiment
from .plan import Dim, Plan, Point, fmt_value
from .schema import RESERVED, SEED, Experiment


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
    from ..resources import check_substeps
    from ..scene import load_scene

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


def _check_expect(exp: Experiment, aliases: list[str], file: str | None) -> None:
    if isinstance(exp.expect_diverged, bool):
        return
    for i, entry in enumerate(exp.expect_diverged):
        for alias, cond in entry.items():
            where = f"expect_diverged[{i}].{alias}"
            if alias not in aliases:
                raise ConfigError(f"unknown alias {alias!r}; sweep aliases: {', '.join(aliases)}", where=where,
                                  file=file)
            bad = unknown_operators(cond)
            if bad:
                raise ConfigError(f"unknown condition(s) {bad}; use {', '.join(sorted(OPS))}", where=where,
                                  file=file)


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
        label = ", ".join(f"{k}={fmt_value(v)}" for k, v in values.items())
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
        if not any(same_value(h, v, SELECT_RTOL) for h in have):
            uniq = sorted({fmt_value(h) for h in have})
            raise ConfigError(f"no point has {a}={fmt_value(v)}; values: {', '.join(uniq)}", where=f"--only {a}")
    return [p for p in plan.points if all(same_value(p.values[a], v, SELECT_RTOL) for a, v in only.items())]
