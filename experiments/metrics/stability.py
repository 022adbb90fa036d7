"""Stability metrics for the hard cases (configs/stability.yaml): bounded energy and a finite state.

The total energy K + G + E of a closed box never rises above its start plus the external work (no emitters:
gravity is inside G and walls only take energy out), so `energy_excess` is the largest rise over the run,
relative to |K0| + |G0| + |E0| (G measured from y = 0, the floor).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import register

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


@register("energy_excess", units="1")
def energy_excess(run: xr.Dataset) -> float:
    """max over frames of (E_total - E_total(0)) / (|K0| + |G0| + |E0|), clipped below at 0."""
    total = run["total_energy"].values.astype(float)
    scale = float(abs(run["kinetic_energy"].values[0]) + abs(run["gravitational_energy"].values[0])
                  + abs(run["elastic_energy"].values[0]))
    return float(max(0.0, np.max(total - total[0]) / scale))


@register("finite_state", units="1")
def finite_state(run: xr.Dataset) -> float:
    """1 if every stored energy, momentum and recorded particle field is finite, else 0."""
    arrays = [run[k].values for k in ("total_energy", "kinetic_energy", "momentum", "max_speed")]
    arrays += [run[k].values for k in ("position", "velocity") if k in run]
    born = np.isfinite(run["birth_time"].values)
    ok = all(np.all(np.isfinite(a if a.ndim < 2 or a.shape[-2:] != (len(born), a.shape[-1]) else a[..., born, :]))
             for a in arrays)
    return 1.0 if ok else 0.0
