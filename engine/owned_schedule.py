"""The CPU substep's loops with each pool thread owning a run of slabs (one world, several threads).

With the pool's usual schedule a loop's tasks go to whichever thread is free, so a particle scattered by
one core in P2G is gathered by the other in G2P, and its lines, and those of the grid nodes around it, move
between the two cores' caches twice a substep. Here each of the pool's T threads (pinned to a core of its
own: engine.cpu_pool) owns a contiguous run of slabs holding about 1/T of the particles, planned once per
substep from the binning's slab counts, and works on the same particles and nodes in every loop: P2G's
two colours (its slabs of each colour), the grid update (the node rows of its slabs) and G2P (its
particles, in slab order, in blocks). A thread done with its own work takes what the others have not begun
(per slab, or per block of particles), so a slow or late thread holds no loop up. Which thread does a slab
or a block changes nothing in the sums: each slab is scattered serially in its order and the colours one
after the other, as with the usual schedule, so the results are the same to the bit.

Each loop runs `n_threads` tasks; a task asks which pool thread runs it (`ti.global_thread_idx`) and
starts with that thread's run. Claims carry the substep's generation number, so nothing is reset between
substeps.
"""

import taichi as ti

from .substep import G2P_BLOCK

MAX_THREADS = 64


class OwnedSchedule:
    """Fields and loops of the owned schedule of solver `s` (one world) on its scatter `sc`."""

    def __init__(self, s, sc, threads: int):
        self.s, self.sc = s, sc
        self.n_threads = ti.field(ti.i32, ())
        self.n_threads[None] = max(1, min(int(threads), MAX_THREADS))
        self.gen = ti.field(ti.i32, ())  # the substep's generation number: claims of older ones are void
        self.split = ti.field(ti.i32, MAX_THREADS + 1)  # thread q owns slabs [split[q], split[q + 1])
        self.claim = ti.field(ti.i32, (3, sc.n_slabs))  # per slab: P2G colour 0, colour 1, grid update
        self.cursor = ti.field(ti.i32, MAX_THREADS)  # each run's next particle (slab order) in G2P

    def funcs(self):
        """ti.funcs of the substep: plan() (serial, before P2G), and for the loops: me() (the task's own run),
        slabs(q, color) (run q's slabs of a colour, from the first, in steps of `step(color)`),
        claim(phase, sl) (True for the one task that takes slab sl in that phase), take(q) (the next block
        of run q's particles, slab-order positions [j0, j0 + G2P_BLOCK) up to run_end(q))."""
        n_threads, gen, split, claim_f, cursor = self.n_threads, self.gen, self.split, self.claim, self.cursor
        slab_start, n_slabs = self.sc.slab_start, self.sc.n_slabs

        @ti.func
        def plan():
            """Runs of slabs with about 1/T of the particles each; a new generation."""
            ti.loop_config(serialize=True)
            for _ in range(1):
                T = n_threads[None]
                gen[None] += 1
                total = slab_start[0, n_slabs]
                split[0] = 0
                sl = 0
                for q in range(1, T):
                    while sl < n_slabs:
                        if slab_start[0, sl + 1] * T > q * total:
                            break
                        sl += 1
                    split[q] = sl
                split[T] = n_slabs
                for q in range(T):
                    cursor[q] = slab_start[0, split[q]]

        @ti.func
        def me():
            return ti.global_thread_idx() % n_threads[None]

        @ti.func
        def slabs(q, color: ti.template()):
            first = split[q]
            if ti.static(color >= 0):
                first += (first + color) % 2
            return first, split[q + 1]

        @ti.func
        def claim(phase: ti.template(), sl):
            return ti.atomic_max(claim_f[phase, sl], gen[None]) < gen[None]

        @ti.func
        def take(q):
            return ti.atomic_add(cursor[q], G2P_BLOCK)

        @ti.func
        def run_end(q):
            return slab_start[0, split[q + 1]]

        return plan, me, slabs, claim, take, run_end
