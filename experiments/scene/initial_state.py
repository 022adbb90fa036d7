"""Initial deformation of an object: the hydrostatic pre-compression of a water pool at rest, and the static
strain of a laterally confined elastic column under its own weight."""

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
        raise ValueError(f"modulus {bulk_modulus:.4g} Pa is too small to hold a body {depth.max():.3g} m deep "
                         "under its own weight")
    return np.sqrt(squared)


def confined_column_F(x: np.ndarray, top: float, gravity: np.ndarray, density: float, p_wave_modulus: float
                      ) -> np.ndarray:
    """F (N, dim, dim) of each particle of a laterally confined fixed-corotated column at rest under its
    weight, its free top at the height `top` (m, along -gravity): a vertical stretch s, F = I + (s - 1) n n^T
    (n the unit vertical).

    Uniaxial strain: the corotated Cauchy stress is exactly sigma_nn = M (s - 1), M = lambda + 2 mu, and with
    the density rho0 / s equilibrium d sigma / dh = rho0 g / s integrates exactly to s^2 = 1 - 2 rho0 g d / M
    at depth d = top - h (as J for a hydrostatic pool). In the reference coordinate Y of the unloaded column
    (height H0) this is s = 1 - rho0 g (H0 - Y) / M, u(Y) = -(rho0 g / M) (H0 Y - Y^2 / 2): the static answer
    the `elastic_column` metric compares with (for this law it holds at any strain)."""
    n, dim = len(x), x.shape[1]
    g = float(np.linalg.norm(gravity))
    F = np.broadcast_to(np.eye(dim), (n, dim, dim)).copy()
    if g == 0:
        return F
    up = -np.asarray(gravity, float) / g
    stretch = hydrostatic_J(x, top, gravity, density, p_wave_modulus)  # the same law, modulus M for K
    return F + (stretch - 1.0)[:, None, None] * np.outer(up, up)[None]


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
