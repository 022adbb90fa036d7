"""What a nozzle emits: the jet's cross-section, each particle's volume and the emission rate."""

from __future__ import annotations

import math
from typing import Any


def nozzle_area(e: Any, dim: int) -> float:
    """Cross-section of the jet: the width in 2D (m), the disk area in 3D (m^2)."""
    return e.width if dim == 2 else math.pi * (0.5 * e.width) ** 2


def emitter_rates(e: Any, dim: int, dx: float) -> tuple[float, float]:
    """(particle volume m^d, rate particles/s): volume dx^d / ppc; rate given, or flux / particle volume."""
    pv = dx**dim / e.ppc
    if e.rate is not None:
        return pv, e.rate
    flux = e.volume_flux if e.volume_flux is not None else e.speed * nozzle_area(e, dim)
    return pv, flux / pv
