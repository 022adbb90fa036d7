"""Metrics of a body dropped on the floor (study 1: Young's modulus against bounce).

The floor force on an object follows from its centre-of-mass motion alone, since internal forces cancel:
F / M = dv_y/dt + g. Contact is where that force exceeds `threshold` times g; the first such episode is
the first contact. Times are interpolated between frames.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from . import register
from .geometry import object_index, object_particles, snapshot_positions

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def _gravity(run: xr.Dataset) -> float:
    scene = json.loads(run.attrs.get("scene", "{}"))
    g = scene.get("gravity") or [0.0, -9.81]
    return float(np.linalg.norm(g))


def _series(run: xr.Dataset, object: str):
    i = object_index(run, object)
    t = run["time"].values.astype(float)
    y = run["com"].values[:, i, 1].astype(float)
    vy = run["com_velocity"].values[:, i, 1].astype(float)
    return t, y, vy


def _crossing(t, f, k, level):
    """Time between frames k-1 and k where f crosses `level` (linear interpolation)."""
    if k <= 0:
        return float(t[0])
    f0, f1 = f[k - 1], f[k]
    if f1 == f0:
        return float(t[k])
    return float(t[k - 1] + (level - f0) / (f1 - f0) * (t[k] - t[k - 1]))


def first_contact(run: xr.Dataset, object: str = "block", threshold: float = 0.05):
    """(start, end, force/(M g) per frame) of the first floor contact; end is NaN if the body never left."""
    t, _, vy = _series(run, object)
    g = _gravity(run)
    # acceleration at frame midpoints, mapped back to frames (forward difference)
    a = np.diff(vy) / np.diff(t)
    force = np.concatenate([[0.0], (a + g) / g])  # floor force over the weight, at the end of each interval
    on = force > threshold
    if not on.any():
        return np.nan, np.nan, force
    k0 = int(np.argmax(on))
    start = _crossing(t, force, k0, threshold)
    off = np.nonzero(~on[k0:])[0]
    if len(off) == 0:
        return start, np.nan, force
    k1 = k0 + int(off[0])
    return start, _crossing(t, force, k1, threshold), force


@register("contact_start", units="s")
def contact_start(run: xr.Dataset, object: str = "block", threshold: float = 0.05) -> float:
    """Time the floor first pushes on the object (force above `threshold` x its weight), s."""
    return first_contact(run, object, threshold)[0]


@register("contact_duration", units="s")
def contact_duration(run: xr.Dataset, object: str = "block", threshold: float = 0.05) -> float:
    """Length of the first contact, s; if the body never leaves the floor, the time from contact to the end."""
    start, end, _ = first_contact(run, object, threshold)
    if np.isnan(start):
        return np.nan
    if np.isnan(end):
        end = float(run["time"].values[-1])
    return end - start


@register("bounce_height", units="1")
def bounce_height(run: xr.Dataset, object: str = "block", threshold: float = 0.05) -> float:
    """Peak centre-of-mass rise after the first contact over the drop height (about e^2 for a free bounce)."""
    t, y, _ = _series(run, object)
    start, _, _ = first_contact(run, object, threshold)
    if np.isnan(start):
        return np.nan
    y_start = float(np.interp(start, t, y))
    drop = float(y[0] - y_start)
    after = t >= start
    lowest = int(np.argmin(np.where(after, y, np.inf)))
    rise = float(np.max(y[lowest:]) - y_start)
    return max(rise, 0.0) / drop if drop > 0 else np.nan


@register("restitution", units="1")
def restitution(run: xr.Dataset, object: str = "block", threshold: float = 0.05) -> float:
    """Upward centre-of-mass speed after the first contact over the impact speed."""
    t, _, vy = _series(run, object)
    start, _, _ = first_contact(run, object, threshold)
    if np.isnan(start):
        return np.nan
    impact = -float(np.interp(start, t, vy))
    rebound = float(np.max(vy[t >= start]))
    return max(rebound, 0.0) / impact if impact > 0 else np.nan


def _heights(run: xr.Dataset, object: str) -> np.ndarray:
    i = object_index(run, object)
    return (run["bbox_max"].values[:, i, 1] - run["bbox_min"].values[:, i, 1]).astype(float)


@register("max_compression", units="1")
def max_compression(run: xr.Dataset, object: str = "block") -> float:
    """Least height of the object's particle bounding box over its rest height (1 = never compressed)."""
    h = _heights(run, object)
    return float(np.nanmin(h) / h[0])


@register("recovered", units="1")
def recovered(run: xr.Dataset, object: str = "block") -> float:
    """Final height over the rest height: about 1 when the shape came back, small when it stayed flat."""
    h = _heights(run, object)
    return float(h[-1] / h[0])


@register("shape_error", units="1")
def shape_error(run: xr.Dataset, object: str = "block") -> float:
    """RMS distance between the final and initial particle shapes after the best rigid alignment (Kabsch),
    over the object's initial size (max bounding-box edge). 0 = the shape fully recovered."""
    mask = object_particles(run, object)
    x0 = snapshot_positions(run, 0)[mask]
    x1 = snapshot_positions(run, -1)[mask]
    ok = np.isfinite(x0).all(axis=1) & np.isfinite(x1).all(axis=1)
    x0, x1 = x0[ok] - x0[ok].mean(axis=0), x1[ok] - x1[ok].mean(axis=0)
    u, _, vt = np.linalg.svd(x1.T @ x0)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.eye(x0.shape[1])
    fix[-1, -1] = d
    rot = u @ fix @ vt
    rms = float(np.sqrt(np.mean(np.sum((x1 @ rot - x0) ** 2, axis=1))))
    return rms / float(np.ptp(x0, axis=0).max())
