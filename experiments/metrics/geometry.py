"""Helpers shared by study metrics: object lookup, snapshots and connected fragments."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def object_index(run: xr.Dataset, name: str) -> int:
    names = [str(n) for n in run["object_name"].values]
    if name not in names:
        raise ValueError(f"no object {name!r} in this run; objects are {names}")
    return names.index(name)


def object_particles(run: xr.Dataset, name: str) -> np.ndarray:
    """Boolean mask over the particle dimension for one object."""
    return run["object"].values == object_index(run, name)


def snapshot_positions(run: xr.Dataset, index: int) -> np.ndarray:
    return run["position"].isel(snapshot=index).values.astype(float)


def initial_spacing(run: xr.Dataset, mask: np.ndarray) -> float:
    """Mean particle spacing of the object at the first snapshot: (V / N)^(1/d) from the nearest neighbours."""
    from scipy.spatial import cKDTree  # (here: planning a sweep imports every metric module, not scipy)

    x0 = snapshot_positions(run, 0)[mask]
    x0 = x0[np.isfinite(x0).all(axis=1)]
    dist, _ = cKDTree(x0).query(x0, k=2)
    return float(np.median(dist[:, 1]))


def fragments(points: np.ndarray, link: float, min_size: int = 1) -> list[np.ndarray]:
    """Connected groups of points closer than `link`, largest first; groups under `min_size` dropped."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    points = points[np.isfinite(points).all(axis=1)]
    if len(points) == 0:
        return []
    pairs = cKDTree(points).query_pairs(link, output_type="ndarray")
    from scipy.sparse import coo_matrix

    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else \
        coo_matrix((n, n))
    _, labels = connected_components(graph, directed=False)
    groups = [np.nonzero(labels == k)[0] for k in np.unique(labels)]
    groups = [points[g] for g in groups if len(g) >= min_size]
    return sorted(groups, key=len, reverse=True)
