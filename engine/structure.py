"""What a compiled solver is specialised to (`Structure`) and the sizes it is compiled for (`Sizes`).

A `Structure` names everything that changes the compiled code (dimension, B-spline order, transfer,
material kinds present, viscosity, emitters, scatter, wall images). Sizes are rounded up on a 2^(1/4)
ladder (`bucketed`), so scenes whose sizes fall in one bucket share compiled kernels.
"""

import math
from dataclasses import dataclass

from .materials import AUX_STATES, KINDS


@dataclass(frozen=True)
class Structure:
    dim: int
    kernel: str  # quadratic | cubic
    transfer: str  # apic | pic | flip
    kinds: tuple[int, ...]  # sorted material kinds present
    viscous: bool
    emitters: bool
    scatter: str = "colored"  # colored: lock-free P2G over binned slabs (CPU); atomic: atomic adds (GPU)
    wall_images: bool = False  # sticky and slip walls as mirror images (Numerics.boundary "image")

    @property
    def stencil(self) -> int:
        return 3 if self.kernel == "quadratic" else 4

    @property
    def specs(self):
        """The registered KindSpec of each material kind present."""
        return tuple(KINDS[k] for k in self.kinds)

    @property
    def has_F(self) -> bool:
        return any(s.uses_F for s in self.specs)

    @property
    def has_J(self) -> bool:
        return any(s.uses_J for s in self.specs)

    @property
    def aux_states(self) -> tuple[str, ...]:
        """Per-particle hardening variables the kinds present declare (e.g. Jp, eps_p)."""
        return tuple(a for a in AUX_STATES if any(s.aux == a for s in self.specs))

    @property
    def has_Jp(self) -> bool:
        return "Jp" in self.aux_states

    @property
    def plastic(self) -> bool:
        return any(s.plastic for s in self.specs)

    @property
    def costly_update(self) -> bool:
        return any(s.costly_update for s in self.specs)

    @property
    def stress_pass(self) -> bool:
        """Whether the constitutive update runs in a pass of its own before P2G (engine.substep): in 3D with
        a costly constitutive update (an SVD or a polar iteration), where it is the heaviest per-particle
        work and the coloured slabs of a compact body are too few to share it (the 15,625-particle cube:
        1.52x at 2 threads); fused into P2G otherwise, where the extra pass costs more than it frees (2D
        block drop 0.85x, 3D water 0.80-0.89x, measured)."""
        return self.dim == 3 and self.costly_update


@dataclass(frozen=True)
class Sizes:
    capacity: int  # particles of one world
    grid: tuple[int, ...]  # nodes of one world's grid
    n_objects: int  # objects of one world
    worlds: int = 1  # worlds stepped together (engine.batch), each with these sizes


def bucket(n: int, floor: int, step: int = 8) -> int:
    """n rounded up to the next of floor, floor * 2^(1/4), ... (each a multiple of `step`).

    Kernels are compiled for the bucketed sizes and loop over the real ones, so scenes whose sizes fall in
    one bucket share compiled kernels, in this process and through Taichi's on-disk cache."""
    v = floor
    while v < n:
        v = int(math.ceil(v * 2**0.25 / step) * step)
    return v


def bucketed(sz: Sizes) -> Sizes:
    return Sizes(capacity=bucket(sz.capacity, 1024), grid=tuple(bucket(g, 16) for g in sz.grid),
                 n_objects=bucket(sz.n_objects, 4, step=4), worlds=1 << (sz.worlds - 1).bit_length())
