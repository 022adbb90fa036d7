"""Dotted key paths into nested config dicts, and `--set path=value` parsing.

Paths use dots for mapping keys and `[i]` or `.i` for list items: ``objects.block.material.E``,
``walls.bottom.type``, ``emitters.jet.position[1]``. Values given on the command line are parsed as YAML,
so ``--set time.fixed_dt=1e-4`` gives a float and ``--set walls.bottom.type=slip`` a string.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Mapping
from typing import Any

import yaml

from .errors import ConfigError

_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def split_path(path: str) -> list[str | int]:
    """``a.b[2].c`` -> ['a', 'b', 2, 'c']; numeric segments address list items."""
    if not path or path.startswith(".") or path.endswith("."):
        raise ConfigError(f"invalid key path {path!r}")
    parts: list[str | int] = []
    pos = 0
    for m in _TOKEN.finditer(path):
        gap = path[pos:m.start()]
        if gap not in ("", "."):
            raise ConfigError(f"invalid key path {path!r}")
        key, index = m.group(1), m.group(2)
        parts.append(int(index) if index is not None else (int(key) if key.isdigit() else key))
        pos = m.end()
    if pos != len(path):
        raise ConfigError(f"invalid key path {path!r}")
    return parts


def get_path(tree: Any, path: str) -> Any:
    """The value at `path`; ConfigError naming the first missing segment if there is none."""
    node = tree
    done: list[str] = []
    for part in split_path(path):
        if isinstance(node, Mapping) and not isinstance(part, int) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(node, Mapping) and isinstance(part, int) and str(part) in node:
            node = node[str(part)]
        else:
            where = ".".join(map(str, done)) or "<top>"
            have = sorted(map(str, node)) if isinstance(node, Mapping) else None
            hint = f"; {where} has keys {have}" if have is not None else ""
            raise ConfigError(f"no such key {part!r}{hint}", where=path)
        done.append(str(part))
    return node


def has_path(tree: Any, path: str) -> bool:
    try:
        get_path(tree, path)
    except ConfigError:
        return False
    return True


def set_path(tree: dict, path: str, value: Any, *, create: bool = True) -> dict:
    """Return a deep copy of `tree` with `value` at `path`.

    With create=False the path must already exist (sweep axes, which must address a real key);
    with create=True missing mapping keys are created (optional keys such as ``time.fixed_dt``).
    """
    out = copy.deepcopy(tree)
    parts = split_path(path)
    node: Any = out
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not isinstance(part, int) or not 0 <= part < len(node):
                raise ConfigError(f"list index {part!r} out of range (length {len(node)})", where=path)
            if last:
                node[part] = value
            else:
                node = node[part]
            continue
        if not isinstance(node, dict):
            raise ConfigError(f"cannot set a key inside a {type(node).__name__}", where=path)
        key = str(part)
        if key not in node:
            if not create:
                raise ConfigError(f"no such key {key!r}; have {sorted(map(str, node))}", where=path)
            node[key] = {} if not last else None
        if last:
            node[key] = value
        else:
            if node[key] is None:
                node[key] = {}
            node = node[key]
    return out


def parse_value(text: str) -> Any:
    """Parse a command-line value as YAML (numbers, booleans, lists, strings)."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return as_number(value)


def as_number(value: Any) -> Any:
    """PyYAML reads ``1e-4`` (no dot) as a string; turn such strings into floats."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def parse_sets(items: Iterable[str] | None) -> dict[str, Any]:
    """``["a.b=1", "c=x"]`` -> {"a.b": 1, "c": "x"}; ConfigError for an item without '='."""
    out: dict[str, Any] = {}
    for item in items or ():
        if "=" not in item:
            raise ConfigError(f"--set expects path=value, got {item!r}")
        key, _, text = item.partition("=")
        key = key.strip()
        split_path(key)
        out[key] = parse_value(text)
    return out


def apply_sets(tree: dict, sets: Mapping[str, Any], *, create: bool = True) -> dict:
    for path, value in sets.items():
        tree = set_path(tree, path, value, create=create)
    return tree


def deep_merge(base: Mapping, update: Mapping) -> dict:
    """Recursively merge `update` into a copy of `base` (profiles over a config); lists are replaced."""
    out = copy.deepcopy(dict(base))
    for k, v in update.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def non_finite(tree: Any, path: str = "") -> str | None:
    """The key path of the first NaN or infinite number in a nested mapping/list, or None."""
    if isinstance(tree, float) and not math.isfinite(tree):
        return path or "(top)"
    if isinstance(tree, Mapping):
        items = ((f"{path}.{k}" if path else str(k), v) for k, v in tree.items())
    elif isinstance(tree, list | tuple):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(tree))
    else:
        return None
    for p, v in items:
        found = non_finite(v, p)
        if found is not None:
            return found
    return None


def check_finite(tree: Any, file: str | None, prefix: str = "") -> None:
    """ConfigError at the first NaN or infinite value (YAML .nan / .inf): no physical input is infinite."""
    where = non_finite(tree)
    if where is not None:
        full = f"{prefix}.{where}" if prefix else where
        raise ConfigError("must be a finite number (NaN and infinity are not allowed)", where=full, file=file)


# ---------------------------------------------------------------------- profiles (scenes and experiments)
def choose_profile(profiles: Any, name: str, *, where: str, file: str | None) -> Mapping:
    """The partial config `profiles[name]` (a mapping), or a ConfigError at `where` naming those there are."""
    if not isinstance(profiles, Mapping) or name not in profiles:
        have = ", ".join(sorted(map(str, profiles))) if isinstance(profiles, Mapping) else ""
        raise ConfigError(f"unknown profile {name!r}; available: {have or 'none'}", where=where, file=file)
    return profiles[name]


def at_profile(err: ConfigError, profile_tree: Mapping, profile: str) -> ConfigError:
    """An error at a key that the profile set is reported at the profile's path (profiles.<name>.<key>)."""
    if err.where and has_path(profile_tree, err.where):
        return ConfigError(err.message, where=f"profiles.{profile}.{err.where}", file=err.file)
    return err
