"""The one translator from pydantic's ValidationError to ConfigErrors whose `where` is the dotted key path
of the input, used by scene files (`Dialect`) and experiment files (`experiments.config.load`'s dialect).

pydantic's `loc` also names union members and discriminator tags (``material.elastic.E``); walking the
raw input alongside keeps only the keys that are really there, so the path reads ``material.E``. A
dialect decides how a location is named, what an unknown key is told and how a message reads.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from experiments.errors import ConfigError, ConfigErrors

_KEYED = re.compile(r"^([A-Za-z_][\w]*(?:\[\d+\])?): (.+)$", re.S)
_BOUND = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}


def input_path(loc: tuple, data: Any, kind: str = "") -> list[str]:
    """The part of `loc` that addresses keys and items present in `data` (plus a final missing/extra key)."""
    out: list[str] = []
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(node, Mapping) and part in node:
            out.append(str(part))
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out[-1:] = [f"{out[-1]}[{part}]"] if out else [f"[{part}]"]
            node = node[part]
        elif last and kind in ("missing", "extra_forbidden") and isinstance(node, Mapping):
            out.append(part)  # a missing or an unknown key
    return out


def _num(v: Any) -> str:
    return repr(v) if isinstance(v, str) else str(v)


def plain_message(e: dict) -> str:
    """pydantic's own message, without its 'Value error, ' prefix."""
    return re.sub(r"^(Value|Assertion) error, ", "", e["msg"])


class Dialect:
    """How one kind of file names its problems. The default reads like a scene file's: did-you-mean hints
    from `vocabulary` (every key the schema knows) and messages such as 'must be > 0, got -5'."""

    def __init__(self, vocabulary: set[str] | None = None):
        self.vocabulary = vocabulary or set()

    def location(self, e: dict, data: Any) -> list[str]:
        return input_path(tuple(e["loc"]), data, e["type"])

    def unknown_key(self, where: list[str]) -> str:
        key = where[-1] if where else "?"
        if key in self.vocabulary:
            return "unknown key here"
        close = difflib.get_close_matches(str(key), sorted(self.vocabulary), n=1, cutoff=0.7)
        return "unknown key" + (f" (did you mean {close[0]!r}?)" if close else "")

    def message(self, e: dict, where: list[str]) -> tuple[list[str], str]:
        kind, ctx, value = e["type"], e.get("ctx") or {}, e.get("input")
        if kind == "extra_forbidden":
            return where, self.unknown_key(where)
        if kind == "missing":
            return where, "required key is missing"
        if kind in ("union_tag_invalid", "union_tag_not_found"):
            what = where[-1] if where else "entry"
            tags = ctx.get("expected_tags", "").replace("'", "")
            if kind == "union_tag_not_found":
                return [*where, "type"], f"needs a 'type' key: one of {tags}"
            return [*where, "type"], f"unknown {what} type {ctx.get('tag')!r}; choose one of {tags}"
        if kind == "literal_error":
            return where, f"must be one of {ctx.get('expected')}, got {_num(value)}"
        if kind in _BOUND:
            op = _BOUND[kind]
            bound = ctx.get({">": "gt", ">=": "ge", "<": "lt", "<=": "le"}[op])
            return where, f"must be {op} {bound:g}, got {_num(value)}"
        if kind in ("float_parsing", "float_type", "int_parsing", "int_type", "int_from_float", "finite_number"):
            # a float field is `int | float`: its int member's complaint means "a number"
            what = "an integer" if kind.startswith("int") and e["loc"][-1:] != ("int",) else "a number"
            return where, f"must be {what}, got {_num(value)}"
        if kind in ("list_type", "dict_type", "model_type", "string_type", "bool_type", "bool_parsing"):
            what = {"list_type": "a list", "dict_type": "a mapping", "model_type": "a mapping",
                    "string_type": "a string"}.get(kind, "true or false")
            return where, f"must be {what}, got {_num(value)}"
        if kind in ("too_short", "too_long"):
            return where, f"{e['msg'].replace('List', 'list')}"
        return keyed(where, plain_message(e)) if kind in ("value_error", "assertion_error") else (where, e["msg"])


def keyed(where: list[str], msg: str) -> tuple[list[str], str]:
    """A validator's "E: must be > 0, got -5" moves its key into the path (... .E)."""
    m = _KEYED.match(msg)
    if m:
        key, msg = m.group(1), m.group(2)
        where = [*where, key] if not where or where[-1] != key else where
    return where, msg


def config_errors(exc: ValidationError, data: Any, file: str | None, dialect: Dialect) -> list[ConfigError]:
    """One ConfigError per distinct key path, in input order (union members repeat a problem: the first
    is kept). A ConfigError raised inside a validator (whole-scene checks) keeps its own sub-paths."""
    out: list[ConfigError] = []
    seen: set[str] = set()
    for e in exc.errors(include_url=False):
        original = (e.get("ctx") or {}).get("error")
        where = dialect.location(e, data)
        if isinstance(original, ConfigError):
            for sub in getattr(original, "errors", [original]):
                full = ".".join([*where, sub.where] if sub.where else where) or None
                _add(out, seen, ConfigError(sub.message, where=full, file=file))
            continue
        path, msg = dialect.message(e, where)
        _add(out, seen, ConfigError(msg, where=".".join(path) or None, file=file))
    return out


def as_one(errors: list[ConfigError]) -> ConfigError:
    """The error to raise: the only one, or all of them together (printed one per line)."""
    return errors[0] if len(errors) == 1 else ConfigErrors(errors)


def _add(out: list[ConfigError], seen: set[str], err: ConfigError) -> None:
    key = err.where or ""
    if key in seen:
        return
    seen.add(key)
    out.append(err)
