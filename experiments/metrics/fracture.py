"""Metrics of fragmentation, bouncing and explosion (study 1b: snow drop)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import register
from .bounce import bounce_height
from .geometry import fragments as find_fragments
from .geometry import initial_spacing, object_index, object_particles, snapshot_positions

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


@register("fragments", units={"count": "1", "spread": "1", "largest": "1"})
def fragments(run: xr.Dataset, object: str = "block", link: float = 1.5, min_size: int = 5) -> dict[str, float]:
    """Pieces at the last snapshot, connected at `link` x the initial particle spacing (pieces of at least
    `min_size` particles): `count`; `spread`, the final horizontal extent of the object's particles over its
    initial width; `largest`, the fraction of particles in the largest piece."""
    mask = object_particles(run, object)
    h = link * initial_spacing(run, mask)
    x0, x1 = snapshot_positions(run, 0)[mask], snapshot_positions(run, -1)[mask]
    pieces = find_fragments(x1, h, min_size)
    n = int(np.isfinite(x1).all(axis=1).sum())
    return {"count": float(len(pieces)),
            "spread": float(np.nanmax(x1[:, 0]) - np.nanmin(x1[:, 0])) / float(np.ptp(x0[:, 0])),
            "largest": float(len(pieces[0]) / n) if pieces else 0.0}


@register("bounced", units="1")
def bounced(run: xr.Dataset, object: str = "block", min_rise: float = 0.05) -> float:
    """1 if the centre of mass rose after the first contact by more than `min_rise` of the drop height."""
    b = bounce_height(run, object)
    return float(b > min_rise) if np.isfinite(b) else 0.0


@register("exploded", units="1")
def exploded(run: xr.Dataset, object: str = "block", factor: float = 3.0) -> float:
    """1 if any particle of the run became faster than `factor` x the fastest centre-of-mass speed of the
    object (a dropped body's particles never outrun its fall by that much), or if the run did not finish."""
    i = object_index(run, object)
    com_speed = np.linalg.norm(run["com_velocity"].values[:, i, :].astype(float), axis=1)
    if int(run.attrs.get("complete", 1)) == 0 or str(run.attrs.get("status", "ok")) == "diverged":
        return 1.0
    return float(np.nanmax(run["max_speed"].values) > factor * max(np.nanmax(com_speed), 1e-12))
