"""Particle sets: the engine's input, one per object."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .materials import Kind, Material


@dataclass
class ParticleSet:
    """Particles of one object sampled inside a body of volume `volume` (m^3; m^2 in 2D).

    `positions` (N, dim) m; `velocities` (N, dim) m/s or None for rest. With the consistent mass model each
    particle gets volume/N and mass density*volume/N, so the masses sum to density*volume.
    `J` (N,) or None (1): the initial volume ratio of water particles (a pre-compressed state such as a
    hydrostatic pool); positions and `volume` are the compressed state, so each particle's reference
    volume, and with it its mass, is its share of `volume` divided by J.
    """

    name: str
    positions: np.ndarray
    material: Material
    volume: float
    velocities: np.ndarray | None = None
    color: int = 0xFFFFFF
    J: np.ndarray | None = None
    F: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64)
        if self.positions.ndim != 2 or self.positions.shape[1] not in (2, 3):
            raise ValueError(f"{self.name}: positions must be (N, 2) or (N, 3), got {self.positions.shape}")
        if len(self.positions) == 0:
            raise ValueError(f"{self.name}: has no particles")
        if self.velocities is None:
            self.velocities = np.zeros_like(self.positions)
        self.velocities = np.ascontiguousarray(np.broadcast_to(self.velocities, self.positions.shape),
                                               dtype=np.float64)
        if not np.isfinite(self.positions).all() or not np.isfinite(self.velocities).all():
            raise ValueError(f"{self.name}: positions and velocities must be finite")
        if not self.volume > 0:
            raise ValueError(f"{self.name}: volume must be > 0, got {self.volume}")
        self.material.validate()
        if self.J is not None:
            self.J = np.ascontiguousarray(self.J, dtype=np.float64)
            if self.material.kind != Kind.WATER:
                raise ValueError(f"{self.name}: an initial J is for water only, got {self.material.type_name}")
            if self.J.shape != (self.n,) or not (np.isfinite(self.J).all() and (self.J > 0).all()):
                raise ValueError(f"{self.name}: J must be {self.n} finite values > 0")
        if self.F is not None:
            self._check_F()

    def _check_F(self) -> None:
        self.F = np.ascontiguousarray(self.F, dtype=np.float64)
        if not self.material.kind.spec.uses_F:
            raise ValueError(f"{self.name}: an initial F is for materials with a deformation gradient, got "
                             f"{self.material.type_name}")
        if self.F.shape != (self.n, self.dim, self.dim):
            raise ValueError(f"{self.name}: F must have shape {(self.n, self.dim, self.dim)}, got {self.F.shape}")
        if not np.isfinite(self.F).all():
            raise ValueError(f"{self.name}: F must be finite")
        det = np.linalg.det(self.F)
        if not (det > 0).all():
            k = int(np.argmin(det))
            raise ValueError(f"{self.name}: F must have det F > 0, particle {k} has {det[k]:.3g}")

    @property
    def n(self) -> int:
        return len(self.positions)

    @property
    def dim(self) -> int:
        return self.positions.shape[1]


@dataclass
class Emitter:
    """A nozzle that activates pool particles: a segment (2D) or disk (3D) of width `width` m centred at
    `position`, shooting along `direction` at `speed` m/s, `rate` particles per second, between
    `start` and `stop` s. Its particles have volume `particle_volume` m^3 (m^2 in 2D)."""

    name: str
    position: tuple[float, ...]
    direction: tuple[float, ...]
    width: float
    speed: float
    rate: float
    material: Material
    particle_volume: float
    start: float = 0.0
    stop: float = float("inf")
    color: int = 0x3399FF
    capacity: int = 0  # pool size; 0 = rate * (min(stop, duration) - start) + margin, set by Simulation

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if norm == 0:
            raise ValueError(f"{self.name}: direction must be non-zero")
        self.direction = tuple(d / norm)
        for key in ("width", "speed", "rate", "particle_volume"):
            if not getattr(self, key) > 0:
                raise ValueError(f"{self.name}: {key} must be > 0, got {getattr(self, key)}")
        if self.stop <= self.start:
            raise ValueError(f"{self.name}: stop must be after start")
        self.material.validate()
