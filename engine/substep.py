"""The substep kernel of one solver: clear grid, P2G, (image walls: fold), grid update with walls, G2P."""


import taichi as ti


def build_substep(s, tr, p2g_colored):
    """The substep kernel of solver `s` from its transfer functions `tr` and the coloured P2G loop (None:
    atomic adds only). It returns the squared maxima of wave speed, particle speed and |grad v|."""
    dim, images = s.st.dim, s.st.wall_images
    D_inv_factor = 4.0 if s.st.kernel == "quadratic" else 3.0
    grid_n, dxf, n_active, n_binned = s.grid_n, s.dx, s.n_active, s.n_binned
    max_c, max_v, max_gradv = s.max_c, s.max_v, s.max_gradv
    box_node, box_size = tr.box_node, tr.box_size
    colored = p2g_colored is not None

    @ti.kernel
    def substep(dt: float) -> ti.types.vector(3, float):
        lo, ext = ti.Vector.zero(ti.i32, dim), grid_n[None]  # the grid region of this substep
        n_nodes = box_size(ext)
        for i in range(n_nodes):
            tr.clear_node(box_node(i, lo, ext))
        dx = dxf[None]
        D_inv = D_inv_factor / (dx * dx)
        max_c[None] = 0.0
        if ti.static(colored):
            p2g_colored(dt, dx, D_inv)
        for p in range(n_binned[None], n_active[None]):  # not yet binned (or GPU): atomic adds
            tr.p2g_particle(p, dt, dx, D_inv, True)
        if ti.static(images):  # fold the wall nodes onto their mirrors, one axis after the other
            for d in ti.static(range(dim)):
                for i in range(n_nodes):
                    tr.fold_node(box_node(i, lo, ext), d, dt)
        for i in range(n_nodes):
            tr.update_node(box_node(i, lo, ext), dt)
        max_v[None] = 0.0
        max_gradv[None] = 0.0
        for p in range(n_active[None]):
            v2, g2 = tr.g2p_particle(p, dt, dx, D_inv)
            ti.atomic_max(max_v[None], v2)
            ti.atomic_max(max_gradv[None], g2)
        return ti.Vector([max_c[None], max_v[None], max_gradv[None]])

    return substep
