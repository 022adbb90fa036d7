"""The `shape:` entry of an object: one pydantic model per shape type, each able to make its `Shape`.

Lengths in metres. Polygons, triangles, images and meshes are centred on the centre of their bounding
box, which is put at the object's `position`. Relative `path`s are resolved against the scene file's folder.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, ClassVar, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from . import shapes

Positive = Annotated[float, Field(gt=0)]


def resolve_path(value: str, info: ValidationInfo) -> str:
    """An absolute path: relative paths are taken from the scene file's folder (context base_dir)."""
    p = Path(value).expanduser()
    if not p.is_absolute():
        base = Path((info.context or {}).get("base_dir") or ".")
        p = base / p
    p = p.resolve()
    if not p.is_file():
        raise ValueError(f"file not found: {p}")
    return str(p)


class ShapeBase(BaseModel):
    model_config = ConfigDict(extra="forbid")
    dims: ClassVar[tuple[int, ...]] = (2, 3)

    def make(self) -> shapes.Shape:
        raise NotImplementedError

    def size_dims(self) -> int | None:
        """How many dimensions the shape's own numbers imply (None: any)."""
        return None


class BoxShape(ShapeBase):
    type: Literal["box"]
    size: list[Positive] = Field(min_length=2, max_length=3)

    def make(self):
        return shapes.Box(self.size)

    def size_dims(self):
        return len(self.size)


class DiskShape(ShapeBase):
    type: Literal["disk"]
    radius: Positive
    dims: ClassVar = (2,)

    def make(self):
        return shapes.Ellipsoid([self.radius] * 2)


class EllipseShape(ShapeBase):
    type: Literal["ellipse"]
    radii: list[Positive] = Field(min_length=2, max_length=2)
    dims: ClassVar = (2,)

    def make(self):
        return shapes.Ellipsoid(self.radii)


class SphereShape(ShapeBase):
    type: Literal["sphere"]
    radius: Positive
    dims: ClassVar = (3,)

    def make(self):
        return shapes.Ellipsoid([self.radius] * 3)


class EllipsoidShape(ShapeBase):
    type: Literal["ellipsoid"]
    radii: list[Positive] = Field(min_length=3, max_length=3)
    dims: ClassVar = (3,)

    def make(self):
        return shapes.Ellipsoid(self.radii)


def _check_polygon(v: np.ndarray, least: int) -> None:
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < least:
        raise ValueError(f"vertices: needs at least {least} [x, y] pairs, got shape {list(v.shape)}")
    if not np.isfinite(v).all():
        raise ValueError("vertices: must be finite numbers")
    if shapes.Polygon(v).measure <= 0:
        raise ValueError("vertices: the polygon has zero area")


class TriangleShape(ShapeBase):
    type: Literal["triangle"]
    vertices: list[list[float]]
    dims: ClassVar = (2,)

    @model_validator(mode="after")
    def _valid(self):
        v = np.asarray(self.vertices, float)
        if v.shape != (3, 2):
            raise ValueError(f"vertices: a triangle needs 3 [x, y] pairs, got shape {list(v.shape)}")
        _check_polygon(v, 3)
        return self

    def make(self):
        return shapes.Polygon(self.vertices)


class PolygonShape(ShapeBase):
    """A simple polygon from inline `vertices` or a `path` to a JSON list / two-column text file, times `scale`."""

    type: Literal["polygon"]
    vertices: list[list[float]] | None = None
    path: str | None = None
    scale: Positive = 1.0
    flip_y: bool = False  # for outlines traced in image coordinates (y down)
    dims: ClassVar = (2,)

    @field_validator("path")
    @classmethod
    def _path(cls, v, info: ValidationInfo):
        return None if v is None else resolve_path(v, info)

    @model_validator(mode="after")
    def _valid(self):
        if (self.vertices is None) == (self.path is None):
            raise ValueError("vertices: give either vertices or path")
        _check_polygon(self.points(), 3)
        return self

    def points(self) -> np.ndarray:
        if self.vertices is not None:
            v = np.asarray(self.vertices, float)
        else:
            text = Path(self.path).read_text()
            v = np.asarray(json.loads(text), float) if text.lstrip().startswith("[") else np.loadtxt(
                self.path, delimiter=None if "," not in text else ",", ndmin=2)
        v = v * self.scale
        if self.flip_y:
            v = v * np.array([1.0, -1.0])
        return v

    def make(self):
        return shapes.Polygon(self.points())


class ImageShape(ShapeBase):
    """A PNG silhouette: opaque pixels (if transparent ones exist) or pixels darker than `threshold`
    (0..1), scaled to `size` m: a width (height from the aspect ratio) or [width, height]."""

    type: Literal["image"]
    path: str
    threshold: float = Field(0.5, gt=0, lt=1)
    size: Positive | list[Positive]
    invert: bool = False
    dims: ClassVar = (2,)

    @field_validator("path")
    @classmethod
    def _path(cls, v, info: ValidationInfo):
        return resolve_path(v, info)

    @model_validator(mode="after")
    def _valid(self):
        if isinstance(self.size, list) and len(self.size) != 2:
            raise ValueError(f"size: needs a width or [width, height], got {self.size}")
        if not self.mask().any():
            raise ValueError(f"path: no pixel of {self.path} passes the threshold {self.threshold}")
        return self

    def mask(self) -> np.ndarray:
        return _mask_cached(self.path, self.threshold, self.invert)

    def make(self):
        m = self.mask()
        rows, cols = m.shape
        size = self.size if isinstance(self.size, list) else [self.size, self.size * rows / cols]
        return shapes.ImageMask(m, size)


class MeshShape(ShapeBase):
    """A closed triangle mesh file (STL, OBJ, PLY, ... read by trimesh), scaled by `scale` (m per unit)."""

    type: Literal["mesh"]
    path: str
    scale: Positive | list[Positive] = 1.0
    dims: ClassVar = (3,)

    @field_validator("path")
    @classmethod
    def _path(cls, v, info: ValidationInfo):
        return resolve_path(v, info)

    def make(self):
        scale = np.broadcast_to(np.asarray(self.scale, float), (3,))
        return shapes.Mesh(_mesh_cached(self.path, tuple(scale)))


_CACHE: dict = {}


def _mask_cached(path: str, threshold: float, invert: bool) -> np.ndarray:
    key = ("mask", path, Path(path).stat().st_mtime, threshold, invert)
    if key not in _CACHE:
        _CACHE[key] = shapes.load_mask(Path(path), threshold, invert)
    return _CACHE[key]


def _mesh_cached(path: str, scale: tuple[float, ...]):
    key = ("mesh", path, Path(path).stat().st_mtime, scale)
    if key not in _CACHE:
        _CACHE[key] = shapes.load_mesh(Path(path), np.asarray(scale))
    return _CACHE[key]


ShapeSpec = Annotated[
    Union[BoxShape, DiskShape, EllipseShape, TriangleShape, PolygonShape, ImageShape,  # noqa: UP007
          SphereShape, EllipsoidShape, MeshShape],
    Field(discriminator="type"),
]
SHAPE_TYPES = ("box", "disk", "ellipse", "triangle", "polygon", "image", "sphere", "ellipsoid", "mesh")
