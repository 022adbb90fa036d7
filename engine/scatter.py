"""The CPU scatter schedule: particles binned on the device into slabs of SLAB_WIDTH grid nodes along the
axis of largest extent; slabs of one parity never write the same grid node, so P2G scatters every other
slab in parallel, each slab serially by one thread, without atomics.

From REORDER_MIN particles on, binning moves the particles themselves: every per-particle field is
permuted into slab order, so a slab's particles lie next to each other in memory and P2G, G2P and the
frame pass read the pool in sequence (900,000 particles in random order read a ~100 MB pool at random:
1.6x slower). Each slot's `pid` is the particle's own index, by which everything outside the engine knows
it (engine.readout, the checks). Below it the slots keep their particles and P2G reads them through the
slab-sorted index list `order`.

`Scatter(solver)` holds the binning fields; `build(stencil_base, p2g_particle, particle_state)` compiles
the re-binning kernel and returns the coloured P2G loop. Particles not yet binned (emitted since) are
scattered with atomic adds.
"""


import taichi as ti

SLAB_WIDTH = 8  # grid nodes per slab of the colored (lock-free) scatter
# Particles are moved into slab order only from this many on: below it the pool stays in the caches and the
# move costs more than it saves (ball into target, 5,771 / 50,804 particles: 0.89 / 0.94x with it; 900,000
# particles: 1.6-1.9x; the lattice block of the cost curve broke even between 1e5 and 3e5).
REORDER_MIN = 131072


def slab_budget(stencil: int) -> int:
    """Cells a particle may travel after binning before slabs of one colour could write the same node."""
    return (SLAB_WIDTH - stencil + 1) // 2


class Scatter:
    """Slab fields of one solver and the kernels that fill and use them."""

    def __init__(self, s):
        self.s = s
        cap = s.sz.capacity
        self.n_slabs = 2 * ((max(s.sz.grid) // SLAB_WIDTH + 3) // 2)  # even: two colours of equal count
        self.order = ti.field(ti.i32, cap)  # the pool slots sorted by slab (the identity once moved)
        self.key = ti.field(ti.i32, cap)  # each particle's slab while binning
        self.slab_start = ti.field(ti.i32, self.n_slabs + 1)
        self.cursor = ti.field(ti.i32, self.n_slabs)
        self.n_binned = ti.field(ti.i32, ())
        self.reorder_min = ti.field(ti.i32, ())  # REORDER_MIN, in a field: a test can lower it, nothing recompiles
        self.reorder_min[None] = REORDER_MIN
        self.extent = ti.Vector.field(s.st.dim, float, 2)  # lowest and highest particle position

    def _scratch(self, fields) -> list:
        """(field, a scratch field of its type and shape) for each per-particle field to permute."""
        cap, made, pairs = self.s.sz.capacity, {}, []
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

    def build(self, stencil_base, p2g_particle, particle_state):
        """Compile `self.rebin` (a kernel) and return the coloured P2G loop, a ti.func(dt, dx, D_inv);
        `particle_state` lists every per-particle field the binning moves."""
        s, dim = self.s, self.s.st.dim
        pairs = self._scratch(particle_state)
        x, n_active, max_c = s.x, s.n_active, s.max_c
        extent, reorder_min = self.extent, self.reorder_min
        order, key, slab_start, cursor, n_binned, n_slabs = (self.order, self.key, self.slab_start, self.cursor,
                                                              self.n_binned, self.n_slabs)

        @ti.kernel
        def rebin():
            """Sort the active particles into slabs along the axis of their largest extent (stable: within a
            slab by pool slot), and move them there, so the binning, and with it the order of the scatter's
            sums, is deterministic."""
            n = n_active[None]
            extent[0] = ti.Vector([1e30] * dim)
            extent[1] = ti.Vector([-1e30] * dim)
            for p in range(n):
                ti.atomic_min(extent[0], x[p])
                ti.atomic_max(extent[1], x[p])
            span = extent[1] - extent[0]
            axis, widest = 0, span[0]
            for d in ti.static(range(1, dim)):
                if span[d] > widest:
                    axis, widest = d, span[d]
            for k in range(n_slabs):
                cursor[k] = 0
            for p in range(n):
                base, fx = stencil_base(x[p])
                k = 0
                for d in ti.static(range(dim)):
                    if d == axis:
                        k = base[d] // SLAB_WIDTH
                key[p] = k
                ti.atomic_add(cursor[k], 1)
            slab_start[0] = 0
            ti.loop_config(serialize=True)
            for k in range(n_slabs):
                slab_start[k + 1] = slab_start[k] + cursor[k]
                cursor[k] = slab_start[k]
            ti.loop_config(serialize=True)
            for p in range(n):
                k = key[p]
                order[cursor[k]] = p
                cursor[k] += 1
            n_move = ti.select(n >= reorder_min[None], n, 0)  # (a loop under an `if` would run serially)
            for q in ti.static(range(len(pairs))):  # every per-particle field into slab order
                for j in range(n_move):
                    pairs[q][1][j] = pairs[q][0][order[j]]
                for j in range(n_move):
                    pairs[q][0][j] = pairs[q][1][j]
            for j in range(n_move):  # moved: slot j is the j-th of the slab order
                order[j] = j
            n_binned[None] = n

        self.rebin = rebin

        @ti.func
        def p2g_colored(dt, dx, D_inv):
            for color in ti.static(range(2)):
                ti.loop_config(block_dim=1)
                for k in range(n_slabs // 2):  # every other slab in parallel, each slab serially
                    sl = 2 * k + color
                    c2 = 0.0  # the slab's largest squared wave speed: one atomic per slab, not per particle
                    for j in range(slab_start[sl], slab_start[sl + 1]):
                        c2 = ti.max(c2, p2g_particle(order[j], dt, dx, D_inv, False))
                    ti.atomic_max(max_c[None], c2)

        return p2g_colored
