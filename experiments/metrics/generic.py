"""Generic metrics that make sense for any run (examples for study-specific modules)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import register

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


@register("final_time", units="s")
def final_time(run: xr.Dataset) -> float:
    """Simulation time of the last stored frame (s)."""
    return float(run["time"].values[-1])


@register("max_speed", units="m/s")
def max_speed(run: xr.Dataset) -> float:
    """Largest particle speed over all frames (m/s)."""
    return float(np.nanmax(run["max_speed"].values))


@register("energy_drift", units="1")
def energy_drift(run: xr.Dataset, scale: float | None = None, absolute: bool = False) -> float:
    """max over frames of (E_total - E_total(0)) / scale.

    `scale` (J, or J/m in 2D) defaults to |kinetic| + |gravitational| + |elastic| energy of frame 0.
    Positive values mean energy was gained; with `absolute: true` the largest |drift| is returned.
    """
    total = run["total_energy"].values.astype(float)
    if scale is None:
        scale = float(abs(run["kinetic_energy"].values[0]) + abs(run["gravitational_energy"].values[0])
                      + abs(run["elastic_energy"].values[0]))
    if not scale > 0:
        return float("nan")
    drift = (total - total[0]) / scale
    return float(np.nanmax(np.abs(drift)) if absolute else np.nanmax(drift))


@register("substeps_total", units="1")
def substeps_total(run: xr.Dataset) -> float:
    """Number of substeps over the whole run."""
    return float(np.sum(run["substeps"].values))


@register("max_cfl", units="1")
def max_cfl(run: xr.Dataset, kind: str = "max") -> float:
    """Largest CFL number over the run: kind 'wave' (c dt/dx), 'advective' (|v| dt/dx) or 'max' of both."""
    if kind not in ("wave", "advective", "max"):
        raise ValueError(f"max_cfl: kind must be 'wave', 'advective' or 'max', got {kind!r}")
    wave = float(np.nanmax(run["cfl_wave"].values))
    adv = float(np.nanmax(run["cfl_advective"].values))
    return {"wave": wave, "advective": adv, "max": max(wave, adv)}[kind]


@register("final_com", units="m")
def final_com(run: xr.Dataset, object: str | None = None) -> dict[str, float]:
    """Centre of mass of one object (default: the first) at the last frame: columns `<col>.x`, `<col>.y`[, `.z`]."""
    names = [str(n) for n in run["object_name"].values]
    i = names.index(object) if object is not None else 0
    com = run["com"].isel(frame=-1, object=i).values
    return {str(a): float(v) for a, v in zip(run["axis"].values, com, strict=True)}
