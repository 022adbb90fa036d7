"""MLS-MPM transfers of one solver: B-spline weights, the stencil, P2G, grid update with walls, G2P.

`build_transfer(solver, constitutive)` returns the Taichi functions the substep kernel is assembled from
(`engine.substep`). Walls act on the grid nodes at and beyond each box face (`update_node`), or, with
image walls, as mirror images folded onto the nodes inside (`fold_node`, `wall_read`); particles never
leave through a face (`held_by_faces`).
"""


from types import SimpleNamespace

import taichi as ti

from .settings import WALL_TYPES

WALL_STICKY, WALL_SLIP, WALL_SEPARATE = WALL_TYPES["sticky"], WALL_TYPES["slip"], WALL_TYPES["separate"]


def weights_func(quadratic: bool):
    """The B-spline weights along every axis at fractional stencil offsets fx (quadratic: 3, cubic: 4)."""

    @ti.func
    def quadratic_weights(fx):
        return [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]

    @ti.func
    def cubic_weights(fx):
        r1 = fx - 1.0
        r2 = 2.0 - fx
        return [(2.0 - fx) ** 3 / 6.0, 0.5 * r1**3 - r1**2 + 2.0 / 3.0,
                0.5 * r2**3 - r2**2 + 2.0 / 3.0, (fx - 1.0) ** 3 / 6.0]

    return quadratic_weights if quadratic else cubic_weights


def stencil_base_func(s):
    """The one stencil-base function (used by P2G, G2P and the scatter's binning): the lowest grid node of
    a position's stencil, kept inside the grid, and the position's offset from it in cells."""
    S, shift = s.st.stencil, (0.5 if s.st.kernel == "quadratic" else 1.0)
    origin, dxf, grid_n = s.origin, s.dx, s.grid_n

    @ti.func
    def stencil_base(w, xp):
        Xp = (xp - origin[w]) / dxf[w]
        base = ti.cast(ti.floor(Xp - shift), ti.i32)
        base = ti.max(ti.min(base, grid_n[w] - S), 0)  # never index outside the grid
        return base, Xp - ti.cast(base, float)

    return stencil_base


def build_transfer(s, constitutive) -> SimpleNamespace:  # noqa: C901 - the transfer functions of one solver
    """The transfer functions of solver `s`; `constitutive(p, dt)` updates a particle's deformation and
    returns its Kirchhoff stress and squared wave speed."""
    st = s.st
    dim, S = st.dim, st.stencil
    quadratic = st.kernel == "quadratic"
    apic, flip, images = st.transfer == "apic", st.transfer == "flip", st.wall_images
    weights = weights_func(quadratic)
    stencil_base = stencil_base_func(s)
    x, v, C, mass, vol, affine_f = s.x, s.v, s.C, s.mass, s.vol, s.affine
    grid_p, grid_m, grid_v, grid_v0, grid_n = s.grid_p, s.grid_m, s.grid_v, s.grid_v0, s.grid_n
    wall_type, wall_mu, gravity, upper, pad = s.wall_type, s.wall_mu, s.gravity, s.upper, s.pad
    flip_ratio, world_of = s.flip_ratio, s.sel.world_of

    @ti.func
    def stencil_of(w, p):
        base, fx = stencil_base(w, x[p])
        return base, fx, weights(fx)

    # ---------------------------------------------------------------- walls
    @ti.func
    def mirror_of(w, node, d: ti.template()):
        """(side, mirror index along d) of a node beyond a sticky or slip wall on axis d, else (-1, node[d]):
        the node 2 f - i, reflected about the face node f."""
        lo_node, hi_node = pad[w], grid_n[w][d] - 2 - pad[w]
        side, m = -1, node[d]
        if node[d] < lo_node and wall_type[w, 2 * d] != WALL_SEPARATE:
            side, m = 2 * d, 2 * lo_node - node[d]
        elif node[d] > hi_node and wall_type[w, 2 * d + 1] != WALL_SEPARATE:
            side, m = 2 * d + 1, 2 * hi_node - node[d]
        return side, m

    @ti.func
    def image(w, vec, side, d: ti.template()):
        """The wall image of a vector: odd for sticky walls, normal component odd for slip walls."""
        out = -vec
        if wall_type[w, side] == WALL_SLIP:
            out = vec
            out[d] = -vec[d]
        return out

    @ti.func
    def wall_read(w, field: ti.template(), node):
        """field[w, node], or with image walls the image of its mirror node when node lies beyond a wall."""
        g = field[w, node]
        if ti.static(images):
            mn = node
            sides = ti.Vector([-1] * dim)
            for d in ti.static(range(dim)):  # corners: reflected about every wall they lie beyond
                side, m = mirror_of(w, mn, d)
                sides[d] = side
                mn[d] = m
            g = field[w, mn]
            for d in ti.static(range(dim)):
                if sides[d] >= 0:
                    g = image(w, g, sides[d], d)
        return g

    @ti.func
    def fold_node(w, node, d: ti.template(), dt):
        """Image walls: add the image of a wall node's mass and momentum (with its gravity impulse mirrored
        too) to its mirror node, so that the nodes inside see the body and its mirror image."""
        side, m = mirror_of(w, node, d)
        if side >= 0 and grid_m[w, node] > 0:
            mn = node
            mn[d] = m
            impulse = dt * grid_m[w, node] * gravity[w]
            grid_p[w, mn] += image(w, grid_p[w, node] + impulse, side, d) - impulse
            grid_m[w, mn] += grid_m[w, node]

    @ti.func
    def wall_velocity(w, v_node, node):
        """The node velocity after the walls. Node pad is x = 0 and node pad + cells is x = size: the nodes
        on and beyond a face are wall nodes. Sticky stops them, slip removes their normal velocity, separate
        only the part into the wall (vn < 0), so a body bounces and lifts off but does not sink in."""
        gv = v_node
        for d in ti.static(range(dim)):
            side = -1
            if node[d] <= pad[w]:
                side = 2 * d
            elif node[d] >= grid_n[w][d] - 2 - pad[w]:
                side = 2 * d + 1
            if side >= 0:
                vn = gv[d] * ti.select(side % 2 == 0, 1.0, -1.0)  # along the inward normal
                t = wall_type[w, side]
                if t == WALL_STICKY:
                    gv = ti.zero(gv)
                elif t == WALL_SLIP or vn < 0:
                    gvt = gv
                    gvt[d] = 0.0
                    mu = wall_mu[w, side]
                    if mu > 0 and vn < 0:
                        gvt *= ti.max(0.0, 1.0 - mu * (-vn) / (gvt.norm() + 1e-30))
                    gv = gvt
        return gv

    @ti.func
    def held_by_faces(w, xp, vp, dt):
        """The particle's velocity with the part that would carry it out through a box face removed: it
        stops at the face (or where it is, if already beyond), and nothing holds it from moving back in."""
        out = vp
        for d in ti.static(range(dim)):
            if vp[d] < 0:
                out[d] = ti.max(vp[d], ti.min(0.0, -xp[d] / dt))
            elif vp[d] > 0:
                out[d] = ti.min(vp[d], ti.max(0.0, (upper[w][d] - xp[d]) / dt))
        return out

    # ---------------------------------------------------------------- grid
    @ti.func
    def update_node(w, node, dt):
        """Momentum to velocity (grid_v; zero where no mass), gravity, walls; and the node's mass and
        momentum back to zero for the next P2G, so no substep needs a pass that clears them."""
        gv = ti.zero(grid_v[w, node])
        if grid_m[w, node] > 0:
            gv = grid_p[w, node] / grid_m[w, node]
            if ti.static(flip):
                grid_v0[w, node] = gv
            gv = wall_velocity(w, gv + dt * gravity[w], node)
        grid_v[w, node] = gv
        grid_p[w, node] = ti.zero(gv)
        grid_m[w, node] = 0.0

    # ---------------------------------------------------------------- particles
    @ti.func
    def stress_particle(p, dt, D_inv):
        """Particle p's constitutive update, its stress into its affine momentum for P2G (MLS-MPM:
        -dt V D^-1 tau, plus m C with APIC); returns its squared wave speed."""
        tau, c2 = constitutive(p, dt)
        affine = (-dt * vol[p] * D_inv) * tau
        if ti.static(apic):
            affine += mass[p] * C[p]
        if ti.static(st.stress_pass):  # kept for P2G (Structure.stress_pass: a pass of its own)
            affine_f[p] = affine
        return affine, c2

    @ti.func
    def p2g_particle(p, dt, dx, D_inv, atomic: ti.template()):
        """Scatter particle p's mass and momentum; returns its squared wave speed (0 where the stress pass
        ran before and took it)."""
        wd = world_of(p)
        base, fx, w = stencil_of(wd, p)
        affine = ti.Matrix.zero(float, dim, dim)
        c2 = 0.0
        if ti.static(st.stress_pass):
            affine = affine_f[p]
        else:
            affine, c2 = stress_particle(p, dt, D_inv)
        mv = mass[p] * v[p]
        for offset in ti.static(ti.grouped(ti.ndrange(*((S,) * dim)))):
            wt = 1.0
            for d in ti.static(range(dim)):
                wt *= w[offset[d]][d]
            node = base + offset
            dmv = wt * (mv + affine @ ((offset - fx) * dx))
            if ti.static(atomic):
                grid_p[wd, node] += dmv
                grid_m[wd, node] += wt * mass[p]
            else:
                grid_p[wd, node] = grid_p[wd, node] + dmv
                grid_m[wd, node] = grid_m[wd, node] + wt * mass[p]
        return c2

    @ti.func
    def g2p_particle(p, dt, dx, D_inv):
        """Grid to particle and advection; returns (|v|^2, |C|^2) of the particle's new state."""
        wd = world_of(p)
        base, fx, w = stencil_of(wd, p)
        new_v = ti.zero(v[p])
        dv = ti.zero(v[p])
        new_C = ti.zero(C[p])
        for offset in ti.static(ti.grouped(ti.ndrange(*((S,) * dim)))):
            wt = 1.0
            for d in ti.static(range(dim)):
                wt *= w[offset[d]][d]
            g = wall_read(wd, grid_v, base + offset)
            new_v += wt * g
            new_C += (D_inv * wt) * g.outer_product((offset - fx) * dx)
            if ti.static(flip):
                dv += wt * (g - wall_read(wd, grid_v0, base + offset))
        new_v = held_by_faces(wd, x[p], new_v, dt)
        x[p] = x[p] + dt * new_v  # a plain store: `+=` on a field is an atomic add in a parallel loop
        if ti.static(flip):
            r = flip_ratio[wd]
            new_v = held_by_faces(wd, x[p], r * (v[p] + dv) + (1.0 - r) * new_v, dt)
        v[p] = new_v
        C[p] = new_C
        return new_v.norm_sqr(), new_C.norm_sqr()

    return SimpleNamespace(stencil_base=stencil_base, stencil_of=stencil_of,
                           update_node=update_node, fold_node=fold_node, stress_particle=stress_particle,
                           p2g_particle=p2g_particle,
                           g2p_particle=g2p_particle)
