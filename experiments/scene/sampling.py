"""Seeded particle sampling inside a placed shape at a given number density.

Methods: ``jitter`` (a lattice of spacing s with a random global offset and each point moved by up to a
quarter spacing: even coverage, expected count exactly V / s^d), ``lattice`` (the same lattice with no offset
and no jitter, points at the centres of the s-cells of the shape's bounding box: a box whose sides are whole
multiples of s is filled exactly and symmetrically, the quadrature of convergence studies), ``random`` (uniform, exactly
round(V / s^d) points) and ``poisson`` (Poisson-disk via scipy.stats.qmc.PoissonDisk, thinned to the
same count). The same arguments always give the same particles.
"""

from __future__ import annotations

import numpy as np

from .shapes import Placed

METHODS = ("jitter", "lattice", "random", "poisson")
JITTER = 0.25  # each lattice point moves uniformly by up to this fraction of the spacing per axis
POISSON_FILL = 0.61  # maximal Poisson-disk fill: about 0.61 / r^d points per unit measure (d = 2, 3)


def spacing_for(measure: float, dim: int, *, dx: float, ppc: float | None = None, count: int | None = None) -> float:
    """Particle spacing s (m): dx / ppc^(1/d), or (V / N)^(1/d) when a particle count is asked for."""
    if count is not None:
        return (measure / count) ** (1.0 / dim)
    return dx / float(ppc) ** (1.0 / dim)


def sample(shape: Placed, spacing: float, method: str = "jitter", seed: int = 0) -> np.ndarray:
    """World positions (N, dim) of particles inside `shape` at spacing `spacing` m."""
    if method not in METHODS:
        raise ValueError(f"method: must be one of {METHODS}, got {method!r}")
    rng = np.random.default_rng(seed)
    lo, hi = shape.sampling_box()
    sampler = {"jitter": _jitter, "lattice": _lattice, "random": _random, "poisson": _poisson}[method]
    local = sampler(shape, lo, hi, spacing, rng)
    return shape.to_world(local)


def _inside(shape: Placed, local: np.ndarray) -> np.ndarray:
    return local[shape.shape.contains(local)]


def _target(shape: Placed, spacing: float) -> int:
    return max(int(round(shape.measure / spacing**shape.dim)), 0)


def _jitter(shape, lo, hi, s, rng):
    dim = shape.dim
    offset = rng.uniform(0.0, s, dim)
    axes = [np.arange(lo[d] - s + offset[d], hi[d] + s, s) for d in range(dim)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    grid = grid + rng.uniform(-JITTER * s, JITTER * s, grid.shape)
    return _inside(shape, grid)


def _lattice(shape, lo, hi, s, rng):
    n = np.maximum(np.round((hi - lo) / s + 1e-9).astype(int), 1)  # s-cells per axis (a partial last one kept)
    axes = [lo[d] + s * (0.5 + np.arange(n[d] + 1)) for d in range(shape.dim)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, shape.dim)
    return _inside(shape, grid)


def _random(shape, lo, hi, s, rng):
    n = _target(shape, s)
    box = float(np.prod(hi - lo))
    out: list[np.ndarray] = []
    got = 0
    while got < n:
        frac = max(shape.measure / box, 1e-3)
        m = int(1.2 * (n - got) / frac) + 16
        pts = _inside(shape, rng.uniform(lo, hi, (m, shape.dim)))
        out.append(pts)
        got += len(pts)
    return np.vstack(out)[:n] if out else np.zeros((0, shape.dim))


def _poisson(shape, lo, hi, s, rng):
    n = _target(shape, s)
    dim = shape.dim
    radius = s * (0.9 * POISSON_FILL) ** (1.0 / dim)
    from scipy.stats import qmc  # here: importing scipy.stats takes 0.4 s, and only poisson sampling needs it

    for _ in range(4):
        engine = qmc.PoissonDisk(dim, radius=radius, l_bounds=lo, u_bounds=hi, rng=rng)
        pts = _inside(shape, engine.fill_space())
        if len(pts) >= n:
            keep = np.sort(rng.choice(len(pts), n, replace=False))
            return pts[keep]
        radius *= 0.9
    return pts
