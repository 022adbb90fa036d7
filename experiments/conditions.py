"""Matching a point's axis values: one float comparison for `expect_diverged` conditions, `--only` and
`open_run(dir, E=1e5)`.

    same_value(1e5, "1e5")                        # True: numbers compare with a relative tolerance
    matches(3e5, {"ge": 1e5, "lt": 1e6})          # a condition: lt le gt ge eq ne in, or a list of values
    expected_divergence([{"E": {"ge": 1e7}}], {"E": 2e7})
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .overrides import as_number

RTOL = 1e-9  # expect_diverged conditions: values as written in the config
SELECT_RTOL = 1e-6  # --only and open_run: values as typed by a person


def is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def same_value(a: Any, b: Any, rtol: float = RTOL) -> bool:
    """Equal, numbers within `rtol` of each other (zero only equals zero); YAML number strings ('1e5') are
    numbers, booleans only equal booleans, anything else compares as given."""
    a, b = as_number(a), as_number(b)
    if is_number(a) and is_number(b):
        return math.isclose(float(a), float(b), rel_tol=rtol, abs_tol=0.0)
    return a == b


OPS = {"lt": lambda a, b: a < b, "le": lambda a, b: a <= b, "gt": lambda a, b: a > b, "ge": lambda a, b: a >= b,
       "eq": same_value, "ne": lambda a, b: not same_value(a, b), "in": lambda a, b: any(same_value(a, x) for x in b)}


def matches(value: Any, cond: Any) -> bool:
    """Whether `value` satisfies `cond`: a mapping of operators (all must hold), a list (any value) or a value."""
    if isinstance(cond, Mapping):
        return all(OPS[op](value, arg) for op, arg in cond.items())
    if isinstance(cond, list):
        return any(same_value(value, c) for c in cond)
    return same_value(value, cond)


def expected_divergence(expect: bool | Sequence[Mapping], values: Mapping[str, Any]) -> bool:
    """Whether a point with these alias values is declared as expected to diverge."""
    if isinstance(expect, bool):
        return expect
    return any(all(a in values and matches(values[a], c) for a, c in entry.items()) for entry in expect)


def unknown_operators(cond: Any) -> list[str]:
    """The keys of a condition mapping that are no operator (sorted)."""
    return sorted(set(cond) - set(OPS)) if isinstance(cond, Mapping) else []
