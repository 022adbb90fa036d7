"""Metric registry: functions of a finished run that give one number (or a few named numbers).

    from experiments.metrics import register

    @register("peak_height", units="m")
    def peak_height(run: xr.Dataset, object: str = "block") -> float:
        i = list(run.object_name.values).index(object)
        return float(run.com.isel(object=i, axis=1).max())

A metric is `f(run: xarray.Dataset, **params) -> float | dict[str, float]`. `run` is the point's `run.nc`
(lazily loaded). A float becomes one column named after the metric spec's `as` (default: the metric
name); a dict gives one column per key, named `<column>.<key>`. `units` (a string, or a dict per key for
dict metrics) goes into `metrics.nc`.

Every module in this package is imported when the registry is first used, so a study adds its metrics
by dropping `experiments/metrics/<study>.py` with `@register(...)` functions in it.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError


@dataclass(frozen=True)
class Metric:
    name: str
    func: Callable[..., Any]
    units: str | Mapping[str, str] = "1"
    doc: str = ""
    params: tuple[str, ...] = field(default_factory=tuple)  # accepted keyword parameters
    any_params: bool = False  # accepts **kwargs

    def units_for(self, key: str | None) -> str:
        if isinstance(self.units, Mapping):
            return str(self.units.get(key, "1")) if key is not None else "1"
        return str(self.units)


REGISTRY: dict[str, Metric] = {}
_LOADED = False


def register(name: str, *, units: str | Mapping[str, str] = "1") -> Callable:
    """Decorator: register `f(run, **params)` under `name` with its `units`."""

    def deco(func: Callable) -> Callable:
        if name in REGISTRY and REGISTRY[name].func is not func:
            raise ValueError(f"metric {name!r} registered twice ({REGISTRY[name].func.__module__} "
                             f"and {func.__module__})")
        sig = inspect.signature(func)
        ps = list(sig.parameters.values())[1:]
        REGISTRY[name] = Metric(
            name=name, func=func, units=units, doc=inspect.getdoc(func) or "",
            params=tuple(p.name for p in ps if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)),
            any_params=any(p.kind is p.VAR_KEYWORD for p in ps))
        return func

    return deco


def load_all() -> dict[str, Metric]:
    """Import every module of this package (once) so that their metrics are registered."""
    global _LOADED
    if not _LOADED:  # (flagged once all are in: a second thread meanwhile imports them too, under the import
        for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):  # lock, not a part)
            importlib.import_module(f"{__name__}.{info.name}")
        _LOADED = True
    return REGISTRY


def get(name: str, where: str | None = None) -> Metric:
    load_all()
    if name not in REGISTRY:
        raise ConfigError(f"unknown metric {name!r}; registered: {', '.join(sorted(REGISTRY))}", where=where)
    return REGISTRY[name]


def spec_parts(spec: Any) -> tuple[str, dict, str]:
    """(name, params, column) of a metric spec given as a mapping or an object with those attributes."""
    if isinstance(spec, Mapping):
        name, params, col = spec["name"], dict(spec.get("params") or {}), spec.get("as")
    else:
        name, params, col = spec.name, dict(spec.params or {}), getattr(spec, "as_", None)
    return name, params, col or name


def check_spec(spec: Any, where: str | None = None) -> None:
    """ConfigError for an unknown metric or a parameter its function does not take."""
    name, params, _ = spec_parts(spec)
    m = get(name, where=f"{where}.name" if where else None)
    if not m.any_params:
        bad = sorted(set(params) - set(m.params))
        if bad:
            raise ConfigError(f"metric {name!r} takes no parameter(s) {bad}; it takes {list(m.params)}",
                              where=f"{where}.params" if where else None)


def columns(specs: Iterable[Any]) -> list[str]:
    return [spec_parts(s)[2] for s in specs]


def units_of(specs: Iterable[Any], column: str) -> str:
    """Units of a result column (`col` or `col.key`)."""
    for s in specs:
        name, _, col = spec_parts(s)
        if column == col:
            return get(name).units_for(None)
        if column.startswith(col + "."):
            return get(name).units_for(column[len(col) + 1:])
    return "1"


def compute(run: Any, specs: Iterable[Any]) -> dict[str, float]:
    """Evaluate metric specs on a run Dataset: {column: value} (dict metrics give `column.key`)."""
    out: dict[str, float] = {}
    for spec in specs:
        name, params, col = spec_parts(spec)
        value = get(name).func(run, **params)
        if isinstance(value, Mapping):
            for k, v in value.items():
                out[f"{col}.{k}"] = _num(v)
        else:
            out[col] = _num(value)
    return out


def _num(v: Any) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise TypeError(f"a metric must return a number or a dict of numbers, got {type(v).__name__}") from None
    return x


__all__ = ["REGISTRY", "Metric", "check_spec", "columns", "compute", "get", "load_all", "register", "units_of"]
