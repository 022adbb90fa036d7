"""The sweep's table of points: statuses, wall times and metrics, as `summary.csv` (one row per point) and
`metrics.nc` (an xarray Dataset with the sweep axes as dimensions).

A sweep directory holds `sweep.json` (the expanded plan, written by `sweep run`) and `points/<key>/`.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from . import points
from .errors import ConfigError
from .status import BAD, DAMAGED, DIVERGED, EXPECTED, FAILED, OK, PENDING, RUNNING, STALE  # noqa: F401 - re-exported
from .storage import read_json, write_text_atomic

SWEEP_FILE = "sweep.json"
SUMMARY_CSV = "summary.csv"
METRICS_NC = "metrics.nc"
FIXED = ("status", "wall_time", "step_time", "substeps")
TRAILING = ("diverged_check", "diverged_time", "point", "message")


def load_meta(sweep_dir: str | os.PathLike) -> dict:
    path = Path(sweep_dir) / SWEEP_FILE
    if not path.is_file():
        raise ConfigError(f"not a sweep directory (no {SWEEP_FILE}); run `sweep run` first", where=str(sweep_dir))
    try:
        meta = read_json(path)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"unreadable {SWEEP_FILE}: {e}", where=str(sweep_dir)) from None
    problem = _meta_problem(meta)
    if problem:
        raise ConfigError(f"malformed {SWEEP_FILE}: {problem}; rerun `sweep run` on the experiment", where=str(path))
    return meta


def _meta_problem(meta: Any) -> str | None:
    """What is wrong with the shape of a sweep.json (written by `sweep run`), or None."""
    if not isinstance(meta, dict):
        return f"a mapping expected, got {type(meta).__name__}"
    for key, kind in (("name", str), ("aliases", list), ("points", list)):
        if not isinstance(meta.get(key), kind):
            return f"key {key!r} missing or not a {kind.__name__}"
    for i, p in enumerate(meta["points"]):
        if not isinstance(p, dict) or not isinstance(p.get("key"), str) or not isinstance(p.get("values"), dict):
            return f"points[{i}] needs a key and values"
    return None


def final_status(done: dict | None, expected: bool, pdir: Path | None = None) -> str:
    if done is None:
        if pdir is not None and points.damage(pdir) is not None:
            return DAMAGED
        return RUNNING if pdir is not None and _locked(pdir) else PENDING
    s = done.get("status", FAILED)
    if s == DIVERGED and expected:
        return EXPECTED
    return s


def _locked(pdir: Path) -> bool:
    lock = pdir / points.LOCK
    if not lock.exists():
        return False
    try:
        with open(lock, "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    return False


def _scalar(v: Any) -> Any:
    """Axis values for tables: lists and mappings as compact JSON."""
    return json.dumps(v, separators=(",", ":")) if isinstance(v, list | dict) else v


def point_rows(sweep_dir: str | os.PathLike, meta: dict | None = None) -> list[dict]:
    """One dict per planned point: aliases, status, wall_time (s), step_time (s), substeps, metrics, divergence,
    key, message."""
    sweep_dir = Path(sweep_dir)
    meta = meta or load_meta(sweep_dir)
    rows = []
    for p in meta["points"]:
        pdir = points.point_dir(sweep_dir, p["key"])
        done = points.read_done(pdir)
        row: dict[str, Any] = {a: _scalar(p["values"].get(a)) for a in meta["aliases"]}
        row["status"] = final_status(done, p.get("expected_divergence", False), pdir)
        row["wall_time"] = float(done["wall_time"]) if done and done.get("wall_time") is not None else math.nan
        row["step_time"] = float(done["step_time"]) if done and done.get("step_time") is not None else math.nan
        row["substeps"] = int(done["substeps"]) if done and done.get("substeps") is not None else None
        mvals: dict[str, float] = {}
        if done is not None:
            try:
                mvals = read_json(pdir / points.METRICS).get("metrics") or {}
            except (OSError, json.JSONDecodeError):
                mvals = {}
        row["_metrics"] = mvals
        div = (done or {}).get("divergence") or {}
        row["diverged_check"] = div.get("check")
        row["diverged_time"] = div.get("time", math.nan) if div else math.nan
        row["point"] = p["key"]
        row["message"] = (done or {}).get("message") or ""
        rows.append(row)
    cols = metric_columns(meta, rows)
    for row in rows:
        m = row.pop("_metrics")
        for c in cols:
            row[c] = _float(m.get(c))
    return rows


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def metric_columns(meta: dict, rows: list[dict]) -> list[str]:
    """Metric columns in the order of the experiment's metrics (a dict metric's keys sorted after it)."""
    seen = set()
    for r in rows:
        seen.update(r.get("_metrics", {}))
    out: list[str] = []
    for col in meta.get("metric_columns", []):
        if col in seen or not any(s.startswith(col + ".") for s in seen):
            out.append(col)
        out.extend(sorted(s for s in seen if s.startswith(col + ".")))
    out.extend(sorted(seen - set(out)))
    return out


def table(sweep_dir: str | os.PathLike, meta: dict | None = None):
    """The summary as a pandas DataFrame: aliases, status, wall_time, substeps, metrics, diverged_*, point."""
    import pandas as pd

    meta = meta or load_meta(sweep_dir)
    rows = point_rows(sweep_dir, meta)
    metric_cols = [c for c in (rows[0] if rows else {}) if c not in (*meta["aliases"], *FIXED, *TRAILING)]
    order = [*meta["aliases"], *FIXED, *metric_cols, *TRAILING]
    df = pd.DataFrame(rows, columns=order)
    df["substeps"] = df["substeps"].astype("Int64")
    return df


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.number) and not isinstance(v, bool | np.bool_)


def coord_values(values: list) -> np.ndarray:
    """Axis values as a netCDF-storable array: numbers (None -> NaN), flags as uint8 (h5netcdf rejects
    bool), anything else as strings (lists and mappings as JSON)."""
    vals = [_scalar(v) for v in values]
    if all(v is None or _is_number(v) for v in vals):
        if any(v is None for v in vals):
            return np.array([np.nan if v is None else float(v) for v in vals])
        return np.asarray(vals)
    if all(isinstance(v, bool | np.bool_) for v in vals):
        return np.asarray(vals, dtype=np.uint8)
    return np.array([v if isinstance(v, str) else json.dumps(v) for v in vals], dtype=object)


def dataset(sweep_dir: str | os.PathLike, meta: dict | None = None, df=None):
    """Metrics as an xarray Dataset over the sweep dimensions (zip groups: the first alias is the dimension,
    the others coordinates along it); NaN where a point has no value."""
    import pandas as pd
    import xarray as xr

    from . import metrics as registry

    sweep_dir = Path(sweep_dir)
    meta = meta or load_meta(sweep_dir)
    df = table(sweep_dir, meta) if df is None else df
    dims = meta["dims"]
    shape = tuple(len(d["values"][d["aliases"][0]]) for d in dims)
    dim_names = tuple(d["name"] for d in dims)
    coords: dict[str, Any] = {}
    for d in dims:
        for a in d["aliases"]:
            coords[a] = xr.Variable((d["name"],), coord_values(d["values"][a]),
                                    attrs={"units": d["units"].get(a, "unknown"), "long_name": f"sweep axis {a}"})
    specs = meta.get("metrics", [])
    metric_cols = [c for c in df.columns if c not in (*meta["aliases"], *FIXED, *TRAILING)]
    data = {c: np.full(shape, np.nan) for c in [*metric_cols, "wall_time", "step_time", "substeps", "diverged_time"]}
    status = np.full(shape, PENDING, dtype=object)
    key = np.full(shape, "", dtype=object)
    for p, (_, row) in zip(meta["points"], df.iterrows(), strict=True):
        idx = tuple(p["index"][n] for n in dim_names)
        for c in data:
            v = row[c]
            data[c][idx] = np.nan if pd.isna(v) else float(v)
        status[idx] = row["status"]
        key[idx] = row["point"]
    variables: dict[str, Any] = {}
    for c in metric_cols:
        variables[c] = xr.Variable(dim_names, data[c], attrs={"units": registry.units_of(specs, c),
                                                              "long_name": f"metric {c}"})
    variables["wall_time"] = xr.Variable(dim_names, data["wall_time"],
                                         attrs={"units": "s", "long_name": "wall time of the point's run"})
    variables["step_time"] = xr.Variable(dim_names, data["step_time"],
                                         attrs={"units": "s", "long_name": "wall time spent stepping (substeps)"})
    variables["substeps"] = xr.Variable(dim_names, data["substeps"],
                                        attrs={"units": "1", "long_name": "substeps taken"})
    variables["diverged_time"] = xr.Variable(dim_names, data["diverged_time"],
                                             attrs={"units": "s", "long_name": "simulation time of divergence"})
    variables["status"] = xr.Variable(dim_names, status, attrs={"units": "-", "long_name": "point status"})
    variables["point"] = xr.Variable(dim_names, key, attrs={"units": "-", "long_name": "point directory key"})
    ds = xr.Dataset(variables, coords=coords)
    ds.attrs.update({"name": meta.get("name", ""), "profile": meta.get("profile") or "",
                     "aliases": json.dumps(meta["aliases"]), "dims": json.dumps([d["name"] for d in dims])})
    return ds


def write_summary(sweep_dir: str | os.PathLike, meta: dict | None = None) -> tuple[Path, Path]:
    """Write DIR/summary.csv and DIR/metrics.nc (each to a temporary name, then moved into place)."""
    sweep_dir = Path(sweep_dir)
    meta = meta or load_meta(sweep_dir)
    df = table(sweep_dir, meta)
    csv = sweep_dir / SUMMARY_CSV
    write_text_atomic(csv, df.to_csv(index=False))
    nc = sweep_dir / METRICS_NC
    write_dataset(dataset(sweep_dir, meta, df), nc)
    return csv, nc


def write_dataset(ds, path: str | os.PathLike) -> None:
    """`ds` as netCDF-4 (h5netcdf) at `path`, written under a temporary name and moved into place. Through
    xarray's store with HDF5's lock given: `to_netcdf` asks dask for its scheduler to pick a lock, which
    imports dask.distributed (0.2 s and 200 modules, in a sweep that uses no dask); the file is the same."""
    from xarray.backends import H5NetCDFStore
    from xarray.backends.locks import HDF5_LOCK

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    store = H5NetCDFStore.open(tmp, mode="w", lock=HDF5_LOCK)
    try:
        ds.dump_to_store(store)
    finally:
        store.close()
    os.replace(tmp, path)
