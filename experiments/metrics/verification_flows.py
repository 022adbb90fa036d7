"""Verification metrics of flows against experiments: the dam break (Martin & Moyce 1952) and the granular
column collapse (Lube 2005, Lajeunesse 2005) (docs/verification.md, references.md s. 6)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import register
from .verification_common import object_of, scene_of

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr

# Martin & Moyce 1952, Phil. Trans. R. Soc. A 244:312, Fig. 3 (n^2 = 2: column 2a tall and a wide),
# T = t sqrt(2 g / a) against Z = z / a, as digitised in the public pysph project
# (pypr/pysph, pysph/examples/db_exp_data.py, mm_data_1: a = 1.125 in, mm_data_2: a = 2.25 in).
MARTIN_MOYCE = {
    "mm1": np.array([
        [0.849, 1.245], [1.212, 1.443], [1.602, 1.884], [2.283, 2.689], [2.950, 3.728],
        [3.598, 4.528], [3.905, 4.999], [4.592, 5.841], [4.961, 6.271], [5.316, 6.717]]),
    "mm2": np.array([
        [0.832, 1.217], [1.219, 1.474], [1.997, 2.292], [2.547, 2.995], [3.345, 4.134],
        [4.034, 4.944], [4.418, 5.881], [5.091, 6.980], [5.685, 7.945], [6.306, 8.966],
        [6.822, 9.986], [7.439, 10.963], [8.031, 11.977], [8.633, 13.005], [9.237, 13.970]]),
}

# Granular collapse runout (L_inf - L0) / L0 = l1 a for a < a0 (references.md s. 6).

LUBE_L1 = 1.2  # Lube et al. 2005
LAJEUNESSE_L1 = 1.8  # Lajeunesse et al. 2005


# ---------------------------------------------------------------------- dam break
@register("dam_break", units={"rms": "1", "max": "1", "rms_mm1": "1", "ritter_margin": "1"})
def dam_break(run: xr.Dataset, object: str | None = None, data: str = "mm2", z_max: float | None = None,
              surge: bool = True) -> dict[str, float]:
    """Water column a wide (shape size[0], against the wall x = 0) and 2a tall collapsing on the floor.

    Front Z = x_front / a against Martin & Moyce's T = t sqrt(2 g / a) data (`data` mm1 or mm2) for points
    with Z <= z_max (default: 0.5 a short of the far wall). x_front is the furthest particle (bbox max) plus
    half a particle spacing. `rms`, `max`: RMS and max |Z_sim - Z_exp|; `rms_mm1` against the other series;
    `ritter_margin`: min over the data's time range of (1 + 2 T - Z_sim) (>= 0: slower than the frictionless bound)."""
    scene = scene_of(run)
    i, _, o = object_of(run, scene, object)
    a = float(o["shape"]["size"][0])
    g = abs(float(scene["gravity"][1]))
    width = float(scene["domain"]["size"][0])
    zmax = z_max if z_max is not None else (width - 0.5 * a) / a
    t = run["time"].values.astype(float)
    dim = int(run.attrs["dim"])
    n = int(np.sum(run["object"].values == i))
    half = 0.5 * (a * 2 * a / n) ** (1.0 / dim)
    x = run["bbox_max"].isel(object=i, axis=0).values.astype(float) + half
    T, Z = t * math.sqrt(2 * g / a), x / a

    def err(key: str) -> np.ndarray:
        d = MARTIN_MOYCE[key]
        d = d[(d[:, 1] <= zmax) & (d[:, 0] <= T[-1])]
        return np.interp(d[:, 0], T, Z) - d[:, 1]

    e, e1 = err(data), err("mm1" if data == "mm2" else "mm2")
    inside = (T >= MARTIN_MOYCE[data][0, 0]) & (T <= MARTIN_MOYCE[data][:, 0].max())
    return {"rms": float(np.sqrt(np.mean(e ** 2))), "max": float(np.max(np.abs(e))),
            "rms_mm1": float(np.sqrt(np.mean(e1 ** 2))),
            "ritter_margin": float(np.min((1 + 2 * T - Z)[inside & (Z <= zmax)]))}


# ---------------------------------------------------------------------- granular collapse
@register("granular_runout", units="1")
def granular_runout(run: xr.Dataset, object: str | None = None, quantile: float = 0.995) -> dict[str, float]:
    """Sand column L0 wide (against the wall x = 0) and H0 tall: normalised runout (L_inf - L0) / L0 at the
    last frame, L_inf the `quantile` of the particles' x (a few grains roll ahead of the deposit), against
    l1 a (a = H0 / L0 < 3) with Lube 2005 (l1 = 1.2) and Lajeunesse 2005 (l1 = 1.8). `speed`: max particle
    speed in the last frame over sqrt(g H0) (near 0 once the deposit has stopped)."""
    scene = scene_of(run)
    i, _, o = object_of(run, scene, object)
    L0, H0 = (float(s) for s in o["shape"]["size"][:2])
    aspect = H0 / L0
    sel = run["object"].values == i
    x = run["position"].isel(snapshot=-1, axis=0).values[sel].astype(float)
    L_inf = float(np.quantile(x, quantile))
    r = (L_inf - L0) / L0
    g = abs(float(scene["gravity"][1]))
    return {"runout": r, "aspect": aspect, "lube": LUBE_L1 * aspect, "lajeunesse": LAJEUNESSE_L1 * aspect,
            "error_lube": abs(r - LUBE_L1 * aspect) / (LUBE_L1 * aspect),
            "error_lajeunesse": abs(r - LAJEUNESSE_L1 * aspect) / (LAJEUNESSE_L1 * aspect),
            "speed": float(run["max_speed"].values[-1]) / math.sqrt(g * H0)}
