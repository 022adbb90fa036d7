"""Python access to sweep results (for notebooks and tests).

    from experiments import open_sweep, open_run
    ds = open_sweep("results/stiffness")          # metrics over the sweep axes (dims E, nu, ...)
    run = open_run("results/stiffness", E=1e5)    # one point's run.nc, lazily loaded
    df = list_points("results/stiffness")         # one row per point, with its directory
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from . import points
from .conditions import SELECT_RTOL, is_number, same_value
from .errors import ConfigError
from .storage import RUN_FILE, open_run_file
from .summary import METRICS_NC, dataset, load_meta, table


def open_sweep(sweep_dir: str | os.PathLike):
    """The sweep's metrics as an xarray Dataset with the sweep axes as dimensions (loaded into memory).

    Reads DIR/metrics.nc when it is there, else builds the same Dataset from the point directories."""
    import xarray as xr

    path = Path(sweep_dir) / METRICS_NC
    if path.is_file():
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return ds.load()
    return dataset(sweep_dir)


def list_points(sweep_dir: str | os.PathLike):
    """One row per planned point: aliases, status, wall_time, substeps, metrics, point key and `path`."""
    df = table(sweep_dir)
    df["path"] = [str(points.point_dir(sweep_dir, k)) for k in df["point"]]
    return df


_MISSING = object()  # 'no match' (None is a valid axis value: e.g. fixed_dt null)


def find_point(sweep_dir: str | os.PathLike, rtol: float = SELECT_RTOL, **alias_values: Any) -> dict:
    """The planned point whose alias values match (floats: the nearest value within rtol)."""
    meta = load_meta(sweep_dir)
    aliases = meta["aliases"]
    unknown = [a for a in alias_values if a not in aliases]
    if unknown:
        raise ConfigError(f"unknown alias(es) {unknown}; the sweep's aliases: {', '.join(aliases)}",
                          where=str(sweep_dir))
    cands = meta["points"]
    for a, want in alias_values.items():
        have = sorted({p["values"][a] for p in cands}, key=str)
        if is_number(want) and all(is_number(h) for h in have):
            nearest = min(have, key=lambda h: abs(float(h) - float(want)))
            match = nearest if same_value(nearest, want, rtol) else _MISSING
        else:
            match = next((h for h in have if same_value(h, want, rtol) or str(h) == str(want)), _MISSING)
        if match is _MISSING:
            raise ConfigError(f"no point with {a}={want!r}; available: {', '.join(map(repr, have))}",
                              where=str(sweep_dir))
        cands = [p for p in cands if p["values"][a] == match]
    if len(cands) != 1:
        free = [a for a in aliases if a not in alias_values and len({repr(p["values"][a]) for p in cands}) > 1]
        opts = "; ".join(", ".join(f"{a}={p['values'][a]!r}" for a in free) for p in cands[:10])
        raise ConfigError(f"{len(cands)} points match; also give {', '.join(free)} (e.g. {opts})",
                          where=str(sweep_dir))
    return cands[0]


def open_run(sweep_dir: str | os.PathLike, rtol: float = SELECT_RTOL, **alias_values: Any):
    """The run.nc of the point with these alias values, as a lazily loaded xarray Dataset."""
    p = find_point(sweep_dir, rtol=rtol, **alias_values)
    path = points.point_dir(sweep_dir, p["key"]) / RUN_FILE
    if not path.is_file():
        raise ConfigError(f"point {p['key']} has no {RUN_FILE} yet (status: not run or failed early)",
                          where=str(sweep_dir))
    return open_run_file(path)


__all__ = ["find_point", "list_points", "open_run", "open_sweep"]
