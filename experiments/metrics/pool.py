"""A pool at rest: how far a still body of water stays from rest (issue 12 item 3, docs/verification.md).

A box of water resting on the floor y = 0 (2D, or z = 0 in 3D) should not move: every particle speed is
scaled by the pool's shallow-water wave speed sqrt(g H), H the box's depth (its top above the floor).
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

import numpy as np

from . import register

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def scene_object(run: xr.Dataset, object: str | None = None) -> tuple[dict, int, dict]:
    """(scene, index, object spec) of object `object` (default the first) in the run's resolved scene."""
    scene = run.attrs["scene"]
    scene = json.loads(scene) if isinstance(scene, str | bytes) else dict(scene)
    names = [str(n) for n in run["object_name"].values]
    i = names.index(object) if object is not None else 0
    return scene, i, scene["objects"][names[i]]


def pool_depth(run: xr.Dataset, object: str | None = None) -> tuple[float, float]:
    """(H, g): the depth (m) of box `object` (default the first) and the gravity magnitude (m/s^2)."""
    scene, _, o = scene_object(run, object)
    if o["shape"]["type"] != "box":
        raise ValueError(f"pool_rest: the pool must be a box, got shape {o['shape']['type']!r}")
    up = len(o["position"]) - 1
    return float(o["position"][up]) + 0.5 * float(o["shape"]["size"][up]), float(np.linalg.norm(scene["gravity"]))


@register("pool_rest", units={"max_speed": "1", "final_speed": "1", "wave_speed": "m/s"})
def pool_rest(run: xr.Dataset, object: str | None = None, after: float = 0.0) -> dict[str, float]:
    """Largest particle speed over the frames at t > `after` s (`max_speed`) and in the last frame
    (`final_speed`), both over sqrt(g H) (`wave_speed`, m/s); target below 1e-3 (issue 12 item 3)."""
    H, g = pool_depth(run, object)
    c = math.sqrt(g * H)
    t, speed = run["time"].values, run["max_speed"].values
    late = speed[t > after]
    if len(late) == 0:
        raise ValueError(f"pool_rest: no frame after {after} s (the run ends at {t[-1]:.3g} s)")
    return {"max_speed": float(np.max(late)) / c, "final_speed": float(speed[-1]) / c, "wave_speed": c}
