"""A prepared scene: a validated `SceneSpec` (plain data) with its shapes placed and its particles sampled.

    scene = prepare(spec)             # ConfigError if a body is outside the domain, has no particles, ...
    scene.positions("block")          # (N, dim) sampled positions, m (deterministic: the sampling seed)
    scene.sample()                    # one engine.ParticleSet per object
    sim = scene.build(threads=2)      # an engine.Simulation

Preparing is where shapes are built (meshes read, images traced), the memory a scene needs is checked
against the machine's, particles are sampled and the checks that need them run. The spec itself is
never changed; the prepared scene reads its keys through (`scene.domain`, `scene.to_dict()`, ...).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from experiments.errors import ConfigErrors

from .checks import Problems
from .sampled_checks import check_particles, check_placed, warn_overlaps
from .sampling import sample, spacing_for
from .shapes import Placed


class PreparedScene:
    """A `SceneSpec` and what is built from it: placed shapes and sampled positions, one per object."""

    def __init__(self, spec: Any):
        from experiments.resources import check_memory

        self.spec = spec
        err = Problems()
        self._placed: dict[str, Placed] = {}
        for name, o in spec.objects.items():
            try:
                rotation = o.rotation if spec.dim == 3 else float(o.rotation)
                self._placed[name] = Placed(o.shape.make(), o.position, rotation)
            except ValueError as e:
                err(f"objects.{name}.shape", str(e))
        if not err:
            check_placed(self, err)
        if err:
            raise ConfigErrors(err)
        check_memory(self)  # before sampling: a body of 1e11 particles is refused, not sampled
        self._positions = {name: self._sample(name) for name in spec.objects}
        check_particles(self, err)
        if err:
            raise ConfigErrors(err)
        warn_overlaps(self)

    def __getattr__(self, key: str) -> Any:
        if key == "spec":  # not set yet (during unpickling): no recursion
            raise AttributeError(key)
        return getattr(self.spec, key)

    def spacing(self, name: str) -> float:
        """Particle spacing (m) object `name` is sampled at."""
        o, shape = self.spec.objects[name], self._placed[name]
        return spacing_for(shape.measure, self.spec.dim, dx=self.spec.dx, ppc=o.sampling.ppc, count=o.sampling.count)

    def _sample(self, name: str) -> np.ndarray:
        o = self.spec.objects[name]
        return sample(self._placed[name], self.spacing(name), o.sampling.method, o.sampling.seed)

    def placed(self, name: str) -> Placed:
        """The object's shape moved to its position and rotated."""
        return self._placed[name]

    def positions(self, name: str) -> np.ndarray:
        """Sampled positions (N, dim) of object `name`, m."""
        return self._positions[name]

    def sample(self) -> list:
        """One `engine.ParticleSet` per object, in order (the initial state; also for previews)."""
        from .build import particle_sets

        return particle_sets(self)

    def build(self, *, arch: str = "cpu", threads: int | None = None, attach: bool = True):
        """An `engine.Simulation` of this scene (Taichi starts here, not before); attach=False leaves its
        fields to an `engine.Batch`."""
        from .build import build_simulation

        return build_simulation(self, arch=arch, threads=threads, attach=attach)


def prepare(spec: Any) -> PreparedScene:
    return PreparedScene(spec)
