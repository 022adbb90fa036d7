"""The CPU substeps of one world on several threads: one parallel loop a launch, each thread on its own slabs.

Two costs kept the second core from paying off on substeps of a millisecond or less (measured on the
2-core machine, mpm128's 9,000 particles; `benchmarks/throughput.py`):

- Every parallel loop is a round trip through Taichi's thread pool: the calling thread wakes the pool
  threads and sleeps until the last one wakes it back, about 40 us a loop on this virtual machine, and a
  substep had four or more (P2G's two colours, the grid update, G2P): 0.2 ms of a 0.85 ms substep.
- Tasks went to whichever thread was free, so a particle scattered by one core in P2G was gathered by the
  other in G2P, and its cache lines, and those of the grid nodes around it, moved between the cores.

Here a launch runs several substeps (until engine.device_clock ends it: a re-binning or a check due, t_end) as
one parallel loop of T tasks, one per pool thread (pinned to a core of its own: engine.cpu_pool). Each thread
owns a contiguous run of slabs holding about 1/T of the particles (planned each substep from the binning's
slab counts) and works on its own particles and nodes in every phase: (the stress pass: its particles, in
blocks), P2G's colours (its slabs of each: two in 2D, four in 3D's columns, engine.slabs), the grid update
(the node rows of its slabs), G2P (its particles, in slab order, in blocks). Slabs with nothing to do in a
phase (no particles, no nodes of the box) are counted done, and marked claimed, before it begins. (Image walls
and emitters keep the pool's schedule: their folds in this loop doubled its compile time.) A thread done with
its own work takes what the others have not begun (a slab, or a block of particles), so a late or slow thread
holds no phase up; a thread that finds a phase's work all taken waits until all of it is done (a count of
finished units since the launch began), then goes on to the next. What is serial between two phases (the
stress pass's fold of the box) or two substeps (the maxima, the clock, the next substep's box and runs) is
done by the first thread there while the others wait for it. A thread that never comes (a kernel compiled
where the pool was smaller) leaves its work to the others: nothing waits for a thread, only for work or a
section that a running thread holds.

Between substeps the threads wait busily inside the loop rather than in the pool: on a virtual machine
that halts an idle vCPU at once (cpuidle haltpoll with no poll time), one launch per substep woke each
pool thread from a halt every substep; 16 substeps a launch against one, alternating in one process at
2 threads, ran 3-38 % faster on the throughput rows (benchmarks/substeps_per_launch.py, docs/benchmarks.md).

Which thread does a slab or a block changes nothing in the sums: each slab is scattered serially in its
order and the colours one after the other, as with the pool's own schedule, so the results are the same to
the bit. Claims carry the substep's generation number, so nothing is cleared between substeps, and a thread
still in an older substep (it read the generation, then was held up) claims nothing of a newer one: every
slab of every phase is claimed or, with nothing to do, marked in every generation.
"""

import taichi as ti

from .substep import G2P_BLOCK

MAX_THREADS = 64
LINE = 16  # i32 per cache line: each counter and claim on a line of its own (no false sharing)
COLOURS = 4  # P2G's colours at most (engine.slabs: 2 in 2D, 4 in 3D), phases 0 to 3
UPDATE = COLOURS  # the phases with slab claims: P2G's colours, then the grid update
STRESS, G2P = UPDATE + 1, UPDATE + 2  # the phases over blocks of particles: the stress pass (3D), G2P
N_PHASES = G2P + 1
FOLD, BETWEEN = N_PHASES, N_PHASES + 1  # the other waits counted in `idle`: the stress pass's fold, between
IDLE = (*(f"p2g_colour_{c}" for c in range(COLOURS)), "grid_update", "stress_pass", "g2p", "stress_fold",
        "between_substeps")


class OwnedSchedule:
    """Fields of the owned schedule of solver `s` (one world) on its scatter `sc`."""

    def __init__(self, s, sc, threads: int):
        self.s, self.sc = s, sc
        self.n_threads = ti.field(ti.i32, ())
        self.n_threads[None] = max(1, min(int(threads), MAX_THREADS))
        self.gen = ti.field(ti.i32, ())  # the substep's generation number: claims of older ones are void
        self.gen0 = ti.field(ti.i32, ())  # the generation before the launch's first substep
        self.halt = ti.field(ti.i32, ())  # set when the launch's last substep is done
        self.split = ti.field(ti.i32, MAX_THREADS + 1)  # thread q owns slabs [split[q], split[q + 1])
        self.claim = ti.field(ti.i32, (UPDATE + 1, sc.n_slabs, LINE))
        n_blocks = (s.stride + G2P_BLOCK - 1) // G2P_BLOCK
        self.block_claim = ti.field(ti.i32, (2, n_blocks))  # the stress pass's and G2P's blocks
        self.total = ti.field(ti.i32, (N_PHASES, LINE))  # units done per phase since the launch began
        self.section = ti.field(ti.i32, (2, LINE))  # the one-thread sections' claims: stress fold, between
        self.published = ti.field(ti.i32, LINE)  # the last generation whose stress fold is done
        # polls each thread spent waiting, per phase (IDLE: P2G's colours, update, stress, G2P, the stress
        # fold, between substeps), a line per thread: where the second thread is lost (benchmarks/thread_idle.py)
        self.idle = ti.field(ti.i64, (MAX_THREADS, LINE))
        # each thread's slots, a line of them its own (atomics on one shared line made the cores trade it every
        # block: water 8 % at 2 threads): peak [q, 0..2] = G2P's largest squared speed and squared velocity
        # gradient, the stress pass's largest squared wave speed; reach [q, 0..3] = the boxes (lo, hi) that G2P's
        # new positions and the stress pass's particles reach. The substep folds them into the world's.
        self.peak = ti.field(float, (MAX_THREADS, LINE))
        self.reach = ti.Vector.field(s.st.dim, ti.i32, (MAX_THREADS, LINE))

    def build(self, p2g_slab, update_node, g2p_block, stress_block, fold_stress, between):
        """run(io, clock): the one parallel loop of a launch of substeps (engine.substep's `many`), each
        substep in phases: with the stress pass stress_block(j0, j1, io, mine) over blocks of slab-order
        positions and fold_stress() once; P2G's colours with p2g_slab(w, sl, io); the grid update
        update_node(w, node, dt) over the box; g2p_block(j0, j1, io, mine) over blocks (mine: the thread's
        slot in peak and reach); then between(io, clock) once: True when another substep follows (its
        prologue done), False to end the launch. start() (serial, before the loop) begins the launch; the
        caller then runs the first substep's prologue and calls publish()."""
        s, sc = self.s, self.sc
        n_threads, gen, split, claim_f = self.n_threads, self.gen, self.split, self.claim
        total, block_claim, section, published, halt, gen0 = (self.total, self.block_claim, self.section,
                                                              self.published, self.halt, self.gen0)
        slab_start, n_slabs, slabs, axis_of, box, sel = sc.slab_start, sc.n_slabs, sc.slabs, sc.axis, s.box, s.sel
        n_active = s.n_active
        dim = s.st.dim
        n_colours, per_colour = slabs.n_colours, slabs.per_colour
        assert n_colours <= COLOURS
        B = G2P_BLOCK
        with_stress = stress_block is not None

        @ti.func
        def has_particles(sl) -> ti.i32:
            return slab_start[0, sl] < slab_start[0, sl + 1]

        @ti.func
        def has_nodes(sl) -> ti.i32:
            r0, r1 = slabs.rows(sl, axis_of[0], box[0, 0], box[0, 1])
            return (r0 < r1).all()

        @ti.func
        def skip_empty(update: ti.template(), g):
            """Count generation g's slabs with nothing to do (P2G's without particles, or the grid update's
            without nodes of the box) as done, each in its phase, before any thread can begin the phase
            (serial: in a prologue or, for the grid update with the stress pass, its fold): no thread claims
            them (4 colours of columns scan many empty slabs in 3D). Each is marked claimed in g, so that
            every slab of every phase is claimed or marked in every generation: a thread still in an older
            one then takes nothing, even a slab that the new box or runs have given work (unmarked, one
            held up in the grid update would update, into the next substep's grid, the nodes the box had
            gained)."""
            skipped = 0
            for sl in range(n_slabs):
                if ti.static(update):
                    if not has_nodes(sl):
                        ti.atomic_max(claim_f[UPDATE, sl, 0], g)
                        skipped += 1
                elif not has_particles(sl):
                    c = slabs.colour(sl)
                    ti.atomic_max(claim_f[c, sl, 0], g)
                    ti.atomic_add(total[c, 0], 1)
            if ti.static(update):
                ti.atomic_add(total[UPDATE, 0], skipped)

        @ti.func
        def plan():
            """Runs of slabs with about 1/T of the particles each, and the empty slabs counted done (serial:
            in a prologue, the box set)."""
            g = gen[None] + 1  # the generation that publish() or between's caller is about to begin
            skip_empty(False, g)
            if ti.static(not with_stress):  # (the stress pass finds the box, then counts them)
                skip_empty(True, g)
            T = n_threads[None]
            total_n = slab_start[0, n_slabs]
            split[0] = 0
            sl = 0
            for q in range(1, T):
                while sl < n_slabs:
                    if slab_start[0, sl + 1] * T > q * total_n:
                        break
                    sl += 1
                split[q] = sl
            split[T] = n_slabs

        @ti.func
        def start():
            """A new launch: its first generation follows the last one's; the phases' counts from zero."""
            gen0[None] = gen[None]
            halt[None] = 0
            for ph in ti.static(range(N_PHASES)):
                total[ph, 0] = 0

        @ti.func
        def publish():
            ti.atomic_add(gen[None], 1)

        idle = self.idle

        @ti.func
        def wait(mine, phase, target):
            polls = ti.i64(0)
            while ti.atomic_add(total[phase, 0], 0) < target:  # an atomic read: every thread's writes are seen
                polls += 1
            idle[mine, phase] += polls  # the thread's own line (a larger pool shares: still each its own cell)

        @ti.func
        def claimed(phase, sl, g) -> ti.i32:
            """Slab sl's work of `phase` in generation g taken by the caller (a thread still in an older
            generation takes nothing: its g is below the claims)."""
            return ti.atomic_max(claim_f[phase, sl, 0], g) < g

        @ti.func
        def slab_rows(sl, body: ti.template(), dt):
            """body(0, node, dt) for the box's nodes in slab sl's rows."""
            r0, r1 = slabs.rows(sl, axis_of[0], box[0, 0], box[0, 1])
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
        def slab_phase(mine, phase, g, io: ti.template(), dt, update: ti.template()):
            """P2G's slabs of one colour (the phase) or, with `update`, the grid update's (every slab), each
            thread its own run first, then the others' unclaimed slabs."""
            T = n_threads[None]
            for k in range(T):
                q = (mine + k) % T
                for sl in range(split[q], split[q + 1]):  # (nested ifs: Taichi's `and` does not short-circuit)
                    if ti.static(update):
                        if has_nodes(sl):
                            if claimed(phase, sl, g):
                                slab_rows(sl, update_node, dt)
                                ti.atomic_add(total[phase, 0], 1)
                    elif slabs.colour(sl) == phase:
                        if has_particles(sl):
                            if claimed(phase, sl, g):
                                p2g_slab(0, sl, io)
                                ti.atomic_add(total[phase, 0], 1)

        @ti.func
        def block_phase(mine, which: ti.template(), g, body: ti.template(), io: ti.template()):
            """body(j0, j1, io, mine) over blocks of B slab-order positions: the blocks starting in the thread's
            run forwards, then the others' backwards from their end (so a helper meets the owner midway)."""
            T = n_threads[None]
            n = n_active[0]
            for k in range(T):
                q = (mine + k) % T
                b0 = (slab_start[0, split[q]] + B - 1) // B
                b1 = (slab_start[0, split[q + 1]] + B - 1) // B
                for i in range(b1 - b0):
                    b = ti.select(k == 0, b0 + i, b1 - 1 - i)
                    if ti.atomic_max(block_claim[which, b], g) < g:
                        j0 = b * B
                        j1 = ti.min(j0 + B, n)
                        body(j0, j1, io, mine)
                        ti.atomic_add(total[STRESS + which, 0], j1 - j0)

        @ti.func
        def once(which, g) -> ti.i32:
            """Whether the caller does section `which` (0: the stress pass's fold, 1: between substeps) of
            generation g: the first thread there."""
            return ti.atomic_max(section[which, 0], g) < g

        @ti.func
        def run(io: ti.template(), clock: ti.template()):
            T = n_threads[None]
            ti.loop_config(block_dim=1)
            for task in range(T * sel.n_selected[None]):
                mine = ti.global_thread_idx() % T
                while True:
                    g = ti.atomic_add(gen[None], 0)
                    if ti.atomic_add(halt[None], 0) != 0:
                        break
                    k = g - gen0[None]  # the launch's k-th substep: each phase's count reaches k times its units
                    n = n_active[0]
                    if ti.static(with_stress):
                        block_phase(mine, 0, g, stress_block, io)
                        wait(mine, STRESS, k * n)
                        if once(0, g):
                            fold_stress()
                            skip_empty(True, g)
                            ti.atomic_max(published[0], g)
                        polls = ti.i64(0)
                        while ti.atomic_add(published[0], 0) < g:
                            polls += 1
                        idle[mine, FOLD] += polls
                    dt = io[0, 1]
                    for color in range(n_colours):  # a loop, not unrolled: P2G (the kernel's bulk) compiled once
                        slab_phase(mine, color, g, io, dt, False)
                        wait(mine, color, k * per_colour)
                    slab_phase(mine, UPDATE, g, io, dt, True)
                    wait(mine, UPDATE, k * n_slabs)
                    block_phase(mine, 1, g, g2p_block, io)
                    wait(mine, G2P, k * n)
                    if once(1, g):
                        if between(io, clock):
                            ti.atomic_add(gen[None], 1)
                        else:
                            ti.atomic_add(halt[None], 1)
                    polls = ti.i64(0)
                    while ti.atomic_add(gen[None], 0) == g and ti.atomic_add(halt[None], 0) == 0:
                        polls += 1
                    idle[mine, BETWEEN] += polls

        return plan, start, publish, run
