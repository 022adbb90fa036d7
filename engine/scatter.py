"""The CPU scatter schedule: particles binned on the device into slabs (engine.slabs: `width` grid nodes along
the axis of largest extent in 2D, columns across the two widest in 3D); slabs of one colour never write the
same grid node, so P2G scatters the slabs of a colour in parallel, each slab serially by one thread, without
atomics.

Binning moves the particles themselves: every per-particle field is permuted into slab order, so a slab's
particles lie next to each other in memory and P2G, G2P and the frame pass read the pool in sequence
(900,000 particles in random order read a ~100 MB pool at random: 1.6x slower), and on several threads
each thread writes the cache lines of its own particles only. Each slot's `pid` is the particle's own
index, by which everything outside the engine knows it (engine.readout, the checks). A world under
`reorder_min` particles (a field: a test can raise it) keeps its slots, and P2G reads them through the
slab-sorted index list `order`.

`Scatter(solver)` holds the binning fields; `build(stencil_base, p2g_particle, particle_state)` compiles
the re-binning kernel and returns the coloured P2G loop. Particles not yet binned (emitted since) are
scattered with atomic adds; that loop is compiled only for scenes with emitters. With one thread the slabs
run in one serial loop in the order of the colours, so P2G is compiled once rather than once per colour.
"""


import taichi as ti

from . import runtime
from .owned_rebin import OwnedRebin
from .owned_schedule import OwnedSchedule
from .slabs import Slabs

__all__ = ["REBIN_BLOCK", "REORDER_MIN", "Scatter", "scratch_rounds"]

REBIN_BLOCK = 256  # particles per task of the extent's pass


def scratch_rounds(pairs: list) -> list[list[int]]:
    """The (field, scratch) pairs in rounds that use each scratch at most once: a round's fields move in one
    gather loop and one copy back (a pair of loops per field cost a pool round trip each, 28 a re-binning)."""
    rounds: list[list[int]] = []
    for q, (_, scratch) in enumerate(pairs):
        free = next((r for r in rounds if all(pairs[k][1] is not scratch for k in r)), None)
        if free is None:
            rounds.append(free := [])
        free.append(q)
    return rounds

# Particles are moved into slab order from this many on: every pool. Measured (tenth session, quiet 2-core
# machine, same runs against 131,072): 2 threads +4-5 % on mpm128's random pools (mixed, water) and mpm3d,
# 1 thread +1-2 %; the block drop and the ball into target (5,771 and 50,804 particles) 0.99-1.00x, the
# cost curve's lattice blocks 1.00-1.05x, at 1 and 2 threads (the eighth session's 0.89x for the small ball
# is gone).
REORDER_MIN = 0


class Scatter:
    """Slab fields of one solver and the kernels that fill and use them."""

    def __init__(self, s):
        self.s = s
        W, cap = s.worlds, s.worlds * s.stride
        self.slabs = Slabs(s.st.dim, s.st.stencil, max(s.sz.grid))
        self.width, self.n_slabs = self.slabs.width, self.slabs.n
        self.order = ti.field(ti.i32, cap)  # each world's pool slots sorted by slab (the identity once moved)
        self.key = ti.field(ti.i32, cap)  # each particle's slab while binning
        self.slab_start = ti.field(ti.i32, (W, self.n_slabs + 1))
        self.cursor = ti.field(ti.i32, (W, self.n_slabs))
        self.n_binned = ti.field(ti.i32, W)
        self.reorder_min = ti.field(ti.i32, ())  # REORDER_MIN, in a field: a test can lower it, nothing recompiles
        self.reorder_min[None] = REORDER_MIN
        self.extent = ti.Vector.field(s.st.dim, float, (W, 2))  # each world's lowest and highest position
        self.axis = ti.Vector.field(self.slabs.axes, ti.i32, W)  # each world's slab axes, the widest first
        self.cut = ti.field(ti.i32, ())  # 3D: columns (1) or slabs along the widest axis only (0); a field:
        self.cut[None] = 1  # a benchmark switches it in one process, nothing recompiles
        # one world on several pinned threads: one loop, each thread on its own slabs (engine.owned_schedule;
        # emitted particles join the slabs later; image walls' folds in that loop doubled its compile time,
        # 9.6 -> 19.7 s; unpinned threads keep the pool's schedule, which sleeps where this one waits busily)
        owned = (W == 1 and not s.serial and not s.st.emitters and not s.st.wall_images
                 and bool(runtime.ensure_pinned()))
        self.owned = OwnedSchedule(s, self, runtime.info()["threads"]) if owned else None

    def _scratch(self, fields) -> list:
        """(field, a scratch field of its type and shape) for each per-particle field to permute."""
        cap, made, pairs = self.s.worlds * self.s.stride, {}, []
        for f in fields:
            if isinstance(f, ti.MatrixField):
                key = (f.dtype, f.n, f.m, f.ndim)
                if key not in made:
                    made[key] = (ti.Matrix.field(f.n, f.m, f.dtype, cap) if f.ndim == 2
                                 else ti.Vector.field(f.n, f.dtype, cap))
            else:
                key = (f.dtype,)
                made.setdefault(key, ti.field(f.dtype, cap))
            pairs.append((f, made[key]))
        return pairs

    def build(self, stencil_base, p2g_particle, particle_state):  # noqa: C901 - binning and the scatter
        """Compile `self.rebin` (a kernel of the selected worlds: rows [selected] per world) and return the
        coloured P2G loop, a ti.func(io) of the substep's per-world rows; `particle_state` lists every
        per-particle field the binning moves."""
        s, dim = self.s, self.s.st.dim
        serial = s.serial  # engine.runtime.serial_loops
        pairs = self._scratch(particle_state)
        rounds = scratch_rounds(pairs)
        x, n_active, max_c, sel, dxf = s.x, s.n_active, s.max_c, s.sel, s.dx
        extent, reorder_min, axis_of, cut = self.extent, self.reorder_min, self.axis, self.cut
        order, key, slab_start, cursor, n_binned, n_slabs = (self.order, self.key, self.slab_start, self.cursor,
                                                              self.n_binned, self.n_slabs)
        slabs = self.slabs

        @ti.kernel
        def rebin(io: ti.types.ndarray()):
            """Sort each selected world's active particles into slabs along the axes of its largest extent
            (stable: within a slab by pool slot), and move them there, so the binning, and with it the order
            of the scatter's sums, is deterministic."""
            sel.select(io)
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                extent[w, 0] = ti.Vector([1e30] * dim)
                extent[w, 1] = ti.Vector([-1e30] * dim)
            n, nb = sel.most[None], sel.blocks(REBIN_BLOCK)
            ti.loop_config(block_dim=1, serialize=serial)  # the extent: one atomic per block of particles
            for i in range(sel.span(nb)):  # (one per particle made the threads trade its line every particle)
                w, b = sel.item(i, nb)
                lo, hi = ti.Vector([1e30] * dim), ti.Vector([-1e30] * dim)
                p0 = sel.start(w)
                for p in range(p0 + b * REBIN_BLOCK, p0 + ti.min(n_active[w], (b + 1) * REBIN_BLOCK)):
                    lo, hi = ti.min(lo, x[p]), ti.max(hi, x[p])
                ti.atomic_min(extent[w, 0], lo)
                ti.atomic_max(extent[w, 1], hi)
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                axis_of[w] = slabs.widest(extent[w, 1] - extent[w, 0], cut[None])
            ti.loop_config(serialize=serial)
            for i in range(sel.span(n)):  # each particle's slab
                w, j = sel.item(i, n)
                if j < n_active[w]:
                    p = sel.start(w) + j
                    base, fx = stencil_base(w, x[p])
                    key[p] = slabs.index(base, axis_of[w])
            ti.loop_config(serialize=True)  # counted, summed and ordered serially (atomic counts contend)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                p0 = sel.start(w)
                for sl in range(n_slabs):
                    cursor[w, sl] = 0
                for j in range(n_active[w]):
                    cursor[w, key[p0 + j]] += 1
                slab_start[w, 0] = 0
                for sl in range(n_slabs):
                    slab_start[w, sl + 1] = slab_start[w, sl] + cursor[w, sl]
                    cursor[w, sl] = slab_start[w, sl]
                for j in range(n_active[w]):
                    p = p0 + j
                    sl = key[p]
                    order[p0 + cursor[w, sl]] = p
                    cursor[w, sl] += 1
            for r in ti.static(range(len(rounds))):  # every per-particle field into slab order, in rounds of
                ti.loop_config(serialize=serial)  # fields with scratches of their own: a gather and a copy back
                for i in range(sel.span(n)):  # (worlds under reorder_min move nothing: j < 0 below)
                    w, j = sel.item(i, n)
                    if j < ti.select(n_active[w] >= reorder_min[None], n_active[w], 0):
                        p = sel.start(w) + j
                        for q in ti.static(rounds[r]):
                            pairs[q][1][p] = pairs[q][0][order[p]]
                ti.loop_config(serialize=serial)
                for i in range(sel.span(n)):
                    w, j = sel.item(i, n)
                    if j < ti.select(n_active[w] >= reorder_min[None], n_active[w], 0):
                        p = sel.start(w) + j
                        for q in ti.static(rounds[r]):
                            pairs[q][0][p] = pairs[q][1][p]
                        if ti.static(r == len(rounds) - 1):
                            order[p] = p  # moved: slot j is the j-th of the slab order
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                n_binned[w] = n_active[w]

        self.rebin = OwnedRebin(self).build(stencil_base, pairs, rounds) if self.owned is not None else rebin
        majors, minor = slabs.per_axis // 2, slabs.minor

        @ti.func
        def p2g_slab(w, sl, io: ti.template()):
            """P2G of slab sl of world w, serially, in slab order."""
            dt, dx = io[w, 1], dxf[w]
            D_inv = s.d_inv[w]
            c2 = 0.0  # the slab's largest squared wave speed: one atomic per slab, not per particle
            for j in range(slab_start[w, sl], slab_start[w, sl + 1]):
                c2 = ti.max(c2, p2g_particle(order[sel.start(w) + j], dt, dx, D_inv, False))
            ti.atomic_max(max_c[w], c2)

        self.p2g_slab = p2g_slab  # (engine.owned_schedule runs the slabs itself)

        @ti.func
        def p2g_colored(io: ti.template()):
            if ti.static(serial):  # one thread: the slabs in the colours' order, in one loop
                ti.loop_config(serialize=True)  # (the same sums to the bit; P2G compiled once, not per colour)
                for i in range(sel.span(n_slabs)):
                    w, q = sel.item(i, n_slabs)
                    p2g_slab(w, slabs.colour_order(q), io)
            else:  # the major digit's two colours in turn, a task a major slab: its tiles in colour order
                for color in ti.static(range(2)):  # (the colours' order of sums: engine.slabs)
                    ti.loop_config(block_dim=1)
                    for i in range(sel.span(majors)):
                        w, k = sel.item(i, majors)
                        for m in range(minor):
                            p2g_slab(w, (2 * k + color) * minor + slabs.minor_order(m), io)

        return p2g_colored
