"""The CPU substep of one world on several threads: one parallel loop, each pool thread on its own slabs.

Two costs kept the second core from paying off on substeps of a millisecond or less (measured on the
2-core machine, mpm128's 9,000 particles; `benchmarks/throughput.py`):

- Every parallel loop is a round trip through Taichi's thread pool: the calling thread wakes the pool
  threads and sleeps until the last one wakes it back, about 40 us a loop on this virtual machine, and a
  substep had four or more (P2G's two colours, the grid update, G2P): 0.2 ms of a 0.85 ms substep.
- Tasks went to whichever thread was free, so a particle scattered by one core in P2G was gathered by the
  other in G2P, and its cache lines, and those of the grid nodes around it, moved between the cores.

Here the whole scatter-update-gather runs as one parallel loop of T tasks, one per pool thread (pinned to
a core of its own: engine.cpu_pool). Each thread owns a contiguous run of slabs holding about 1/T of the
particles (planned once per substep from the binning's slab counts) and works on its own particles and
nodes in every phase: P2G's two colours (its slabs of each), the grid update (the node rows of its slabs),
G2P (its particles, in slab order, in blocks). (Image walls keep the pool's schedule: their folds in this
loop doubled its compile time.) A thread done with its own work
takes what the others have not begun (a slab, or a block of particles), so a late or slow thread holds no
phase up; a thread that finds a phase's work all taken waits until all of it is done (a counter of finished
units), then goes on to the next. A thread that never comes (a kernel compiled where the pool was smaller)
leaves its work to the others: no phase waits for a thread, only for work that a running thread holds.

Which thread does a slab or a block changes nothing in the sums: each slab is scattered serially in its
order and the colours one after the other, as with the pool's own schedule, so the results are the same to
the bit. Claims carry the substep's generation number, so nothing is cleared between substeps.
"""

import taichi as ti

from .substep import G2P_BLOCK

MAX_THREADS = 64
LINE = 16  # i32 per cache line: each counter and claim on a line of its own (no false sharing)
UPDATE = 2  # the phases with slab claims: P2G's colours 0 and 1, then the grid update


class OwnedSchedule:
    """Fields of the owned schedule of solver `s` (one world) on its scatter `sc`."""

    def __init__(self, s, sc, threads: int):
        self.s, self.sc = s, sc
        self.n_threads = ti.field(ti.i32, ())
        self.n_threads[None] = max(1, min(int(threads), MAX_THREADS))
        self.gen = ti.field(ti.i32, ())  # the substep's generation number: claims of older ones are void
        self.split = ti.field(ti.i32, MAX_THREADS + 1)  # thread q owns slabs [split[q], split[q + 1])
        n_phases = UPDATE + 1
        self.claim = ti.field(ti.i32, (n_phases, sc.n_slabs, LINE))
        self.done = ti.field(ti.i32, (n_phases, LINE))  # slabs finished per phase
        self.cursor = ti.field(ti.i32, (MAX_THREADS, LINE))  # each run's next particle (slab order) in G2P
        # each thread's slots, a line of them its own (atomics on one shared line made the cores trade it every
        # block: water 8 % at 2 threads): peak [q, 0..2] = G2P's largest squared speed and squared velocity
        # gradient, the stress pass's largest squared wave speed; reach [q, 0..3] = the boxes (lo, hi) that G2P's
        # new positions and the stress pass's particles reach. The substep folds them into the world's.
        self.peak = ti.field(float, (MAX_THREADS, LINE))
        self.reach = ti.Vector.field(s.st.dim, ti.i32, (MAX_THREADS, LINE))

    def build(self, p2g_slab, update_node, g2p_block):
        """(plan, run): ti.funcs of the substep. plan() (serial) splits the slabs into runs; run(io) is the
        one parallel loop: P2G's colours with p2g_slab(w, sl, io), the grid update update_node(w, node, dt)
        over the box, then g2p_block(j0, j1, io, mine) for blocks of slab-order positions (mine: the thread's
        slot in peak and reach)."""
        s, sc = self.s, self.sc
        n_threads, gen, split, claim_f, done, cursor = (self.n_threads, self.gen, self.split, self.claim,
                                                        self.done, self.cursor)
        slab_start, n_slabs, width, axis_of, box, sel = sc.slab_start, sc.n_slabs, sc.width, sc.axis, s.box, s.sel
        dim = s.st.dim

        @ti.func
        def plan():
            """Runs of slabs with about 1/T of the particles each; a new generation."""
            ti.loop_config(serialize=True)
            for _ in range(1):
                T = n_threads[None]
                gen[None] += 1
                for ph in ti.static(range(UPDATE + 1)):
                    done[ph, 0] = 0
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
                    cursor[q, 0] = slab_start[0, split[q]]

        @ti.func
        def claimed(phase, sl) -> ti.i32:
            return ti.atomic_max(claim_f[phase, sl, 0], gen[None]) < gen[None]

        @ti.func
        def wait(phase, total):
            while ti.atomic_add(done[phase, 0], 0) < total:  # an atomic read: every thread's writes are seen
                pass

        @ti.func
        def slab_rows(sl, body: ti.template(), dt):
            """body(0, node, dt) for the box's nodes in slab sl's rows."""
            lo, hi, axis = box[0, 0], box[0, 1], axis_of[0]
            r0, r1 = lo, hi
            for d in ti.static(range(dim)):
                if d == axis:
                    r0[d] = ti.max(lo[d], sl * width)
                    r1[d] = ti.min(hi[d], (sl + 1) * width)
            if ti.static(dim == 2):
                for i in range(r0[0], r1[0]):
                    for j in range(r0[1], r1[1]):
                        body(0, ti.Vector([i, j]), dt)
            else:
                for i in range(r0[0], r1[0]):
                    for j in range(r0[1], r1[1]):
                        for m in range(r0[2], r1[2]):
                            body(0, ti.Vector([i, j, m]), dt)

        @ti.func
        def node_phase(mine, phase: ti.template(), body: ti.template(), dt):
            T = n_threads[None]
            for k in range(T):
                q = (mine + k) % T
                sl = split[q]
                while sl < split[q + 1]:
                    if claimed(phase, sl):
                        slab_rows(sl, body, dt)
                        ti.atomic_add(done[phase, 0], 1)
                    sl += 1
            wait(phase, n_slabs)

        @ti.func
        def run(io: ti.template()):
            T = n_threads[None]
            ti.loop_config(block_dim=1)
            for task in range(T * sel.n_selected[None]):
                mine = ti.global_thread_idx() % T
                dt = io[0, 1]
                for color in range(2):  # a loop, not unrolled: P2G (the bulk of the kernel) compiled once
                    for k in range(T):
                        q = (mine + k) % T
                        sl = split[q]
                        sl += (sl + color) % 2  # the run's first slab of this colour
                        while sl < split[q + 1]:
                            if claimed(color, sl):
                                p2g_slab(0, sl, io)
                                ti.atomic_add(done[color, 0], 1)
                            sl += 2
                    wait(color, n_slabs // 2)
                node_phase(mine, UPDATE, update_node, dt)
                for k in range(T):
                    q = (mine + k) % T
                    end = slab_start[0, split[q + 1]]
                    j0 = ti.atomic_add(cursor[q, 0], G2P_BLOCK)
                    while j0 < end:
                        g2p_block(j0, ti.min(j0 + G2P_BLOCK, end), io, mine)
                        j0 = ti.atomic_add(cursor[q, 0], G2P_BLOCK)

        return plan, run
