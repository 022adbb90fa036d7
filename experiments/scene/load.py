"""Read a scene (YAML file or dict), apply a profile and `--set` overrides, validate into a SceneSpec
(`load_spec`: plain data) and prepare it (`load_scene`: shapes placed, particles sampled, every check run)."""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from experiments.errors import ConfigError
from experiments.overrides import apply_sets, at_profile, check_finite, choose_profile, deep_merge
from experiments.validation import Dialect, as_one, config_errors

from . import materials, schema, shape_specs, velocity_fields
from .prepared import PreparedScene, prepare
from .schema import SceneSpec


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e5 and 2E-3 (no dot) as floats, as YAML 1.2 does."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def read_yaml(path: str | Path) -> Any:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"scene file not found: {p}")
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"not a UTF-8 text file (byte {e.start}); is it a YAML file?", file=str(p)) from None
    except OSError as e:
        raise ConfigError(f"cannot read the file: {e.strerror}", file=str(p)) from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except RecursionError:
        raise ConfigError("invalid YAML: nested too deeply", file=str(p)) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise ConfigError(f"invalid YAML: {where}{getattr(e, 'problem', None) or e}", file=str(p)) from None


def _vocabulary() -> set[str]:
    words: set[str] = set(materials.material_fields())
    mods = [schema.DomainSpec, schema.WallSpec, schema.WallsSpec, schema.TimeSpec, schema.NumericsSpec,
            schema.SamplingSpec, schema.ObjectSpec, schema.EmitterSpec, schema.SceneSpec]
    mods += [v for m in (shape_specs, velocity_fields) for v in vars(m).values()
             if isinstance(v, type) and issubclass(v, BaseModel)]
    for m in mods:
        words |= set(m.model_fields)
    return words | {"profiles"}


def load_spec(source: str | Path | Mapping, *, profile: str | None = None, sets: Mapping[str, Any] | None = None,
              file: str | None = None) -> SceneSpec:
    """Validate a scene file or dict; `profile` merges ``profiles[profile]``, `sets` {dotted path: value} last.
    Nothing is sampled: the checks that need particles run in `load_scene` (or `prepare`).

    Raises ConfigError (ConfigErrors for several problems) naming each key path and the file.
    Relative asset paths are read from the file's folder (the current folder for a dict without `file`).
    """
    spec, _ = _validate(source, profile, sets, file)
    return spec


def load_scene(source: str | Path | Mapping, *, profile: str | None = None, sets: Mapping[str, Any] | None = None,
               file: str | None = None) -> PreparedScene:
    """`load_spec`, then prepare the scene: place its shapes, sample its particles and run the checks that
    need them, with the same ConfigErrors (key path, profile path, file)."""
    spec, chosen = _validate(source, profile, sets, file)
    try:
        return prepare(spec)
    except ConfigError as exc:
        errors = [ConfigError(e.message, where=e.where, file=spec.file) for e in getattr(exc, "errors", [exc])]
        if profile:
            errors = [at_profile(e, chosen, profile) for e in errors]
        raise as_one(errors) from None


def _validate(source: str | Path | Mapping, profile: str | None, sets: Mapping[str, Any] | None,
              file: str | None) -> tuple[SceneSpec, Mapping]:
    """(the validated spec, the profile's partial scene)."""
    if isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
    else:
        file = file or str(source)
        data = read_yaml(source)
    base_dir = Path(file).resolve().parent if file else Path.cwd()
    if not isinstance(data, Mapping):
        raise ConfigError(f"a scene must be a mapping of keys, got {type(data).__name__}", file=file)
    data = dict(data)
    profiles = data.pop("profiles", None) or {}
    if not isinstance(profiles, Mapping) or not all(isinstance(v, Mapping) for v in profiles.values()):
        raise ConfigError("must map profile names to partial scenes", where="profiles", file=file)
    chosen: Mapping = {}
    if profile:
        chosen = choose_profile(profiles, profile, where="profiles", file=file)
        check_finite(chosen, file, f"profiles.{profile}")
        data = deep_merge(data, chosen)
    if sets:
        try:
            data = apply_sets(data, dict(sets))
        except ConfigError as e:
            raise ConfigError(e.message, where=e.where, file=file) from None
    check_finite(data, file)
    try:
        spec = SceneSpec.model_validate(data, context={"base_dir": str(base_dir)})
    except ValidationError as exc:
        errors = config_errors(exc, data, file, Dialect(_vocabulary()))
        if profile:
            errors = [at_profile(e, chosen, profile) for e in errors]
        raise as_one(errors) from None
    spec._file, spec._profile = file, profile
    return spec, chosen
