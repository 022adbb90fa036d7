"""How the worlds of one solver share its fields (engine.batch steps many worlds in the same launches).

World w owns the pool slots [w * stride, w * stride + stride): its particles, in the order they have when it
runs alone. The stride is a whole number of DIAG_BLOCK slots, so every fixed block of the per-frame sums lies
in one world and sums the same particles in the same order as alone. Grid fields carry the world as their
first index (grid_v[w, i, j]); every per-world setting (dx, walls, gravity, counts, the touched box, maxima)
is a field of one row per world. With one world all of it folds away at compile time.

`Worlds(solver)` holds the per-launch selection of worlds: the kernels loop over the selected (active)
worlds only, each loop spanning (selected worlds) x (items of the largest of them), so worlds that wait
cost nothing but their skipped items.
"""

import math

import numpy as np
import taichi as ti

from .diagnostics import DIAG_BLOCK, N_CHECK


def world_stride(capacity: int, worlds: int) -> int:
    """Pool slots per world: the capacity itself for one world, else rounded up to whole DIAG_BLOCKs."""
    return capacity if worlds == 1 else -(-capacity // DIAG_BLOCK) * DIAG_BLOCK


class Worlds:
    """The selection of worlds a launch works on, and the functions that map loop items to worlds."""

    def __init__(self, s):
        W = s.sz.worlds
        self.stride = stride = world_stride(s.sz.capacity, W)
        self.selected = ti.field(ti.i32, W)  # the worlds this launch works on, in world order
        self.n_selected = ti.field(ti.i32, ())
        self.most = ti.field(ti.i32, ())  # particles of the largest selected world
        n_active = s.n_active
        selected, n_selected, most = self.selected, self.n_selected, self.most
        single = W == 1

        @ti.func
        def world_of(p):
            """The world of pool slot p."""
            w = 0
            if ti.static(not single):
                w = p // stride
            return w

        @ti.func
        def start(w):
            """The first pool slot of world w."""
            return w * stride

        @ti.func
        def select(io: ti.template()):
            """Select the worlds w with io[w, 0] != 0 (a launch's per-world arguments: one row per world)."""
            if ti.static(single):
                selected[0] = 0
                n_selected[None] = ti.select(io[0, 0] != 0, 1, 0)
                most[None] = n_active[0]
            else:
                k, m = 0, 0
                ti.loop_config(serialize=True)
                for w in range(W):
                    if io[w, 0] != 0:
                        selected[k] = w
                        k += 1
                        m = ti.max(m, n_active[w])
                n_selected[None] = k
                most[None] = m

        @ti.func
        def span(per):
            """Loop items of the selected worlds with `per` items each: for i in range(span(per))."""
            return n_selected[None] * per

        @ti.func
        def item(i, per):
            """(world, its item) of loop item i of range(span(per))."""
            w, j = 0, i
            if ti.static(not single):
                w, j = selected[i // per], i % per
            return w, j

        @ti.func
        def blocks(size):
            """Blocks of `size` particles of the largest selected world."""
            return (most[None] + size - 1) // size

        self.world_of, self.start, self.select, self.span, self.item, self.blocks = (
            world_of, start, select, span, item, blocks)


SUBSTEP_IO = 5  # the substep's row per world: selected, dt, then the squared maxima it writes back
FRAME_IO = 7  # frame_end's row per world: selected, j_lo, j_hi, speed2, e_base, e_near, need_worst


class WorldArgs:
    """Host arrays of per-world kernel arguments (one row per world of the solver; column 0 selects the
    world): `step` (substep), `rebin`, `check` (run_checks: selected, j_lo, j_hi, then the check vector
    written back), `frame` (frame_end) and `diagnostics` (frame_end with every check off). `world`: the one
    world selected from the start (None: none, as engine.batch selects per launch)."""

    def __init__(self, worlds: int, world: int | None, fdt, j_range: tuple[float, float] = (0.0, 0.0)):
        self.step = np.zeros((worlds, SUBSTEP_IO), fdt)
        self.rebin = np.zeros((worlds, 1), np.int32)
        self.check = np.zeros((worlds, 3 + N_CHECK), fdt)
        self.frame = np.zeros((worlds, FRAME_IO), np.float64)
        self.diagnostics = np.zeros((worlds, FRAME_IO), np.float64)
        self.diagnostics[:, 1:] = (-math.inf, math.inf, math.inf, 0.0, math.inf, 0)
        if world is not None:
            for a in (self.step, self.rebin, self.check, self.frame, self.diagnostics):
                a[world, 0] = 1
            self.set_j_range(world, j_range)

    def set_j_range(self, world: int, j_range: tuple[float, float]) -> None:
        self.check[world, 1:3] = self.frame[world, 1:3] = j_range

    def select(self, worlds, *arrays: np.ndarray) -> None:
        """Select exactly `worlds` in each of `arrays`."""
        for a in arrays:
            a[:, 0] = 0
            a[list(worlds), 0] = 1
