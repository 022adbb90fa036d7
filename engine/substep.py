"""The substep kernel of one solver: the particles' stress and the grid box they touch, clear it, P2G,
(image walls: fold), grid update with walls, G2P.

With `Structure.stress_pass` (3D with an SVD) the constitutive update runs in that first pass, fully
parallel, and leaves P2G only the scatter: the coloured slabs of the CPU scatter are few for a compact body
(three for a cube 17 nodes across), so work inside them is work the second thread often cannot share.
Otherwise it stays inside P2G, where it is cheaper.

The grid loops run over that box only (`touched_box`): the nodes of every particle's stencil, grown to the
mirrors of the wall nodes inside it with image walls. A node outside it is neither read nor written this
substep, so what an earlier substep left there never matters, and a small body in a large box pays for its
own nodes, not the box's.
"""


import taichi as ti

G2P_BLOCK = 64  # particles per G2P task on the CPU


def build_substep(s, tr, p2g_colored):
    """The substep kernel of solver `s` from its transfer functions `tr` and the coloured P2G loop (None:
    atomic adds only). It writes the squared maxima of wave speed, particle speed and |grad v| into
    `maxima` (a host array of 3: read back without the cost of a kernel return value)."""
    dim, images = s.st.dim, s.st.wall_images
    D_inv_factor = 4.0 if s.st.kernel == "quadratic" else 3.0
    grid_n, dxf, n_active, n_binned, x, pad = s.grid_n, s.dx, s.n_active, s.n_binned, s.x, s.pad
    box, S = s.box, s.st.stencil
    max_c, max_v, max_gradv = s.max_c, s.max_v, s.max_gradv
    colored = p2g_colored is not None

    def folding(d):
        @ti.func
        def fold(node, dt):
            tr.fold_node(node, d, dt)
        return fold

    @ti.func
    def clear(node, dt):
        tr.clear_node(node)

    fold = [folding(d) for d in range(dim)]  # image walls: fold onto the mirrors, one axis after the other

    @ti.func
    def stress_and_box(dt, D_inv):
        """box[0] <= node < box[1]: the nodes the particles' stencils reach (with image walls also the
        mirrors of the wall nodes among them); with the stress pass also every particle's constitutive
        update (engine.transfer.stress_particle) and the largest squared wave speed. In blocks of particles
        with one atomic per block."""
        box[0] = grid_n[None]
        box[1] = ti.zero(grid_n[None])
        max_c[None] = 0.0
        ti.loop_config(block_dim=1)
        for b in range((n_active[None] + G2P_BLOCK - 1) // G2P_BLOCK):
            lo, hi = grid_n[None], ti.zero(grid_n[None])
            c2 = 0.0
            for p in range(b * G2P_BLOCK, ti.min(n_active[None], (b + 1) * G2P_BLOCK)):
                base, fx = tr.stencil_base(x[p])
                lo, hi = ti.min(lo, base), ti.max(hi, base + S)
                if ti.static(s.st.stress_pass):
                    affine, c2_ = tr.stress_particle(p, dt, D_inv)
                    c2 = ti.max(c2, c2_)
            ti.atomic_min(box[0], lo)
            ti.atomic_max(box[1], hi)
            ti.atomic_max(max_c[None], c2)
        if ti.static(images):  # a wall node's mirror lies as far inside the face as the node beyond it
            lo, hi = box[0], box[1]
            for d in ti.static(range(dim)):
                lo_face, hi_face = pad[None], grid_n[None][d] - 2 - pad[None]
                if lo[d] < lo_face:
                    hi[d] = ti.max(hi[d], 2 * lo_face - lo[d] + 1)
                if hi[d] - 1 > hi_face:
                    lo[d] = ti.min(lo[d], 2 * hi_face - (hi[d] - 1))
            box[0] = ti.max(lo, 0)
            box[1] = ti.min(hi, grid_n[None])
        box[1] = ti.max(box[1], box[0])  # no particles: an empty box (a negative extent per axis is not)

    @ti.func
    def each_node(body: ti.template(), dt):
        """body(node, dt) for every node of the touched box, in parallel (2D and 3D written once)."""
        lo, hi = box[0], box[1]
        if ti.static(dim == 2):
            for i, j in ti.ndrange((lo[0], hi[0]), (lo[1], hi[1])):
                body(ti.Vector([i, j]), dt)
        else:
            for i, j, k in ti.ndrange((lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])):
                body(ti.Vector([i, j, k]), dt)

    @ti.kernel
    def substep(dt: float, maxima: ti.types.ndarray()):
        dx = dxf[None]
        D_inv = D_inv_factor / (dx * dx)
        stress_and_box(dt, D_inv)
        each_node(clear, dt)
        if ti.static(colored):
            p2g_colored(dt, dx, D_inv)
        if ti.static(colored):  # the few particles not yet binned (emitted since): serially, no empty task
            ti.loop_config(serialize=True)
        for p in range(n_binned[None], n_active[None]):  # not yet binned (or GPU): atomic adds
            ti.atomic_max(max_c[None], tr.p2g_particle(p, dt, dx, D_inv, True))
        if ti.static(images):  # fold the wall nodes onto their mirrors, one axis after the other
            for d in ti.static(range(dim)):
                each_node(ti.static(fold[d]), dt)
        each_node(tr.update_node, dt)
        max_v[None] = 0.0
        max_gradv[None] = 0.0
        if ti.static(colored):  # CPU: blocks of particles, each one task with one atomic per maximum
            ti.loop_config(block_dim=1)  # (an atomic per particle made the threads contend: no speed-up)
            for b in range((n_active[None] + G2P_BLOCK - 1) // G2P_BLOCK):
                v2, g2 = 0.0, 0.0
                for p in range(b * G2P_BLOCK, ti.min(n_active[None], (b + 1) * G2P_BLOCK)):
                    v2_, g2_ = tr.g2p_particle(p, dt, dx, D_inv)
                    v2, g2 = ti.max(v2, v2_), ti.max(g2, g2_)
                ti.atomic_max(max_v[None], v2)
                ti.atomic_max(max_gradv[None], g2)
        else:
            for p in range(n_active[None]):
                v2, g2 = tr.g2p_particle(p, dt, dx, D_inv)
                ti.atomic_max(max_v[None], v2)
                ti.atomic_max(max_gradv[None], g2)
        maxima[0] = max_c[None]
        maxima[1] = max_v[None]
        maxima[2] = max_gradv[None]

    return substep
