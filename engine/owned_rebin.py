"""The re-binning of one world on the owned schedule's threads (engine.owned_schedule): one parallel loop.

engine.scatter's re-binning is six parallel loops and a serial counting sort; each loop is a round trip
through Taichi's thread pool (about 22 us on the 2-core machine), and the sort runs on one thread. At two
threads a re-binning of mpm128's 9,000 water particles took 390 us against 196 us at one thread: the
second thread made it slower.

Here it is one loop of T tasks, one per pool thread, through phases separated by waits (as the substep's
loop is). The particles are cut into CHUNKS_PER_THREAD * T chunks of consecutive pool slots; thread q owns
chunks [q * CHUNKS_PER_THREAD, (q + 1) * CHUNKS_PER_THREAD), which hold the same particles as its run of
slabs in the substep once they are in slab order, and takes the others' unclaimed chunks when it is done.
Phases, each over every chunk:

1. the chunk's lowest and highest position;
2. the axes of largest extent (every thread folds the chunks' extents itself), each particle's slab and the
   chunk's count per slab;
3. each slab's start and each chunk's first place in every slab, from the counts (every thread sums them
   itself), and the chunk's particles into `order` there: a counting sort, stable by pool slot, so `order`
   is the serial sort's to the bit;
4. the per-particle fields moved into slab order in engine.scatter's rounds (fields with scratches of their
   own share a round): each phase copies one round back from its scratches and gathers the next (the same
   chunk, so one thread does both in turn), the last one also setting `order` to the identity.

Which thread does a chunk changes no value, so the results are those of engine.scatter's kernel.
"""

import taichi as ti

from .owned_schedule import LINE, MAX_THREADS

CHUNKS_PER_THREAD = 4  # a late thread's work is taken a quarter at a time
MAX_CHUNKS = CHUNKS_PER_THREAD * MAX_THREADS


def _padded(n: int) -> int:
    return (n + LINE - 1) // LINE * LINE


class OwnedRebin:
    """Fields and kernel of the re-binning of scatter `sc` (one world) on the threads of its owned schedule."""

    def __init__(self, sc):
        self.sc, dim = sc, sc.s.st.dim
        self.gen = ti.field(ti.i32, ())
        self.lo = ti.Vector.field(dim, float, (MAX_CHUNKS, LINE))  # each chunk's extent, lines of its own
        self.hi = ti.Vector.field(dim, float, (MAX_CHUNKS, LINE))
        self.count = ti.field(ti.i32, (MAX_CHUNKS, _padded(sc.n_slabs)))  # each chunk's particles per slab
        self.place = ti.field(ti.i32, (MAX_CHUNKS, _padded(sc.n_slabs)))  # the chunk's next place per slab

    def build(self, stencil_base, pairs, rounds):
        """The kernel rebin(io) (io: engine.worlds' rebin rows) moving the fields of `pairs` (field, scratch)
        in `rounds` (engine.scatter.scratch_rounds)."""
        sc = self.sc
        s, dim, slabs, n_slabs = sc.s, sc.s.st.dim, sc.slabs, sc.n_slabs
        n_threads = sc.owned.n_threads
        x, n_active, sel = s.x, s.n_active, s.sel
        order, key, slab_start, n_binned, axis_of = sc.order, sc.key, sc.slab_start, sc.n_binned, sc.axis
        reorder_min, gen, lo_f, hi_f, count, place = (sc.reorder_min, self.gen, self.lo, self.hi, self.count,
                                                      self.place)
        n_rounds = len(rounds)
        n_phases = 3 + n_rounds + 1
        claim = ti.field(ti.i32, (n_phases, MAX_CHUNKS, LINE))
        done = ti.field(ti.i32, (n_phases, LINE))

        @ti.func
        def claimed(phase, c) -> ti.i32:
            return ti.atomic_max(claim[phase, c, 0], gen[None]) < gen[None]

        @ti.func
        def each_chunk(phase: ti.template(), mine, C, body: ti.template()):
            """body(c) for every chunk this thread claims, its own first; then wait for all C."""
            for k in range(C):
                c = (mine * CHUNKS_PER_THREAD + k) % C
                if claimed(phase, c):
                    body(c)
                    ti.atomic_add(done[phase, 0], 1)
            while ti.atomic_add(done[phase, 0], 0) < C:  # an atomic read: every thread's writes are seen
                pass

        @ti.func
        def chunk(c):
            C = n_threads[None] * CHUNKS_PER_THREAD
            n = n_active[0]
            return n * c // C, n * (c + 1) // C

        @ti.func
        def chunk_extent(c):
            j0, j1 = chunk(c)
            lo, hi = ti.Vector([1e30] * dim), ti.Vector([-1e30] * dim)
            for p in range(j0, j1):
                lo, hi = ti.min(lo, x[p]), ti.max(hi, x[p])
            lo_f[c, 0] = lo
            hi_f[c, 0] = hi

        @ti.func
        def widest_axes():
            C = n_threads[None] * CHUNKS_PER_THREAD
            lo, hi = ti.Vector([1e30] * dim), ti.Vector([-1e30] * dim)
            for c in range(C):
                lo, hi = ti.min(lo, lo_f[c, 0]), ti.max(hi, hi_f[c, 0])
            return slabs.widest(hi - lo, sc.cut[None])

        @ti.func
        def chunk_keys(c):
            axes = widest_axes()
            if c == 0:
                axis_of[0] = axes
            for sl in range(n_slabs):
                count[c, sl] = 0
            j0, j1 = chunk(c)
            for p in range(j0, j1):
                base, fx = stencil_base(0, x[p])
                k = slabs.index(base, axes)
                key[p] = k
                count[c, k] += 1

        @ti.func
        def chunk_order(c):
            C = n_threads[None] * CHUNKS_PER_THREAD
            start = 0  # the slab's first place
            for sl in range(n_slabs):
                before = 0  # the slab's particles in the chunks before c
                total = 0
                for c2 in range(C):
                    h = count[c2, sl]
                    if c2 < c:
                        before += h
                    total += h
                place[c, sl] = start + before
                if c == 0:
                    slab_start[0, sl] = start
                start += total
            if c == 0:
                slab_start[0, n_slabs] = start
            j0, j1 = chunk(c)
            for p in range(j0, j1):
                sl = key[p]
                order[place[c, sl]] = p
                place[c, sl] += 1

        def mover(r):
            @ti.func
            def move(c):
                """Round r - 1 back from its scratches, then round r gathered into them (the chunk's slots)."""
                j0, j1 = chunk(c)
                if ti.static(r > 0):
                    for p in range(j0, j1):
                        for q in ti.static(rounds[r - 1]):
                            pairs[q][0][p] = pairs[q][1][p]
                        if ti.static(r == n_rounds):
                            order[p] = p  # moved: slot j is the j-th of the slab order
                if ti.static(r < n_rounds):
                    for p in range(j0, j1):
                        for q in ti.static(rounds[r]):
                            pairs[q][1][p] = pairs[q][0][order[p]]
            return move

        movers = [mover(r) for r in range(n_rounds + 1)]

        @ti.kernel
        def rebin(io: ti.types.ndarray()):
            """engine.scatter's re-binning of world 0 (when selected), on the owned threads."""
            sel.select(io)
            ti.loop_config(serialize=True)
            for _ in range(1):
                gen[None] += 1
                for ph in ti.static(range(n_phases)):
                    done[ph, 0] = 0
            T = n_threads[None]
            ti.loop_config(block_dim=1)
            for task in range(T * sel.n_selected[None]):
                mine = ti.global_thread_idx() % T
                C = T * CHUNKS_PER_THREAD
                each_chunk(0, mine, C, chunk_extent)
                each_chunk(1, mine, C, chunk_keys)
                each_chunk(2, mine, C, chunk_order)
                if n_active[0] >= reorder_min[None]:  # (a world under reorder_min keeps its slots)
                    for r in ti.static(range(n_rounds + 1)):
                        each_chunk(3 + r, mine, C, ti.static(movers[r]))
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                n_binned[0] = n_active[0]

        return rebin
