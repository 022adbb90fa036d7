"""Initial deformation of an object: the hydrostatic pre-compression of a water pool at rest."""

from __future__ import annotations

import numpy as np


def hydrostatic_J(x: np.ndarray, top: float, gravity: np.ndarray, density: float, bulk_modulus: float) -> np.ndarray:
    """J of each particle of a pool at rest whose free surface is the height `top` (m, along -gravity).

    With the pressure p = K (1 - J) and the density rho0 / J, dp/dh = -rho0 g / J integrates exactly to
    J^2 = 1 - 2 rho0 g d / K at depth d = top - h."""
    g = float(np.linalg.norm(gravity))
    if g == 0:
        return np.ones(len(x))
    height = -(x @ np.asarray(gravity, float)) / g
    depth = np.maximum(top - height, 0.0)
    squared = 1.0 - 2.0 * density * g * depth / bulk_modulus
    if squared.min() <= 0:
        raise ValueError(f"bulk modulus {bulk_modulus} Pa is too small to hold a pool {depth.max():.3g} m deep")
    return np.sqrt(squared)


def top_of(hull: np.ndarray, gravity: np.ndarray) -> float:
    """Height (m, along -gravity) of the highest hull point of a placed shape."""
    g = float(np.linalg.norm(gravity))
    return float(np.max(-(hull @ np.asarray(gravity, float)) / g)) if g else 0.0


def lattice_top(x: np.ndarray, gravity: np.ndarray, spacing: float) -> float:
    """Free surface (m, along -gravity) of particles on a lattice of `spacing` m: the highest row plus half
    a spacing, the top of the cells the particles fill. A shape whose height is not a whole number of
    spacings is filled past its hull (the last partial row is kept); the pressure must vanish there, not
    at the hull, or the pool starts out of balance (docs/verification.md, "A pool at rest")."""
    g = float(np.linalg.norm(gravity))
    return float(np.max(-(x @ np.asarray(gravity, float)) / g)) + 0.5 * spacing if g else 0.0
