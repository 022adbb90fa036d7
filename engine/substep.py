"""The substep kernel of one solver: the particles' stress and the grid box they touch, P2G, (image walls:
fold), grid update with walls, G2P; for every selected world (engine.worlds) with its own dt.

With `Structure.stress_pass` (3D with a costly update) the constitutive update runs in that first pass, fully
parallel, and leaves P2G only the scatter: the coloured slabs of the CPU scatter are few for a compact body
(three for a cube 17 nodes across), so work inside them is work the second thread often cannot share.
Otherwise it stays inside P2G, where it is cheaper.

The grid loops run over that box only (`stress_and_box`): the nodes of every particle's stencil, grown to the
mirrors of the wall nodes inside it with image walls, found by the G2P before (`next_box`) or, with the
stress pass, by that pass. A small body in a large box pays for its own nodes, not the box's. P2G's mass and
momentum (grid_m, grid_p) are zero everywhere between substeps: the grid update visits every node P2G can
have written, turns them into the node velocity (grid_v, the only grid G2P reads, written for every node of
the box) and sets them back to zero. So no substep clears the grid (a parallel loop fewer), and what a
node outside the box holds in grid_v is never read. With several worlds the loops span the union of their
boxes and each world works on its own.
"""


import taichi as ti

from .device_clock import K, build_clock

G2P_BLOCK = 64  # particles per G2P task on the CPU


def build_substep(s, tr, p2g_colored):  # noqa: C901 - the substep of one solver
    """The substep kernel of solver `s` from its transfer functions `tr` and the coloured P2G loop (None:
    atomic adds only). `io` holds one row per world: [selected (0/1), dt, then written back: the squared
    maxima of wave speed, particle speed and |grad v|] (a host array, read without a kernel return)."""
    dim, images, W = s.st.dim, s.st.wall_images, s.worlds
    D_inv_factor = 4.0 if s.st.kernel == "quadratic" else 3.0
    grid_n, dxf, n_active, n_binned, x, pad = s.grid_n, s.dx, s.n_active, s.n_binned, s.x, s.pad
    box, S, sel, d_inv, next_box = s.box, s.st.stencil, s.sel, s.d_inv, s.next_box
    max_c, max_v, max_gradv = s.max_c, s.max_v, s.max_gradv
    colored = p2g_colored is not None
    serial = s.serial  # on the CPU with one thread every loop runs on the calling thread (engine.runtime)
    union = ti.Vector.field(dim, ti.i32, 2)  # the union of the selected worlds' boxes
    def folding(d):
        @ti.func
        def fold(w, node, dt):
            tr.fold_node(w, node, d, dt)
        return fold

    fold = [folding(d) for d in range(dim)]  # image walls: fold onto the mirrors, one axis after the other
    owned = colored and s.scatter.owned is not None  # one world on several threads (engine.owned_schedule)
    ow_peak, ow_reach, ow_threads = ((s.scatter.owned.peak, s.scatter.owned.reach, s.scatter.owned.n_threads)
                                     if owned else (None, None, None))

    @ti.func
    def particle_box(io: ti.template(), target: ti.template(), stress: ti.template()):
        """target[w, 0] <= node < target[w, 1] for the stencils of every selected world's particles (target
        set to an empty box before); with `stress` also the constitutive update of each (the stress pass)
        and the largest squared wave speed into max_c. In blocks of particles with one atomic per block."""
        nb = sel.blocks(G2P_BLOCK)
        ti.loop_config(block_dim=1, serialize=serial)
        for i in range(sel.span(nb)):
            w, b = sel.item(i, nb)
            dt, D_inv = io[w, 1], d_inv[w]
            lo, hi = grid_n[w], ti.zero(grid_n[w])
            c2 = 0.0
            p0 = sel.start(w)
            for p in range(p0 + b * G2P_BLOCK, p0 + ti.min(n_active[w], (b + 1) * G2P_BLOCK)):
                base, fx = tr.stencil_base(w, x[p])
                lo, hi = ti.min(lo, base), ti.max(hi, base + S)
                if ti.static(stress):
                    affine, c2_ = tr.stress_particle(p, dt, D_inv)
                    c2 = ti.max(c2, c2_)
            ti.atomic_min(target[w, 0], lo)
            ti.atomic_max(target[w, 1], hi)
            if ti.static(stress):
                ti.atomic_max(max_c[w], c2)

    @ti.func
    def empty_box(target: ti.template()):
        """An empty box (grid_n, 0) in target for every selected world, to grow by atomics."""
        ti.loop_config(serialize=True)
        for k in range(sel.n_selected[None]):
            w = sel.selected[k]
            target[w, 0] = grid_n[w]
            target[w, 1] = ti.zero(grid_n[w])

    @ti.func
    def stress_and_box(io: ti.template()):
        """box[w, 0] <= node < box[w, 1]: the nodes the particles' stencils reach (with image walls also the
        mirrors of the wall nodes among them). Without the stress pass it is the box the last G2P found for
        the positions it left (`next_box`, or `find_box`'s after a load, restore or emission), so no pass
        over the particles is needed for it; with the stress pass that pass does every particle's
        constitutive update (engine.transfer.stress_particle) and the largest squared wave speed, and finds
        the box on the way. In blocks of particles with one atomic per block."""
        ti.loop_config(serialize=True)
        for k in range(sel.n_selected[None]):
            w = sel.selected[k]
            if ti.static(s.st.stress_pass):
                box[w, 0] = grid_n[w]
                box[w, 1] = ti.zero(grid_n[w])
            else:
                box[w, 0] = next_box[w, 0]
                box[w, 1] = next_box[w, 1]
            max_c[w] = 0.0
            d_inv[w] = D_inv_factor / (dxf[w] * dxf[w])
        if ti.static(s.st.stress_pass):
            particle_box(io, box, True)
        ti.loop_config(serialize=True)
        for k in range(sel.n_selected[None]):
            w = sel.selected[k]
            if ti.static(images):  # a wall node's mirror lies as far inside the face as the node beyond it
                lo, hi = box[w, 0], box[w, 1]
                for d in ti.static(range(dim)):
                    lo_face, hi_face = pad[w], grid_n[w][d] - 2 - pad[w]
                    if lo[d] < lo_face:
                        hi[d] = ti.max(hi[d], 2 * lo_face - lo[d] + 1)
                    if hi[d] - 1 > hi_face:
                        lo[d] = ti.min(lo[d], 2 * hi_face - (hi[d] - 1))
                box[w, 0] = ti.max(lo, 0)
                box[w, 1] = ti.min(hi, grid_n[w])
            box[w, 1] = ti.max(box[w, 1], box[w, 0])  # no particles: an empty box (no negative extent)
            if k == 0:
                union[0] = box[w, 0]
                union[1] = box[w, 1]
            else:
                union[0] = ti.min(union[0], box[w, 0])
                union[1] = ti.max(union[1], box[w, 1])

    @ti.func
    def each_node(body: ti.template(), io: ti.template()):
        """body(w, node, dt) for every node of every selected world's touched box, in parallel (2D and 3D
        written once)."""
        lo, hi = union[0], union[1]
        if ti.static(W == 1):  # one world: its box, without a world axis to split the loop index by
            if ti.static(dim == 2):
                ti.loop_config(serialize=serial)
                for i, j in ti.ndrange((lo[0], hi[0]), (lo[1], hi[1])):
                    body(0, ti.Vector([i, j]), io[0, 1])
            else:
                ti.loop_config(serialize=serial)
                for i, j, m in ti.ndrange((lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])):
                    body(0, ti.Vector([i, j, m]), io[0, 1])
        elif ti.static(dim == 2):
            ti.loop_config(serialize=serial)
            for k, i, j in ti.ndrange(sel.n_selected[None], (lo[0], hi[0]), (lo[1], hi[1])):
                w = sel.selected[k]
                node = ti.Vector([i, j])
                if (node >= box[w, 0]).all() and (node < box[w, 1]).all():
                    body(w, node, io[w, 1])
        else:
            ti.loop_config(serialize=serial)
            for k, i, j, m in ti.ndrange(sel.n_selected[None], (lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])):
                w = sel.selected[k]
                node = ti.Vector([i, j, m])
                if (node >= box[w, 0]).all() and (node < box[w, 1]).all():
                    body(w, node, io[w, 1])

    @ti.func
    def g2p_block(j0, j1, io: ti.template(), slot):
        """G2P of the particles in pool slots [j0, j1) of world 0 (engine.owned_schedule), which hold the
        slab-order positions [j0, j1) once the particles are moved into slab order (the identity `order`); its
        maxima and box into the thread's slot of the schedule's peak and reach. The slots, not `order[j]`:
        G2P is per particle, so any cover of the pool gives the same bits, and the index read cost water 3 %
        at 2 threads (a pool left in its slots, `reorder_min`, loses only the locality)."""
        dt, dx, D_inv = io[0, 1], dxf[0], d_inv[0]
        v2, g2 = 0.0, 0.0
        lo, hi = grid_n[0], ti.zero(grid_n[0])
        for p in range(j0, j1):
            v2_, g2_ = tr.g2p_particle(p, dt, dx, D_inv)
            v2, g2 = ti.max(v2, v2_), ti.max(g2, g2_)
            if ti.static(not s.st.stress_pass):
                base, fx = tr.stencil_base(0, x[p])
                lo, hi = ti.min(lo, base), ti.max(hi, base + S)
        ti.atomic_max(ow_peak[slot, 0], v2)
        ti.atomic_max(ow_peak[slot, 1], g2)
        if ti.static(not s.st.stress_pass):
            ti.atomic_min(ow_reach[slot, 0], lo)
            ti.atomic_max(ow_reach[slot, 1], hi)

    @ti.kernel
    def substep(io: ti.types.ndarray()):
        sel.select(io)
        stress_and_box(io)
        ti.loop_config(serialize=True)  # G2P's maxima and the next substep's box, grown by atomics
        for k in range(sel.n_selected[None]):
            w = sel.selected[k]
            max_v[w] = 0.0
            max_gradv[w] = 0.0
            next_box[w, 0] = grid_n[w]
            next_box[w, 1] = ti.zero(grid_n[w])
        scatter_update_gather(io)
        ti.loop_config(serialize=True)
        for k in range(sel.n_selected[None]):
            w = sel.selected[k]
            io[w, 2] = max_c[w]
            io[w, 3] = max_v[w]
            io[w, 4] = max_gradv[w]

    @ti.func
    def scatter_update_gather(io: ti.template()):
        if ti.static(colored):
            p2g_colored(io)
            if ti.static(s.st.emitters):  # the few particles emitted since the last binning: serially
                ti.loop_config(serialize=True)  # (without emitters every particle is binned before a substep)
                for k in range(sel.n_selected[None]):
                    w = sel.selected[k]
                    dt, dx = io[w, 1], dxf[w]
                    D_inv = d_inv[w]
                    p0 = sel.start(w)
                    for p in range(p0 + n_binned[w], p0 + n_active[w]):
                        ti.atomic_max(max_c[w], tr.p2g_particle(p, dt, dx, D_inv, True))
        else:  # GPU: atomic adds for every particle
            n = sel.most[None]
            ti.loop_config(serialize=serial)
            for i in range(sel.span(n)):
                w, j = sel.item(i, n)
                if j < n_active[w]:
                    dt, dx = io[w, 1], dxf[w]
                    D_inv = d_inv[w]
                    ti.atomic_max(max_c[w], tr.p2g_particle(sel.start(w) + j, dt, dx, D_inv, True))
        if ti.static(images):  # fold the wall nodes onto their mirrors, one axis after the other
            for d in ti.static(range(dim)):
                each_node(ti.static(fold[d]), io)
        each_node(tr.update_node, io)
        if ti.static(colored):  # CPU: blocks of particles, each one task with one atomic per maximum
            nb = sel.blocks(G2P_BLOCK)
            ti.loop_config(block_dim=1, serialize=serial)  # (an atomic per particle: threads contend)
            for i in range(sel.span(nb)):
                w, b = sel.item(i, nb)
                dt, dx = io[w, 1], dxf[w]
                D_inv = d_inv[w]
                v2, g2 = 0.0, 0.0
                lo, hi = grid_n[w], ti.zero(grid_n[w])
                p0 = sel.start(w)
                for p in range(p0 + b * G2P_BLOCK, p0 + ti.min(n_active[w], (b + 1) * G2P_BLOCK)):
                    v2_, g2_ = tr.g2p_particle(p, dt, dx, D_inv)
                    v2, g2 = ti.max(v2, v2_), ti.max(g2, g2_)
                    if ti.static(not s.st.stress_pass):  # the next substep's box, from the new positions
                        base, fx = tr.stencil_base(w, x[p])
                        lo, hi = ti.min(lo, base), ti.max(hi, base + S)
                ti.atomic_max(max_v[w], v2)
                ti.atomic_max(max_gradv[w], g2)
                if ti.static(not s.st.stress_pass):
                    ti.atomic_min(next_box[w, 0], lo)
                    ti.atomic_max(next_box[w, 1], hi)
        else:
            n = sel.most[None]
            ti.loop_config(serialize=serial)
            for i in range(sel.span(n)):
                w, j = sel.item(i, n)
                if j < n_active[w]:
                    dt, dx = io[w, 1], dxf[w]
                    D_inv = d_inv[w]
                    v2, g2 = tr.g2p_particle(sel.start(w) + j, dt, dx, D_inv)
                    ti.atomic_max(max_v[w], v2)
                    ti.atomic_max(max_gradv[w], g2)
                    if ti.static(not s.st.stress_pass):
                        base, fx = tr.stencil_base(w, x[sel.start(w) + j])
                        ti.atomic_min(next_box[w, 0], base)
                        ti.atomic_max(next_box[w, 1], base + S)

    @ti.kernel
    def find_box(io: ti.types.ndarray()):
        """next_box of the selected worlds from their particles as they are (after a load or a restore)."""
        sel.select(io)
        empty_box(next_box)
        particle_box(io, next_box, False)

    if owned:  # one world on its pinned threads: launches of several substeps (engine.owned_schedule)
        return None, find_box, build_many(s, tr, g2p_block, D_inv_factor)
    return substep, find_box, None


def build_many(s, tr, g2p_block, D_inv_factor):
    """The kernel many(io, clock) of one world on the owned schedule: substeps from the host's dt in io
    until the device clock (engine.device_clock) ends the launch, each substep's prologue (the box, the
    maxima, the runs of slabs) done by one thread between the substeps."""
    x, grid_n, dxf, box, next_box, d_inv, S = s.x, s.grid_n, s.dx, s.box, s.next_box, s.d_inv, s.st.stencil
    max_c, max_v, max_gradv, sel = s.max_c, s.max_v, s.max_gradv, s.sel
    ow = s.scatter.owned
    peak, reach, n_threads = ow.peak, ow.reach, ow.n_threads
    stress_pass = s.st.stress_pass
    begin, clock_step = build_clock()

    @ti.func
    def prologue(io: ti.template()):
        """The next substep's box, maxima, slots and runs (engine.substep's stress_and_box for one world)."""
        if ti.static(stress_pass):  # the stress pass finds the box
            box[0, 0] = grid_n[0]
            box[0, 1] = ti.zero(grid_n[0])
        else:
            box[0, 0] = next_box[0, 0]
            box[0, 1] = ti.max(next_box[0, 1], next_box[0, 0])  # no particles: an empty box
        max_c[0] = 0.0
        d_inv[0] = D_inv_factor / (dxf[0] * dxf[0])
        max_v[0] = 0.0
        max_gradv[0] = 0.0
        next_box[0, 0] = grid_n[0]
        next_box[0, 1] = ti.zero(grid_n[0])
        plan()
        for q in range(n_threads[None]):  # every thread's slot empty (a line of its own)
            peak[q, 0] = 0.0
            peak[q, 1] = 0.0
            peak[q, 2] = 0.0
            reach[q, 0] = grid_n[0]
            reach[q, 1] = ti.zero(grid_n[0])
            reach[q, 2] = grid_n[0]
            reach[q, 3] = ti.zero(grid_n[0])

    @ti.func
    def stress_block(j0, j1, io: ti.template(), slot):
        """The stress pass (engine.transfer.stress_particle) of pool slots [j0, j1) and their stencils' box,
        into the thread's slot."""
        dt, D_inv = io[0, 1], d_inv[0]
        lo, hi = grid_n[0], ti.zero(grid_n[0])
        c2 = 0.0
        for p in range(j0, j1):
            base, fx = tr.stencil_base(0, x[p])
            lo, hi = ti.min(lo, base), ti.max(hi, base + S)
            affine, c2_ = tr.stress_particle(p, dt, D_inv)
            c2 = ti.max(c2, c2_)
        ti.atomic_min(reach[slot, 2], lo)
        ti.atomic_max(reach[slot, 3], hi)
        ti.atomic_max(peak[slot, 2], c2)

    @ti.func
    def fold_stress():
        for q in range(n_threads[None]):
            box[0, 0] = ti.min(box[0, 0], reach[q, 2])
            box[0, 1] = ti.max(box[0, 1], reach[q, 3])
            max_c[0] = ti.max(max_c[0], peak[q, 2])
        box[0, 1] = ti.max(box[0, 1], box[0, 0])

    @ti.func
    def between(io: ti.template(), clock: ti.template()) -> ti.i32:
        """The substep's maxima and next box from the threads' slots, into io; the clock's record; the next
        substep's dt and prologue when the launch goes on."""
        for q in range(n_threads[None]):
            max_v[0] = ti.max(max_v[0], peak[q, 0])
            max_gradv[0] = ti.max(max_gradv[0], peak[q, 1])
            if ti.static(not stress_pass):
                next_box[0, 0] = ti.min(next_box[0, 0], reach[q, 0])
                next_box[0, 1] = ti.max(next_box[0, 1], reach[q, 1])
        io[0, 2] = max_c[0]
        io[0, 3] = max_v[0]
        io[0, 4] = max_gradv[0]
        go = clock_step(clock, max_c[0], max_v[0], max_gradv[0])
        if go:
            io[0, 1] = ti.cast(clock[K["dt"]], float)  # rounded to the substep's precision, as the host's store is
            prologue(io)
        return go

    plan, start, publish, run = ow.build(s.scatter.p2g_slab, tr.update_node, g2p_block,
                                         stress_block if stress_pass else None, fold_stress, between)

    @ti.kernel
    def many(io: ti.types.ndarray(), clock: ti.types.ndarray()):
        sel.select(io)
        ti.loop_config(serialize=True)
        for _ in range(1):
            start()
            begin(clock)
            prologue(io)
            publish()
        run(io, clock)

    return many
