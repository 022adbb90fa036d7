"""Metrics of a ball shot into a target (study 2: particle count against penetration)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from . import register
from .geometry import fragments, initial_spacing, object_index, object_particles, snapshot_positions

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def _ball_series(run: xr.Dataset, ball: str):
    i = object_index(run, ball)
    return (run["time"].values.astype(float), run["bbox_min"].values[:, i, 1].astype(float),
            run["com_velocity"].values[:, i, 1].astype(float))


def _depth_series(run: xr.Dataset, ball: str, target: str) -> tuple[np.ndarray, np.ndarray]:
    """Depth of the ball's lowest particle under the target's initial top particle layer, m, per frame."""
    t, bottom, _ = _ball_series(run, ball)
    top0 = float(run["bbox_max"].values[0, object_index(run, target), 1])
    return t, top0 - bottom


@register("penetration_depth", units="m")
def penetration_depth(run: xr.Dataset, ball: str = "ball", target: str = "target") -> float:
    """Deepest reach of the ball below the target's initial surface (0 if it never got in), m."""
    _, depth = _depth_series(run, ball, target)
    return max(float(np.nanmax(depth)), 0.0)


@register("penetration_time", units="s")
def penetration_time(run: xr.Dataset, ball: str = "ball", target: str = "target") -> float:
    """Time from the ball reaching the target's surface to its deepest point, s."""
    t, depth = _depth_series(run, ball, target)
    k = int(np.nanargmax(depth))
    if depth[k] <= 0:
        return np.nan
    k0 = int(np.argmax(depth > 0))
    return float(t[k] - t[k0])


def _impact_and_rebound(run: xr.Dataset, ball: str, target: str = "target") -> tuple[float, float]:
    """Fastest downward centre-of-mass speed of the ball up to its deepest point (on a coarse grid the
    target's grid support reaches the ball before its particles touch, so the speed at first particle
    contact would already be braked), and the fastest upward speed after it."""
    _, depth = _depth_series(run, ball, target)
    _, _, vy = _ball_series(run, ball)
    k = int(np.nanargmax(depth))
    impact = float(np.max(-vy[: k + 1]))
    rebound = float(np.max(vy[k:]))
    return impact, max(rebound, 0.0)


@register("ball_rebound_speed", units="m/s")
def ball_rebound_speed(run: xr.Dataset, ball: str = "ball", target: str = "target") -> float:
    """Largest upward speed of the ball's centre of mass after its deepest point, m/s (0 if it stays in)."""
    return _impact_and_rebound(run, ball, target)[1]


@register("ball_energy_absorbed", units="1")
def ball_energy_absorbed(run: xr.Dataset, ball: str = "ball", target: str = "target") -> float:
    """Fraction of the ball's centre-of-mass kinetic energy at impact not given back: 1 - (v_out / v_in)^2."""
    impact, rebound = _impact_and_rebound(run, ball, target)
    return 1.0 - (rebound / impact) ** 2 if impact > 0 else np.nan


@register("target_intact", units="1")
def target_intact(run: xr.Dataset, target: str = "target", link: float = 1.5, fraction: float = 0.95) -> float:
    """1 if at the end at least `fraction` of the target's particles form one piece connected at `link` x
    their initial spacing, else 0 (numerical fracture far below one particle per cell breaks it up)."""
    mask = object_particles(run, target)
    h = link * initial_spacing(run, mask)
    x1 = snapshot_positions(run, -1)[mask]
    pieces = fragments(x1, h)
    n = int(np.isfinite(x1).all(axis=1).sum())
    return float(bool(pieces) and len(pieces[0]) >= fraction * n)


@register("mass_factor", units="1")
def mass_factor(run: xr.Dataset, target: str = "target") -> float:
    """k = simulated target mass over rho V: 1 for consistent mass, N p_vol / V for the legacy model."""
    scene = json.loads(run.attrs.get("scene", "{}"))
    obj = scene["objects"][target]
    size = obj["shape"].get("size")
    if size is None:
        raise ValueError("mass_factor: the target must be a box (shape.size)")
    volume = float(np.prod(size))
    rho = float(obj["material"]["density"])
    mass = float(np.nansum(run["mass"].values[object_particles(run, target)]))
    return mass / (rho * volume)
