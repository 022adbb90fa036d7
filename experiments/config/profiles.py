"""An experiment's profiles and `--set` items, applied to the raw file before validation.

Sweep axes are merged by alias (a profile's `sweep` list replaces the sweep, a mapping {alias: partial
axis} changes those axes; a new value source replaces the old one); `--set scene.<path>` items go to the
scene. Path handling and the profile lookup are those of `experiments.overrides`, shared with scenes.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError
from ..overrides import at_profile, choose_profile, deep_merge, set_path, split_path
from .schema import SOURCES, Experiment


def sweep_by_alias(sweep: Any, where: str, file: str | None) -> dict[str, dict]:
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


def apply_profile(raw: dict, profile: str, file: str | None) -> dict:
    prof = choose_profile(raw.get("profiles") or {}, profile, where="--profile", file=file)
    if not isinstance(prof, Mapping):
        raise ConfigError("a profile must be a mapping (a partial experiment)", where=f"profiles.{profile}",
                          file=file)
    prof = dict(prof)
    out = dict(raw)
    if "sweep" in prof:
        upd = prof.pop("sweep")
        out["sweep"] = _merge_sweep(out["sweep"], sweep_by_alias(upd, f"profiles.{profile}.sweep", file),
                                    replace=isinstance(upd, list))
    return deep_merge(out, prof)


def route_sets(sets: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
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


def apply_sets(raw: dict, sets: Mapping[str, Any], file: str | None) -> dict:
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


def check_profile_keys(profiles: Any, file: str | None) -> None:
    """A profile may set any experiment key but its name and the profiles themselves."""
    if not isinstance(profiles, Mapping):
        return
    allowed = set(Experiment.model_fields) - {"profiles", "name"}
    for pname, prof in profiles.items():
        if isinstance(prof, Mapping):
            for k in prof:
                if k not in allowed:
                    raise ConfigError(f"unknown key {k!r}; a profile may set {', '.join(sorted(allowed))}",
                                      where=f"profiles.{pname}.{k}", file=file)


def at_experiment_profile(err: ConfigError, prof: Mapping, profile: str) -> ConfigError:
    """An error at a key the profile set, reported at the profile's path (its sweep named by alias)."""
    tree = dict(prof)
    if isinstance(tree.get("sweep"), list):
        tree["sweep"] = sweep_by_alias(tree["sweep"], "sweep", None)
    return at_profile(err, tree, profile)
