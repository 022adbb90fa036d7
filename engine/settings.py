"""Plain value objects describing the domain, walls, numerics and time stepping.

They hold no Taichi state. Fields that change the compiled code are marked "structural";
everything else is a runtime value held in a Taichi field or passed as a kernel argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

WALL_TYPES = {"sticky": 0, "slip": 1, "separate": 2}
SIDES_2D = ("left", "right", "bottom", "top")
SIDES_3D = ("left", "right", "bottom", "top", "back", "front")


@dataclass(frozen=True)
class Domain:
    """Axis-aligned box [0, size] with square cells of width dx = size[0] / n_grid[0].

    `dim` is structural (2 or 3). `size` in metres; `n_grid` cells along the first axis, the others
    follow from the size. `padding` is the number of boundary cells on each side inside which walls act.
    """

    dim: int = 2
    size: tuple[float, ...] = (1.0, 1.0)
    n_grid: int = 128
    padding: int = 3

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f"dim: must be 2 or 3, got {self.dim}")
        size = tuple(float(s) for s in (self.size if hasattr(self.size, "__len__") else (self.size,) * self.dim))
        if len(size) == 1:
            size = size * self.dim
        if len(size) != self.dim:
            raise ValueError(f"size: needs {self.dim} entries, got {len(size)}")
        if any(not math.isfinite(s) or s <= 0 for s in size):
            raise ValueError(f"size: every entry must be > 0, got {size}")
        if self.n_grid < 8:
            raise ValueError(f"n_grid: must be >= 8, got {self.n_grid}")
        object.__setattr__(self, "size", size)

    @property
    def dx(self) -> float:
        return self.size[0] / self.n_grid

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid nodes per axis (cells + 1 plus one spare for the cubic stencil)."""
        return tuple(int(round(s / self.dx)) + 2 for s in self.size)

    @property
    def cells(self) -> tuple[int, ...]:
        return tuple(int(round(s / self.dx)) for s in self.size)


@dataclass(frozen=True)
class Wall:
    type: str = "separate"
    friction: float = 0.0

    def __post_init__(self) -> None:
        if self.type not in WALL_TYPES:
            raise ValueError(f"type: must be one of {sorted(WALL_TYPES)}, got {self.type!r}")
        if not (self.friction >= 0 and math.isfinite(self.friction)):
            raise ValueError(f"friction: must be >= 0, got {self.friction}")


@dataclass(frozen=True)
class Walls:
    """One wall per side: left/right (x), bottom/top (y), back/front (z, 3D only)."""

    left: Wall = field(default_factory=Wall)
    right: Wall = field(default_factory=Wall)
    bottom: Wall = field(default_factory=Wall)
    top: Wall = field(default_factory=Wall)
    back: Wall = field(default_factory=Wall)
    front: Wall = field(default_factory=Wall)

    @classmethod
    def all(cls, type: str = "separate", friction: float = 0.0) -> Walls:
        w = Wall(type, friction)
        return cls(w, w, w, w, w, w)

    def table(self, dim: int) -> tuple[list[int], list[float]]:
        """Wall type codes and friction coefficients ordered (axis0 low, axis0 high, axis1 low, ...)."""
        sides = SIDES_3D if dim == 3 else SIDES_2D
        walls = [getattr(self, s) for s in sides]
        return [WALL_TYPES[w.type] for w in walls], [w.friction for w in walls]


@dataclass(frozen=True)
class Numerics:
    """Discretisation choices (all structural).

    kernel: "quadratic" or "cubic" B-spline. transfer: "apic" (MLS-MPM, default), "pic" or "flip"
    (flip_ratio blends FLIP with PIC). precision: "f32" or "f64". boundary: how sticky and slip walls act on
    the grid: "nodes" zeroes the constrained velocity on the wall nodes (at and beyond the face), "image"
    also folds the wall nodes' mass and momentum onto their mirror nodes inside and reads the wall nodes as
    the mirror image (odd for sticky, normal-odd for slip), so the wall condition holds exactly at the face
    and smooth solutions converge at second order; frictional slip walls need "nodes". scatter: how P2G
    avoids write races: "colored" bins particles into slabs and scatters alternate slabs lock-free (fast on
    CPUs), "atomic" uses atomic adds (GPUs); "auto" picks by arch.
    """

    kernel: str = "quadratic"
    transfer: str = "apic"
    flip_ratio: float = 0.95
    precision: str = "f32"
    scatter: str = "auto"  # auto | colored (lock-free, CPU) | atomic (atomic adds, GPU)
    boundary: str = "nodes"  # nodes | image (sticky and slip walls as mirror images)

    def __post_init__(self) -> None:
        if self.boundary not in ("nodes", "image"):
            raise ValueError(f"boundary: must be 'nodes' or 'image', got {self.boundary!r}")
        if self.scatter not in ("auto", "colored", "atomic"):
            raise ValueError(f"scatter: must be 'auto', 'colored' or 'atomic', got {self.scatter!r}")
        if self.kernel not in ("quadratic", "cubic"):
            raise ValueError(f"kernel: must be 'quadratic' or 'cubic', got {self.kernel!r}")
        if self.transfer not in ("apic", "pic", "flip"):
            raise ValueError(f"transfer: must be 'apic', 'pic' or 'flip', got {self.transfer!r}")
        if not (0.0 <= self.flip_ratio <= 1.0):
            raise ValueError(f"flip_ratio: must be in [0, 1], got {self.flip_ratio}")
        if self.precision not in ("f32", "f64"):
            raise ValueError(f"precision: must be 'f32' or 'f64', got {self.precision!r}")

    @property
    def stencil(self) -> int:
        return 3 if self.kernel == "quadratic" else 4


@dataclass(frozen=True)
class TimeStepping:
    """Adaptive dt = cfl dx / max_p(c_p + |v_p|), bounded by 0.5 dx/|v|max, 0.2/|grad v|max and
    `max_dt`; or a forced `fixed_dt` (s). `check_every` substeps between instability checks."""

    cfl: float = 0.4
    fixed_dt: float | None = None
    max_dt: float = 1e-2
    check_every: int = 16
    j_range: tuple[float, float] = (0.05, 20.0)
    energy_growth: float = 0.5

    def __post_init__(self) -> None:
        if not (0 < self.cfl <= 1.0):
            raise ValueError(f"cfl: must be in (0, 1], got {self.cfl}")
        if self.fixed_dt is not None and not (self.fixed_dt > 0):
            raise ValueError(f"fixed_dt: must be > 0, got {self.fixed_dt}")
        if not self.max_dt > 0:
            raise ValueError(f"max_dt: must be > 0, got {self.max_dt}")
        if self.check_every < 1:
            raise ValueError(f"check_every: must be >= 1, got {self.check_every}")
