"""Plotting helpers shared by the study notebooks (matplotlib only; they read what `sweep run` stored)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def results_dir(env: str, default: str) -> Path:
    """The results directory a notebook reads: $env if set, else the directory `sweep run` writes by default."""
    value = os.environ.get(env)
    path = Path(value) if value else ROOT / default
    return path if path.is_absolute() else ROOT / path


def sweep_ready(path: Path, config: str) -> bool:
    """True when `path` holds a sweep; otherwise print the command that makes it (the notebook then skips the
    cells that need it instead of stopping with a traceback)."""
    if (Path(path) / "sweep.json").is_file():
        return True
    out = Path(path)
    rel = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out
    default = Path("results") / Path(config).stem
    where = "" if rel == default else f" --out {rel}"
    print(f"{rel}: no sweep here yet, so the cells that need it are skipped. Make it (from {ROOT}) with\n"
          f"    sweep run {config}{where}\n"
          f"(add --profile quick for the quick version), then run this notebook again.")
    return False


def export(fig, name: str) -> None:
    """Save `fig` as docs/figures/<name>.png when MPM_EXPORT_FIGURES is set (for the README)."""
    if os.environ.get("MPM_EXPORT_FIGURES"):
        out = ROOT / "docs" / "figures"
        out.mkdir(parents=True, exist_ok=True)
        fig.savefig(out / f"{name}.png", dpi=110, bbox_inches="tight")


def nearest_snapshot(run, t: float) -> int:
    return int(np.argmin(np.abs(run["snapshot_time"].values - t)))


def object_ids(run) -> np.ndarray:
    name = "object_id" if "object_id" in run.variables else "object"
    return run[name].values


def draw_particles(ax, run, snapshot: int, title: str | None = None, size: float = 1.0) -> None:
    """Scatter one stored snapshot, coloured by object colour, inside the domain box."""
    x = run["position"].isel(snapshot=snapshot).values
    colors = [str(c) for c in run["object_color"].values]
    ids = object_ids(run)
    ok = np.isfinite(x).all(axis=1)
    cols = np.array([colors[i] if 0 <= i < len(colors) else "#ffffff" for i in ids])
    ax.set_facecolor("#112f41")
    ax.scatter(x[ok, 0], x[ok, 1], s=size, c=cols[ok], linewidths=0)
    size_m = np.asarray(run.attrs["domain_size"], dtype=float)
    ax.plot([0, size_m[0], size_m[0], 0, 0], [0, 0, size_m[1], size_m[1], 0], color="#888888", lw=0.8)
    ax.set_xlim(-0.02 * size_m[0], 1.02 * size_m[0])
    ax.set_ylim(-0.02 * size_m[1], 1.02 * size_m[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    t = float(run["snapshot_time"].values[snapshot])
    ax.set_title(f"{title + ', ' if title else ''}t = {t:.3f} s", fontsize=9)


def scene_value(run, *path):
    node = json.loads(run.attrs["scene"])
    for p in path:
        node = node[p]
    return node


def loglog_slope(x, y) -> tuple[float, float]:
    """Least-squares slope and intercept of log10 y against log10 x (finite points only)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    slope, icpt = np.polyfit(np.log10(x[ok]), np.log10(y[ok]), 1)
    return float(slope), float(icpt)


def figure(nrows=1, ncols=1, **kw):
    kw.setdefault("figsize", (4.2 * ncols, 3.4 * nrows))
    return plt.subplots(nrows, ncols, squeeze=False, constrained_layout=True, **kw)
