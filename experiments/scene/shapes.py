"""Geometric bodies: exact measure (area in 2D, volume in 3D), bounding box and point containment.

Every shape lives in its own local frame centred on the origin (the centre of its bounding box for
polygons, images and meshes); `Placed` moves it to a position and rotates it about that centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from matplotlib.path import Path as MplPath


class Shape:
    """A body in its local frame: `contains` (M, dim) -> bool, `measure` exact, `local_bounds` (lo, hi)."""

    dim: int = 2

    def contains(self, p: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    @property
    def measure(self) -> float:
        raise NotImplementedError

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def hull_points(self) -> np.ndarray:
        """Points whose convex hull contains the shape (for exact rotated bounding boxes)."""
        lo, hi = self.local_bounds()
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij")).reshape(self.dim, -1).T
        return corners


# ---------------------------------------------------------------------------------------------- 2D and 3D
@dataclass
class Box(Shape):
    size: np.ndarray

    def __post_init__(self) -> None:
        self.size = np.asarray(self.size, float)
        self.dim = len(self.size)

    def contains(self, p):
        return np.all(np.abs(p) <= 0.5 * self.size, axis=1)

    @property
    def measure(self):
        return float(np.prod(self.size))

    def local_bounds(self):
        return -0.5 * self.size, 0.5 * self.size


@dataclass
class Ellipsoid(Shape):
    """Disk / ellipse in 2D, sphere / ellipsoid in 3D: semi-axes `radii`."""

    radii: np.ndarray

    def __post_init__(self) -> None:
        self.radii = np.asarray(self.radii, float)
        self.dim = len(self.radii)

    def contains(self, p):
        return np.sum((p / self.radii) ** 2, axis=1) <= 1.0

    @property
    def measure(self):
        unit = math.pi if self.dim == 2 else 4.0 / 3.0 * math.pi
        return float(unit * np.prod(self.radii))

    def local_bounds(self):
        return -self.radii, self.radii

    def hull_points(self):
        # a fine polygon (2D) or point cloud (3D) on the surface, slightly inflated to stay a bound
        n = 720
        if self.dim == 2:
            a = np.linspace(0, 2 * math.pi, n, endpoint=False)
            unit = np.stack([np.cos(a), np.sin(a)], axis=1) / math.cos(math.pi / n)
        else:
            k = np.arange(4000) + 0.5
            phi = np.arccos(1 - 2 * k / len(k))
            theta = math.pi * (1 + 5**0.5) * k
            unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
            unit = np.vstack([unit, np.eye(3), -np.eye(3)])
        return unit * self.radii


@dataclass
class Polygon(Shape):
    """A simple polygon (triangles included); vertices are re-centred on their bounding-box centre."""

    vertices: np.ndarray
    centre: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, float)
        self.centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
        self.vertices = v - self.centre
        self.dim = 2
        pair = crossing_edges(self.vertices)
        if pair is not None:
            inside = self._inside_area()
            if abs(inside - self.measure) > CROSSING_TOLERANCE * max(inside, 1e-300):
                raise ValueError(f"vertices: edges {pair[0]} and {pair[1]} cross: the polygon intersects itself "
                                 f"(it encloses {inside:.4g}, its signed area is {self.measure:.4g}; give the "
                                 "vertices in order around the outline)")

    def _inside_area(self, n: int = 256) -> float:
        """Area of the points the outline contains, counted on an n x n raster of its bounding box."""
        lo, hi = self.local_bounds()
        xs = [lo[k] + (np.arange(n) + 0.5) * (hi[k] - lo[k]) / n for k in range(2)]
        grid = np.stack(np.meshgrid(*xs, indexing="ij"), axis=-1).reshape(-1, 2)
        return float(self.contains(grid).mean() * np.prod(hi - lo))

    @cached_property
    def _path(self) -> MplPath:
        return MplPath(np.vstack([self.vertices, self.vertices[:1]]), closed=True)

    def contains(self, p):
        return self._path.contains_points(p)

    @property
    def measure(self):
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    def local_bounds(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def hull_points(self):
        return self.vertices


CROSSING_TOLERANCE = 0.01  # a self-crossing outline is refused when it changes the enclosed area by more


def crossing_edges(v: np.ndarray) -> tuple[int, int] | None:
    """The first two non-adjacent edges of the closed polygon `v` (n, 2) that cross or touch, or None.
    Edge i runs from vertex i to vertex i + 1 (the last back to vertex 0)."""
    a, b = v, np.roll(v, -1, axis=0)
    n = len(v)

    def orient(p, q, r):  # sign of the turn p -> q -> r, for r broadcast over edges
        u, w = q - p, r - p
        return np.sign(u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0])

    for i in range(n - 2):
        j = np.arange(i + 2, n if i else n - 1)  # skip the edges next to edge i
        if not len(j):
            continue
        d1, d2 = orient(a[i], b[i], a[j]), orient(a[i], b[i], b[j])
        d3, d4 = orient(a[j], b[j], a[i]), orient(a[j], b[j], b[i])
        hit = (d1 * d2 <= 0) & (d3 * d4 <= 0)
        hit &= ~((d1 == 0) & (d2 == 0)) | _overlap(a[i], b[i], a[j], b[j])
        if hit.any():
            return i, int(j[np.argmax(hit)])
    return None


def _overlap(p, q, r, s) -> np.ndarray:
    """Collinear segments p-q and r-s (s, r over edges) share a point: their bounding boxes meet."""
    lo1, hi1 = np.minimum(p, q), np.maximum(p, q)
    lo2, hi2 = np.minimum(r, s), np.maximum(r, s)
    return np.all((lo2 <= hi1) & (lo1 <= hi2), axis=-1)


@dataclass
class ImageMask(Shape):
    """A silhouette from a boolean pixel mask (row 0 at the top) scaled to `size` metres (width, height)."""

    mask: np.ndarray
    size: np.ndarray

    def __post_init__(self) -> None:
        self.mask = np.asarray(self.mask, bool)
        self.size = np.asarray(self.size, float)
        rows, cols = self.mask.shape
        self.pixel = self.size / np.array([cols, rows])
        self.dim = 2

    def contains(self, p):
        rows, cols = self.mask.shape
        col = np.floor((p[:, 0] + 0.5 * self.size[0]) / self.pixel[0]).astype(int)
        row = np.floor((0.5 * self.size[1] - p[:, 1]) / self.pixel[1]).astype(int)
        ok = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
        out = np.zeros(len(p), bool)
        out[ok] = self.mask[row[ok], col[ok]]
        return out

    @property
    def measure(self):
        return float(self.mask.sum() * self.pixel[0] * self.pixel[1])

    def local_bounds(self):
        return -0.5 * self.size, 0.5 * self.size


@dataclass
class Mesh(Shape):
    """A closed triangle mesh (trimesh), centred on its bounding-box centre, scaled per axis."""

    mesh: object  # trimesh.Trimesh, already scaled and centred

    def __post_init__(self) -> None:
        self.dim = 3

    def contains(self, p):
        return np.asarray(self.mesh.contains(p), bool)

    @property
    def measure(self):
        return float(abs(self.mesh.volume))

    def local_bounds(self):
        b = np.asarray(self.mesh.bounds, float)
        return b[0], b[1]

    def hull_points(self):
        return np.asarray(self.mesh.vertices, float)


# ---------------------------------------------------------------------------------------------- placement
@dataclass
class Placed:
    """A shape moved to `position` and rotated (degrees; 2D scalar, 3D xyz Euler angles) about it."""

    shape: Shape
    position: np.ndarray
    rotation: float | tuple[float, float, float] = 0.0

    def __post_init__(self) -> None:
        self.position = np.asarray(self.position, float)
        dim = self.shape.dim
        if dim == 2:
            a = math.radians(float(self.rotation))
            self.R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        else:
            from scipy.spatial.transform import Rotation  # here: 0.17 s to import, for rotated shapes only

            self.R = Rotation.from_euler("xyz", np.asarray(self.rotation, float), degrees=True).as_matrix()

    @property
    def dim(self) -> int:
        return self.shape.dim

    @property
    def measure(self) -> float:
        return self.shape.measure

    def to_local(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p, float) - self.position) @ self.R  # R^T (p - c) for row vectors

    def to_world(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, float) @ self.R.T + self.position

    def contains(self, p: np.ndarray) -> np.ndarray:
        return self.shape.contains(self.to_local(p))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space bounding box of the rotated shape."""
        w = self.to_world(self.shape.hull_points())
        return w.min(axis=0), w.max(axis=0)

    def sampling_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Local-frame box to sample in (the shape's own bounding box)."""
        return self.shape.local_bounds()


# ---------------------------------------------------------------------------------------------- loaders
def load_mask(path: Path, threshold: float = 0.5, invert: bool = False) -> np.ndarray:
    """Boolean mask of a PNG: opaque pixels if it has transparency, else pixels darker than `threshold`."""
    from PIL import Image, UnidentifiedImageError

    try:
        im = Image.open(path)
        im.load()
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as e:
        raise ValueError(f"path: {path} is not a readable image ({type(e).__name__})") from None
    with im:
        has_alpha = im.mode in ("RGBA", "LA") or (im.mode == "P" and "transparency" in im.info)
        if has_alpha:
            alpha = np.asarray(im.convert("RGBA"), float)[..., 3] / 255.0
            if alpha.min() < 1.0:
                mask = alpha > threshold
                return ~mask if invert else mask
        lum = np.asarray(im.convert("L"), float) / 255.0
    mask = lum < threshold
    return ~mask if invert else mask


def load_mesh(path: Path, scale: np.ndarray):
    """A trimesh mesh scaled by `scale` (per axis) and centred on its bounding-box centre."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as e:  # trimesh raises many kinds for a file that is not a mesh
        raise ValueError(f"path: {path} is not a readable mesh ({type(e).__name__}: {e})") from None
    if len(getattr(mesh, "faces", ())) == 0:
        raise ValueError(f"path: mesh {path} has no faces")
    if not mesh.is_watertight:
        raise ValueError(f"mesh {path} is not closed (watertight); contains() needs a closed surface")
    mesh = mesh.copy()
    v = np.asarray(mesh.vertices, float) * np.asarray(scale, float)
    mesh.vertices = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
    if mesh.volume < 0:
        mesh.invert()
    return mesh


# ---------------------------------------------------------------------------------------------- mesh assets
def extrude_outline(vertices: np.ndarray, depth: float):
    """A closed, watertight prism (trimesh.Trimesh): the simple 2D outline `vertices` (x, y) extruded along
    z by `depth`, centred on z = 0. Makes 3D mesh assets from 2D outlines (configs/scenes/assets/). An
    outline that crosses itself is repaired: shapely's make_valid, its pieces joined by growing them 0.5 %
    of the outline's size, the largest piece kept."""
    import shapely
    import trimesh
    from shapely.geometry import Polygon as ShapelyPolygon

    outline = ShapelyPolygon(np.asarray(vertices, float))
    if not outline.is_valid:
        size = float(np.ptp(np.asarray(vertices, float), axis=0).max())
        joined = shapely.make_valid(outline).buffer(0.005 * size, join_style="mitre")
        pieces = [g for g in getattr(joined, "geoms", [joined]) if isinstance(g, ShapelyPolygon)]
        if not pieces:
            raise ValueError("vertices: the outline encloses no area")
        outline = max(pieces, key=lambda g: g.area)
    prism = trimesh.creation.extrude_polygon(outline, float(depth))
    prism.apply_translation([0.0, 0.0, -0.5 * float(depth)])
    return prism
