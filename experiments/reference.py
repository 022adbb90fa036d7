"""Regression on stored metrics: compare a sweep's summary with its committed reference table.

A reference is `results/reference/<name>-<profile>.csv` (the summary of that sweep, trimmed to the axis,
status and metric columns). `results/reference/tolerances.yaml` gives, per experiment and metric, the
allowed difference `abs + rel * |reference|` and where that number comes from (the spread measured over
sampling seeds). A point passes when its status matches and every metric is within tolerance (two NaNs
are equal).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from .errors import ConfigError

REFERENCE_DIR = Path(__file__).resolve().parents[1] / "results" / "reference"
TOLERANCE_FILE = "tolerances.yaml"
KEEP = ("status",)
DROP = ("wall_time", "step_time", "substeps", "point", "message", "diverged_time")


@dataclass
class Tolerance:
    abs: float = 0.0
    rel: float = 0.0

    def allows(self, ref: float, new: float) -> bool:
        if math.isnan(ref) and math.isnan(new):
            return True
        if math.isnan(ref) or math.isnan(new):
            return False
        return abs(new - ref) <= self.abs + self.rel * abs(ref)


def reference_name(name: str, profile: str | None) -> str:
    return f"{name}-{profile}" if profile else name


def reference_path(name: str, profile: str | None, root: Path = REFERENCE_DIR) -> Path:
    return root / f"{reference_name(name, profile)}.csv"


def trim(summary: pd.DataFrame, aliases: list[str]) -> pd.DataFrame:
    """The columns a reference keeps: sweep aliases, status, metrics (not timings or hashes)."""
    cols = [c for c in summary.columns if c not in DROP]
    out = summary[cols].copy()
    out["status"] = out["status"].astype(str)
    return out.sort_values(aliases).reset_index(drop=True)


def load_tolerances(name: str, root: Path = REFERENCE_DIR) -> dict[str, Tolerance]:
    path = root / TOLERANCE_FILE
    data = yaml.safe_load(path.read_text()) if path.is_file() else {}
    entries = (data or {}).get(name, {}) or {}
    return {metric: Tolerance(abs=float(t.get("abs", 0.0)), rel=float(t.get("rel", 0.0)))
            for metric, t in entries.get("metrics", {}).items()}


def metric_columns(df: pd.DataFrame, aliases: list[str]) -> list[str]:
    skip = set(aliases) | set(KEEP) | set(DROP) | {"diverged_check"}
    return [c for c in df.columns if c not in skip and pd.api.types.is_numeric_dtype(df[c])]


def _key(row: pd.Series, aliases: list[str]) -> tuple:
    return tuple("nan" if (isinstance(row[a], float) and math.isnan(row[a])) else str(row[a]) for a in aliases)


def compare(new: pd.DataFrame, ref: pd.DataFrame, aliases: list[str],
            tolerances: dict[str, Tolerance], per_point: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (point, metric) that differs or is out of tolerance: point, metric, reference, new,
    allowed, ok. Points present in one table only are reported with metric '<point>'.

    `per_point` (aliases + one column per metric) gives each point its own absolute tolerance, measured at
    that point; the experiment-wide one of `tolerances` then only sets a floor of PER_POINT_FLOOR of it."""
    rows: list[dict[str, Any]] = []
    local = {_key(r, aliases): r for _, r in per_point.iterrows()} if per_point is not None else {}
    ref_by = {_key(r, aliases): r for _, r in ref.iterrows()}
    new_by = {_key(r, aliases): r for _, r in new.iterrows()}
    for key in sorted(set(ref_by) | set(new_by)):
        label = ", ".join(f"{a}={v}" for a, v in zip(aliases, key, strict=True))
        if key not in ref_by or key not in new_by:
            rows.append({"point": label, "metric": "<point>", "reference": key in ref_by, "new": key in new_by,
                         "allowed": "", "ok": False})
            continue
        r, n = ref_by[key], new_by[key]
        if str(r["status"]) != str(n["status"]):
            rows.append({"point": label, "metric": "status", "reference": r["status"], "new": n["status"],
                         "allowed": "same", "ok": False})
        for m in metric_columns(ref, aliases):
            rv = float(r[m]) if m in r and pd.notna(r[m]) else math.nan
            nv = float(n[m]) if m in n and pd.notna(n[m]) else math.nan
            tol = tolerances.get(m, Tolerance())
            if key in local and m in local[key] and pd.notna(local[key][m]):
                tol = Tolerance(abs=max(float(local[key][m]), PER_POINT_FLOOR * tol.abs), rel=tol.rel)
            ok = tol.allows(rv, nv)
            if not ok or rv != nv and not (math.isnan(rv) and math.isnan(nv)):
                rows.append({"point": label, "metric": m, "reference": rv, "new": nv,
                             "allowed": tol.abs + tol.rel * (abs(rv) if not math.isnan(rv) else 0.0), "ok": ok})
    return pd.DataFrame(rows, columns=["point", "metric", "reference", "new", "allowed", "ok"])


PER_POINT_FLOOR = 0.01


def spread_tolerances(runs: pd.DataFrame, aliases: list[str], k: float = 4.0,
                      floor_rel: float = 1e-6) -> tuple[dict[str, dict[str, float]], pd.DataFrame]:
    """Tolerances from repeated runs over sampling seeds: per point, k times the seed-to-seed standard
    deviation of each metric (a DataFrame: aliases without seed + metric columns); experiment-wide, k times
    the largest of those (absolute), with a tiny relative floor for float round-off."""
    group = [a for a in aliases if a != "seed"]
    metrics = metric_columns(runs, aliases)
    std = runs.groupby(group, dropna=False)[metrics].std(ddof=1)
    per_point = (k * std).reset_index()
    out: dict[str, dict[str, float]] = {}
    for m in metrics:
        s = float(np.nanmax(std[m].values)) if np.isfinite(std[m].values).any() else 0.0
        out[m] = {"abs": float(f"{k * s:.3g}"), "rel": floor_rel}
    return out, per_point


def per_point_path(name: str, profile: str | None, root: Path = REFERENCE_DIR) -> Path:
    return root / f"{reference_name(name, profile)}-tolerance.csv"


def read_per_point(name: str, profile: str | None, root: Path = REFERENCE_DIR) -> pd.DataFrame | None:
    path = per_point_path(name, profile, root)
    return pd.read_csv(path) if path.is_file() else None


def write_tolerances(name: str, metrics: dict[str, dict[str, float]], source: str,
                     root: Path = REFERENCE_DIR) -> Path:
    path = root / TOLERANCE_FILE
    data = (yaml.safe_load(path.read_text()) if path.is_file() else None) or {}
    data[name] = {"source": source, "metrics": metrics}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=True))
    os.replace(tmp, path)
    return path


def read_reference(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise ConfigError(f"no reference table {path}; create it with `sweep reference CONFIG --update`")
    return pd.read_csv(path)
