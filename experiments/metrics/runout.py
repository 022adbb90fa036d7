"""Granular column collapse: the runout of the deposit measured by its thickness (issue 12 item 6).

The 0.995 quantile of the particles' x (metric `granular_runout`) follows the thinnest sheet at the tip;
`deposit_runout` measures where the deposit stops being at least `threshold` H0 thick, the thickness of
each x bin being the particles' volume in it over the bin width (so it does not depend on how the sheet
is sampled), the way a deposit's edge is read off a photograph or a profile gauge.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import register
from .pool import scene_object

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def thickness_profile(x: np.ndarray, volume: float, bin_width: float, x_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(bin centres, thickness): the particles' `volume` (m^2 each in 2D) per unit width in bins of
    `bin_width` m from the wall x = 0 to `x_max` m."""
    edges = np.arange(0.0, x_max + bin_width, bin_width)
    counts, _ = np.histogram(x, edges)
    return 0.5 * (edges[1:] + edges[:-1]), counts * volume / bin_width


def edge_of(centres: np.ndarray, h: np.ndarray, level: float) -> float:
    """x where the thickness first falls below `level` going out from the wall (linear between bins)."""
    below = np.flatnonzero(h < level)
    if len(below) == 0:
        return float(centres[-1])
    k = int(below[0])
    if k == 0:
        return float(centres[0])
    f = (h[k - 1] - level) / (h[k - 1] - h[k])
    return float(centres[k - 1] + f * (centres[k] - centres[k - 1]))


@register("deposit_runout", units={"runout": "1", "edge": "m", "bin": "m"})
def deposit_runout(run: xr.Dataset, object: str | None = None, threshold: float = 0.05,
                   bin: float = 0.02) -> dict[str, float]:
    """Runout (L - L0) / L0 of a 2D column L0 wide and H0 tall against the wall x = 0, L the deposit's edge
    in the last frame: where its thickness first falls below `threshold` H0 (bins of `bin` m)."""
    scene, i, o = scene_object(run, object)
    if int(scene["domain"]["dim"]) != 2:
        raise ValueError("deposit_runout: 2D runs only")
    L0, H0 = (float(s) for s in o["shape"]["size"][:2])
    sel = run["object"].values == i
    x = run["position"].isel(snapshot=-1, axis=0).values[sel].astype(float)
    centres, h = thickness_profile(x, L0 * H0 / int(sel.sum()), bin, float(scene["domain"]["size"][0]))
    edge = edge_of(centres, h, threshold * H0)
    return {"runout": (edge - L0) / L0, "edge": edge, "bin": bin}
